"""The sampled-data loop (spec §3), in two executions of the same per-sample formulas.

* :func:`run_reference`: a Python loop over time, vectorised over the batch with numpy
  (every component an array of shape ``(B,)``); the readable oracle.
* :func:`run_fast`: a numba-compiled loop over *blocks* of ``W`` runs.  Inside a block the
  state is lane-major (structure of arrays, ``X[i, l]`` is component ``i`` of lane ``l``),
  and every stage of the sample (controller, each RK4 stage, metrics) is one loop over the
  lanes whose body is plain scalar arithmetic, so LLVM's loop vectoriser maps the lanes
  onto vector registers.  No libm call is left in those loops: the model's sin/cos are
  :func:`ltsmc._trig.sincos`, and a law whose options need ``tanh`` runs a separate,
  scalar, lane loop.  Compiled without ``fastmath``: every operation is the IEEE
  operation numpy performs, so the two engines give bit-identical trajectories, and a
  lane's result does not depend on which block, vector lane or thread computed it.

Order inside control sample k (t_k = k * control_dt): read q, qd (plus measurement noise,
when given: the controller sees only the measured values); reference at t_k; the
controller updates its memory and computes tau; the disturbance value covering t_k is
added; ``substeps`` classical RK4 steps integrate the plant to t_{k+1} with tau + d held.
Row k of the record holds the state at t_k and the torque applied over [t_k, t_{k+1}).

The fast engine also accumulates the step and chattering metrics of every run as it goes
(``ltsmc.metrics`` turns the accumulators into :class:`~ltsmc.metrics.StepMetrics`), so
metrics always come from full-rate samples, whatever is recorded.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
from numba.extending import register_jitable

from ._kernelcache import cache_base, kernel_cache
from ._validation import ParameterError
from .controllers.adaptive_smc import adaptive_smc_law
from .controllers.computed_torque import computed_torque_law
from .controllers.ltsmc import ltsmc_law
from .controllers.smc import smc_law
from .controllers.super_twisting import super_twisting_law
from .metrics_loop import (N_FACC, N_IACC, MetricArgs, accumulate, reset_lanes,
                           store_lanes)
from .models._puma560_formulas import forward_dynamics

LAW_IDS = {"computed-torque": 0, "smc": 1, "ltsmc": 2, "super-twisting": 3, "adaptive-smc": 4}
#: the law function compiled under each id: a controller runs in the fast engine only if
#: its class's ``law`` *is* this function (a subclass that overrides ``law`` but inherits
#: ``law_id`` must not run its parent's law)
LAW_FUNCTIONS = {0: computed_torque_law, 1: smc_law, 2: ltsmc_law, 3: super_twisting_law,
                 4: adaptive_smc_law}


class NotCompiledError(ParameterError):
    """The controller's law is not one the fast engine has compiled in."""

    def __init__(self, problem: str):
        super().__init__("engine", problem, show_value=False)


def fast_law_id(controller) -> int:
    """The compiled engine's id for ``controller``'s law.

    Raises :class:`NotCompiledError` (one line, naming the law and saying that the
    reference engine runs any Python law) when the class's ``law`` is not the function
    compiled under its ``law_id``: never a silent fallback, never a wrong law."""
    cls = type(controller)
    law = getattr(cls, "law", None)
    law_id = getattr(cls, "law_id", None)
    name = f"{cls.__module__}.{cls.__qualname__}"
    if law_id in LAW_FUNCTIONS and LAW_FUNCTIONS[law_id] is law:
        return law_id
    if law_id in LAW_FUNCTIONS:
        why = (f"its law_id {law_id} is {LAW_FUNCTIONS[law_id].__name__}, but its law is "
               f"{getattr(law, '__name__', law)!s}")
    elif law_id is None:
        why = "it has no law_id"
    else:
        why = f"law_id {law_id!r} is not a compiled law (0..{max(LAW_FUNCTIONS)})"
    raise NotCompiledError(f"the law of {name} is not compiled into the fast engine "
                           f"({why}); engine \"reference\" (--engine reference) runs any "
                           "Python law")
