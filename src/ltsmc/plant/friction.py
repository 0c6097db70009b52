"""Joint friction of the plant: viscous plus smoothed Coulomb, at the joint side.

    tau_f(qd) = B qd + Tc tanh(qd / v_c)

subtracted from the torque at the plant input (the controller's nominal model does not
know it).  ``tanh`` replaces ``sign`` so that the fixed-step RK4 integrator stays accurate:
with ``v_c`` = 0.01 rad/s the friction's slope near rest, ``Tc / v_c``, stays inside RK4's
stability region at the paper's 1 ms step for the PUMA (tested: the trajectories converge
as the substeps double).

``preset = "corke"``: the PUMA 560 values of Corke's data set (roboticstoolbox-python
``models.DH.Puma560``: B and Tc at the motor), referred to the joint side with the gear
ratio G: ``B_joint = G^2 B``, ``Tc_joint = |G| (|Tc+| + |Tc-|) / 2`` (the published Coulomb
friction differs by direction; the smoothed model uses its mean magnitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..util.validation import ParameterError, nonneg, per_joint, positive

__all__ = ["JointFriction", "CORKE_PUMA560", "NO_FRICTION", "PUMA560_GEAR_RATIO"]

_G = (-62.6111, 107.815, -53.7063)
#: the PUMA 560's gear ratios, joints 1-3 (Corke's data set, as the arm file puma560-6):
#: motor turns per joint turn, signed
PUMA560_GEAR_RATIO = _G
_B_MOTOR = (1.48e-3, 0.817e-3, 1.38e-3)
_TC_MOTOR = ((0.395, -0.435), (0.126, -0.071), (0.132, -0.105))
#: Corke's PUMA 560 friction (joints 1-3) at the joint side: (viscous N m s/rad, Coulomb N m)
CORKE_PUMA560 = (tuple(g * g * b for g, b in zip(_G, _B_MOTOR)),
                 tuple(abs(g) * 0.5 * (abs(a) + abs(b)) for g, (a, b) in zip(_G, _TC_MOTOR)))
#: the kernels' "no friction" vector: (on, B0, B1, B2, Tc0, Tc1, Tc2, v_c)
NO_FRICTION = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


@dataclass(frozen=True)
class JointFriction:
    """Viscous ``viscous`` (N m s/rad) and Coulomb ``coulomb`` (N m) friction per joint,
    smoothed over ``velocity`` (rad/s)."""

    viscous: tuple[float, ...] = (0.0, 0.0, 0.0)
    coulomb: tuple[float, ...] = (0.0, 0.0, 0.0)
    velocity: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "viscous", per_joint("robot.friction.viscous", self.viscous,
                                                      nonneg))
        object.__setattr__(self, "coulomb", per_joint("robot.friction.coulomb", self.coulomb,
                                                      nonneg))
        object.__setattr__(self, "velocity", positive("robot.friction.velocity",
                                                      self.velocity))

    @classmethod
    def preset(cls, name: str, velocity: float = 0.01) -> "JointFriction":
        if name != "corke":
            raise ParameterError("robot.friction.preset", 'must be "corke"', name)
        return cls(CORKE_PUMA560[0], CORKE_PUMA560[1], velocity)

    def vector(self) -> np.ndarray:
        """The kernels' friction vector ``(on, B0, B1, B2, Tc0, Tc1, Tc2, v_c)``."""
        on = 1.0 if any(self.viscous) or any(self.coulomb) else 0.0
        return np.array([on, *self.viscous, *self.coulomb, self.velocity])

    def torque(self, qd) -> np.ndarray:
        """``B qd + Tc tanh(qd / v_c)`` for ``(..., 3)`` velocities."""
        qd = np.asarray(qd, dtype=np.float64)
        return np.asarray(self.viscous) * qd + np.asarray(self.coulomb) * np.tanh(
            qd / self.velocity)


assert math.isclose(CORKE_PUMA560[0][0], 62.6111**2 * 1.48e-3)
