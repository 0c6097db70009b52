"""ltsmc: simulate, compare and tune sliding-mode controllers on robot manipulators.

The top-level names are loaded on first use (PEP 562), so that ``import ltsmc`` and the
command line's ``--help`` do not pay for numba, scipy or matplotlib.
"""

import sys
import types
from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("ltsmc")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

_LAZY = {
    "Puma560": ".models", "Puma560Constants": ".models",
    "simulate": ".simulate", "simulate_metrics": ".simulate",
    "SimulationError": ".simulate", "Trajectory": ".trajectory",
    "ParameterError": "._validation",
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


class _Package(types.ModuleType):
    """``ltsmc.simulate`` is both a function and a submodule: importing the submodule
    makes Python set the package attribute to the module, which would shadow the lazily
    loaded function.  Keep the function (the submodule stays in ``sys.modules``)."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _LAZY and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