N_OPTIONS = 5          # options tuples are padded to this length (one kernel signature)
LANES = 64             # runs per block (measured: 16 ns per lane-evaluation from 32 up)



@register_jitable(error_model="numpy")
def actuate(mode, C, A, lim, step, alpha, first, l):
    """The applied torque ``A[:, l]`` from the command ``C[:, l]`` (``ltsmc.actuators``):
    rate limit, saturation, lag, each only when its bit is in ``mode``; ``A`` holds the
    previous applied torque on entry (when ``first``, the first command, saturated).  Lane
    ``l`` is an int in the compiled engine and ``slice(None)`` in numpy; one row of ``C``
    per joint."""
    for i in range(C.shape[0]):
        c = C[i, l]
        prev = A[i, l]
        if first:                    # the drive holds the first command (within its limit)
            prev = np.minimum(np.maximum(c, -lim[i]), lim[i]) if mode & 1 else c
        r = c
        if mode & 2:
            r = prev + np.minimum(np.maximum(c - prev, -step[i]), step[i])
        if mode & 1:
            r = np.minimum(np.maximum(r, -lim[i]), lim[i])
        if mode & 4:
            r = prev + alpha[i] * (r - prev)
        A[i, l] = r


@register_jitable(error_model="numpy")
def check_lanes(q, qd, n, qmax, qdmax, alive, fail, b0, k, nl):
    """After sample ``k``: mark every live lane of ``0..nl-1`` dead whose first of ``n``
    joints has a non-finite or out-of-bounds position or speed (``q[i, l]``, ``qd[i, l]``
    beyond ``qmax`` / ``qdmax``), with ``(k + 1, joint)`` in ``fail[b0 + l]`` (both
    kernels); return how many lanes died."""
    dead = 0
    for l in range(nl):
        if alive[l]:
            for i in range(n):
                if not (abs(q[i, l]) <= qmax and abs(qd[i, l]) <= qdmax):
                    fail[b0 + l, 0] = k + 1
                    fail[b0 + l, 1] = i
                    alive[l] = False
                    dead += 1
                    break
    return dead


@register_jitable(error_model="numpy")
def record_lane(Q, QD, TAU, D, TAUC, DG, b, row, kd, q, qd, u, cmd, dg, noise, n, rec_cmd,
                l):
    """Row ``row`` of run ``b``'s record from lane ``l`` (both kernels): state ``q, qd``,
    applied torque ``u``, the disturbance ``noise[b, kd]``, the command ``cmd`` (when
    ``rec_cmd``) and the diagnostics ``dg``."""
    for i in range(n):
        Q[b, row, i] = q[i, l]
        QD[b, row, i] = qd[i, l]
        TAU[b, row, i] = u[i, l]
        D[b, row, i] = noise[b, kd, i]
        if rec_cmd:
            TAUC[b, row, i] = cmd[i, l]
    for j in range(DG.shape[2]):
        DG[b, row, j] = dg[j, l]


# ------------------------------------------------------------------ numpy reference path
_accel = forward_dynamics


