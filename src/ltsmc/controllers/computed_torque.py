"""Computed-torque control, the model-based PD baseline (spec §2.3)::

    tau = M^(q) (qdd_d + K_v ed + K_p e) + N^(q, qd)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from .._validation import per_joint, positive
from ..models import Puma560
from . import _sliding as sl
from .base import Controller


@register_jitable
def computed_torque_law(g, ph, dt, q, qd, r, rd, rdd, st, tau, dg):
    """Computed-torque law on per-joint components."""
    t = sl.terms(ph, q[1], q[2])
    n = sl.bias(t, qd[0], qd[1], qd[2])
    a0 = rdd[0] + g[3] * (rd[0] - qd[0]) + g[0] * (r[0] - q[0])
    a1 = rdd[1] + g[4] * (rd[1] - qd[1]) + g[1] * (r[1] - q[1])
    a2 = rdd[2] + g[5] * (rd[2] - qd[2]) + g[2] * (r[2] - q[2])
    tau[0], tau[1], tau[2] = sl.model_torque(t, n, a0, a1, a2, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ComputedTorque(Controller):
    """Computed torque with PD on the error; ``Kp`` in 1/s^2, ``Kv`` in 1/s (per joint).

    Defaults ``Kp = 100``, ``Kv = 20`` give a critically damped error (natural frequency
    10 rad/s) with an exact model.
    """

    Kp: tuple[float, float, float] = (100.0, 100.0, 100.0)
    Kv: tuple[float, float, float] = (20.0, 20.0, 20.0)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    law_id: ClassVar[int] = 0
    law = staticmethod(computed_torque_law)

    def __post_init__(self) -> None:
        object.__setattr__(self, "Kp", per_joint("Kp", self.Kp, positive))
        object.__setattr__(self, "Kv", per_joint("Kv", self.Kv, positive))

    def gains_vector(self) -> np.ndarray:
        return np.array([*self.Kp, *self.Kv])
