"""Terminal sliding-mode control (Man, Paplinski & Wu 1994; after Zak's terminal attractors)::

    S   = ed + beta |e|^gamma sign(e)                       0 < gamma < 1
    tau = M^(q) (qdd_d + beta gamma max(|e|, eps)^(gamma - 1) ed + K_a sat(S / phi)) + N^(q, qd)

On ``S = 0`` the error obeys ``ed = -beta |e|^gamma sign(e)`` and reaches zero in the
finite time ``t_s = |e(t_r)|^(1 - gamma) / (beta (1 - gamma))`` (a linear surface only
decays exponentially).  The equivalent control has ``|e|^(gamma - 1) ed``, which is
unbounded as ``e -> 0`` with ``ed != 0``: the singularity of terminal SMC that the
nonsingular form (Feng, Yu & Man 2002) removes.  Man et al. leave it to the designer;
we bound it by evaluating ``|e|`` no lower than ``eps`` (rad) in that term only, so the
surface itself is exact and the law stays finite everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import between, positive
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def terminal_terms(e, ed, beta, gamma, eps):
    """``(beta |e|^gamma sign(e), beta gamma max(|e|, eps)^(gamma - 1) ed)``: the terminal
    part of the surface and its time derivative (the singular factor bounded by ``eps``)."""
    a = np.abs(e)
    return (beta * li.power(a, gamma) * np.sign(e),
            beta * gamma * li.power(np.maximum(a, eps), gamma - 1.0) * ed)


@register_jitable(**sl.JIT)
def terminal_smc_law_n(c, g, m, d, lanes):
    """Terminal SMC (the law interface): ``S = ed + beta |e|^gamma sign(e)``, ``tau = M^
    (qdd_d + beta gamma max(|e|, eps)^(gamma-1) ed + K_a sat(S/phi)) + N^``."""
    gamma = g.gamma[0]
    eps = g.eps[0]
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            t_s, t_a = terminal_terms(e, ed, g.beta[i, l], gamma[l], eps[l])
            s = ed + t_s
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + t_a
            m.RB[i, l] = g.K_a[i, l] * li.switch(li.SAT, s, g.phi[i, l], False)
    li.sliding_output(m, c, g.K_a, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class TerminalSMC(Controller):
    """Terminal SMC: a surface with a fractional power of the error (finite-time on it)."""

    beta: tuple[float, ...] = (2.0, 2.0, 2.0)
    gamma: float = 0.6
    K_a: tuple[float, ...] = (50.0, 50.0, 50.0)
    phi: tuple[float, ...] = (0.1, 0.1, 0.1)
    eps: float = 1e-3
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("beta", "n"), ("gamma", 1), ("K_a", "n"), ("phi", "n"), ("eps", 1))
    law_n = staticmethod(terminal_smc_law_n)
    layer_always: ClassVar = True
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    citation: ClassVar[str] = (
        "Z. Man, A. P. Paplinski and H. R. Wu, \"A robust MIMO terminal sliding mode "
        "control scheme for rigid robotic manipulators\", IEEE Trans. Automatic Control "
        "39(12), 1994, pp. 2464-2469 (the terminal surface s = ed + beta e^(q/p))")
    units: ClassVar = {"beta": "rad^(1-gamma)/s", "gamma": "1", "K_a": "rad/s^2",
                       "phi": "rad/s", "eps": "rad"}
    tuning_space: ClassVar = {
        "beta": sl.log_range(0.1, 50.0),
        "gamma": {"low": 0.5, "high": 0.95},
        "K_a": sl.KA_RANGE,
        "phi": sl.PHI_RANGE}


    def __post_init__(self) -> None:
        self.validate_gains("terminal-smc", positive=("beta", "K_a", "phi"),
                            scalars={"gamma": between(0.0, 1.0), "eps": positive})
