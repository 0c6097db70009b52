"""SMC with Gao & Hung's exponential reaching law ``S' = -eps sign(S) - k S``::

    S   = lam e + ed
    tau = M^(q) (qdd_d + lam ed + eps sat(S / phi) + k S) + N^(q, qd)

With an exact model and no disturbance ``dS/dt = -eps sat(S/phi) - k S``: outside the
layer ``S(t) = (S0 + eps/k) exp(-k t) - eps/k`` (for ``S > 0``), which reaches ``phi`` at
``t_r = ln((k S0 + eps) / (k phi + eps)) / k`` — the proportional term speeds the far
approach, the constant rate ``eps`` (which alone takes ``(S0 - phi) / eps``) the near one.
It is :class:`ltsmc.controllers.SMC` with ``gain_units = "acceleration"``, ``K = eps`` and
``K_D = k`` (a test holds the two equal), written in Gao & Hung's terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from numba.extending import register_jitable

from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def exponential_reaching_law_n(c, g, m, d, lanes):
    """Exponential reaching (the law interface): ``S = lam e + ed``,
    ``tau = M^ (qdd_d + lam ed + eps sat(S/phi) + k S) + N^``."""
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = (g.eps[i, l] * li.switch(li.SAT, s, g.phi[i, l], False)
                          + g.k[i, l] * s)
    li.sliding_output(m, c, g.eps, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class ExponentialReaching(Controller):
    """SMC reaching its surface by the exponential law ``S' = -eps sign S - k S``."""

    lam: tuple[float, ...] = (5.0, 5.0, 5.0)
    eps: tuple[float, ...] = (20.0, 20.0, 20.0)
    k: tuple[float, ...] = (5.0, 5.0, 5.0)
    phi: tuple[float, ...] = (0.05, 0.05, 0.05)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("eps", "n"), ("k", "n"), ("phi", "n"))
    law_n = staticmethod(exponential_reaching_law_n)
    layer_always: ClassVar = True
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    citation: ClassVar[str] = (
        "W. Gao and J. C. Hung, \"Variable structure control of nonlinear systems: a new "
        "approach\", IEEE Trans. Industrial Electronics 40(1), 1993, pp. 45-55 (the "
        "exponential reaching law s' = -eps sgn(s) - k s)")
    units: ClassVar = {"lam": "1/s", "eps": "rad/s^2", "k": "1/s", "phi": "rad/s"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "eps": sl.log_range(0.1, 500.0),
        "k": sl.log_range(0.1, 100.0),
        "phi": sl.PHI_RANGE}


    def __post_init__(self) -> None:
        self.validate_gains("exponential-reaching", positive=("lam", "eps", "k", "phi"))
