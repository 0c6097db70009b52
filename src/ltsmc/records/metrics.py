"""Step-response, error, chattering and reaching metrics (spec §5), batch-aware.

Every metric is computed per run and joint on the response *after the step*: the step
time of a joint is the first recorded time at which its reference differs from its
initial value, and times are measured from it.  Definitions:

* ``rise_time``: from 10 % to 90 % of the step, each crossing linearly interpolated
  between samples (NaN if the response never reaches 90 %).
* ``overshoot_pct``: ``100 max(0, max(sgn (q - q_f))) / |q_f - q_0|`` with
  ``sgn = sign(q_f - q_0)``, and
* ``settling_time``: time of the first sample after the last sample outside the 2 % band
  ``|q - q_f| >= 0.02 |q_f - q_0|`` (0 if never outside, NaN if still outside at the end),
  both from python-control's ``step_info``, whose definitions these are, called on the
  response shifted to start at 0 with the commanded final value (its pitfalls: it assumes
  a start at 0, returns absolute times, ignores a final value of 0 and raises when the
  response never reaches 90 % of the step).
* ``steady_state_error`` / ``rms_ss``: mean ``|e|`` / RMS e over the last 1 s
  (samples with ``t >= t_end - 1 s``); ``final_error`` = ``|e(t_end)|``;
  ``rms_full``: RMS e over the whole post-step window.
* Chattering, on the controller's torque (never on tau + d), post-step window:
  ``tv_per_s`` = ``sum |d tau|`` / window length; ``hf_power`` = mean-square content of tau
  above 10 Hz (periodogram, mean removed); ``switch_rate`` = sign changes of S per second.
* ``effort_rms``: RMS controller torque over the post-step window.
* ``iae`` = ``dt sum |e|`` and ``itae`` = ``dt sum (t - t_step) |e|`` over the post-step
  window (left Riemann sums over the samples); ``peak_torque`` = ``max |tau|`` of the applied
  torque over the post-step window; ``peak_speed`` = ``max |qd|`` of the joint over the
  post-step window; ``saturation_fraction`` = share of post-step samples at
  which the command asks for at least the torque limit, ``|tau_cmd| >= limit`` (0 without a
  limit).
* ``reaching_time``: first time ``|S| <= phi`` (boundary-layer laws) or S changes sign
  (sign switching); ``reaching_bound`` = ``|S(t_step)| / eta(t_step)`` with eta the guaranteed
  reaching rate the controller records (K / M^_ii in torque units).

Quantities that do not exist (a joint that never rises, a law without S) are NaN.
"""

from __future__ import annotations

import warnings
from dataclasses import field, make_dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .metric_defs import (HF_CUTOFF_HZ, SETTLING_BAND, high_frequency_power, overshoot_pct,
                          rise_time, settling_time, sign_change_rate, total_variation_rate)
from .metric_registry import METRICS, Window

__all__ = ["StepMetrics", "compute_metrics", "metrics_from_samples", "METRIC_UNITS",
           "METRIC_DESCRIPTIONS", "rise_time", "overshoot_pct", "settling_time",
           "total_variation_rate", "high_frequency_power", "sign_change_rate", "METRIC_FIELDS",
           "HF_CUTOFF_HZ", "SETTLING_BAND"]

Array = NDArray[np.float64]


class Recorded(Protocol):
    """What the metrics read of a recorded batch: a :class:`ltsmc.records.trajectory.Trajectory`
    (named by its fields, so that the metrics need not import the recording module, which
    itself builds :class:`StepMetrics`)."""

    t: Array
    q: Array
    qd: Array
    q_ref: Array
    tau: Array
    diagnostics: dict[str, Array]
    info: dict[str, Any]
    control_dt: float
    metrics: Any

    @property
    def batch(self) -> int: ...


TAU_CHUNK = 64         # runs whose full-rate torque is held at once for the spectra
LAST_WINDOW_S = 1.0


