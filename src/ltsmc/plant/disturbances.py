"""External disturbance torques added to the plant input (never seen by the controller).

A disturbance produces, per run, a sequence of held values: value ``j`` applies over
``[j * sample_time, (j + 1) * sample_time)``.  Random generators are arguments: no global
random state is used anywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..util.validation import ParameterError, nonneg, per_joint, positive

__all__ = ["Disturbance", "NoDisturbance", "BandLimitedWhiteNoise", "SinusoidalDisturbance",
           "MeasurementNoise", "hold_ratio"]


@runtime_checkable
class Disturbance(Protocol):
    """A piecewise-constant disturbance on a grid that is a multiple of the control sample."""

    def sample_time(self, control_dt: float) -> float:
        """Hold interval (s) of the disturbance values."""
        ...

    def values(self, rng: np.random.Generator, n: int, hold: float, joints: int = 3
               ) -> NDArray[np.float64]:
        """``n`` held values, shape ``(n, joints)``, N m; value j covers ``[j hold, (j+1)
        hold)``."""
        ...


def hold_ratio(sample_time: float, control_dt: float, key: str = "disturbance.sample_time"
               ) -> int:
    """Number of control samples per disturbance sample; error if not a positive integer."""
    r = sample_time / control_dt
    n = round(r)
    if n < 1 or abs(r - n) > 1e-9 * max(1.0, r):
        raise ParameterError(key, f"must be a positive multiple of simulation.control_dt "
                             f"= {control_dt:g} s", sample_time)
    return int(n)


@dataclass(frozen=True)
class NoDisturbance:
    """Zero disturbance."""

    def sample_time(self, control_dt: float) -> float:
        return control_dt

    def values(self, rng: np.random.Generator, n: int, hold: float, joints: int = 3
               ) -> NDArray[np.float64]:
        return np.zeros((n, joints))


@dataclass(frozen=True)
class BandLimitedWhiteNoise:
    """Simulink's Band-Limited White Noise block, one independent channel per joint.

    Every ``sample_time`` seconds a new value ``N(0, sigma^2)`` is drawn and held, with
    ``sigma^2 = noise_power / sample_time``.  Give either ``rms`` (= sigma, N m) or
    ``noise_power`` (N^2 m^2 s), not both.  The paper's 40 % disturbance is
    ``rms = 0.4 * 5 = 2`` N m at ``sample_time = 0.1`` s, i.e. ``noise_power = 0.4``.
    """

    rms: float | None = None
    noise_power: float | None = None
    hold: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "hold", positive("sample_time", self.hold))
        if self.rms is not None and self.noise_power is not None:
            raise ParameterError("noise_power", "give rms or noise_power, not both",
                                 self.noise_power)
        if self.rms is None and self.noise_power is None:
            object.__setattr__(self, "rms", 2.0)
        if self.rms is not None:
            r = float(self.rms)
            if not math.isfinite(r) or r < 0:
                raise ParameterError("rms", "must be >= 0 and finite", self.rms)
            object.__setattr__(self, "rms", r)
            object.__setattr__(self, "noise_power", r * r * self.hold)
        else:
            p = float(self.noise_power)
            if not math.isfinite(p) or p < 0:
                raise ParameterError("noise_power", "must be >= 0 and finite", self.noise_power)
            object.__setattr__(self, "noise_power", p)
            object.__setattr__(self, "rms", math.sqrt(p / self.hold))

    @property
    def sigma(self) -> float:
        """Standard deviation of each held value, N m."""
        return float(self.rms)

    def sample_time(self, control_dt: float) -> float:
        return self.hold

    def values(self, rng: np.random.Generator, n: int, hold: float, joints: int = 3
               ) -> NDArray[np.float64]:
        return self.sigma * rng.standard_normal((n, joints))


@dataclass(frozen=True)
class SinusoidalDisturbance:
    """A smooth, deterministic torque ``amplitude sin(2 pi frequency t + phase)`` per joint,
    sampled at every control instant and held over the sample (a test signal with a
    bounded derivative, e.g. for super-twisting)."""

    amplitude: tuple[float, float, float] = (1.0, 1.0, 1.0)
    frequency: tuple[float, float, float] = (0.5, 0.5, 0.5)
    phase: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        # as many joints as the amplitude lists (3, the paper's PUMA, for one number)
        n = len(self.amplitude) if isinstance(self.amplitude, (list, tuple)) else 3
        object.__setattr__(self, "amplitude", per_joint("amplitude", self.amplitude, nonneg,
                                                        n=n))
        object.__setattr__(self, "frequency", per_joint("frequency", self.frequency, positive,
                                                        n=n))
        object.__setattr__(self, "phase", per_joint("phase", self.phase, n=n))

    def sample_time(self, control_dt: float) -> float:
        return control_dt

    def values(self, rng: np.random.Generator, n: int, hold: float, joints: int = 3
               ) -> NDArray[np.float64]:
        if joints != len(self.amplitude):
            raise ParameterError("disturbance.amplitude", f"must have n = {joints} entries "
                                 "(the arm's joints)", list(self.amplitude))
        t = (np.arange(n) * hold)[:, None]
        return np.asarray(self.amplitude) * np.sin(2 * np.pi * np.asarray(self.frequency) * t
                                                   + np.asarray(self.phase))


@dataclass(frozen=True)
class MeasurementNoise:
    """White Gaussian noise on the measured position (rad) and velocity (rad/s), a new
    independent value per joint at every control sample; the plant is unaffected, the
    controller sees ``q + n_q`` and ``qd + n_qd``.  ``q_std``, ``qd_std``: a number for
    every joint or one per joint of the ``joints``-joint arm."""

    q_std: tuple[float, ...] | float = 0.0
    qd_std: tuple[float, ...] | float = 0.0
    joints: int = 3

    def __post_init__(self) -> None:
        n = self.joints
        object.__setattr__(self, "q_std", per_joint("q_std", self.q_std, nonneg, n=n))
        object.__setattr__(self, "qd_std", per_joint("qd_std", self.qd_std, nonneg, n=n))

    def values(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        """``n`` samples of (n_q, n_qd), shape ``(n, 2 joints)``."""
        return np.asarray([*self.q_std, *self.qd_std]) * rng.standard_normal(
            (n, 2 * self.joints))
