"""``ltsmc bench``: speed of the batch engine against baselines run in the same process.

Workload (issue 5): the paper's SMC scenario with boundary layer and the 40 % disturbance,
RK4 with one substep at 1 kHz; every run has its own seed.  Baselines:

* ``python_loop``: the project's own model and controller in a plain per-run Python loop
  (the numpy reference engine with a batch of one), timed on a shorter run and compared
  as simulated seconds per wall second;
* ``rtb_accel``: roboticstoolbox's ``accel`` of its ``Puma560`` inside the same RK4 loop
  (when roboticstoolbox is installed), also per model evaluation.
"""

from __future__ import annotations

import os
import platform
import resource
import sys
import time
import tracemalloc
from typing import Any

import numpy as np

from .experiments.scenario import load_scenario, shipped_scenario_path
from .simulate import simulate

__all__ = ["run_bench"]

EVALS_PER_STEP = 4  # RK4, one substep


def _workload():
    return load_scenario(shipped_scenario_path("paper-smc-noise"))


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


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
    q, qd = np.zeros(6), np.zeros(6)
    tau = np.zeros(6)

    def f(x, v):
        return robot.accel(x, v, tau)

    def loop():
        nonlocal q, qd
        for _ in range(n):
            a1 = f(q, qd)
            a2 = f(q + dt / 2 * qd, qd + dt / 2 * a1)
            a3 = f(q + dt / 2 * (qd + dt / 2 * a1), qd + dt / 2 * a2)
            a4 = f(q + dt * (qd + dt / 2 * a2), qd + dt * a3)
            q = q + dt * qd + dt * dt / 6 * (a1 + a2 + a3)
            qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)

    return n * dt / _timed(loop)


def run_bench(batch: int = 1000, duration: float = 10.0, with_rtb: bool = True,
              progress: bool = True) -> dict[str, Any]:
    """Run the benchmark; print a table (``progress``) and return the figures as a dict."""
    def say(msg: str) -> None:
        if progress:
            print(msg, file=sys.stderr, flush=True)

    sc = _workload()
    ctrl, dist = sc.controller, sc.disturbance
    kw = dict(disturbance=dist, seed=0, record_every=max(1, int(round(duration / 1e-3)) // 100))
    compile_s = _timed(lambda: simulate(ctrl, duration=0.01, **kw))
    say(f"compile / cache load: {compile_s:.2f} s")

    one_s = min(_timed(lambda: simulate(ctrl, duration=duration, batch=1, **kw))
                for _ in range(3))
    tracemalloc.start()
    wall = _timed(lambda: simulate(ctrl, duration=duration, batch=batch, **kw))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    wall_1t = _timed(lambda: simulate(ctrl, duration=duration, batch=min(batch, 256), threads=1,
                                      **kw)) / min(batch, 256) * batch
    steps = int(round(duration / 1e-3))
    evals = batch * steps * EVALS_PER_STEP
    rate = batch * duration / wall
    say(f"batch of {batch} x {duration:g} s: {wall:.2f} s wall ({wall / batch * 1e3:.2f} ms/run, "
        f"{rate:,.0f} simulated s per wall s, {wall / evals * 1e9:.0f} ns per model evaluation)")

    # linearity: cost per run-second at a quarter, half and the full batch, and half duration
    lin = {}
    for b, d in ((max(1, batch // 4), duration), (max(1, batch // 2), duration),
                 (batch, duration / 2)):
        w = _timed(lambda b=b, d=d: simulate(ctrl, duration=d, batch=b, **kw))
        lin[f"batch={b},duration={d:g}"] = w / (b * d) * 1e3
    lin[f"batch={batch},duration={duration:g}"] = wall / (batch * duration) * 1e3
    say("wall ms per simulated run-second: " + ", ".join(f"{k}: {v:.3f}" for k, v in lin.items()))

    base_dur = min(duration, 0.5)
    py_s = _timed(lambda: simulate(ctrl, duration=base_dur, batch=1, engine_name="reference",
                                   **{**kw, "record_every": 1}))
    py_rate = base_dur / py_s
    say(f"baseline python loop: {py_rate:.3f} simulated s per wall s")
    rtb_rate = _rtb_rate(min(duration, 0.2)) if with_rtb else None
    if rtb_rate is not None:
        say(f"baseline roboticstoolbox accel loop: {rtb_rate:.4f} simulated s per wall s")
    return {
        "workload": "paper-smc-noise: SMC sat, 40 % noise, RK4 substeps 1, 1 kHz",
        "batch": batch,
        "duration_s": duration,
        "wall_s": wall,
        "wall_s_one_thread": wall_1t,
        "per_run_ms": wall / batch * 1e3,
        "single_run_ms": one_s * 1e3,
        "compile_s": compile_s,
        "sim_seconds_per_wall_second": rate,
        "model_evaluations": evals,
        "ns_per_model_evaluation": wall / evals * 1e9,
        "peak_memory_mb": peak / 2**20,
        "linearity_ms_per_run_second": lin,
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "baseline_python_loop_rate": py_rate,
        "speedup_vs_python_loop": rate / py_rate,
        "baseline_rtb_accel_rate": rtb_rate,
        "speedup_vs_rtb_accel": (rate / rtb_rate) if rtb_rate else None,
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                    "python": platform.python_version(), "numpy": np.__version__},
    }