# ------------------------------------------------------------------------ dataclass
class _Metrics:
    """Methods of :class:`StepMetrics` (its fields come from the metric registry)."""

    def records(self, **extra: Any) -> list[dict[str, Any]]:
        """One flat record per (run, joint), with ``extra`` keys first."""
        out = []
        n_runs, n_joints = getattr(self, METRIC_FIELDS[0]).shape
        for b in range(n_runs):
            for j in range(n_joints):
                rec = dict(extra)
                rec.update({"run": b, "joint": j + 1})
                rec.update({name: float(getattr(self, name)[b, j]) for name in METRIC_FIELDS})
                out.append(rec)
        return out

    def mean_over_runs(self) -> dict[str, Array]:
        """Per-joint mean over runs of each metric (NaN runs ignored; all-NaN stays NaN)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return {name: np.nanmean(getattr(self, name), axis=0) for name in METRIC_FIELDS}

    @classmethod
    def concatenate(cls, parts: list) -> Any:
        """Metrics of consecutive batches as one batch."""
        kw = {name: np.concatenate([getattr(p, name) for p in parts]) for name in METRIC_FIELDS}
        if all(p.failed is not None for p in parts):
            kw["failed"] = np.concatenate([p.failed for p in parts])
        return cls(**kw)


#: every metric's name, in the registry's order (:data:`ltsmc.records.metric_registry.METRICS`)
METRIC_FIELDS: tuple[str, ...] = tuple(m.name for m in METRICS)

StepMetrics = make_dataclass(
    "StepMetrics", [(name, "Array") for name in METRIC_FIELDS]
    + [("failed", "NDArray[np.int64] | None", field(default=None, compare=False))],
    bases=(_Metrics,))
StepMetrics.__module__ = __name__
StepMetrics.__doc__ = (
    "Metrics of a batch: one field per metric of the registry (:data:`METRIC_FIELDS`), "
    "each an array of shape ``(B, n)`` (run, joint), and ``failed`` ``(B, 2)``: the sample "
    "index and joint (0-based) where a run diverged, -1 if it did not (set by "
    ":func:`ltsmc.simulate_metrics`; the metrics of such a run are NaN).")

#: Unit of every metric (written into metrics.json and the metrics.csv headers).
METRIC_UNITS: dict[str, str] = {m.name: m.unit for m in METRICS}
#: One line per metric: what it measures (the module docstring has the exact rules).
METRIC_DESCRIPTIONS: dict[str, str] = {m.name: m.description for m in METRICS}


def csv_header(name: str) -> str:
    """``"rise_time [s]"``: a metric's CSV column name with its unit."""
    return f"{name} [{METRIC_UNITS[name]}]" if name in METRIC_UNITS else name


def _torque_limit(info: dict) -> tuple[float, ...] | None:
    """The actuator's torque limit recorded in a trajectory's info (None: no limit)."""
    lim = info.get("actuator", {}).get("torque_limit")
    if lim is None or not any(np.isfinite(lim)):
        return None
    return tuple(float(x) for x in lim)


def boundary_layer_rows(controller, G: Array | None = None) -> NDArray[np.float64] | None:
    """The boundary layer of the reaching time, one row per run ``(B, n)``, or one row
    for all ``(1, n)``; None for sign switching.  With ``G`` (each run's gains, the rows
    of a tuning batch) each run's own ``phi`` is read from its gains row."""
    phi = controller.boundary_layer()
    if phi is None:
        return None
    layout = controller.gains_layout()
    if G is None or G.shape[0] <= 1 or "phi" not in layout:   # (a law whose phi is no gain)
        return np.asarray(phi, dtype=np.float64)[None, :]
    off, width = layout["phi"]
    return np.ascontiguousarray(G[:, off:off + width], dtype=np.float64)


def _phi_rows(info: dict) -> NDArray[np.float64] | None:
    """A trajectory's boundary layers per run (``info["boundary_layer"]``, set when the
    runs have their own gains), else the one its simulator recorded for the law
    (``info["reaching_layer"]``, the controller's ``boundary_layer()``), as rows; None
    (the sign-change rule) when neither is recorded."""
    rows = info.get("boundary_layer")
    if rows is None:
        rows = info.get("reaching_layer")
        rows = None if rows is None else [rows]
    return None if rows is None else np.asarray(rows, dtype=np.float64)


def compute_metrics(traj: Recorded) -> StepMetrics:
    """All metrics of a batch (see module docstring for definitions).

    The metrics the simulator computed from full-rate samples (``traj.metrics``) when it
    has them, else :func:`metrics_from_samples` on the recorded rows."""
    if getattr(traj, "metrics", None) is not None:
        return traj.metrics
    return metrics_from_samples(traj)


def step_levels(ref: Array, last: Array) -> tuple[int, float, float]:
    """``(k0, y0, dy)`` of one joint's reference: the first sample that differs from the
    start, the start level and the step size.  ``dy = 0`` (no step metrics) when the
    reference never moves, or is not at rest over the settled window ``last`` (a sine is
    not a step: its rise and overshoot do not exist), or moves back to where it began."""
    moved = np.flatnonzero(ref != ref[0])
    k0 = int(moved[0]) if moved.size else 0
    y0, yf = float(ref[0]), float(ref[-1])
    dy = yf - y0
    at_rest = bool(np.all(ref[last] == yf))
    if not moved.size or not at_rest or abs(dy) <= 1e-9 * max(1.0, abs(y0), abs(yf)):
        dy = 0.0
    return k0, y0, dy


