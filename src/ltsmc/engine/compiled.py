"""The sampled-data loop (spec §3), the one engine of every arm and every law.

Order of operations as described in :mod:`ltsmc.engine.stages` (measure, reference, control law,
held disturbance, ``substeps`` RK4 steps of the plant).  The plant and the controller's
nominal model come from one of two dynamics providers, chosen by the model's ``kind``: the
rigid-body kernels of :mod:`ltsmc.arms._rbd` (RNEA, CRBA, Cholesky) for an arm, or the
paper's explicit PUMA formulas (:mod:`ltsmc.models._puma560_formulas`, ``EXPLICIT``).
Every law, shipped or a user's, is a function of the law interface
(:mod:`ltsmc.controllers.interface`).

* :func:`run_reference`: a Python loop over time, numpy over the batch (the oracle; any
  Python law runs here).
* the block loop (:func:`_make_core_loop`), compiled by numba and run by
  :func:`ltsmc.engine.kernels.run_fast`: runs in blocks of lanes, as the core of the split
  engine (one per arm shape and width; the plant's RK4 step, the law and the model's
  operations are units of their own, :mod:`ltsmc.controllers.buffer`) or as one law's fused kernel
  (:func:`ltsmc.engine.build.kernel_for`); the laws', the models' and the plant's loops
  over lanes are vectorised by LLVM.

Both fill the same output arrays; they agree to the last bit except where libm's and
numpy's ``tanh`` differ (friction, tanh switching).
"""

from __future__ import annotations

import numba
import numpy as np
from numba.extending import register_jitable

from . import stages
from . import blocks
from . import numpy_loop
from ..controllers import buffer
from . import metrics_loop as ML
from ..arms import _rbd as R
from .providers import XE_ROWS, _rk4, _rk4_elastic, _rk4_explicit, _rk4_rigid
from ..controllers import interface as li
from ..controllers import registry
from ..controllers._sliding import EXPLICIT

# This module's loops are compiled (numba.njit, by ltsmc.engine.kernels): its text names njit so
# that the kernels' cache key (util.kernelcache.source_digest) covers it.

__all__ = ["run_reference", "is_shipped", "LANES"]

def is_shipped(controller) -> bool:
    """Whether the controller's n-joint law is a shipped law's own (ltsmc's entry points,
    :func:`ltsmc.controllers.registry.shipped`, not overridden): shipped laws declare
    whether their options reach tanh, a user's law is probed."""
    law_n = getattr(type(controller), "law_n", None)
    return law_n is not None and any(law_n is getattr(cls, "law_n", None)
                                     for cls in registry.shipped().values())


def run_reference(law, o, G, nm, P, mdh, n, R_, RD, RDD, noise, meas, ratio, dt, substeps,
                  rec_every, q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, act_mode,
                  act_lim, act_step, act_alpha, act_vmax, sens_mode, sens_step, sens_par,
                  delay, TAUC, fr, xe0) -> None:
    """Reference execution for an n-joint arm: Python over time, numpy over the batch.

    The loop is :func:`ltsmc.engine.numpy_loop.reference_loop`; ``nm`` the nominal-model tuple
    (:func:`nominal`, lanes = B), ``P (1 or B, n_params)`` the plant's arm parameters, ``mdh`` its DH convention; the actuator ``act_*`` (``stages.actuate``,
    ``act_mode`` 0: ideal) with the command recorded in ``TAUC (B, n_rec or 0, n)``; the
    sensor ``sens_*`` and ``delay`` (``stages.sense``, ``stages.delay_command``; mode 0 and
    delay 0: exact, immediate);
    ``fr`` the joint friction of the explicit PUMA plant (``ltsmc.plant.friction``), then
    the motor envelope, the friction that sticks and the transmission when there are;
    ``xe0 (B, rows n)`` the start of the plant's extra state, rows of ``n``: an elastic
    plant's motors (``providers.XE_ROWS`` rows, ``ltsmc.plant.transmission``), then LuGre's
    bristles (``providers.ZB_ROWS``); ``(B, 0)`` for neither."""
    n_runs = q0.shape[0]
    h = dt / substeps
    pa = np.ascontiguousarray(np.broadcast_to(P.T, (P.shape[1], n_runs)))
    K = np.zeros((11, n, n_runs))
    W = np.zeros((R.NW, n, n_runs))
    M = np.zeros((n, n, n_runs))
    Z = np.zeros((n, n_runs))

    pf = li.friction_flag(mdh, P, n, fr)
    motor = None
    elastic = xe0.shape[1] >= XE_ROWS * n
    stick = stages.stick_code(fr, n, elastic)
    # the plant's extra state (the motors, then LuGre's bristles), rows of n joints
    X = np.ascontiguousarray(xe0.T.reshape((-1, n, n_runs))) if xe0.shape[1] else \
        np.zeros((1, n, n_runs))
    lanes = numpy_loop.numpy_lanes(n_runs)
    if elastic:
        motor = (X[0], X[1])

        def advance(q, qd, u, ta):
            _rk4_elastic(pa, mdh, n, q, qd, u, ta, h, substeps, K, W, M, Z, lanes,
                         fr, pf, X, stick)
    else:
        def advance(q, qd, u, ta):
            _rk4(pa, mdh, n, q, qd, u, ta, h, substeps, K, W, M, Z, lanes, fr, pf,
                 X, stick)

    numpy_loop.reference_loop(law, o, G, nm, n, R_, RD, RDD, noise, meas, ratio, dt,
                              rec_every, q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail,
                              advance, (act_mode, act_lim, act_step, act_alpha, act_vmax),
                              TAUC, (sens_mode, sens_step, sens_par, delay), fr, motor)


