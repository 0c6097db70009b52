"""Gao's discrete reaching law (Gao, Wang & Homaifa 1995)::

    S     = lam e + ed,   beta = h (1 + lam h / 2)
    S~    = S - beta (u_{k-1} + ... + u_{k-d})    (prediction over the loop's delay d)
    S_{k+1} - S~ = -q h S~ - eps h sign(S~)       (the reaching law)
    u     = (q S~ + eps sign(S~)) h / beta
    tau   = M^(q) (qdd_d + lam ed h / beta + u) + N^(q, qd)

The law is designed on the sampled error itself: with the acceleration held over a period
(zero-order hold) the error moves by ``e_{k+1} = e_k + h ed_k + h^2/2 edd`` and
``ed_{k+1} = ed_k + h edd``, so ``S_{k+1} = S_k + lam h ed_k + beta edd``; the commanded
acceleration ``qdd_d + lam ed h / beta + u`` makes ``S_{k+1} = S~ - beta u`` exactly when
the controller's model is exact, and ``u`` above then gives Gao's reaching law.  For
``q > 0``, ``eps > 0`` and ``q h < 1`` the sliding variable reaches and stays in the
*quasi-sliding band*

    |S| <= Delta = eps h / (1 - q h)

(Gao et al.: outside the band S falls monotonically, inside it crosses the surface every
sample and cannot leave), and without disturbance settles on a 2-cycle ``S = +-eps h /
(2 - q h)``.  ``ltsmc laws discrete-reaching`` prints the band at the defaults.  ``q`` in
1/s, ``eps`` in rad/s^2 (the robust term is an acceleration, multiplied by ``M^``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import ParameterError
from ..models import Puma560
from . import _discrete as dz
from . import _sliding as sl
from . import interface as li
from .base import Controller

_DELAY = 0                        # option: samples predicted over


@register_jitable(**sl.JIT)
def discrete_reaching_law_n(c, g, m, d, lanes):
    """Gao's discrete reaching law (the law interface)."""
    delay = c.o[_DELAY]
    h = c.dt
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            beta = dz.zoh_gain(h, lam)
            sp = dz.predicted(c, i, l, s, 0, delay, beta)
            u = (g.q[i, l] * sp + g.eps[i, l] * np.sign(sp)) * (h / beta)
            dz.remember(c, i, l, u, 0, delay)
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed * (h / beta)
            m.RB[i, l] = u
    li.sliding_output(m, c, g.eps, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class DiscreteReaching(dz.OverTheDelay, Controller):
    """Gao's discrete-time reaching law: a quasi-sliding band set by eps, q and the period."""

    lam: tuple[float, ...] = (1.0, 6.0, 8.0)
    q: tuple[float, ...] = (20.0, 20.0, 20.0)
    eps: tuple[float, ...] = (1.0, 1.0, 1.0)
    delay: int = 0
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("q", "n"), ("eps", "n"))
    law_n = staticmethod(discrete_reaching_law_n)
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "W. Gao, Y. Wang and A. Homaifa, \"Discrete-time variable structure control "
        "systems\", IEEE Trans. Industrial Electronics 42(2), 1995, pp. 117-122 (the "
        "discrete reaching law and its quasi-sliding band)")
    units: ClassVar = {"lam": "1/s", "q": "1/s", "eps": "rad/s^2", "delay": "samples"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "q": sl.log_range(0.1, 500.0),
        "eps": sl.KA_RANGE}

    def __post_init__(self) -> None:
        self.validate_gains("discrete-reaching", positive=("lam", "q", "eps"))
        self._check_delay()

    def band(self, dt: float) -> tuple[float, ...]:
        """Gao's quasi-sliding band ``Delta = eps h / (1 - q h)`` per joint at the control
        period ``dt`` (s).

        Raises
        ------
        ParameterError
            When ``q dt >= 1``: the reaching law then overshoots and has no band.
        """
        if any(q * dt >= 1.0 for q in self.q):
            raise ParameterError("q", f"must be below 1 / dt = {1.0 / dt:g} 1/s (Gao's "
                                 "condition q h < 1)", list(self.q))
        return tuple(e * dt / (1.0 - q * dt) for e, q in zip(self.eps, self.q))

    def law_notes(self, dt: float) -> list[str]:
        return ["quasi-sliding band |S| <= eps h / (1 - q h) = "
                + ", ".join(f"{b:.4g}" for b in self.band(dt)) + f" rad/s at h = {dt:g} s"]
