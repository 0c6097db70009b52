"""SMC with Gao & Hung's power-rate reaching law ``S' = -k |S|^alpha sign(S)``::

    S   = lam e + ed
    tau = M^(q) (qdd_d + lam ed + k |S|^alpha sign(S)) + N^(q, qd)          0 < alpha < 1

With an exact model and no disturbance ``S`` reaches zero in the finite time
``t_r = |S0|^(1 - alpha) / (k (1 - alpha))``: the reaching time grows as the
``(1 - alpha)``-th power of the initial distance, and the reaching rate falls smoothly to
zero at the surface, so the law does not switch (Gao & Hung: the power rate trades the
reaching speed far away for no chattering near ``S = 0``).  Against a disturbance
``|delta| <= D`` it holds ``S`` only within ``|S| <= (D / k)^(1/alpha)`` (no switching
term: the price of its continuity).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import between
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def power_rate_law_n(c, g, m, d, lanes):
    """Power-rate reaching (the law interface): ``S = lam e + ed``,
    ``tau = M^ (qdd_d + lam ed + k |S|^alpha sign(S)) + N^``."""
    alpha = g.alpha[0]
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = g.k[i, l] * li.power(np.abs(s), alpha[l]) * np.sign(s)
            d.S[i, l] = s
    li.model_torque(m, c, 1, lanes)
    li.lyapunov_output(m, c, d.V, lanes)


@dataclass(frozen=True)
class PowerRateReaching(Controller):
    """SMC reaching its surface by the power-rate law ``S' = -k |S|^alpha sign S``."""

    lam: tuple[float, ...] = (5.0, 5.0, 5.0)
    k: tuple[float, ...] = (20.0, 20.0, 20.0)
    alpha: float = 0.5
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("k", "n"), ("alpha", 1))
    law_n = staticmethod(power_rate_law_n)
    diagnostics: ClassVar = (("S", "n"), ("V", 1))
    citation: ClassVar[str] = (
        "W. Gao and J. C. Hung, \"Variable structure control of nonlinear systems: a new "
        "approach\", IEEE Trans. Industrial Electronics 40(1), 1993, pp. 45-55 (the "
        "power-rate reaching law s' = -k |s|^alpha sgn(s), 0 < alpha < 1)")
    units: ClassVar = {"lam": "1/s", "k": "(rad/s)^(1-alpha)/s", "alpha": "1"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "k": sl.log_range(0.1, 1000.0),
        "alpha": {"low": 0.1, "high": 0.95}}

    def __post_init__(self) -> None:
        self.validate_gains("power-rate-reaching", positive=("lam", "k"),
                            scalars={"alpha": between(0.0, 1.0)})