LANES = blocks.LANES   # runs per block of the arm kernel (lanes of the block buffer)


def _make_core_loop(n: int, mdh: int, n_pa: int, n_ph: int, plant_fric: float,
                    width: int = LANES, law_body=None, name: str = "core"):
    """The block loop of the engine for an arm shape and block ``width``: the core of the
    split engine (:mod:`ltsmc.controllers.buffer`), which calls the law at every sample through the
    address ``law`` (a law unit, :func:`ltsmc.engine.build.law_unit`) with the ops unit's
    address ``ops``, whatever the law, and the plant unit at ``plant`` for the step with
    the plant's friction flag ``pfric`` (1.0 or 0.0, a run-time argument: one plant unit
    serves an arm with and without friction; ``mdh`` and ``plant_fric`` unused); or, given
    ``law_body``
    (``engine.build._law_body`` of one law, its model inline), the fused kernel of that law
    (its plant inline too), which calls it directly.  ``name`` names the generated
    step function (see ``engine.build.kernel_for``).

    Runs go in blocks of ``width`` lanes, lane-major: every per-run quantity of a block
    (parameters, gains, state, torques, the RK4 stages, the models' work rows) is a row
    of one block buffer whose width and core row offsets are compile-time constants
    (:func:`ltsmc.controllers.buffer.core_layout`), so the loops over lanes, the innermost loops of
    every stage (``_rbd``, :func:`_rk4`), have affine, provably disjoint accesses and LLVM
    vectorises them across runs.  The law's gains, state, new state and diagnostics follow
    the core's rows, sized at run time by ``G``, ``st0`` and ``DG``."""
    if law_body is None:
        def step(law, ws, pr, prd, prdd, dt, o0, o1, o2, o3, o4, diag, ops):
            buffer.call_void(law, (ws, pr, prd, prdd, dt, o0, o1, o2, o3, o4, diag, ops))
    else:
        def step(law, ws, pr, prd, prdd, dt, o0, o1, o2, o3, o4, diag, ops):
            law_body(ws, pr, prd, prdd, dt, o0, o1, o2, o3, o4, diag, ops)
    step.__qualname__ = step.__name__ = f"step_{name}"
    step = register_jitable(error_model="numpy")(step)
    from ..arms._rbd import NW
    lay = buffer.core_layout(n, n_pa, n_ph)
    mo = buffer.ops_rows(n, n_ph)
    o_x, o_mo, o_k, o_pw, o_pa, rows = 0, lay.o_mo, lay.o_k, lay.o_pw, lay.o_pa, lay.rows
    o_pn = o_mo + mo[0]
    LW = int(width)
    # the split core calls its plant unit (an address, ``plant``) once per sample for the
    # whole RK4 step, so that the plant's dynamics compile beside the core; the fused
    # kernel inlines them
    if law_body is None:
        def advance(plant, pfric, ws, fra, xea, pa, q, qd, u, ta, h, substeps, K, Wp, Mp,
                    Zp, lanes, fr):
            buffer.call_void(plant, (ws, fra, xea, h, substeps, fr.shape[0], pfric))
    else:
        rk4 = _rk4_explicit if mdh == EXPLICIT else _rk4_rigid

        def advance(plant, pfric, ws, fra, xea, pa, q, qd, u, ta, h, substeps, K, Wp, Mp,
                    Zp, lanes, fr):
            rk4(pa, mdh, n, q, qd, u, ta, h, substeps, K, Wp, Mp, Zp, lanes, fr, plant_fric,
                K, 0)
    advance.__qualname__ = advance.__name__ = f"advance_{name}"
    advance = register_jitable(error_model="numpy")(advance)

    def core_loop(o, G, ph, P, R_, RD, RDD, noise, meas, ratio, dt,
                  substeps, rec_every, q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail,
                  act_mode, act_lim, act_step, act_alpha, act_vmax, sens_mode, sens_step,
                  sens_par, delay, TAUC, fr, xe0, mk, my0, mdy, k_last,
                  s_off, eta_off, phi, use_phi, FACC, IACC, TAUF, tauf_lo, lo, hi, law,
                  ops, plant, pfric):
        """Runs ``lo..hi-1`` in blocks: simulate, record every ``rec_every`` samples (0:
        nothing), accumulate the metrics (``metrics_loop``) into ``FACC, IACC``, and,
        when ``TAUF`` is not empty, keep the full-rate applied torque of runs
        ``tauf_lo..`` in ``TAUF (n_samples, n, runs)``; the law called through ``law``
        (split) or inline (fused), the plant unit at ``plant`` with the friction flag
        ``pfric`` (split; the fused kernel's is ``plant_fric``).  ``xe0 (runs, rows
        n)``: the start of the plant's extra state (an elastic plant's motors, LuGre's
        bristles: ``run_reference``; ``(runs, 0)``: none), rows the plant unit advances;
        with motors the envelope reads their speed, a motor-side encoder their angle."""
        n_samples = R_.shape[0]
        h = dt / substeps
        n_meas = meas.shape[1]
        rec_cmd = TAUC.shape[1] > 0
        sat_on = (act_mode & 1) != 0
        keep_tau = TAUF.shape[0] > 0
        env = fr.shape[0] > stages.ENV       # a motor envelope (ltsmc.plant.actuators)
        n_g, n_st, n_dg = G.shape[1], st0.shape[1], DG.shape[2]
        ns, nd = max(n_st, 1), max(n_dg, 1)
        o_g = rows
        o_st = o_g + n_g
        o_sn = o_st + ns
        o_dg = o_sn + ns
        FA = np.zeros((ML.N_FACC, n, LW))
        IA = np.zeros((ML.N_IACC, n, LW), dtype=np.int64)
        PHIb = np.zeros((n, LW))
        WSall = np.zeros((o_dg + nd, LW))
        ws = buffer.addr_of(WSall)
        WS = numba.carray(buffer.as_ptr(ws), (rows, LW))    # the core's rows, fixed shape
        pa = WS[o_pa:o_pa + n_pa]
        pn = WS[o_pn:o_pn + n_ph]
        q = WS[o_x:o_x + n]
        qd = WS[o_x + n:o_x + 2 * n]
        qm = WS[o_x + 2 * n:o_x + 3 * n]
        qdm = WS[o_x + 3 * n:o_x + 4 * n]
        tau = WS[o_x + 4 * n:o_x + 5 * n]
        ta = WS[o_x + 5 * n:o_x + 6 * n]
        u = WS[o_x + 6 * n:o_x + 7 * n]
        TC = WS[o_x + 7 * n:o_x + 8 * n]
        LIM = WS[o_x + 8 * n:o_x + 9 * n]      # the drive's limit, as the law sees it
        SAT = WS[o_x + 9 * n:o_x + 10 * n]     # what the drive cut (Context.sat)
        QDDM = WS[o_x + 10 * n:o_x + 11 * n]   # the measured acceleration (Context.qdd)
        EA = WS[o_x + 11 * n:o_x + 12 * n]     # the envelope's torque at t_k (Context.ta)
        K = WS[o_k:o_k + 11 * n].reshape((11, n, LW))
        Wp = WS[o_pw:o_pw + NW * n].reshape((NW, n, LW))
        Mp = WS[o_pw + NW * n:o_pw + NW * n + n * n].reshape((n, n, LW))
        Zp = WS[o_pw + NW * n + n * n:o_pa]
        fra = buffer.addr_of(fr)
        n_x = xe0.shape[1]                  # the plant's extra state (0: none)
        XE = np.zeros((n_x if n_x > 0 else 1, LW))
        xea = buffer.addr_of(XE)
        elastic = n_x >= XE_ROWS * n          # its motors first, LuGre's bristles after
        TH = XE[0:n] if elastic else q       # the motors (theta, theta') or the links
        THD = XE[n:2 * n] if elastic else qd
        motor_side = (sens_mode & 32) != 0   # sensors.MOTOR: the encoder on the motor
        SQ = TH if motor_side else q
        SQD = THD if motor_side else qd
        g = WSall[o_g:o_g + n_g]
        st = WSall[o_st:o_st + ns]
        sn = WSall[o_sn:o_sn + ns]
        dg = WSall[o_dg:o_dg + nd]
        alive = np.zeros(LW, dtype=np.bool_)
        ns_ = n if sens_mode != 0 else 0
        NZ = np.zeros((2 * ns_, LW))
        QP = np.zeros((ns_, LW))
        VF = np.zeros((4 * ns_, LW))
        DB = np.zeros((delay + 1 if delay > 0 else 0, n, LW))
        o0, o1, o2, o3, o4 = o
        pr = buffer.addr_of(R_)
        prd = buffer.addr_of(RD)
        prdd = buffer.addr_of(RDD)
        for b0 in range(lo, hi, LW):
            nl = min(LW, hi - b0)
            lanes = range(LW)
            live = range(nl)
            for l in lanes:
                b = b0 + min(l, nl - 1)
                for j in range(n_pa):
                    pa[j, l] = P[b if P.shape[0] > 1 else 0, j]
                for j in range(n_ph):
                    pn[j, l] = ph[j]
                for j in range(n_g):
                    g[j, l] = G[b if G.shape[0] > 1 else 0, j]
                for i in range(n):
                    q[i, l] = q0[b, i]
                    qd[i, l] = qd0[b, i]
                for j in range(n_st):
                    st[j, l] = st0[b, j]
                for j in range(n_x):
                    XE[j, l] = xe0[b, j]
                for i in range(n):
                    PHIb[i, l] = phi[b if phi.shape[0] > 1 else 0, i]
                    ta[i, l] = 0.0
                    EA[i, l] = 0.0
                    SAT[i, l] = 0.0
                    QDDM[i, l] = 0.0
                    LIM[i, l] = act_lim[i] if sat_on else np.inf
                alive[l] = l < nl
            ML.reset_lanes(FA, IA, n, nl)
            n_alive = nl
            for k in range(n_samples):
                km = k if n_meas > 1 else 0
                if sens_mode == 0:
                    for i in range(n):
                        for l in lanes:
                            b = b0 + min(l, nl - 1)
                            qm[i, l] = q[i, l] + meas[b, km, i]
                            qdm[i, l] = qd[i, l] + meas[b, km, n + i]
                else:
                    for l in lanes:
                        b = b0 + min(l, nl - 1)
                        for i in range(2 * n):
                            NZ[i, l] = meas[b, km, i]
                        stages.sense(sens_mode, SQ, SQD, NZ, qm, qdm, QDDM, QP, VF, sens_step,
                                     sens_par, dt, k == 0, n, l)
                rec_now = rec_every > 0 and k % rec_every == 0
                diag = rec_now
                for j in range(n):
                    diag = diag or mk[j] == k
                off = 8 * n * k
                step(law, ws, pr + off, prd + off, prdd + off, dt, o0, o1, o2, o3, o4,
                     np.int64(diag), ops)
                for j in range(n_st):
                    for l in lanes:
                        st[j, l] = sn[j, l]
                cmd = tau
                if delay > 0:
                    for l in lanes:
                        stages.delay_command(DB, tau, TC, k, delay, n, l)
                    cmd = TC
                if act_mode != 0:
                    for l in lanes:
                        stages.actuate(act_mode, cmd, ta, act_lim, act_step, act_alpha,
                                       act_vmax, qd, k == 0, l, SAT)
                else:
                    for i in range(n):
                        for l in lanes:
                            ta[i, l] = cmd[i, l]
                if env:
                    for l in lanes:
                        stages.envelope(fr, ta, THD, EA, SAT, n, l)
                else:
                    for i in range(n):
                        for l in lanes:
                            EA[i, l] = ta[i, l]
                kd = k // ratio
                if rec_now:
                    row = k // rec_every
                    for l in live:
                        if alive[l]:
                            stages.record_lane(Q, QD, TAU, D, TAUC, DG, b0 + l, row, kd, q, qd,
                                               EA, tau, dg, noise, n, rec_cmd, l)
                if keep_tau:
                    for i in range(n):
                        for l in live:
                            TAUF[k, i, b0 + l - tauf_lo] = EA[i, l]
                ML.accumulate(k, q, qd, R_, EA, dg, FA, IA, mk, my0, mdy, k_last, n_samples,
                              s_off, eta_off, PHIb, use_phi, tau, act_lim, sat_on, n, nl)
                if k == n_samples - 1:
                    break
                for i in range(n):
                    for l in lanes:
                        u[i, l] = ta[i, l] + noise[b0 + min(l, nl - 1), kd, i]
                advance(plant, pfric, ws, fra, xea, pa, q, qd, u, ta, h, substeps, K, Wp,
                        Mp, Zp, lanes, fr)
                n_alive -= stages.check_lanes(q, qd, n, qmax, qdmax, alive, fail, b0, k, nl)
                if n_alive == 0:
                    break
            ML.store_lanes(FACC, IACC, FA, IA, b0, n, nl)

    return core_loop
