"""The tuning desk's logic, apart from any web server: a scenario, the controls its law
declares, and one call that runs it with overrides and returns what the page draws.

Every request is ``overrides``, a table of dotted scenario keys (``{"controller.K": 20.0,
"disturbance.rms": 1.0, "simulation.batch": 16}``) applied to the base scenario with
:meth:`ltsmc.scenarios.scenario.Scenario.replace`, which validates them exactly as a
scenario file is validated: a bad key or value raises the same one-line
:class:`ltsmc.ParameterError` the CLI prints.  The run is the scenario's own
(:meth:`Scenario.run`, the compiled engine, the scenario's seeds), so that the TOML of
:meth:`Desk.scenario_toml` reproduces the page's numbers with ``ltsmc run``.
"""

from __future__ import annotations

import json
import math
import re
import threading
import time
from dataclasses import fields
from typing import Any

import numpy as np

from ..util.validation import ParameterError
from ..scenarios.scenario import Scenario
from ..studies.analysis import describe, paired

__all__ = ["Desk", "METRICS", "law_controls"]

#: the metrics table of the page: key of StepMetrics, label, unit
METRICS: tuple[tuple[str, str, str], ...] = (
    ("rise_time", "rise", "s"),
    ("overshoot_pct", "overshoot", "%"),
    ("itae", "ITAE", "rad s²"),
    ("rms_ss", "steady-state RMS", "rad"),
    ("tv_per_s", "chattering (torque TV)", "N m/s"),
    ("peak_torque", "peak torque", "N m"),
    ("saturation_fraction", "saturated", "share"),
)

#: recorded points per trace the page receives (the metrics use every sample)
TRACE_POINTS = 1500
#: the engine's block width for the desk's small batches: 32 seeds are two blocks, one
#: per core (docs/explore.md)
LANES = 16

_CHOICES = re.compile(r'"([^"]+)"')


def _option_choices(cls, model, name: str) -> list[str] | None:
    """The names an option accepts, read from the law's own validation: a value no law
    accepts gives ``ParameterError("...", 'must be one of "a" | "b"')``."""
    try:
        cls(model=model, **{name: "\x00"})
    except ParameterError as err:
        if "must be one of" in err.problem:
            return _CHOICES.findall(err.problem)
    except Exception:                                  # noqa: BLE001 - not an option
        return None
    return None


def _bounds(spec: Any, value: float) -> dict:
    """Slider bounds from a law's ``tuning_space`` entry, else around the value."""
    if isinstance(spec, dict) and "low" in spec and "high" in spec:
        return {"low": float(spec["low"]), "high": float(spec["high"]),
                "log": bool(spec.get("log", False))}
    v = abs(float(value))
    if v == 0.0 or not math.isfinite(v):
        return {"low": 0.0, "high": 10.0, "log": False}
    return {"low": v / 100.0, "high": v * 100.0, "log": True}


def law_controls(controller) -> list[dict]:
    """One entry per key of the law's ``[controller]`` table: ``{"key", "kind"
    ("joints" | "number" | "list" | "option"), "unit", "value", "low", "high", "log",
    "choices"}``, from the law's declarations (gains, units, tuning space) and its current
    values."""
    cls = type(controller)
    widths = dict(getattr(cls, "gains", ()))
    per_joint = {k for k, w in widths.items() if w == "n"} | set(getattr(cls, "per_joint_keys",
                                                                          ()))
    units = getattr(cls, "units", {})
    space = getattr(cls, "tuning_space", {})
    out = []
    for f in fields(controller):
        if f.name == "model" or f.name in getattr(cls, "from_scenario", ()):
            continue
        value = getattr(controller, f.name)
        entry: dict[str, Any] = {"key": f.name, "unit": units.get(f.name, "")}
        if isinstance(value, str):
            choices = _option_choices(cls, controller.model, f.name)
            if not choices:
                continue
            entry.update(kind="option", value=value, choices=choices)
        elif isinstance(value, (tuple, list)) and f.name in per_joint:
            vals = [float(v) for v in value]
            entry.update(kind="joints", value=vals,
                         **_bounds(space.get(f.name), max(vals, key=abs, default=0.0)))
        elif isinstance(value, (tuple, list)):
            entry.update(kind="list", value=[float(v) for v in value])
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            entry.update(kind="number", value=float(value),
                         **_bounds(space.get(f.name), float(value)))
        else:
            continue
        out.append(entry)
    return out


