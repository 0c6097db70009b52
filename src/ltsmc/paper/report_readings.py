"""The report's other readings of the paper's laws: the PID surface, eq. 41 read
literally (alpha unbounded), alpha on the boundary layer, and the run most likely behind
the paper's figures.  Every number comes from the runs."""

from __future__ import annotations

import math

import numpy as np

from ..plant.actuators import PUMA560_PEAK_TORQUE
from ..records.metrics import StepMetrics
from ..records.trajectory import Trajectory
from .claims import CLAIMS
from ..util.document import fmt_joints as _j
from ..scenarios.scenario import Scenario

__all__ = ["readings_items"]


def _peak(t: Trajectory) -> np.ndarray:
    return np.abs(t.tau[0]).max(axis=0)


def readings_items(sc: dict[str, Scenario], tr: dict[str, Trajectory],
              m: dict[str, StepMetrics]) -> list[str]:
    """The other readings of eq. 41 and of the surface, and the run most likely behind the
    paper's figures (issue: the reproduction reviewed, item 6)."""
    pid, unb = m["smc-pid-surface"], m["ltsmc-alpha-unbounded"]
    a_unb = tr["ltsmc-alpha-unbounded"].diagnostics["alpha"][0]
    out = [
        "**Other readings of the laws.** The PID surface S = λe + ė + (λ/2)² I (after "
        "eq. 27) makes the surface dynamics critically damped in e: on the surface "
        "e = e₀(1 − λt/2) e^(−λt/2), whose undershoot is e^(−2) = "
        f"{100 * math.exp(-2):.1f} % of the step, built in whatever the gains; simulated "
        f"overshoot {_j(pid.overshoot_pct[0])} %, rise {_j(pid.rise_time[0])} s "
        "(`smc-pid-surface`). Eq. 41 read literally, α = K_α e + ė + K_α²/2 I with no "
        f"bound (`ltsmc-alpha-unbounded`, K_α = 0.5): α ranges over "
        f"[{_j(a_unb.min(axis=0))}] .. [{_j(a_unb.max(axis=0))}], rise "
        f"{_j(unb.rise_time[0])} s, overshoot {_j(unb.overshoot_pct[0])} %; neither gives "
        "the paper's 0.4–0.5 s rise times."]
    if "ltsmc-alpha-unbounded-k10" in m:
        k10, tk = m["ltsmc-alpha-unbounded-k10"], tr["ltsmc-alpha-unbounded-k10"]
        dur = sc["ltsmc-alpha-unbounded-k10"].simulation.duration
        out.append(
            "**The literal law with K_α = 10** (`ltsmc-alpha-unbounded-k10`, the review's "
            "literal reading): nothing moves for about a second while the integral term grows "
            f"α to [{_j(tk.diagnostics['alpha'][0].max(axis=0))}], then the arm is thrown at "
            f"its targets: rise {_j(k10.rise_time[0])} s, overshoot "
            f"{_j(k10.overshoot_pct[0])} %, peak torque {_j(_peak(tk))} N m. The review "
            "measured rise 0.20 / 0.32 / 0.17 s and overshoot 32 / 19 / 37 % with ~1e6 N m: "
            "joints 2 and 3 agree, joint 1 does not rise in our run (in 10 s it diverges, "
            f"which is why this run lasts {dur:g} s). Rise times this short come from "
            "torques thousands of times the PUMA's drives, not from the tuning.")
    if "ltsmc-alpha-boundary-layer" in m:
        bl, blt = m["ltsmc-alpha-boundary-layer"], tr["ltsmc-alpha-boundary-layer"]
        post = blt.diagnostics["alpha"][0, blt.t >= 1.0]
        out.append(
            "**α modulating the boundary layer** (`ltsmc-alpha-boundary-layer`: the surface "
            "keeps the paper's λ and α scales φ, sat(S / (α φ))): α ∈ "
            f"[{_j(post.min(axis=0))}] .. [{_j(post.max(axis=0))}] after the step, rise "
            f"{_j(bl.rise_time[0])} s, rms_ss {_j(bl.rms_ss[0])} rad: the reaching phase is "
            "the same as SMC's (the layer only matters once |S| < φ), so this reading cannot "
            "change the rise either.")
    names = ("smc-paper-likely", "ltsmc-paper-likely", "ltsmc-paper-likely-alpha")
    if all(n in m for n in names):
        rise = next(c for c in CLAIMS if c.case == "no disturbance" and c.metric == "rise_time")
        lam_s, lam_l = math.log(9) / rise.smc, math.log(9) / rise.ltsmc
        ctrl = sc["smc-paper-likely"].controller
        held = sc["ltsmc-paper-likely-alpha"].controller.alpha_bounds[0]
        ps, pl, pa = (m[n] for n in names)
        a_l = tr["ltsmc-paper-likely"].diagnostics["alpha"][0]
        t_l = tr["ltsmc-paper-likely"].t
        window = float(np.nanmax(pl.rise_time[0]))
        during = a_l[(t_l >= 1.0) & (t_l <= 1.0 + window)]
        at_hi = 100 * np.mean(during >= sc["ltsmc-paper-likely"].controller.alpha_bounds[1],
                              axis=0)
        over = _peak(tr["smc-paper-likely"]) / np.array(PUMA560_PEAK_TORQUE)
        out.append(
            "**The run most likely behind the paper's figures.** On the surface e = e₀ "
            "e^(−λt), whose 10–90 % rise is ln 9 / λ: the paper's rise times "
            f"{rise.smc:g} s (SMC) and {rise.ltsmc:g} s (LTSMC) mean λ_eff = "
            f"{lam_s:.2f} → {lam_l:.2f} 1/s, i.e. α = {lam_l / lam_s:.3f} held during the "
            "rise, with reaching fast enough not to count. That needs acceleration-unit "
            "gains and a boundary layer (the printed torque-unit gains take seconds to "
            f"reach). `smc-paper-likely` (λ = {_j(ctrl.lam)} 1/s, K = {_j(ctrl.K)} rad/s², "
            f"sat, φ = {_j(ctrl.phi)}): rise {_j(ps.rise_time[0])} s, overshoot "
            f"{_j(ps.overshoot_pct[0])} %, peak torque "
            f"{_j(_peak(tr['smc-paper-likely']))} N m. The same gains under LTSMC with the "
            f"default α law (`ltsmc-paper-likely`): rise {_j(pl.rise_time[0])} s, because "
            f"|a| > 1 while e is large: α sits at its upper bound 1 in {_j(at_hi)} % of the "
            f"samples of the first {window:.2f} s after the step (it dips only where a "
            "changes sign as ė builds up), so LTSMC is SMC there; none of the "
            f"readings above holds α near {lam_l / lam_s:.2f} during the rise. With α held "
            f"at {held:g} (`ltsmc-paper-likely-alpha`, a hypothesis, not a law of the "
            f"paper): rise {_j(pa.rise_time[0])} s, rms_ss {_j(pa.rms_ss[0])} rad against "
            f"SMC's {_j(ps.rms_ss[0])} rad. So the paper's figures fit an SMC with "
            f"λ ≈ {lam_s:.1f} 1/s and fast reaching (its peak torques are {_j(over)} × the "
            "drive limits), "
            "and an LTSMC whose α stayed near "
            f"{lam_l / lam_s:.2f}; eq. 41 as printed produces neither.")
    return out
