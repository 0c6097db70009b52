"""``ltsmc bench --cold``: what a first run waits for while its kernels compile, per
dynamics provider (fresh processes timed by :func:`ltsmc.bench._process`).

Each provider's shipped scenario, cut to 0.05 s, runs as ``ltsmc run --no-figure`` in a
fresh process on an empty kernel cache (its own ``NUMBA_CACHE_DIR``), then twice more on
the cache it filled; ``compile_s`` is the cold run minus the best warm one: the compiling
of every kernel the run needs and numba's writing of its cache, without the start-up,
the simulation and the files, which both runs share.

The split engine compiles units (:mod:`ltsmc.controllers.buffer`): each row also lists the units the
cold run compiled with their seconds (``units``, logged by the process itself through
``LTSMC_COMPILE_LOG``), and ``new_law_s``: the first run of another law (super-twisting)
on the cache the cold run filled, minus the warm run, i.e. what a user waits for a law
of their own once the engine is compiled.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

from . import SCENARIO, _process

__all__ = ["COLD_SCENARIOS", "cold_compile", "format_cold_report"]

#: per dynamics provider, the shipped scenario whose first run compiles its kernel
COLD_SCENARIOS = {"explicit (the paper's PUMA)": SCENARIO,
                  "rigid-body (puma560-6)": "puma560-6-smc"}


def cold_compile(progress: Callable[[str], None] | None = None,
                 scenarios: dict[str, str] | None = None) -> dict[str, dict[str, Any]]:
    """Per provider (``scenarios``: label -> shipped scenario name, by default
    :data:`COLD_SCENARIOS`): ``cold_s`` (the first run on an empty cache), ``warm_s``
    (the best of two more on the cache it filled) and ``compile_s``, their difference.
    Minutes on a slow machine, which is why only ``ltsmc bench --cold`` runs it."""
    from ..scenarios.scenario import shipped_scenario_path
    rows: dict[str, dict[str, Any]] = {}
    for label, name in (scenarios or COLD_SCENARIOS).items():
        if progress:
            progress(f"cold compile: {label}, {name}, on an empty kernel cache ...")
        with tempfile.TemporaryDirectory() as tmp:
            text = shipped_scenario_path(name).read_text()
            short = Path(tmp, "short.toml")
            short.write_text(re.sub(r"(?m)^duration = .*$", "duration = 0.05", text,
                                    count=1))
            env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp, "kernels"))}
            run = [sys.executable, "-m", "ltsmc.cli", "run", str(short), "--out", "out",
                   "--overwrite", "--no-figure"]
            log = Path(tmp, "compiled.json")
            cold = _process(run, tmp, {**env, "LTSMC_COMPILE_LOG": str(log)})[0]
            units = _read_log(log)
            warm = min(_process(run, tmp, env)[0] for _ in range(2))
            from ..scenarios.scenario import load_scenario
            other = Path(tmp, "other.toml")
            other.write_text(load_scenario(short).replace(
                {"controller.type": NEW_LAW}).to_toml())
            new = _process([*run[:4], str(other), *run[5:]], tmp, env)[0]
        rows[label] = {"scenario": name, "cold_s": cold, "warm_s": warm,
                       "compile_s": cold - warm, "units": units, "new_law": NEW_LAW,
                       "new_law_s": new - warm}
    return rows


#: the law whose first run on a warm engine ``new_law_s`` times
NEW_LAW = "super-twisting"


def _read_log(path: Path) -> list[list[Any]]:
    """The units a process compiled (``[what, folder, seconds]``), [] when it wrote none."""
    import json
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return []


def format_cold_report(rows: dict[str, dict[str, Any]]) -> str:
    """The cold-compile rows as a text table."""
    lines = ["cold compile per dynamics provider (a 0.05 s run, fresh process, empty "
             "kernel cache)", "",
             f"{'provider':<32}{'scenario':<18}{'cold [s]':>10}{'warm [s]':>10}"
             f"{'compile [s]':>13}"]
    for label, r in rows.items():
        lines.append(f"{label:<32}{r['scenario']:<18}{r['cold_s']:>10.2f}"
                     f"{r['warm_s']:>10.2f}{r['compile_s']:>13.2f}")
        for what, _, sec in r.get("units", []):
            lines.append(f"    unit: {what:<52}{sec:>10.2f} s")
        if "new_law_s" in r:
            lines.append(f"    a new law ({r['new_law']}) on the compiled engine: "
                         f"{r['new_law_s']:.2f} s")
    return "\n".join(lines)
