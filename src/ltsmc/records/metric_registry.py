"""Every metric, defined once: name, unit, description, its definition on the recorded
samples, and its accumulator for the compiled loop (spec §5).

A :class:`Metric` is the whole of a metric.  ``samples`` is the readable definition, on one
run and joint (a :class:`Window`: the samples after the joint's step, and the last second);
:func:`ltsmc.records.metrics.metrics_from_samples` evaluates it.  ``update`` and ``finish`` are the
same definition accumulated inside the compiled loop without recording the trajectory:
``update`` adds one sample of one lane to the metric's own accumulators, ``finish`` turns
the accumulators of a batch into values with the same floating-point formulas.
:mod:`ltsmc.engine.metrics_loop` writes the loop's ``accumulate`` from the *text* of every
metric's ``update`` (its body pasted into the lane loop of its group, the slot bases ``f``
and ``i`` replaced by the metric's numbers): called as functions, the updates cost 11 % of
the paper kernel's time (measured), so an ``update`` is a plain function in a file, with
exactly its group's parameter names (checked), and ``register_jitable`` so that it can also
be called on its own.  The two are tested equal, metric by metric, on every law
and every shipped arm (``tests/test_inloop_metrics.py``).

A metric's ``group`` says which samples its ``update`` sees, with which arguments:

* ``"last"``: every sample of the last-second window (before the step too),
  ``update(FA, IA, f, i, j, l, e)``;
* ``"step"``: post-step samples of a joint that steps (``dy != 0``; NaN otherwise),
  ``update(FA, IA, f, i, j, l, m, z, yy, dy, sgn)`` with ``z = (q - y0) / dy``, ``yy = q - y0``;
* ``"post"``: every post-step sample, ``update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim,
  sat_on, v)`` (``u`` applied torque, ``c`` command, ``lim`` the joint's torque limit, counted
  when ``sat_on``, ``v`` the joint's speed);
* ``"sliding"``: post-step samples of a law that records S (NaN otherwise),
  ``update(FA, IA, f, i, j, l, m, s, sg, eta, phi, use_phi)``;
* ``"spectral"``: no accumulator; the loop keeps the torque history
  (:func:`ltsmc.records.metrics.hf_power_rows`).

``FA[f + r, j, l]`` / ``IA[i + r, j, l]`` are the metric's ``r``-th float / int
accumulators of joint ``j``, lane ``l`` (``floats`` / ``ints`` give their start values);
``m`` is the sample index after the step.  ``finish(fa, ia, s)`` receives the batch's
``(B, len(floats))`` and ``(B, len(ints))`` accumulators of one joint and its :class:`Span`.

To add a metric, append one :class:`Metric` to :data:`METRICS`; the results dataclass, the
units and descriptions written into every output, both engines and the tests follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, NamedTuple

import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

from .metric_defs import (_reaching_time, _step_info, high_frequency_power, rise_time,
                          sign_change_rate, total_variation_rate)

__all__ = ["Metric", "Window", "Span", "METRICS", "GROUPS"]

Array = NDArray[np.float64]
JIT = dict(error_model="numpy")
GROUPS = ("last", "step", "post", "sliding", "spectral")


@dataclass(frozen=True)
class Metric:
    """One metric: see the module docstring."""

    name: str
    unit: str
    description: str
    group: str
    samples: Callable[["Window"], float]
    update: Callable | None = None
    finish: Callable[[Array, NDArray[np.int64], "Span"], Array] | None = None
    floats: tuple[float, ...] = ()
    ints: tuple[int, ...] = ()
    needs_eta: bool = False        # a "sliding" metric that also needs the reaching rate


class Window:
    """One run and joint's samples for the sample definitions: ``t`` from the step (0 at
    it), ``y`` the position, ``y0``/``yf``/``dy`` the step, ``e`` the error and ``u`` the
    applied torque after the step, ``v`` the joint speed after the step, ``cmd`` the command, ``e_last`` the error over the last
    second, ``e_end`` the last error, ``limit`` the joint's torque limit (None: none),
    ``s`` S after the step (None: no S), ``eta0`` the reaching rate at the step, ``phi``
    the boundary layer (None: sign switching), ``dt`` the sample interval."""

    def __init__(self, **kw) -> None:
        self.__dict__.update(kw)

    @cached_property
    def step_info(self) -> dict:
        """python-control's ``step_info`` of the response (``metric_defs._step_info``)."""
        return _step_info(self.t, self.y, self.y0, self.yf)


