"""Fast terminal sliding-mode control (Yu & Man 2002)::

    S   = ed + alpha e + beta |e|^gamma sign(e)                0 < gamma < 1
    tau = M^(q) (qdd_d + alpha ed + beta gamma max(|e|, eps)^(gamma - 1) ed
                 + K_a sat(S / phi)) + N^(q, qd)

On ``S = 0`` the linear term speeds the approach far from the origin and the terminal term
near it: the error reaches zero at
``t_s = ln((alpha |e(t_r)|^(1 - gamma) + beta) / beta) / (alpha (1 - gamma))``, sooner than
terminal SMC's with the same ``beta, gamma``.  The singular factor ``|e|^(gamma - 1)`` of
the equivalent control is bounded as in :mod:`ltsmc.controllers.terminal_smc`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from numba.extending import register_jitable

from ..util.validation import between, positive
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller
from .terminal_smc import terminal_terms


@register_jitable(**sl.JIT)
def fast_terminal_smc_law_n(c, g, m, d, lanes):
    """Fast terminal SMC (the law interface): ``S = ed + alpha e + beta |e|^gamma sign(e)``,
    ``tau = M^ (qdd_d + alpha ed + beta gamma |e|^(gamma-1) ed + K_a sat(S/phi)) + N^``."""
    gamma = g.gamma[0]
    eps = g.eps[0]
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            t_s, t_a = terminal_terms(e, ed, g.beta[i, l], gamma[l], eps[l])
            s = ed + g.alpha[i, l] * e + t_s
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + g.alpha[i, l] * ed + t_a
            m.RB[i, l] = g.K_a[i, l] * li.switch(li.SAT, s, g.phi[i, l], False)
    li.sliding_output(m, c, g.K_a, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class FastTerminalSMC(Controller):
    """Fast terminal SMC: a linear and a fractional-power term of the error on the surface."""

    alpha: tuple[float, ...] = (2.0, 2.0, 2.0)
    beta: tuple[float, ...] = (2.0, 2.0, 2.0)
    gamma: float = 0.6
    K_a: tuple[float, ...] = (50.0, 50.0, 50.0)
    phi: tuple[float, ...] = (0.1, 0.1, 0.1)
    eps: float = 1e-3
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("alpha", "n"), ("beta", "n"), ("gamma", 1), ("K_a", "n"),
                       ("phi", "n"), ("eps", 1))
    law_n = staticmethod(fast_terminal_smc_law_n)
    layer_always: ClassVar = True
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    citation: ClassVar[str] = (
        "X. Yu and Z. Man, \"Fast terminal sliding-mode control design for nonlinear "
        "dynamical systems\", IEEE Trans. Circuits and Systems I 49(2), 2002, pp. 261-264 "
        "(the surface s = ed + alpha e + beta e^(q/p) and its reaching time)")
    units: ClassVar = {"alpha": "1/s", "beta": "rad^(1-gamma)/s", "gamma": "1",
                       "K_a": "rad/s^2", "phi": "rad/s", "eps": "rad"}
    tuning_space: ClassVar = {
        "alpha": sl.log_range(0.1, 50.0),
        "beta": sl.log_range(0.1, 50.0),
        "gamma": {"low": 0.5, "high": 0.95},
        "K_a": sl.KA_RANGE,
        "phi": sl.PHI_RANGE}


    def __post_init__(self) -> None:
        self.validate_gains("fast-terminal-smc", positive=("alpha", "beta", "K_a", "phi"),
                            scalars={"gamma": between(0.0, 1.0), "eps": positive})
