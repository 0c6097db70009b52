"""The pieces of the sampled-data loop (spec §3) that both executions share.

The loop itself is :mod:`ltsmc.engine.compiled`: one compiled kernel per law and arm shape
(the paper's PUMA is one arm, through its explicit model), and a numpy reference loop
(:func:`reference_loop`) that calls the same per-sample functions.  Here: the drives
(:func:`actuate`), the divergence check, the record of one lane, the explicit PUMA plant's
friction and RK4 step in numpy (the tests' and the bench's), running chunks of runs on
threads, and the LLVM options under which ltsmc's kernels compile.

Order inside control sample k (t_k = k * control_dt): read q, qd (plus measurement noise,
when given: the controller sees only the measured values); reference at t_k; the
controller updates its memory and computes tau; the disturbance value covering t_k is
added; ``substeps`` classical RK4 steps integrate the plant to t_{k+1} with tau + d held.
Row k of the record holds the state at t_k and the torque applied over [t_k, t_{k+1}).
Compiled without ``fastmath``: every operation is the IEEE operation numpy performs, so
the two executions give the same trajectories, and a lane's result does not depend on
which block, vector lane or thread computed it.
"""

from __future__ import annotations


import numpy as np
from numba.extending import register_jitable

from ..util.validation import ParameterError
from ..controllers.interface import power
from ..models._puma560_formulas import forward_dynamics

class NotCompiledError(ParameterError):
    """The controller's law cannot run in the compiled engine (one line, naming why)."""

    def __init__(self, problem: str):
        super().__init__("engine", problem, show_value=False)


N_OPTIONS = 5          # options tuples are padded to this length (one kernel signature)
LANES = 64             # runs per block of the compiled kernel (simulate(lanes=...))
WIDTHS = (8, 16, 32, 64)   # the block widths a caller may ask for
NARROW = 16            # the block of a small batch (at most SMALL_BATCH runs)
SMALL_BATCH = 32


def block_width(n_runs: int) -> int:
    """The block width of a batch of ``n_runs`` when the caller names none: a block
    computes all its lanes however few runs it holds, so a small batch runs in blocks of
    :data:`NARROW` (measured on the paper's SMC, one thread, 2.0 GHz EPYC: 0.32 us per
    run-step at 16 lanes against 0.23 us at 64, so one run costs 5.2 us per step instead
    of 15 us, and 32 runs fill two 16-lane blocks, one per core), a larger one in blocks of
    :data:`LANES`.  Results do not depend on it."""
    return NARROW if n_runs <= SMALL_BATCH else LANES



@register_jitable(error_model="numpy")
def actuate(mode, C, A, lim, step, alpha, vmax, W, first, l, SAT):
    """The applied torque ``A[:, l]`` from the command ``C[:, l]`` (``ltsmc.plant.actuators``):
    rate limit, saturation, the speed limit at the joint speeds ``W[:, l]``, lag, each
    only when its bit is in ``mode``; ``A`` holds the previous applied torque on entry
    (when ``first``, the first command, saturated).  ``SAT[:, l]`` receives the sign of
    what the drive cut from the command before its lag (+1: from above, -1: from below, 0:
    nothing): what an anti-windup rule reads (``Context.sat``).  Lane ``l`` is an int in
    the compiled engine and ``slice(None)`` in numpy; one row of ``C`` per joint."""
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
        if mode & 8:                 # torque-speed line: motoring torque falls to 0 at vmax
            w = W[i, l]
            cut = lim[i] - lim[i] * np.maximum(0.0, 1.0 - np.abs(w) / vmax[i])
            r = np.minimum(np.maximum(r, cut * (w < 0.0) - lim[i]), lim[i] - cut * (w > 0.0))
        SAT[i, l] = np.sign(c - r)   # +1: the drive cut the command from above, -1: below
        if mode & 4:
            r = prev + alpha[i] * (r - prev)
        A[i, l] = r


@register_jitable(error_model="numpy")
def sense(mode, q, qd, nz, qm, qdm, qddm, qprev, vf, qstep, par, dt, first, n, l):
    """What the controller measures (``ltsmc.plant.sensors``, mode bits QUANT 1, DIFF 2, FILTER
    4, LEVANT 8, LEVANT2 16): from the arm's ``q, qd`` and the noise ``nz`` (rows
    ``0..n-1`` on q, ``n..2n-1`` on qd), the measured ``qm, qdm`` of lane ``l``, and
    ``qddm`` the second-order differentiator's acceleration estimate (left as it is,
    zeros, by every other sensor: ``Context.qdd``); ``qprev``
    the previous measured q, ``vf (4 n)`` the filter's state and the differentiator's
    ``z0, z1, z2`` (all updated); ``qstep`` the encoder step, ``par`` the filter factor
    per joint (1: no filter on that joint) and the differentiator's coefficients
    (``Sensor.arrays``)."""
    for i in range(n):
        x = q[i, l]
        if mode & 1:
            x = np.floor(x / qstep[i] + 0.5) * qstep[i]
        x = x + nz[i, l]
        if (mode & 2) and not first:
            v = (x - qprev[i, l]) / dt
        else:
            v = qd[i, l] + nz[n + i, l]
        if mode & 24:
            v = levant(mode, vf, x, v, par, dt, first, n, i, l, qddm)
        if mode & 4:
            if not first and par[i] < 1.0:
                v = vf[i, l] + par[i] * (v - vf[i, l])
            vf[i, l] = v
        qprev[i, l] = x
        qm[i, l] = x
        qdm[i, l] = v


