"""``ltsmc reproduce``: the paper's experiment, its metrics, figures 3-7 and the report."""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

import numpy as np
from pathlib import Path

from ..records import plotting
from ..records.metrics import METRIC_UNITS, StepMetrics, compute_metrics
from ..records.trajectory import Trajectory, atomic_write_text
from .claims import evaluate_claims
from ..scenarios.outputs import csv_text, dumps_json
from .runs import (CONTINUOUS_MAX_EVALS, CONTINUOUS_RUNS, LANES, LONG_DURATION, LONG_RUN,
                         QUICK_DURATION, ROBUST_CONDITIONS, ROBUST_SEEDS, RUNS, Run)
from .report import build_report
from .report_drives import DRIVES_RUNS, run_drives
from .report_real import run_real
from .report_tuned import run_tuned
from ..scenarios.scenario import Scenario, load_scenario, shipped_scenario_path
from .side_by_side import side_by_side

__all__ = ["reproduce", "RUNS", "Run"]


CSV_FIELDS = ("scenario", "controller", "joint", "rise_time", "overshoot_pct", "settling_time",
              "steady_state_error", "final_error", "rms_full", "rms_ss", "tv_per_s", "hf_power",
              "switch_rate", "reaching_time", "reaching_bound", "effort_rms")


def _say(progress: bool, msg: str) -> None:
    if progress:
        print(msg, file=sys.stderr, flush=True)


def run_all(quick: bool, progress: bool, out: Path
            ) -> tuple[dict[str, Scenario], dict[str, Trajectory], dict[str, StepMetrics]]:
    names = list(dict.fromkeys(r.scenario for r in RUNS))
    scenarios, trajs, metrics = {}, {}, {}
    t0 = time.perf_counter()

    def one(name: str) -> tuple[Scenario, Trajectory, StepMetrics, float]:
        sc = load_scenario(shipped_scenario_path(name))
        if quick:
            sc = sc.replace({"simulation.duration": QUICK_DURATION})
        t1 = time.perf_counter()
        tr = sc.run()
        run_dir = out / "runs" / name
        tr.save(run_dir / "trajectory.npz")
        atomic_write_text(run_dir / "scenario.resolved.toml", sc.to_toml())
        return sc, tr, compute_metrics(tr), time.perf_counter() - t1

    # one thread per core: each scenario is one small batch, one block of lanes
    for i, (name, (sc, tr, m, wall)) in enumerate(zip(names, side_by_side(one, names)), 1):
        scenarios[name], trajs[name], metrics[name] = sc, tr, m
        _say(progress, f"[{i:2d}/{len(names)}] {name:24s} {wall:6.2f} s")
    _say(progress, f"simulated {len(names)} scenarios in {time.perf_counter() - t0:.1f} s")
    return scenarios, trajs, metrics


def _records(scenarios, metrics) -> list[dict]:
    rows = []
    for name, m in metrics.items():
        ctrl = scenarios[name].resolved["controller"]["type"]
        for rec in m.records(scenario=name, controller=ctrl):
            rows.append({k: rec[k] for k in CSV_FIELDS})
    return rows


def run_robustness(quick: bool) -> dict[tuple[str, str], StepMetrics]:
    """The paper's two noisy scenarios over ``ROBUST_SEEDS`` seeds under each condition of
    ``ROBUST_CONDITIONS`` (plant different from the nominal model, a payload, measurement
    noise).  Run i of every cell draws the same disturbance, plant and sensor noise, so
    SMC and LTSMC are compared on paired runs."""
    cells = {}
    for law, name in (("SMC", "paper-smc-noise"), ("LTSMC", "paper-ltsmc-noise")):
        base = load_scenario(shipped_scenario_path(name))
        for cond, changes in ROBUST_CONDITIONS:
            cells[(cond, law)] = base.replace(
                {**changes, "simulation.batch": 8 if quick else ROBUST_SEEDS,
                 "simulation.record": "metrics",
                 **({"simulation.duration": QUICK_DURATION} if quick else {})})
    return dict(zip(cells, side_by_side(
        lambda sc: sc.run_metrics(raise_on_failure=False, lanes=LANES), cells.values())))


def run_continuous(quick: bool) -> dict[str, dict]:
    """The paper's scenarios in continuous time with RK45 (ode45's method; see
    ``paper/continuous.py``), each stopped after ``CONTINUOUS_MAX_EVALS``
    right-hand-side evaluations if its step size collapses."""
    from .continuous import continuous_run
    out = {}
    for name in CONTINUOUS_RUNS:
        sc = load_scenario(shipped_scenario_path(name))
        out[name] = continuous_run(sc, t_end=QUICK_DURATION if quick else None,
                                   max_evals=1000 if quick else CONTINUOUS_MAX_EVALS)
    return out


