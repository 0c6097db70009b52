"""Elastic joints: Spong's reduced model of a joint whose gearbox twists.

Each joint is a link (angle q) and a motor (angle theta, referred to the link side: the
motor's own angle divided by the gear ratio G) joined by a spring of stiffness ``K`` and a
damper ``D``:

    M(q) q'' + C(q, q') q' + g(q) + F(q') = K (theta - q) + D (theta' - q') + d
    J theta''                              = tau_m - K (theta - q) - D (theta' - q')

(Spong, "Modeling and Control of Elastic Joint Robots", ASME J. Dyn. Sys. Meas. Control
109(4), 1987: the reduced model, which neglects the motor's gyroscopic coupling with the
link, as is usual for large gear ratios.)  ``J = G^2 J_m`` is the rotor's inertia
reflected to the link side, ``tau_m`` the drive's torque (the actuator's output, within
its motor envelope at the *motor's* speed theta'), ``d`` the disturbance, which acts on
the link.  ``M(q)`` is the link's inertia without the rotor's: a transmission moves the
arm file's armature (``G^2 J_m``) from the link's equation to the motor's, so as ``K``
grows the elastic arm tends to the rigid arm with that armature (tested).

The run starts at rest in equilibrium: ``theta(0) = q(0) + g(q(0)) / K`` (the springs
carry the arm's weight), ``theta'(0) = 0``.  Both engines integrate the four states with
the same RK4 as the rigid arm (:mod:`ltsmc.engine.providers`); without a transmission the
plant is the rigid arm, to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..util.validation import ParameterError, per_joint

__all__ = ["Transmission", "RK4_REACH"]

#: the largest |h lambda| of a plant's mode (a transmission's, stiff friction's) the fixed-step
#: RK4 is given (its stability region reaches 2.83 on the imaginary axis, 2.79 on the real one)
RK4_REACH = 2.5


def _positive(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or not v > 0:
        raise ParameterError(key, "must be a finite number > 0", v)
    return float(v)


def _nonneg(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v < 0:
        raise ParameterError(key, "must be a finite number >= 0", v)
    return float(v)


def _nonzero(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v == 0:
        raise ParameterError(key, "must be a finite number != 0 (motor turns per joint "
                             "turn)", v)
    return float(v)


@dataclass(frozen=True)
class Transmission:
    """Elastic joints (``[robot.transmission]``): per joint the ``stiffness`` K (N m/rad,
    at the link side), ``damping`` D (N m s/rad), the rotor's ``motor_inertia`` J_m
    (kg m², at the motor) and the ``gear_ratio`` G, each a number for every joint or a
    list of ``joints``.  Without ``motor_inertia`` the arm file's armature (its ``G^2
    J_m``) is the reflected inertia; without ``gear_ratio`` the arm file's (1 if it has
    none)."""

    stiffness: tuple[float, ...] | float
    damping: tuple[float, ...] | float = 0.0
    motor_inertia: tuple[float, ...] | float | None = None
    gear_ratio: tuple[float, ...] | float | None = None
    joints: int = 3

    def __post_init__(self) -> None:
        n = self.joints
        object.__setattr__(self, "stiffness", per_joint(
            "robot.transmission.stiffness", self.stiffness, _positive, n=n))
        object.__setattr__(self, "damping", per_joint(
            "robot.transmission.damping", self.damping, _nonneg, n=n))
        if self.motor_inertia is not None:
            object.__setattr__(self, "motor_inertia", per_joint(
                "robot.transmission.motor_inertia", self.motor_inertia, _positive, n=n))
        if self.gear_ratio is not None:
            object.__setattr__(self, "gear_ratio", per_joint(
                "robot.transmission.gear_ratio", self.gear_ratio, _nonzero, n=n))

    def gear_ratios(self, arm) -> tuple[float, ...]:
        """G per joint: this table's, else the arm file's."""
        if self.gear_ratio is not None:
            return self.gear_ratio
        return tuple(ln.gear_ratio for ln in arm.description.links)

    def reflected_inertia(self, arm) -> tuple[float, ...]:
        """J = G^2 J_m per joint (kg m², link side): from this table's motor inertia, else
        the arm file's armature; an error names the joint that has neither."""
        if self.motor_inertia is not None:
            return tuple(g * g * jm for g, jm in zip(self.gear_ratios(arm),
                                                     self.motor_inertia))
        J = tuple(ln.armature for ln in arm.description.links)
        for ln, j in zip(arm.description.links, J):
            if not j > 0:
                raise ParameterError("robot.transmission.motor_inertia", f"is needed: the "
                                     f"arm file of {arm.name!r} gives joint {ln.name!r} no "
                                     "armature (motor_inertia and gear_ratio) to move to "
                                     "the motor side", None)
        return J

    def vector(self, arm) -> np.ndarray:
        """The plant's transmission row ``(K per joint, D per joint, J per joint)``."""
        if arm.n != self.joints:
            raise ParameterError("robot.transmission", f"has {self.joints} joints; the arm "
                                 f"{arm.name!r} has n = {arm.n}", self.joints)
        return np.array([*self.stiffness, *self.damping, *self.reflected_inertia(arm)],
                        dtype=np.float64)

    def describe(self, arm) -> dict:
        """The transmission as a trajectory's info records it."""
        return {"stiffness": list(self.stiffness), "damping": list(self.damping),
                "reflected_inertia": list(self.reflected_inertia(arm)),
                "gear_ratio": list(self.gear_ratios(arm))}
