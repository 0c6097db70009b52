"""The sampled-data loop (spec §3), in two executions of the same per-sample code.

``sample_step`` is written once on per-joint components.  It is run

* by :func:`run_reference`: a Python loop over time, vectorised over the batch with numpy
  (components are arrays of shape ``(B,)``); and
* by :func:`run_fast`: a numba-compiled loop over runs and time (components are floats),
  cached on disk after the first compilation.

Both take the same arguments and fill the same output arrays; a test shows they agree.

Order inside control sample k (t_k = k * control_dt): read q, qd (plus measurement noise,
when given: the controller sees only the measured values); reference at t_k; the
controller updates its memory and computes tau; the disturbance value covering t_k is
added; ``substeps`` classical RK4 steps integrate the plant to t_{k+1} with tau + d held.
Row k of the record holds the state at t_k and the torque applied over [t_k, t_{k+1}).
"""

from __future__ import annotations

import hashlib
import os
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
from numba.extending import register_jitable

from .controllers.adaptive_smc import adaptive_smc_law
from .controllers.computed_torque import computed_torque_law
from .controllers.ltsmc import ltsmc_law
from .controllers.smc import smc_law
from .controllers.super_twisting import super_twisting_law
from .models._puma560_formulas import forward_dynamics

LAW_IDS = {"computed-torque": 0, "smc": 1, "ltsmc": 2, "super-twisting": 3, "adaptive-smc": 4}


@register_jitable
def control(law_id, g, ph, dt, q, qd, r, rd, rdd, st, tau, dg):
    """Dispatch to the law function of ``law_id`` (see ``LAW_IDS``)."""
    if law_id == 0:
        computed_torque_law(g, ph, dt, q, qd, r, rd, rdd, st, tau, dg)
    elif law_id == 1:
        smc_law(g, ph, dt, q, qd, r, rd, rdd, st, tau, dg)
    elif law_id == 2:
        ltsmc_law(g, ph, dt, q, qd, r, rd, rdd, st, tau, dg)
    elif law_id == 3:
        super_twisting_law(g, ph, dt, q, qd, r, rd, rdd, st, tau, dg)
    else:
        adaptive_smc_law(g, ph, dt, q, qd, r, rd, rdd, st, tau, dg)


_accel = forward_dynamics


@register_jitable
def rk4_step(p, x0, x1, x2, v0, v1, v2, u0, u1, u2, h):
    """One classical RK4 step of ``q' = v, v' = M^-1 (u - N)`` with ``u`` held."""
    a10, a11, a12 = _accel(p, x1, x2, v0, v1, v2, u0, u1, u2)
    hh = 0.5 * h
    y1, y2 = x1 + hh * v1, x2 + hh * v2  # q1 does not enter the dynamics
    w0, w1, w2 = v0 + hh * a10, v1 + hh * a11, v2 + hh * a12
    a20, a21, a22 = _accel(p, y1, y2, w0, w1, w2, u0, u1, u2)
    k20, k21, k22 = w0, w1, w2
    y1, y2 = x1 + hh * k21, x2 + hh * k22
    w0, w1, w2 = v0 + hh * a20, v1 + hh * a21, v2 + hh * a22
    a30, a31, a32 = _accel(p, y1, y2, w0, w1, w2, u0, u1, u2)
    k30, k31, k32 = w0, w1, w2
    y1, y2 = x1 + h * k31, x2 + h * k32
    w0, w1, w2 = v0 + h * a30, v1 + h * a31, v2 + h * a32
    a40, a41, a42 = _accel(p, y1, y2, w0, w1, w2, u0, u1, u2)
    h6 = h / 6.0
    return (x0 + h6 * (v0 + 2.0 * k20 + 2.0 * k30 + w0),
            x1 + h6 * (v1 + 2.0 * k21 + 2.0 * k31 + w1),
            x2 + h6 * (v2 + 2.0 * k22 + 2.0 * k32 + w2),
            v0 + h6 * (a10 + 2.0 * a20 + 2.0 * a30 + a40),
            v1 + h6 * (a11 + 2.0 * a21 + 2.0 * a31 + a41),
            v2 + h6 * (a12 + 2.0 * a22 + 2.0 * a32 + a42))


@register_jitable
def integrate(p, q, qd, u0, u1, u2, h, substeps):
    """``substeps`` RK4 steps of size h; ``q`` and ``qd`` are updated in place."""
    x0, x1, x2, v0, v1, v2 = q[0], q[1], q[2], qd[0], qd[1], qd[2]
    for _ in range(substeps):
        x0, x1, x2, v0, v1, v2 = rk4_step(p, x0, x1, x2, v0, v1, v2, u0, u1, u2, h)
    q[0], q[1], q[2] = x0, x1, x2
    qd[0], qd[1], qd[2] = v0, v1, v2


def _kernel_digest() -> str:
    """Hash of every source file the compiled kernel is built from."""
    root = Path(__file__).resolve().parent
    files = [root / "engine.py", root / "models" / "_puma560_formulas.py",
             *sorted((root / "controllers").glob("*.py"))]
    h = hashlib.sha1(numba.__version__.encode())
    for f in files:
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


@contextmanager
def _versioned_numba_cache():
    """Numba's disk cache checks only the kernel's own file, not the helpers it inlines;
    keying the cache folder by a hash of all of them means an edited formula can never
    run from a stale compiled kernel.  Respects ``NUMBA_CACHE_DIR`` as the base folder."""
    old = numba.config.CACHE_DIR
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "ltsmc")
    numba.config.CACHE_DIR = os.path.join(base, f"numba-{_kernel_digest()}")
    try:
        yield
    finally:
        numba.config.CACHE_DIR = old


