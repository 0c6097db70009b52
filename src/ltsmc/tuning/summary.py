"""What ``ltsmc tune`` writes once the laws are tuned: history.csv, the tuned scenarios,
the evaluation on unseen runs, the laws found in disguise, convergence.png, pareto.png,
comparison.csv and summary.md / summary.html."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from ..util.codeversion import code_version
from ..records.metrics import StepMetrics
from ..engine.run import SimulationError
from ..records.trajectory import atomic_write_text
from . import scoring as S
from .scoring import CONVERGED_REL, CONVERGED_WINDOW, PENALTY
from .spec import Tuning

__all__ = ["write_outputs", "disguise_of"]



def write_outputs(tu: Tuning, rows: list[dict], best: dict, out: Path,
                  runs: dict[str, list[dict]]
                  ) -> tuple[dict[str, dict], dict[str, StepMetrics]]:
    """history.csv, the tuned scenarios, the figures, summary.md / .html and
    comparison.csv from the stored ``rows``, each law's ``best`` restart and all its
    restarts ``runs``; returns the laws found in disguise (:func:`_disguise`) and each tuned
    law's metrics on the evaluation runs."""
    import tomli_w

    from ..studies.analysis import paired
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["law", "restart", "generation", "candidate", "objective", "feasible",
                "changes"])
    for r in rows:
        w.writerow([r["law"], r["restart"], r["gen"], r["idx"], r["objective"],
                    r["feasible"], r["changes"]])
    atomic_write_text(out / "history.csv", buf.getvalue())
    # tuned scenarios: plain scenario files `ltsmc run` runs
    eval_runs = list(range(tu.seeds, tu.seeds + tu.eval_seeds))
    evals = {}
    for law, b in best.items():
        sc = tu.base.replace({**tu.decode(law, b["x"]), "simulation.batch": 1})
        table = dict(sc.resolved)
        table["name"] = f"{tu.name}-{law}"
        atomic_write_text(out / "tuned" / f"{law}.toml",
                          f"# tuned by `ltsmc tune` ({tu.name}), code {code_version()}\n"
                          + tomli_w.dumps(table))
        evals[law] = S._evaluate(tu, law, [b["x"]], eval_runs)
    disguised = {law: _disguise(tu, law, best[law], eval_runs, evals[law])
                 for law in tu.laws if "x" in best[law]}
    disguised = {k: v for k, v in disguised.items() if v is not None}
    _convergence_figure(tu, rows, out / "convergence.png")
    _pareto_figure(tu, rows, out / "pareto.png")
    from ..util.document import Document
    doc = Document(f"Tuning {tu.name}")
    doc.p(f"Base `{tu.base.name}`; budget {tu.budget} evaluations per law "
          f"({tu.generations} generations of {tu.population}); {tu.seeds} tuning runs per "
          f"candidate; evaluation on {tu.eval_seeds} other runs. Objective: "
          + " + ".join(f"{w:g}·{m}" for m, w in tu.objective.items())
          + (" subject to " + ", ".join(f"{m} ≤ {v:g}" for m, v in tu.constraints.items())
             if tu.constraints else "") + ".")
    total = {law: tu.objective_per_run(evals[law]) for law in tu.laws}
    if tu.restarts > 1:
        doc.p(f"Each law was tuned {tu.restarts} times, independent CMA-ES runs with seeds "
              "of their own and the whole budget each; the best run is kept. Its spread "
              "over the restarts is the tuner's own variation, which the evaluation CI "
              "(disturbance seeds only) does not cover.")
    doc.table(["law", "best objective (tuning)", "feasible", "infeasible candidates",
               "of which diverged", "restarts' best", "spread (max − min)", "converged",
               "evaluation mean [95 % CI]"], [_law_row(tu, law, rows, best[law], runs[law],
                                                       total[law]) for law in tu.laws])
    doc.p(f"Converged: the best objective fell by less than {100 * CONVERGED_REL:g} % over "
          f"the last {100 * CONVERGED_WINDOW:g} % of the generations, in every restart; "
          "otherwise the largest such fall is given. A law that has not converged may rank "
          "otherwise with a larger budget.")
    doc.p("Search spaces (tuned keys with their bounds; fixed keys):")
    doc.table(["law", "key", "range"], [[law, k, v] for law in tu.laws
                                         for k, v in tu.space_rows(law)])
    doc.p("Tuned gains (the best restart; `tuned/<law>.toml`):")
    doc.table(["law", "restart", "gains"], [
        [law, str(best[law]["restart"] + 1), "; ".join(
            f"{k.split('.', 1)[1]} = {_fmt_value(v)}"
            for k, v in tu.decode(law, best[law]["x"]).items() if k != "controller.type")]
        for law in tu.laws if "x" in best[law]])
    if len(tu.laws) >= 2:
        ref = tu.laws[0]
        doc.p(f"Paired against {ref} on the same evaluation runs (objective difference, "
              f"95 % CI; negative: better than {ref}):")
        pairs = []
        for law in tu.laws[1:]:
            p = paired(total[ref], total[law])
            pairs.append([law, f"{p['mean_diff']:.6g} [{p['ci_lo']:.6g}, {p['ci_hi']:.6g}]",
                          f"{100 * p['frac_b_lower']:.0f} % of runs"])
        doc.table(["law", "difference", "lower in"], pairs)
        # every pair, in both the summary and comparison.csv (a - b on the same runs)
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["law_a", "law_b", "mean_diff", "ci_lo", "ci_hi", "share_a_lower", "n"])
        every = []
        for i, la in enumerate(tu.laws):
            for lb in tu.laws[i + 1:]:
                p = paired(total[lb], total[la])         # la - lb
                w.writerow([la, lb, p["mean_diff"], p["ci_lo"], p["ci_hi"],
                            p["frac_b_lower"], p["n"]])
                every.append([f"{la} − {lb}", f"{p['mean_diff']:.6g} [{p['ci_lo']:.6g}, "
                              f"{p['ci_hi']:.6g}]", f"{100 * p['frac_b_lower']:.0f} % of runs"])
        atomic_write_text(out / "comparison.csv", buf.getvalue())
        if len(tu.laws) > 2:
            doc.p("Every pair (a − b, paired on the same evaluation runs, 95 % CI; "
                  "`comparison.csv`):")
            doc.table(["a − b", "difference", "a lower in"], every)
    for law, dz in disguised.items():
        doc.p(f"**{law} is another law in disguise.** On the {tu.eval_seeds} evaluation "
              f"runs, {dz['evidence']}. Run as exactly that law ("
              + ", ".join(f"{k.split('.', 1)[1]} = {_fmt_value(v)}"
                          for k, v in dz["changes"].items())
              + f") on the same runs, its objective is {dz['other']}, against {law}'s "
              f"{dz['self']} (paired difference {law} − it: {dz['diff']}). A comparison "
              f"of {law} with that law measures two gain sets of the same law.")
    doc.image(out / "convergence.png", "convergence.png",
              "Best feasible objective against evaluations, per law.")
    doc.image(out / "pareto.png", "pareto.png",
              "Every feasible candidate: tracking (ITAE) against chattering (torque TV), "
              "with each law's Pareto front.")
    doc.p("Tuned scenarios: " + ", ".join(f"`tuned/{law}.toml`" for law in tu.laws)
          + "; every evaluation is in `history.csv` and `tuning.sqlite`.")
    atomic_write_text(out / "summary.md", doc.markdown())
    atomic_write_text(out / "summary.html", doc.html())
    return disguised, evals


