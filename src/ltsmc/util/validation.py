"""Small validation helpers shared by parameter dataclasses and scenario files.

Every check raises :class:`ParameterError`, which names the offending field, says what
is wrong and shows the value received.  The scenario layer prefixes the TOML section so
that a user sees ``error: controller.phi: must be > 0 (got -0.1)``.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ParameterError", "per_joint", "positive", "nonneg", "finite", "choice", "positive_int",
           "between"]


class ParameterError(ValueError):
    """A parameter is out of its allowed range.

    Parameters
    ----------
    key
        Dotted name of the parameter (``"phi"``, ``"controller.phi"``).
    problem
        What is wrong, phrased as the rule (``"must be > 0"``).
    value
        The value that was received.
    """

    def __init__(self, key: str, problem: str, value: Any = None, *, show_value: bool = True):
        self.key = key
        self.problem = problem
        self.value = value
        self.show_value = show_value
        super().__init__(str(self))

    def __str__(self) -> str:
        got = f" (got {_fmt(self.value)})" if self.show_value else ""
        return f"{self.key}: {self.problem}{got}"

    def __reduce__(self):
        # pickled as its fields, not its message: an error raised in a study's worker
        # process reaches the parent as itself (rebuilt from the message alone, unpickling
        # failed, and the pool reported only BrokenProcessPool)
        return rebuild_error, (type(self), self.args, dict(vars(self)))

    def prefixed(self, prefix: str) -> "ParameterError":
        """The same error with ``prefix.`` in front of the key."""
        key = f"{prefix}.{self.key}" if prefix else self.key
        return ParameterError(key, self.problem, self.value, show_value=self.show_value)


def rebuild_error(cls: type, args: tuple, state: dict) -> BaseException:
    """An exception of ``cls`` with ``args`` and attributes ``state``, without calling its
    ``__init__`` (the unpickling half of ``__reduce__`` of ltsmc's errors, whose
    ``__init__`` takes other arguments than their message)."""
    err = cls.__new__(cls)
    err.args = args
    err.__dict__.update(state)
    return err


def _fmt(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, np.ndarray):
        return _fmt(value.tolist())
    return str(value)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def finite(key: str, value: Any) -> float:
    """A finite real number, returned as ``float``."""
    if not _is_number(value):
        raise ParameterError(key, "must be a number", value)
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(key, "must be finite", value)
    return v


def positive(key: str, value: Any) -> float:
    """A finite number > 0."""
    v = finite(key, value)
    if not v > 0:
        raise ParameterError(key, "must be > 0", value)
    return v


def nonneg(key: str, value: Any) -> float:
    """A finite number >= 0."""
    v = finite(key, value)
    if v < 0:
        raise ParameterError(key, "must be >= 0", value)
    return v


def between(lo: float, hi: float):
    """A check (as :func:`positive`) for a finite number in the open interval ``(lo, hi)``
    (``hi`` may be ``math.inf``): an exponent's range, say."""
    def check(key: str, value: Any) -> float:
        v = finite(key, value)
        if not lo < v < hi:
            upper = "inf" if math.isinf(hi) else f"{hi:g}"
            raise ParameterError(key, f"must be in the open interval ({lo:g}, {upper})", value)
        return v
    return check


#: the longest delay, in control samples, a sensor or a law's prediction may have
MAX_DELAY = 1000


def whole_samples(key: str, value: Any, note: str = "") -> int:
    """A delay in whole control samples, 0 to :data:`MAX_DELAY` (booleans, non-finite
    and fractional numbers are refused, naming ``key``; ``note`` ends the message)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer)) \
            or not math.isfinite(value) or value != int(value) \
            or not 0 <= value <= MAX_DELAY:
        raise ParameterError(key, f"must be a whole number of samples, 0 to {MAX_DELAY}"
                             + note, value)
    return int(value)


def positive_int(key: str, value: Any, minimum: int = 1) -> int:
    """An integer >= ``minimum`` (booleans and floats are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(key, f"must be an integer >= {minimum}", value)
    if value < minimum:
        raise ParameterError(key, f"must be an integer >= {minimum}", value)
    return int(value)


def choice(key: str, value: Any, allowed: Sequence[str]) -> str:
    """One of the ``allowed`` strings."""
    if not isinstance(value, str) or value not in allowed:
        opts = " | ".join(f'"{a}"' for a in allowed)
        raise ParameterError(key, f"must be one of {opts}", value)
    return value


def per_joint(key: str, value: Any, check=finite, n: int = 3) -> tuple[float, ...]:
    """A scalar (applied to every joint) or a list of ``n`` numbers, each passing ``check``."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ParameterError(key, f"must be a number or a list of n = {n} numbers (one per "
                                 "joint)", value)
        out = []
        for v in value:
            try:
                out.append(check(key, v))
            except ParameterError as err:
                raise ParameterError(key, err.problem + " for every joint", value) from None
        return tuple(out)
    v = check(key, value)
    return (v,) * n


def read_toml(path: str | Path, key: str, decode_key: str | None = None) -> dict[str, Any]:
    """The table of a TOML file, or one line: ``key: cannot read file ...`` when it cannot
    be read, ``decode_key`` (default ``key``): ``... is not valid TOML`` when it does not
    parse."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ParameterError(key, f"cannot read file {str(path)!r}: {err.strerror}",
                             show_value=False) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(decode_key or key, f"{path.name} is not valid TOML: {err}",
                             show_value=False) from None
