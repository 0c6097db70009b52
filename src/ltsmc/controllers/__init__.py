"""Control laws: one short file each; gains are frozen, validated data and controller
memory is an explicit state passed in and returned.

``interface`` is the law interface every n-joint law is written in, shipped or a user's:
the named context, gains, model workspace and diagnostics, switching functions by name and
the tails through the nominal model; see ``docs/controllers.md`` and ``examples/own_law/``.
``sliding`` keeps the older per-lane pieces (laws written in that form still run).
``registry`` finds laws by name: ltsmc's own are its ``ltsmc.controllers`` entry points
(``pyproject.toml``), so a new shipped law is one file here and one entry-point line.
"""

from . import _sliding as sliding
from . import interface, registry
from .adaptive_smc import AdaptiveSMC
from .base import Controller, ControlOutput
from .computed_torque import ComputedTorque
from .ltsmc import LTSMC
from .smc import SMC
from .super_twisting import SuperTwisting

__all__ = ["Controller", "ControlOutput", "SMC", "LTSMC", "ComputedTorque", "SuperTwisting",
           "AdaptiveSMC", "sliding", "interface", "registry"]