def _fast_loop_py(law_id, G, ph, P, R, RD, RDD, noise, meas, ratio, dt, substeps, rec_every,
                  q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail):
    n_runs = q0.shape[0]
    n_samples = R.shape[0]
    n_meas = meas.shape[1]
    h = dt / substeps
    for b in range(n_runs):
        g = G[b if G.shape[0] > 1 else 0]
        p = P[b if P.shape[0] > 1 else 0]
        q = q0[b].copy()
        qd = qd0[b].copy()
        st = st0[b].copy()
        qm = np.empty(3)
        qdm = np.empty(3)
        tau = np.empty(3)
        dg = np.empty(DG.shape[2])
        for k in range(n_samples):
            m = meas[b, k if n_meas > 1 else 0]
            for i in range(3):
                qm[i] = q[i] + m[i]
                qdm[i] = qd[i] + m[3 + i]
            control(law_id, g, ph, dt, qm, qdm, R[k], RD[k], RDD[k], st, tau, dg)
            d = noise[b, k // ratio]
            if k % rec_every == 0:
                row = k // rec_every
                for i in range(3):
                    Q[b, row, i] = q[i]
                    QD[b, row, i] = qd[i]
                    TAU[b, row, i] = tau[i]
                    D[b, row, i] = d[i]
                for i in range(dg.shape[0]):
                    DG[b, row, i] = dg[i]
            if k == n_samples - 1:
                break
            integrate(p, q, qd, tau[0] + d[0], tau[1] + d[1], tau[2] + d[2], h, substeps)
            bad = -1
            for i in range(3):
                if not (abs(q[i]) <= qmax and abs(qd[i]) <= qdmax):
                    bad = i
                    break
            if bad >= 0:
                fail[b, 0] = k + 1
                fail[b, 1] = bad
                break


with _versioned_numba_cache():
    _fast_loop = numba.njit(cache=True, nogil=True)(_fast_loop_py)


class LoopArgs(NamedTuple):
    """Everything the loop needs, in the order of :func:`run_reference`'s arguments."""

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
    rec_every: int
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

    def runs(self, lo: int, hi: int) -> "LoopArgs":
        """The same loop restricted to runs lo..hi-1 (views: outputs land in place)."""
        per_run = {"noise", "meas", "q0", "qd0", "st0", "Q", "QD", "TAU", "D", "DG", "fail"}
        shared_or_per_run = {"G", "P"}  # one row shared by all runs, or one per run
        return LoopArgs(*(
            v[lo:hi] if k in per_run or (k in shared_or_per_run and v.shape[0] > 1) else v
            for k, v in self._asdict().items()))


def run_fast(law_id: int, args: LoopArgs, threads: int = 1) -> None:
    """Compiled execution of the loop for the law ``law_id`` (see ``LAW_IDS``).

    With ``threads > 1`` the runs are split into contiguous blocks simulated in parallel
    (the kernel releases the GIL); runs are independent, so the result is identical to one
    thread."""
    n_runs = args.q0.shape[0]
    threads = max(1, min(int(threads), n_runs))
    if threads == 1:
        _fast_loop(law_id, *args)
        return
    from concurrent.futures import ThreadPoolExecutor

    bounds = np.linspace(0, n_runs, threads + 1).round().astype(int)
    with ThreadPoolExecutor(threads) as pool:
        futures = [pool.submit(lambda a: _fast_loop(law_id, *a), args.runs(lo, hi))
                   for lo, hi in zip(bounds[:-1], bounds[1:])]
        for f in futures:
            f.result()


def run_reference(law, G, ph, P, R, RD, RDD, noise, meas, ratio, dt, substeps, rec_every,
                  q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail) -> None:
    """Reference execution: Python loop over time, numpy over the batch.

    ``law`` is the controller's law function (plain Python; any law written on per-joint
    components works here, registered or not).  Arrays: gains ``G (1 or B, n_gains)``, nominal params ``ph (n_params,)``, plant params
    ``P (1 or B, n_params)``, reference ``R, RD, RDD (n_samples, 3)``, held disturbance
    ``noise (B, n_held, 3)`` (value ``k // ratio`` covers sample k), measurement noise
    ``meas (B, 1 or n_samples, 6)`` added to (q, qd) before the controller sees them, initial ``q0, qd0
    (B, 3)`` and ``st0 (B, n_state)``; outputs ``Q, QD, TAU, D (B, n_rec, 3)``, ``DG (B,
    n_rec, n_diag)`` filled every ``rec_every`` samples; ``fail (B, 2)`` receives
    ``(sample index, joint)`` of the first non-finite or out-of-bounds state, else -1.
    """
    n_runs = q0.shape[0]
    n_samples = R.shape[0]
    h = dt / substeps
    g = G.T if G.shape[0] > 1 else G[0]
    p = P.T if P.shape[0] > 1 else P[0]
    q = q0.T.copy()
    qd = qd0.T.copy()
    st = st0.T.copy()
    tau = np.empty((3, n_runs))
    dg = np.empty((DG.shape[2], n_runs))
    alive = np.ones(n_runs, dtype=bool)
    n_meas = meas.shape[1]
    for k in range(n_samples):
        m = meas[:, k if n_meas > 1 else 0, :].T
        law(g, ph, dt, q + m[:3], qd + m[3:], R[k], RD[k], RDD[k], st, tau, dg)
        d = noise[:, k // ratio, :].T
        if k % rec_every == 0:
            row = k // rec_every
            Q[alive, row] = q.T[alive]
            QD[alive, row] = qd.T[alive]
            TAU[alive, row] = tau.T[alive]
            D[alive, row] = d.T[alive]
            DG[alive, row] = dg.T[alive]
        if k == n_samples - 1:
            break
        integrate(p, q, qd, tau[0] + d[0], tau[1] + d[1], tau[2] + d[2], h, substeps)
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
