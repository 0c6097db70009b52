"""Reference trajectories with analytic derivatives.

Each reference maps times ``t`` (any shape) to ``(q_d, qd_d, qdd_d)``, each of shape
``t.shape + (3,)``.  Derivatives are analytic; nothing is differentiated numerically.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..util import libm
from ..util.validation import ParameterError, nonneg, per_joint, positive

__all__ = ["Reference", "Step", "Quintic", "Sine"]

Array = NDArray[np.float64]


@runtime_checkable
class Reference(Protocol):
    """What the simulator needs of a reference."""

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """Desired position, velocity and acceleration at times ``t``."""
        ...

    @property
    def amplitude(self) -> Array:
        """Size of the commanded motion per joint (used by normalised tuning laws)."""
        ...


def _t(t: ArrayLike) -> Array:
    return np.asarray(t, dtype=np.float64)[..., None]


@dataclass(frozen=True)
class Step:
    """A step from ``initial`` to ``final`` (rad, per joint) at ``time`` (s).

    ``q_d(t) = initial`` for ``t < time`` and ``final`` for ``t >= time``; the velocity and
    acceleration are zero everywhere (the jump itself is not differentiated).
    """

    initial: tuple[float, ...] = (0.0, 0.0, 0.0)
    final: tuple[float, ...] = (5.0, 5.0, 5.0)
    time: float = 1.0
    joints: int = field(default=3, repr=False)

    def __post_init__(self) -> None:
        n = _joints(self.joints)
        object.__setattr__(self, "initial", _per_joint(self, "initial", "initial", n=n))
        object.__setattr__(self, "final", _per_joint(self, "final", "final", n=n))
        object.__setattr__(self, "time", nonneg("time", self.time))

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        tt = _t(t)
        q = np.where(tt >= self.time, np.asarray(self.final), np.asarray(self.initial))
        z = np.zeros_like(q)
        return q, z, z.copy()

    @property
    def amplitude(self) -> Array:
        return np.abs(np.asarray(self.final) - np.asarray(self.initial))


@dataclass(frozen=True)
class Quintic:
    """Smooth point-to-point motion: a quintic with zero velocity and acceleration at both
    ends, from ``initial`` at ``time`` to ``final`` at ``time + duration``."""

    initial: tuple[float, ...] = (0.0, 0.0, 0.0)
    final: tuple[float, ...] = (5.0, 5.0, 5.0)
    time: float = 1.0
    duration: float = 1.0
    joints: int = field(default=3, repr=False)

    def __post_init__(self) -> None:
        n = _joints(self.joints)
        object.__setattr__(self, "initial", _per_joint(self, "initial", "initial", n=n))
        object.__setattr__(self, "final", _per_joint(self, "final", "final", n=n))
        object.__setattr__(self, "time", nonneg("time", self.time))
        object.__setattr__(self, "duration", positive("duration", self.duration))

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        tt = _t(t)
        T = self.duration
        s = np.clip((tt - self.time) / T, 0.0, 1.0)
        inside = (tt > self.time) & (tt < self.time + T)
        # s**3 by the C library's pow: numpy's own differs by an ulp on AVX-512 (util.libm)
        pos = libm.power(s, 3.0) * (10.0 - 15.0 * s + 6.0 * s**2)
        vel = np.where(inside, 30.0 * s**2 * (1.0 - s) ** 2 / T, 0.0)
        acc = np.where(inside, 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / T**2, 0.0)
        d = np.asarray(self.final) - np.asarray(self.initial)
        return np.asarray(self.initial) + d * pos, d * vel, d * acc

    @property
    def amplitude(self) -> Array:
        return np.abs(np.asarray(self.final) - np.asarray(self.initial))


@dataclass(frozen=True)
class Sine:
    """``q_d = offset + amplitude * sin(2 pi frequency t + phase)`` per joint."""

    offset: tuple[float, ...] = (0.0, 0.0, 0.0)
    amplitude_: tuple[float, ...] = (1.0, 1.0, 1.0)
    frequency: tuple[float, ...] = (0.5, 0.5, 0.5)
    phase: tuple[float, ...] = (0.0, 0.0, 0.0)
    joints: int = field(default=3, repr=False)

    def __post_init__(self) -> None:
        n = _joints(self.joints)
        object.__setattr__(self, "offset", _per_joint(self, "offset", "offset", n=n))
        object.__setattr__(self, "amplitude_", _per_joint(self, "amplitude", "amplitude_", n=n))
        object.__setattr__(self, "frequency", _per_joint(self, "frequency", "frequency",
                                                         positive, n=n))
        object.__setattr__(self, "phase", _per_joint(self, "phase", "phase", n=n))

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        tt = _t(t)
        w = 2.0 * np.pi * np.asarray(self.frequency)
        a = np.asarray(self.amplitude_)
        arg = w * tt + np.asarray(self.phase)
        return (np.asarray(self.offset) + a * np.sin(arg), a * w * np.cos(arg),
                -a * w * w * np.sin(arg))

    @property
    def amplitude(self) -> Array:
        return np.abs(np.asarray(self.amplitude_))


def _per_joint(ref, key: str, attr: str, check=None, n: int = 3) -> tuple[float, ...]:
    """``per_joint`` of a field; a default (the same on every joint) spreads to n joints."""
    value = getattr(ref, attr)
    default = next(f.default for f in fields(ref) if f.name == attr)
    if value is default and n != len(default):
        value = default[0]
    return per_joint(key, value, n=n) if check is None else per_joint(key, value, check, n=n)


def _joints(n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not n >= 1:
        raise ParameterError("joints", "must be an integer >= 1", n)
    return int(n)


def for_joints(ref: Reference, n: int) -> Reference:
    """``ref`` for an arm of ``n`` joints: a reference built for 3 joints whose per-joint
    values are the same on every joint is broadcast; one of the wrong size is an error
    naming the key and n."""
    if getattr(ref, "joints", n) == n or not hasattr(ref, "joints"):
        return ref
    changes = {}
    for f in fields(ref):
        v = getattr(ref, f.name)
        if isinstance(v, tuple):
            if len(set(v)) != 1:
                key = "amplitude" if f.name == "amplitude_" else f.name
                raise ParameterError(f"reference.{key}", f"must be a number or a list of "
                                     f"n = {n} numbers (the arm's joints)", list(v))
            changes[f.name] = (v[0],) * n
    return replace(ref, joints=n, **changes)


def check_reference(ref: object, n: int = 3) -> Reference:
    """Raise a clear error when ``ref`` does not behave as a reference for ``n`` joints."""
    if not isinstance(ref, Reference):
        raise ParameterError("reference", "must have evaluate(t) and amplitude", type(ref).__name__)
    q, qd, qdd = ref.evaluate(np.zeros(2))
    for name, a in (("q_d", q), ("qd_d", qd), ("qdd_d", qdd)):
        if np.shape(a) != (2, n):
            raise ParameterError(f"reference.{name}", f"must have shape t.shape + ({n},)",
                                 np.shape(a))
    return ref
