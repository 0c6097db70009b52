"""The reproduction report: settings, claimed vs measured, explanations from the data."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..plant.actuators import PUMA560_PEAK_TORQUE
from ..records.metrics import StepMetrics
from ..records.trajectory import Trajectory
from .claims import CLAIMS, ClaimRow
from ..util.document import Document, fmt, fmt_joints as _j
from ..scenarios.scenario import Scenario

if TYPE_CHECKING:
    from .report_drives import DrivesRuns
    from .report_real import RealRuns
    from .report_tuned import TunedRuns

__all__ = ["build_report", "fmt"]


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
    from ..arms.arm import AKB_FROM_DH_SIGN, DH_JOINT_RANGE_DEG, JOINT_RANGE_DEG
    step = float(scenarios["paper-smc"].reference.final[0]) if hasattr(
        scenarios["paper-smc"].reference, "final") else 5.0
    ranges = ", ".join(f"joint {j + 1} {lo:g}° … {hi:g}°" for j, (lo, hi) in
                       enumerate(JOINT_RANGE_DEG))
    dh = ", ".join(f"{lo:g}° … {hi:g}°" for lo, hi in DH_JOINT_RANGE_DEG)
    stops = " / ".join(f"{math.radians(hi):.3f}" for _, hi in JOINT_RANGE_DEG)
    in_range = []
    for name in ("smc-step-in-range", "ltsmc-step-in-range"):
        ref = scenarios[name].reference if name in scenarios else None
        if ref is not None and hasattr(ref, "final"):
            ok = all(math.radians(lo) <= v <= math.radians(hi)
                     for (lo, hi), a, b in zip(JOINT_RANGE_DEG, ref.initial, ref.final)
                     for v in (a, b))
            in_range.append((name, float(ref.final[0]), ok))
    rel = ("q_AKB = −q_std on joints 1–3" if all(x < 0 for x in AKB_FROM_DH_SIGN) else
           ", ".join(f"q{j + 1}_AKB = {'−' if x < 0 else '+'}q{j + 1}_std"
                     for j, x in enumerate(AKB_FROM_DH_SIGN)))
    doc.p(f"**The paper's step leaves the arm's range.** A {step:g} rad step is "
          f"{math.degrees(step):.0f}°. Corke's model gives the PUMA 560's joint ranges as "
          f"{dh} in his standard-DH convention; the explicit model's arm is its mirror "
          f"({rel}, checked against the `puma560-6` arm's gravity torques and inertia "
          f"matrix), so in the model's convention the ranges are {ranges}: from q = 0 no "
          f"joint can make it (the upper stops are {stops} rad: joint 2 stops at "
          f"+{JOINT_RANGE_DEG[1][1]:g}°, joint 3 at +{JOINT_RANGE_DEG[2][1]:g}°). The model "
          "has no joint stops, so the simulation follows the paper; the shipped "
          + " and ".join(f"`{n}`" for n, _, _ in in_range)
          + " scenarios repeat the experiment with a "
          + " / ".join(f"{x:g}" for x in sorted({x for _, x, _ in in_range})) + " rad step, "
          + ("inside every joint's range" if all(ok for *_, ok in in_range)
             else "**outside** the range of some joint") + " (sensitivity table).")


_SYMBOL = {"holds": "✓", "does not hold": "✗", "not reached": "—", "not measurable": "—"}


def _claims_table(doc: Document, claims: list[ClaimRow]) -> None:
    doc.h2("Claimed vs measured")
    doc.p("Measured values are per joint (joint 1 / joint 2 / joint 3); the paper does not say "
          "which joint its single numbers refer to. Verdict rules: overshoot within "
          "max(0.5, 50 %) percentage points; rise time within 25 %; errors within one order of "
          "magnitude; 'steady' torque holds if LTSMC's torque total variation is below SMC's. "
          "— marks a quantity that does not exist (e.g. a joint that never reaches 90 % of the "
          "step within the run, for rise time and for overshoot, whose 0 % would be vacuous). "
          "The paper calls the rise a 'transient error', so its RMS claims are scored on the "
          "settled window `rms_ss` (last 1 s); `rms_full` (whole post-step window, the step "
          "included) is shown beside them, not scored. Chattering is compared like for like: "
          "SMC and LTSMC with the same switching function (sign with sign, sat with sat).")
    groups: dict[tuple, list[ClaimRow]] = {}
    for c in claims:
        groups.setdefault((c.case, c.quantity, c.controller), []).append(c)
    rows = []
    for (case, qty, ctrl), rs in groups.items():
        ctx = _j([r.context for r in rs]) if "RMS" in qty else ""
        if "TV" in qty:
            ctx = "SMC: " + _j([r.claimed for r in rs])
        rows.append([case, qty, ctrl, fmt(rs[0].claimed) if "TV" not in qty else "steady",
                     _j([r.measured for r in rs]),
                     " / ".join(_SYMBOL.get(r.verdict.split(" (")[0], "?") for r in rs), ctx])
    doc.table(["case", "quantity", "controller", "claimed", "measured (j1 / j2 / j3)",
               "verdict (j1 / j2 / j3)", "beside (not scored)"], rows)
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
    K = sc["paper-smc"].controller.K
    from .physics import coupled_layer_offsets, sign_offset_bound
    from .report_readings import readings_items
    from .report_rise import rise_items
    from ..models import Puma560
    plant = Puma560(sc["paper-smc"].plant)
    items = rise_items(sc, tr, m)
    step_sample = 5.0 / math.sqrt(tr["paper-smc"].t[tr["paper-smc"].t >= 1.0].size)
    items.append(
        f"**RMS and steady-state error.** The RMS over the post-step window includes the 5 rad "
        f"step itself: the first sample alone contributes 5/√N = {fmt(step_sample)} rad, so "
        f"no controller can reach the printed 1e-6 or 1e-12 over that window (measured "
        f"rms_full: SMC {_j(smc.rms_full[0])}, LTSMC {_j(lt.rms_full[0])} rad). Scored on the "
        f"settled window instead: rms_ss is SMC {_j(smc.rms_ss[0])}, LTSMC {_j(lt.rms_ss[0])} "
        f"rad, and the steady-state error (mean |e|, last 1 s) SMC "
        f"{_j(smc.steady_state_error[0])}, LTSMC {_j(lt.steady_state_error[0])} rad.")
    # SMC-sat: the residual comes from joint 2's saturation coupled through M^-1
    t_smc = tr["paper-smc"]
    last = t_smc.t >= t_smc.t[-1] - 1.0
    S_meas = t_smc.diagnostics["S"][0, last].mean(axis=0)
    ctrl = sc["paper-smc"].controller
    sat_joint = int(np.argmax(np.abs(S_meas) / np.array(ctrl.phi)))
    S_pred = coupled_layer_offsets(plant, t_smc.q[0, -1], ctrl.K, ctrl.phi, sat_joint,
                                   float(np.sign(S_meas[sat_joint])))
    others = [j for j in range(3) if j != sat_joint]
    items.append(
        "**Why SMC with a boundary layer keeps a residual error.** It is not switching ripple "
        f"(its torque hardly chatters: TV {_j(smc.tv_per_s[0])} N m/s). Joint "
        f"{sat_joint + 1} is still far outside its layer and saturated at ±K; with an exact "
        "model the loop is M(q) Ṡ = −K sat(S/φ), so that constant torque, coupled through "
        "M⁻¹, holds the other sliding variables inside their layers where their own "
        "restoring torque balances it: S_i = φ_i K_s M_is / (K_i M_ss) "
        "(`paper/physics.py`). Predicted at the final pose: "
        + ", ".join(f"S{j + 1} = {fmt(S_pred[j])}" for j in others)
        + "; measured (mean over the last 1 s): "
        + ", ".join(f"S{j + 1} = {fmt(S_meas[j])}" for j in others)
        + f" rad/s. On the surface e = S/λ: predicted e{others[-1] + 1} = "
        f"{fmt(S_pred[others[-1]] / ctrl.lam[others[-1]])}, measured "
        f"{fmt(float(t_smc.e[0, last, others[-1]].mean()))} rad.")
    # sampled sign law: bound K dt / (2 M lambda), checked on the dt sweep
    rows_dt = []
    for name in ("paper-ltsmc", "ltsmc-dt-0.1ms"):
        t_l = tr[name]
        dt = sc[name].simulation.control_dt
        m33 = float(plant.mass_matrix(t_l.q[0, -1])[2, 2])
        c = sc[name].controller
        bound = sign_offset_bound(c.K[2], dt, m33, c.lam[2])
        rows_dt.append((dt, bound, float(m[name].steady_state_error[0, 2])))
    slope = math.log(rows_dt[0][2] / rows_dt[1][2]) / math.log(rows_dt[0][0] / rows_dt[1][0])
    items.append(
        "**The sign-switching residual.** A sampled sign law does not chatter symmetrically: "
        "S_(k+1) = S_k − (K dt/M_ii) sign(S_k) settles into a period-2 cycle of amplitude "
        "K dt/M_ii whose centre may sit anywhere within half of it, so the mean error on joint "
        "3 can be up to K dt / (2 M₃₃ λ₃). Bound vs measured steady-state error of LTSMC on "
        "joint 3: " + "; ".join(f"dt = {fmt(d)} s: bound {fmt(b)}, measured {fmt(e)} rad"
                                for d, b, e in rows_dt)
        + f". The measured offset stays below the bound and falls as dt^{slope:.2f} across "
        "the sweep (the bound falls as dt¹): the offset is set by where the cycle settles, "
        "not by a fixed ripple, and an estimate of order K dt²/M₃₃ would be an order of "
        "magnitude too small.")
    items.append(
        f"**Overshoot.** Measured SMC {_j(smc.overshoot_pct[0])} %, LTSMC "
        f"{_j(lt.overshoot_pct[0])} % without disturbance; with disturbance SMC "
        f"{_j(smcn.overshoot_pct[0])} %, LTSMC {_j(ltn.overshoot_pct[0])} %. Both laws approach "
        "the target along the sliding surface (a first-order decay), so large overshoot is not "
        "expected from either.")
    sign_s, sat_l = m["smc-sign"], m["ltsmc-sat"]
    sign_sn, sat_ln = m["smc-sign-noise"], m["ltsmc-sat-noise"]

    def amp(mm):
        rate = mm.switch_rate[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(rate > 0, mm.tv_per_s[0] / rate, np.nan)

    tv01 = m["ltsmc-dt-0.1ms"].tv_per_s[0]
    items.append(
        "**Chattering, like for like.** The paper pairs SMC with a boundary layer against "
        "LTSMC with sign switching, which mixes the switching function with the tuning. "
        f"With the same switching function: sign, no disturbance, torque TV SMC "
        f"{_j(sign_s.tv_per_s[0])} vs LTSMC {_j(lt.tv_per_s[0])} N m/s; sat (φ = 0.1) SMC "
        f"{_j(smc.tv_per_s[0])} vs LTSMC {_j(sat_l.tv_per_s[0])} N m/s; with the 40 % "
        f"disturbance sign {_j(sign_sn.tv_per_s[0])} vs {_j(ltn.tv_per_s[0])}, sat "
        f"{_j(smcn.tv_per_s[0])} vs {_j(sat_ln.tv_per_s[0])} N m/s. The tuning does not "
        "remove chattering; the boundary layer does. TV per second grows as 1/dt (LTSMC at "
        f"dt = 0.1 ms: {_j(tv01)} N m/s), so the dt-independent size of the switching is the "
        "torque jump per sign change of S (TV / switch rate): sign switching "
        f"SMC {_j(amp(sign_s))}, LTSMC {_j(amp(lt))} N m, i.e. about 2K = {2 * K[0]:g} N m on "
        "the joints that slide. Power above 10 Hz with the disturbance: LTSMC "
        f"{_j(ltn.hf_power[0])} vs SMC {_j(smcn.hf_power[0])} N²m².")
    if "paper-smc-long" in m:
        ml = m["paper-smc-long"]
        dur = sc["paper-smc-long"].simulation.duration
        items.append(
            f"**Joint 2's reaching phase, seen to its end.** The paper's SMC run over {dur:g} s: "
            f"joint 2 enters its boundary layer {fmt(ml.reaching_time[0, 1])} s after the step "
            f"(estimate |S(0)| M₂₂ / K = {fmt(ml.reaching_bound[0, 1])} s, with M₂₂ taken at "
            "the start). Its 10–90 % rise takes "
            f"{fmt(ml.rise_time[0, 1])} s and it settles (2 % band) "
            f"{fmt(ml.settling_time[0, 1])} s after the step: the joint creeps up while S₂ "
            "is still outside the layer (figure `reaching.png`).")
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
    if "smc-pid-surface" in m and "ltsmc-alpha-unbounded" in m:
        items.extend(readings_items(sc, tr, m))
    r_s = smcn.rms_full[0] / smc.rms_full[0]
    r_l = ltn.rms_full[0] / lt.rms_full[0]
    items.append(
        "**RMS increase under disturbance.** The paper's 0.0122 %, 0.0164 % and 9.17 % do not "
        "follow from its own numbers (11e-4 / 1.2e-6 ≈ 917×). Measured rms_full ratio "
        f"(40 % disturbance / none): SMC {_j(r_s)}, LTSMC {_j(r_l)}.")
    missing: dict[tuple[str, int], list[str]] = {}
    for name, mm in m.items():
        for field in ("rise_time", "settling_time", "reaching_time"):
            for j in range(3):
                if math.isnan(getattr(mm, field)[0, j]):
                    missing.setdefault((field, j + 1), []).append(name)
    doc.ul(items)
    if missing:
        doc.p("Quantities that do not exist (never reached within the run), once per quantity "
              "and joint:")
        doc.ul([f"{field}, joint {j}: {len(names)} of {len(m)} scenarios"
                + ("" if len(names) == len(m) else f" ({', '.join(names)})")
                for (field, j), names in sorted(missing.items())])


def _sensitivity(doc: Document, sc: dict[str, Scenario], m: dict[str, StepMetrics]) -> None:
    from .runs import RUNS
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
                 figures: dict[str, Path], out: Path, quick: bool,
                 robust: dict[tuple[str, str], StepMetrics] | None = None,
                 continuous: dict[str, dict] | None = None,
                 tuned: "TunedRuns | None" = None, real: "RealRuns | None" = None,
                 drives: "DrivesRuns | None" = None) -> Document:
    from ..models import Puma560Constants
    from .physics import time_optimal_rises
    doc = Document("Reproduction of LTSMC vs SMC on the PUMA 560 (joints 1–3)")
    rise = next(c.smc for c in CLAIMS if c.case == "no disturbance" and c.metric == "rise_time")
    optimal = time_optimal_rises(Puma560Constants(), float(
        scenarios["paper-smc"].reference.amplitude[0]), PUMA560_PEAK_TORQUE)
    held = sum(c.verdict == "holds" for c in claims)
    doc.p("This report runs the paper's experiment as the project's specification defines it "
          "(experiment-spec.md §4), measures what the paper measures (§5) and puts each claimed "
          f"number beside the measured one. In short: {held} of {len(claims)} joint-level "
          "comparisons hold. The paper's rise times and 1e-12-level errors cannot come from its "
          f"printed gains (and a joint moving alone at the PUMA's torque limits rises at best "
          f"in {_j(optimal)} s, so "
          + (" and ".join(f"joint {j + 1}" for j in range(3) if optimal[j] > rise)
             + f" cannot make the paper's {rise:g} s even alone" if max(optimal) > rise else
             f"each joint alone could make the paper's {rise:g} s")
          + "); LTSMC with sign switching chatters more, not less, than SMC with a "
          "boundary layer, and with the same switching function the two chatter alike, so the "
          "difference is the boundary layer, not the tuning; and with the integral term the "
          "tuning factor α saturates at 1, so LTSMC mostly behaves as SMC. Nothing below was "
          "tuned to land on a paper number." + (" (Quick mode: shortened runs, numbers not comparable.)"
                             if quick else ""))
    _settings(doc, scenarios, quick)
    _claims_table(doc, claims)
    _explanations(doc, scenarios, trajs, metrics)
    _sensitivity(doc, scenarios, metrics)
    if robust:
        from .report_robust import robustness_section
        robustness_section(doc, robust, scenarios)
    if continuous:
        from .report_robust import continuous_section
        continuous_section(doc, continuous, trajs)
    if tuned:
        from .report_tuned import tuned_section
        tuned_section(doc, tuned, out / "figures")
    if real:
        from .report_real import real_section
        real_section(doc, real, out / "figures")
    if drives:
        from .report_drives import drives_section
        drives_section(doc, drives, out / "figures")
    doc.h2("Figures")
    captions = {
        "fig3": "Fig. 3 — joint positions and reference, no disturbance (SMC vs LTSMC).",
        "fig4": "Fig. 4 — joint positions, 40 % band-limited white-noise disturbance.",
        "fig5": "Fig. 5 — controller torque, no disturbance, SMC and LTSMC each with sat "
                "(φ = 0.1) and sign switching, with a 0.2 s zoom showing chattering.",
        "fig6": "Fig. 6 — controller torque (τ, before d is added), 40 % disturbance, the "
                "same four laws.",
        "fig7": "Fig. 7 — tracking error, no disturbance, the same four laws; right: |e| on a "
                "log scale.",
        "sliding": "Sliding variable S, tuning factor α, λ_tune and V = ½SᵀMS, no disturbance.",
        "sliding_noise": "The same diagnostics with the 40 % disturbance.",
        "sensitivity": "Sensitivity: K_α, α laws, SMC variants, noise sample time, control_dt.",
        "reaching": "Joint 2's |S| over a long run of the paper's SMC, with the boundary layer "
                    "and the reaching-time estimate.",
    }
    for key, cap in captions.items():
        if key in figures:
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
