"""The reproduction report: settings, claimed vs measured, explanations from the data."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..metrics import StepMetrics
from ..trajectory import Trajectory
from .claims import ClaimRow
from .document import Document
from .scenario import Scenario

__all__ = ["build_report", "fmt"]


def fmt(v: float, digits: int = 3) -> str:
    """Compact number; NaN (a quantity that does not exist) is shown as an em dash."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if v == 0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e4:
        return f"{v:.{digits}g}"
    return f"{v:.{max(digits - 1, 1)}e}"


def _j(values) -> str:
    return " / ".join(fmt(float(v)) for v in values)


def _settings(doc: Document, scenarios: dict[str, Scenario], quick: bool) -> None:
    doc.h2("Settings")
    sc = scenarios["paper-smc"].simulation
    doc.p(f"Every run: PUMA 560 joints 1–3, explicit AKB model with the published constants "
          f"(plant = controller's nominal model), step 0 → 5 rad at t = 1 s on every joint, "
          f"duration {sc.duration:g} s{' (--quick)' if quick else ''}, controller sample time "
          f"{sc.control_dt:g} s with zero-order hold, RK4 with {sc.substeps} substep(s), "
          f"initial state q = q̇ = 0, seed {sc.seed}, one run per scenario.")
    rows = []
    for name in ("paper-smc", "paper-ltsmc", "paper-smc-noise", "paper-ltsmc-noise"):
        r = scenarios[name].resolved
        c, d = r["controller"], r["disturbance"]
        extra = (f"K_α = {c['K_alpha']:g}, {c['alpha_law']}, α ∈ {c['alpha_bounds']}, "
                 f"integral {c['integral']}" if c["type"] == "ltsmc" else f"surface {c['surface']}")
        dist = ("none" if d["type"] == "none" else
                f"band-limited white noise, rms {d.get('rms', float('nan')):g} N m, "
                f"held {d['sample_time']:g} s")
        rows.append([name, c["type"], _j(c["lam"]), _j(c["K"]) + f" ({c['gain_units']})",
                     c["switching"] + (f", φ = {c['phi'][0]:g}" if c["switching"] != "sign"
                                       else ""), extra, dist])
    doc.table(["scenario", "law", "λ [1/s]", "K", "switching", "options", "disturbance"], rows)
    doc.p("The resolved scenario of every run (all defaults filled in) is saved beside its "
          "trajectory under `runs/<scenario>/`.")


_SYMBOL = {"holds": "✓", "does not hold": "✗", "not reached": "—", "not measurable": "—"}


def _claims_table(doc: Document, claims: list[ClaimRow]) -> None:
    doc.h2("Claimed vs measured")
    doc.p("Measured values are per joint (joint 1 / joint 2 / joint 3); the paper does not say "
          "which joint its single numbers refer to. Verdict rules: overshoot within "
          "max(0.5, 50 %) percentage points; rise time within 25 %; errors within one order of "
          "magnitude; 'steady' torque holds if LTSMC's torque total variation is below SMC's. "
          "— marks a quantity that does not exist (e.g. a joint that never reaches 90 % of the "
          "step within the run). The RMS error is `rms_full` (whole post-step window).")
    groups: dict[tuple, list[ClaimRow]] = {}
    for c in claims:
        groups.setdefault((c.case, c.quantity, c.controller), []).append(c)
    rows = []
    for (case, qty, ctrl), rs in groups.items():
        rows.append([case, qty, ctrl, fmt(rs[0].claimed) if "TV" not in qty else "steady",
                     _j([r.measured for r in rs]),
                     " / ".join(_SYMBOL.get(r.verdict.split(" (")[0], "?") for r in rs)])
    doc.table(["case", "quantity", "controller", "claimed", "measured (j1 / j2 / j3)",
               "verdict (j1 / j2 / j3)"], rows)
    doc.p("✓ holds, ✗ does not hold, — not reached / not measurable; `claims.csv` gives "
          "each verdict in words with the measured-to-claimed ratio.")
    n = sum(c.verdict == "holds" for c in claims)
    doc.p(f"{n} of {len(claims)} joint-level comparisons hold. The full table is in "
          "`claims.csv`.")