def run_long(quick: bool) -> tuple[Scenario, Trajectory]:
    """The paper's SMC scenario over ``LONG_DURATION`` s (joint 2's reaching phase)."""
    sc = load_scenario(shipped_scenario_path("paper-smc")).replace(
        {"simulation.duration": QUICK_DURATION * 2 if quick else LONG_DURATION,
         "name": LONG_RUN})
    return sc, sc.run()


def make_figures(trajs: dict[str, Trajectory], fig_dir: Path,
                 scenarios: dict[str, Scenario] | None = None) -> dict[str, Path]:
    p = {k: trajs[k] for k in ("paper-smc", "paper-ltsmc", "paper-smc-noise", "paper-ltsmc-noise")}
    clean = [("SMC", p["paper-smc"]), ("LTSMC", p["paper-ltsmc"])]
    noisy = [("SMC", p["paper-smc-noise"]), ("LTSMC", p["paper-ltsmc-noise"])]
    # {SMC, LTSMC} x {sat, sign}: smooth laws drawn on top of chattering ones
    grid_clean = [("SMC, sat", p["paper-smc"]), ("LTSMC, sat", trajs["ltsmc-sat"]),
                  ("SMC, sign", trajs["smc-sign"]), ("LTSMC, sign", p["paper-ltsmc"])]
    grid_noisy = [("SMC, sat", p["paper-smc-noise"]), ("LTSMC, sat", trajs["ltsmc-sat-noise"]),
                  ("SMC, sign", trajs["smc-sign-noise"]),
                  ("LTSMC, sign", p["paper-ltsmc-noise"])]
    figs = {
        "fig3": plotting.joint_figure(clean, "q", "Fig. 3: tracking, no disturbance",
                                      "q [rad]", reference=True),
        "fig4": plotting.joint_figure(noisy, "q", "Fig. 4: tracking, 40 % disturbance",
                                      "q [rad]", reference=True),
        "fig5": plotting.torque_figure(grid_clean, "Fig. 5: controller torque, no "
                                                   "disturbance, {SMC, LTSMC} x {sat, sign}"),
        "fig6": plotting.torque_figure(grid_noisy, "Fig. 6: controller torque (excluding d), "
                                                   "40 % disturbance, {SMC, LTSMC} x {sat, sign}"),
        "fig7": plotting.joint_figure(grid_clean, "e", "Fig. 7: tracking error, no "
                                      "disturbance, {SMC, LTSMC} x {sat, sign}", "e [rad]",
                                      log_abs=True),
        "sliding": plotting.diagnostics_figure(clean, "S, alpha, lambda_tune and V(t), "
                                                      "no disturbance"),
        "sliding_noise": plotting.diagnostics_figure(noisy, "S, alpha, lambda_tune and V(t), "
                                                            "40 % disturbance"),
    }
    groups = []
    for g in ("K_alpha", "alpha_law", "SMC variants", "noise sample time", "control_dt"):
        groups.append((g, [(r.label, trajs[r.scenario]) for r in RUNS if r.group == g]))
    figs["sensitivity"] = plotting.sensitivity_figure(groups, "Sensitivity runs: |e(t)| per joint")
    if LONG_RUN in trajs:
        long = trajs[LONG_RUN]
        k0 = int(np.flatnonzero(long.q_ref[0, :, 1] != long.q_ref[0, 0, 1])[0])
        bound = float(abs(long.diagnostics["S"][0, k0, 1]) / long.diagnostics["eta"][0, k0, 1])
        phi = float(scenarios[LONG_RUN].controller.phi[1]) if scenarios else 0.1
        figs["reaching"] = plotting.reaching_figure(
            long, 1, bound, phi, f"Joint 2's reaching phase, paper SMC over "
                                 f"{long.t[-1]:g} s")
    return {k: plotting.save_figure(f, fig_dir / f"{k}.png") for k, f in figs.items()}


@contextmanager
def _child():
    """One spawned child process (a fresh interpreter, working on the other core), or
    ``None`` on one core; left without waiting for what it still runs."""
    import multiprocessing as mp
    import os
    from concurrent.futures import ProcessPoolExecutor
    if (os.cpu_count() or 1) < 2:
        yield None
        return
    pool = ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"))
    try:
        yield pool
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _aside(pool, fn, *args):
    """``fn(*args)`` submitted to the child ``pool`` (jobs run there one after another);
    ``None`` without a child."""
    return None if pool is None else pool.submit(fn, *args)


def _joined(job, fn, *args, what: str, progress: bool):
    """The child's ``fn(*args)``, or ``fn(*args)`` here if there is no child or it failed:
    the same computation, so the same numbers (and the same figures)."""
    if job is not None:
        try:
            return job.result()
        except Exception as err:        # a child that died, or results that failed to
            _say(progress, f"{what}: the child process failed ({type(err).__name__}: "
                           f"{err}); running it here")     # cross the process boundary
    return fn(*args)


