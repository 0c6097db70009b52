"""The report's section on the laws tuned by ``ltsmc tune paper-fair``: their evaluation
runs on seeds the tuner never saw, and the text.

Beside the six tuned laws it measures what makes the tuned LTSMC what it is: the share of
post-step samples in which its tuning factor alpha sits at its upper bound (the LTSMC
law's diagnostic ``alpha``), and SMC with sign switching run with LTSMC's tuned lam and K
on the same seeds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..plant.actuators import PUMA560_PEAK_TORQUE, PUMA560_TORQUE_SOURCE
from ..records.metrics import StepMetrics
from ..util.document import Document, fmt, fmt_joints as _j
from .runs import LANES
from ..scenarios.scenario import load_scenario, shipped_scenario_path

__all__ = ["TUNED_LAWS", "TUNED_SEEDS", "TunedRuns", "run_tuned", "tuned_section"]

TUNED_LAWS = ("smc-sat", "smc-sign", "ltsmc", "super-twisting", "adaptive-smc",
              "computed-torque")
TUNED_SEEDS = 50
FIRST_RUN = 1000        # run indices after the tuning's own tuning and evaluation runs
CHUNK = 10              # LTSMC's runs are recorded in full, this many at a time


@dataclass
class TunedRuns:
    """The evaluation runs of the tuned laws.

    Attributes
    ----------
    metrics
        Per law (``TUNED_LAWS``), the metrics of its ``paper-fair-<law>`` scenario on the
        unseen runs.
    alpha_at_max
        ``(3,)``: share of LTSMC's post-step samples (all runs) with alpha equal to its
        upper bound.
    alpha_samples
        Post-step samples per joint behind ``alpha_at_max``.
    alpha_before
        ``(3,)``: LTSMC's mean alpha before the step.
    sign_with_ltsmc_gains
        SMC-sign (``paper-fair-smc-sign``) with LTSMC's tuned lam and K, same runs.
    k_alpha
        LTSMC's tuned K_alpha.
    """

    metrics: dict[str, StepMetrics]
    alpha_at_max: np.ndarray
    alpha_samples: int
    alpha_before: np.ndarray
    sign_with_ltsmc_gains: StepMetrics
    k_alpha: float


def run_tuned(quick: bool, duration: float = 3.0) -> TunedRuns:
    """The shipped tuned scenarios over ``TUNED_SEEDS`` unseen runs (4 and ``duration``
    seconds with ``quick``).  LTSMC's runs are recorded in full (in chunks, for alpha; the
    metrics are the in-loop metrics either way), the others as metrics only."""
    n = 4 if quick else TUNED_SEEDS
    runs = list(range(FIRST_RUN, FIRST_RUN + n))
    short = {"simulation.duration": duration} if quick else {}
    out: dict[str, StepMetrics] = {}
    for law in TUNED_LAWS:
        if law != "ltsmc":
            sc = load_scenario(shipped_scenario_path(f"paper-fair-{law}")).replace(
                {"simulation.record": "metrics", **short})
            out[law] = sc.run_metrics(runs=runs, raise_on_failure=False, lanes=LANES)
    lt = load_scenario(shipped_scenario_path("paper-fair-ltsmc")).replace(
        {"simulation.record": "full", **short})
    hi = float(lt.controller.alpha_bounds[1])
    at_max, count, pre, n_pre, parts = np.zeros(3), 0, np.zeros(3), 0, []
    for i in range(0, n, CHUNK):
        tr = lt.run(runs=runs[i:i + CHUNK], lanes=LANES)
        after = tr.t >= lt.reference.time
        a = tr.diagnostics["alpha"]
        at_max += (a[:, after] == hi).sum(axis=(0, 1))
        count += a.shape[0] * int(after.sum())
        pre += a[:, ~after].sum(axis=(0, 1))
        n_pre += a.shape[0] * int((~after).sum())
        parts.append(tr.metrics)
    out["ltsmc"] = StepMetrics.concatenate(parts)
    c = lt.resolved["controller"]
    sign = load_scenario(shipped_scenario_path("paper-fair-smc-sign")).replace(
        {"controller.lam": c["lam"], "controller.K": c["K"], "simulation.record": "metrics",
         **short})
    return TunedRuns({law: out[law] for law in TUNED_LAWS}, at_max / count, count,
                     pre / max(n_pre, 1),
                     sign.run_metrics(runs=runs, raise_on_failure=False, lanes=LANES),
                     float(c["K_alpha"]))


def _nanmean(x, axis=None):
    """Mean ignoring NaN; NaN (no warning) where nothing is finite (e.g. never risen)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(x, axis=axis)


