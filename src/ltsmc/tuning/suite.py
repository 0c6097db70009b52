"""A benchmark: several tunings (one per arm and move) run one after another, and one report
that ranks the laws on each: ``ltsmc tune sliding-mode-family``.

A suite file names its member tunings (shipped names or paths beside it)::

    name = "sliding-mode-family"
    [suite]
    tunings = ["sliding-mode-family-puma-step", "sliding-mode-family-panda"]

Each member runs as ``ltsmc tune`` runs it, in ``DIR/<member>/`` (its own store: an
interrupted benchmark resumes member by member with ``--resume``), and DIR/benchmark.md /
.html, leaderboard.csv and benchmark.json hold, per member, the leaderboard on the unseen
evaluation runs (objective with its 95 % interval, ITAE, chattering, peak torque and speed,
share of saturated samples, the restarts' spread), each law paired against the best and
the candidates' fronts (the member's pareto.png).
"""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..util.validation import ParameterError, read_toml
from ..records.trajectory import atomic_write_text
from .spec import tuning_path

__all__ = ["is_suite", "load_suite", "run_suite", "leaderboard"]


def is_suite(arg: str | Path) -> bool:
    """Whether the tuning file (or shipped name) ``arg`` is a suite of tunings."""
    p = tuning_path(arg)
    return p is not None and "suite" in read_toml(p, "tuning")


def load_suite(arg: str | Path) -> tuple[str, list[Path]]:
    """``(name, member files)`` of a suite file; every error names its key."""
    p = tuning_path(arg)
    if p is None:
        raise ParameterError("tuning", "no such tuning file or shipped tuning", str(arg))
    data = read_toml(p, "tuning")
    unknown = set(data) - {"name", "suite"}
    if unknown:
        raise ParameterError(sorted(unknown)[0], "unknown key of a suite file (allowed: "
                             "name, suite)", show_value=False)
    members = data["suite"].get("tunings") if isinstance(data["suite"], dict) else None
    if not isinstance(members, list) or not members or \
            not all(isinstance(m, str) for m in members):
        raise ParameterError("suite.tunings", "must be a non-empty list of tuning names or "
                             "files", members)
    files = []
    for m in members:
        f = tuning_path(p.parent / m) if m.endswith(".toml") else tuning_path(m)
        if f is None:
            raise ParameterError("suite.tunings", "no such tuning file or shipped tuning", m)
        files.append(f)
    return str(data.get("name", p.stem)), files


def run_suite(arg: str | Path, out: str | Path | None = None, resume: bool = False,
              quiet: bool = False, scheduler: str | None = None) -> dict[str, Any]:
    """Run every member tuning of the suite ``arg`` into ``DIR/<member>/`` and write the
    benchmark report; returns ``{"out", "wall_s", "members": {name: tuning report},
    "leaderboards": {name: :func:`leaderboard` rows}}``."""
    from .run import run_tuning
    from .spec import load_tuning
    name, files = load_suite(arg)
    out = Path(out) if out else Path("results") / "tuning" / name
    t0 = time.perf_counter()
    reps, tunings = {}, {}
    for f in files:
        tu = load_tuning(f)
        if not quiet:
            print(f"[{name}] {tu.name}: {len(tu.laws)} laws, base {tu.base.name}", flush=True)
        reps[tu.name] = run_tuning(str(f), out / tu.name, resume=resume, quiet=quiet,
                                   scheduler=scheduler)
        tunings[tu.name] = tu
    wall = time.perf_counter() - t0
    boards = {t: leaderboard(tu, reps[t]) for t, tu in tunings.items()}
    _write(name, tunings, reps, boards, out, wall)
    return {"out": str(out), "wall_s": wall, "members": reps, "leaderboards": boards}


def leaderboard(tu, rep: dict) -> list[dict]:
    """The laws of one tuning ranked by their mean objective on the evaluation runs (the
    laws that found no feasible candidate last), each with its interval, the metrics a
    reader weighs and its paired difference to the best."""
    from ..studies.analysis import describe, paired
    from .scoring import PENALTY
    evals = rep["evaluation"]
    per_run = {law: tu.objective_per_run(evals[law]) for law in tu.laws}
    feasible = {law: bool(rep["best"][law]["feasible"]) for law in tu.laws}
    # a law that found no candidate within the constraints ranks after every law that did
    ranked = sorted(tu.laws, key=lambda law: (not feasible[law], np.nanmean(per_run[law])
                                              if np.isfinite(per_run[law]).any() else math.inf))
    best = ranked[0]
    rows = []
    for law in ranked:
        m, o = evals[law], per_run[law]
        d = describe(o)
        pr = paired(per_run[best], o) if law != best else None
        spread = [r["objective"] for r in rep["restarts"][law] if r["objective"] < PENALTY]
        rows.append({
            "law": law, "objective": d["mean"], "ci_lo": d["ci_lo"], "ci_hi": d["ci_hi"],
            "itae": float(np.nanmean(m.itae.sum(axis=1))),
            "tv_per_s": float(np.nanmean(m.tv_per_s.sum(axis=1))),
            "peak_torque": float(np.nanmean(m.peak_torque.max(axis=1))),
            "peak_speed": float(np.nanmean(m.peak_speed.max(axis=1))),
            "saturated": float(np.nanmean(m.saturation_fraction.mean(axis=1))),
            "restarts_spread": float(max(spread) - min(spread)) if len(spread) > 1
            else math.nan,
            "converged": all(r["verdict"]["converged"] for r in rep["restarts"][law]),
            "feasible": feasible[law],
            "vs_best": None if pr is None else {k: pr[k] for k in ("mean_diff", "ci_lo",
                                                                   "ci_hi", "p_wilcoxon")},
            "indistinguishable": pr is not None and pr["ci_lo"] <= 0.0 <= pr["ci_hi"]})
    return rows


