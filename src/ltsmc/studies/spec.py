"""Study files (TOML): a base scenario, a grid of scenario keys, seeds per cell.

```toml
name = "paper-robustness"
base = "paper-smc-noise"          # shipped scenario name, or a .toml path relative to this file
seeds = 200                       # runs per cell: run indices 0 .. seeds-1
seed = 0                          # root seed (replaces the base's simulation.seed)
chunk = 64                        # runs per task: the unit of parallelism, storage and retry

[set]                             # dotted scenario keys applied to the base first
"simulation.duration" = 10.0

[grid]                            # dotted scenario keys -> values; cells = cartesian product
"controller.type" = ["smc", "ltsmc"]
"uncertainty.type" = ["none", "tolerance"]
```

Run ``i`` of every cell draws its disturbance and its plant from
``SeedSequence(seed, spawn_key=(i,))``, so cells that differ only in the controller see the
same noise and the same plant: comparisons are paired.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ..util.validation import ParameterError, positive_int, read_toml
from ..scenarios.scenario import (Scenario, load_scenario, parse_scenario,
                                    resolve_scenario_arg, resolved_law_type)
from .store import STORED_JOINTS

__all__ = ["Study", "Cell", "load_study", "parse_study", "shipped_studies", "resolve_study_arg"]

_KEYS = {"name", "base", "seeds", "seed", "chunk", "set", "grid"}


@dataclass(frozen=True)
class Cell:
    index: int
    params: dict[str, Any]
    scenario: Scenario

    @property
    def label(self) -> str:
        """``controller.type=smc, uncertainty.type=none`` (or ``base`` without a grid)."""
        return ", ".join(f"{k}={v}" for k, v in self.params.items()) or "base"


@dataclass(frozen=True)
class Study:
    name: str
    seeds: int
    seed: int
    chunk: int
    grid: dict[str, list[Any]]
    cells: tuple[Cell, ...]
    table: dict[str, Any]       # the study as plain data (base resolved to a scenario table)
    base: Scenario | None = None  # the base scenario with [set] applied, before the grid

    @property
    def n_runs(self) -> int:
        return self.seeds * len(self.cells)

    @property
    def n_joints(self) -> int:
        """Joints of the study's arm (3 for the paper's PUMA model)."""
        sc = self.base or self.cells[0].scenario
        return int(getattr(sc.plant, "n", 3))

    def digest(self) -> str:
        """Identity of the study's content: resuming requires the same digest."""
        return hashlib.sha1(json.dumps(self.table, sort_keys=True).encode()).hexdigest()[:16]

    def tasks(self) -> list[tuple[int, list[int]]]:
        """(cell, runs) pairs in a fixed order."""
        out = []
        for c in self.cells:
            for start in range(0, self.seeds, self.chunk):
                out.append((c.index, list(range(start, min(self.seeds, start + self.chunk)))))
        return out


def _ordered(changes: dict[str, Any]) -> dict[str, Any]:
    # a section's type resets the section, so it goes first
    return dict(sorted(changes.items(), key=lambda kv: not kv[0].endswith(".type")))


def _check_key(base: Scenario, section: str, key: str, value: Any) -> None:
    """Apply one dotted key to the base; an error names it as the user wrote it, e.g.
    ``grid."controller.typo": unknown key (...)``."""
    try:
        base.replace(_ordered({key: value}))
    except ParameterError as err:
        raise ParameterError(f'{section}."{key}"', err.problem if err.key.endswith(key) else
                             f"{err.key}: {err.problem}", err.value,
                             show_value=err.show_value) from None


