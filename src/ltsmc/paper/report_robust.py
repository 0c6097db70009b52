"""Two sections of the reproduction report: robustness over seeded runs (plant ≠ model,
payload, sensor noise; each law's own degradation and the difference) and the
continuous-time, variable-step runs."""

from __future__ import annotations

import numpy as np

from ..records.metrics import StepMetrics
from ..records.trajectory import Trajectory
from ..util.document import Document, fmt, fmt_joints as _j
from ..scenarios.scenario import Scenario

__all__ = ["robustness_section", "continuous_section"]


def _ci(d: dict, key: str = "mean") -> str:
    return f"{fmt(d[key])} [{fmt(d['ci_lo'])}, {fmt(d['ci_hi'])}]"


def robustness_section(doc: Document, robust: dict[tuple[str, str], StepMetrics],
                       sc: dict[str, Scenario]) -> None:
    """Section: the paper's noisy pair over seeded runs, plant ≠ model, sensor noise."""
    from ..studies.analysis import describe, paired
    from .runs import ROBUST_CONDITIONS
    conds = [c for c, _ in ROBUST_CONDITIONS]
    n = robust[(conds[0], "SMC")].rms_ss.shape[0]
    c_s, c_l = sc["paper-smc-noise"].controller, sc["paper-ltsmc-noise"].controller
    doc.h2("Robustness: several seeds, plant ≠ model, measurement noise")
    doc.p(f"The paper's noisy scenarios (40 % disturbance) over {n} seeds per condition; run i "
          "of every cell draws the same disturbance, plant and sensor noise, so SMC (sat) and "
          "LTSMC (sign) are compared on paired runs. Plant within the ± band: every AKB "
          "constant drawn uniformly within its published tolerance; payload: a point mass at "
          "the wrist centre the controller does not know; measurement noise: white, on the q "
          "and q̇ the controller sees. Mean [95 % CI] of the settled RMS error (last 1 s) and "
          "the paired difference LTSMC − SMC; 'lower' is the share of runs where LTSMC's is "
          f"lower. Only the paper's own gains are tested here (λ = {_j(c_s.lam)} 1/s, "
          f"K = {_j(c_s.K)} N m, SMC with φ = {_j(c_s.phi)}; LTSMC with K_α = "
          f"{c_l.K_alpha:g}), weak gains, under which neither law degrades much; the "
          "tuned laws are run under perturbations that bite (inertias ± 30 %, the rated "
          "payload, another AKB constant set in the controller's model) in the section "
          "'Tuned fairly under drive limits and quantised, delayed sensing'.")
    rows = []
    for cond in conds:
        a, b = robust[(cond, "SMC")], robust[(cond, "LTSMC")]
        for j in range(3):
            p = paired(a.rms_ss[:, j], b.rms_ss[:, j])
            failed = int((a.failed[:, 0] >= 0).sum() + (b.failed[:, 0] >= 0).sum())
            rows.append([cond, str(j + 1), _ci(describe(a.rms_ss[:, j])),
                         _ci(describe(b.rms_ss[:, j])), _ci(p, "mean_diff"),
                         f"{100 * p['frac_b_lower']:.0f} %", str(failed)])
    doc.table(["condition", "joint", "SMC rms_ss [rad]", "LTSMC rms_ss [rad]",
               "LTSMC − SMC", "lower", "diverged"], rows)
    nom = conds[0]
    a, b = robust[(nom, "SMC")], robust[(nom, "LTSMC")]
    step = float(sc["paper-smc-noise"].reference.amplitude[0])
    far = [j for j in range(3) if min(np.nanmean(a.rms_ss[:, j]), np.nanmean(b.rms_ss[:, j]))
           > 0.1 * step]
    near = [j for j in range(3) if j not in far]
    p_n = [paired(a.rms_ss[:, j], b.rms_ss[:, j]) for j in range(3)]
    wins = [j for j in near if p_n[j]["ci_hi"] < 0]
    text = ("On the nominal plant LTSMC's settled error is lower on joint"
            + ("s " if len(wins) > 1 else " ") + " and ".join(str(j + 1) for j in wins)
            + " (" + "; ".join(f"{_ci(p_n[j], 'mean_diff')} rad, lower in "
                              f"{100 * p_n[j]['frac_b_lower']:.0f} % of runs" for j in wins)
            + ")" if wins else "On the nominal plant LTSMC's settled error is lower on no "
            "joint that reaches its target")
    for j in far:
        text += (f". Joint {j + 1} is a win for neither: under both laws it is still "
                 f"{fmt(float(np.nanmean(b.rms_ss[:, j])))} rad from its target (its reaching "
                 "phase outlasts the run), so its difference of "
                 f"{fmt(p_n[j]['mean_diff'])} rad is "
                 f"{fmt(100 * abs(p_n[j]['mean_diff']) / float(np.nanmean(a.rms_ss[:, j])))} % "
                 "of the error")
    doc.p(text + ".")
    rows, verdicts = [], []
    for cond in conds[1:]:
        own = {}
        for law in ("SMC", "LTSMC"):
            own[law] = [paired(robust[(nom, law)].rms_ss[:, j], robust[(cond, law)].rms_ss[:, j])
                        for j in range(3)]
        for j in range(3):
            dsm = robust[(cond, "SMC")].rms_ss[:, j] - robust[(nom, "SMC")].rms_ss[:, j]
            dlt = robust[(cond, "LTSMC")].rms_ss[:, j] - robust[(nom, "LTSMC")].rms_ss[:, j]
            rows.append([cond, str(j + 1), _ci(own["SMC"][j], "mean_diff"),
                         _ci(own["LTSMC"][j], "mean_diff"), _ci(paired(dsm, dlt), "mean_diff")])
        worse = {law: [j + 1 for j in range(3) if own[law][j]["ci_lo"] > 0] for law in own}
        better = {law: [j + 1 for j in range(3) if own[law][j]["ci_hi"] < 0] for law in own}
        if not any(worse.values()) and not any(better.values()):
            verdicts.append(f"{cond}: neither law degrades measurably (every CI of SMC's and "
                            "of LTSMC's own change contains 0).")
            continue

        def js(x):
            return ("joints " if len(x) > 1 else "joint ") + ", ".join(map(str, x))
        verdicts.append(f"{cond}: " + "; ".join(
            law + " " + (", ".join(([f"worse on {js(worse[law])}"] if worse[law] else [])
                                   + ([f"better on {js(better[law])}"] if better[law] else []))
                         or "no measurable change") for law in own) + ".")
    doc.p("Degradation from the nominal plant: each law's own paired change of rms_ss "
          "(uncertain minus nominal, same seeds) and the difference of the two (LTSMC's minus "
          "SMC's), rad, mean [95 % CI]. A difference whose CI contains 0 shows no difference "
          "in robustness only where the laws degrade at all; look at their own changes first.")
    doc.table(["condition", "joint", "SMC's change", "LTSMC's change",
               "LTSMC's − SMC's"], rows)
    doc.ul(verdicts)
    doc.p("These pairs differ in the switching function as well as in the tuning (the "
          "paper's pairing: SMC with a boundary layer, LTSMC with sign switching). A "
          "boundary layer leaves an offset wherever an unmodelled torque (such as the "
          "payload's gravity) must be carried inside the layer, and sign switching rejects "
          "it at the price of chattering; `ltsmc study same-switching` separates the two "
          "effects with equal switching functions.")


