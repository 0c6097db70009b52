"""The paper's claimed numbers (spec §7) beside the measured ones, with verdicts.

Verdict rules (stated in the report):

* overshoot: holds when within max(0.5, 50 % of the claim) percentage points; "not
  reached" when the joint never reaches 90 % of the step (its 0 % would be vacuous);
* rise time: holds when within 25 % of the claim; "not reached" likewise;
* steady-state and RMS errors: holds when within one order of magnitude (0.1x to 10x).
  The paper calls the rise a "transient error", so its RMS claims are scored on the
  settled window (``rms_ss``, last 1 s); ``rms_full`` (whole post-step window, the step
  included) is shown beside them, not scored;
* torque: "steady" holds for LTSMC only if its torque varies less than SMC's (total
  variation per second), compared like for like: SMC and LTSMC with the same switching
  function (sign with sign, sat with sat), since the paper's headline pairing mixes the
  switching function with the tuning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..records.metrics import StepMetrics

__all__ = ["Claim", "CLAIMS", "ClaimRow", "evaluate_claims"]


@dataclass(frozen=True)
class Claim:
    case: str          # "no disturbance" | "40% disturbance"
    metric: str        # StepMetrics field
    label: str
    smc: float
    ltsmc: float
    note: str = ""


CLAIMS: tuple[Claim, ...] = (
    Claim("no disturbance", "overshoot_pct", "overshoot [%]", 1.0, 0.0),
    Claim("no disturbance", "rise_time", "rise time [s]", 0.4, 0.48, "abstract: 0.4 s"),
    Claim("no disturbance", "steady_state_error", "steady-state error [rad]", 1e-8, 1.8e-10),
    Claim("no disturbance", "rms_ss", "RMS error, settled [rad]", 1.2e-6, 1.16e-12,
          "also printed as 1.1e-12"),
    Claim("40% disturbance", "overshoot_pct", "overshoot [%]", 8.0, 0.0),
    Claim("40% disturbance", "rise_time", "rise time [s]", 0.5, 0.8),
    Claim("40% disturbance", "steady_state_error", "steady-state error [rad]", 10e-4, 1.3e-12),
    Claim("40% disturbance", "rms_ss", "RMS error, settled [rad]", 11e-4, 1.8e-12),
)


@dataclass(frozen=True)
class ClaimRow:
    case: str
    quantity: str
    controller: str
    joint: int
    claimed: float
    measured: float
    ratio: float
    verdict: str
    context: float = math.nan   # rms_full beside a settled-RMS claim (not scored)

    def as_dict(self) -> dict:
        return {"case": self.case, "quantity": self.quantity, "controller": self.controller,
                "joint": self.joint, "claimed": self.claimed, "measured": self.measured,
                "ratio": self.ratio, "verdict": self.verdict, "rms_full": self.context}


def _verdict(metric: str, claimed: float, measured: float, reached: bool = True) -> str:
    if metric in ("rise_time", "overshoot_pct") and not reached:
        return "not reached"
    if not math.isfinite(measured):
        return "not reached" if metric == "rise_time" else "not measurable"
    if metric == "overshoot_pct":
        return "holds" if abs(measured - claimed) <= max(0.5, 0.5 * claimed) else "does not hold"
    if metric == "rise_time":
        return "holds" if abs(measured - claimed) <= 0.25 * claimed else "does not hold"
    if claimed == 0:
        return "holds" if measured == 0 else "does not hold"
    r = measured / claimed
    if 0.1 <= r <= 10:
        return "holds"
    return "does not hold (%s)" % ("larger" if r > 10 else "smaller")


SWITCHING_PAIRS = {"sign": ("SMC sign", "LTSMC sign"), "sat": ("SMC sat", "LTSMC sat")}


def evaluate_claims(metrics: dict[tuple[str, str], StepMetrics]) -> list[ClaimRow]:
    """Rows per claim, controller and joint.

    ``metrics[(case, key)]`` for ``key`` in "SMC", "LTSMC" (the paper's pairing: SMC with a
    boundary layer, LTSMC with sign switching) and, for the like-for-like chattering rows,
    "SMC sign", "LTSMC sign", "SMC sat", "LTSMC sat" where present."""
    rows = []
    for c in CLAIMS:
        for ctrl, claimed in (("SMC", c.smc), ("LTSMC", c.ltsmc)):
            mm = metrics[(c.case, ctrl)]
            m = getattr(mm, c.metric)[0]
            for j in range(3):
                v = float(m[j])
                reached = math.isfinite(float(mm.rise_time[0, j]))
                ratio = v / claimed if claimed and math.isfinite(v) else math.nan
                ctx = float(mm.rms_full[0, j]) if c.metric == "rms_ss" else math.nan
                rows.append(ClaimRow(c.case, c.label, ctrl, j + 1, claimed, v, ratio,
                                     _verdict(c.metric, claimed, v, reached), ctx))
    for case in ("no disturbance", "40% disturbance"):
        for sw, (ks, kl) in SWITCHING_PAIRS.items():
            if (case, ks) not in metrics or (case, kl) not in metrics:
                continue
            smc = metrics[(case, ks)].tv_per_s[0]
            lt = metrics[(case, kl)].tv_per_s[0]
            for j in range(3):
                rows.append(ClaimRow(case, f"torque TV [N m/s], both {sw} (LTSMC claimed "
                                     "steady)", "LTSMC", j + 1, float(smc[j]), float(lt[j]),
                                     float(lt[j] / smc[j]) if smc[j] else math.nan,
                                     "holds" if lt[j] < smc[j] else "does not hold"))
    return rows