def reproduce(out: Path, quick: bool = False, progress: bool = True) -> Path:
    """Run everything and write the outputs under ``out``; return the report path."""
    import threading
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    got: dict = {}

    def continuous_beside() -> None:
        t_c = time.perf_counter()
        try:
            got["runs"] = run_continuous(quick)
        except BaseException as err:          # raised in the main thread below
            got["error"] = err
        got["wall"] = time.perf_counter() - t_c

    # the continuous-time runs are Python and numpy (they hold the GIL, one core's work);
    # the compiled runs release it: run beside them, they use what the kernels leave.  A
    # daemon thread, so that Ctrl-C ends the command at once instead of after them
    beside = threading.Thread(target=continuous_beside, name="ltsmc-continuous", daemon=True)
    beside.start()
    # the drives section (the six-joint PUMA: its own core, plants, model and laws, most
    # of an empty cache's wait) in a child process from the start, beside the paper's
    # runs; then, in the same child, the paper's figures (matplotlib: ~20 s of a warm
    # run), beside the robustness, tuned and real runs
    with _child() as pool:
        drives_job = _aside(pool, run_drives)
        scenarios, trajs, metrics = run_all(quick, progress, out)
        sc_long, tr_long = run_long(quick)
        all_trajs = {**trajs, LONG_RUN: tr_long}
        all_scenarios = {**scenarios, LONG_RUN: sc_long}
        fig_args = (all_trajs, out / "figures", all_scenarios)
        figures_job = _aside(pool, make_figures, *fig_args)
        t_rob = time.perf_counter()
        robust = run_robustness(quick)
        _say(progress, f"robustness: {len(robust)} batches of seeded runs in "
                       f"{time.perf_counter() - t_rob:.1f} s")
        tuned = run_tuned(quick, QUICK_DURATION)
        t_r = time.perf_counter()
        real = run_real(quick, QUICK_DURATION)
        if real is not None:
            _say(progress, "tuned laws under drive limits and quantised, delayed sensing: "
                           f"evaluated in {time.perf_counter() - t_r:.1f} s")
        t_d = time.perf_counter()
        where = ", in a child process since the start" if pool is not None else ""
        _say(progress, f"the arm with its drives (puma560-drives) and the chattering study: "
                       f"{DRIVES_RUNS} runs on the six-joint PUMA{where} (the first compiles its "
                       "plants and laws, minutes) ...")
        drives = _joined(drives_job, run_drives, what="the drives section", progress=progress)
        _say(progress, f"the arm with its drives and the chattering study: {DRIVES_RUNS} runs, "
                       f"waited {time.perf_counter() - t_d:.1f} s for them")
        beside.join()
        if "error" in got:
            raise got["error"]
        continuous, wall_c = got["runs"], got["wall"]
        _say(progress, f"continuous-time (RK45) runs in {wall_c:.1f} s (beside the others)")
        rows = _records(scenarios, metrics)
        atomic_write_text(out / "metrics.csv", csv_text(rows, CSV_FIELDS, units=True))
        atomic_write_text(out / "metrics.json", dumps_json({"fields": list(CSV_FIELDS),
                                                            "units": dict(METRIC_UNITS),
                                                            "records": rows}))
        paper = {("no disturbance", "SMC"): metrics["paper-smc"],
                 ("no disturbance", "LTSMC"): metrics["paper-ltsmc"],
                 ("40% disturbance", "SMC"): metrics["paper-smc-noise"],
                 ("40% disturbance", "LTSMC"): metrics["paper-ltsmc-noise"],
                 ("no disturbance", "SMC sat"): metrics["paper-smc"],
                 ("no disturbance", "LTSMC sign"): metrics["paper-ltsmc"],
                 ("no disturbance", "SMC sign"): metrics["smc-sign"],
                 ("no disturbance", "LTSMC sat"): metrics["ltsmc-sat"],
                 ("40% disturbance", "SMC sat"): metrics["paper-smc-noise"],
                 ("40% disturbance", "LTSMC sign"): metrics["paper-ltsmc-noise"],
                 ("40% disturbance", "SMC sign"): metrics["smc-sign-noise"],
                 ("40% disturbance", "LTSMC sat"): metrics["ltsmc-sat-noise"]}
        claims = evaluate_claims(paper)
        atomic_write_text(out / "claims.csv", csv_text([c.as_dict() for c in claims]))
        _say(progress, "drawing figures ...")
        figures = _joined(figures_job, make_figures, *fig_args, what="the figures",
                          progress=progress)
    doc = build_report(all_scenarios, all_trajs, {**metrics, LONG_RUN: tr_long.metrics},
                       claims, figures, out, quick, robust=robust, continuous=continuous,
                       tuned=tuned, real=real, drives=drives)
    atomic_write_text(out / "report.md", doc.markdown())
    atomic_write_text(out / "report.html", doc.html())
    _say(progress, f"wrote {out}/report.html, report.md, metrics.csv/json, claims.csv, "
                   f"figures/ in {time.perf_counter() - t0:.1f} s")
    return out / "report.md"
