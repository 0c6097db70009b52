"""The one-dimensional definitions behind the metrics (spec §5; the rules are in
:mod:`ltsmc.records.metrics`' docstring): crossings, python-control's ``step_info``, total
variation, the periodogram above the cut-off, sign changes and the reaching time, each on
one signal."""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

__all__ = ["rise_time", "overshoot_pct", "settling_time", "total_variation_rate",
           "high_frequency_power", "sign_change_rate", "HF_CUTOFF_HZ", "SETTLING_BAND"]

Array = NDArray[np.float64]
HF_CUTOFF_HZ = 10.0
SETTLING_BAND = 0.02


# --------------------------------------------------------------------- 1-D definitions
def _first_crossing(t: Array, y: Array, level: float) -> float:
    """Interpolated first time y reaches ``level`` from below (y, level already signed)."""
    idx = np.flatnonzero(y >= level)
    if idx.size == 0:
        return np.nan
    k = int(idx[0])
    if k == 0 or y[k] == level:
        return float(t[k])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (level - y0) * (t[k] - t[k - 1]) / (y1 - y0))


def rise_time(t: Array, y: Array, y0: float, yf: float, lo: float = 0.1, hi: float = 0.9
              ) -> float:
    """10-90 % rise time of ``y`` stepping from ``y0`` to ``yf`` (interpolated)."""
    dy = yf - y0
    if dy == 0:
        return np.nan
    z = (y - y0) / dy
    return _first_crossing(t, z, hi) - _first_crossing(t, z, lo)


def _step_info(t: Array, y: Array, y0: float, yf: float) -> dict[str, float] | None:
    """python-control's ``step_info`` on the response shifted to start at 0, with the
    commanded final value passed explicitly (it assumes a start at 0, ignores a final
    value of 0 and returns absolute times, so ``t`` must already start at the step)."""
    dy = yf - y0
    if dy == 0:
        return None
    if not np.any(np.sign(dy) * (y - y0) >= 0.9 * abs(dy)):
        # step_info raises IndexError when the response never reaches 90 % of the step;
        # such a response has not settled and has not overshot
        return {"Overshoot": 0.0, "SettlingTime": np.nan}
    with warnings.catch_warnings():  # python-control may warn about optional backends
        warnings.simplefilter("ignore")
        import control
    return control.step_info(y - y0, t, yfinal=dy, SettlingTimeThreshold=SETTLING_BAND)


def overshoot_pct(y: Array, y0: float, yf: float, t: Array | None = None) -> float:
    """Percent overshoot beyond ``yf`` relative to the step size (python-control)."""
    info = _step_info(np.arange(y.size, dtype=float) if t is None else t, y, y0, yf)
    return np.nan if info is None else float(info["Overshoot"])


def settling_time(t: Array, y: Array, y0: float, yf: float) -> float:
    """Time of the first sample after the last one with ``|y - yf| >= 2 %`` of the step
    (python-control's definition; ``t`` starts at the step; NaN if never settled)."""
    info = _step_info(t, y, y0, yf)
    return np.nan if info is None else float(info["SettlingTime"]) - float(t[0])


def total_variation_rate(t: Array, u: Array) -> float:
    """``sum |diff u| / (t[-1] - t[0])``."""
    span = t[-1] - t[0]
    return float(np.sum(np.abs(np.diff(u))) / span) if span > 0 else np.nan


def high_frequency_power(t: Array, u: Array, cutoff: float = HF_CUTOFF_HZ) -> float:
    """Mean-square content of ``u`` above ``cutoff`` Hz (one-sided periodogram, mean removed).

    By Parseval, summing the periodogram over all frequencies gives the variance of u.
    """
    if t.size < 4:
        return np.nan
    from scipy.signal import periodogram
    fs = 1.0 / (t[1] - t[0])
    f, pxx = periodogram(u, fs=fs, detrend="constant", scaling="density")
    return float(np.sum(pxx[f > cutoff]) * (f[1] - f[0]))


def sign_change_rate(t: Array, s: Array) -> float:
    """Strict sign changes of ``s`` per second."""
    span = t[-1] - t[0]
    if span <= 0:
        return np.nan
    sg = np.sign(s)
    sg = sg[sg != 0]
    return float(np.count_nonzero(sg[1:] != sg[:-1]) / span)


def _reaching_time(t: Array, s: Array, phi: float | None) -> float:
    if phi is not None:
        idx = np.flatnonzero(np.abs(s) <= phi)
        return float(t[idx[0]]) if idx.size else np.nan
    sg = np.sign(s)
    idx = np.flatnonzero((sg[1:] != sg[:-1]) | (sg[1:] == 0))
    return float(t[idx[0] + 1]) if idx.size else np.nan