@register_jitable(error_model="numpy")
def friction_torque(fr, i, v):
    """Joint ``i``'s friction ``B v + Tc tanh(v / v_c)`` (``ltsmc.friction``)."""
    return fr[1 + i] * v + fr[4 + i] * np.tanh(v / fr[7])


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
    (numpy, and the bench's one-run-at-a-time limit loop; the engine's lanes run the same
    operations in :func:`_rk4_lanes`); ``fr`` the friction vector (``ltsmc.friction``)."""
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
    from .friction import NO_FRICTION
    fr = NO_FRICTION if fr is None else fr
    x0, x1, x2, v0, v1, v2 = q[0], q[1], q[2], qd[0], qd[1], qd[2]
    for _ in range(substeps):
        x0, x1, x2, v0, v1, v2 = rk4_step(p, ..., x0, x1, x2, v0, v1, v2, u0, u1, u2, h, fr)
    q[0], q[1], q[2] = x0, x1, x2
    qd[0], qd[1], qd[2] = v0, v1, v2


# ------------------------------------------------------------------ compiled lane blocks
@register_jitable(error_model="numpy")
def _control_lanes(law_id, o, tanh, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, nl):
    """The controller on lanes 0..nl-1.  The branches on ``law_id`` and ``tanh`` sit
    outside the lane loops; ``allow_tanh`` is a constant in each loop."""
    if law_id == 0:
        for l in range(nl):
            computed_torque_law(o, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, l, False)
    elif law_id == 1:
        if tanh:
            for l in range(nl):
                smc_law(o, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, l, True)
        else:
            for l in range(nl):
                smc_law(o, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, l, False)
    elif law_id == 2:
        if tanh:
            for l in range(nl):
                ltsmc_law(o, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, l, True)
        else:
            for l in range(nl):
                ltsmc_law(o, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, l, False)
    elif law_id == 3:
        for l in range(nl):
            super_twisting_law(o, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, l, False)
    else:
        for l in range(nl):
            adaptive_smc_law(o, G, PH, dt, QM, QDM, r, rd, rdd, ST, SN, TAU, DG, l, False)


@register_jitable(error_model="numpy")
def _dynamics_lanes(P, Y1, Y2, W0, W1, W2, U0, U1, U2, A0, A1, A2, nl):
    """Forward dynamics of every lane (1-D rows: the form LLVM vectorises reliably)."""
    for l in range(nl):
        A0[l], A1[l], A2[l] = forward_dynamics(P, l, Y1[l], Y2[l], W0[l], W1[l], W2[l],
                                               U0[l], U1[l], U2[l])


@register_jitable(error_model="numpy")
def _rk4_lanes(P, X, U, h, A, KW, Y, fr, FU, nl):
    """One RK4 step of every lane, the same operations in the same order as
    :func:`rk4_step`; stage s evaluates the dynamics in one loop over the lanes.  With
    friction (``fr[0]``) the stage's input ``U - F(v)`` is formed in ``FU`` first (a
    separate loop: ``tanh`` is a libm call, which would keep the dynamics loop scalar)."""
    fric = fr[0] != 0.0
    hh = 0.5 * h
    for i in range(3):
        for l in range(nl):
            KW[0, i, l] = X[3 + i, l]
    for l in range(nl):
        Y[0, l] = X[1, l]
        Y[1, l] = X[2, l]
    for s in range(4):
        if s > 0:
            c = hh if s < 3 else h
            for l in range(nl):
                Y[0, l] = X[1, l] + c * KW[s - 1, 1, l]
                Y[1, l] = X[2, l] + c * KW[s - 1, 2, l]
            for i in range(3):
                for l in range(nl):
                    KW[s, i, l] = X[3 + i, l] + c * A[s - 1, i, l]
        if fric:
            for i in range(3):
                for l in range(nl):
                    FU[i, l] = U[i, l] - friction_torque(fr, i, KW[s, i, l])
            _dynamics_lanes(P, Y[0], Y[1], KW[s, 0], KW[s, 1], KW[s, 2], FU[0], FU[1], FU[2],
                            A[s, 0], A[s, 1], A[s, 2], nl)
        else:
            _dynamics_lanes(P, Y[0], Y[1], KW[s, 0], KW[s, 1], KW[s, 2], U[0], U[1], U[2],
                            A[s, 0], A[s, 1], A[s, 2], nl)
    h6 = h / 6.0
    for i in range(3):
        for l in range(nl):
            X[i, l] = X[i, l] + h6 * (X[3 + i, l] + 2.0 * KW[1, i, l] + 2.0 * KW[2, i, l]
                                      + KW[3, i, l])
            X[3 + i, l] = X[3 + i, l] + h6 * (A[0, i, l] + 2.0 * A[1, i, l]
                                              + 2.0 * A[2, i, l] + A[3, i, l])


def _block_loop_py(law_id, o, tanh, G, ph, P, R, RD, RDD, noise, meas, ratio, dt, substeps,
                   rec_every, q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail,
                   act_mode, act_lim, act_step, act_alpha, TAUC, fric,
                   mk, my0, mdy, k_last, s_off, eta_off, phi, use_phi, FACC, IACC,
                   TAUF, tauf_lo, lo, hi):
    """Runs lo..hi-1 in blocks of ``LANES``: simulate, record, accumulate metrics.

    One compiled kernel holds every law (the branch on ``law_id`` sits outside the lane
    loops).  Compiling one kernel per law (``numba.literally``) was tried: each took as
    long as this one, so the test suite and a first ``ltsmc reproduce`` paid several times
    over for no run-time gain."""
    n_samples = R.shape[0]
    n_meas = meas.shape[1]
    n_g = G.shape[1]
    n_p = P.shape[1]
    n_st = st0.shape[1]
    n_dg = DG.shape[2]
    n_dgw = max(n_dg, 1)
    W = LANES
    h = dt / substeps
    record = rec_every > 0
    keep_tau = TAUF.shape[0] > 0
    # lane-major block buffers
    Gb = np.empty((n_g, W))
    PHIb = np.empty((3, W))              # each lane's boundary layer (reaching time)
    PH = np.empty((ph.shape[0], W))
    Pb = np.empty((n_p, W))
    X = np.empty((6, W))
    XQ, XQD = X[:3], X[3:]               # views of the positions and speeds
    QM = np.empty((3, W))
    QDM = np.empty((3, W))
    U = np.empty((3, W))
    Tb = np.empty((3, W))
    TA = np.empty((3, W))                # applied torque (after the actuator)
    FU = np.empty((3, W))                # plant input minus friction, per RK4 stage
    rec_cmd = TAUC.shape[1] > 0
    sat_on = (act_mode & 1) != 0
    ST = np.zeros((max(n_st, 1), W))     # controller state in, and out (swapped)
    SN = np.zeros((max(n_st, 1), W))
    DGb = np.zeros((n_dgw, W))
    A = np.empty((4, 3, W))
    KW = np.empty((4, 3, W))
    Y = np.empty((2, W))
    FA = np.empty((N_FACC, 3, W))
    IA = np.empty((N_IACC, 3, W), dtype=np.int64)
    alive = np.empty(W, dtype=np.bool_)
    for j in range(ph.shape[0]):
        for l in range(W):
            PH[j, l] = ph[j]
    for b0 in range(lo, hi, W):
        nl = min(W, hi - b0)
        for l in range(nl):
            b = b0 + l
            gb = b if G.shape[0] > 1 else 0
            pb = b if P.shape[0] > 1 else 0
            for j in range(n_g):
                Gb[j, l] = G[gb, j]
            fb = b if phi.shape[0] > 1 else 0
            for j in range(3):
                PHIb[j, l] = phi[fb, j]
            for j in range(n_p):
                Pb[j, l] = P[pb, j]
            for i in range(3):
                X[i, l] = q0[b, i]
                X[3 + i, l] = qd0[b, i]
            for j in range(n_st):
                ST[j, l] = st0[b, j]
            alive[l] = True
        reset_lanes(FA, IA, 3, nl)
        n_alive = nl
        for k in range(n_samples):
            km = k if n_meas > 1 else 0
            for i in range(3):
                for l in range(nl):
                    QM[i, l] = X[i, l] + meas[b0 + l, km, i]
                    QDM[i, l] = X[3 + i, l] + meas[b0 + l, km, 3 + i]
            _control_lanes(law_id, o, tanh, Gb, PH, dt, QM, QDM, R[k], RD[k], RDD[k], ST,
                           SN, Tb, DGb, nl)
            ST, SN = SN, ST
            if act_mode != 0:
                for l in range(nl):
                    actuate(act_mode, Tb, TA, act_lim, act_step, act_alpha, k == 0, l)
                TU = TA
            else:
                TU = Tb
            kd = k // ratio
            for i in range(3):
                for l in range(nl):
                    U[i, l] = TU[i, l] + noise[b0 + l, kd, i]
            if record and k % rec_every == 0:
                row = k // rec_every
                for l in range(nl):
                    if alive[l]:
                        record_lane(Q, QD, TAU, D, TAUC, DG, b0 + l, row, kd, XQ, XQD, TU, Tb,
                                    DGb, noise, 3, rec_cmd, l)
            if keep_tau:
                for i in range(3):
                    for l in range(nl):
                        TAUF[k, i, b0 + l - tauf_lo] = TU[i, l]
            accumulate(k, X, R, TU, DGb, FA, IA, mk, my0, mdy, k_last, n_samples, s_off,
                       eta_off, PHIb, use_phi, Tb, act_lim, sat_on, 3, nl)
            if k == n_samples - 1:
                break
            for _ in range(substeps):
                _rk4_lanes(Pb, X, U, h, A, KW, Y, fric, FU, nl)
            n_alive -= check_lanes(XQ, XQD, 3, qmax, qdmax, alive, fail, b0, k, nl)
            if n_alive == 0:
                break
        store_lanes(FACC, IACC, FA, IA, b0, 3, nl)


# LLVM settings for compiling the kernel: inline the formulas into the lane loops (numba's
# default threshold leaves forward_dynamics a call, which blocks vectorisation), and allow
# the vectoriser enough run-time alias checks for the block buffers.  They are set only
# while the kernel compiles and put back afterwards.
_LLVM_OPTIONS = ("-inline-threshold=20000", "-runtime-memory-check-threshold=1024",
                 "-memory-check-merge-threshold=1024",
                 "-pragma-vectorize-memory-check-threshold=1024",
                 "-vectorize-memory-check-threshold=1024")
_LLVM_DEFAULTS = ("-inline-threshold=250", "-runtime-memory-check-threshold=8",
                  "-memory-check-merge-threshold=100",
                  "-pragma-vectorize-memory-check-threshold=128",
                  "-vectorize-memory-check-threshold=128")


def _kernel_digest() -> str:
    """Hash of every source file the compiled kernel is built from, and its LLVM options."""
    root = Path(__file__).resolve().parent
    # (arms/_rbd.py is not here: only the laws' n-joint functions call it, and they are
    # compiled into engine_arm's kernels, not this one)
    files = [root / "engine.py", root / "metrics_loop.py", root / "_trig.py", root / "models" / "_puma560_formulas.py",
             *sorted((root / "controllers").glob("*.py"))]
    h = hashlib.sha1(numba.__version__.encode())
    h.update(" ".join(_LLVM_OPTIONS).encode())
    for f in files:
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def numba_cache_dir() -> str:
    """Folder of the compiled kernel's disk cache (keyed by :func:`_kernel_digest`)."""
    return os.path.join(cache_base(), f"numba-{_kernel_digest()}")


