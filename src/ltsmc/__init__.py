"""ltsmc: simulate, compare and tune sliding-mode controllers on robot manipulators.

The top-level names are loaded on first use (PEP 562), so that ``import ltsmc`` and the
command line's ``--help`` do not pay for numba, scipy or matplotlib.
"""

import importlib.abc
import importlib.util
import sys
from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("ltsmc")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

_LAZY = {
    "Puma560": ".models", "Puma560Constants": ".models",
    "simulate": ".engine.run", "simulate_metrics": ".engine.run",
    "SimulationError": ".engine.run", "Trajectory": ".records.trajectory",
    "ParameterError": ".util.validation",
}

__all__ = [*_LAZY, "__version__"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ltsmc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


#: public modules of the flat layout before the layers (issue 36), and where they live now:
#: ``import ltsmc.references`` in a user's script keeps working, and is the same module
MOVED = {f"{__name__}.{old}": f"{__name__}.{new}" for old, new in {
    "references": "plant.references", "disturbances": "plant.disturbances",
    "uncertainty": "plant.uncertainty", "friction": "plant.friction",
    "actuators": "plant.actuators", "sensors": "plant.sensors",
    "trajectory": "records.trajectory", "metrics": "records.metrics",
    "plotting": "records.plotting", "experiments": "scenarios",
    "experiments.scenario": "scenarios.scenario"}.items()}


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds a module of :data:`MOVED` by its old name: the module is the one at its
    new place (imported once, under its new name, and keeping its own spec)."""

    def find_spec(self, name, path=None, target=None):
        if name in MOVED:
            return importlib.util.spec_from_loader(name, self)
        return None

    def create_module(self, spec):
        module = import_module(MOVED[spec.name])
        spec.loader_state = module.__spec__      # the import system overwrites __spec__
        return module

    def exec_module(self, module):
        module.__spec__ = module.__spec__.loader_state


if not any(isinstance(f, _Moved) for f in sys.meta_path):
    sys.meta_path.insert(0, _Moved())     # before the path finders: a leftover folder
    #                                       of the old layout is not a namespace package
