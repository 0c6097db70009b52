"""The sampled-data loop (spec §3) for a generic n-joint arm, in two executions.

The same order of operations as :mod:`ltsmc.engine` (measure, reference, control law,
held disturbance, ``substeps`` RK4 steps of the plant), with the plant and the controller's
nominal model evaluated by the arm kernels (:mod:`ltsmc.arms._rbd`) and the laws' n-joint
functions (``law_n``).

* :func:`run_reference`: a Python loop over time, numpy over the batch (the oracle; any
  Python law written on lane-major components runs here).
* :func:`run_fast`: numba, one run at a time per thread (each run is one lane: the same
  functions on one-lane views).  Not yet lane-blocked like the PUMA kernel.

Both fill the same output arrays; without friction they agree to the last bit.
"""

from __future__ import annotations

import hashlib
from contextlib import nullcontext
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numba
import numpy as np
from numba.extending import register_jitable

from . import engine
from ._kernelcache import kernel_cache
from .arms import _rbd as R
from .controllers.adaptive_smc import adaptive_smc_law_n
from .controllers.computed_torque import computed_torque_law_n
from .controllers.ltsmc import ltsmc_law_n
from .controllers.smc import smc_law_n
from .controllers._sliding import EXPLICIT
from .controllers.super_twisting import super_twisting_law_n

__all__ = ["run_reference", "run_fast", "LAW_FUNCTIONS", "fast_law_id", "user_kernel"]

#: n-joint law functions compiled into the fast arm kernel, by the shipped laws' ids
LAW_FUNCTIONS = {0: computed_torque_law_n, 1: smc_law_n, 2: ltsmc_law_n,
                 3: super_twisting_law_n, 4: adaptive_smc_law_n}


def is_shipped(controller) -> bool:
    """Whether the controller's n-joint law is one compiled into :data:`_runs_loop`."""
    cls = type(controller)
    law_id = getattr(cls, "law_id", None)
    return law_id in LAW_FUNCTIONS and LAW_FUNCTIONS[law_id] is getattr(cls, "law_n", None)


def fast_law_id(controller) -> int:
    """As :func:`ltsmc.engine.fast_law_id`, for the n-joint laws."""
    cls = type(controller)
    law_id = getattr(cls, "law_id", None)
    if law_id in LAW_FUNCTIONS and LAW_FUNCTIONS[law_id] is getattr(cls, "law_n", None):
        return law_id
    raise engine.NotCompiledError(
        f"the n-joint law of {cls.__module__}.{cls.__qualname__} is not compiled into the "
        'fast engine; engine "reference" (--engine reference) runs any Python law')


def nominal(mdh: int, n: int, ph: np.ndarray, lanes: int) -> tuple:
    """The nominal-model tuple the n-joint laws receive (see ``controllers._sliding``)."""
    return (mdh, n, np.ascontiguousarray(np.broadcast_to(ph[:, None], (ph.size, lanes))),
            np.zeros((R.NW, n, lanes)), np.zeros((n, lanes)), np.zeros((n, lanes)),
            np.zeros((n, lanes)), np.zeros((n, lanes)), np.zeros((n, n, lanes)))


@register_jitable(error_model="numpy")
def _plant(pa, mdh, n, q, qd, u, out, Z, M, W, lanes, fr):
    """Plant forward dynamics on ``lanes``: the arm's (RNEA + CRBA + Cholesky, its
    friction in its parameters) or, for ``mdh = EXPLICIT``, the paper's explicit PUMA
    formulas with the joint friction ``fr`` (``ltsmc.friction``) when ``fr[0]`` is set."""
    if mdh == EXPLICIT:
        for c in lanes:
            out[0, c], out[1, c], out[2, c] = engine._accel_f(
                pa, c, q[1, c], q[2, c], qd[0, c], qd[1, c], qd[2, c], u[0, c], u[1, c],
                u[2, c], fr)
    else:
        R.forward_dynamics(pa, mdh, n, q, qd, u, out, Z, M, W, lanes)


