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

__all__ = ["JointFriction", "StickFriction", "CORKE_PUMA560", "NO_FRICTION",
           "PUMA560_GEAR_RATIO", "STRIBECK", "LUGRE"]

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

#: the plant's codes of the friction models that stick (the stick block's first entry)
STRIBECK, LUGRE = 1, 2
_MODELS = {"stribeck": STRIBECK, "lugre": LUGRE}
#: how far inside RK4's stability region (|h lambda| <= 2.78 on the real axis) the
#: Stribeck model's smoothing keeps the slope of its friction at rest by default
STRIBECK_REACH = 1.0


@dataclass(frozen=True)
class StickFriction:
    """Friction that sticks (``[robot.friction] model = "stribeck" | "lugre"``), per joint,
    at the joint side, on any plant (the explicit PUMA and every arm, on top of an arm
    file's own friction); the controller's model does not know it.

    Both share the Stribeck curve (Canudas de Wit, Olsson, Astrom & Lischinsky, "A new
    model for control of systems with friction", IEEE TAC 40(3), 1995, eq. 3):

        g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2)

    * ``"stribeck"``: the static map ``F = g(v) tanh(v / v_e) + B v``: static friction
      ``Fs`` at rest falling to the Coulomb level ``Fc`` beyond the Stribeck velocity
      ``vs``, smoothed over ``v_e`` (``smoothing``) only as much as the fixed-step RK4
      needs: by default ``v_e = h Fs / (m STRIBECK_REACH)`` (``m`` the joint's smallest
      effective inertia at the start; the slope at rest, ``Fs / v_e``, then puts the
      stuck joint's pole at ``|h lambda| = 1``); a joint held by it creeps at ``v_e`` times
      the ratio of the torque it resists to ``Fs``.
    * ``"lugre"``: the LuGre model (ibid., eqs. 1-2, 4), with its bristle state ``z`` in
      the plant: ``dz/dt = v - sigma0 |v| z / g(v)``, ``F = sigma0 z + sigma1 dz/dt +
      sigma2 v`` (``sigma2`` is ``viscous``); pre-sliding displacement, breakaway at
      ``Fs``, the Stribeck dip and stick-slip follow from it.  The bristles start
      relaxed (``z = 0``).

    With elastic joints (``[robot.transmission]``) the friction acts on the motor, at its
    speed (link-side units), as the PUMA's measured friction does.
    """

    model: str
    coulomb: tuple[float, ...] | float = 0.0
    static: tuple[float, ...] | float | None = None
    stribeck_velocity: tuple[float, ...] | float = 0.01
    viscous: tuple[float, ...] | float = 0.0
    sigma0: tuple[float, ...] | float | None = None
    sigma1: tuple[float, ...] | float = 0.0
    smoothing: tuple[float, ...] | float | None = None
    joints: int = 3

    def __post_init__(self) -> None:
        from ..util.validation import choice
        choice("robot.friction.model", self.model, tuple(_MODELS))
        n, k = self.joints, "robot.friction."
        lugre = self.model == "lugre"
        fc = per_joint(k + "coulomb", self.coulomb, positive if lugre else nonneg, n=n)
        fs = fc if self.static is None else per_joint(k + "static", self.static, nonneg, n=n)
        for i, (a, b) in enumerate(zip(fc, fs)):
            if b < a:
                raise ParameterError(k + "static", f"must be >= coulomb (joint {i + 1}: "
                                     f"{b:g} < {a:g}): friction at rest is the largest",
                                     self.static)
        set_ = object.__setattr__
        set_(self, "coulomb", fc)
        set_(self, "static", fs)
        set_(self, "stribeck_velocity", per_joint(k + "stribeck_velocity",
                                                  self.stribeck_velocity, positive, n=n))
        set_(self, "viscous", per_joint(k + "viscous", self.viscous, nonneg, n=n))
        if lugre:
            if self.sigma0 is None:
                raise ParameterError(k + "sigma0", 'is needed with model = "lugre" (the '
                                     "bristles' stiffness, N m/rad)", show_value=False)
            set_(self, "sigma0", per_joint(k + "sigma0", self.sigma0, positive, n=n))
            if self.smoothing is not None:
                raise ParameterError(k + "smoothing", 'is for model = "stribeck" (LuGre '
                                     "needs none)", self.smoothing)
        else:
            for key in ("sigma0", "sigma1"):
                if getattr(self, key) not in (None, 0.0):
                    raise ParameterError(k + key, 'is for model = "lugre"', getattr(self, key))
            set_(self, "sigma0", (0.0,) * n)
            if self.smoothing is not None:
                set_(self, "smoothing", per_joint(k + "smoothing", self.smoothing,
                                                  positive, n=n))
        set_(self, "sigma1", per_joint(k + "sigma1", self.sigma1, nonneg, n=n))

    @property
    def code(self) -> int:
        """The plant's code of the model (:data:`STRIBECK`, :data:`LUGRE`)."""
        return _MODELS[self.model]

    def smoothing_for(self, h: float, inertia) -> tuple[float, ...]:
        """The Stribeck model's ``v_e`` per joint at the integrator step ``h`` for the
        joints' smallest effective inertias ``inertia`` (kg m^2): the one given, checked
        (``h (Fs / v_e + B) / m <= RK4_REACH``; an error names the substeps it needs), else
        ``h Fs / (m STRIBECK_REACH)``; zeros for LuGre."""
        from .transmission import RK4_REACH
        if self.model == "lugre":
            return (0.0,) * self.joints
        if self.smoothing is None:
            return tuple(max(h * fs / (m * STRIBECK_REACH), 1e-300)
                         for fs, m in zip(self.static, inertia))
        for i, (fs, b, ve, m) in enumerate(zip(self.static, self.viscous, self.smoothing,
                                                inertia)):
            lam = (fs / ve + b) / m
            if h * lam > RK4_REACH:
                raise ParameterError("robot.friction.smoothing", f"joint {i + 1}: the slope "
                                     f"at rest, Fs / v_e = {fs / ve:.4g} N m s/rad on an "
                                     f"inertia of {m:.4g} kg m^2, is beyond the RK4's "
                                     f"stability at h = {h:g} s: give smoothing >= "
                                     f"{h * fs / (m * RK4_REACH - h * b):.3g} rad/s or "
                                     "more substeps", self.smoothing)
        return self.smoothing

    def check_bristles(self, h: float, inertia, substeps: int) -> None:
        """LuGre's pre-sliding mode, ``m x'' + (sigma1 + sigma2) x' + sigma0 x = 0``, must
        lie inside the RK4's stability region at the step ``h``: an error names the
        substeps it needs."""
        from .transmission import RK4_REACH
        if self.model != "lugre":
            return
        for i, (s0, s1, b, m) in enumerate(zip(self.sigma0, self.sigma1, self.viscous,
                                               inertia)):
            lam = np.abs(np.roots([m, s1 + b, s0])).max()
            if h * lam > RK4_REACH:
                need = int(np.ceil(h * substeps * lam / RK4_REACH))
                raise ParameterError("simulation.substeps", f"joint {i + 1}: the LuGre "
                                     f"bristles' mode (|lambda| = {lam:.4g} 1/s: sigma0 "
                                     f"{s0:g} N m/rad, sigma1 {s1:g} N m s/rad on an inertia "
                                     f"of {m:.4g} kg m^2) is beyond the RK4's stability at "
                                     f"h = {h:g} s; give substeps >= {need}", substeps)

    def block(self, smoothing) -> np.ndarray:
        """The plant's stick block: ``(code, Fc, Fs, vs, B, sigma0, sigma1, v_e)``, each
        per joint after the code."""
        return np.array([float(self.code), *self.coulomb, *self.static,
                         *self.stribeck_velocity, *self.viscous, *self.sigma0,
                         *self.sigma1, *smoothing], dtype=np.float64)

    def describe(self, smoothing=None) -> dict:
        """The friction as a trajectory's info records it."""
        out = {"model": self.model, "coulomb": list(self.coulomb),
               "static": list(self.static), "stribeck_velocity": list(self.stribeck_velocity),
               "viscous": list(self.viscous)}
        if self.model == "lugre":
            out.update(sigma0=list(self.sigma0), sigma1=list(self.sigma1))
        elif smoothing is not None:
            out["smoothing"] = [float(x) for x in smoothing]
        return out