class Span(NamedTuple):
    """One joint's window for ``finish``: post-step times ``tw`` (from 0), ``n_post``
    post-step samples, ``n_last`` samples in the last second, ``span`` = ``tw[-1] -
    tw[0]``, ``dt`` the sample interval, ``dy`` the step (0: none)."""

    tw: Array
    n_post: int
    n_last: int
    span: float
    dt: float
    dy: float


# ------------------------------------------------------------------------ the step
@register_jitable(**JIT)
def _rise_update(FA, IA, f, i, j, l, m, z, yy, dy, sgn):
    # first crossings of 10 % and 90 % with the value before them; FA[f + 4] is z before
    ilo = IA[i, j, l]
    hit = (ilo < 0) and (z >= 0.1)
    IA[i, j, l] = m if hit else ilo
    FA[f, j, l] = FA[f + 4, j, l] if hit else FA[f, j, l]
    FA[f + 1, j, l] = z if hit else FA[f + 1, j, l]
    ihi = IA[i + 1, j, l]
    hit = (ihi < 0) and (z >= 0.9)
    IA[i + 1, j, l] = m if hit else ihi
    FA[f + 2, j, l] = FA[f + 4, j, l] if hit else FA[f + 2, j, l]
    FA[f + 3, j, l] = z if hit else FA[f + 3, j, l]
    FA[f + 4, j, l] = z


def _crossing_time(tw: Array, idx: NDArray[np.int64], z_prev: Array, z_at: Array,
                   level: float) -> Array:
    """``metric_defs._first_crossing`` from the accumulated index and the values around it."""
    out = np.full(idx.shape, np.nan)
    ok = idx >= 0
    k = np.where(ok, idx, 0)
    exact = ok & ((k == 0) | (z_at == level))
    out[exact] = tw[k[exact]]
    interp = ok & ~exact
    ki = k[interp]
    out[interp] = tw[ki - 1] + (level - z_prev[interp]) * (tw[ki] - tw[ki - 1]) / (
        z_at[interp] - z_prev[interp])
    return out


def _rise_finish(fa, ia, s):
    return (_crossing_time(s.tw, ia[:, 1], fa[:, 2], fa[:, 3], 0.9)
            - _crossing_time(s.tw, ia[:, 0], fa[:, 0], fa[:, 1], 0.1))


@register_jitable(**JIT)
def _overshoot_update(FA, IA, f, i, j, l, m, z, yy, dy, sgn):
    IA[i, j, l] = IA[i, j, l] | (sgn * yy >= 0.9 * abs(dy))      # 90 % reached
    FA[f, j, l] = max(FA[f, j, l], sgn * yy)                      # largest signed excursion


def _overshoot_finish(fa, ia, s):
    dy = s.dy
    dy_os = np.abs(fa[:, 0]) - abs(dy)
    os_ = np.where(dy_os > 0, np.abs(100.0 * dy_os / dy), 0.0)
    return np.where(ia[:, 0] > 0, os_, 0.0)


@register_jitable(**JIT)
def _settling_update(FA, IA, f, i, j, l, m, z, yy, dy, sgn):
    IA[i, j, l] = IA[i, j, l] | (sgn * yy >= 0.9 * abs(dy))      # 90 % reached
    out = abs(yy / dy - 1.0) >= 0.02
    IA[i + 1, j, l] = m if out else IA[i + 1, j, l]               # last sample outside


def _settling_finish(fa, ia, s):
    settled = ia[:, 1] + 1
    st = np.where(settled < s.tw.size, s.tw[np.minimum(settled, s.tw.size - 1)], np.nan)
    return np.where(ia[:, 0] > 0, st, np.nan)


