"""What ``ltsmc run`` writes: trajectory, resolved scenario, metrics (atomically)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..records.metrics import (METRIC_DESCRIPTIONS, METRIC_FIELDS, METRIC_UNITS, StepMetrics,
                       compute_metrics, csv_header)
from ..records.trajectory import atomic_write_text
from .scenario import Scenario

__all__ = ["write_run", "run_metrics", "metrics_json", "dumps_json", "csv_text"]

def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return _clean(x.item())
    return x


def csv_text(rows: list[dict], fields: list[str] | tuple[str, ...] | None = None,
             units: bool = False) -> str:
    """CSV with a header; NaN written as ``nan``, None as an empty cell.  With ``units``
    the metric columns are headed ``name [unit]`` (e.g. ``rise_time [s]``)."""
    import csv
    import io
    if fields is None:
        fields = list(rows[0]) if rows else []
    fields = list(fields)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([csv_header(f) if units else f for f in fields])
    for r in rows:
        w.writerow(["nan" if isinstance(v, float) and math.isnan(v) else
                    ("" if v is None else v) for v in (r.get(f) for f in fields)])
    return buf.getvalue()


def dumps_json(obj: Any, compact: bool = False) -> str:
    """Strict JSON (NaN and infinity written as null); ``compact`` writes one line, with
    json's C encoder (an indented dump of a 1,000-run metrics file takes 0.3 s)."""
    if compact:
        return json.dumps(_clean(obj), separators=(",", ":"), allow_nan=False) + "\n"
    return json.dumps(_clean(obj), indent=2, allow_nan=False) + "\n"


def run_metrics(scenario: Scenario, engine_name: str = "fast") -> StepMetrics:
    """Metrics of all runs of a scenario, computed in the loop without keeping any
    trajectory (``record = "metrics"``)."""
    return scenario.run_metrics(engine_name=engine_name)


def metrics_json(scenario: Scenario, m: StepMetrics) -> dict:
    """The ``metrics.json`` document of one scenario run."""
    controller = scenario.resolved["controller"]["type"]
    return {
        "scenario": scenario.name,
        "controller": controller,
        "seed": scenario.simulation.seed,
        "batch": scenario.simulation.batch,
        "fields": list(METRIC_FIELDS),
        "units": dict(METRIC_UNITS),
        "descriptions": dict(METRIC_DESCRIPTIONS),
        "mean_over_runs": {k: v.tolist() for k, v in m.mean_over_runs().items()},
        "records": m.records(scenario=scenario.name, controller=controller),
    }


def write_run(scenario: Scenario, out: Path, engine_name: str = "fast",
              figure: bool = True) -> str:
    """Simulate ``scenario`` and write its files under ``out`` (resolved scenario, metrics
    as JSON and CSV with units, and unless ``record = "metrics"`` the trajectory and, with
    ``figure``, ``figure.png``); return a short summary."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "scenario.resolved.toml", scenario.to_toml())
    traj = None
    if scenario.simulation.record == "metrics":
        m = run_metrics(scenario, engine_name)
    else:
        traj = scenario.run(engine_name=engine_name)
        traj.save(out / "trajectory.npz")
        m = compute_metrics(traj)   # computed by the simulator from every sample
    doc = metrics_json(scenario, m)
    atomic_write_text(out / "metrics.json", dumps_json(doc, compact=len(doc["records"]) > 300))
    atomic_write_text(out / "metrics.csv", csv_text(doc["records"], ["scenario", "controller",
                                                                     "run", "joint",
                                                                     *METRIC_FIELDS],
                                                    units=True))
    if traj is not None and figure:
        from ..records import plotting
        plotting.save_figure(plotting.run_figure(traj), out / "figure.png")
    mean = m.mean_over_runs()
    cols = ("final_error", "rms_ss", "rms_full", "overshoot_pct", "rise_time")
    heads = [csv_header(c) for c in cols]
    widths = [max(len(h), 10) for h in heads]
    batch = scenario.simulation.batch
    lines = [f"{scenario.name}: {batch} run(s), "
             f"{scenario.simulation.duration:g} s at {scenario.simulation.control_dt:g} s "
             f"({scenario.resolved['controller']['type']})"
             + ("; mean over runs" if batch > 1 else ""),
             "joint " + " ".join(f"{h:>{w}}" for h, w in zip(heads, widths))]
    for j in range(len(mean[cols[0]])):
        lines.append(f"{j + 1:>5} " + " ".join(f"{mean[c][j]:>{w}.4g}"
                                               for c, w in zip(cols, widths)))
    lines.append("rms_ss: settled (last 1 s); rms_full: whole post-step window, step included")
    wrote = "metrics.json, metrics.csv"
    if traj is not None:
        wrote = "trajectory.npz, " + wrote + (", figure.png" if figure else "")
    lines.append(f"wrote {out}/ ({wrote}, scenario.resolved.toml)")
    return "\n".join(lines)
