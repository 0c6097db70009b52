"""The plant's actuators: torque saturation, rate limit, a speed limit and a first-order
lag (spec: the controller's nominal model does not know them).

Order within control sample k, per joint: the law's command ``tau_cmd`` (as it reaches
the drive: ``ltsmc.plant.sensors`` delays it); the rate limit,
``r = a_prev + clip(tau_cmd - a_prev, -rate dt, rate dt)``; the saturation ``s = clip(r,
-limit, limit)``; the speed limit, a DC motor's torque-speed line: at joint speed ``w``
(the arm's at t_k) the torque in the direction of motion is at most ``limit (1 - |w| /
speed_limit)`` (zero at and beyond the speed limit), braking torque up to ``limit``; the
lag, ``a = a_prev + (1 - exp(-dt / lag)) (s - a_prev)`` (the exact
discretisation of ``T a' = s - a`` for a held ``s``, its value held over the sample); then
the disturbance is added and the plant sees ``a + d``.  ``a_prev`` starts at the first
command, saturated (the drive is already holding the arm when the run starts, within its
limit; so the applied torque never exceeds the limit, lag or not).  A stage that is
absent is skipped, not evaluated with infinite bounds, so a scenario without ``[actuator]``
computes exactly what it did before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..util.validation import ParameterError, per_joint

__all__ = ["Actuator", "PUMA560_PEAK_TORQUE", "PUMA560_TORQUE_SOURCE", "PUMA560_SPEED_LIMIT",
           "PUMA560_SPEED_SOURCE", "SAT", "RATE", "LAG", "SPEED", "ENVELOPE"]

SAT, RATE, LAG, SPEED, ENVELOPE = 1, 2, 4, 8, 16      # bits of Actuator.mode()

#: Maximum joint torques of the PUMA 560, joints 1-3 (N m); joints 4-6 (24.2 / 20.1 / 21.3
#: N m) are the ``effort`` of the arm file ``puma560-6``.  ``torque_limit = "puma560"`` (or
#: ``"arm"`` on the PUMA) in a scenario.
#:
#: Source: Armstrong, Khatib & Burdick, "The Explicit Dynamic Model and Inertial
#: Parameters of the PUMA 560 Arm", Proc. IEEE ICRA 1986, Table 7 "Maximum Torque (N-m)":
#: the paper whose explicit model ltsmc implements.  What was checked, and what could not
#: be: our copies of that paper are OCR fragments without its tables (docs/reference/
#: puma560-explicit-model.md, source S1), so the attribution to Table 7 with its title
#: comes from a public robotics library's PUMA data that cites it so; the same six values
#: recur in the PUMA literature.  Two checks run in the tests: every limit exceeds twice
#: the largest static gravity torque of the explicit model over the joint ranges, and
#: referred to the motors through Corke's gear ratios the limits of joints 1-3 are nearly
#: equal (1.56 / 1.73 / 1.66 N m), as are those of joints 4-6 (0.32 / 0.28 / 0.28 N m),
#: consistent with two motor types.  They were not derived from motor data: the data
#: sets we have hold no motor peak torques.
PUMA560_PEAK_TORQUE: tuple[float, float, float] = (97.6, 186.4, 89.4)
#: How the report cites them, in one phrase.
PUMA560_TORQUE_SOURCE = ("Armstrong, Khatib & Burdick 1986, Table 7, as attributed; see "
                         "ltsmc.plant.actuators")

#: Joint speed limits of the PUMA 560, joints 1-3 (rad/s): ``speed_limit = "puma560"`` (or
#: ``"arm"`` on the PUMA).  What was and was not checked: these are the figures often
#: quoted for the arm (and by the review behind ltsmc's issue on fair comparisons); none
#: of the data sets we have (AKB 1986 as far as our copies go, Corke's roboticstoolbox
#: model, which has no velocity limits) gives joint speeds, so they are not verified
#: against a primary source.  They are an order of magnitude, not a datum: the reports
#: that use them say so.
PUMA560_SPEED_LIMIT: tuple[float, float, float] = (8.0, 10.0, 10.0)
PUMA560_SPEED_SOURCE = ("the PUMA 560's often quoted joint speeds, not verified against a "
                        "primary source; see ltsmc.plant.actuators")


def _positive_or_inf(key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ParameterError(key, "must be a number > 0", value)
    if not value > 0:
        raise ParameterError(key, "must be > 0", value)
    return float(value)


def _named(key: str, value, n: int, puma: tuple, unit: str, what: str, field: str):
    """``value``, or ``puma`` for the name ``"puma560"`` (3 joints); any other string is
    refused, naming the allowed forms."""
    if not isinstance(value, str):
        return value
    if value != "puma560" or n != 3:
        raise ParameterError(key, f'must be a number > 0{unit}, a list of n, "puma560" '
                             f'({what}, 3 joints) or, in a scenario, "arm" (the arm file\'s '
                             f'{field})', value)
    return puma


@dataclass(frozen=True)
class Actuator:
    """Per-joint torque limit (N m), rate limit (N m/s), lag time constant (s) and speed
    limit (rad/s, the speed at which the torque-speed line reaches zero) of ``joints``
    drives (each a number for all joints or one per joint); an infinite limit, infinite
    rate, zero lag or infinite speed means that stage is absent.  A speed limit needs the
    torque limit of its joint (the stall torque its line starts from).

    ``no_load_speed`` (rad/s) and ``stall_torque`` (N m, default: the torque limit) declare
    the motor envelope instead of the speed limit (the module's docstring): the motor's
    no-load speed and stall torque at the joint; the torque limit is its peak (current
    limit), needed on every joint with a finite no-load speed."""

    torque_limit: tuple[float, ...] | float | str = math.inf
    rate_limit: tuple[float, ...] | float = math.inf
    lag: tuple[float, ...] | float = 0.0
    joints: int = 3
    speed_limit: tuple[float, ...] | float | str = math.inf
    no_load_speed: tuple[float, ...] | float = math.inf
    stall_torque: tuple[float, ...] | float | None = None

    def __post_init__(self) -> None:
        n = self.joints
        lim = _named("actuator.torque_limit", self.torque_limit, n, PUMA560_PEAK_TORQUE,
                     "", "the PUMA's peak torques", "effort")
        object.__setattr__(self, "torque_limit", per_joint(
            "actuator.torque_limit", lim, _positive_or_inf, n=n))
        object.__setattr__(self, "rate_limit", per_joint(
            "actuator.rate_limit", self.rate_limit, _positive_or_inf, n=n))

        def lag_check(key, v):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ParameterError(key, "must be a finite number >= 0 (s)", v)
            return float(v)
        object.__setattr__(self, "lag", per_joint("actuator.lag", self.lag, lag_check, n=n))
        v = _named("actuator.speed_limit", self.speed_limit, n, PUMA560_SPEED_LIMIT,
                   " (rad/s)", "the PUMA's quoted speeds", "velocity")
        v = per_joint("actuator.speed_limit", v, _positive_or_inf, n=n)
        object.__setattr__(self, "speed_limit", v)
        for i, (w, lim) in enumerate(zip(v, self.torque_limit)):
            if math.isfinite(w) and not math.isfinite(lim):
                raise ParameterError("actuator.speed_limit", f"joint {i + 1}: needs a "
                                     "finite actuator.torque_limit (the stall torque its "
                                     "torque-speed line starts from)", list(v))
        w0 = per_joint("actuator.no_load_speed", self.no_load_speed, _positive_or_inf, n=n)
        object.__setattr__(self, "no_load_speed", w0)
        on = [math.isfinite(x) for x in w0]
        if self.stall_torque is not None and not any(on):
            raise ParameterError("actuator.stall_torque", "needs actuator.no_load_speed "
                                 "(the motor envelope it belongs to)", self.stall_torque)
        ts = per_joint("actuator.stall_torque", self.torque_limit if self.stall_torque is None
                       else self.stall_torque, _positive_or_inf, n=n)
        object.__setattr__(self, "stall_torque", ts)
        if any(on):
            if any(math.isfinite(x) for x in v):
                raise ParameterError("actuator.no_load_speed", "give a speed_limit (the "
                                     "torque-speed line held over the sample) or the motor "
                                     "envelope (no_load_speed, stall_torque), not both",
                                     list(w0))
            for i, (o, lim, t) in enumerate(zip(on, self.torque_limit, ts)):
                if o and not (math.isfinite(lim) and math.isfinite(t)):
                    raise ParameterError("actuator.no_load_speed", f"joint {i + 1}: needs "
                                         "a finite actuator.torque_limit (the motor's peak) "
                                         "and stall_torque", list(w0))

    def mode(self) -> int:
        """Which stages are present (bits SAT, RATE, LAG)."""
        m = 0
        if any(math.isfinite(x) for x in self.torque_limit):
            m |= SAT
        if any(math.isfinite(x) for x in self.rate_limit):
            m |= RATE
        if any(x > 0 for x in self.lag):
            m |= LAG
        if any(math.isfinite(x) for x in self.speed_limit):
            m |= SPEED
        if any(math.isfinite(x) for x in self.no_load_speed):
            m |= ENVELOPE
        return m

    def envelope(self) -> np.ndarray:
        """The motor envelope as the plant reads it: ``(T_s per joint, T_s / w0 per
        joint)``, its bounds at speed ``w`` being ``-T_s - (T_s / w0) w`` and ``T_s - (T_s /
        w0) w`` (a joint without one: an infinite stall torque and slope 0, bounds it never
        reaches), or an empty array when no joint has one."""
        if not self.mode() & ENVELOPE:
            return np.zeros(0)
        on = [math.isfinite(w) for w in self.no_load_speed]
        ts = [t if o else math.inf for t, o in zip(self.stall_torque, on)]
        b = [t / w if o else 0.0 for t, w, o in zip(self.stall_torque, self.no_load_speed, on)]
        return np.array([*ts, *b], dtype=np.float64)

    def arrays(self, dt: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(mode, limit, max change per sample, lag factor 1 - exp(-dt/T), speed
        limit)``."""
        lim = np.array(self.torque_limit)
        step = np.array(self.rate_limit) * dt
        alpha = np.array([1.0 - math.exp(-dt / T) if T > 0 else 1.0 for T in self.lag])
        return self.mode(), lim, step, alpha, np.array(self.speed_limit)