with kernel_cache(numba_cache_dir()):
    _block_loop = numba.njit(cache=True, nogil=True, error_model="numpy")(_block_loop_py)

_compiled: set = set()


def compile_for(dispatcher, args: tuple) -> None:
    """Compile ``dispatcher`` for the types of ``args`` (or load it from the disk cache)
    under :data:`_LLVM_OPTIONS`, once per process."""
    key = (id(dispatcher), tuple(numba.typeof(a) for a in args))
    if key in _compiled:
        return
    import llvmlite.binding as llvm
    for opt in _LLVM_OPTIONS:
        llvm.set_option("ltsmc", opt)
    try:
        dispatcher.compile(key[1])
    finally:
        for opt in _LLVM_DEFAULTS:
            llvm.set_option("ltsmc", opt)
    _compiled.add(key)


def _ensure_compiled(args: tuple) -> None:
    compile_for(_block_loop, args)


class LoopArgs(NamedTuple):
    """Everything the loop needs, in the order of :func:`run_reference`'s arguments."""

    o: tuple               # options of the law, padded to N_OPTIONS ints
    G: np.ndarray          # gains (1 or B, n_gains)
    ph: np.ndarray         # nominal params (n_params,)
    P: np.ndarray          # plant params (1 or B, n_params)
    R: np.ndarray          # reference (n_samples, 3), and its derivatives:
    RD: np.ndarray
    RDD: np.ndarray
    noise: np.ndarray      # held disturbance (B, n_held, 3)
    meas: np.ndarray       # measurement noise on (q, qd) seen by the controller (B, 1 or n, 6)
    ratio: int
    dt: float
    substeps: int
    rec_every: int         # 0: record nothing
    q0: np.ndarray         # (B, 3)
    qd0: np.ndarray        # (B, 3)
    st0: np.ndarray        # (B, n_state)
    qmax: float
    qdmax: float
    Q: np.ndarray          # outputs (B, n_rec, 3) ...
    QD: np.ndarray
    TAU: np.ndarray
    D: np.ndarray
    DG: np.ndarray         # (B, n_rec, n_diag)
    fail: np.ndarray       # (B, 2)
    act_mode: int          # actuator stages present (ltsmc.actuators: SAT | RATE | LAG)
    act_lim: np.ndarray    # (3,) torque limit, N m
    act_step: np.ndarray   # (3,) largest change per sample, N m
    act_alpha: np.ndarray  # (3,) lag factor 1 - exp(-dt / T)
    TAUC: np.ndarray       # (B, n_rec or 0, 3) recorded command (empty without actuator)
    fric: np.ndarray       # (8,) plant friction (ltsmc.friction: on, B, Tc, v_c)