def _disguise(tu: Tuning, law: str, best: dict, eval_runs: list[int],
              own: StepMetrics) -> dict | None:
    """Whether the tuned ``law`` is another law on the evaluation runs
    (:func:`disguise_of`), and if so that law's objective on the same runs, paired."""
    from ..studies.analysis import describe, paired
    sc = tu.base.replace({**tu.decode(law, best["x"]), "simulation.batch": 1})
    found = disguise_of(sc, eval_runs)
    if found is None:
        return None
    other = tu.base.replace({**found["changes"], "simulation.batch": 1})
    m = other.run_metrics(runs=eval_runs, raise_on_failure=False, lanes=S.tuning_lanes())
    a, b = tu.objective_per_run(own), tu.objective_per_run(m)
    da, db, p = describe(a), describe(b), paired(b, a)          # own - other

    def ci(d: dict, mean: str = "mean") -> str:
        return f"{d[mean]:.6g} [{d['ci_lo']:.6g}, {d['ci_hi']:.6g}]"
    return {**found, "self": ci(da), "other": ci(db), "diff": ci(p, "mean_diff"),
            "paired": p}


def disguise_of(sc, runs: list[int], chunk: int = 16, lanes: int | None = None
                ) -> dict | None:
    """The scenario's law's ``Controller.disguised_as`` verdict on ``runs`` (recorded in
    full, ``chunk`` runs at a time, the post-step samples of the diagnostics it names);
    None when the law names none, finds none, or a run diverges (no verdict).  ``lanes``:
    the block width (default a tuning's, :func:`~ltsmc.tuning.scoring.tuning_lanes`)."""
    keys = type(sc.controller).disguise_diagnostics
    if not keys:
        return None
    full = sc.replace({"simulation.record": "full"})
    parts: dict[str, list] = {k: [] for k in keys}
    try:
        for i in range(0, len(runs), chunk):
            tr = full.run(runs=runs[i:i + chunk], lanes=lanes or S.tuning_lanes())
            after = tr.t >= float(getattr(sc.reference, "time", tr.t[0]))
            for k in keys:
                parts[k].append(tr.diagnostics[k][:, after])
    except SimulationError:
        return None
    return sc.controller.disguised_as({k: np.concatenate(v) for k, v in parts.items()})


