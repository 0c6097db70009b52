"""Classical sliding-mode control (paper eqs. 14-27; spec §2.1).

PD surface (default)::

    S   = lam e + ed
    tau = M^(q) (qdd_d + lam ed) + N^(q, qd) + K psi(S) + K_D S

PID surface (paper, after eq. 27)::

    S   = lam e + ed + (lam/2)^2 I
    tau = M^(q) (qdd_d + lam ed + (lam/2)^2 e) + N^ + K psi(S) + K_D S

with ``e = q_d - q``, ``I`` the error integral (updated with the current sample before
use), ``psi`` = sign | sat(./phi) | tanh(./phi).  With ``gain_units = "acceleration"`` the
robust term ``K psi(S) + K_D S`` is in rad/s^2 and multiplied by ``M^(q)``.
The printed eq. 24 is dimensionally inconsistent; the equivalent control above is what it
reduces to with an exact model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from numba.extending import register_jitable

from ..util.validation import choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller

# layout of the options tuple (the gains are named: ``gains`` below)
_SW, _SURF, _UNITS, _INTEG = 0, 1, 2, 3
SURFACES = {"pd": 0, "pid": 1}


@register_jitable(**sl.JIT)
def smc_law_n(c, g, m, d, lanes):
    """SMC on any arm (the law interface, :mod:`ltsmc.controllers.interface`):

        S = lam e + ed + (lam/2)^2 I  (PID surface; PD without I)
        tau = M^ (qdd_d + lam ed + (lam/2)^2 e) + N^ + K psi(S / phi) + K_D S
    """
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            integral = li.integrate_error(c.o[_INTEG], c.st[i, l], e, c.dt)
            lam = g.lam[i, l]
            k_i = 0.25 * lam * lam * c.o[_SURF]   # (lam/2)^2 for the PID surface, 0 for PD
            s = lam * e + ed + k_i * integral
            c.sn[i, l] = integral
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed + k_i * e
            m.RB[i, l] = (g.K[i, l] * li.switch(c.o[_SW], s, g.phi[i, l], c.allow_tanh)
                          + g.K_D[i, l] * s)
    li.sliding_output(m, c, g.K, c.o[_UNITS], d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class SMC(Controller):
    """Sliding-mode controller; defaults are the paper's gains with a boundary layer.

    Parameters
    ----------
    lam : per joint, 1/s, > 0
        Sliding-surface slope (paper: 1, 6, 8).
    K : per joint, > 0
        Switching gain, N m (``gain_units="torque"``) or rad/s^2 (``"acceleration"``).
    K_D : per joint, >= 0
        Linear sliding-variable feedback (exponential reaching), same units as ``K`` per
        unit of S.
    phi : per joint, > 0
        Boundary-layer width (used by ``sat`` and ``tanh``).
    switching : "sign" | "sat" | "tanh"
    surface : "pd" | "pid"
    gain_units : "torque" | "acceleration"
    integral : "continuous" | "sum"
        Error integral of the PID surface: time integral or running sum of samples.
    model : Puma560
        The controller's nominal model.
    """

    lam: tuple[float, float, float] = (1.0, 6.0, 8.0)
    K: tuple[float, float, float] = (10.0, 10.0, 10.0)
    K_D: tuple[float, float, float] = (0.0, 0.0, 0.0)
    phi: tuple[float, float, float] = (0.1, 0.1, 0.1)
    switching: str = "sat"
    surface: str = "pd"
    gain_units: str = "torque"
    integral: str = "continuous"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    #: the gains vector, in order (the law functions index it with these widths)
    gains: ClassVar[tuple[tuple[str, int | str], ...]] = (
        ("lam", "n"), ("K", "n"), ("K_D", "n"), ("phi", "n"))
    law_n = staticmethod(smc_law_n)
    state_size: ClassVar[int | str] = "n"
    diagnostics: ClassVar[tuple[tuple[str, int | str], ...]] = (("S", "n"), ("V", 1), ("eta", "n"))

    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "J.-J. E. Slotine and W. Li, Applied Nonlinear Control, Prentice Hall, 1991, "
        "ch. 7 (eqs. 7.3, 7.19: surface, switching and boundary layer); as the paper's "
        "SMC, eqs. 14-27 (interpreted in experiment-spec sec. 2.1)")
    units: ClassVar = {"lam": "1/s", "K": "N m (or rad/s^2)", "K_D": "N m s/rad (or 1/s)",
                       "phi": "rad/s"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "K": sl.log_range(0.1, 300.0),
        "phi": sl.PHI_RANGE,
        "switching": "sat"}

    def __post_init__(self) -> None:
        self._resolve_joint_defaults("smc")
        sl.validate_sliding_gains(self)
        choice("surface", self.surface, tuple(SURFACES))


    def options(self) -> tuple[int, ...]:
        return (sl.SWITCHING[self.switching], SURFACES[self.surface],
                sl.GAIN_UNITS[self.gain_units], sl.INTEGRAL[self.integral])

    def needs_tanh(self) -> bool:
        return self.switching == "tanh"