def _g(v: float, digits: int = 4) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


def _across(js: dict, doc, out: Path) -> dict | None:
    """The section "Across the problems" (:mod:`ltsmc.tuning.inference`) when there are
    two problems or more with three laws in common; its statistics, or None."""
    from . import inference
    try:
        res = inference.across_problems(js)
    except ValueError:
        return None
    fig = inference.cd_figure(res, out / "critical-difference.png")
    doc.h2("Across the problems (Friedman, Nemenyi)")
    inference.add_section(res, doc, fig)
    return res


def _write(name: str, tunings: dict, reps: dict, boards: dict, out: Path, wall: float
           ) -> None:
    from ..util.document import Document
    doc = Document(f"Benchmark {name}")
    doc.p(f"{len(tunings)} tunings, {sum(len(t.laws) for t in tunings.values())} law "
          f"tunings in all, {wall / 60:.1f} min on this machine. Each law of a tuning had "
          "the same budget, restarts, objective and constraints; the leaderboard is its "
          "best candidate evaluated on unseen disturbance seeds (mean and 95 % interval "
          "over them). \"vs best\" is the paired difference of the objective, run by run, "
          "to the leader; a law whose interval holds 0 is indistinguishable from it. A law that "
          "found no candidate within the constraints (feasible: no) ranks last, by the "
          "objective of its least bad candidate.")
    flat, js = [], {}
    for tname, tu in tunings.items():
        rows = boards[tname]
        js[tname] = {"base": tu.base.name, "budget": tu.budget, "restarts": tu.restarts,
                     "seeds": tu.seeds, "eval_seeds": tu.eval_seeds,
                     "objective": tu.objective, "constraints": tu.constraints,
                     "wall_s": reps[tname]["wall_s"], "leaderboard": rows}
        doc.h2(f"{tname} (base `{tu.base.name}`)")
        doc.p(f"Budget {tu.budget} candidates per law and restart, {tu.restarts} restarts, "
              f"{tu.seeds} tuning runs per candidate, {tu.eval_seeds} evaluation runs; "
              f"{reps[tname]['wall_s'] / 60:.1f} min. Objective "
              + " + ".join(f"{w:g}·{m}" for m, w in tu.objective.items())
              + (" subject to " + ", ".join(f"{m} ≤ {v:g}" for m, v in
                                            tu.constraints.items()) if tu.constraints else "")
              + ".")
        table = []
        for i, r in enumerate(rows, 1):
            vs = r["vs_best"]
            vs_txt = "—" if vs is None else (f"{_g(vs['mean_diff'])} [{_g(vs['ci_lo'])}, "
                                              f"{_g(vs['ci_hi'])}]"
                                              + (" (≈ best)" if r["indistinguishable"] else ""))
            table.append([str(i), r["law"], f"{_g(r['objective'])} [{_g(r['ci_lo'])}, "
                          f"{_g(r['ci_hi'])}]", _g(r["itae"]), _g(r["tv_per_s"]),
                          _g(r["peak_torque"]), _g(r["peak_speed"]),
                          f"{100 * r['saturated']:.1f} %", _g(r["restarts_spread"], 3),
                          "yes" if r["converged"] else "no",
                          "yes" if r["feasible"] else "**no**", vs_txt])
            flat.append({"tuning": tname, "rank": i, **{k: v for k, v in r.items()
                                                          if k != "vs_best"},
                         **({} if vs is None else {f"vs_best_{k}": v for k, v in vs.items()})})
        doc.table(["#", "law", "objective [95 % CI]", "ITAE Σ", "TV Σ (N m/s)",
                   "peak τ (N m)", "peak q̇ (rad/s)", "saturated", "restarts' spread",
                   "converged", "feasible", "vs best [95 % CI]"], table)
        src = Path(reps[tname]["out"]) / "pareto.png"
        if src.is_file():
            dst = out / f"{tname}-fronts.png"
            if src.resolve() != dst.resolve():
                shutil.copyfile(src, dst)
            doc.image(dst, dst.name, f"{tname}: ITAE against torque TV of every feasible "
                      "candidate, and each law's non-dominated front")
    across = _across(js, doc, out)
    atomic_write_text(out / "benchmark.md", doc.markdown())
    atomic_write_text(out / "benchmark.html", doc.html())
    atomic_write_text(out / "benchmark.json", json.dumps(
        {"name": name, "wall_s": wall, "tunings": js,
         **({"across": across} if across else {})}, indent=1, default=float))
    if flat:
        buf = io.StringIO()
        keys = list(dict.fromkeys(k for row in flat for k in row))
        w = csv.DictWriter(buf, fieldnames=keys)
        w.writeheader()
        w.writerows(flat)
        atomic_write_text(out / "leaderboard.csv", buf.getvalue())