def parse_study(data: dict[str, Any], base_dir: Path | None = None) -> Study:
    """Validate a study table; ``base`` may be a scenario name, a path or a scenario table."""
    for k in data:
        if k not in _KEYS:
            raise ParameterError(f"study.{k}", f"unknown key (allowed: {', '.join(sorted(_KEYS))})",
                                 data[k], show_value=False)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ParameterError("name", "must be a non-empty string", name)
    base = data.get("base")
    if isinstance(base, dict):
        base_sc = parse_scenario(base)
    elif isinstance(base, str) and base.strip():
        path = Path(base)
        looks_like_file = path.suffix == ".toml" or len(path.parts) > 1
        if looks_like_file:
            if base_dir is not None and not path.is_absolute():
                path = (base_dir / path).resolve()
            if not path.is_file():
                raise ParameterError("base", f"no scenario file {str(path)!r} (a relative "
                                     "path is read from the study file's folder)", base)
        else:
            from ..scenarios.scenario import shipped_scenarios
            near = base_dir / f"{base}.toml" if base_dir is not None else None
            if near is not None and near.is_file():
                path = near
            elif base not in shipped_scenarios():
                raise ParameterError("base", "no shipped scenario of that name and no "
                                     f"{base}.toml beside the study file (see `ltsmc "
                                     "scenarios list`)", base)
        try:
            base_sc = load_scenario(resolve_scenario_arg(str(path)))
        except ParameterError as err:
            raise err.prefixed("base") from None
    else:
        raise ParameterError("base", "must name a scenario (shipped name or .toml path)", base)
    n = getattr(base_sc.controller.model, "n", 3)
    if n > STORED_JOINTS:
        raise ParameterError("base", f"a study stores up to {STORED_JOINTS} joints per run "
                             f"(its SQLite columns); this arm has {n}: run it with `ltsmc run` "
                             "or tune it", base)
    seeds = positive_int("seeds", data.get("seeds", 10))
    seed = positive_int("seed", data.get("seed", base_sc.simulation.seed), minimum=0)
    # a task runs its chunk in the engine's blocks of LANES (64) runs, and a block costs the
    # same however few of its lanes hold runs: a chunk of 25 paid for 64 (docs/engine.md)
    from ..engine.blocks import LANES
    chunk = positive_int("chunk", data.get("chunk", LANES))
    sets = data.get("set", {})
    if not isinstance(sets, dict):
        raise ParameterError("set", "must be a table of dotted scenario keys", sets)
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise ParameterError("grid", "must be a table of dotted scenario keys", grid)
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise ParameterError(f'grid."{k}"', "must be a non-empty list of values", v)
        if len({json.dumps(x) for x in v}) != len(v):
            raise ParameterError(f'grid."{k}"', "must not repeat a value", v)
        if k in sets:
            raise ParameterError(f'grid."{k}"', "is also in [set]; give it in one place", v)
    # a law module beside the study file (or the base scenario) is named by its file, so
    # that the study's workers, which get only its table, import it
    dirs = [str(d) for d in (base_dir, base_sc.base_dir) if d is not None]

    def law(v: Any) -> Any:
        for d in dirs:
            r = resolved_law_type(v, d)
            if r != v:
                return r
        return v
    def laws_in(key: str, v: Any) -> Any:
        """``v`` of ``key`` with its law modules named by file: ``controller.type`` or
        the ``type`` of a whole ``controller`` table (the form a scenario uses)."""
        if key == "controller.type":
            return law(v)
        if key == "controller" and isinstance(v, dict) and "type" in v:
            return {**v, "type": law(v["type"])}
        return v
    grid = {k: [laws_in(k, v) for v in vs] for k, vs in grid.items()}
    sets = {k: laws_in(k, v) for k, v in sets.items()}
    for k, v in sets.items():   # name the user's key when one of them is wrong
        _check_key(base_sc, "set", k, v)
    try:
        base_sc = base_sc.replace(_ordered({**sets, "simulation.seed": seed,
                                            "simulation.batch": 1}))
    except ParameterError as err:
        raise ParameterError(f"set.{err.key}", err.problem, err.value,
                             show_value=err.show_value) from None
    for k, values in grid.items():
        for v in values:
            _check_key(base_sc, "grid", k, v)
    cells = []
    keys = list(grid)
    for i, values in enumerate(itertools.product(*(grid[k] for k in keys))):
        params = dict(zip(keys, values))
        try:
            sc = base_sc.replace(_ordered(params))
        except ParameterError as err:
            raise ParameterError(f"grid.{err.key}", err.problem, err.value,
                                 show_value=err.show_value) from None
        cells.append(Cell(i, params, sc))
    table = {"name": name, "base": base_sc.resolved, "seeds": seeds, "seed": seed,
             "chunk": chunk, "grid": grid}
    return Study(name, seeds, seed, chunk, grid, tuple(cells), table, base_sc)


def load_study(path: str | Path) -> Study:
    path = Path(path)
    return parse_study(read_toml(path, "study", "toml"), path.parent)


def _study_dir():
    return resources.files("ltsmc.studies") / "shipped"


def shipped_studies() -> list[str]:
    return sorted(p.name[:-5] for p in _study_dir().iterdir() if p.name.endswith(".toml"))


def resolve_study_arg(arg: str) -> Path:
    p = Path(arg)
    if p.suffix == ".toml" or p.exists():
        return p
    path = Path(str(_study_dir() / f"{arg}.toml"))
    if not path.is_file():
        raise ParameterError("study", "no shipped study of that name (shipped: "
                             + ", ".join(shipped_studies()) + ")", arg)
    return path
