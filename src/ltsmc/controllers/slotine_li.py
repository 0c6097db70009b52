"""The Slotine–Li adaptive (passivity-based) controller, the baseline of the family::

    S       = lam e + ed                     (= qd_r - qd,  qd_r = qd_d + lam e)
    qdd_r   = qdd_d + lam ed
    Y_d     = M^(q) qdd_r + C^(q, qd) qd_r + F^   (the nominal model's inertial terms)
    Y_g     = G^(q)                                (its gravity)
    theta^ <- proj(theta^ + Gam Y S dt)            (per joint, theta^(0) = 1; Gam Y S
                                                    = Gam_i (Y_d,i S_i, Y_g,i S_i))
    tau     = theta^_d Y_d + theta^_g Y_g + K_D S
    K_D     = K_d diag M^(0),  Gam = gamma / diag M^(0)    (constant, positive, diagonal)

Slotine and Li's law is ``tau = Y(q, qd, qd_r, qdd_r) a^ - K_D s``, ``a^' = -Gam Y^T s``
with ``s = qd - qd_r = -S``: with ``C`` the Christoffel form (``M' - 2 C`` skew) the
closed loop ``M S' + C S + K_D S = -Y (a^ - a)`` makes ``V = 1/2 S^T M S + 1/2 a~^T Gam^-1
a~`` decrease as ``V' = -S^T K_D S``: no switching, no chattering, the parameter error
absorbed by adaptation, not by a gain above a bound.

Our interpretation (the source's regressor is the arm's full physical one, ten inertial
parameters a link):

* the regressor has two columns per joint, the nominal model's inertial terms and its
  gravity, so that ``theta^`` scales each (``theta = (1, 1)`` is the nominal model; a
  payload is mostly a gravity scale).  The Lyapunov argument above holds exactly when the
  plant is ``diag(theta_d) Y_d + diag(theta_g) Y_g`` for some ``theta``; for other model
  errors it is the adaptive baseline a practitioner would run, not a guarantee;
* ``C^(q, qd) qd_r`` is the Christoffel form, computed from the model's inverse dynamics by
  polarisation: ``C(q, x) y`` is bilinear and symmetric in ``x, y`` for the Christoffel
  ``C``, so with ``h(v) = ID(q, v, 0)``,
  ``Y_d = 1/2 [ID(q, qd_r, 2 qdd_r) + h(qd) - h(S) - G]``; exact for any model whose
  velocity terms are that quadratic form (RNEA, the AKB model) and for viscous friction
  (``F^ = B qd``); a Coulomb term enters as ``1/2 [F(qd_r) + F(qd) - F(S)]``;
* ``proj`` clips each ``theta^`` into ``theta_bounds`` (a box projection, which keeps
  ``V' <= 0`` when the true scales lie inside it) against drift under noise;
* ``K_D`` and ``Gam`` are scaled by the nominal ``diag M^(0)`` so that ``K_d`` (1/s) and
  ``gamma`` mean the same on every arm (the diagonal stays constant and positive, as the
  proof needs).

Four inverse-dynamics calls a sample (the sliding laws make one).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import ParameterError, finite, choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def slotine_li_law_n(c, g, m, d, lanes):
    """Slotine–Li (the law interface): the regressor columns ``Y_d = M^ qdd_r + C^ qd_r``
    and ``Y_g = G^`` from four inverse-dynamics calls, ``theta^`` by the gradient law with
    a box projection, ``tau = theta^_d Y_d + theta^_g Y_g + K_D S``."""
    n = c.n
    for i in range(n):
        for l in lanes:
            s = g.lam[i, l] * (c.r[i] - c.q[i, l]) + (c.rd[i] - c.qd[i, l])
            d.S[i, l] = s
            d.qd_r[i, l] = c.qd[i, l] + s
            m.S[i, l] = 0.0 * s           # a zero speed, the input of the gravity call
            m.A[i, l] = 0.0 * s
            m.RB[i, l] = 0.0 * s
    li.torque_of(m, c.q, m.S, d.Y_g, 0, lanes)             # G^(q)
    li.torque_of(m, c.q, d.S, c.tau, 0, lanes)             # h(S)
    for i in range(n):
        for l in lanes:
            d.Y_d[i, l] = -0.5 * (c.tau[i, l] + d.Y_g[i, l])
    li.torque_of(m, c.q, c.qd, c.tau, 0, lanes)            # h(qd)
    for i in range(n):
        for l in lanes:
            d.Y_d[i, l] = d.Y_d[i, l] + 0.5 * c.tau[i, l]
            m.A[i, l] = 2.0 * (c.rdd[i] + g.lam[i, l] * (c.rd[i] - c.qd[i, l]))
    li.torque_of(m, c.q, d.qd_r, c.tau, 0, lanes)          # 2 M^ qdd_r + h(qd_r)
    for i in range(n):
        for l in lanes:
            yd = d.Y_d[i, l] + 0.5 * c.tau[i, l]
            yg = d.Y_g[i, l]
            s = d.S[i, l]
            lo = g.theta_bounds[0, l]
            hi = g.theta_bounds[1, l]
            rate = g.Gam[i, l] * s * c.dt
            keep = li.kept(c.o[0], c, i, l, s)    # a step of theta^ pushes tau along S
            td = np.minimum(np.maximum(c.st[i, l] + rate * yd * keep, lo), hi)
            tg = np.minimum(np.maximum(c.st[n + i, l] + rate * yg * keep, lo), hi)
            c.sn[i, l] = td
            c.sn[n + i, l] = tg
            d.Y_d[i, l] = yd
            d.theta_d[i, l] = td
            d.theta_g[i, l] = tg
            m.S[i, l] = s
            c.tau[i, l] = td * yd + tg * yg + g.K_D[i, l] * s
    li.lyapunov_output(m, c, d.V, lanes)


@dataclass(frozen=True)
class SlotineLi(Controller):
    """Slotine–Li adaptive control; ``K_d`` in 1/s and ``gamma`` scaled by ``diag M^(0)``."""

    lam: tuple[float, ...] = (5.0, 5.0, 5.0)
    K_d: tuple[float, ...] = (10.0, 10.0, 10.0)
    gamma: tuple[float, ...] = (2.0, 2.0, 2.0)
    theta_bounds: tuple[float, float] = (0.5, 2.0)
    anti_windup: str = "conditional"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("K_D", "n"), ("Gam", "n"), ("theta_bounds", 2))
    law_n = staticmethod(slotine_li_law_n)
    state_size: ClassVar = "2n"
    per_joint_keys: ClassVar = ("K_d", "gamma")
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("qd_r", "n"), ("Y_d", "n"),
                             ("Y_g", "n"), ("theta_d", "n"), ("theta_g", "n"))
    citation: ClassVar[str] = (
        "J.-J. E. Slotine and W. Li, \"On the adaptive control of robot manipulators\", "
        "Int. J. Robotics Research 6(3), 1987, pp. 49-59 (tau = Y(q, qd, qd_r, qdd_r) a^ - "
        "K_D s, a^' = -Gam Y^T s); J.-J. E. Slotine and W. Li, Applied Nonlinear Control, "
        "Prentice Hall, 1991, ch. 9")
    units: ClassVar = {"lam": "1/s", "K_d": "1/s", "gamma": "s^2/rad^2",
                       "theta_bounds": "1", "K_D": "N m s/rad", "Gam": "1/(N m rad)"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "K_d": sl.log_range(0.5, 100.0),
        "gamma": sl.log_range(1e-3, 10.0)}

    @property
    def K_D(self) -> tuple[float, ...]:
        """The damping, ``K_d diag M^(0)``, N m s/rad."""
        return tuple(float(k * v) for k, v in zip(self.K_d, self.nominal_mass_diagonal()))

    @property
    def Gam(self) -> tuple[float, ...]:
        """The adaptation gain, ``gamma / diag M^(0)``."""
        return tuple(float(k / v) for k, v in zip(self.gamma, self.nominal_mass_diagonal()))

    def __post_init__(self) -> None:
        choice("anti_windup", self.anti_windup, tuple(li.ANTI_WINDUP))
        self.validate_gains("slotine-li", positive=("lam", "K_d", "gamma"))
        b = self.theta_bounds
        if not isinstance(b, (list, tuple)) or len(b) != 2:
            raise ParameterError("theta_bounds", "must be a list [low, high]", b)
        lo, hi = finite("theta_bounds", b[0]), finite("theta_bounds", b[1])
        if not (0.0 <= lo <= 1.0 <= hi):
            raise ParameterError("theta_bounds", "must satisfy 0 <= low <= 1 <= high (the "
                                 "estimates start at 1, the nominal model)", list(b))
        object.__setattr__(self, "theta_bounds", (lo, hi))

    def initial_state(self, batch: int) -> np.ndarray:
        """``theta^(0) = 1``: the nominal model."""
        return np.ones((batch, 2 * self.n))

    def options(self) -> tuple[int, ...]:
        return (li.ANTI_WINDUP[self.anti_windup],)
