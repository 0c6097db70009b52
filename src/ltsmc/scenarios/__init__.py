"""Scenario files: what a user writes, read into objects, and what a run writes.

* :mod:`~ltsmc.scenarios.scenario`: :class:`Scenario`, :func:`load_scenario`,
  :func:`parse_scenario`, the shipped files (``shipped/``);
* :mod:`~ltsmc.scenarios.tables`: each table of a file, validated into its object;
* :mod:`~ltsmc.scenarios.outputs`: the files ``ltsmc run`` and the studies write.

Names are loaded on first use, so that reading the shipped scenario files (``ltsmc
scenarios list``) does not import the simulator.  The paper's experiment and its report
are :mod:`ltsmc.paper`.
"""

from importlib import import_module
from typing import Any

_NAMES = ("Scenario", "Simulation", "load_scenario", "parse_scenario", "shipped_scenarios",
          "shipped_scenario_path", "resolve_scenario_arg")

__all__ = list(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        value = getattr(import_module(".scenario", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ltsmc.scenarios' has no attribute {name!r}")
