"""Tuning files: which laws, the search space, the objective, the constraints, the budget.

::

    name = "paper-fair"
    base = "paper-smc-noise"            # scenario file or shipped name; [controller] per law
    [tune]
    laws = ["smc", "ltsmc"]             # controller types, or labels whose space sets `type`
    budget = 256                        # candidate evaluations per law, the same for each
    population = 16                     # CMA-ES population (one generation = one batch)
    seeds = 8                           # tuning runs per candidate (disturbance draws)
    eval_seeds = 50                     # evaluation runs, disjoint from the tuning runs
    seed = 0
    optimizer = "cmaes"
    restarts = 3                        # independent CMA-ES runs per law (own seeds); best kept
    sweep = { tv_per_s = [0.0, 1e-5, 1e-4, 1e-3] }   # tune again at each weight of one metric
    [objective]                         # weighted sum of metrics over joints, mean over seeds
    itae = 1.0
    tv_per_s = 1e-3
    [constraints]                       # maxima (mean over seeds of the worst joint)
    overshoot_pct = 5.0
    [space.smc]                         # bounds; log scale; per joint or shared; fixed values
    lam = { low = 0.5, high = 50.0, log = true, per_joint = true }
    K = { low = 1.0, high = 300.0, log = true, per_joint = true }
    switching = "sat"

The tuning runs are run indices ``0 .. seeds - 1`` of the base scenario's seed and the
evaluation runs ``seeds .. seeds + eval_seeds - 1``: disjoint by construction, and every
candidate of every law sees the same disturbance draws (common random numbers).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..util import libm
from ..util.validation import ParameterError, positive_int, read_toml
from ..scenarios.scenario import (CONTROLLERS, Scenario, controller_class, load_scenario,
                                    resolve_scenario_arg, shipped_scenarios)
from ..records.metrics import METRIC_FIELDS

__all__ = ["Tuning", "Param", "load_tuning", "parse_tuning"]

_KEYS = {"name", "base", "tune", "objective", "constraints", "space"}
_TUNE_KEYS = {"laws", "budget", "population", "seeds", "eval_seeds", "seed", "optimizer",
              "restarts", "sweep"}
MAX_RESTARTS = 20


@dataclass(frozen=True)
class Param:
    """One tuned scenario key: ``width`` values (1, or one per joint) in [low, high]."""

    key: str
    low: float
    high: float
    log: bool
    width: int

    def to_unit(self, v: np.ndarray) -> np.ndarray:
        lo, hi = (math.log(self.low), math.log(self.high)) if self.log else (self.low, self.high)
        x = libm.log(v) if self.log else v
        return (x - lo) / (hi - lo)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        u = np.clip(u, 0.0, 1.0)
        if self.log:
            # the C library's exp: the same gains on every machine (ltsmc.util.libm)
            return libm.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)


@dataclass(frozen=True)
class Tuning:
    name: str
    base: Scenario
    laws: tuple[str, ...]
    budget: int
    population: int
    seeds: int
    eval_seeds: int
    seed: int
    objective: dict[str, float]
    constraints: dict[str, float]
    params: dict[str, tuple[Param, ...]]     # per law
    fixed: dict[str, dict[str, Any]]         # per law: scenario keys held fixed
    table: dict[str, Any]
    base_dir: str | None = None              # the tuning file's folder
    restarts: int = 1                        # independent optimiser runs per law
    sweep: tuple[str, tuple[float, ...]] | None = None   # (metric, its weights)

    def at_weight(self, weight: float) -> "Tuning":
        """The tuning with the swept metric's objective weight set to ``weight`` (its own
        definition: its digest, store and outputs are its own)."""
        from dataclasses import replace
        metric = self.sweep[0]
        table = json.loads(json.dumps(self.table, default=str))
        table["tune"].pop("sweep", None)
        table["objective"][metric] = float(weight)
        return replace(self, objective={**self.objective, metric: float(weight)},
                       table=table, sweep=None)

    def restart_seed(self, law_index: int, restart: int) -> int:
        """CMA-ES seed of restart ``restart`` of the law at ``law_index`` (restart 0: the
        seed a tuning without restarts uses, so such a tuning is unchanged)."""
        return self.seed + law_index + 1000 * restart

    @property
    def generations(self) -> int:
        return self.budget // self.population

    def digest(self) -> str:
        return hashlib.sha1(json.dumps(self.table, sort_keys=True, default=str).encode()
                            ).hexdigest()[:16]

    def objective_per_run(self, m) -> np.ndarray:
        """The objective of every run of the metrics ``m`` (``StepMetrics``): the weighted
        sum over the objective's metrics of each metric summed over joints."""
        return sum(w * getattr(m, name).sum(axis=1) for name, w in self.objective.items())

    def space_rows(self, law: str) -> list[tuple[str, str]]:
        """The law's search space as ``(key, range)`` rows: tuned keys with their bounds,
        scale and width, then the fixed values."""
        rows = [(p.key, f"[{p.low:g}, {p.high:g}]" + (" log" if p.log else "")
                 + (f", per joint ({p.width})" if p.width > 1 else ", shared"))
                for p in self.params[law]]
        rows += [(k, f"= {v!r}") for k, v in self.fixed[law].items()]
        return rows

    def dim(self, law: str) -> int:
        return sum(p.width for p in self.params[law])

    def decode(self, law: str, u: np.ndarray) -> dict[str, Any]:
        """Scenario changes (``controller.*``) for a point of the unit cube."""
        out: dict[str, Any] = {"controller.type": self.fixed[law].get("type", law)}
        k = 0
        for p in self.params[law]:
            v = p.from_unit(np.asarray(u[k:k + p.width]))
            out[f"controller.{p.key}"] = [float(x) for x in v] if p.width > 1 else float(v[0])
            k += p.width
        out.update({f"controller.{k2}": v for k2, v in self.fixed[law].items()
                    if k2 != "type"})
        return out


