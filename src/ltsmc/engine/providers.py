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

__all__ = ["_rk4", "_rk4_explicit", "_rk4_rigid", "_rk4_elastic", "XE_ROWS", "ZB_ROWS"]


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
    has none).  The torque less the friction is formed in ``Z`` in a loop of its own (its
    ``tanh`` is a libm call, which would keep the dynamics loop scalar); without friction
    ``Z`` is a copy of ``u`` (``pf`` is a run-time value in the plant unit: one call of
    the dynamics on one array type)."""
    if pf != 0.0:
        for i in range(3):
            for c in lanes:
                Z[i, c] = u[i, c] - stages.friction_torque(fr, i, qd[i, c])
    else:
        for i in range(3):
            for c in lanes:
                Z[i, c] = u[i, c]
    _explicit_rows(pa, q[1], q[2], qd[0], qd[1], qd[2], Z[0], Z[1], Z[2], out[0], out[1],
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


#: rows of the LuGre bristles' block in ``X`` (after an elastic plant's motor rows): z,
#: k1..k4 of z, the stage's z
ZB_ROWS = 6


@register_jitable(error_model="numpy")
def _stick_stage(fr, n, code, stage, h, V, X, zb, T, lanes):
    """The friction that sticks (``stages.stick_force``, model ``code``) at the stage's
    speed ``V``, subtracted from the stage torque ``T``; LuGre's stage bristle state and
    its slope go to ``X[zb + 5]`` and ``X[zb + 1 + stage]`` (``z`` at ``X[zb]``)."""
    f = 0.5 * h if stage < 3 else h
    for i in range(n):
        for c in lanes:
            if code == 2:
                if stage == 0:
                    X[zb + 5, i, c] = X[zb, i, c]
                else:
                    X[zb + 5, i, c] = X[zb, i, c] + f * X[zb + stage, i, c]
                F, zd = stages.stick_force(fr, n, i, code, V[i, c], X[zb + 5, i, c])
                X[zb + 1 + stage, i, c] = zd
            else:
                F, zd = stages.stick_force(fr, n, i, code, V[i, c], 0.0)
            T[i, c] = T[i, c] - F


@register_jitable(error_model="numpy")
def _stick_update(X, zb, h, n, lanes):
    """The RK4 update of LuGre's bristle state ``X[zb]`` from its stages."""
    for i in range(n):
        for c in lanes:
            X[zb, i, c] = X[zb, i, c] + h / 6.0 * (X[zb + 1, i, c] + 2.0 * X[zb + 2, i, c]
                                                    + 2.0 * X[zb + 3, i, c] + X[zb + 4, i, c])


def _make_rk4(plant, name: str):
    """The RK4 step around one ``plant`` function, named ``name`` (a module attribute:
    the kernels' disk cache pickles it by name)."""
    def rk4(pa, mdh, n, q, qd, u, ta, h, substeps, K, W, M, Z, lanes, fr, pf, X, stick):
        """``substeps`` classical RK4 steps of the plant on ``lanes`` with the torque ``u``
        held; ``K`` (8 + 3, n, lanes) is scratch: k1..k4 of q and qd, the stage state and
        the stage torque.  With a motor envelope in ``fr`` (``stages.ENV``), the stage
        torque is ``u + (clip(ta) - ta)``: the drive's output ``ta`` (held in ``u`` with the
        disturbance) within the envelope at the stage's speed (``stages.envelope_clip``);
        without, ``u``.  ``stick`` (0: none; read from ``fr`` at run time in a plant unit): the
        friction that sticks (``stages.stick_code``) at the stage's speed, subtracted from
        the stage torque, LuGre's bristles in ``X`` (:data:`ZB_ROWS` rows; ``X`` unused
        otherwise).

        The four stages of all substeps are one loop with a run-time trip count around one
        call of the dynamics, so that the compiler inlines it once (not four times: the
        kernels compile several times faster, and run as fast)."""
        env = fr.shape[0] > stages.ENV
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
            if env:
                for i in range(n):
                    for c in lanes:
                        K[10, i, c] = u[i, c] + (stages.envelope_clip(
                            fr, n, i, ta[i, c], K[9, i, c]) - ta[i, c])
            else:
                for i in range(n):
                    for c in lanes:
                        K[10, i, c] = u[i, c]
            if stick != 0:
                _stick_stage(fr, n, stick, stage, h, K[9], X, 0, K[10], lanes)
            plant(pa, mdh, n, K[8], K[9], K[10], K[4 + stage], Z, M, W, lanes, fr, pf)
            for i in range(n):
                for c in lanes:
                    K[stage, i, c] = K[9, i, c]
            if stage == 3:
                if stick == 2:
                    _stick_update(X, 0, h, n, lanes)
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


