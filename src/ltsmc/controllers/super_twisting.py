"""Super-twisting sliding-mode control (Levant 1993; spec §2.3)::

    S   = lam e + ed
    z  <- z + k2 sign(S) dt                      (controller state, updated with the current sample)
    v   = k1 |S|^(1/2) sign(S) + z
    tau = M^(q) (qdd_d + lam ed + v) + N^(q, qd)

With an exact model the sliding dynamics are ``dS/dt = -v + delta``; for ``|d delta/dt| <= L``
a sufficient condition is ``k2 > L`` and ``k1^2 >= 4 L (k2 + L) / (k2 - L)``.  The default,
``k1 = 1.5 sqrt(L)``, ``k2 = 1.1 L`` with ``L = 10``, does not meet it (k1^2 = 22.5 against
840): it is Levant's recommended setting (Levant 1998, for the differentiator of the same
structure), chosen in practice, whose finite-time convergence Seeber & Horn proved
directly (Automatica 84, 2017); that condition is sufficient, not necessary.
White noise makes delta non-differentiable, so the guarantee does not strictly hold in the
paper's noisy test.

**Wind-up.**  ``anti_windup = "conditional"`` (default) holds ``z`` on a sample after the
drive cut the command on the side its step pushes toward (the rule every integrating law
shares, ``ltsmc.controllers._windup``); ``"none"`` always integrates.  ``"levant"`` is
Levant's bounded-control clause (Levant 1993, the super-twisting algorithm for a
control bounded by ``|u| <= 1``): while the control is beyond its bound, ``u1' = -u``,
so the integral runs back toward the bound instead of holding.  Here the bound is the
drive's (the law sees the cut, ``c.sat``), the integral is ``z`` and the control ``v``::

    z <- z + k2 sign(S) dt              (the drive did not cut the previous command)
    z <- z - (k1 |S|^(1/2) sign(S) + z) dt   (it did)

Levant writes the clause for a control normalised to ``|u| <= 1``, where ``u1' = -u``
has a rate of 1 per unit time; the same rate, 1/s, is kept here (``z`` and ``v`` are both
accelerations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import per_joint, positive, choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller

#: the anti-windup rules of this law: the shared ones and Levant's bounded-control clause
ANTI_WINDUP = {**li.ANTI_WINDUP, "levant": 2}
LEVANT = ANTI_WINDUP["levant"]


@register_jitable(**sl.JIT)
def super_twisting_law_n(c, g, m, d, lanes):
    """Super-twisting on any arm (the law interface): ``S = lam e + ed``,
    ``z <- z + k2 sign(S) dt``, ``tau = M^ (qdd_d + lam ed + k1 sqrt|S| sign(S) + z) + N^``."""
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            sg = np.sign(s)
            p = g.k1[i, l] * np.sqrt(np.abs(s)) * sg
            if c.o[0] == LEVANT:             # Levant's clause: z' = -v while the drive cuts
                cut = 1.0 * (c.sat[i, l] != 0.0)
                z = c.st[i, l] + (1.0 - cut) * (g.k2[i, l] * sg * c.dt) \
                    - cut * c.dt * (p + c.st[i, l])
            else:
                z = c.st[i, l] + li.unwound(c.o[0], c, i, l, g.k2[i, l] * sg * c.dt)
            v = p + z
            a = c.rdd[i] + lam * ed + v
            c.sn[i, l] = z
            m.S[i, l] = s
            m.A[i, l] = a
            m.RB[i, l] = 0.0 * a
            d.S[i, l] = s
            d.z[i, l] = z
    li.model_torque(m, c, 0, lanes)
    li.lyapunov_output(m, c, d.V, lanes)


@dataclass(frozen=True)
class SuperTwisting(Controller):
    """Super-twisting SMC; ``k1`` in (rad/s)^(1/2)/s, ``k2`` in rad/s^3 (per joint)."""

    lam: tuple[float, float, float] = (1.0, 6.0, 8.0)
    k1: tuple[float, float, float] = (1.5 * math.sqrt(10.0),) * 3
    k2: tuple[float, float, float] = (11.0, 11.0, 11.0)
    anti_windup: str = "conditional"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    #: the gains vector, in order (the law functions index it with these widths)
    gains: ClassVar[tuple[tuple[str, int | str], ...]] = (("lam", "n"), ("k1", "n"), ("k2", "n"))
    law_n = staticmethod(super_twisting_law_n)
    state_size: ClassVar[int | str] = "n"
    diagnostics: ClassVar[tuple[tuple[str, int | str], ...]] = (("S", "n"), ("V", 1), ("z", "n"))

    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "A. Levant, \"Sliding order and sliding accuracy in sliding mode control\", "
        "Int. J. Control 58(6), 1993, pp. 1247-1263 (the super-twisting algorithm); gains "
        "after A. Levant, \"Robust exact differentiation via sliding mode technique\", "
        "Automatica 34(3), 1998, pp. 379-384")
    units: ClassVar = {"lam": "1/s", "k1": "(rad/s)^(1/2)/s", "k2": "rad/s^3"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "k1": sl.log_range(0.1, 100.0),
        "k2": sl.log_range(0.1, 1000.0)}

    def __post_init__(self) -> None:
        choice("anti_windup", self.anti_windup, tuple(ANTI_WINDUP))
        self._resolve_joint_defaults("super-twisting")
        for name in ("lam", "k1", "k2"):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), positive,
                                                     n=self.n))

    def options(self) -> tuple[int, ...]:
        return (ANTI_WINDUP[self.anti_windup],)
