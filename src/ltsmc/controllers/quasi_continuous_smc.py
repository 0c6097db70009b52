"""Levant's quasi-continuous second-order sliding-mode controller, on the position error::

    nu  = alpha (ed + beta |e|^(1/2) sign(e)) / (|ed| + beta |e|^(1/2))     (0 at e = ed = 0)
    tau = M^(q) (qdd_d + nu) + N^(q, qd)

The sliding variable is the error itself (relative degree 2: ``e'' = -nu + delta`` with an
exact model), so there is no separate surface gain.  ``nu`` is continuous everywhere except
at the origin ``e = ed = 0`` — unlike twisting or sign-SMC it does not switch across a
surface — and bounded, ``|nu| <= alpha``.  It is homogeneous of degree 0 with weights
(2, 1): ``nu(k^2 e, k ed) = nu(e, ed)``, so the closed loop converges in finite time and
scaling the initial error by ``k^2`` scales the convergence time by ``k`` (Levant 2005,
the homogeneity argument).  ``alpha`` must dominate the disturbance in acceleration units
and ``beta^2 / 2`` (the acceleration needed to follow ``ed = -beta |e|^(1/2) sign(e)``).

The discontinuity at the origin is where a sampled loop sits in steady state, so there the
law chatters like sign-SMC.  ``epsilon`` (rad/s, default 0: the law above, to the bit) is
the regularised form ``nu = alpha (ed + beta |e|^(1/2) sign e) / (|ed| + beta |e|^(1/2) +
epsilon)``: continuous at the origin too, a high-gain continuous law inside a neighbourhood
of size about ``epsilon``, so it no longer chatters at rest, at the price of exact
finite-time convergence (the error settles in a neighbourhood that shrinks with
``epsilon``).  This option is our addition, not Levant's formula.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def quasi_continuous_law_n(c, g, m, d, lanes):
    """Quasi-continuous 2-sliding (the law interface): ``nu = alpha (ed + beta |e|^(1/2)
    sign e) / (|ed| + beta |e|^(1/2) + epsilon)``, ``tau = M^ (qdd_d + nu) + N^``."""
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            root = g.beta[i, l] * np.sqrt(np.abs(e))
            num = ed + root * np.sign(e)
            den = np.abs(ed) + root + g.epsilon[i, l]       # + 0.0: the same bits
            nu = g.alpha[i, l] * num / np.maximum(den, 1e-300)   # |num| <= den: 0 at 0
            m.S[i, l] = e
            m.A[i, l] = c.rdd[i] + nu
            m.RB[i, l] = 0.0 * nu
            d.S[i, l] = e
            d.nu[i, l] = nu
    li.model_torque(m, c, 1, lanes)
    li.lyapunov_output(m, c, d.V, lanes)


@dataclass(frozen=True)
class QuasiContinuous(Controller):
    """Quasi-continuous 2-sliding control of the position error (continuous off the origin)."""

    alpha: tuple[float, ...] = (50.0, 50.0, 50.0)
    beta: tuple[float, ...] = (2.0, 2.0, 2.0)
    epsilon: tuple[float, ...] = (0.0, 0.0, 0.0)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("alpha", "n"), ("beta", "n"), ("epsilon", "n"))
    law_n = staticmethod(quasi_continuous_law_n)
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("nu", "n"))
    citation: ClassVar[str] = (
        "A. Levant, \"Quasi-continuous high-order sliding-mode controllers\", IEEE Trans. "
        "Automatic Control 50(11), 2005, pp. 1812-1816 (the r = 2 controller "
        "u = -alpha (s' + |s|^(1/2) sign s) / (|s'| + |s|^(1/2)))")
    units: ClassVar = {"alpha": "rad/s^2", "beta": "rad^(1/2)/s", "epsilon": "rad/s"}
    tuning_space: ClassVar = {
        "alpha": sl.log_range(1.0, 2000.0),
        "beta": sl.log_range(0.1, 50.0)}

    def __post_init__(self) -> None:
        self.validate_gains("quasi-continuous", positive=("alpha", "beta"),
                            nonneg=("epsilon",))
