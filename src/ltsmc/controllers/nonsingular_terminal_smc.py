"""Nonsingular terminal sliding-mode control (Feng, Yu & Man 2002)::

    S   = e + (1/beta) |ed|^gamma sign(ed)                      1 < gamma < 2
    tau = M^(q) (qdd_d + (beta/gamma) |ed|^(2 - gamma) sign(ed) + K_a sat(S / phi)) + N^(q, qd)

(Feng et al. write ``gamma = p/q`` with odd integers ``1 < p/q < 2``; ``|x|^gamma sign(x)``
is the same function on the reals.)  With an exact model
``dS/dt = (gamma/beta) |ed|^(gamma - 1) (-K_a sat(S/phi) + delta)``: every power in the law
is positive, so the control is bounded wherever the state is, ``ed = 0`` included
(terminal SMC's ``|e|^(gamma - 1) ed`` is not).  On ``S = 0``, ``ed = -(beta |e|)^(1/gamma)
sign(e)`` and the error reaches zero at
``t_s = |e(t_r)|^(1 - 1/gamma) / ((1 - 1/gamma) beta^(1/gamma))``.  ``S`` and ``phi`` are
in rad here (the surface is an error, not a velocity).
"""

from __future__ import annotations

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
def nonsingular_terminal_smc_law_n(c, g, m, d, lanes):
    """Nonsingular terminal SMC (the law interface): ``S = e + |ed|^gamma sign(ed) / beta``,
    ``tau = M^ (qdd_d + (beta/gamma) |ed|^(2-gamma) sign(ed) + K_a sat(S/phi)) + N^``."""
    gamma = g.gamma[0]
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            beta = g.beta[i, l]
            a = np.abs(ed)
            sg = np.sign(ed)
            s = e + li.power(a, gamma[l]) * sg / beta
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + beta / gamma[l] * li.power(a, 2.0 - gamma[l]) * sg
            m.RB[i, l] = g.K_a[i, l] * li.switch(li.SAT, s, g.phi[i, l], False)
    li.sliding_output(m, c, g.K_a, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class NonsingularTerminalSMC(Controller):
    """Nonsingular terminal SMC: finite time on the surface, and no singular control."""

    beta: tuple[float, ...] = (5.0, 5.0, 5.0)
    gamma: float = 5.0 / 3.0
    K_a: tuple[float, ...] = (30.0, 30.0, 30.0)
    phi: tuple[float, ...] = (0.05, 0.05, 0.05)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("beta", "n"), ("gamma", 1), ("K_a", "n"), ("phi", "n"))
    law_n = staticmethod(nonsingular_terminal_smc_law_n)
    layer_always: ClassVar = True
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    citation: ClassVar[str] = (
        "Y. Feng, X. Yu and Z. Man, \"Non-singular terminal sliding mode control of rigid "
        "manipulators\", Automatica 38(12), 2002, pp. 2159-2167 (the surface "
        "s = x1 + x2^(p/q) / beta and its control, sec. 3)")
    units: ClassVar = {"beta": "(rad/s)^gamma/rad", "gamma": "1", "K_a": "rad/s^2",
                       "phi": "rad"}
    tuning_space: ClassVar = {
        "beta": sl.log_range(0.1, 100.0),
        "gamma": {"low": 1.1, "high": 1.9},
        "K_a": sl.KA_RANGE,
        "phi": sl.log_range(1e-3, 0.5)}


    def __post_init__(self) -> None:
        self.validate_gains("nonsingular-terminal-smc", positive=("beta", "K_a", "phi"),
                            scalars={"gamma": between(1.0, 2.0)})