def run_fast(law_id: int, tanh: bool, args: LoopArgs, margs: MetricArgs,
             chunks: list[tuple[int, int]], keep_tau: bool = False, threads: int = 1,
             on_done=None) -> None:
    """Compiled execution of the loop for the law ``law_id`` (see ``LAW_IDS``).

    ``chunks`` are ``(lo, hi)`` run ranges covering the batch, simulated on ``threads``
    threads (the kernel releases the GIL).  With ``keep_tau`` each chunk writes its
    full-rate controller torque to a buffer of shape ``(n_samples, 3, hi - lo)`` that
    lives only while the chunk is processed; ``on_done(lo, hi, buffer)`` is called after
    each chunk (e.g. to compute spectra).  Runs are independent and every lane computes
    the same IEEE operations, so the result does not depend on chunks or threads."""
    if law_id not in LAW_FUNCTIONS:
        raise NotCompiledError(f"unknown law id {law_id!r}")
    n_samples = args.R.shape[0]
    empty = np.empty((0, 0, 3))

    def one(lo: int, hi: int) -> None:
        tauf = np.empty((n_samples, 3, hi - lo)) if keep_tau else empty
        _block_loop(law_id, args.o, tanh, *args[1:], *margs, tauf, lo, lo, hi)
        if on_done is not None:
            on_done(lo, hi, tauf)

    if not chunks:
        return
    _ensure_compiled((law_id, args.o, tanh, *args[1:], *margs, empty, 0, 0, 0))
    run_chunks(one, chunks, threads)


