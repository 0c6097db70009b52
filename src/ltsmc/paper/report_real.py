"""The report's section on paper-fair redone (``ltsmc tune paper-fair-real`` and
``paper-fair-real-quintic``): the six laws tuned under drive limits and quantised,
delayed sensing, with K_D in the SMC spaces, three restarts and the chattering weight swept, for the paper's
step and for a move within the joints' ranges.

The tunings ship in ``ltsmc/paper/tuned/<tuning>/`` (``python -m ltsmc.tuning.ship``:
each weight's tuned scenarios and ``tuning.json`` with every restart's best and verdict);
here each tuned law runs on seeds the tuner never saw, LTSMC's runs are checked for a law
in disguise (``Controller.disguised_as``), and the laws tuned at the first tuning's weight
are run under perturbations that bite.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any
from importlib import resources
from pathlib import Path

import numpy as np

from ..records.metrics import StepMetrics
from ..tuning.scoring import PENALTY
from ..util.document import Document, fmt
from .runs import LANES
from ..scenarios.scenario import load_scenario
from .side_by_side import side_by_side

if TYPE_CHECKING:
    from ..tuning import Tuning

__all__ = ["REAL_TUNINGS", "RealRuns", "run_real", "real_section", "PERTURBATIONS"]

REAL_TUNINGS = {"paper-fair-real": "the paper's 5 rad step",
                "paper-fair-real-quintic": "a quintic move to (1, −1, 1) rad in 1 s, within "
                                           "the joints' ranges"}
SEEDS = 50
FIRST_RUN = 1000              # after the tunings' own tuning and evaluation runs
ROBUST_WEIGHT = 1e-4          # the first tuning's TV weight: the laws tested under perturbations
#: perturbations of the plant (or of the controller's model) under which the tuned laws run
PERTURBATIONS = (
    ("link inertias × 1.3", {"uncertainty.type": "scale", "uncertainty.factor": 1.3}),
    ("link inertias × 0.7", {"uncertainty.type": "scale", "uncertainty.factor": 0.7}),
    ("every AKB constant within its ± band", {"uncertainty.type": "tolerance"}),
    ("2.5 kg payload at the wrist", {"uncertainty.payload": 2.5}),
    ("controller's model: AKB's link-consistent constants",
     {"controller.model.constants": "link-consistent"}),
)


def tuned_dir(name: str) -> Path:
    return Path(str(resources.files("ltsmc.paper") / "tuned" / name))


@dataclass
class RealRuns:
    """Per tuning: its ``tuning.json`` (``info``), its definition, and the evaluation metrics
    of every law at every weight (``metrics[(tuning, weight)][law]``); LTSMC's disguise
    per tuning and weight; the robustness runs ``robust[(law, label)]`` (label ``""``:
    nominal) of the step tuning at :data:`ROBUST_WEIGHT`."""

    info: dict[str, dict]
    tunings: dict[str, "Tuning"]
    laws: tuple[str, ...]
    metrics: dict[tuple[str, float], dict[str, StepMetrics]]
    disguise: dict[tuple[str, float], dict | None]
    robust: dict[tuple[str, str], StepMetrics]
    n: int


def run_real(quick: bool, duration: float = 3.0) -> RealRuns | None:
    """Evaluate the shipped tuned laws (None when a tuning is not shipped)."""
    from ..tuning import load_tuning
    from ..tuning.summary import disguise_of
    if not all((tuned_dir(t) / "tuning.json").is_file() for t in REAL_TUNINGS):
        return None
    n = 4 if quick else SEEDS
    runs = list(range(FIRST_RUN, FIRST_RUN + n))
    short = {"simulation.duration": duration} if quick else {}
    info, tunings, metrics, disguise, robust = {}, {}, {}, {}, {}
    # every evaluation is independent: listed first, then run side by side (one thread
    # per core; each is one block of lanes), then filed in the same order as one by one
    jobs: list[tuple[tuple, Any]] = []
    for t in REAL_TUNINGS:
        tu = tunings[t] = load_tuning(t)
        info[t] = json.loads((tuned_dir(t) / "tuning.json").read_text())
        metric = tu.sweep[0]
        for w in tu.sweep[1]:
            metrics[(t, w)] = {}
            for law in tu.laws:
                sc = load_scenario(tuned_dir(t) / f"{metric}-{w:g}" / f"{law}.toml").replace(
                    {"simulation.record": "metrics", **short})
                jobs.append((("metrics", t, w, law), sc))
                if type(sc.controller).disguise_diagnostics:
                    jobs.append((("disguise", t, w), sc))
                if t == "paper-fair-real" and w == ROBUST_WEIGHT:
                    for label, changes in PERTURBATIONS:
                        jobs.append((("robust", law, label), sc.replace(changes)))

    def one(job):
        key, sc = job
        if key[0] == "disguise":
            return disguise_of(sc, runs, lanes=LANES)
        return sc.run_metrics(runs=runs, raise_on_failure=False, lanes=LANES)

    for (key, _), got in zip(jobs, side_by_side(one, jobs)):
        if key[0] == "metrics":
            t, w, law = key[1:]
            metrics[(t, w)][law] = got
            if t == "paper-fair-real" and w == ROBUST_WEIGHT:
                robust[(law, "")] = got                 # the unperturbed run, listed first
        elif key[0] == "disguise":
            disguise[key[1:]] = got
        else:
            robust[key[1:]] = got
    return RealRuns(info, tunings, tu.laws, metrics, disguise, robust, n)


def _objective(runs: RealRuns, t: str, w: float, m: StepMetrics) -> np.ndarray:
    """Each run's objective of tuning ``t`` at the swept weight ``w``."""
    return runs.tunings[t].at_weight(w).objective_per_run(m)


