"""Pieces shared by the laws designed for the sampled loop (implicit and discrete-time SMC):
the prediction of the sliding variable over the loop's delay, and its state.

The loop holds each command for one control period ``h`` and, with ``[sensor] delay = d``,
applies the command computed from the measurement at sample k only at sample k + d.  With
the controller's model exact and the acceleration held over a sample, a robust
acceleration ``u`` (rad/s^2) applied over one period moves the sliding variable by
``-beta u``: ``beta = h`` for the backward-Euler discretisation of ``dS/dt = -u`` (the
implicit laws) and ``beta = h (1 + lam h / 2)`` for the exact zero-order-hold
discretisation of ``S = lam e + ed`` (the discrete-time laws).  At sample k the commands
of the d previous samples are already on their way to the drive, so the sliding variable
that the new command meets is predicted as

    S~ = S_k - beta (u_{k-1} + ... + u_{k-d})

(a Smith-predictor form; ``d = 0``: ``S~ = S_k``).  The law keeps its last d robust terms
in its state, ``d`` rows of n after the rows of its own (``off`` below): row
``off + j n + i`` holds joint i's ``u_{k-1-j}``.  The terms left out of the prediction
(the change of the equivalent control over the delay) are of order ``h^2`` per sample.
"""

from __future__ import annotations

from typing import ClassVar

from numba.extending import register_jitable

from ..util.validation import whole_samples

JIT = dict(error_model="numpy")

class OverTheDelay:
    """What a law that predicts over the loop's delay shares (its dataclass field
    ``delay``): the scenario's ``[sensor] delay`` as its default, the delay as its first
    option, and its state of :attr:`own_rows` rows a joint followed by the ``delay`` rows
    a joint of its pending robust terms."""

    #: the law's own state rows per joint, before the pending terms
    own_rows: ClassVar[int] = 0

    def _check_delay(self) -> None:
        object.__setattr__(self, "delay", whole_samples(
            "delay", self.delay, " (the [sensor] delay the law predicts over)"))

    @classmethod
    def sensor_fields(cls, delay: int) -> dict:
        return {"delay": delay}

    def options(self) -> tuple[int, ...]:
        return (self.delay,)

    def state_width(self) -> int:
        return (self.own_rows + self.delay) * self.n


@register_jitable(**JIT)
def predicted(c, i, l, s, off, d, beta):
    """``S~ = s - beta * (u_{k-1} + ... + u_{k-d})`` for joint i, lane l."""
    pending = 0.0 * s
    for j in range(d):
        pending = pending + c.st[off + j * c.n + i, l]
    return s - beta * pending


@register_jitable(**JIT)
def remember(c, i, l, u, off, d):
    """Shift joint i's pending robust terms by one sample, ``u`` (this sample's) first."""
    if d > 0:
        for j in range(d - 1, 0, -1):
            c.sn[off + j * c.n + i, l] = c.st[off + (j - 1) * c.n + i, l]
        c.sn[off + i, l] = u


@register_jitable(**JIT)
def zoh_gain(h, lam):
    """``beta = h (1 + lam h / 2)``: how far one period of held acceleration moves
    ``S = lam e + ed`` (``e_{k+1} = e_k + h ed_k + h^2/2 edd``, ``ed_{k+1} = ed_k + h edd``
    give ``S_{k+1} = S_k + lam h ed_k + beta edd``)."""
    return h * (1.0 + 0.5 * lam * h)
