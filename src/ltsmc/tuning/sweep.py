"""The comparison over a sweep of one objective weight (``[tune] sweep``): every law
tuned again at each weight of, say, the chattering term, and compared on the unseen runs
at each weight, with each law's tuned points drawn as its tracking-chattering front.

A ranking at one weight is a ranking of that weight's trade-off, not of the laws: the
sweep shows where it changes.  Beside the swept measure (TV per second, whose value for
a switching law grows as 1 / control_dt) the table and the figure give ``hf_power``, the
torque's mean-square content above 10 Hz, which a law switching at the sample rate keeps
near K² whatever the rate."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..records.trajectory import atomic_write_text
from .spec import Tuning

__all__ = ["sweep_folder", "write_sweep", "SHOWN"]

#: the measures shown beside each law's objective (summed over joints, mean over runs)
SHOWN = ("itae", "tv_per_s", "hf_power")


def sweep_folder(out: Path, metric: str, weight: float) -> Path:
    """Where the tuning at one weight writes its outputs."""
    return Path(out) / f"{metric}-{weight:g}"


def write_sweep(tu: Tuning, reps: dict[float, dict], out: Path) -> None:
    """DIR/summary.md / .html, sweep.csv and sweep.png across the weights."""
    from ..util.document import Document
    from ..studies.analysis import describe, paired
    metric, weights = tu.sweep
    doc = Document(f"Tuning {tu.name}: the laws across the {metric} weight")
    doc.p(f"Every law was tuned again at each weight of `{metric}` ("
          + ", ".join(f"{w:g}" for w in weights) + ") with the rest of the objective ("
          + " + ".join(f"{w:g}·{m}" for m, w in tu.objective.items() if m != metric)
          + f"), the same budget ({tu.budget} candidates, {tu.restarts} restart(s)) and "
          f"constraints, and evaluated on the same {tu.eval_seeds} unseen runs. Each "
          "weight's tuning is a complete one in its folder (summary, tuned scenarios, "
          "history).")
    rows, csv_rows, ranks = [], [], {}
    for w in weights:
        sub = tu.at_weight(w)
        ev = reps[w]["evaluation"]
        total = {law: sub.objective_per_run(ev[law]) for law in tu.laws}
        mean = {law: float(np.nanmean(total[law])) for law in tu.laws}
        order = sorted(tu.laws, key=lambda law: (not np.isfinite(mean[law]), mean[law]))
        ranks[w] = order
        top = order[0]
        for law in order:
            d = describe(total[law])
            shown = [float(np.nanmean(getattr(ev[law], m).sum(axis=1))) for m in SHOWN]
            if law == top:
                vs = "best"
            else:
                p = paired(total[top], total[law])           # law - top
                same = p["ci_lo"] <= 0.0 <= p["ci_hi"]
                vs = (f"{p['mean_diff']:+.4g} [{p['ci_lo']:.4g}, {p['ci_hi']:.4g}]"
                      + (" (indistinguishable)" if same else ""))
            feasible = reps[w]["best"][law]["feasible"]
            rows.append([f"{w:g}", law, f"{d['mean']:.5g} [{d['ci_lo']:.5g}, "
                         f"{d['ci_hi']:.5g}]" + ("" if feasible else " (infeasible)"),
                         vs, *[f"{x:.4g}" for x in shown]])
            csv_rows.append([w, law, d["mean"], d["ci_lo"], d["ci_hi"], *shown,
                             int(feasible)])
    doc.table([f"{metric} weight", "law", "objective at this weight, mean [95 % CI]",
               "− the best (paired)", *[f"{m} (Σ joints)" for m in SHOWN]], rows)
    changes = [w for a, w in zip(weights, weights[1:]) if ranks[w][0] != ranks[a][0]]
    doc.p("Best law at each weight: " + "; ".join(f"{w:g}: {ranks[w][0]}" for w in weights)
          + (". The ranking's leader changes with the weight, so no single-weight "
             "comparison says which law is better; the figure shows the trade-off each "
             "law can reach." if changes else
             ". The same law leads at every weight of this sweep."))
    _figure(tu, reps, out / "sweep.png")
    doc.image(out / "sweep.png", "sweep.png",
              f"Each law's tuned points across the {metric} weights (evaluation means): "
              "tracking (ITAE) against chattering, as TV per second and as the torque's "
              "power above 10 Hz (which does not grow with the control rate).")
    import csv
    import io
    buf = io.StringIO()
    wr = csv.writer(buf)
    wr.writerow(["weight", "law", "objective_mean", "ci_lo", "ci_hi", *SHOWN, "feasible"])
    wr.writerows(csv_rows)
    atomic_write_text(out / "sweep.csv", buf.getvalue())
    doc.p("Per weight: " + ", ".join(
        f"[{w:g}]({sweep_folder(Path('.'), metric, w).as_posix()}/summary.md)"
        for w in weights) + "; every point in `sweep.csv`.")
    atomic_write_text(out / "summary.md", doc.markdown())
    atomic_write_text(out / "summary.html", doc.html())


def _figure(tu: Tuning, reps: dict[float, dict], path: Path) -> None:
    from ..records.plotting import plt, save_figure
    metric, weights = tu.sweep
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for k, law in enumerate(tu.laws):
        pts = np.array([[float(np.nanmean(getattr(reps[w]["evaluation"][law], m).sum(axis=1)))
                         for m in SHOWN] for w in weights])
        for ax, col in zip(axes, (1, 2)):
            ax.plot(pts[:, col], pts[:, 0], "o-", color=f"C{k % 10}", label=law, ms=4)
            for w, x, y in zip(weights, pts[:, col], pts[:, 0]):
                ax.annotate(f"{w:g}", (x, y), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")
    for ax, lab in zip(axes, ("torque TV [N m/s]", "torque power above 10 Hz [N² m²]")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(lab + ", Σ joints")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("ITAE, Σ joints [rad s²]")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{tu.name}: tuned at {metric} weights " + ", ".join(f"{w:g}" for w in weights),
                 fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