# ------------------------------------------------------------------ the last second
@register_jitable(**JIT)
def _sum_abs_update(FA, IA, f, i, j, l, e):
    FA[f, j, l] += abs(e)


@register_jitable(**JIT)
def _sum_sq_update(FA, IA, f, i, j, l, e):
    FA[f, j, l] += e * e


# ------------------------------------------------------------------ after the step
@register_jitable(**JIT)
def _final_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    if k == n - 1:
        FA[f, j, l] = abs(e)


@register_jitable(**JIT)
def _e2_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    FA[f, j, l] += e * e


@register_jitable(**JIT)
def _iae_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    FA[f, j, l] += abs(e)


@register_jitable(**JIT)
def _itae_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    FA[f, j, l] += m * abs(e)


@register_jitable(**JIT)
def _peak_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    FA[f, j, l] = max(FA[f, j, l], abs(u))


@register_jitable(**JIT)
def _peak_speed_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    FA[f, j, l] = max(FA[f, j, l], abs(v))


@register_jitable(**JIT)
def _sat_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    IA[i, j, l] += sat_on and (abs(c) >= lim)


@register_jitable(**JIT)
def _u2_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    FA[f, j, l] += u * u


@register_jitable(**JIT)
def _tv_update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    du = abs(u - FA[f + 1, j, l])
    FA[f, j, l] += du if m > 0 else 0.0
    FA[f + 1, j, l] = u


# ------------------------------------------------------------------ the sliding variable
@register_jitable(**JIT)
def _switch_update(FA, IA, f, i, j, l, m, s, sg, eta, phi, use_phi):
    last_nz = FA[f, j, l]                  # the last nonzero sign of S
    IA[i, j, l] += (sg != 0.0) and (last_nz != 0.0) and (sg != last_nz)
    FA[f, j, l] = sg if sg != 0.0 else last_nz


@register_jitable(**JIT)
def _reach_update(FA, IA, f, i, j, l, m, s, sg, eta, phi, use_phi):
    reach = IA[i, j, l]
    if use_phi:
        hit = (reach < 0) and (abs(s) <= phi)
    else:
        sp = FA[f, j, l]
        hit = (reach < 0) and (m > 0) and ((sg != sp) or (sg == 0.0))
    IA[i, j, l] = m if hit else reach
    FA[f, j, l] = sg


@register_jitable(**JIT)
def _bound_update(FA, IA, f, i, j, l, m, s, sg, eta, phi, use_phi):
    if m == 0:
        FA[f, j, l] = s
        FA[f + 1, j, l] = eta


def _bound_finish(fa, ia, s):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(fa[:, 0]) / fa[:, 1]


def _rate(count: NDArray[np.int64], span: float) -> Array:
    return count / span if span > 0 else np.full(count.shape, np.nan)


def _saturation(w: Window) -> float:
    return 0.0 if w.limit is None else float(np.mean(np.abs(w.cmd) >= w.limit))


