"""The report's rise-time explanations: what the paper's 0.4 s rise needs from the drives,
the rise no reading of the printed gains can beat, and the rise under the disturbance.

Every number comes from the model (``paper/physics.py``) or from the runs.
"""

from __future__ import annotations

import math

import numpy as np

from ..plant.actuators import PUMA560_PEAK_TORQUE, PUMA560_TORQUE_SOURCE
from ..records.metrics import StepMetrics
from ..records.trajectory import Trajectory
from .claims import CLAIMS
from ..util.document import fmt, fmt_joints as _j
from ..scenarios.scenario import Scenario

__all__ = ["rise_items", "k_bound_coverage"]


def _limits() -> str:
    return " / ".join(f"{x:g}" for x in PUMA560_PEAK_TORQUE)


def _claim(case: str) -> tuple[float, float]:
    c = next(c for c in CLAIMS if c.case == case and c.metric == "rise_time")
    return c.smc, c.ltsmc


def k_bound_coverage(sc: Scenario, tr: Trajectory, K) -> tuple[bool, str]:
    """Whether a run meets the assumptions of :func:`physics.k_limited_rise` for the switching
    gains ``K`` (N m), and if not, the first reason why.

    Covered: SMC or LTSMC, gains in torque units equal to ``K``, ``K_D = 0``, the PD
    surface, no disturbance, no plant uncertainty, and ``0 <= lam_t dt < 1`` on every sample
    (``lam_t`` the law's diagnostic ``lambda_tune``, or ``lam`` for SMC)."""
    r = sc.resolved
    c = r["controller"]
    if c["type"] not in ("smc", "ltsmc"):
        return False, f"a {c['type']} law"
    if c.get("gain_units", "torque") != "torque":
        return False, "gains in acceleration units (K M(q) ψ)"
    if not np.allclose(c["K"], K):
        return False, "other switching gains"
    if any(x != 0 for x in c.get("K_D", [0.0])):
        return False, "K_D S accelerates"
    if c.get("surface", "pd") != "pd":
        return False, "the PID surface's (λ/2)² e term accelerates"
    if r["disturbance"]["type"] != "none" or r.get("uncertainty", {}).get("type", "none") != "none":
        return False, "a disturbance or a plant ≠ model"
    dt = sc.simulation.control_dt
    lam_t = tr.diagnostics.get("lambda_tune")
    lam_t = np.asarray(c["lam"]) if lam_t is None else lam_t[0, tr.t >= sc.reference.time]
    if np.min(lam_t) < 0:
        return False, "λ_tune < 0"
    if np.max(lam_t) * dt >= 1:
        return False, (f"λ_tune·dt up to {_j(np.max(lam_t, axis=0) * dt)} (≥ 1: the damping "
                       "term, held over a sample, reverses q̇)")
    return True, ""


