"""The twisting algorithm (Levant 1993), a second-order sliding mode on the linear surface,
with the control's derivative switched so that the torque is continuous::

    S    = lam e + ed
    dS   = (S - S_prev) / dt                     (0 at the first sample)
    w   <- w + r1 (sign(S) + rho sign(dS)) dt   (controller state, with the current sample)
    tau  = M^(q) (qdd_d + lam ed + w) + N^(q, qd)          r1 > 0, 0 < rho < 1

Levant writes the two gains ``r1 > r2 > 0``; here ``r2 = rho r1``, so that every point of
a tuning box is a valid law.

With an exact model ``dS/dt = -w + delta`` and ``d2S/dt2 = -r1 sign S - r2 sign S' +
delta'``: ``(S, S')`` twists around the origin and reaches it in finite time when
``r1 - r2 > L`` and ``r2 > L`` for ``|delta'| <= L`` (Levant's conditions with unit control
gain).  Without a disturbance each half-turn shrinks the peak of ``|S|`` by the factor
``(r1 - r2) / (r1 + r2) = (1 - rho) / (1 + rho)`` (the double integrator decelerates at ``r1 - r2`` towards
``S = 0`` and at ``r1 + r2`` beyond it).  ``S'`` is the backward difference of the sampled
``S`` (Levant's algorithm needs only its sign).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import between, choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def twisting_law_n(c, g, m, d, lanes):
    """Twisting (the law interface): ``w <- w + r1 (sign S + rho sign dS/dt) dt``,
    ``tau = M^ (qdd_d + lam ed + w) + N^`` with ``S = lam e + ed``."""
    n = c.n
    for i in range(n):
        for l in lanes:
            first = 1.0 - c.st[2 * n, l]
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            ds = (1.0 - first) * (s - c.st[n + i, l]) / c.dt
            w = c.st[i, l] + li.unwound(
                c.o[0], c, i, l, g.r1[i, l] * (np.sign(s) + g.rho[i, l] * np.sign(ds)) * c.dt)
            c.sn[i, l] = w
            c.sn[n + i, l] = s
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = w
            d.S[i, l] = s
            d.w[i, l] = w
    for l in lanes:
        c.sn[2 * n, l] = 1.0 + 0.0 * c.st[2 * n, l]
    li.model_torque(m, c, 1, lanes)
    li.lyapunov_output(m, c, d.V, lanes)


@dataclass(frozen=True)
class Twisting(Controller):
    """Twisting second-order SMC; the switched quantity is the torque's derivative."""

    lam: tuple[float, ...] = (5.0, 5.0, 5.0)
    r1: tuple[float, ...] = (200.0, 200.0, 200.0)
    rho: tuple[float, ...] = (0.5, 0.5, 0.5)
    anti_windup: str = "conditional"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("r1", "n"), ("rho", "n"))
    law_n = staticmethod(twisting_law_n)
    state_size: ClassVar = "2n+1"
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("w", "n"))
    citation: ClassVar[str] = (
        "A. Levant, \"Sliding order and sliding accuracy in sliding mode control\", "
        "Int. J. Control 58(6), 1993, pp. 1247-1263 (the twisting algorithm, "
        "u' = -r1 sign(s) - r2 sign(s'), r1 > r2 > 0)")
    units: ClassVar = {"lam": "1/s", "r1": "rad/s^3", "rho": "1"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "r1": sl.log_range(1.0, 5000.0),
        "rho": {"low": 0.05, "high": 0.95, "per_joint": True}}

    def __post_init__(self) -> None:
        choice("anti_windup", self.anti_windup, tuple(li.ANTI_WINDUP))
        self.validate_gains("twisting", positive=("lam", "r1"),
                            joints={"rho": between(0.0, 1.0)})

    def options(self) -> tuple[int, ...]:
        return (li.ANTI_WINDUP[self.anti_windup],)
