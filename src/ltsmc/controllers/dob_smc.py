"""Disturbance-observer-based SMC: a nonlinear disturbance observer of Chen et al.'s form
on the sliding dynamics, its estimate fed forward, a switching term for what it misses::

    S      = lam e + ed
    delta^ = z + L S                           (z(0) = -L S(0): delta^(0) = 0)
    v      = delta^ + K_a sat(S / phi)
    tau    = M^(q) (qdd_d + lam ed + v) + N^(q, qd)
    z     <- z + L (v - delta^) dt             (after its use at this sample)

With an exact model ``S' = -v + delta``, ``delta = -M^-1 (d + model error)`` the lumped
disturbance in acceleration units (its sign that of ``e = q_d - q`` when ``d`` adds to the
torque, ``M qdd + N = tau + d``), and the observer gives ``delta^' = L (delta - delta^)``:
the estimate is ``delta`` through a first-order lag of time constant ``1/L`` — Chen et al.'s
``d^ = z + p(x)``, ``z' = -l(x) z - l(x) (p(x) + f(x) + g(x) u)`` with ``p = L S`` and
``l = L``, so that the observer needs no acceleration.  A slowly varying disturbance is
then cancelled and the switching gain ``K_a`` needs to cover only the estimate's error:
with ``K_a`` below the disturbance the error still goes to zero, which it does not under
SMC with the same gain.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from numba.extending import register_jitable

from ..util.validation import choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def dob_smc_law_n(c, g, m, d, lanes):
    """DOB-SMC (the law interface): ``delta^ = z + L S``, ``tau = M^ (qdd_d + lam ed +
    delta^ + K_a sat(S/phi)) + N^``, ``z <- z + L K_a sat(S/phi) dt``."""
    n = c.n
    for i in range(n):
        for l in lanes:
            first = 1.0 - c.st[n, l]
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            obs = g.L[i, l]
            z = (1.0 - first) * c.st[i, l] - first * obs * s
            est = z + obs * s
            sw = g.K_a[i, l] * li.switch(li.SAT, s, g.phi[i, l], False)
            c.sn[i, l] = z + li.unwound(c.o[0], c, i, l, obs * sw * c.dt)  # L (v - delta^)
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = est + sw
            d.delta_hat[i, l] = est
    for l in lanes:
        c.sn[n, l] = 1.0 + 0.0 * c.st[n, l]
    li.sliding_output(m, c, g.K_a, 1, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class DOBSMC(Controller):
    """Disturbance-observer-based SMC (the estimate in acceleration units, fed forward)."""

    lam: tuple[float, ...] = (5.0, 5.0, 5.0)
    K_a: tuple[float, ...] = (10.0, 10.0, 10.0)
    phi: tuple[float, ...] = (0.05, 0.05, 0.05)
    L: tuple[float, ...] = (20.0, 20.0, 20.0)
    anti_windup: str = "conditional"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("K_a", "n"), ("phi", "n"), ("L", "n"))
    law_n = staticmethod(dob_smc_law_n)
    layer_always: ClassVar = True
    state_size: ClassVar = "n+1"
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"), ("delta_hat", "n"))
    citation: ClassVar[str] = (
        "W.-H. Chen, D. J. Ballance, P. J. Gawthrop and J. O'Reilly, \"A nonlinear "
        "disturbance observer for robotic manipulators\", IEEE Trans. Industrial "
        "Electronics 47(4), 2000, pp. 932-938 (the observer d^ = z + p(x)); the composite "
        "SMC as in J. Yang, S. Li and X. Yu, IEEE Trans. Ind. Electron. 60(1), 2013, "
        "pp. 160-169")
    units: ClassVar = {"lam": "1/s", "K_a": "rad/s^2", "phi": "rad/s", "L": "1/s"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "K_a": sl.KA_RANGE,
        "phi": sl.PHI_RANGE,
        "L": sl.log_range(0.5, 500.0)}


    def __post_init__(self) -> None:
        choice("anti_windup", self.anti_windup, tuple(li.ANTI_WINDUP))
        self.validate_gains("dob-smc", positive=("lam", "K_a", "phi", "L"))

    def options(self) -> tuple[int, ...]:
        return (li.ANTI_WINDUP[self.anti_windup],)