@register_jitable(error_model="numpy")
def levant(mode, vf, x, v, par, h, first, n, i, l, qddm):
    """Levant's differentiator of joint i's measured position ``x`` (``ltsmc.plant.sensors``):
    returns its velocity estimate ``z1`` for this sample and steps ``z0, z1, z2`` (rows
    ``n + i``, ``2 n + i``, ``3 n + i`` of ``vf``) with ``x``; ``v`` starts ``z1`` at the
    first sample.  The second order writes its acceleration estimate ``z2`` of this
    sample (the one that goes with ``z1``, 0 at the first) into ``qddm[i, l]``."""
    if first:
        vf[n + i, l] = x
        vf[2 * n + i, l] = v
        vf[3 * n + i, l] = 0.0 * x
    z0 = 1.0 * vf[n + i, l]            # copies (in numpy a row is a view), exact
    z1 = 1.0 * vf[2 * n + i, l]
    s = z0 - x
    sg = np.sign(s)
    a = np.abs(s)
    c0, c1 = par[n + i], par[2 * n + i]
    if mode & 16:
        z2 = 1.0 * vf[3 * n + i, l]
        qddm[i, l] = z2
        t = power(a, 1.0 / 3.0)
        vf[n + i, l] = z0 + h * (z1 - c0 * (t * t) * sg) + 0.5 * h * h * z2
        vf[2 * n + i, l] = z1 + h * (z2 - c1 * t * sg)
        vf[3 * n + i, l] = z2 - h * par[3 * n + i] * sg
    else:
        vf[n + i, l] = z0 + h * (z1 - c0 * np.sqrt(a) * sg)
        vf[2 * n + i, l] = z1 - h * c1 * sg
    return z1


@register_jitable(error_model="numpy")
def delay_command(DB, tau, out, k, d, n, l):
    """The command reaching the drive at sample ``k``: the law's ``tau`` of sample
    ``k - d`` (``d >= 1``; the first command until then), through the ring ``DB (d + 1,
    n, lanes)``, into ``out``."""
    nb = d + 1
    for i in range(n):
        if k == 0:
            for j in range(nb):
                DB[j, i, l] = tau[i, l]
        else:
            DB[k % nb, i, l] = tau[i, l]
        out[i, l] = DB[(k + 1) % nb, i, l]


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
    """Joint ``i``'s friction ``B v + Tc tanh(v / v_c)`` (``ltsmc.plant.friction``)."""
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
_LLVM_OPTIONS = ("-inline-threshold=400000", "-runtime-memory-check-threshold=1024",
                 "-memory-check-merge-threshold=1024",
                 "-pragma-vectorize-memory-check-threshold=1024",
                 "-vectorize-memory-check-threshold=1024")
_LLVM_DEFAULTS = ("-inline-threshold=250", "-runtime-memory-check-threshold=8",
                  "-memory-check-merge-threshold=100",
                  "-pragma-vectorize-memory-check-threshold=128",
                  "-vectorize-memory-check-threshold=128")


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


def chunks_for(n_runs: int, threads: int, keep_tau: bool, size: int, lanes: int = LANES
               ) -> list[tuple[int, int]]:
    """Run ranges for :func:`run_chunks`: when each keeps a full-rate torque buffer
    (``keep_tau``), chunks of whole blocks of at most ``size`` runs, small enough that
    every thread has one; else one range of whole blocks of ``lanes`` runs per thread."""
    if keep_tau:                    # at most ``size``, and enough chunks for the threads
        share = -(-n_runs // max(1, int(threads)))
        size = max(lanes, min(size, -(-share // lanes) * lanes))
        return [(lo, min(n_runs, lo + size)) for lo in range(0, n_runs, size)]
    n_blocks = -(-n_runs // lanes)
    per = -(-n_blocks // max(1, int(threads))) * lanes
    return [(lo, min(n_runs, lo + per)) for lo in range(0, n_runs, per)]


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