def _finite(x: Any) -> Any:
    """``x`` with every non-finite float as None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _compact(x: np.ndarray, digits: int = 6) -> list:
    """``x`` as a list rounded to ``digits`` significant digits of its largest magnitude
    (a drawn trace needs no 17 digits; the JSON is about three times shorter)."""
    x = np.asarray(x, dtype=float)
    top = float(np.max(np.abs(x[np.isfinite(x)]), initial=0.0))
    if top == 0.0 or not math.isfinite(top):
        return x.tolist()
    return np.round(x, max(0, digits - 1 - int(math.floor(math.log10(top))))).tolist()


def _band(x: np.ndarray) -> dict:
    """Mean, min and max over runs of ``x (B, T)``, as rounded lists."""
    return {"mean": _compact(x.mean(axis=0)), "lo": _compact(x.min(axis=0)),
            "hi": _compact(x.max(axis=0))}


class Desk:
    """A base scenario and the runs the page asks for (thread-safe: one run at a time).

    Parameters
    ----------
    scenario
        The base scenario.
    seeds
        Runs per update (``simulation.batch``) unless the scenario or an override says
        otherwise; 32 by default, the issue's interactive batch.
    """

    def __init__(self, scenario: Scenario, seeds: int | None = 32) -> None:
        if seeds is not None and scenario.simulation.batch == 1:
            scenario = scenario.replace({"simulation.batch": int(seeds)})
        self.base = scenario
        self._lock = threading.Lock()
        self._pinned: tuple[str, Any] | None = None        # (overrides JSON, metrics)

    # ------------------------------------------------------------------ what is there
    def scenario_for(self, overrides: dict[str, Any] | None) -> Scenario:
        """The base scenario with ``overrides`` (dotted keys) applied and validated."""
        if overrides is None:
            return self.base
        if not isinstance(overrides, dict):
            raise ParameterError("overrides", "must be a table of dotted keys "
                                 '({"controller.K": 20.0})', overrides, show_value=False)
        for key in overrides:
            if not isinstance(key, str) or not key or key.startswith(".") or \
                    key.split(".")[0] not in self.base.resolved or "." not in key:
                raise ParameterError(str(key), "is not a scenario key (a dotted key of a "
                                     "section: " + ", ".join(sorted(
                                         k for k, v in self.base.resolved.items()
                                         if isinstance(v, dict))) + ")", show_value=False)
        return self.base.replace(dict(overrides))

    def describe(self, overrides: dict[str, Any] | None = None) -> dict:
        """The resolved scenario and the controls of its law (``GET /api/scenario``)."""
        sc = self.scenario_for(overrides)
        ctrl = sc.controller
        from ..controllers import registry
        laws = sorted(registry.installed())
        if sc.resolved["controller"]["type"] not in laws:    # a user's "module:Class" law
            laws.append(sc.resolved["controller"]["type"])
        lim = getattr(sc.actuator, "torque_limit", None)
        return {
            "name": sc.name,
            "scenario": sc.resolved,
            "law": sc.resolved["controller"]["type"],
            "laws": laws,
            "joints": int(ctrl.n),
            "controls": law_controls(ctrl),
            "settings": {
                "simulation.batch": sc.simulation.batch,
                "simulation.duration": sc.simulation.duration,
                **({"disturbance.rms": sc.resolved["disturbance"]["rms"]}
                   if "rms" in sc.resolved.get("disturbance", {}) else {}),
            },
            "torque_limit": None if lim is None else [None if not math.isfinite(v) else v
                                                      for v in lim],
            "metrics": [{"key": k, "label": lab, "unit": u} for k, lab, u in METRICS],
        }

    def scenario_toml(self, overrides: dict[str, Any] | None = None,
                      name: str | None = None) -> str:
        """The scenario file of the current setting (``ltsmc run`` reproduces it)."""
        sc = self.scenario_for(overrides)
        table = dict(sc.resolved)
        if name:
            table["name"] = name
        import tomli_w
        return ("# written by `ltsmc explore` from scenario " + json.dumps(self.base.name)
                + "; `ltsmc run` this file to reproduce the page's metrics\n"
                + tomli_w.dumps(table))

    # ------------------------------------------------------------------------- running
    def _metrics(self, sc: Scenario, tr) -> dict:
        m = tr.metrics
        return {key: np.asarray(getattr(m, key), dtype=float) for key, _, _ in METRICS}

    def run(self, overrides: dict[str, Any] | None = None, pin: dict[str, Any] | None = None,
            traces: bool = True, joints: list[int] | None = None) -> dict:
        """Run the setting: ``{"metrics": {key: [per joint {mean, ci_lo, ci_hi, n}]},
        "values": {key: per run, per joint}, "elapsed_s", "traces", "paired"}`` (``paired`` when ``pin`` names a setting A:
        B - A per metric and joint, on the same seeds)."""
        sc = self.scenario_for(overrides)
        steps = int(round(sc.simulation.duration / sc.simulation.control_dt))
        every = max(1, steps // TRACE_POINTS)
        with self._lock:
            t0 = time.perf_counter()
            # hf_power is not in the table; narrow blocks put 32 seeds on both cores
            tr = sc.run(record_every=every, spectra=False, lanes=LANES)
            values = self._metrics(sc, tr)
            elapsed = time.perf_counter() - t0
            out: dict[str, Any] = {
                "metrics": _finite({k: [describe(v[:, j]) for j in range(v.shape[1])]
                                    for k, v in values.items()}),
                "values": _finite({k: v.tolist() for k, v in values.items()}),
                "runs": int(tr.q.shape[0]),
                "elapsed_s": elapsed,
                "law": sc.resolved["controller"]["type"],
                "controls": law_controls(sc.controller),
            }
            if pin is not None:
                out["paired"] = self._paired(pin, sc, values)
        if traces:
            out["traces"] = self._traces(sc, tr, joints)
        return out

    def _paired(self, pin: dict, sc: Scenario, values: dict) -> dict | None:
        key = json.dumps(pin, sort_keys=True)
        a = self.scenario_for(pin)
        if (a.simulation.batch, a.simulation.seed) != (sc.simulation.batch,
                                                       sc.simulation.seed):
            raise ParameterError("pin", "A and B must run the same seeds (the same "
                                 "simulation.batch and simulation.seed)", show_value=False)
        if self._pinned is None or self._pinned[0] != key:
            steps = int(round(a.simulation.duration / a.simulation.control_dt))
            self._pinned = (key, self._metrics(a, a.run(record_every=steps, spectra=False,
                                                        lanes=LANES)))
        a_vals = self._pinned[1]
        return _finite({k: [paired(a_vals[k][:, j], v[:, j]) for j in range(v.shape[1])]
                        for k, v in values.items()})

    def _traces(self, sc: Scenario, tr, which: list[int] | None = None) -> dict:
        """The drawn traces of the joints ``which`` (all when None; 0-based)."""
        n = tr.q.shape[2]
        if which is None:
            which = list(range(n))
        if not isinstance(which, list) or not all(
                isinstance(j, int) and not isinstance(j, bool) and 0 <= j < n for j in which):
            raise ParameterError("joints", f"must be a list of joint indices 0 .. {n - 1}",
                                 which)
        joints = []
        phi = getattr(sc.controller, "phi", None)
        for j in which:
            entry = {"index": j, "q_ref": _compact(tr.q_ref[0, :, j]), "q": _band(tr.q[:, :, j]),
                     "tau": _band(tr.tau[:, :, j])}
            if "tau_cmd" in tr.diagnostics:
                entry["tau_cmd"] = _band(np.asarray(tr.diagnostics["tau_cmd"])[:, :, j])
            if "S" in tr.diagnostics:
                entry["S"] = _band(np.asarray(tr.diagnostics["S"])[:, :, j])
            if isinstance(phi, (tuple, list)) and len(phi) == n:
                entry["phi"] = float(phi[j])
            joints.append(entry)
        return {"t": _compact(tr.t), "joints": joints}
