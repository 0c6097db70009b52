"""``ltsmc bench``: what a user waits for, measured in one process, with ratios.

Workload: the paper's SMC scenario with a boundary layer and the 40 % disturbance, RK4
with one substep at 1 kHz, every run its own seed.  Rows (best of ``repeat`` timings):

* ``engine``: :func:`ltsmc.simulate` of the batch, metrics off, every 100th sample kept
  (the split engine: core, model ops and law compiled as units of their own);
* ``engine_fused``: the same on the fused kernel (``engine_name = "fused"``: the law
  inlined into the whole loop, one kernel per law), the split engine's yardstick;
* ``engine_metrics``: :func:`ltsmc.simulate_metrics` (metrics from every sample, in the
  loop; spectra by FFT per chunk of runs), i.e. ``record = "metrics"``;
* ``whole_run``: ``ltsmc run`` of the same scenario with ``batch`` runs and ``record =
  "metrics"``, as a fresh process (start-up, cache load, metrics, files written), and its
  peak resident memory;
* ``cli_help`` (minus ``python -c pass``) and ``tiny_run`` (1 run, 0.01 s, with and
  without its ``figure.png``), fresh processes;
* ``limit_vector`` and ``limit_scalar``: two minimal loops written here, of the same
  formulas and law (SMC sat, held noise, RK4), without recording, metrics or divergence
  checks: one vectorised across runs like the engine, one a run at a time (the structure
  of the engine before it was vectorised).  The ratio engine / limit_vector is what the
  engine's generality costs;
* baselines: the numpy reference engine with a batch of one (a per-run Python loop), and
  roboticstoolbox's ``accel`` in the same RK4 loop, as simulated seconds per wall second.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable

import numba
import numpy as np

from ..engine import blocks
from ..engine import puma_integrator
from ..engine import kernels
from ..engine import providers
from ..util.kernelcache import kernel_cache
from ..controllers import interface as li
from ..controllers.smc import SMC, smc_law_n

__all__ = ["run_bench", "format_report"]

EVALS_PER_STEP = 4  # RK4, one substep
SCENARIO = "paper-smc-noise"


# ------------------------------------------------------------------------ limit loops
# The shipped SMC law (the law interface) on the explicit PUMA, without recording, metrics
# or divergence checks; gains and diagnostics by the names SMC declares.
_LAYOUTS = li.law_layouts(SMC())
_G_MAKE = li.named_rows("Gains", _LAYOUTS[0])[1]
_D_MAKE = li.named_rows("Diagnostics", _LAYOUTS[1])[1]


def _limit_scalar_py(o, G, PH, P, R, RD, RDD, noise, ratio, dt, fr, out, lo, hi):
    n = R.shape[0]
    one = range(1)
    g = _G_MAKE(G[:, :1])
    for b in range(lo, hi):
        q = np.zeros((3, 1))
        qd = np.zeros((3, 1))
        st = np.zeros((3, 1))
        sn = np.zeros((3, 1))
        tau = np.empty((3, 1))
        dg = np.empty((7, 1))
        nm = li.Model(li.EXPLICIT, 3, PH[:, :1], np.zeros((1, 3, 1)), np.zeros((3, 1)),
                      np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)),
                      np.zeros((3, 3, 1)), 0.0)
        u = np.empty(3)
        x = np.zeros(3)
        v = np.zeros(3)
        for k in range(n - 1):
            for i in range(3):
                q[i, 0] = x[i]
                qd[i, 0] = v[i]
            smc_law_n(li.Context(3, dt, o, q, qd, R[k], RD[k], RDD[k], st, sn, tau, False,
                                 True), g, nm, _D_MAKE(dg), one)
            st, sn = sn, st
            for i in range(3):
                u[i] = tau[i, 0] + noise[k // ratio, i, b]
            x[0], x[1], x[2], v[0], v[1], v[2] = puma_integrator.rk4_step(
                P, 0, x[0], x[1], x[2], v[0], v[1], v[2], u[0], u[1], u[2], dt, fr)
        for i in range(3):
            out[i, b] = x[i]


def _limit_vector_py(o, G, PH, P, R, RD, RDD, noise, ratio, dt, fr, out, lo, hi):
    n = R.shape[0]
    W = G.shape[1]
    lanes = range(W)
    g = _G_MAKE(G)
    for b0 in range(lo, hi, W):
        nl = min(W, hi - b0)
        # every per-lane array a row-slice of one buffer with constant offsets (as in the
        # engine: separate arrays are unrelated pointers, and the lane loops stay scalar)
        WS = np.zeros((85, W))
        q, qd, st, sn, tau = WS[0:3], WS[3:6], WS[6:9], WS[9:12], WS[12:15]
        dg, U = WS[15:22], WS[22:25]
        K = WS[25:58].reshape((11, 3, W))
        Wp = WS[58:61].reshape((1, 3, W))  # the rigid-body plant's work rows (unused here)
        Zp = WS[61:64]
        Mp = WS[64:73].reshape((3, 3, W))
        nm = li.Model(li.EXPLICIT, 3, PH, Wp, WS[73:76], WS[76:79], WS[79:82], WS[82:85],
                      Mp, 0.0)
        for k in range(n - 1):
            smc_law_n(li.Context(3, dt, o, q, qd, R[k], RD[k], RDD[k], st, sn, tau, False,
                                 True), g, nm, _D_MAKE(dg), lanes)
            st, sn = sn, st
            kd = k // ratio
            for i in range(3):
                for l in lanes:
                    U[i, l] = tau[i, l] + noise[kd, i, b0 + min(l, nl - 1)]
            providers._rk4_explicit(P, li.EXPLICIT, 3, q, qd, U, U, dt, 1, K, Wp, Mp, Zp,
                                    lanes, fr, 0.0, K, 0)
        for i in range(3):
            for l in range(nl):
                out[i, b0 + l] = q[i, l]


_CACHE = f"bench-{kernels._digest()}"
with kernel_cache(_CACHE):
    _limit_scalar = numba.njit(cache=True, nogil=True, error_model="numpy")(_limit_scalar_py)
    _limit_vector = numba.njit(cache=True, nogil=True, error_model="numpy")(_limit_vector_py)


def _limit_args(batch: int, duration: float):
    from ..scenarios.scenario import load_scenario, shipped_scenario_path
    from ..engine.inputs import n_samples_for, run_streams

    sc = load_scenario(shipped_scenario_path(SCENARIO))
    ctrl, dist = sc.controller, sc.disturbance
    dt = sc.simulation.control_dt
    n = n_samples_for(duration, dt)
    R, RD, RDD = (np.ascontiguousarray(a) for a in sc.reference.evaluate(np.arange(n) * dt))
    ratio = int(round(dist.hold / dt))
    n_held = (n - 1) // ratio + 1
    noise = np.stack([dist.values(run_streams(0, b).disturbance, n_held, dist.hold)
                      for b in range(batch)], axis=-1).copy()          # (n_held, 3, B)
    W = blocks.LANES
    o = tuple(ctrl.options())
    G = np.repeat(ctrl.gains_vector()[:, None], W, 1).copy()
    PH = np.repeat(ctrl.model.params[:, None], W, 1).copy()
    from ..plant.friction import NO_FRICTION
    return (o, G, PH, PH.copy(), R, RD, RDD, noise, ratio, dt, NO_FRICTION.copy(),
            np.empty((3, batch)))


def _run_limit(fn, args, batch: int, threads: int, options: tuple = blocks._LLVM_OPTIONS
               ) -> None:
    kernels._compile(fn, _CACHE, tuple(numba.typeof(a) for a in (*args, 0, 0)), options)
    bounds = np.linspace(0, batch, threads + 1).round().astype(int)
    bounds = [min(batch, int(-(-b // blocks.LANES) * blocks.LANES)) for b in bounds]
    spans = [(lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:]) if hi > lo]
    if len(spans) == 1:
        fn(*args, *spans[0])
        return
    with ThreadPoolExecutor(len(spans)) as pool:
        for f in [pool.submit(fn, *args, lo, hi) for lo, hi in spans]:
            f.result()


# ------------------------------------------------------------------------ helpers
def _best(fn: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


_WRAPPER = """
import json, resource, subprocess, sys, time
t0 = time.perf_counter()
res = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
wall = time.perf_counter() - t0
print(json.dumps({"wall": wall, "rc": res.returncode, "err": res.stderr.decode()[-2000:],
                  "rss": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}))