#: every metric, in the order of the results' fields and columns
METRICS: tuple[Metric, ...] = (
    Metric("rise_time", "s", "10-90 % rise time after the step", "step",
           lambda w: rise_time(w.t, w.y, w.y0, w.yf),
           _rise_update, _rise_finish, floats=(0.0,) * 5, ints=(-1, -1)),
    Metric("overshoot_pct", "%", "overshoot beyond the target, % of the step", "step",
           lambda w: w.step_info["Overshoot"],
           _overshoot_update, _overshoot_finish, floats=(-np.inf,), ints=(0,)),
    Metric("settling_time", "s", "time to stay within 2 % of the step", "step",
           lambda w: w.step_info["SettlingTime"],
           _settling_update, _settling_finish, ints=(0, -1)),
    Metric("steady_state_error", "rad", "mean |e| over the last 1 s", "last",
           lambda w: np.mean(np.abs(w.e_last)),
           _sum_abs_update, lambda fa, ia, s: fa[:, 0] / s.n_last, floats=(0.0,)),
    Metric("final_error", "rad", "|e| at the end", "post",
           lambda w: abs(w.e_end),
           _final_update, lambda fa, ia, s: fa[:, 0], floats=(0.0,)),
    Metric("rms_full", "rad",
           "RMS e over the whole post-step window (contains the step itself)", "post",
           lambda w: np.sqrt(np.mean(w.e ** 2)),
           _e2_update, lambda fa, ia, s: np.sqrt(fa[:, 0] / s.n_post), floats=(0.0,)),
    Metric("rms_ss", "rad", "RMS e over the last 1 s (settled)", "last",
           lambda w: np.sqrt(np.mean(w.e_last ** 2)),
           _sum_sq_update, lambda fa, ia, s: np.sqrt(fa[:, 0] / s.n_last), floats=(0.0,)),
    Metric("tv_per_s", "N m/s",
           "total variation of the controller torque per second (chattering)", "post",
           lambda w: total_variation_rate(w.t, w.u),
           _tv_update, lambda fa, ia, s: fa[:, 0] / s.span if s.span > 0 else
           np.full(fa.shape[0], np.nan), floats=(0.0, 0.0)),
    Metric("hf_power", "N^2 m^2", "mean-square controller torque above 10 Hz", "spectral",
           lambda w: high_frequency_power(w.t, w.u)),
    Metric("switch_rate", "1/s", "sign changes of S per second", "sliding",
           lambda w: sign_change_rate(w.t, w.s),
           _switch_update, lambda fa, ia, s: _rate(ia[:, 0], s.span), floats=(0.0,),
           ints=(0,)),
    Metric("effort_rms", "N m", "RMS controller torque", "post",
           lambda w: np.sqrt(np.mean(w.u ** 2)),
           _u2_update, lambda fa, ia, s: np.sqrt(fa[:, 0] / s.n_post), floats=(0.0,)),
    Metric("reaching_time", "s", "first time S reaches the boundary layer (or changes sign)",
           "sliding", lambda w: _reaching_time(w.t, w.s, w.phi),
           _reach_update, lambda fa, ia, s: np.where(ia[:, 0] >= 0,
                                                     s.tw[np.maximum(ia[:, 0], 0)], np.nan),
           floats=(0.0,), ints=(-1,)),
    Metric("reaching_bound", "s", "|S(t_step)| / guaranteed reaching rate", "sliding",
           lambda w: abs(w.s[0]) / w.eta0,
           _bound_update, _bound_finish, floats=(0.0, 0.0), needs_eta=True),
    Metric("iae", "rad s", "integral of |e| over the post-step window", "post",
           lambda w: w.dt * np.sum(np.abs(w.e)),
           _iae_update, lambda fa, ia, s: s.dt * fa[:, 0], floats=(0.0,)),
    Metric("itae", "rad s^2", "integral of (t - t_step) |e| over the post-step window",
           "post", lambda w: w.dt * w.dt * np.sum(np.arange(w.e.size) * np.abs(w.e)),
           _itae_update, lambda fa, ia, s: s.dt * s.dt * fa[:, 0], floats=(0.0,)),
    Metric("peak_torque", "N m", "largest applied torque |tau| after the step", "post",
           lambda w: np.max(np.abs(w.u)),
           _peak_update, lambda fa, ia, s: fa[:, 0], floats=(0.0,)),
    Metric("peak_speed", "rad/s", "largest joint speed |q̇| after the step", "post",
           lambda w: np.max(np.abs(w.v)),
           _peak_speed_update, lambda fa, ia, s: fa[:, 0], floats=(0.0,)),
    Metric("saturation_fraction", "1",
           "share of post-step samples with |tau_cmd| >= the torque limit", "post",
           _saturation, _sat_update, lambda fa, ia, s: ia[:, 0] / s.n_post, ints=(0,)),
)

assert len({m.name for m in METRICS}) == len(METRICS)
assert all(m.group in GROUPS for m in METRICS)
assert all((m.update is None) == (m.group == "spectral") for m in METRICS)
