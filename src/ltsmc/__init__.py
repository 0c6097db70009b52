"""ltsmc: simulate, compare and tune sliding-mode controllers on robot manipulators."""

from importlib.metadata import PackageNotFoundError, version

from .models import Puma560, Puma560Constants
from .simulate import SimulationError, simulate
from .trajectory import Trajectory

try:
    __version__ = version("ltsmc")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = ["Puma560", "Puma560Constants", "simulate", "SimulationError", "Trajectory",
           "__version__"]