@register_jitable(error_model="numpy")
def _rk4(pa, mdh, n, q, qd, u, h, substeps, K, W, M, Z, lanes, fr):
    """``substeps`` classical RK4 steps of the plant on ``lanes`` with the torque ``u``
    held; ``K`` (8 + 2, n, lanes) is scratch: k1..k4 of q and qd, the stage state."""
    for _ in range(substeps):
        for i in range(n):
            for c in lanes:
                K[8, i, c] = q[i, c]
                K[9, i, c] = qd[i, c]
        _plant(pa, mdh, n, K[8], K[9], u, K[4], Z, M, W, lanes, fr)
        for i in range(n):
            for c in lanes:
                K[0, i, c] = qd[i, c]
        for stage in range(1, 4):
            f = 0.5 * h if stage < 3 else h
            for i in range(n):
                for c in lanes:
                    K[8, i, c] = q[i, c] + f * K[stage - 1, i, c]
                    K[9, i, c] = qd[i, c] + f * K[4 + stage - 1, i, c]
            _plant(pa, mdh, n, K[8], K[9], u, K[4 + stage], Z, M, W, lanes, fr)
            for i in range(n):
                for c in lanes:
                    K[stage, i, c] = K[9, i, c]
        for i in range(n):
            for c in lanes:
                q[i, c] = q[i, c] + h / 6.0 * (K[0, i, c] + 2.0 * K[1, i, c]
                                                + 2.0 * K[2, i, c] + K[3, i, c])
                qd[i, c] = qd[i, c] + h / 6.0 * (K[4, i, c] + 2.0 * K[5, i, c]
                                                  + 2.0 * K[6, i, c] + K[7, i, c])


def run_reference(law, o, G, nm, P, mdh, n, R_, RD, RDD, noise, meas, ratio, dt, substeps,
                  rec_every, q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, act_mode,
                  act_lim, act_step, act_alpha, TAUC, fr) -> None:
    """Reference execution for an n-joint arm: Python over time, numpy over the batch.

    As :func:`ltsmc.engine.run_reference` with ``n`` joints everywhere; ``nm`` the
    nominal-model tuple (:func:`nominal`, lanes = B), ``P (1 or B, n_params)`` the plant's
    arm parameters, ``mdh`` its DH convention; the actuator ``act_*`` (``engine.actuate``,
    ``act_mode`` 0: ideal) with the command recorded in ``TAUC (B, n_rec or 0, n)``;
    ``fr`` the joint friction of the explicit PUMA plant (``ltsmc.friction``)."""
    n_runs = q0.shape[0]
    h = dt / substeps
    pa = np.ascontiguousarray(np.broadcast_to(P.T, (P.shape[1], n_runs)))
    K = np.zeros((10, n, n_runs))
    W = np.zeros((R.NW, n, n_runs))
    M = np.zeros((n, n, n_runs))
    Z = np.zeros((n, n_runs))

    def advance(q, qd, u):
        _rk4(pa, mdh, n, q, qd, u, h, substeps, K, W, M, Z, (slice(None),), fr)

    engine.reference_loop(law, o, G, nm, n, R_, RD, RDD, noise, meas, ratio, dt, rec_every,
                          q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, advance,
                          (act_mode, act_lim, act_step, act_alpha), TAUC)


@register_jitable(error_model="numpy")
def _control(law_id, o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, tanh):
    """The law on lane 0 of one-lane arrays (branch on the id, tanh allowed)."""
    if law_id == 0:
        computed_torque_law_n(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, 0, tanh)
    elif law_id == 1:
        smc_law_n(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, 0, tanh)
    elif law_id == 2:
        ltsmc_law_n(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, 0, tanh)
    elif law_id == 3:
        super_twisting_law_n(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, 0, tanh)
    else:
        adaptive_smc_law_n(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, 0, tanh)


