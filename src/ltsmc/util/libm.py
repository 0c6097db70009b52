"""The C library's ``pow``, ``exp`` and ``log`` element by element, for numpy arrays.

numpy computes ``power``, ``exp``, ``log`` (and ``tan``, ``expm1``, ``log1p``, the
hyperbolic and inverse trigonometric functions) with its own vectorised code on a CPU
with AVX-512 (numpy's ``X86_V4`` dispatch), and those results differ from the C
library's by an ulp on some inputs (measured on an AMD Zen 5 with numpy 2.4: about 5 % of
``x**3`` and ``exp(x)`` on random inputs; ``NPY_DISABLE_CPU_FEATURES="X86_V4
AVX512_ICL"`` makes them equal again).  The compiled engine calls the C library, and an
ulp matters: an 18-bit encoder turns one into a whole count (2.4e-5 rad).  So the numbers
ltsmc feeds its engines (a quintic reference, decoded tuning gains) and the reference
engine's fractional powers use these functions, which give the same bits on every
machine: the C library's, as numpy gives them where it has no vectorised variant.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["power", "exp", "log"]


def _pow(x: float, p: float) -> float:
    try:
        return math.pow(x, p)
    except OverflowError:                  # a diverging run: inf, as the compiled pow gives
        return math.inf


def _exp(x: float) -> float:
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


_POW = np.frompyfunc(_pow, 2, 1)
_EXP = np.frompyfunc(_exp, 1, 1)
_LOG = np.frompyfunc(math.log, 1, 1)


def power(x, p) -> np.ndarray:
    """``x ** p`` (``x >= 0``) by the C library's ``pow``, element by element (an
    overflow is inf, silently, as in the compiled engine)."""
    with np.errstate(over="ignore"):
        return np.asarray(_POW(x, p), dtype=np.float64)


def exp(x) -> np.ndarray:
    """``exp(x)`` by the C library, element by element (an overflow is inf, silently)."""
    with np.errstate(over="ignore"):
        return np.asarray(_EXP(x), dtype=np.float64)


def log(x) -> np.ndarray:
    """``log(x)`` (``x > 0``) by the C library, element by element."""
    return np.asarray(_LOG(x), dtype=np.float64)