"""


def _process(cmd: list[str], cwd: str, env: dict[str, str] | None = None
             ) -> tuple[float, float]:
    """Wall time (s) and peak resident memory (MB) of one fresh process (``env``: its
    environment, this process's when None).

    The process is started from a small wrapper process: a child forked directly from
    this (large) process would report this process's memory as its own peak."""
    import json
    out = subprocess.run([sys.executable, "-c", _WRAPPER, *cmd], cwd=cwd, check=True,
                         capture_output=True, text=True, env=env).stdout
    r = json.loads(out)
    if r["rc"] != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {r['err']}")
    return r["wall"], r["rss"] / 1024


def _rtb_rate(duration: float) -> float | None:
    """Simulated seconds per wall second of an RK4 loop around roboticstoolbox's accel."""
    try:
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import roboticstoolbox as rtb
    except ImportError:
        return None
    robot = rtb.models.DH.Puma560()
    dt = 1e-3
    n = max(1, int(round(duration / dt)))
    q, qd, tau = np.zeros(6), np.zeros(6), np.zeros(6)

    def loop():
        nonlocal q, qd
        for _ in range(n):
            a1 = robot.accel(q, qd, tau)
            a2 = robot.accel(q + dt / 2 * qd, qd + dt / 2 * a1, tau)
            a3 = robot.accel(q + dt / 2 * (qd + dt / 2 * a1), qd + dt / 2 * a2, tau)
            a4 = robot.accel(q + dt * (qd + dt / 2 * a2), qd + dt * a3, tau)
            q = q + dt * qd + dt * dt / 6 * (a1 + a2 + a3)
            qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)

    return n * dt / _best(loop, 1)