def _make_runs_loop(control):
    """The loop over runs around ``control`` (a ``register_jitable`` function with
    :func:`_control`'s signature): the shipped laws' kernel, or one user law's."""

    def runs_loop(law_id, o, G, ph, P, mdh, n, R_, RD, RDD, noise, meas, ratio, dt, substeps,
                  rec_every, q0, qd0, st0, qmax, qdmax, Q, QD, TAU, D, DG, fail, act_mode,
                  act_lim, act_step, act_alpha, TAUC, fr, lo, hi):
        """Runs ``lo..hi-1``, each a lane of its own (one-lane views of every array)."""
        n_samples = R_.shape[0]
        h = dt / substeps
        n_st = st0.shape[1]
        n_dg = DG.shape[2]
        n_meas = meas.shape[1]
        pa_nom = np.empty((ph.size, 1))
        pa_nom[:, 0] = ph
        nm = (mdh, n, pa_nom, np.zeros((R.NW, n, 1)), np.zeros((n, 1)), np.zeros((n, 1)),
              np.zeros((n, 1)), np.zeros((n, 1)), np.zeros((n, n, 1)))
        pa = np.empty((P.shape[1], 1))
        g = np.empty((G.shape[1], 1))
        q = np.empty((n, 1))
        qd = np.empty((n, 1))
        qm = np.empty((n, 1))
        qdm = np.empty((n, 1))
        st = np.empty((n_st, 1))
        sn = np.empty((n_st, 1))
        tau = np.empty((n, 1))
        u = np.empty((n, 1))
        ta = np.empty((n, 1))              # applied torque (after the actuator)
        rec_cmd = TAUC.shape[1] > 0
        dg = np.empty((n_dg, 1))
        K = np.zeros((10, n, 1))
        W = np.zeros((R.NW, n, 1))
        M = np.zeros((n, n, 1))
        Z = np.zeros((n, 1))
        for b in range(lo, hi):
            pa[:, 0] = P[b if P.shape[0] > 1 else 0]
            g[:, 0] = G[b if G.shape[0] > 1 else 0]
            q[:, 0] = q0[b]
            qd[:, 0] = qd0[b]
            st[:, 0] = st0[b]
            for k in range(n_samples):
                km = k if n_meas > 1 else 0
                for i in range(n):
                    qm[i, 0] = q[i, 0] + meas[b, km, i]
                    qdm[i, 0] = qd[i, 0] + meas[b, km, n + i]
                control(law_id, o, g, nm, dt, qm, qdm, R_[k], RD[k], RDD[k], st, sn, tau,
                        dg, True)
                for j in range(n_st):
                    st[j, 0] = sn[j, 0]
                if act_mode != 0:
                    engine.actuate(act_mode, tau, ta, act_lim, act_step, act_alpha, k == 0, 0)
                else:
                    for i in range(n):
                        ta[i, 0] = tau[i, 0]
                kd = k // ratio
                if rec_every > 0 and k % rec_every == 0:
                    row = k // rec_every
                    for i in range(n):
                        Q[b, row, i] = q[i, 0]
                        QD[b, row, i] = qd[i, 0]
                        TAU[b, row, i] = ta[i, 0]
                        D[b, row, i] = noise[b, kd, i]
                        if rec_cmd:
                            TAUC[b, row, i] = tau[i, 0]
                    for j in range(n_dg):
                        DG[b, row, j] = dg[j, 0]
                if k == n_samples - 1:
                    break
                for i in range(n):
                    u[i, 0] = ta[i, 0] + noise[b, kd, i]
                _rk4(pa, mdh, n, q, qd, u, h, substeps, K, W, M, Z, (0,), fr)
                bad = -1
                for i in range(n):
                    if not (abs(q[i, 0]) <= qmax and abs(qd[i, 0]) <= qdmax):
                        bad = i
                        break
                if bad >= 0:
                    fail[b, 0] = k + 1
                    fail[b, 1] = bad
                    break

    return runs_loop