def _ci(d: dict, key: str = "mean") -> str:
    return f"{d[key]:.4g} [{d['ci_lo']:.4g}, {d['ci_hi']:.4g}]"


def _mean_sum(m: StepMetrics, name: str) -> float:
    with np.errstate(invalid="ignore"):
        return float(np.nanmean(getattr(m, name).sum(axis=1)))


def real_section(doc: Document, runs: RealRuns, figures_dir: Path | None) -> None:
    """Section: paper-fair redone under drive limits and quantised, delayed sensing."""
    from ..studies.analysis import describe, paired
    doc.h2("Tuned fairly under drive limits and quantised, delayed sensing (paper-fair redone)")
    any_info = next(iter(runs.info.values()))
    first = next(iter(any_info["weights"].values()))
    some_law = next(iter(first.values()))
    n_restarts = len(some_law["restarts"])
    doc.p(
        "The tuning above left out what a reviewer asks for. `ltsmc tune paper-fair-real` "
        "and `ltsmc tune paper-fair-real-quintic` tune the same six laws again with: the "
        "drives on a torque–speed line (the peak torques falling to zero at the PUMA's "
        "quoted 8 / 10 / 10 rad/s, not verified against a primary source, "
        "`ltsmc.plant.actuators`), 18-bit encoders, the velocity by backward difference of the "
        "measured positions and one sample of delay between measuring and applying "
        "(`[sensor]`); K_D, the linear reaching term (eq. 45), in the spaces of SMC-sat, "
        f"SMC-sign and LTSMC; {n_restarts} independent CMA-ES runs (restarts) per law with "
        f"{some_law['candidates'] // n_restarts} candidates each, the best kept; and the "
        "chattering weight swept instead of fixed. Each law at each weight then runs on "
        f"{runs.n} seeds the tuner never saw; the objective is ITAE + w·TV at that weight. "
        "Beside TV per second (which for a law switching at the sample rate grows as "
        "1 / control_dt, tested) the table gives hf_power, the torque's power above 10 Hz, "
        "which does not. 'Converged': the best objective fell by less than 1 % over the "
        "last quarter of the generations in every restart.")
    for t, label in REAL_TUNINGS.items():
        _tuning_table(doc, runs, t, label, describe, paired)
    if figures_dir is not None:
        fig = _front_figure(runs, Path(figures_dir) / "real_fronts.png")
        doc.image(fig, f"figures/{fig.name}", "Each law tuned at every TV weight (evaluation "
                  "means, Σ joints): tracking (ITAE) against chattering as TV per second "
                  "(left) and as the torque power above 10 Hz (right); top: the paper's "
                  "step, bottom: the quintic within the joints' ranges.")
    _robust_table(doc, runs, describe, paired)


