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
# the split engine's implementations of the interface's model calls (numba overloads,
# registered on import; every import of ltsmc.controllers.interface runs this file first)
from . import _split_calls  # noqa: F401
from .adaptive_smc import AdaptiveSMC
from .base import Controller, ControlOutput
from .computed_torque import ComputedTorque
from .ltsmc import LTSMC
from .smc import SMC
from .super_twisting import SuperTwisting
from .integral_smc import IntegralSMC
from .terminal_smc import TerminalSMC
from .nonsingular_terminal_smc import NonsingularTerminalSMC
from .fast_terminal_smc import FastTerminalSMC
from .fixed_time_smc import FixedTimeSMC
from .twisting_smc import Twisting
from .quasi_continuous_smc import QuasiContinuous
from .exponential_reaching_smc import ExponentialReaching
from .power_rate_smc import PowerRateReaching
from .fuzzy_smc import FuzzySMC
from .tde_smc import TDESMC
from .dob_smc import DOBSMC
from .slotine_li import SlotineLi
from .implicit_smc import ImplicitSMC
from .implicit_super_twisting import ImplicitSuperTwisting
from .discrete_reaching import DiscreteReaching
from .discrete_smc import DiscreteSMC

__all__ = ["Controller", "ControlOutput", "SMC", "LTSMC", "ComputedTorque", "SuperTwisting",
           "AdaptiveSMC", "IntegralSMC", "TerminalSMC", "NonsingularTerminalSMC",
           "FastTerminalSMC", "FixedTimeSMC", "Twisting", "QuasiContinuous",
           "ExponentialReaching", "PowerRateReaching", "FuzzySMC", "TDESMC", "DOBSMC", "SlotineLi",
           "ImplicitSMC", "ImplicitSuperTwisting", "DiscreteReaching", "DiscreteSMC",
           "sliding", "interface", "registry"]