def run_chunks(one, chunks: list[tuple[int, int]], threads: int) -> None:
    """``one(lo, hi)`` for every chunk of runs, on up to ``threads`` threads (the kernels
    release the GIL); the first error raised in a chunk is raised here."""
    threads = max(1, min(int(threads), len(chunks)))
    if threads == 1:
        for lo, hi in chunks:
            one(lo, hi)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(threads) as pool:
        for f in [pool.submit(one, lo, hi) for lo, hi in chunks]:
            f.result()


def chunks_for(n_runs: int, threads: int, keep_tau: bool, size: int) -> list[tuple[int, int]]:
    """Run ranges for :func:`run_chunks`: chunks of ``size`` runs when each keeps a
    full-rate torque buffer (``keep_tau``), else one range of whole blocks of
    :data:`LANES` per thread."""
    if keep_tau:
        return [(lo, min(n_runs, lo + size)) for lo in range(0, n_runs, size)]
    n_blocks = -(-n_runs // LANES)
    per = -(-n_blocks // max(1, int(threads))) * LANES
    return [(lo, min(n_runs, lo + per)) for lo in range(0, n_runs, per)]


def run_reference(law, o, G, ph, P, R, RD, RDD, noise, meas, ratio, dt, substeps, rec_every,
                  q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, act_mode=0,
                  act_lim=None, act_step=None, act_alpha=None, TAUC=None,
                  fric=None) -> None:
    """Reference execution: Python loop over time, numpy over the batch.

    ``law`` is the controller's law function (plain Python; any law written on lane-major
    components works here, registered or not).  Arrays: gains ``G (1 or B, n_gains)``,
    nominal params ``ph (n_params,)``, plant params ``P (1 or B, n_params)``, reference
    ``R, RD, RDD (n_samples, 3)``, held disturbance ``noise (B, n_held, 3)`` (value
    ``k // ratio`` covers sample k), measurement noise ``meas (B, 1 or n_samples, 6)``
    added to (q, qd) before the controller sees them, initial ``q0, qd0 (B, 3)`` and
    ``st0 (B, n_state)``; outputs ``Q, QD, TAU, D (B, n_rec, 3)``, ``DG (B, n_rec,
    n_diag)`` filled every ``rec_every`` samples; ``fail (B, 2)`` receives ``(sample
    index, joint)`` of the first non-finite or out-of-bounds state, else -1.
    """
    h = dt / substeps
    p = P.T if P.shape[0] > 1 else P[0]

    def advance(q, qd, u):
        integrate(p, q, qd, u[0], u[1], u[2], h, substeps, fric)

    reference_loop(law, o, G, ph[:, None], 3, R, RD, RDD, noise, meas, ratio, dt, rec_every,
                   q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, advance,
                   (act_mode, act_lim, act_step, act_alpha), TAUC)


def reference_loop(law, o, G, nominal, n, R, RD, RDD, noise, meas, ratio, dt, rec_every, q0,
                   qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, advance,
                   act=(0, None, None, None), TAUC=None) -> None:
    """The sampled-data loop of the reference engines (the PUMA's :func:`run_reference` and
    ``engine_arm.run_reference``): Python over time, numpy over the batch, ``n`` joints.

    ``nominal`` is what the law receives as its model argument; ``advance(q, qd, u)``
    integrates the plant over one sample with the torque ``u`` (applied torque plus
    disturbance) held, updating ``q, qd (n, B)`` in place; ``act`` the actuator
    ``(mode, limit, step, alpha)`` (``actuate``).  Outputs as :func:`run_reference`."""
    act_mode, act_lim, act_step, act_alpha = act
    n_runs = q0.shape[0]
    n_samples = R.shape[0]
    g = G.T
    q = q0.T.copy()
    qd = qd0.T.copy()
    st = st0.T.copy()
    tau = np.empty((n, n_runs))
    applied = np.empty((n, n_runs))
    rec_cmd = TAUC is not None and TAUC.shape[1] > 0
    dg = np.empty((DG.shape[2], n_runs))
    alive = np.ones(n_runs, dtype=bool)
    n_meas = meas.shape[1]
    lanes = slice(None)
    for k in range(n_samples):
        m = meas[:, k if n_meas > 1 else 0, :].T
        sn = st.copy()
        law(o, g, nominal, dt, q + m[:n], qd + m[n:], R[k], RD[k], RDD[k], st, sn, tau, dg,
            lanes, True)
        st = sn
        if act_mode:
            actuate(act_mode, tau, applied, act_lim, act_step, act_alpha, k == 0, lanes)
            u = applied
        else:
            u = tau
        d = noise[:, k // ratio, :].T
        if rec_every > 0 and k % rec_every == 0:
            row = k // rec_every
            Q[alive, row] = q.T[alive]
            QD[alive, row] = qd.T[alive]
            TAU[alive, row] = u.T[alive]
            D[alive, row] = d.T[alive]
            DG[alive, row] = dg.T[alive]
            if rec_cmd:
                TAUC[alive, row] = tau.T[alive]
        if k == n_samples - 1:
            break
        advance(q, qd, u + d)
        with np.errstate(invalid="ignore"):
            ok = (np.abs(q) <= qmax) & (np.abs(qd) <= qdmax)
        newly = alive & ~ok.all(axis=0)
        if newly.any():
            for b in np.flatnonzero(newly):
                fail[b, 0] = k + 1
                fail[b, 1] = int(np.flatnonzero(~ok[:, b])[0])
            alive &= ~newly
            if not alive.any():
                break
