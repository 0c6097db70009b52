"""The numpy loop: the sampled-data loop of the reference engine (Python over time, numpy
over the batch), calling the same stages as the compiled loop (:mod:`ltsmc.engine.stages`).
The oracle every compiled result is checked against, bit for bit."""

from __future__ import annotations

import numpy as np

from .stages import actuate, delay_command, sense


def reference_loop(law, o, G, nominal, n, R, RD, RDD, noise, meas, ratio, dt, rec_every, q0,
                   qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, advance,
                   act=(0, None, None, None, None), TAUC=None, sens=(0, None, None, 0)
                   ) -> None:
    """The sampled-data loop of the reference engines (the PUMA's :func:`run_reference` and
    ``engine.compiled.run_reference``): Python over time, numpy over the batch, ``n`` joints.

    ``nominal`` is what the law receives as its model argument; ``advance(q, qd, u)``
    integrates the plant over one sample with the torque ``u`` (applied torque plus
    disturbance) held, updating ``q, qd (n, B)`` in place; ``act`` the actuator
    ``(mode, limit, step, alpha, speed limit)`` (``actuate``), ``sens`` the sensor
    ``(mode, encoder step, filter factor, delay)`` (``sense``, ``delay_command``).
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
    n_meas = meas.shape[1]
    lanes = slice(None)
    if sens_mode:
        qm, qdm, qprev = (np.zeros((n, n_runs)) for _ in range(3))
        vf = np.zeros((4 * n, n_runs))
    qddm = np.zeros((n, n_runs))     # the sensor's acceleration estimate (Context.qdd)
    cmd = tau
    if delay:
        DB = np.empty((delay + 1, n, n_runs))
        cmd = np.empty((n, n_runs))
    for k in range(n_samples):
        m = meas[:, k if n_meas > 1 else 0, :].T
        if sens_mode:
            sense(sens_mode, q, qd, m, qm, qdm, qddm, qprev, vf, sens_step, sens_par, dt,
                  k == 0, n, lanes)
            seen = (qm, qdm)
        else:
            seen = (q + m[:n], qd + m[n:])
        sn = st.copy()
        law(o, g, nominal, dt, *seen, R[k], RD[k], RDD[k], st, sn, tau, dg, lanes, True,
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
        ta[:] = u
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
