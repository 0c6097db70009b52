"""Robot dynamics models (stateless; they know nothing of controllers)."""

from .puma560 import POSES, Puma560, Puma560Constants

__all__ = ["Puma560", "Puma560Constants", "POSES"]
