"""Implicit super-twisting SMC (Brogliato, Polyakov & Efimov 2020)::

    S   = lam e + ed
    S~  = S - h (v_{k-1} + ... + v_{k-d})        (prediction over the loop's delay d)
    w   = S~ - h z_k
    zeta = clip(w / (k2 h^2), -1, 1)
    r   = ((sqrt(k1^2 h^2 + 4 max(|w| - k2 h^2, 0)) - k1 h) / 2)^2
    z_{k+1} = z_k + k2 h zeta
    v   = k1 sqrt(r) zeta + z_{k+1}
    tau = M^(q) (qdd_d + lam ed + v) + N^(q, qd)

Super-twisting (:mod:`.super_twisting`) drives ``dS/dt = -v``, ``v = k1 |S|^(1/2) sign S + z``,
``dz/dt = k2 sign S``.  Its explicit discretisation evaluates both signs at ``S_k``; the
implicit one takes them at the next sample, where the sliding variable will be,

    S_{k+1} = S~ - h v,   v = k1 |S_{k+1}|^(1/2) Sgn(S_{k+1}) + z_{k+1},
    z_{k+1} = z_k + h k2 Sgn(S_{k+1}),

and solves this inclusion in closed form: with ``w = S~ - h z_k``, ``|w| <= k2 h^2`` gives
``S_{k+1} = 0`` (and the multiplier ``zeta = w / (k2 h^2)`` in the sign's range); otherwise
``S_{k+1} = sign(w) r`` with ``r + k1 h sqrt(r) + k2 h^2 = |w|``, a quadratic in
``sqrt(r)``.  The two cases are one expression (the lines above), continuous in ``w``.
With an exact model ``S`` reaches 0 in finitely many samples and stays (the explicit form
chatters with an amplitude of order ``k2 h^2`` and ``k1^2 h``); ``z`` converges to the
matched disturbance's acceleration as in the continuous law.  ``k1`` in
(rad/s)^(1/2)/s, ``k2`` in rad/s^3; the defaults are :class:`.SuperTwisting`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import choice
from ..models import Puma560
from . import _discrete as dz
from . import _sliding as sl
from . import interface as li
from .base import Controller

_DELAY, _AW = 0, 1                # options: samples predicted over, anti-windup


@register_jitable(**sl.JIT)
def implicit_super_twisting_law_n(c, g, m, d, lanes):
    """Implicit super-twisting (the law interface): the inclusion at the next sample
    solved in closed form; state rows 0..n-1 hold ``z``, the pending ``v`` after them."""
    delay = c.o[_DELAY]
    h = c.dt
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            k1 = g.k1[i, l]
            k2h2 = g.k2[i, l] * h * h
            z0 = c.st[i, l]
            w = dz.predicted(c, i, l, s, c.n, delay, h) - h * z0
            zeta = np.minimum(np.maximum(w / k2h2, -1.0), 1.0)
            k1h = k1 * h
            root = 0.5 * (np.sqrt(k1h * k1h + 4.0 * np.maximum(np.abs(w) - k2h2, 0.0)) - k1h)
            z = z0 + li.unwound(c.o[_AW], c, i, l, g.k2[i, l] * h * zeta)
            v = k1 * root * zeta + z
            c.sn[i, l] = z
            dz.remember(c, i, l, v, c.n, delay)
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed + v
            m.RB[i, l] = 0.0 * v
            d.S[i, l] = s
            d.z[i, l] = z
    li.model_torque(m, c, 0, lanes)
    li.lyapunov_output(m, c, d.V, lanes)


@dataclass(frozen=True)
class ImplicitSuperTwisting(dz.OverTheDelay, Controller):
    """Implicit super-twisting SMC: both signs solved at the next sample, in closed form."""

    lam: tuple[float, ...] = (1.0, 6.0, 8.0)
    k1: tuple[float, ...] = (1.5 * math.sqrt(10.0),) * 3
    k2: tuple[float, ...] = (11.0, 11.0, 11.0)
    delay: int = 0
    anti_windup: str = "conditional"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("k1", "n"), ("k2", "n"))
    own_rows: ClassVar[int] = 1                     # z, before the pending v
    law_n = staticmethod(implicit_super_twisting_law_n)
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("z", "n"))
    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "B. Brogliato, A. Polyakov and D. Efimov, \"The implicit discretization of the "
        "super-twisting sliding-mode control algorithm\", IEEE Trans. Automatic Control "
        "65(8), 2020; the continuous law: A. Levant, Int. J. Control 58(6), 1993")
    units: ClassVar = {"lam": "1/s", "k1": "(rad/s)^(1/2)/s", "k2": "rad/s^3",
                       "delay": "samples"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "k1": sl.log_range(0.1, 100.0),
        "k2": sl.log_range(0.1, 1000.0)}

    def __post_init__(self) -> None:
        choice("anti_windup", self.anti_windup, tuple(li.ANTI_WINDUP))
        self.validate_gains("implicit-super-twisting", positive=("lam", "k1", "k2"))
        self._check_delay()

    def options(self) -> tuple[int, ...]:
        return (self.delay, li.ANTI_WINDUP[self.anti_windup])
