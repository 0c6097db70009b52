"""Utkin's discrete-time sliding mode: the discrete equivalent control, bounded (Utkin &
Drakunov 1989; Utkin 1994)::

    S    = lam e + ed,   beta = h (1 + lam h / 2)
    S~   = S - beta (u_{k-1} + ... + u_{k-d})    (prediction over the loop's delay d)
    u_eq = S~ / beta                             (makes S_{k+1} = 0)
    u    = u_eq                  if |u_eq| <= K
           K u_eq / |u_eq|       otherwise        (|.| the Euclidean norm over the joints)
    tau  = M^(q) (qdd_d + lam ed h / beta + u) + N^(q, qd)

On the sampled error (zero-order hold, as :mod:`.discrete_reaching` derives) the commanded
acceleration makes ``S_{k+1} = S~ - beta u`` with an exact model, so the discrete
equivalent control ``u_eq`` puts every joint on its surface at the next sample.  A
bounded control cannot always do that: Utkin scales the whole vector down to the bound,
keeping its direction, so that ``|S|`` falls by ``beta K`` per sample until ``|u_eq| <=
K`` and then reaches 0 at once — a sliding mode in finitely many samples with no
chattering.  ``K`` (rad/s^2, one bound for the robust acceleration vector) plays the
part of the switching gain.  Scaled per joint instead, the law is the implicit SMC of
:mod:`.implicit_smc` with ``h`` replaced by ``beta``; with an exact model the two agree
to first order in h.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import positive
from ..models import Puma560
from . import _discrete as dz
from . import _sliding as sl
from . import interface as li
from .base import Controller

_DELAY = 0                        # option: samples predicted over


@register_jitable(**sl.JIT)
def discrete_smc_law_n(c, g, m, d, lanes):
    """Utkin's bounded discrete equivalent control (the law interface); ``m.T[0]`` holds
    the norm of ``u_eq`` until the torque call overwrites it."""
    delay = c.o[_DELAY]
    h = c.dt
    for l in lanes:
        m.T[0, l] = 0.0 * g.K[0, l]
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            beta = dz.zoh_gain(h, lam)
            u_eq = dz.predicted(c, i, l, s, 0, delay, beta) / beta
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed * (h / beta)
            m.RB[i, l] = u_eq
            m.T[0, l] = m.T[0, l] + u_eq * u_eq
    for l in lanes:
        k = g.K[0, l]
        m.T[0, l] = k / np.maximum(np.sqrt(m.T[0, l]), k)     # 1 inside the bound
    for i in range(c.n):
        for l in lanes:
            u = m.RB[i, l] * m.T[0, l]
            m.RB[i, l] = u
            dz.remember(c, i, l, u, 0, delay)
            d.S[i, l] = m.S[i, l]
    li.model_torque(m, c, 1, lanes)
    li.lyapunov_output(m, c, d.V, lanes)


@dataclass(frozen=True)
class DiscreteSMC(dz.OverTheDelay, Controller):
    """Utkin's discrete-time SMC: the bounded discrete equivalent control, no chattering."""

    lam: tuple[float, ...] = (1.0, 6.0, 8.0)
    K: float = 20.0
    delay: int = 0
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("K", 1))
    law_n = staticmethod(discrete_smc_law_n)
    diagnostics: ClassVar = (("S", "n"), ("V", 1))
    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "V. I. Utkin and S. V. Drakunov, \"On discrete-time sliding modes\", IFAC "
        "Proceedings 22(3), 1989, pp. 273-278; V. I. Utkin, \"Sliding mode control in "
        "discrete-time and difference systems\", in Variable Structure and Lyapunov "
        "Control, LNCIS 193, Springer, 1994, pp. 87-107")
    units: ClassVar = {"lam": "1/s", "K": "rad/s^2", "delay": "samples"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "K": sl.log_range(0.1, 500.0, per_joint=False)}

    def __post_init__(self) -> None:
        self.validate_gains("discrete-smc", positive=("lam",), scalars={"K": positive})
        self._check_delay()