def metrics_from_samples(traj: Recorded, batched_spectra: bool = False) -> StepMetrics:
    """All metrics from the recorded samples, one run and joint at a time: each metric's
    ``samples`` definition (:data:`ltsmc.records.metric_registry.METRICS`, with scipy's
    ``periodogram`` and python-control's ``step_info``) on a :class:`Window` of the run,
    the readable definition against which the in-loop accumulation of the fast engine is
    tested.  On a thinned record the metrics are those of the thinned signal.
    ``batched_spectra``: ``hf_power`` from one batched FFT per joint
    (:func:`hf_power_rows`, the fast engine's; equal to the per-run periodogram to
    rounding, tested) instead of one periodogram per run."""
    t = traj.t
    n_runs = traj.batch
    n_joints = traj.q.shape[2]
    out = {name: np.full((n_runs, n_joints), np.nan) for name in METRIC_FIELDS}
    e = traj.q_ref - traj.q
    s_all = traj.diagnostics.get("S")
    eta_all = traj.diagnostics.get("eta")
    phi = _phi_rows(traj.info)
    last = t >= t[-1] - LAST_WINDOW_S - 1e-9 * traj.control_dt
    limit = _torque_limit(traj.info)
    cmd = traj.diagnostics.get("tau_cmd", traj.tau)
    if batched_spectra:
        ks = np.array([step_levels(traj.q_ref[0, :, j], last)[0] for j in range(n_joints)],
                      dtype=np.int64)
        out["hf_power"][:] = hf_power_rows(traj.tau, t, ks)
    for j in range(n_joints):
        k0, y0, dy = step_levels(traj.q_ref[0, :, j], last)
        tw = t[k0:] - t[k0]
        wanted = [m for m in METRICS if (m.group != "step" or dy != 0.0)
                  and (m.group != "sliding" or s_all is not None)
                  and (not m.needs_eta or eta_all is not None)
                  and not (batched_spectra and m.group == "spectral")]
        for b in range(n_runs):
            w = Window(t=tw, y=traj.q[b, k0:, j], y0=y0, yf=y0 + dy, dy=dy, e=e[b, k0:, j],
                       e_last=e[b, last, j], e_end=e[b, -1, j], u=traj.tau[b, k0:, j],
                       v=traj.qd[b, k0:, j],
                       cmd=cmd[b, k0:, j], limit=None if limit is None else limit[j],
                       s=None if s_all is None else s_all[b, k0:, j],
                       eta0=None if eta_all is None else eta_all[b, k0, j],
                       phi=None if phi is None else phi[b if phi.shape[0] > 1 else 0, j],
                       dt=traj.control_dt)
            for m in wanted:
                out[m.name][b, j] = m.samples(w)
    return StepMetrics(**out)


def hf_power_rows(u: Array, t_all: Array, mk: NDArray[np.int64],
                  cutoff: float = HF_CUTOFF_HZ) -> Array:
    """:func:`high_frequency_power` of every run at once: ``u (B, n, joints)`` full-rate
    torque, each joint's window starting at sample ``mk[j]``; one batched real FFT per
    joint (scipy.fft, as scipy's ``periodogram``; it releases the GIL, so chunks overlap)."""
    out = np.full((u.shape[0], u.shape[2]), np.nan)
    for j in range(u.shape[2]):
        tw = t_all[mk[j]:] - t_all[mk[j]]
        # each run's mean and sum are taken over its own contiguous 1-D row, so a run's
        # value does not depend on the batch it was simulated in (numpy's 2-D reductions
        # may change their summation order with the number of rows)
        x = np.array(u[:, mk[j]:, j], order="C")  # a copy: centred in place below
        n = x.shape[1]
        if n < 4 or x.shape[0] == 0:
            continue
        from scipy import fft as sfft   # scipy's FFT, as scipy's periodogram uses
        fs = 1.0 / (tw[1] - tw[0])
        f = sfft.rfftfreq(n, 1.0 / fs)
        high = f > cutoff
        with np.errstate(invalid="ignore", over="ignore"):  # diverged runs hold garbage
            x -= np.array([row.mean() for row in x])[:, None]
            spec = sfft.rfft(x, axis=1, workers=-1)   # rows in parallel, each the same
            pxx = (spec.real ** 2 + spec.imag ** 2) / (fs * n)
            pxx[:, 1:] *= 2.0
            if n % 2 == 0:
                pxx[:, -1] /= 2.0
            sel = np.ascontiguousarray(pxx[:, high])
            out[:, j] = np.array([row.sum() for row in sel]) * (f[1] - f[0])
    return out


def with_failures(m: StepMetrics, fail: NDArray[np.int64], control_dt: float) -> StepMetrics:
    """Set the metrics of diverged runs to NaN and record where they failed."""
    bad = fail[:, 0] >= 0
    for name in METRIC_FIELDS:
        getattr(m, name)[bad] = np.nan
    m.failed = fail.copy()
    return m