def _param(law: str, key: str, spec: Any, n_joints: int) -> Param | None:
    where = f"space.{law}.{key}"
    if not isinstance(spec, dict):
        return None                       # a fixed value
    unknown = set(spec) - {"low", "high", "log", "per_joint"}
    if unknown:
        raise ParameterError(f"{where}.{sorted(unknown)[0]}", "unknown key (allowed: low, "
                             "high, log, per_joint)", show_value=False)
    try:
        lo, hi = float(spec["low"]), float(spec["high"])
    except (KeyError, TypeError, ValueError):
        raise ParameterError(where, "needs numbers low and high", spec) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(where, "needs low < high (finite)", [lo, hi])
    log = bool(spec.get("log", False))
    if log and lo <= 0:
        raise ParameterError(where, "a log-scale range needs low > 0", lo)
    return Param(key, lo, hi, log, n_joints if spec.get("per_joint", False) else 1)


def _sweep(t: Any) -> tuple[str, tuple[float, ...]] | None:
    """``[tune] sweep = { metric = [w1, w2, ...] }``: one metric's objective weights, at
    least two, each finite and >= 0, distinct."""
    if t is None:
        return None
    if not isinstance(t, dict) or len(t) != 1:
        raise ParameterError("tune.sweep", "must be a table of one metric and its weights, "
                             "e.g. { tv_per_s = [0.0, 1e-5, 1e-4, 1e-3] }", t)
    (metric, values), = t.items()
    key = f"tune.sweep.{metric}"
    if metric not in METRIC_FIELDS:
        raise ParameterError(key, "unknown metric; one of " + ", ".join(METRIC_FIELDS),
                             show_value=False)
    ok = isinstance(values, list) and len(values) >= 2 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        and v >= 0 for v in values)
    if not ok or len(set(values)) != len(values):
        raise ParameterError(key, "must be a list of at least two distinct weights >= 0",
                             values)
    return metric, tuple(float(v) for v in values)