def continuous_section(doc: Document, cont: dict[str, dict], tr: dict[str, Trajectory]
                       ) -> None:
    """Section: the paper's runs in continuous time with RK45 (ode45's method)."""
    from ..records.metrics import total_variation_rate
    from .runs import CONTINUOUS_MAX_EVALS
    doc.h2("Continuous time, variable step: can the solver hide the chattering?")
    doc.p("A Simulink model of the paper would by default integrate with ode45 (Dormand–Prince "
          "RK45, relative tolerance 1e-3), evaluating the controller at every solver stage "
          "instead of holding it over a 1 ms sample. The same runs with scipy's "
          "`solve_ivp(method=\"RK45\", rtol=1e-3, atol=1e-6)`, the error integral as a state, "
          "the same held disturbance values (`paper/continuous.py`); torque TV on a "
          "1 kHz dense output, at the solver's own steps, and in the sampled-data run over the "
          "same window:")
    rows = []
    for name, r in cont.items():
        t, tau = r["t"], r["tau"]
        k = t >= 1.0
        if k.sum() > 1:
            tv_dense = [total_variation_rate(t[k], tau[k, j]) for j in range(3)]
            ks = r["t_steps"] >= 1.0
            tv_steps = [total_variation_rate(r["t_steps"][ks], r["tau_steps"][ks, j])
                        for j in range(3)]
            n = t.size
            tv_samp = [total_variation_rate(tr[name].t[1000:n], tr[name].tau[0, 1000:n, j])
                       for j in range(3)]
            dq = np.abs(r["q"][-1] - tr[name].q[0, n - 1])
            cells = [_j(tv_dense), _j(tv_steps), _j(tv_samp), _j(dq)]
        else:
            cells = ["—", "—", "—", "—"]
        status = (f"stalled at t = {fmt(r['stalled_at'])} s after {r['evals']:,} evaluations"
                  if r["stalled_at"] is not None else
                  f"reached {fmt(r['reached'])} s in {r['t_steps'].size - 1:,} steps")
        rows.append([name, status, *cells])
    doc.table(["scenario", "solver", "TV dense 1 kHz [N m/s]", "TV at solver steps",
               "TV sampled-data", "q − q_sampled at the end, abs [rad]"], rows)
    stalled = [n for n, r in cont.items() if r["stalled_at"] is not None]
    smooth = [n for n, r in cont.items() if r["stalled_at"] is None]
    doc.p(("With a boundary layer the continuous-time run and the sampled-data run agree "
           f"({', '.join(smooth)}): the 1 ms zero-order hold changes little. " if smooth else "")
          + (f"With sign switching ({', '.join(stalled)}) the solver's step collapses as soon "
             "as S reaches 0 (with the disturbance from the first instants, without it once "
             "numerical noise makes S nonzero), and it does not get past that point within "
             f"{CONTINUOUS_MAX_EVALS:,} evaluations; an ode45 model of the law as printed "
             "meets the same discontinuity. So a variable-step solver does not turn the "
             "printed sign law into a smooth torque: a smooth figure needs a boundary layer "
             "(or another smoothing) in the model, or a plot that hides the switching." if
             stalled else ""))