def _fmt_value(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _law_row(tu: Tuning, law: str, rows: list[dict], best: dict, restarts: list[dict],
             total: np.ndarray) -> list[str]:
    """One law's line of the summary table."""
    from ..studies.analysis import describe
    mine = [r for r in rows if r["law"] == law]
    n_inf = sum(1 for r in mine if not r["feasible"])
    n_div = sum(1 for r in mine if r["objective"] is None)
    objs = [b["told"] for b in restarts]
    ok = [o for o in objs if o < PENALTY]
    spread = f"{max(ok) - min(ok):.4g}" if len(ok) >= 2 else "—"
    verdicts = [b["verdict"] for b in restarts]
    if all(v["converged"] for v in verdicts):
        conv = "yes"
    else:
        worst = max((v["improvement"] for v in verdicts if v["feasible"]),
                    default=math.nan)
        last = (f"the last {verdicts[0]['window']} "
                + ("generation" if verdicts[0]["window"] == 1 else "generations"))
        conv = ("no (no feasible candidate)" if not any(v["feasible"] for v in verdicts) else
                f"no (a first feasible candidate in {last})" if math.isinf(worst) else
                f"no (fell {100 * worst:.3g} % in {last})")
    d = describe(total)
    return [law, f"{best['told']:.6g}", "yes" if best["told"] < PENALTY else "no",
            f"{n_inf} of {len(mine)} ({100 * n_inf / max(len(mine), 1):.0f} %)", str(n_div),
            " / ".join(f"{o:.4g}" if o < PENALTY else "infeasible" for o in objs), spread,
            conv, f"{d['mean']:.6g} [{d['ci_lo']:.6g}, {d['ci_hi']:.6g}]"]


def _pareto_figure(tu: Tuning, rows: list[dict], path: Path) -> None:
    """ITAE against torque TV (summed over joints) of every feasible candidate, and each
    law's non-dominated set."""
    from ..records.plotting import plt, save_figure
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for law in tu.laws:
        pts = []
        for r in rows:
            if r["law"] == law and r["feasible"]:
                m = json.loads(r["metrics"])
                pts.append((sum(m["itae"]), sum(m["tv_per_s"])))
        if not pts:
            continue
        a = np.array(pts)
        line = ax.scatter(a[:, 1], a[:, 0], s=8, alpha=0.35, label=law)
        order = np.argsort(a[:, 1])
        front, best = [], np.inf
        for i in order:                       # non-dominated: less TV and less ITAE
            if a[i, 0] < best:
                front.append(i)
                best = a[i, 0]
        f = a[front]
        ax.plot(f[:, 1], f[:, 0], "-", color=line.get_facecolor()[0], linewidth=1.5)
    if ax.collections:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no feasible candidate", ha="center", transform=ax.transAxes)
    ax.set_xlabel("torque TV, summed over joints [N m/s]")
    ax.set_ylabel("ITAE, summed over joints [rad s²]")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def _convergence_figure(tu: Tuning, rows: list[dict], path: Path) -> None:
    """Best feasible objective against evaluations, per law and restart (one colour per
    law; the restarts of a law share it)."""
    from ..records.plotting import plt, save_figure
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, law in enumerate(tu.laws):
        for r in range(tu.restarts):
            told = [x["told"] for x in rows if x["law"] == law and x["restart"] == r]
            if not told:
                continue
            feasible = np.where(np.array(told) < PENALTY, told, np.nan)
            best = np.fmin.accumulate(np.where(np.isnan(feasible), np.inf, feasible))
            ax.plot(np.arange(1, len(best) + 1), np.where(np.isinf(best), np.nan, best),
                    color=f"C{k % 10}", alpha=1.0 if r == 0 else 0.55,
                    label=law if r == 0 else None)
    ax.set_xlabel("evaluations" + (" (per restart)" if tu.restarts > 1 else ""))
    ax.set_ylabel("best feasible objective")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