#: rows of an elastic plant's motor block ``X``: theta, theta', k1..k4 of theta and of
#: theta', the stage's theta and theta', the stage's spring torque
XE_ROWS = 13


def _make_rk4_elastic(plant, name: str):
    """The RK4 step of the elastic-joint plant (``ltsmc.plant.transmission``) around one
    link ``plant`` function, named ``name``."""
    def rk4e(pa, mdh, n, q, qd, u, ta, h, substeps, K, W, M, Z, lanes, fr, pf, X, stick):
        """``substeps`` classical RK4 steps of link and motor on ``lanes``: ``q, qd`` the
        link, ``X[0], X[1]`` the motor (theta, theta', link side), the drive's output
        ``ta`` and ``u`` (= ``ta`` + the disturbance) held; ``X`` (:data:`XE_ROWS`, n,
        lanes) holds the motor's stages, ``K`` the link's as in the rigid step.  The
        transmission ``(K, D, J)`` is the last ``3 n`` entries of ``fr``, the motor
        envelope before it (``stages.ENV``; always there with a transmission, unbounded
        on a drive without one), acting at the motor's stage speed.  The link sees the
        spring and damper torque plus the disturbance (``u - ta``), the motor the drive's
        torque minus the spring's, and minus the friction that sticks (``stick``, as in
        the rigid step) at the motor's speed, LuGre's bristles at ``X[XE_ROWS:]``."""
        o = fr.shape[0] - 3 * n
        for it in range(4 * substeps):
            stage = it % 4
            if stage == 0:
                for i in range(n):
                    for c in lanes:
                        K[8, i, c] = q[i, c]
                        K[9, i, c] = qd[i, c]
                        X[10, i, c] = X[0, i, c]
                        X[11, i, c] = X[1, i, c]
            else:
                f = 0.5 * h if stage < 3 else h
                for i in range(n):
                    for c in lanes:
                        K[8, i, c] = q[i, c] + f * K[stage - 1, i, c]
                        K[9, i, c] = qd[i, c] + f * K[4 + stage - 1, i, c]
                        X[10, i, c] = X[0, i, c] + f * X[2 + stage - 1, i, c]
                        X[11, i, c] = X[1, i, c] + f * X[6 + stage - 1, i, c]
            for i in range(n):
                for c in lanes:
                    X[12, i, c] = fr[o + i] * (X[10, i, c] - K[8, i, c]) \
                        + fr[o + n + i] * (X[11, i, c] - K[9, i, c])
                    K[10, i, c] = X[12, i, c] + (u[i, c] - ta[i, c])
            # the motor's torque (drive within its envelope, minus the spring's and the
            # friction that sticks) over its inertia
            for i in range(n):
                for c in lanes:
                    X[6 + stage, i, c] = stages.envelope_clip(
                        fr, n, i, ta[i, c], X[11, i, c]) - X[12, i, c]
            if stick != 0:
                _stick_stage(fr, n, stick, stage, h, X[11], X, XE_ROWS, X[6 + stage], lanes)
            for i in range(n):
                for c in lanes:
                    X[6 + stage, i, c] = X[6 + stage, i, c] / fr[o + 2 * n + i]
            plant(pa, mdh, n, K[8], K[9], K[10], K[4 + stage], Z, M, W, lanes, fr, pf)
            for i in range(n):
                for c in lanes:
                    K[stage, i, c] = K[9, i, c]
                    X[2 + stage, i, c] = X[11, i, c]
            if stage == 3:
                for i in range(n):
                    for c in lanes:
                        q[i, c] = q[i, c] + h / 6.0 * (K[0, i, c] + 2.0 * K[1, i, c]
                                                        + 2.0 * K[2, i, c] + K[3, i, c])
                        qd[i, c] = qd[i, c] + h / 6.0 * (K[4, i, c] + 2.0 * K[5, i, c]
                                                          + 2.0 * K[6, i, c] + K[7, i, c])
                        X[0, i, c] = X[0, i, c] + h / 6.0 * (X[2, i, c] + 2.0 * X[3, i, c]
                                                              + 2.0 * X[4, i, c] + X[5, i, c])
                        X[1, i, c] = X[1, i, c] + h / 6.0 * (X[6, i, c] + 2.0 * X[7, i, c]
                                                              + 2.0 * X[8, i, c] + X[9, i, c])
                if stick == 2:
                    _stick_update(X, XE_ROWS, h, n, lanes)

    rk4e.__qualname__ = rk4e.__name__ = name
    return register_jitable(error_model="numpy")(rk4e)


#: RK4 of the elastic-joint plant around an arm's dynamics (numpy and the plant unit)
_rk4_elastic = _make_rk4_elastic(_plant_rigid, "_rk4_elastic")
