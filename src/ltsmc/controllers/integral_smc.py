"""Integral sliding-mode control (Utkin & Shi 1996): a nominal computed-torque PD loop and a
sliding variable that starts at zero, so there is no reaching phase::

    z(0) = -ed(0)                                  (controller state, set at the first sample)
    S    = ed + z,       z <- z + (Kp e + Kd ed) dt   (after its use at this sample)
    tau  = M^(q) (qdd_d + Kd ed + Kp e + K_a sat(S / phi)) + N^(q, qd)

With an exact model the error obeys ``e'' = -Kd e' - Kp e - K_a sat(S / phi) + delta`` and
``dS/dt = -K_a sat(S / phi) + delta`` (``delta = -M^-1 d``, the disturbance in acceleration
units, with the sign it takes in ``e = q_d - q`` when ``d`` adds to the torque:
``M qdd + N = tau + d``): the sliding mode holds from t = 0, the motion on it is the nominal PD's, and
without a disturbance ``S`` stays 0 and the law *is* computed torque with ``Kp, Kd``.
Utkin & Shi's ``s = sigma_0(x) + z``, ``z' = -d sigma_0/dx (f + B u_0)``, ``z(0) = -sigma_0(x(0))``
(their sec. 2, "integral sliding mode"), with ``sigma_0 = ed`` and ``u_0`` the PD above.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from numba.extending import register_jitable

from ..util.validation import choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def integral_smc_law_n(c, g, m, d, lanes):
    """Integral SMC (the law interface): ``S = ed + z``, ``z(0) = -ed(0)``,
    ``z <- z + (Kp e + Kd ed) dt``, ``tau = M^ (qdd_d + Kd ed + Kp e + K_a sat(S/phi)) + N^``."""
    n = c.n
    for i in range(n):
        for l in lanes:
            first = 1.0 - c.st[n, l]                 # 1 at the first sample, then 0
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            z = (1.0 - first) * c.st[i, l] - first * ed
            s = ed + z
            c.sn[i, l] = z + li.unwound(c.o[0], c, i, l,
                                        (g.Kp[i, l] * e + g.Kd[i, l] * ed) * c.dt)
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + g.Kd[i, l] * ed + g.Kp[i, l] * e
            m.RB[i, l] = g.K_a[i, l] * li.switch(li.SAT, s, g.phi[i, l], False)
    for l in lanes:
        c.sn[n, l] = 1.0 + 0.0 * c.st[n, l]
    li.sliding_output(m, c, g.K_a, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class IntegralSMC(Controller):
    """Integral SMC: a PD computed-torque loop with an integral sliding mode from t = 0."""

    Kp: tuple[float, ...] = (100.0, 100.0, 100.0)
    Kd: tuple[float, ...] = (20.0, 20.0, 20.0)
    K_a: tuple[float, ...] = (20.0, 20.0, 20.0)
    phi: tuple[float, ...] = (0.05, 0.05, 0.05)
    anti_windup: str = "conditional"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("Kp", "n"), ("Kd", "n"), ("K_a", "n"), ("phi", "n"))
    law_n = staticmethod(integral_smc_law_n)
    layer_always: ClassVar = True
    state_size: ClassVar = "n+1"
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    citation: ClassVar[str] = (
        "V. Utkin and J. Shi, \"Integral sliding mode in systems operating under "
        "uncertainty conditions\", Proc. 35th IEEE CDC, 1996, pp. 4591-4596 (sec. 2: "
        "s = sigma_0 + z, z(0) = -sigma_0(x(0)))")
    units: ClassVar = {"Kp": "1/s^2", "Kd": "1/s", "K_a": "rad/s^2", "phi": "rad/s"}
    tuning_space: ClassVar = {
        "Kp": sl.log_range(1.0, 2500.0),
        "Kd": sl.log_range(1.0, 100.0),
        "K_a": sl.KA_RANGE,
        "phi": sl.PHI_RANGE}


    def __post_init__(self) -> None:
        choice("anti_windup", self.anti_windup, tuple(li.ANTI_WINDUP))
        self.validate_gains("integral-smc", positive=("Kp", "Kd", "K_a", "phi"))

    def options(self) -> tuple[int, ...]:
        return (li.ANTI_WINDUP[self.anti_windup],)
