"""The explicit PUMA plant's RK4 step in numpy, one run or a batch of columns: the
tests' independent integrator and the bench's one-run-at-a-time limit loop.  The engine's
lanes run the same operations in :mod:`ltsmc.engine.providers` (a test checks the two
agree)."""

from __future__ import annotations

from numba.extending import register_jitable

from .stages import _accel, friction_torque


@register_jitable(error_model="numpy")
def _accel_f(p, c, y1, y2, w0, w1, w2, u0, u1, u2, fr):
    """The plant's acceleration with the friction ``fr`` (when ``fr[0]`` is set)."""
    if fr[0] != 0.0:
        return _accel(p, c, y1, y2, w0, w1, w2, u0 - friction_torque(fr, 0, w0),
                      u1 - friction_torque(fr, 1, w1), u2 - friction_torque(fr, 2, w2))
    return _accel(p, c, y1, y2, w0, w1, w2, u0, u1, u2)


@register_jitable(error_model="numpy")
def rk4_step(p, c, x0, x1, x2, v0, v1, v2, u0, u1, u2, h, fr):
    """One classical RK4 step of ``q' = v, v' = M^-1 (u - N - F(v))`` with ``u`` held
    (numpy: the tests' integrator of the explicit PUMA, and the bench's one-run-at-a-time
    limit loop; the engine's lanes run the same operations in ``providers._rk4``); ``fr``
    the friction vector (``ltsmc.plant.friction``)."""
    a10, a11, a12 = _accel_f(p, c, x1, x2, v0, v1, v2, u0, u1, u2, fr)
    hh = 0.5 * h
    y1, y2 = x1 + hh * v1, x2 + hh * v2  # q1 does not enter the dynamics
    w0, w1, w2 = v0 + hh * a10, v1 + hh * a11, v2 + hh * a12
    a20, a21, a22 = _accel_f(p, c, y1, y2, w0, w1, w2, u0, u1, u2, fr)
    k20, k21, k22 = w0, w1, w2
    y1, y2 = x1 + hh * k21, x2 + hh * k22
    w0, w1, w2 = v0 + hh * a20, v1 + hh * a21, v2 + hh * a22
    a30, a31, a32 = _accel_f(p, c, y1, y2, w0, w1, w2, u0, u1, u2, fr)
    k30, k31, k32 = w0, w1, w2
    y1, y2 = x1 + h * k31, x2 + h * k32
    w0, w1, w2 = v0 + h * a30, v1 + h * a31, v2 + h * a32
    a40, a41, a42 = _accel_f(p, c, y1, y2, w0, w1, w2, u0, u1, u2, fr)
    h6 = h / 6.0
    return (x0 + h6 * (v0 + 2.0 * k20 + 2.0 * k30 + w0),
            x1 + h6 * (v1 + 2.0 * k21 + 2.0 * k31 + w1),
            x2 + h6 * (v2 + 2.0 * k22 + 2.0 * k32 + w2),
            v0 + h6 * (a10 + 2.0 * a20 + 2.0 * a30 + a40),
            v1 + h6 * (a11 + 2.0 * a21 + 2.0 * a31 + a41),
            v2 + h6 * (a12 + 2.0 * a22 + 2.0 * a32 + a42))


def integrate(p, q, qd, u0, u1, u2, h, substeps, fr=None):
    """``substeps`` RK4 steps of size h (numpy); ``q`` and ``qd`` are updated in place.
    ``p`` is one parameter vector ``(n_params,)`` or one column per run ``(n_params, B)``;
    ``fr`` the friction vector (default: none)."""
    from ..plant.friction import NO_FRICTION
    fr = NO_FRICTION if fr is None else fr
    x0, x1, x2, v0, v1, v2 = q[0], q[1], q[2], qd[0], qd[1], qd[2]
    for _ in range(substeps):
        x0, x1, x2, v0, v1, v2 = rk4_step(p, ..., x0, x1, x2, v0, v1, v2, u0, u1, u2, h, fr)
    q[0], q[1], q[2] = x0, x1, x2
    qd[0], qd[1], qd[2] = v0, v1, v2


# LLVM settings for compiling ltsmc's kernels: inline everything into the kernel (a law,
# its model calls and the RK4 stage that stay calls see their arrays as unrelated pointers,
# and their lane loops stay scalar: measured on the paper's SMC, 1000 runs x 10 s, one
# thread, the kernel took 2.75 s with the former threshold of 20000 for the explicit PUMA
# and 1.86 s with 400000, at the same compile time), and allow the vectoriser enough run-time
# alias checks for the block buffers.  Set only while a kernel compiles, then put back.