_runs_loop_py = _make_runs_loop(_control)


def _digest() -> str:
    root = Path(__file__).resolve().parent
    h = hashlib.sha1(numba.__version__.encode())
    for f in (root / "engine_arm.py", root / "engine.py", root / "_trig.py",
              root / "arms" / "_rbd.py",
              root / "models" / "_puma560_formulas.py",
              *sorted((root / "controllers").glob("*.py"))):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


with kernel_cache(f"arm-loop-{_digest()}"):
    _runs_loop = numba.njit(cache=True, nogil=True, error_model="numpy")(_runs_loop_py)


_user_kernels: dict = {}


def _law_cache_dir(law_n) -> str | None:
    """The name of a disk-cache folder of its own for one user law (in
    ``_kernelcache.cache_base()``), keyed by the kernel sources and the law's module file and
    name (numba keys a cache entry by the loop's source only, so two laws must never share
    a folder).  None when the law has no source file."""
    import inspect
    fn = getattr(law_n, "py_func", law_n)
    try:
        src = Path(inspect.getsourcefile(fn) or "")
        data = src.read_bytes()
    except (OSError, TypeError):
        return None
    h = hashlib.sha1(_digest().encode())
    h.update(data)
    h.update(f"{fn.__module__}.{fn.__qualname__}".encode())
    return f"user-law-{h.hexdigest()[:16]}"


def user_kernel(law_n):
    """The runs loop compiled around a user's n-joint law function, once per process and
    cached on disk in a folder keyed by the law's source (:func:`_law_cache_dir`).
    Compilation errors surface in :func:`run_fast` as one line."""
    if law_n in _user_kernels:
        return _user_kernels[law_n]
    try:
        jit_law = law_n if hasattr(law_n, "py_func") else register_jitable(law_n)
    except Exception as err:  # pragma: no cover - register_jitable rarely fails itself
        raise engine.NotCompiledError(f"law {law_n!r}: {err}") from None

    @register_jitable(error_model="numpy")
    def control(law_id, o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, tanh):
        jit_law(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, 0, tanh)

    folder = _law_cache_dir(law_n)
    with kernel_cache(folder) if folder is not None else nullcontext():
        kernel = numba.njit(nogil=True, error_model="numpy", cache=folder is not None)(
            _make_runs_loop(control))
    _user_kernels[law_n] = kernel
    return kernel


def run_fast(law_id: int, args: tuple, threads: int = 1, kernel=None, name: str = "") -> None:
    """Compiled execution: ``args`` as :func:`run_reference` after ``law`` (with ``ph`` the
    nominal arm parameters instead of ``nm``); runs split over ``threads``.  ``kernel``:
    a :func:`user_kernel` (``law_id`` is then ignored); ``name`` names its law in errors."""
    n_runs = args[15].shape[0]
    dispatcher = _runs_loop if kernel is None else kernel
    sig = tuple(numba.typeof(a) for a in (law_id, *args, 0, 0))
    if kernel is None:
        dispatcher.compile(sig)
    else:
        try:
            dispatcher.compile(sig)
        except numba.core.errors.NumbaError as err:
            first = str(err).strip().splitlines()[0][:200]
            raise engine.NotCompiledError(
                f"{name or 'the law'} could not be compiled by numba ({first}); engine "
                '"reference" (--engine reference) runs any Python law') from None
    _runs_loop_c = dispatcher
    threads = max(1, min(int(threads), n_runs))
    bounds = np.linspace(0, n_runs, threads + 1).astype(int)
    if threads == 1:
        _runs_loop_c(law_id, *args, 0, n_runs)
        return
    with ThreadPoolExecutor(threads) as ex:
        list(ex.map(lambda i: _runs_loop_c(law_id, *args, bounds[i], bounds[i + 1]),
                    range(threads)))
