"""Adaptive-gain SMC (Huang, Kuo & Chang 2008: monotone adaptation with a dead zone)::

    S    = lam e + ed
    K^  <- min(K^ + gamma |S| dt, K_max)  while |S| > phi, else unchanged
           (controller state, K^(0) = K0, updated with the current sample)
    tau  = M^(q) (qdd_d + lam ed) + N^(q, qd) + K^ sat(S / phi)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import ParameterError, per_joint, positive, choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller



@register_jitable(**sl.JIT)
def adaptive_smc_law_n(c, g, m, d, lanes):
    """Adaptive-gain SMC on any arm (the law interface): ``S = lam e + ed``; outside the
    boundary layer ``K <- min(K + gamma |S| dt, K_max)``; ``tau = M^ (qdd_d + lam ed) + N^ +
    K sat(S / phi)``; the reaching-rate diagnostic uses the adapted gain, as on the PUMA."""
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            phi = g.phi[i, l]
            s = lam * e + ed
            a_s = np.abs(s)
            grow = a_s > phi              # dead zone: adapt only outside the boundary layer
            k_prev = c.st[i, l]
            k = k_prev + grow * (np.minimum(k_prev + g.gamma[i, l] * a_s * c.dt,
                                            g.K_max[i, l]) - k_prev) * li.kept(
                c.o[0], c, i, l, s)                      # a larger K pushes along S
            c.sn[i, l] = k
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = k * li.switch(li.SAT, s, phi, False)
            d.K_hat[i, l] = k
    li.model_torque(m, c, 0, lanes)
    for i in range(c.n):
        for l in lanes:
            d.S[i, l] = m.S[i, l]
    if c.diagnose:                      # diagnostics only (Context.diagnose)
        li.mass_matrix(m, lanes)
        li.lyapunov(m, d.V, lanes)
        for i in range(c.n):
            for l in lanes:
                d.eta[i, l] = c.sn[i, l] / m.M[i, i, l]


@dataclass(frozen=True)
class AdaptiveSMC(Controller):
    """Adaptive-gain SMC; ``K0``, ``K_max`` in N m, ``gamma`` in N m s^-1 per unit ``|S|``."""

    lam: tuple[float, float, float] = (1.0, 6.0, 8.0)
    gamma: tuple[float, float, float] = (20.0, 20.0, 20.0)
    phi: tuple[float, float, float] = (0.1, 0.1, 0.1)
    K0: tuple[float, float, float] = (10.0, 10.0, 10.0)
    K_max: tuple[float, float, float] = (200.0, 200.0, 200.0)
    anti_windup: str = "conditional"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    #: the gains vector, in order (the law functions index it with these widths)
    gains: ClassVar[tuple[tuple[str, int | str], ...]] = (
        ("lam", "n"), ("gamma", "n"), ("phi", "n"), ("K0", "n"), ("K_max", "n"))
    law_n = staticmethod(adaptive_smc_law_n)
    layer_always: ClassVar = True
    state_size: ClassVar[int | str] = "n"
    diagnostics: ClassVar[tuple[tuple[str, int | str], ...]] = (
        ("S", "n"), ("V", 1), ("eta", "n"), ("K_hat", "n"))

    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "Y.-J. Huang, T.-C. Kuo and S.-H. Chang, \"Adaptive sliding-mode control for "
        "nonlinear systems with uncertain parameters\", IEEE Trans. Systems, Man, and "
        "Cybernetics B 38(2), 2008, pp. 534-539 (a switching gain that grows with |s|)")
    units: ClassVar = {"lam": "1/s", "gamma": "N m s^-1 per rad/s", "phi": "rad/s",
                       "K0": "N m", "K_max": "N m"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "gamma": {"low": 0.1, "high": 1000.0, "log": True},
        "phi": {"low": 1e-3, "high": 1.0, "log": True},
        "K0": {"low": 1.0, "high": 300.0, "log": True},
        "K_max": 400.0}


    def __post_init__(self) -> None:
        choice("anti_windup", self.anti_windup, tuple(li.ANTI_WINDUP))
        self._resolve_joint_defaults("adaptive-smc")
        for name in ("lam", "gamma", "phi", "K0", "K_max"):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), positive,
                                                     n=self.n))
        if any(k0 > km for k0, km in zip(self.K0, self.K_max)):
            raise ParameterError("K_max", "must be >= K0 on every joint", list(self.K_max))

    def initial_state(self, batch: int) -> np.ndarray:
        return np.tile(np.asarray(self.K0), (batch, 1))

    def initial_state_from_gains(self, gains: np.ndarray) -> np.ndarray:
        """Each run's adaptive gain starts at its own ``K0`` (its place in the gains
        vector, :meth:`gains_layout`)."""
        off, width = self.gains_layout()["K0"]
        return np.ascontiguousarray(np.asarray(gains)[:, off:off + width], dtype=np.float64)

    def options(self) -> tuple[int, ...]:
        return (li.ANTI_WINDUP[self.anti_windup],)