def _tuning_table(doc, runs: RealRuns, t: str, label: str, describe, paired) -> None:
    metric, weights = runs.tunings[t].sweep
    doc.p(f"**{t}: {label}.**")
    rows, leaders, items = [], [], []
    for w in weights:
        ms = runs.metrics[(t, w)]
        stored = runs.info[t]["weights"][f"{metric}-{w:g}"]
        obj = {law: _objective(runs, t, w, m) for law, m in ms.items()}
        order = sorted(ms, key=lambda law: np.nan_to_num(np.nanmean(obj[law]), nan=np.inf))
        top = order[0]
        same = []
        for law in order:
            st = stored[law]
            objs = [r["objective"] for r in st["restarts"]]
            conv = all(r["verdict"]["converged"] for r in st["restarts"])
            if law == top:
                vs = "best"
            else:
                p = paired(obj[top], obj[law])
                tie = p["ci_lo"] <= 0 <= p["ci_hi"]
                vs = f"{p['mean_diff']:+.3g} [{p['ci_lo']:.3g}, {p['ci_hi']:.3g}]"
                if tie:
                    same.append(law)
            ok = [o for o in objs if o < PENALTY]
            rows.append([f"{w:g}", law, _ci(describe(obj[law])), vs,
                         " / ".join(f"{o:.4g}" if o < PENALTY else "–" for o in objs),
                         f"{max(ok) - min(ok):.3g}" if len(ok) > 1 else "–",
                         "yes" if conv else "no",
                         f"{100 * st['infeasible'] / max(st['candidates'], 1):.0f} %",
                         fmt(_mean_sum(ms[law], "itae")), fmt(_mean_sum(ms[law], "tv_per_s")),
                         fmt(_mean_sum(ms[law], "hf_power")),
                         fmt(float(np.nanmax(np.nanmean(ms[law].peak_speed, axis=0))))])
        leaders.append(f"{w:g}: {top}" + (f" (indistinguishable: {', '.join(same)})"
                                          if same else ""))
        dz = runs.disguise.get((t, w))
        lt, sg = obj.get("ltsmc"), obj.get("smc-sign")
        if lt is not None and sg is not None:
            p = paired(sg, lt)
            items.append(f"w = {w:g}: LTSMC − SMC-sign {p['mean_diff']:+.3g} "
                         f"[{p['ci_lo']:.3g}, {p['ci_hi']:.3g}]; "
                         + (f"the tuned LTSMC is SMC in disguise: {dz['evidence']}"
                            if dz else "the tuned LTSMC's α moves after the step (not SMC "
                            "in disguise)") + ".")
    doc.table([f"{metric} weight", "law", "objective, mean [95 % CI]", "− the best (paired)",
               "restarts' best (tuning)", "spread", "converged", "infeasible",
               "ITAE [rad s²]", "TV [N m/s]", "hf_power [N² m²]", "peak speed [rad/s]"],
              rows)
    extra = []
    if t == "paper-fair-real" and ROBUST_WEIGHT in weights:
        ms = runs.metrics[(t, ROBUST_WEIGHT)]
        if "smc-sat" in ms and "smc-sign" in ms:
            o_sat = _objective(runs, t, ROBUST_WEIGHT, ms["smc-sat"])
            o_sgn = _objective(runs, t, ROBUST_WEIGHT, ms["smc-sign"])
            p = paired(o_sat, o_sgn)
            extra.append(
                f"With K_D in its space, SMC-sign comes within "
                f"{100 * abs(np.nanmean(o_sgn) / np.nanmean(o_sat) - 1):.2g} % of SMC-sat at "
                f"w = {ROBUST_WEIGHT:g}: SMC-sign − SMC-sat {p['mean_diff']:+.3g} "
                f"[{p['ci_lo']:.3g}, {p['ci_hi']:.3g}] (paired); without K_D (the section "
                "above) the sign laws were an order of magnitude behind.")
    from ..plant.actuators import PUMA560_SPEED_LIMIT
    peak = np.nanmax([np.nanmax(m.peak_speed, axis=0) for w in weights
                      for m in runs.metrics[(t, w)].values()], axis=0)
    over = [j for j in range(peak.size) if peak[j] > PUMA560_SPEED_LIMIT[j]]
    if over:
        extra.append("Peak speeds reach " + " / ".join(f"{x:.3g}" for x in peak)
                     + " rad/s against the lines' ends at "
                     + " / ".join(f"{x:g}" for x in PUMA560_SPEED_LIMIT)
                     + ": the torque–speed line limits the drive's torque, not the joint's "
                     "speed, and gravity can carry a joint a little past its line's end.")
    doc.ul(["Best law per weight: " + "; ".join(leaders) + "."] + items + extra)


