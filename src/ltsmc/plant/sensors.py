"""What the controller measures: encoders, a velocity estimate, a filter and a delay (the
controller's nominal model does not know them; :mod:`ltsmc.plant.actuators` is the other end).

Order within control sample k, per joint (``ltsmc.engine.stages.sense``):

1. the position is quantised by the encoder, ``q_e = floor(q / s + 1/2) s`` with
   ``s = 2 pi / encoder_counts`` (rounding to the nearest count: a mid-tread quantiser,
   error within +-s/2, zero on average; an incremental encoder's raw count truncates, with
   a bias of s/2, and the zero-mean form is the choice here), then the measurement noise
   of ``[measurement]`` is added: ``q_m = q_e + n_q``;
2. the velocity is ``qd + n_qd`` (``velocity = "exact"``) or the backward difference of the
   measured positions, ``(q_m[k] - q_m[k-1]) / dt`` (``"difference"``; at k = 0, with no
   sample before, the arm's own ``qd(0)``: the estimator has been running before the run);
   or Levant's robust exact differentiator of the measured positions (``"levant"``,
   below);
3. a first-order low-pass filter on that estimate, ``v_f[k] = v_f[k-1] + a (v[k] -
   v_f[k-1])`` with ``a = 1 - exp(-2 pi f_c dt)`` (the matched-pole discretisation of
   ``1 / (1 + s / (2 pi f_c))``: its step response is ``1 - (1 - a)^k``), started at
   ``v_f[0] = v[0]``; ``velocity_cutoff = 0`` (default) is no filter;
4. the law computes its torque from ``(q_m, v_f)``; that command reaches the drive
   ``delay`` samples later (computation and bus delay; the drive holds the first command
   until then, as it holds the arm when a run starts), then goes through the actuator.

**Levant's differentiator** (``velocity = "levant"``; Levant, Automatica 34(3), 1998; of
higher order, Int. J. Control 76(9-10), 2003), with ``L = velocity_lipschitz`` a bound of
the measured signal's highest derivative: of the acceleration ``|q''| <= L`` (rad/s^2) for
``velocity_order = 1``, of the jerk (rad/s^3) for ``2``.  With ``s = z0 - q_m[k]``:

* first order: ``v0 = -1.5 L^(1/2) |s|^(1/2) sign s + z1``, ``z0 <- z0 + h v0``,
  ``z1 <- z1 - h 1.1 L sign s``;
* second order (Levant's recursive gains 2, 1.5, 1.1 in the non-recursive form, 2,
  1.5 sqrt 2, 1.1): ``v0 = -2 L^(1/3) |s|^(2/3) sign s + z1``,
  ``v1 = -2.12.. L^(2/3) |s|^(1/3) sign s + z2``, ``z0 <- z0 + h v0 + h^2/2 z2``,
  ``z1 <- z1 + h v1``, ``z2 <- z2 - h 1.1 L sign s``

(the first order's Euler step is already Livne & Levant's proper discretisation,
Automatica 50(8), 2014; the second order carries their Taylor term ``h^2/2 z2``).  The
velocity used at sample k is ``z1`` as it stands *before* the update with ``q_m[k]``, the
differentiator's estimate of ``q'(t_k)``; at k = 0 the differentiator starts at
``z0 = q_m[0]``, ``z1 = qd(0)``, ``z2 = 0``, as the difference starts.  In steady state
its velocity error is of order ``L^(1/2) eps^(1/2)`` for a measurement error ``eps``
(first order; ``L^(1/3) eps^(2/3)`` for the second), against ``eps / h`` for the
difference.

**Where the encoder sits** (``encoder_side``): on the joint (``"link"``, the default) or on
the motor shaft (``"motor"``), as on the PUMA.  A motor-side encoder of ``encoder_counts``
counts per *motor* revolution resolves ``2 pi / (counts |G|)`` at the joint (``G`` the
gear ratio: the arm file's, or the transmission's); on an arm with elastic joints
(``ltsmc.plant.transmission``) it measures the motor, ``theta`` (its angle over ``G``),
not the link, and the controller sees the motor's position and speed.

A stage that is absent is skipped, not evaluated as an identity, so a scenario without
``[sensor]`` computes exactly what it did before (the golden trajectories).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..util.validation import MAX_DELAY, ParameterError, per_joint, whole_samples

__all__ = ["Sensor", "QUANT", "DIFF", "FILTER", "LEVANT", "LEVANT2", "MOTOR", "MAX_DELAY"]

QUANT, DIFF, FILTER, LEVANT, LEVANT2, MOTOR = 1, 2, 4, 8, 16, 32  # bits of Sensor.mode()
#: Levant's gains of the first- and second-order differentiators (non-recursive form)
LEVANT_GAINS = {1: (1.5, 1.1), 2: (2.0, 1.5 * math.sqrt(2.0), 1.1)}
VELOCITIES = ("exact", "difference", "levant")


def _counts(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v < 1 or v != int(v):
        raise ParameterError(key, "must be a whole number >= 1 (counts per joint "
                             "revolution)", v)
    return float(v)


def _cutoff(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v < 0:
        raise ParameterError(key, "must be a finite number >= 0 (Hz; 0: no filter)", v)
    return float(v)


def _lipschitz(key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v <= 0:
        raise ParameterError(key, "must be a finite number > 0 (Levant's L: rad/s^2 for "
                             "order 1, rad/s^3 for order 2)", v)
    return float(v)


@dataclass(frozen=True)
class Sensor:
    """Encoder resolution, velocity estimate, its filter and the delay of ``joints``
    joints (the module docstring has the equations).

    Parameters
    ----------
    encoder_counts
        Counts per joint revolution (a number for every joint or one per joint); ``None``:
        exact positions.
    velocity
        ``"exact"`` (the true q̇ plus its measurement noise), ``"difference"`` (backward
        difference of the measured q) or ``"levant"`` (Levant's differentiator of it).
    velocity_lipschitz
        Levant's ``L`` per joint, > 0 (rad/s^2 for order 1, rad/s^3 for order 2); needed
        with ``velocity = "levant"`` only.
    velocity_order
        The differentiator's order, 1 or 2.
    velocity_cutoff
        Cut-off of the first-order low-pass on the velocity estimate, Hz (0: none).
    delay
        Whole control samples between measuring and applying the torque (0 to 1000).
    encoder_side
        ``"link"`` (the encoder on the joint) or ``"motor"`` (on the motor shaft: counts
        per motor revolution, and the motor's angle on an elastic joint).
    """

    encoder_counts: tuple[float, ...] | float | None = None
    velocity: str = "exact"
    velocity_cutoff: tuple[float, ...] | float = 0.0
    delay: int = 0
    joints: int = 3
    velocity_lipschitz: tuple[float, ...] | float | None = None
    velocity_order: int = 1
    encoder_side: str = "link"

    def __post_init__(self) -> None:
        n = self.joints
        if self.encoder_side not in ("link", "motor"):
            raise ParameterError("sensor.encoder_side", 'must be "link" or "motor"',
                                 self.encoder_side)
        if self.encoder_counts is not None:
            object.__setattr__(self, "encoder_counts", per_joint(
                "sensor.encoder_counts", self.encoder_counts, _counts, n=n))
        if self.velocity not in VELOCITIES:
            raise ParameterError("sensor.velocity", 'must be "exact", "difference" or '
                                 '"levant"', self.velocity)
        if self.velocity_order not in (1, 2) or isinstance(self.velocity_order, bool):
            raise ParameterError("sensor.velocity_order", "must be 1 or 2 (the order of "
                                 "Levant's differentiator)", self.velocity_order)
        if self.velocity == "levant":
            if self.velocity_lipschitz is None:
                raise ParameterError("sensor.velocity_lipschitz", 'is needed with velocity '
                                     '= "levant": a bound of |q\'\'| per joint, rad/s^2 '
                                     '(of the jerk, rad/s^3, for velocity_order = 2)',
                                     show_value=False)
            object.__setattr__(self, "velocity_lipschitz", per_joint(
                "sensor.velocity_lipschitz", self.velocity_lipschitz, _lipschitz, n=n))
        elif self.velocity_lipschitz is not None:
            raise ParameterError("sensor.velocity_lipschitz", 'is for velocity = "levant"',
                                 self.velocity_lipschitz)
        object.__setattr__(self, "velocity_cutoff", per_joint(
            "sensor.velocity_cutoff", self.velocity_cutoff, _cutoff, n=n))
        object.__setattr__(self, "delay", whole_samples("sensor.delay", self.delay))

    def mode(self) -> int:
        """Which stages are present (bits QUANT, DIFF, FILTER)."""
        m = QUANT if self.encoder_counts is not None else 0
        if self.velocity == "difference":
            m |= DIFF
        if any(f > 0 for f in self.velocity_cutoff):
            m |= FILTER
        if self.velocity == "levant":
            m |= LEVANT if self.velocity_order == 1 else LEVANT2
        if self.encoder_side == "motor":
            m |= MOTOR
        return m

    def arrays(self, dt: float, gear=None) -> tuple[int, np.ndarray, np.ndarray, int]:
        """``(mode, quantisation step per joint, par, delay)`` for the loops: ``par (4 n)``
        the filter factor a per joint (a joint without a filter has ``a = 1``, and the
        filter skips it), then the differentiator's coefficients per joint, ``c_j L^((j +
        1) / (order + 1))`` for Levant's gains ``c_j`` (zeros without it).  ``gear``: the
        gear ratio per joint, which divides a motor-side encoder's step (needed then)."""
        n = self.joints
        step = (np.full(n, 1.0) if self.encoder_counts is None else
                np.array([2.0 * math.pi / c for c in self.encoder_counts]))
        if self.encoder_side == "motor" and self.encoder_counts is not None:
            if gear is None:
                raise ParameterError("sensor.encoder_side", '"motor" needs the gear ratios '
                                     "of the arm (its arm file's gear_ratio per link)",
                                     self.encoder_side)
            step = step / np.abs(np.asarray(gear, dtype=np.float64))
        a = np.array([1.0 - math.exp(-2.0 * math.pi * f * dt) if f > 0 else 1.0
                      for f in self.velocity_cutoff])
        coef = np.zeros((3, n))
        if self.velocity == "levant":
            r = self.velocity_order
            for j, c in enumerate(LEVANT_GAINS[r]):
                coef[j] = [c * L ** ((j + 1) / (r + 1)) for L in self.velocity_lipschitz]
        return self.mode(), step, np.concatenate([a, coef.ravel()]), self.delay

    def describe(self) -> dict:
        """The resolved ``[sensor]`` table."""
        out: dict = {"velocity": self.velocity,
                     "velocity_cutoff": list(self.velocity_cutoff), "delay": self.delay}
        if self.encoder_counts is not None:
            out["encoder_counts"] = [int(c) for c in self.encoder_counts]
        if self.velocity == "levant":
            out["velocity_lipschitz"] = list(self.velocity_lipschitz)
            out["velocity_order"] = self.velocity_order
        if self.encoder_side != "link":
            out["encoder_side"] = self.encoder_side
        return out
