"""Control laws: one short file each; gains are frozen, validated data and controller
memory is an explicit state passed in and returned."""

from .adaptive_smc import AdaptiveSMC
from .base import Controller, ControlOutput
from .computed_torque import ComputedTorque
from .ltsmc import LTSMC
from .smc import SMC
from .super_twisting import SuperTwisting

__all__ = ["Controller", "ControlOutput", "SMC", "LTSMC", "ComputedTorque", "SuperTwisting",
           "AdaptiveSMC"]