def _robust_table(doc, runs: RealRuns, describe, paired) -> None:
    if not runs.robust:
        return
    doc.p("**The tuned laws under perturbations that bite.**")
    doc.p(f"The laws tuned by paper-fair-real at w = {ROBUST_WEIGHT:g} (the first tuning's "
          "weight), on the same unseen seeds, with the plant (or the controller's model) "
          "changed; each law's own change of the objective, perturbed − nominal, paired, "
          "mean [95 % CI]. Not tested here: a controller model from another parameter set "
          "than AKB's (Corke's PUMA runs as a rigid-body arm, and a controller model of "
          "another kind than its plant is not supported), and the link masses on their "
          "own (the payload changes the last link's).")
    rows = []
    changes = {label: [] for label, _ in PERTURBATIONS}     # mean change per law
    bites = {label: 0 for label, _ in PERTURBATIONS}        # laws it changes measurably
    for law in runs.laws:
        nom = _objective(runs, "paper-fair-real", ROBUST_WEIGHT, runs.robust[(law, "")])
        cells = [law, _ci(describe(nom))]
        for label, _ in PERTURBATIONS:
            pert = _objective(runs, "paper-fair-real", ROBUST_WEIGHT, runs.robust[(law, label)])
            p = paired(nom, pert)
            measurable = not p["ci_lo"] <= 0 <= p["ci_hi"]
            changes[label].append(p["mean_diff"])
            bites[label] += measurable
            cells.append(f"{p['mean_diff']:+.3g} [{p['ci_lo']:.3g}, {p['ci_hi']:.3g}]"
                         + (" *" if measurable else ""))
        rows.append(cells)
    doc.table(["law", "nominal objective", *[label for label, _ in PERTURBATIONS]], rows)
    said = [f"{label}: {min(changes[label]):+.3g} to {max(changes[label]):+.3g} across the "
            f"laws, measurable for {bites[label]} of {len(runs.laws)}"
            for label, _ in PERTURBATIONS]
    doc.p("* the interval excludes 0: the law's objective changes measurably under that "
          "perturbation. The changes, law by law: " + "; ".join(said) + ". Where every law "
          "moves by a similar amount, the drives' limits, not the law, set the move; a "
          "perturbation measurable for no law does not bite at these gains.")


def _front_figure(runs: RealRuns, path: Path) -> Path:
    from ..records import plotting
    plt = plotting.plt
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
    for row, t in zip(axes, REAL_TUNINGS):
        metric, weights = runs.tunings[t].sweep
        for k, law in enumerate(runs.laws):
            pts = np.array([[_mean_sum(runs.metrics[(t, w)][law], m)
                             for m in ("itae", "tv_per_s", "hf_power")] for w in weights])
            for ax, col in zip(row, (1, 2)):
                ax.plot(pts[:, col], pts[:, 0], "o-", ms=3, color=f"C{k % 10}", label=law)
        for ax, lab in zip(row, ("TV [N m/s]", "power above 10 Hz [N² m²]")):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(f"torque {lab}, Σ joints")
            ax.set_ylabel("ITAE, Σ joints [rad s²]")
            ax.set_title(t, fontsize=9)
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return plotting.save_figure(fig, path)
