"""Implicit (backward-Euler) sign SMC (Acary & Brogliato 2010; Huber, Acary & Brogliato
2016)::

    S   = lam e + ed
    S~  = S - h (u_{k-1} + ... + u_{k-d})        (prediction over the loop's delay d)
    u   = K sat(S~ / (K h))  = clip(S~ / h, -K, K)
    tau = M^(q) (qdd_d + lam ed + u) + N^(q, qd)

With the controller's model exact the sliding variable obeys ``dS/dt = -u`` (``u`` in
rad/s^2).  The explicit (forward-Euler) law ``u_k = K sign(S_k)`` overshoots the surface by
up to ``K h`` every sample and chatters numerically at the sampling rate.  The implicit law
takes the multiplier at the *next* sample instead: it solves the inclusion

    S_{k+1} = S~ - h u,   u in K Sgn(S_{k+1})

(``Sgn`` the set-valued sign, ``Sgn(0) = [-1, 1]``).  Its unique solution is in closed
form: ``|S~| <= K h`` gives ``S_{k+1} = 0`` with ``u = S~ / h`` (the discrete
equivalent control, inside the sign's range), otherwise ``u = K sign(S~)``, the explicit
law.  So the implicit law is a saturation with the layer ``phi = K h`` *derived* from the
sampling, not chosen, and it keeps the explicit law's finite-time reaching: ``S`` reaches
exactly 0 in ``ceil(|S_0| / (K h))`` samples and stays there (up to model and sampling
error of order ``h^2``).  ``delay`` (samples, default ``[sensor] delay`` in a scenario)
predicts the sliding variable that the command will meet (:mod:`._discrete`).  The robust
term is in acceleration units (multiplied by ``M^``), where the sliding dynamics of the
joints decouple and the inclusion is solved joint by joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..models import Puma560
from . import _discrete as dz
from . import _sliding as sl
from . import interface as li
from .base import Controller

_DELAY = 0                        # option: samples predicted over


@register_jitable(**sl.JIT)
def implicit_smc_law_n(c, g, m, d, lanes):
    """Implicit SMC (the law interface): ``u = clip(S~ / h, -K, K)``,
    ``tau = M^ (qdd_d + lam ed + u) + N^``."""
    delay = c.o[_DELAY]
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            k = g.K[i, l]
            u = np.minimum(np.maximum(dz.predicted(c, i, l, s, 0, delay, c.dt) / c.dt, -k), k)
            dz.remember(c, i, l, u, 0, delay)
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = u
    li.sliding_output(m, c, g.K, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class ImplicitSMC(dz.OverTheDelay, Controller):
    """Implicit sign SMC: the set-valued sign solved at the next sample, chattering-free."""

    lam: tuple[float, ...] = (1.0, 6.0, 8.0)
    K: tuple[float, ...] = (10.0, 10.0, 10.0)
    delay: int = 0
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("K", "n"))
    law_n = staticmethod(implicit_smc_law_n)
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "V. Acary and B. Brogliato, \"Implicit Euler numerical scheme and chattering-free "
        "implementation of sliding mode systems\", Systems & Control Letters 59(5), 2010, "
        "pp. 284-293; O. Huber, V. Acary and B. Brogliato, \"Lyapunov stability and "
        "performance analysis of the implicit discrete sliding mode control\", IEEE Trans. "
        "Automatic Control 61(10), 2016, pp. 3016-3030")
    units: ClassVar = {"lam": "1/s", "K": "rad/s^2", "delay": "samples"}
    tuning_space: ClassVar = {"lam": sl.LAM_RANGE, "K": sl.KA_RANGE}

    def __post_init__(self) -> None:
        self.validate_gains("implicit-smc", positive=("lam", "K"))
        self._check_delay()
