"""The numpy loop: the sampled-data loop of the reference engine (Python over time, numpy
over the batch), calling the same stages as the compiled loop (:mod:`ltsmc.engine.stages`).
The oracle every compiled result is checked against, bit for bit."""

from __future__ import annotations

import numpy as np

from ..plant.sensors import MOTOR
from .stages import ENV, actuate, delay_command, envelope, sense

#: batches up to this many runs go through the law and the plant lane by lane (numpy
#: scalars), larger ones all at once (numpy arrays over the batch): the same arithmetic in
#: the same order, so the same bits, at a different cost.  On a batch of 2 an array op's
#: overhead (~1.3 us on the first-generation EPYC) outweighs two scalar ops (~0.1 us
#: each): planar-2 under LTSMC, 2 runs x 0.8 s, took 10.9 s at once and 3.9 s lane by lane;
#: 4 runs cost about the same either way, 8 twice as much lane by lane.
PER_LANE = 4


def numpy_lanes(n_runs: int) -> "range | tuple[slice]":
    """The ``lanes`` argument of the laws and the plant in numpy for a batch of
    ``n_runs``: every lane in turn (``range``) for a small batch, else every run at once
    (``(slice(None),)``); see :data:`PER_LANE`."""
    return range(n_runs) if n_runs <= PER_LANE else (slice(None),)


def reference_loop(law, o, G, nominal, n, R, RD, RDD, noise, meas, ratio, dt, rec_every, q0,
                   qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, advance,
                   act=(0, None, None, None, None), TAUC=None, sens=(0, None, None, 0),
                   fr=None, motor=None) -> None:
    """The sampled-data loop of the reference engines (the PUMA's :func:`run_reference` and
    ``engine.compiled.run_reference``): Python over time, numpy over the batch, ``n`` joints.

    ``nominal`` is what the law receives as its model argument; ``advance(q, qd, u, ta)``
    integrates the plant over one sample with the torque ``u`` (the drive's output ``ta``
    plus the disturbance) held, updating ``q, qd (n, B)`` in place; ``act`` the actuator
    ``(mode, limit, step, alpha, speed limit)`` (``actuate``), ``sens`` the sensor
    ``(mode, encoder step, filter factor, delay)`` (``sense``, ``delay_command``); ``fr``
    the plant's friction vector, with the motor envelope when it is longer than
    ``stages.ENV`` (``envelope``: the recorded torque and ``Context.ta``); ``motor`` the
    motors' ``(theta, theta')`` of an elastic-joint plant (advanced in place by
    ``advance``): the envelope acts at the motor's speed, and a motor-side encoder
    (``sensors.MOTOR``) reads them instead of the link's ``q, qd``.
    Outputs as :func:`run_reference`."""
    act_mode, act_lim, act_step, act_alpha, act_vmax = act
    sens_mode, sens_step, sens_par, delay = sens
    n_runs = q0.shape[0]
    n_samples = R.shape[0]
    g = G.T
    q = q0.T.copy()
    qd = qd0.T.copy()
    st = st0.T.copy()
    tau = np.empty((n, n_runs))
    applied = np.empty((n, n_runs))
    ta = np.zeros((n, n_runs))       # the torque applied over the previous sample
    sat = np.zeros((n, n_runs))      # and whether the drive cut its command (+1, -1, 0)
    lim = np.full((n, n_runs), np.inf)
    if act_mode & 1:
        lim[:] = np.asarray(act_lim, dtype=np.float64)[:, None]
    rec_cmd = TAUC is not None and TAUC.shape[1] > 0
    dg = np.empty((DG.shape[2], n_runs))
    alive = np.ones(n_runs, dtype=bool)
    env = fr is not None and fr.shape[0] > ENV
    ea = np.empty((n, n_runs))
    n_meas = meas.shape[1]
    lanes = slice(None)                    # the stages take one lane, here every run
    law_lanes = numpy_lanes(n_runs)
    if isinstance(law_lanes, range):         # lane by lane: every lane reads its own gains
        g = np.ascontiguousarray(np.broadcast_to(g, (g.shape[0], n_runs)))
    if sens_mode:
        qm, qdm, qprev = (np.zeros((n, n_runs)) for _ in range(3))
        vf = np.zeros((4 * n, n_runs))
    qddm = np.zeros((n, n_runs))     # the sensor's acceleration estimate (Context.qdd)
    cmd = tau
    if delay:
        DB = np.empty((delay + 1, n, n_runs))
        cmd = np.empty((n, n_runs))
    src = (q, qd) if motor is None else motor
    sq, sqd = (src if sens_mode & MOTOR else (q, qd))
    for k in range(n_samples):
        m = meas[:, k if n_meas > 1 else 0, :].T
        if sens_mode:
            sense(sens_mode, sq, sqd, m, qm, qdm, qddm, qprev, vf, sens_step, sens_par, dt,
                  k == 0, n, lanes)
            seen = (qm, qdm)
        else:
            seen = (q + m[:n], qd + m[n:])
        sn = st.copy()
        law(o, g, nominal, dt, *seen, R[k], RD[k], RDD[k], st, sn, tau, dg, law_lanes, True,
            ta, lim, sat, qddm)
        st = sn
        if delay:
            delay_command(DB, tau, cmd, k, delay, n, lanes)
        if act_mode:
            actuate(act_mode, cmd, applied, act_lim, act_step, act_alpha, act_vmax, qd,
                    k == 0, lanes, sat)
            u = applied
        else:
            u = cmd
        if env:
            envelope(fr, u, src[1], ea, sat, n, lanes)
            ta[:] = ea
        else:
            ta[:] = u
        d = noise[:, k // ratio, :].T
        if rec_every > 0 and k % rec_every == 0:
            row = k // rec_every
            Q[alive, row] = q.T[alive]
            QD[alive, row] = qd.T[alive]
            TAU[alive, row] = ta.T[alive]
            D[alive, row] = d.T[alive]
            DG[alive, row] = dg.T[alive]
            if rec_cmd:
                TAUC[alive, row] = tau.T[alive]
        if k == n_samples - 1:
            break
        advance(q, qd, u + d, u)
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