def _cpu_flags() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                return " ".join(f for f in ("avx2", "fma", "avx512f") if f in flags)
    except OSError:
        pass
    return ""


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


# ------------------------------------------------------------------------ the bench
def run_bench(batch: int = 1000, duration: float = 10.0, threads: int = 2, repeat: int = 3,
              with_rtb: bool = True, with_processes: bool = True,
              progress: bool = True, fused: bool = True) -> dict[str, Any]:
    """Run the benchmark and return its figures (``progress``: say what runs, on stderr;
    ``fused``: time the fused kernel beside the split engine, compiling it once)."""
    from ..scenarios.scenario import load_scenario, shipped_scenario_path
    from ..engine.run import simulate, simulate_metrics

    def say(msg: str) -> None:
        if progress:
            print(msg, file=sys.stderr, flush=True)

    sc = load_scenario(shipped_scenario_path(SCENARIO))
    ctrl, dist = sc.controller, sc.disturbance
    steps = int(round(duration / sc.simulation.control_dt))
    kw = dict(disturbance=dist, seed=0, duration=duration, threads=threads)
    t0 = time.perf_counter()
    simulate(ctrl, disturbance=dist, duration=0.01)
    compile_s = time.perf_counter() - t0
    rows: dict[str, float] = {}
    say(f"kernel compile or cache load: {compile_s:.2f} s; timing best of {repeat}")

    say(f"engine: {batch} runs x {duration:g} s, {threads} threads ...")
    rows["engine"] = _best(lambda: simulate(ctrl, batch=batch, metrics=False,
                                            record_every=max(1, steps // 100), **kw), repeat)
    rows["engine_1_thread"] = _best(lambda: simulate(
        ctrl, batch=batch, metrics=False, record_every=max(1, steps // 100),
        **{**kw, "threads": 1}), 1)
    if fused:
        say("the fused kernel (the law inlined into the whole loop; compiled once) ...")
        simulate(ctrl, disturbance=dist, duration=0.01, engine_name="fused")
        rows["engine_fused"] = _best(lambda: simulate(
            ctrl, batch=batch, metrics=False, record_every=max(1, steps // 100),
            engine_name="fused", **kw), repeat)
    say("engine with metrics in the loop ...")
    rows["engine_metrics"] = _best(lambda: simulate_metrics(ctrl, batch=batch, **kw), repeat)
    rows["one_run"] = _best(lambda: simulate(ctrl, batch=1, metrics=False, **kw), repeat)

    say("limit loops ...")
    largs = _limit_args(batch, duration)
    rows["limit_vector"] = _best(lambda: _run_limit(_limit_vector, largs, batch, threads,
                                                    kernels._LLVM_OPTIONS), repeat)
    rows["limit_scalar"] = _best(lambda: _run_limit(_limit_scalar, largs, batch, threads), 1)

    peak_mb = None
    if with_processes:
        say("fresh processes: ltsmc run, ltsmc --help, a tiny run ...")
        cli = [sys.executable, "-m", "ltsmc.cli"]
        with tempfile.TemporaryDirectory() as tmp:
            text = shipped_scenario_path(SCENARIO).read_text()
            big = Path(tmp, "bench.toml")
            big.write_text(text.replace("seed = 0", f"seed = 0\nbatch = {batch}\n"
                                        f"record = \"metrics\"").replace(
                "duration = 10.0", f"duration = {duration:g}"))
            tiny = Path(tmp, "tiny.toml")
            tiny.write_text('name = "tiny"\n[simulation]\nduration = 0.01\n')
            runs = [_process([*cli, "run", str(big), "--out", "out", "--overwrite"], tmp)
                    for _ in range(repeat)]
            rows["whole_run"] = min(w for w, _ in runs)
            peak_mb = max(m for _, m in runs)
            rows["python_start"] = min(_process([sys.executable, "-c", "pass"], tmp)[0]
                                       for _ in range(5))
            rows["cli_help"] = min(_process([*cli, "--help"], tmp)[0] for _ in range(5))
            rows["tiny_run"] = min(_process([*cli, "run", str(tiny), "--out", "tiny",
                                             "--overwrite"], tmp)[0] for _ in range(repeat))
            rows["tiny_run_no_figure"] = min(
                _process([*cli, "run", str(tiny), "--out", "tiny", "--overwrite",
                          "--no-figure"], tmp)[0] for _ in range(repeat))

    say("baselines ...")
    base_dur = min(duration, 0.5)
    py_s = _best(lambda: simulate(ctrl, disturbance=dist, duration=base_dur, batch=1,
                                  engine_name="reference", metrics=False), 1)
    py_rate = base_dur / py_s
    rtb_rate = _rtb_rate(min(duration, 0.2)) if with_rtb else None
    rate = batch * duration / rows["engine"]
    evals = batch * steps * EVALS_PER_STEP
    return {
        "workload": f"{SCENARIO}: SMC sat, 40 % noise, RK4 substeps 1, 1 kHz",
        "batch": batch, "duration_s": duration, "threads": threads, "repeat": repeat,
        "compile_or_cache_load_s": compile_s,
        "wall_s": rows,
        "ratios": {
            "engine / limit_vector": rows["engine"] / rows["limit_vector"],
            **({"engine (split) / engine_fused": rows["engine"] / rows["engine_fused"]}
               if fused else {}),
            "engine_metrics / engine": rows["engine_metrics"] / rows["engine"],
            "limit_scalar / limit_vector": rows["limit_scalar"] / rows["limit_vector"],
            "engine_1_thread / engine": rows["engine_1_thread"] / rows["engine"],
            **({"whole_run - engine_metrics [s]": rows["whole_run"] - rows["engine_metrics"],
                "cli_help - python_start [s]": rows["cli_help"] - rows["python_start"]}
               if "whole_run" in rows else {}),
            "engine vs per-run python loop": rate / py_rate,
            **({"engine vs roboticstoolbox accel loop": rate / rtb_rate} if rtb_rate else {}),
        },
        "ns_per_model_evaluation": rows["engine"] * threads / evals * 1e9,
        "whole_run_peak_rss_mb": peak_mb,
        "sim_seconds_per_wall_second": rate,
        "baseline_python_loop_rate": py_rate,
        "baseline_rtb_accel_rate": rtb_rate,
        "machine": {"cpus": os.cpu_count(), "cpu": _cpu_name(), "flags": _cpu_flags(),
                    "platform": platform.platform(), "python": platform.python_version(),
                    "numpy": np.__version__, "numba": numba.__version__},
    }


def format_report(r: dict[str, Any]) -> str:
    """The bench result as a text table with the ratios."""
    w = r["wall_s"]
    lines = [f"ltsmc bench: {r['workload']}; {r['batch']} runs x {r['duration_s']:g} s, "
             f"{r['threads']} threads, best of {r['repeat']}",
             f"machine: {r['machine']['cpu']} ({r['machine']['cpus']} CPUs; "
             f"{r['machine']['flags']})", "", f"{'row':<34}{'wall [s]':>10}"]
    for k, v in w.items():
        lines.append(f"{k:<34}{v:>10.3f}")
    lines += ["", f"{'ratio':<44}{'value':>10}"]
    for k, v in r["ratios"].items():
        lines.append(f"{k:<44}{v:>10.3g}")
    lines.append(f"{'ns per model evaluation per thread':<44}"
                 f"{r['ns_per_model_evaluation']:>10.3g}")
    if r.get("whole_run_peak_rss_mb"):
        lines.append(f"{'peak RSS of the whole run [MB]':<44}"
                     f"{r['whole_run_peak_rss_mb']:>10.0f}")
    return "\n".join(lines)
