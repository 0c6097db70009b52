"""Computed-torque control, the model-based PD baseline (spec §2.3)::

    tau = M^(q) (qdd_d + K_v ed + K_p e) + N^(q, qd)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from numba.extending import register_jitable

from ..util.validation import per_joint, positive
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def computed_torque_law_n(c, g, m, d, lanes):
    """Computed torque on any arm: ``tau = M^ (qdd_d + Kv ed + Kp e) + N^`` (one RNEA)."""
    for i in range(c.n):
        for l in lanes:
            m.A[i, l] = (c.rdd[i] + g.Kv[i, l] * (c.rd[i] - c.qd[i, l])
                         + g.Kp[i, l] * (c.r[i] - c.q[i, l]))
            m.RB[i, l] = 0.0 * m.A[i, l]
    li.model_torque(m, c, 0, lanes)


@dataclass(frozen=True)
class ComputedTorque(Controller):
    """Computed torque with PD on the error; ``Kp`` in 1/s^2, ``Kv`` in 1/s (per joint).

    Defaults ``Kp = 100``, ``Kv = 20`` give a critically damped error (natural frequency
    10 rad/s) with an exact model.
    """

    Kp: tuple[float, float, float] = (100.0, 100.0, 100.0)
    Kv: tuple[float, float, float] = (20.0, 20.0, 20.0)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    #: the gains vector, in order (the law functions index it with these widths)
    gains: ClassVar[tuple[tuple[str, int | str], ...]] = (("Kp", "n"), ("Kv", "n"))
    law_n = staticmethod(computed_torque_law_n)
    citation: ClassVar[str] = (
        "J. Y. S. Luh, M. W. Walker and R. P. C. Paul, \"Resolved-acceleration control of "
        "mechanical manipulators\", IEEE Trans. Automatic Control 25(3), 1980, "
        "pp. 468-474; M. W. Spong, S. Hutchinson and M. Vidyasagar, Robot Modeling and "
        "Control, Wiley, 2006, sec. 8.3 (inverse dynamics with PD)")
    units: ClassVar = {"Kp": "1/s^2", "Kv": "1/s"}
    tuning_space: ClassVar = {
        "Kp": sl.log_range(1.0, 2500.0),
        "Kv": sl.log_range(1.0, 100.0)}

    def __post_init__(self) -> None:
        self._resolve_joint_defaults("computed-torque")
        object.__setattr__(self, "Kp", per_joint("Kp", self.Kp, positive, n=self.n))
        object.__setattr__(self, "Kv", per_joint("Kv", self.Kv, positive, n=self.n))