def rise_items(sc: dict[str, Scenario], tr: dict[str, Trajectory],
               m: dict[str, StepMetrics]) -> list[str]:
    """The rise-time items of "Why the numbers differ"."""
    from ..models import Puma560
    from .physics import bang_bang, k_limited_rise, time_optimal_rises
    smc, lt = m["paper-smc"], m["paper-ltsmc"]
    ctrl = sc["paper-smc"].controller
    K = np.asarray(ctrl.K, dtype=float)
    t_after = sc["paper-smc"].simulation.duration - sc["paper-smc"].reference.time
    plant = Puma560(sc["paper-smc"].plant)
    rise_claim = _claim("no disturbance")[0]
    step = float(sc["paper-smc"].reference.amplitude[0])
    lim = np.array(PUMA560_PEAK_TORQUE)
    alone = np.array([bang_bang(plant, step, rise_claim, joints=(j,))["peak_tau"][j]
                      for j in range(3)])
    together = bang_bang(plant, step, rise_claim)
    optimal = np.array(time_optimal_rises(plant.constants(), step, PUMA560_PEAK_TORQUE))
    can = [j + 1 for j in range(3) if optimal[j] <= rise_claim]
    cannot = [j + 1 for j in range(3) if optimal[j] > rise_claim]

    def joints(js):
        return " and ".join(f"{j}" for j in js)
    fr = tr["smc-fast-reaching"]
    items = [
        f"**Rise time.** Measured SMC rise times are {_j(smc.rise_time[0])} s. The reaching-"
        f"time estimate |S(0)| M_ii / K is {_j(smc.reaching_bound[0])} s with K = {K[0]:g} N m; "
        f"measured reaching times (|S| ≤ φ) are {_j(smc.reaching_time[0])} s, against "
        f"{t_after:g} s of run after the step. Joint 2 (S(0) = λ₂·{step:g} = "
        f"{ctrl.lam[1] * step:g} rad/s, M₂₂ ≈ {plant.mass_matrix(np.zeros(3))[1, 1]:.1f} kg m²) "
        "cannot finish its reaching phase within the run, so it never rises to 90 %. Even with "
        "instant reaching, on the sliding surface e decays as exp(−λt), whose 10–90 % time is "
        f"ln 9 / λ = {_j(np.log(9) / np.asarray(ctrl.lam))} s: with λ₁ = {ctrl.lam[0]:g} "
        f"no joint-1 rise time near {rise_claim:g} s is possible. A bang-bang move at constant "
        f"acceleration with a {rise_claim:g} s rise of the {step:g} rad step (accelerate, then "
        f"brake, {together['T']:.3f} s in all, {together['a']:.1f} rad/s² both ways) takes "
        f"{_j(alone)} N m on each joint moving alone and {_j(together['peak_tau'])} N m with "
        "all three moving together (inverse dynamics along the profile, "
        "`paper/physics.py`): against the PUMA 560 maximum joint torques, "
        f"{_limits()} N m ({PUMA560_TORQUE_SOURCE}), that is {_j(alone / lim)}× the limit "
        f"per joint alone and {_j(together['peak_tau'] / lim)}× with all three moving. "
        "The fastest move a joint alone can make at its limit (the time-optimal bang-bang "
        f"with gravity, see the tuned section) rises in {_j(optimal)} s: "
        + (f"joint{'s' if len(cannot) > 1 else ''} {joints(cannot)} cannot rise in "
           f"{rise_claim:g} s even alone" if cannot else "every joint alone can")
        + (f", joint{'s' if len(can) > 1 else ''} {joints(can)} alone can" if can and cannot
           else "") + ". The shipped fast-reaching "
        f"variant (K_D = 50 1/s in acceleration units) reaches "
        f"{_j(m['smc-fast-reaching'].rise_time[0])} s at peak torques of "
        f"{_j(np.abs(fr.tau[0]).max(axis=0))} N m, far more than that requirement (it is a "
        "high-gain loop, not a time-optimal one), and joint 1 still rises on its "
        f"λ₁ = {ctrl.lam[0]:g} surface."]
    kb = k_limited_rise(plant, K, step)
    alone_a = K / np.diag(plant.mass_matrix(np.zeros(3)))
    covered, beat = [], []
    for name, mm in m.items():
        if name not in sc or name not in tr or not hasattr(sc[name].reference, "amplitude"):
            continue
        ok, why = k_bound_coverage(sc[name], tr[name], K)
        amp = np.asarray(sc[name].reference.amplitude, dtype=float)
        bound = kb["rise"] * np.sqrt(amp / step)          # the bound scales as sqrt(step)
        rise = np.nan_to_num(mm.rise_time[0], nan=np.inf)
        if ok:
            covered.append((name, rise, bound))
        elif np.any(rise < bound) and np.allclose(sc[name].resolved["controller"]["K"], K):
            beat.append(f"`{name}` (rise {_j(mm.rise_time[0])} s; {why})")
    held = all(np.all(r >= b) for _, r, b in covered)
    closest = min(((float(r[j] / b[j]), n, j) for n, r, b in covered for j in range(3)),
                  default=(math.nan, "", 0))
    k10 = "ltsmc-alpha-unbounded-k10"
    k10_txt = ""
    if k10 in tr:
        t_k, a_k = tr[k10].t, tr[k10].diagnostics["alpha"][0]
        k10_txt = (f" `{k10}`'s α never goes negative (its smallest value after the step is "
                   f"{_j(a_k[t_k >= sc[k10].reference.time].min(axis=0))}); it escapes "
                   "through the sample, not the sign of α.")
    items.append(
        f"**No reading of the printed K = {K[0]:g} N m can rise in {rise_claim:g} s.** With the "
        "exact model the equivalent control cancels the dynamics, and on the PD surface "
        "S = λ_tune e + ė the loop after the step is q̈ = −λ_tune q̇ + M(q)⁻¹ K ψ(S), |ψ| ≤ 1: "
        "for λ_tune ≥ 0 the λ term only brakes a joint moving toward its target, so the only "
        "accelerating term is the switching torque, at most K per joint. Through M⁻¹, with "
        "the worst signs at the worst pose, joint j gets at most "
        f"a_j = max_q Σ_k |(M⁻¹)_jk| K_k = {_j(kb['accel'])} rad/s² (alone at q = 0: "
        f"K / M_jj = {_j(alone_a)}), so no such reading rises faster than accelerating at a_j "
        f"all the way: {_j(kb['rise'])} s for the {step:g} rad step (a move that must also stop "
        f"at the target, braking no harder, takes {_j(kb['rise_rest_to_rest'])} s; the damping "
        "term can brake harder, so only the first figure is a bound). The derivation is in "
        "`physics.k_limited_rise`; it covers SMC and LTSMC under any α law with "
        "0 ≤ λ_tune·dt < 1, sign or sat, without disturbance. "
        + (f"The {len(covered)} shipped runs it covers "
           + ("all rise slower than their bound" if held else
              "do **not** all rise slower than their bound")
           + f" (the closest: `{closest[1]}`, joint {closest[2] + 1}, at "
           f"{closest[0]:.3g}× its bound; the bound scales as √step). " if covered else "")
        + ("The runs with K = " f"{K[0]:g} N m that beat it leave its assumptions: "
           + "; ".join(beat) + "." if beat else "No run with that K beats it.") + k10_txt)
    (smc0, lt0), (smc1, lt1) = _claim("no disturbance"), _claim("40% disturbance")
    smcn, ltn = m["paper-smc-noise"], m["paper-ltsmc-noise"]
    with np.errstate(invalid="ignore"):
        d_s = 100 * (smcn.rise_time[0] / smc.rise_time[0] - 1)
        d_l = 100 * (ltn.rise_time[0] / lt.rise_time[0] - 1)
    both = np.abs(np.concatenate([d_s, d_l]))
    ours = (f"ours change by at most {np.nanmax(both):.1f} % (SMC {_j(d_s)} %, LTSMC "
            f"{_j(d_l)} %, — where the joint does not rise)" if np.isfinite(both).any() else
            "ours cannot be compared (no joint rises in both runs)")
    rms = sc["paper-smc-noise"].resolved["disturbance"].get("rms", math.nan)
    items.append(
        f"**Rise under the disturbance.** The paper's rise times grow by "
        f"{100 * (smc1 / smc0 - 1):.0f} % (SMC, {smc0:g} → {smc1:g} s) and "
        f"{100 * (lt1 / lt0 - 1):.0f} % (LTSMC, {lt0:g} → {lt1:g} s) under its 40 % "
        f"disturbance; {ours}. The likely reason: the disturbance "
        f"({rms:g} N m rms, {fmt(rms / K[0])} K) is small next to the model-compensated "
        "dynamics, and a rise set by the reaching phase at K (|S(0)| M / K) or by λ on the "
        "surface (ln 9 / λ) barely moves with it.")
    return items