def parse_tuning(data: dict[str, Any], base_dir: Path | None = None) -> Tuning:
    """Validate a tuning table; every error names its key."""
    for k in data:
        if k not in _KEYS:
            raise ParameterError(k, f"unknown key (allowed: {', '.join(sorted(_KEYS))})",
                                 show_value=False)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ParameterError("name", "must be a non-empty string", name)
    base_arg = data.get("base")
    if not isinstance(base_arg, str) or not base_arg:
        raise ParameterError("base", "must name a scenario (shipped name or .toml path)",
                             base_arg)
    path = Path(base_arg)
    if path.suffix == ".toml" and base_dir is not None and not path.is_absolute():
        path = base_dir / path
    elif path.suffix != ".toml" and base_arg not in shipped_scenarios():
        raise ParameterError("base", "no shipped scenario of that name", base_arg)
    try:
        base = load_scenario(resolve_scenario_arg(str(path)))
    except ParameterError as err:
        raise err.prefixed("base") from None
    if base_dir is not None:       # "module:ClassName" laws are looked for beside the file
        from dataclasses import replace as _replace
        base = _replace(base, base_dir=str(base_dir))
    n_joints = getattr(base.plant, "n", 3)       # the PUMA's 3, or the base arm's n
    t = data.get("tune", {})
    for k in t:
        if k not in _TUNE_KEYS:
            raise ParameterError(f"tune.{k}", "unknown key (allowed: "
                                 + ", ".join(sorted(_TUNE_KEYS)) + ")", show_value=False)
    laws = t.get("laws")
    if not isinstance(laws, list) or not laws:
        raise ParameterError("tune.laws", "must be a non-empty list of controller types", laws)
    space = data.get("space", {})
    types = {}
    for law in laws:
        # a label: a controller type, or any name whose [space.<label>] gives `type`
        kind = space.get(law, {}).get("type", law) if isinstance(space.get(law), dict) \
            else law
        if isinstance(kind, str) and ":" in kind:          # a law of your own
            try:
                controller_class(kind, str(base_dir) if base_dir is not None else None)
            except ParameterError as err:
                raise ParameterError(f"space.{law}.type", err.problem, kind) from None
        elif kind not in CONTROLLERS:
            raise ParameterError("tune.laws", "unknown law; one of "
                                 + ", ".join(sorted(CONTROLLERS))
                                 + " (or a label whose [space.<label>] sets type)", law)
        types[law] = kind
    if len(set(laws)) != len(laws):
        raise ParameterError("tune.laws", "must not repeat a law", laws)
    if t.get("optimizer", "cmaes") != "cmaes":
        raise ParameterError("tune.optimizer", 'must be "cmaes"', t.get("optimizer"))
    population = positive_int("tune.population", t.get("population", 16), minimum=2)
    budget = positive_int("tune.budget", t.get("budget", 256))
    if budget < population:
        raise ParameterError("tune.budget", f"must hold at least one generation "
                             f"(population = {population})", budget)
    seeds = positive_int("tune.seeds", t.get("seeds", 8))
    eval_seeds = positive_int("tune.eval_seeds", t.get("eval_seeds", 50))
    seed = positive_int("tune.seed", t.get("seed", 0), minimum=0)
    restarts = positive_int("tune.restarts", t.get("restarts", 1))
    sweep = _sweep(t.get("sweep"))
    if restarts > MAX_RESTARTS:
        raise ParameterError("tune.restarts", f"must be 1 to {MAX_RESTARTS}", restarts)
    objective = data.get("objective", {})
    if not isinstance(objective, dict) or not objective:
        raise ParameterError("objective", "needs at least one metric with its weight",
                             objective)
    for m, w in objective.items():
        if m not in METRIC_FIELDS:
            raise ParameterError(f"objective.{m}", "unknown metric; one of "
                                 + ", ".join(METRIC_FIELDS), show_value=False)
        if not isinstance(w, (int, float)) or isinstance(w, bool) or not math.isfinite(w):
            raise ParameterError(f"objective.{m}", "must be a finite weight", w)
    constraints = data.get("constraints", {})
    for m, v in constraints.items():
        if m not in METRIC_FIELDS:
            raise ParameterError(f"constraints.{m}", "unknown metric", show_value=False)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ParameterError(f"constraints.{m}", "must be a finite maximum", v)
    params, fixed = {}, {}
    for law in laws:
        sp = space.get(law)
        if sp is None or (isinstance(sp, dict) and set(sp) <= {"type"}):
            # no table, or one that only names the type: the law's declared search space
            declared = controller_class(types[law], str(base_dir) if base_dir is not None
                                        else None).tuning_space
            sp = {**declared, **(sp or {})}
            space = {**space, law: sp}
            data = {**data, "space": space}     # the resolved space is part of the hash
        if not isinstance(sp, dict) or not sp:
            raise ParameterError(f"space.{law}", "needs the gains to tune (with bounds); "
                                 "this law declares no default space", show_value=False)
        ps, fx = [], {}
        for key, spec in sp.items():
            if key == "type":
                continue
            p = _param(law, key, spec, n_joints)
            if p is None:
                fx[key] = spec
            else:
                ps.append(p)
        if not ps:
            raise ParameterError(f"space.{law}", "has no tuned gain (only fixed values)",
                                 show_value=False)
        params[law], fixed[law] = tuple(ps), fx
        fixed[law]["type"] = types[law]
        # every corner of the box must be a valid controller: check the middle once
        probe = Tuning(name, base, tuple(laws), budget, population, seeds, eval_seeds, seed,
                       dict(objective), dict(constraints), {law: params[law]},
                       {law: fx}, {})
        try:
            base.replace(probe.decode(law, np.full(probe.dim(law), 0.5)))
        except ParameterError as err:
            raise err.prefixed(f"space.{law}") from None
    return Tuning(name, base, tuple(laws), budget, population, seeds, eval_seeds, seed,
                  {k: float(v) for k, v in objective.items()},
                  {k: float(v) for k, v in constraints.items()}, params, fixed, data,
                  None if base_dir is None else str(base_dir), restarts, sweep)


def tuning_path(path: str | Path) -> Path | None:
    """The file of a tuning (or suite) argument: the path itself, else a shipped tuning
    of that name, else None."""
    p = Path(path)
    if p.is_file():
        return p
    shipped = Path(__file__).resolve().parent / "shipped" / f"{path}.toml"
    return shipped if shipped.is_file() else None


def load_tuning(path: str | Path) -> Tuning:
    """Read and validate a tuning file (a shipped name or a path)."""
    p = tuning_path(path)
    if p is None:
        raise ParameterError("tuning", "no such tuning file or shipped tuning", str(path))
    return parse_tuning(read_toml(p, "tuning"), p.resolve().parent)
