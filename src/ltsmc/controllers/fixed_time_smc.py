"""Fixed-time sliding-mode control: a linear surface reached by Polyakov's fixed-time law::

    S   = lam e + ed
    tau = M^(q) (qdd_d + lam ed + k1 |S|^a sign(S) + k2 |S|^b sign(S) + K_a sat(S / phi))
          + N^(q, qd)                                          0 < a < 1 < b

With an exact model and no disturbance ``dS/dt = -k1 |S|^a sign S - k2 |S|^b sign S`` (and
``- K_a sat``, which only speeds it): by Polyakov's Lemma 1 (``V = |S|``, ``k = 1``) ``S``
reaches zero before ``T_max = 1 / (k1 (1 - a)) + 1 / (k2 (b - 1))`` *whatever its initial
value* — the fixed-time property; a constant-rate or exponential reaching law needs a time
that grows with ``|S(0)|``.  ``K_a sat(S/phi)`` is the robust term against a bounded
disturbance (the power terms vanish at ``S = 0``); ``K_a = 0`` is Polyakov's law alone.
On the surface the error decays exponentially (rate ``lam``): the fixed time is the
reaching phase's.
"""

from __future__ import annotations

import math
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
def fixed_time_smc_law_n(c, g, m, d, lanes):
    """Fixed-time SMC (the law interface): ``S = lam e + ed``, ``tau = M^ (qdd_d + lam ed +
    (k1 |S|^a + k2 |S|^b) sign(S) + K_a sat(S/phi)) + N^``."""
    a = g.a[0]
    b = g.b[0]
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            x = np.abs(s)
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = ((g.k1[i, l] * li.power(x, a[l])
                           + g.k2[i, l] * li.power(x, b[l])) * np.sign(s)
                          + g.K_a[i, l] * li.switch(li.SAT, s, g.phi[i, l], False))
    li.sliding_output(m, c, g.K_a, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class FixedTimeSMC(Controller):
    """Fixed-time SMC: the reaching time is bounded independently of the initial error."""

    lam: tuple[float, ...] = (5.0, 5.0, 5.0)
    k1: tuple[float, ...] = (5.0, 5.0, 5.0)
    k2: tuple[float, ...] = (2.0, 2.0, 2.0)
    a: float = 0.5
    b: float = 1.5
    K_a: tuple[float, ...] = (20.0, 20.0, 20.0)
    phi: tuple[float, ...] = (0.05, 0.05, 0.05)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("k1", "n"), ("k2", "n"), ("a", 1), ("b", 1),
                       ("K_a", "n"), ("phi", "n"))
    law_n = staticmethod(fixed_time_smc_law_n)
    layer_always: ClassVar = True
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    citation: ClassVar[str] = (
        "A. Polyakov, \"Nonlinear feedback design for fixed-time stabilization of linear "
        "control systems\", IEEE Trans. Automatic Control 57(8), 2012, pp. 2106-2110 "
        "(Lemma 1: V' <= -(alpha V^p + beta V^q)^k, pk < 1 < qk, settles before "
        "1/(alpha^k (1 - pk)) + 1/(beta^k (qk - 1)))")
    units: ClassVar = {"lam": "1/s", "k1": "(rad/s)^(1-a)/s", "k2": "(rad/s)^(1-b)/s",
                       "a": "1", "b": "1", "K_a": "rad/s^2", "phi": "rad/s"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "k1": sl.log_range(0.1, 100.0),
        "k2": sl.log_range(0.01, 10.0),
        "K_a": sl.KA_RANGE,
        "phi": sl.PHI_RANGE}


    def settling_bound(self) -> tuple[float, ...]:
        """Polyakov's bound on the reaching time per joint, s (``K_a`` left out)."""
        return tuple(1.0 / (k1 * (1.0 - self.a)) + 1.0 / (k2 * (self.b - 1.0))
                     for k1, k2 in zip(self.k1, self.k2))

    def __post_init__(self) -> None:
        self.validate_gains("fixed-time-smc", positive=("lam", "k1", "k2", "phi"),
                            nonneg=("K_a",),
                            scalars={"a": between(0.0, 1.0), "b": between(1.0, math.inf)})