def _below_bound(tuned: dict[str, StepMetrics], bound) -> str:
    """A sentence naming the tuned laws whose mean rise beats the single-joint figure."""
    beat = [f"{law} on joint {j + 1} ({_nanmean(m.rise_time[:, j]):.3g} s)"
            for law, m in tuned.items() for j in range(3)
            if _nanmean(m.rise_time[:, j]) < bound[j]]
    if not beat:
        return " No tuned law rises faster than that on any joint."
    return (" It is a scale, not a strict bound: with all three joints moving, the gravity "
            "and inertia a joint sees change with the others' angles, and " + "; ".join(beat)
            + " rise faster than the 5 % figure.")


def _tuned_figure(tuned: dict[str, StepMetrics], exact, over, path: Path) -> Path:
    """Mean rise time per law and joint, beside the single-joint time-optimal figures."""
    from ..records.plotting import plt, save_figure
    laws = list(tuned)
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(laws)
    for i, law in enumerate(laws):
        rise = _nanmean(tuned[law].rise_time, axis=0)
        ax.bar(np.arange(3) + (i - (len(laws) - 1) / 2) * width, rise, width, label=law)
    for j in range(3):
        ax.hlines(exact[j], j - 0.45, j + 0.45, colors="k", linestyles="--",
                  label="time-optimal at the limit, joint alone" if j == 0 else None)
        ax.hlines(over[j], j - 0.45, j + 0.45, colors="k", linestyles=":",
                  label="the same, stopping 5 % past the target" if j == 0 else None)
    ax.set_xticks(range(3), [f"joint {j + 1}" for j in range(3)])
    ax.set_ylabel("10-90 % rise time [s]")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def tuned_section(doc: Document, runs: TunedRuns, figures_dir: Path | None = None) -> None:
    """Section: the laws tuned fairly by ``ltsmc tune paper-fair`` under the torque limits."""
    from ..models import Puma560Constants
    from ..studies.analysis import describe, paired
    from ..tuning import load_tuning
    from .physics import time_optimal_rises
    tuned = runs.metrics
    tu = load_tuning("paper-fair")
    limits = " / ".join(f"{x:g}" for x in PUMA560_PEAK_TORQUE)
    doc.h2("Tuned fairly under the PUMA's torque limits")
    n = next(iter(tuned.values())).rise_time.shape[0]

    objective = tu.objective_per_run

    over_pct = float(tu.constraints.get("overshoot_pct", 5.0))
    exact = time_optimal_rises(Puma560Constants(), 5.0, PUMA560_PEAK_TORQUE)
    over = time_optimal_rises(Puma560Constants(), 5.0, PUMA560_PEAK_TORQUE, over_pct / 100)
    mean_rise = {law: _nanmean(m.rise_time, axis=0) for law, m in tuned.items()}
    fastest = [min(tuned, key=lambda law: np.nan_to_num(mean_rise[law][j], nan=np.inf))
               for j in range(3)]
    best_rise = [mean_rise[law][j] for j, law in enumerate(fastest)]
    doc.p(
        "`ltsmc tune paper-fair` tuned six laws with the same budget "
        f"({tu.budget} CMA-ES candidates each, {tu.seeds} tuning runs per candidate), the same "
        "objective (" + " + ".join(f"{w:g}·{k}" for k, w in tu.objective.items()) + ") and "
        "the same constraint (" + ", ".join(f"{k} ≤ {v:g}" for k, v in tu.constraints.items())
        + f") on the paper's experiment with the drives saturating at {limits}"
        f" N m ({PUMA560_TORQUE_SOURCE}). The tuned gains "
        "ship as the scenarios `paper-fair-<law>`; below, each runs on "
        f"{n} seeds the tuner never saw. For scale: the fastest a joint can rise within its "
        "limit when it moves alone (the other joints held at q = 0) is the time-optimal "
        "bang-bang move, full torque to accelerate and then full torque to brake, against "
        "gravity, switched so that it stops at the target (integrated in the phase plane with "
        "the model's M_jj(q) and G_j(q), `paper/physics.py`): its 10–90 % rise is "
        f"{_j(exact)} s, or {_j(over)} s if it may stop {over_pct:g} % past the target, as "
        "the constraint allows. The fastest tuned rises (mean over the unseen seeds) are "
        + " / ".join(f"{fmt(r)} s ({law})" for r, law in zip(best_rise, fastest))
        + f", {_j(np.array(best_rise) / np.array(over))}× the {over_pct:g} % figure: the "
        "tuned laws rise about as fast as these drives allow." + _below_bound(tuned, over))
    rows = []
    for law, m in tuned.items():
        d = describe(objective(m))
        rows.append([law, f"{d['mean']:.4g} [{d['ci_lo']:.4g}, {d['ci_hi']:.4g}]",
                     _j(mean_rise[law]), _j(_nanmean(m.overshoot_pct, axis=0)),
                     _j(_nanmean(m.tv_per_s, axis=0)),
                     _j(_nanmean(m.saturation_fraction, axis=0))])
    doc.table(["law", "objective, mean [95 % CI]", "rise [s]", "overshoot [%]",
               "torque TV [N m/s]", "saturated share"], rows)
    if figures_dir is not None:
        fig = _tuned_figure(tuned, exact, over, Path(figures_dir) / "tuned_rise.png")
        doc.image(fig, f"figures/{fig.name}", "Rise times of the laws tuned by paper-fair "
                  "(mean over the unseen seeds) beside the time-optimal rise of each joint "
                  "alone within its torque limit (dashed: stopping at the target; dotted: "
                  f"{over_pct:g} % past it).")
    items = []
    pairs = {}
    for a, b in (("smc-sign", "ltsmc"), ("smc-sat", "ltsmc")):
        p = pairs[a] = paired(objective(tuned[a]), objective(tuned[b]))
        who = "LTSMC's tuned gains score" if a == "smc-sign" else "LTSMC is"
        verdict = (f"{who} better" if p["ci_hi"] < 0 else f"{who} worse" if p["ci_lo"] > 0
                   else "no difference found")
        if a == "smc-sign":
            verdict += " (the next item says why this is not a control effect)"
        items.append(f"LTSMC − {a}: objective difference "
                     f"{p['mean_diff']:.4g} [{p['ci_lo']:.4g}, {p['ci_hi']:.4g}] (95 % CI, paired "
                     f"over {p['n']} seeds; LTSMC lower in {100 * p['frac_b_lower']:.0f} % of "
                     f"runs): {verdict}.")
    o_lt, o_sg = objective(tuned["ltsmc"]), objective(runs.sign_with_ltsmc_gains)
    d_lt, d_sg = describe(o_lt), describe(o_sg)
    p_same = paired(o_lt, o_sg)
    p = pairs["smc-sign"]
    items.append(
        f"**The tuned LTSMC is SMC-sign in disguise.** Its K_α = {runs.k_alpha:.3g} holds "
        "α at its upper bound in "
        + ("every one" if np.all(runs.alpha_at_max == 1.0) else
           f"{_j(100 * runs.alpha_at_max)} % (joints 1 / 2 / 3)")
        + f" of the {runs.alpha_samples:,} post-step samples per joint of these {n} runs (α "
        "is the LTSMC law's diagnostic `alpha`), so after the step λ_tune = λ and the law is "
        "SMC with sign "
        "switching and LTSMC's λ and K. Run as exactly that (`paper-fair-smc-sign` with "
        f"LTSMC's tuned λ and K) on the same seeds, the objective is {d_sg['mean']:.6g} "
        f"[{d_sg['ci_lo']:.6g}, {d_sg['ci_hi']:.6g}] against LTSMC's {d_lt['mean']:.6g} "
        f"[{d_lt['ci_lo']:.6g}, {d_lt['ci_hi']:.6g}] (paired difference "
        f"{fmt(p_same['mean_diff'])} [{fmt(p_same['ci_lo'])}, {fmt(p_same['ci_hi'])}]; the "
        "laws differ only before the step, where LTSMC's α averages "
        f"{_j(runs.alpha_before)}). So the LTSMC − smc-sign "
        f"difference above, {p['mean_diff']:+.2g} [{p['ci_lo']:.2g}, {p['ci_hi']:.2g}], "
        "compares two SMC-sign gain sets the optimiser found: it is the optimiser's "
        "variation, not an effect of the tuning law, and its CI covers the disturbance "
        "seeds only, not the tuner's randomness (another tuning seed gives other gains).")
    best = min(tuned, key=lambda k: float(_nanmean(objective(tuned[k]))))
    items.append(f"Best objective: `{best}`. LTSMC keeps the paper's sign switching, so it is "
                 "compared like for like with SMC-sign; with a boundary layer (SMC-sat) the "
                 "chattering term is far smaller.")
    doc.ul(items)