def _explanations(doc: Document, sc: dict[str, Scenario], tr: dict[str, Trajectory],
                  m: dict[str, StepMetrics]) -> None:
    doc.h2("Why the numbers differ")
    smc, lt = m["paper-smc"], m["paper-ltsmc"]
    smcn, ltn = m["paper-smc-noise"], m["paper-ltsmc-noise"]
    t_after = sc["paper-smc"].simulation.duration - 1.0
    K = sc["paper-smc"].controller.K
    items = []
    items.append(
        f"**Rise time.** Measured SMC rise times are {_j(smc.rise_time[0])} s. The reaching-"
        f"time estimate |S(0)| M_ii / K is {_j(smc.reaching_bound[0])} s with K = {K[0]:g} N m; "
        f"measured reaching times (|S| ≤ φ) are {_j(smc.reaching_time[0])} s, against "
        f"{t_after:g} s of run after the step. Joint 2 (S(0) = λ₂·5 = 30 rad/s, M₂₂ ≈ 6.8 kg m²) "
        "cannot finish its reaching phase within the run, so it never rises to 90 %. Even with "
        "instant reaching, on the sliding surface e decays as exp(−λt), whose 10–90 % time is "
        f"ln 9 / λ = {_j(np.log(9) / np.array(sc['paper-smc'].controller.lam))} s: with λ₁ = 1 "
        "no joint-1 rise time near 0.4 s is possible. The fast-reaching variant (exponential "
        "reaching K_D S with K_D = 50 1/s in acceleration units, time constant 20 ms ≪ 1/λ) "
        f"gives rise times {_j(m['smc-fast-reaching'].rise_time[0])} s at a peak torque of "
        f"{_j(np.abs(tr['smc-fast-reaching'].tau[0]).max(axis=0))} N m, far beyond the "
        "PUMA's drives; that is what the paper's figures would need.")
    step_sample = 5.0 / math.sqrt(tr["paper-smc"].t[tr["paper-smc"].t >= 1.0].size)
    items.append(
        f"**RMS and steady-state error.** The RMS over the post-step window includes the 5 rad "
        f"step itself: the first sample alone contributes 5/√N = {fmt(step_sample)} rad, so "
        f"no controller can reach the printed 1e-6 or 1e-12 over that window. Measured "
        f"rms_full: SMC {_j(smc.rms_full[0])}, LTSMC {_j(lt.rms_full[0])} rad. The paper's "
        f"1e-12-level figures could only describe a settled window: over the last 1 s, rms_ss "
        f"is SMC {_j(smc.rms_ss[0])}, LTSMC {_j(lt.rms_ss[0])} rad, and the steady-state error "
        f"(mean |e|, last 1 s) SMC {_j(smc.steady_state_error[0])}, LTSMC "
        f"{_j(lt.steady_state_error[0])} rad. A sign-switching law at a 1 ms sample keeps "
        "chattering around S = 0: every sample changes ė by about K·dt/M_ii, an error ripple "
        f"of order K·dt²/M₃₃ ≈ {fmt(K[2] * 1e-6 / 1.1625)} rad on joint 3, far above 1e-10 rad.")
    items.append(
        f"**Overshoot.** Measured SMC {_j(smc.overshoot_pct[0])} %, LTSMC "
        f"{_j(lt.overshoot_pct[0])} % without disturbance; with disturbance SMC "
        f"{_j(smcn.overshoot_pct[0])} %, LTSMC {_j(ltn.overshoot_pct[0])} %. Both laws approach "
        "the target along the sliding surface (a first-order decay), so large overshoot is not "
        "expected from either.")
    lt_tv, smc_tv = lt.tv_per_s[0], smc.tv_per_s[0]
    items.append(
        f"**Chattering.** LTSMC uses sign switching (the paper claims no boundary layer is "
        f"needed). Its torque total variation is {_j(lt_tv)} N m/s against SMC's (boundary "
        f"layer φ = 0.1) {_j(smc_tv)} N m/s without disturbance, and {_j(ltn.tv_per_s[0])} vs "
        f"{_j(smcn.tv_per_s[0])} N m/s with it; power above 10 Hz LTSMC {_j(ltn.hf_power[0])} vs "
        f"SMC {_j(smcn.hf_power[0])} N²m². S changes sign {_j(ltn.switch_rate[0])} times per "
        "second under LTSMC. The claim that LTSMC's torque is steady while SMC's chatters is "
        "reversed in our measurement: removing the boundary layer brings chattering back, and "
        "tuning λ does not remove it.")
    alpha_rows = []
    for name, label in (("ltsmc-kalpha-0.25", "0.25"), ("paper-ltsmc", "0.5"),
                        ("ltsmc-kalpha-1.0", "1"), ("ltsmc-kalpha-10.0", "10")):
        a = tr[name].diagnostics["alpha"][0, tr[name].t >= 1.0]
        alpha_rows.append(f"K_α = {label}: α ∈ [{_j(a.min(axis=0))}] .. [{_j(a.max(axis=0))}]")
    items.append(
        "**LTSMC collapses to SMC.** After the step, α = clip(|K_α e + ė + K_α²/2 I|, 0.5, 1); "
        "the integral grows with the error, so |a| soon exceeds 1 and α sits at 1. Ranges over "
        "the post-step window: " + "; ".join(alpha_rows) + ". With K_α = 10 LTSMC is *identical* "
        "to SMC with sign switching (α ≡ 1; the test suite checks the trajectories are equal "
        "bit for bit); final errors K_α = 10: "
        f"{_j(m['ltsmc-kalpha-10.0'].final_error[0])} rad.")
    r_s = smcn.rms_full[0] / smc.rms_full[0]
    r_l = ltn.rms_full[0] / lt.rms_full[0]
    items.append(
        "**RMS increase under disturbance.** The paper's 0.0122 %, 0.0164 % and 9.17 % do not "
        "follow from its own numbers (11e-4 / 1.2e-6 ≈ 917×). Measured rms_full ratio "
        f"(40 % disturbance / none): SMC {_j(r_s)}, LTSMC {_j(r_l)}.")
    nan_notes = []
    for name, mm in m.items():
        for field in ("rise_time", "settling_time", "reaching_time"):
            js = [j + 1 for j in range(3) if math.isnan(getattr(mm, field)[0, j])]
            if js:
                nan_notes.append(f"{name}: {field} does not exist for joint(s) "
                                 f"{', '.join(map(str, js))} (never reached within the run)")
    doc.ul(items)
    if nan_notes:
        doc.p("Quantities reported as NaN / —:")
        doc.ul(nan_notes)


