"""The plant's dynamics providers of the engine, and the RK4 step around each.

Two providers: the rigid-body kernels of :mod:`ltsmc.arms._rbd` (RNEA, CRBA, Cholesky)
for any serial arm, and the paper's explicit PUMA formulas
(:mod:`ltsmc.models._puma560_formulas`, ``mdh = EXPLICIT``).  A compiled kernel is built
around one provider's RK4 (:data:`_rk4_explicit` or :data:`_rk4_rigid`), so that it holds
only that plant's code; the numpy reference loop uses :data:`_rk4`, which chooses by
``mdh``.  The same functions run in numpy (``lanes = (slice(None),)``) and in the kernel
(``lanes = range(64)``).  The controller's model calls choose their provider by the
model's ``kind`` (:mod:`ltsmc.controllers.interface`).
"""

from __future__ import annotations

from numba.extending import register_jitable

from . import stages
from ..arms import _rbd as R
from ..controllers.interface import EXPLICIT

__all__ = ["_rk4", "_rk4_explicit", "_rk4_rigid"]


@register_jitable(error_model="numpy")
def _explicit_rows(P, Y1, Y2, W0, W1, W2, U0, U1, U2, A0, A1, A2, lanes):
    """The explicit PUMA's forward dynamics on ``lanes``, on 1-D rows (the form LLVM
    vectorises: on 2-D views of the block buffer this loop stayed scalar)."""
    for c in lanes:
        A0[c], A1[c], A2[c] = stages._accel(P, c, Y1[c], Y2[c], W0[c], W1[c], W2[c], U0[c],
                                            U1[c], U2[c])


@register_jitable(error_model="numpy")
def _plant_explicit(pa, mdh, n, q, qd, u, out, Z, M, W, lanes, fr, pf):
    """The explicit PUMA plant's forward dynamics on ``lanes`` with the joint friction
    ``fr`` (``ltsmc.plant.friction``); ``pf`` 0.0 leaves the friction out (exactly: the plant
    has none).  The friction is formed in ``Z`` in a loop of its own (its ``tanh`` is a
    libm call, which would keep the dynamics loop scalar)."""
    v = u
    if pf != 0.0:
        for i in range(3):
            for c in lanes:
                Z[i, c] = u[i, c] - stages.friction_torque(fr, i, qd[i, c])
        v = Z
    _explicit_rows(pa, q[1], q[2], qd[0], qd[1], qd[2], v[0], v[1], v[2], out[0], out[1],
                   out[2], lanes)


@register_jitable(error_model="numpy")
def _plant_rigid(pa, mdh, n, q, qd, u, out, Z, M, W, lanes, fr, pf):
    """An arm's forward dynamics on ``lanes`` (RNEA + CRBA + Cholesky, its friction in
    its parameters, left out when ``pf`` is 0.0)."""
    R.forward_dynamics(pa, mdh, n, q, qd, u, out, Z, M, W, lanes, pf)


@register_jitable(error_model="numpy")
def _plant(pa, mdh, n, q, qd, u, out, Z, M, W, lanes, fr, pf):
    """Plant forward dynamics by provider: the explicit PUMA for ``mdh = EXPLICIT``, else
    the arm's (the numpy path; a kernel is built around one provider's RK4)."""
    if mdh == EXPLICIT:
        _plant_explicit(pa, mdh, n, q, qd, u, out, Z, M, W, lanes, fr, pf)
    else:
        _plant_rigid(pa, mdh, n, q, qd, u, out, Z, M, W, lanes, fr, pf)


def _make_rk4(plant, name: str):
    """The RK4 step around one ``plant`` function, named ``name`` (a module attribute:
    the kernels' disk cache pickles it by name)."""
    def rk4(pa, mdh, n, q, qd, u, h, substeps, K, W, M, Z, lanes, fr, pf):
        """``substeps`` classical RK4 steps of the plant on ``lanes`` with the torque ``u``
        held; ``K`` (8 + 2, n, lanes) is scratch: k1..k4 of q and qd, the stage state.

        The four stages of all substeps are one loop with a run-time trip count around one
        call of the dynamics, so that the compiler inlines it once (not four times: the
        kernels compile several times faster, and run as fast)."""
        for it in range(4 * substeps):
            stage = it % 4
            if stage == 0:
                for i in range(n):
                    for c in lanes:
                        K[8, i, c] = q[i, c]
                        K[9, i, c] = qd[i, c]
            else:
                f = 0.5 * h if stage < 3 else h
                for i in range(n):
                    for c in lanes:
                        K[8, i, c] = q[i, c] + f * K[stage - 1, i, c]
                        K[9, i, c] = qd[i, c] + f * K[4 + stage - 1, i, c]
            plant(pa, mdh, n, K[8], K[9], u, K[4 + stage], Z, M, W, lanes, fr, pf)
            for i in range(n):
                for c in lanes:
                    K[stage, i, c] = K[9, i, c]
            if stage == 3:
                for i in range(n):
                    for c in lanes:
                        q[i, c] = q[i, c] + h / 6.0 * (K[0, i, c] + 2.0 * K[1, i, c]
                                                        + 2.0 * K[2, i, c] + K[3, i, c])
                        qd[i, c] = qd[i, c] + h / 6.0 * (K[4, i, c] + 2.0 * K[5, i, c]
                                                          + 2.0 * K[6, i, c] + K[7, i, c])

    rk4.__qualname__ = rk4.__name__ = name
    return register_jitable(error_model="numpy")(rk4)


#: RK4 of the plant: by provider in numpy (``_rk4``), one provider per kernel
_rk4 = _make_rk4(_plant, "_rk4")
_rk4_explicit = _make_rk4(_plant_explicit, "_rk4_explicit")
_rk4_rigid = _make_rk4(_plant_rigid, "_rk4_rigid")
