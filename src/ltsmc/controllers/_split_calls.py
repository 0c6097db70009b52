"""Which implementation a compiled law's model call takes: the law interface's own
(:mod:`ltsmc.controllers.interface`, the fused kernel and numpy) or, when the law's model is
the split engine's :class:`~ltsmc.controllers.buffer.SplitModel`, a call of the model-ops
unit (:mod:`ltsmc.controllers.buffer`).  Decided by the model's type, at compile time;
these ``overload`` registrations are made when the package :mod:`ltsmc.controllers` is
imported (which every import of its ``interface`` runs first)."""

from __future__ import annotations

from numba import types
from numba.extending import overload

from . import buffer
from .interface import JIT, lyapunov_output, mass_matrix, sliding_tail, torque_of


def _is_split(m) -> bool:
    """Whether a compiled law's model is the split engine's (:class:`ltsmc.controllers.buffer.
    SplitModel`): its model calls then call the ops unit."""
    return isinstance(m, types.BaseNamedTuple) and m.instance_class is buffer.SplitModel


@overload(torque_of, jit_options=JIT, strict=False)
def _torque_of_compiled(m, q, qd, tau, accel_units, lanes):
    return buffer.split_torque_of if _is_split(m) else torque_of


@overload(mass_matrix, jit_options=JIT, strict=False)
def _mass_matrix_compiled(m, lanes):
    return buffer.split_mass_matrix if _is_split(m) else mass_matrix


@overload(sliding_tail, jit_options=JIT, strict=False)
def _sliding_tail_compiled(m, q, qd, tau, k, accel_units, S_out, V_out, eta_out, lanes,
                           diagnose):
    return buffer.split_sliding_tail if _is_split(m) else sliding_tail


@overload(lyapunov_output, jit_options=JIT, strict=False)
def _lyapunov_output_compiled(m, c, V_out, lanes):
    return buffer.split_lyapunov_output if _is_split(m) else lyapunov_output