def _sensitivity(doc: Document, sc: dict[str, Scenario], m: dict[str, StepMetrics]) -> None:
    from .reproduce import RUNS
    doc.h2("Sensitivity runs")
    rows = []
    for r in RUNS:
        if r.group in ("paper", "paper-noise"):
            continue
        mm = m[r.scenario]
        rows.append([r.group, r.label, r.scenario, _j(mm.final_error[0]), _j(mm.rms_ss[0]),
                     _j(mm.rise_time[0]), _j(mm.tv_per_s[0])])
    doc.table(["group", "run", "scenario", "final |e| [rad]", "rms_ss [rad]", "rise [s]",
               "torque TV [N m/s]"], rows)
    doc.p("Noise sample time 0.01 s keeps Simulink's noise power 0.4 (rms = √(0.4/0.01) = "
          "6.32 N m), as the Band-Limited White Noise block does when only its sample time is "
          "changed.")


def build_report(scenarios: dict[str, Scenario], trajs: dict[str, Trajectory],
                 metrics: dict[str, StepMetrics], claims: list[ClaimRow],
                 figures: dict[str, Path], out: Path, quick: bool) -> Document:
    doc = Document("Reproduction of LTSMC vs SMC on the PUMA 560 (joints 1–3)")
    held = sum(c.verdict == "holds" for c in claims)
    doc.p("This report runs the paper's experiment as the project's specification defines it "
          "(experiment-spec.md §4), measures what the paper measures (§5) and puts each claimed "
          f"number beside the measured one. In short: {held} of {len(claims)} joint-level "
          "comparisons hold. The paper's rise times and 1e-12-level errors cannot come from its "
          "printed gains; LTSMC with sign switching chatters more, not less, than SMC with a "
          "boundary layer; and with the integral term the tuning factor α saturates at 1, so "
          "LTSMC mostly behaves as sign-switching SMC. Nothing below was tuned to land on a "
          "paper number." + (" (Quick mode: shortened runs, numbers not comparable.)"
                             if quick else ""))
    _settings(doc, scenarios, quick)
    _claims_table(doc, claims)
    _explanations(doc, scenarios, trajs, metrics)
    _sensitivity(doc, scenarios, metrics)
    doc.h2("Figures")
    captions = {
        "fig3": "Fig. 3 — joint positions and reference, no disturbance (SMC vs LTSMC).",
        "fig4": "Fig. 4 — joint positions, 40 % band-limited white-noise disturbance.",
        "fig5": "Fig. 5 — controller torque, no disturbance, with a 0.2 s zoom showing "
                "chattering.",
        "fig6": "Fig. 6 — controller torque (τ, before d is added), 40 % disturbance.",
        "fig7": "Fig. 7 — tracking error, no disturbance; right: |e| on a log scale.",
        "sliding": "Sliding variable S, tuning factor α, λ_tune and V = ½SᵀMS, no disturbance.",
        "sliding_noise": "The same diagnostics with the 40 % disturbance.",
        "sensitivity": "Sensitivity: K_α, α laws, SMC variants, noise sample time, control_dt.",
    }
    for key, cap in captions.items():
        doc.image(figures[key], f"figures/{figures[key].name}", cap)
    doc.h2("Interpretation used (where the paper is loose)")
    doc.ul([
        "Printed eq. 24 is dimensionally inconsistent; the equivalent control is "
        "M̂(q)(q̈_d + λė) + N̂(q, q̇), what it reduces to with an exact model.",
        "The paper's α = K e + ė + K²/2 Σe is unbounded; the abstract says α varies between "
        "one half and one, so α = clip(|a|, 0.5, 1) by default (other laws: sensitivity runs).",
        "K_α (the paper's unnamed coefficient K of the tuning law) is 0.5 by default; "
        "K_p = K_v = K_i = 10 are read as the switching gain K = 10 N m of each joint.",
        "40 % disturbance: Simulink's band-limited white noise, σ = 0.4 × 5 = 2 N m, a new value "
        "every 0.1 s, independent per joint, added to the torque.",
    ])
    return doc
