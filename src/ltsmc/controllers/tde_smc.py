"""Time-delay-estimation SMC: model-free, from the previous sample's torque and
acceleration (Hsia & Gao 1990; Youcef-Toumi & Ito 1990), with a sliding term::

    S     = lam e + ed
    dq_f  = (1 - a) dq_f + a (qd - qd_prev)            (a = 1: no filter)
    tau_f = (1 - a) tau_f + a tau_pair
    H^    = tau_f - Mbar dq_f / dt                     (0 at the first sample)
    tau   = Mbar (qdd_d + lam ed + K_a sat(S / phi)) + H^
    Mbar  = m_scale diag M^(0)                         (a constant diagonal inertia)

The arm is ``Mbar qdd + H = tau`` with ``H = (M - Mbar) qdd + N - d`` lumping everything the
constant ``Mbar`` leaves out — the rest of the inertia, Coriolis, gravity, friction and the
disturbance; time-delay estimation takes ``H`` from one sample ago, where the torque and the
acceleration (the backward difference of the measured speed over that sample) are known.
The law never reads the nominal model's dynamics; ``diag M^(0)`` only sets the scale of
``Mbar``.  With an exact estimate the error obeys ``S' = -K_a sat(S/phi)``.

**Which torque.**  The speed difference ``qd_k - qd_{k-1}`` is the arm's response to the
torque the drive *applied* over that sample, ``Context.ta``: ``pairing = "applied"``
(default) pairs the two.  ``"command"`` pairs it with the law's own previous command, the
published form read literally: in a loop with ``[sensor] delay`` or a saturating drive
that command is not what moved the arm, the estimate absorbs the mismatch, and the
estimate's error recursion loses its stable range (the test measures it); under a
torque limit the command then winds up without bound.

**Stability.**  The estimate's error recursion is stable when ``||I - M(q)^-1 Mbar|| <
1`` (Hsia & Gao's condition; for one joint ``0 < Mbar / M < 2``); tests/test_family.py
measures the range on one joint in the loop with a sample of delay.
The default ``m_scale = 0.1`` meets it on every shipped arm over its joint ranges
(largest eigenvalue modulus of ``I - M^-1 Mbar`` over 200 random poses: planar-2 0.95,
puma560-6 0.93, panda 0.997); 0.5 breaks it on planar-2 (3.3) and the Panda (4.3), where
``M(0)`` is the arm stretched out and ``M`` shrinks elsewhere.

**The filter, and why it is on by default.**  ``accel_cutoff`` (Hz per joint, default
20, 0: none) low-passes the speed change, and the paired torque with the same filter so
that the two stay matched: the backward-Euler discretisation of ``1 / (1 + s / (2 pi
f))``, ``a = w dt / (1 + w dt)``, ``w = 2 pi f``.  With a sample of delay the torque
applied over [t_{k-1}, t_k] is the command of sample k - 2, and on one joint the
estimate's recursion becomes ``tau_k = (1 - Mbar / M) tau_{k-2} + ...``: poles at
``+-sqrt(1 - Mbar / M)``, the minus one a mode at the Nyquist frequency that is barely
damped where ``Mbar`` is small against ``M`` (the default ``m_scale = 0.1``: ``|z| =
0.95``).  The speed difference of an encoder excites it (one count of an 18-bit encoder
at 1 kHz is 0.024 rad/s, 24 rad/s^2 of acceleration): unfiltered, on the paper's PUMA
with such encoders and a sample of delay, the torque TV was 1.7e6 N m/s on joint 2
against 3.0e3 at 20 Hz (the command pairing, which has no such mode, 6.9e3
unfiltered).  The 20 Hz filter (a fiftieth of the paper's 1 kHz loop) damps it and keeps
Hsia's range on one joint (tests/test_windup.py).

**The differentiator's acceleration.**  ``acceleration = "sensor"`` replaces the speed
difference by ``dt`` times the acceleration estimate ``z2`` of Levant's second-order
differentiator (``[sensor] velocity = "levant"``, ``velocity_order = 2``; the law's
context ``c.qdd``); the filter (``accel_cutoff``, 0 for none) still runs on both it and
the paired torque.  The estimate is of the acceleration at the sample, the speed
difference of its mean over the sample before; both are paired with the torque applied
over that sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import ParameterError, choice
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


_PAIRING, _ACCEL = 0, 1             # options: the torque paired, the acceleration used
PAIRINGS = {"applied": 0, "command": 1}
ACCELERATIONS = {"difference": 0, "sensor": 1}


@register_jitable(**sl.JIT)
def tde_smc_law_n(c, g, m, d, lanes):
    """TDE-SMC (the law interface): ``H^ = tau_f - Mbar dq_f / dt`` from the filtered
    torque paired with the measured speed change (or ``dt`` times the sensor's
    acceleration, ``acceleration = "sensor"``), ``tau = Mbar (qdd_d + lam ed + K_a
    sat(S/phi)) + H^``; no model call.  State: the previous command (n rows), the
    previous speed (n), the filtered speed change (n), the filtered torque (n), a
    started flag (1)."""
    n = c.n
    own = 1.0 * c.o[_PAIRING]
    for i in range(n):
        for l in lanes:
            first = 1.0 - c.st[4 * n, l]
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            mb = g.Mbar[i, l]
            w = 2.0 * np.pi * g.accel_cutoff[i, l] * c.dt
            a = w / (1.0 + w) + (g.accel_cutoff[i, l] == 0.0)     # 1: no filter
            pair = own * c.st[i, l] + (1.0 - own) * c.ta[i, l]
            if c.o[_ACCEL] == 1:                # the differentiator's, over one sample
                raw = c.qdd[i, l] * c.dt
            else:                               # the measured speed's change
                raw = c.qd[i, l] - c.st[n + i, l]
            dq = (1.0 - a) * c.st[2 * n + i, l] + a * raw
            tq = (1.0 - a) * c.st[3 * n + i, l] + a * pair
            h = (1.0 - first) * (tq - mb * dq / c.dt)
            u = c.rdd[i] + lam * ed + g.K_a[i, l] * li.switch(li.SAT, s, g.phi[i, l], False)
            tau = mb * u + h
            c.tau[i, l] = tau
            c.sn[i, l] = tau
            c.sn[n + i, l] = c.qd[i, l]
            c.sn[2 * n + i, l] = (1.0 - first) * dq
            c.sn[3 * n + i, l] = (1.0 - first) * tq
            d.S[i, l] = s
            d.H[i, l] = h
    for l in lanes:
        c.sn[4 * n, l] = 1.0 + 0.0 * c.st[4 * n, l]


@dataclass(frozen=True)
class TDESMC(Controller):
    """Time-delay-estimation SMC: model-free; ``m_scale`` sets the constant inertia."""

    lam: tuple[float, ...] = (5.0, 5.0, 5.0)
    K_a: tuple[float, ...] = (20.0, 20.0, 20.0)
    phi: tuple[float, ...] = (0.05, 0.05, 0.05)
    m_scale: tuple[float, ...] = (0.1, 0.1, 0.1)
    accel_cutoff: tuple[float, ...] = (20.0, 20.0, 20.0)
    pairing: str = "applied"
    acceleration: str = "difference"
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("K_a", "n"), ("phi", "n"), ("Mbar", "n"),
                       ("accel_cutoff", "n"))
    law_n = staticmethod(tde_smc_law_n)
    layer_always: ClassVar = True
    state_size: ClassVar = "4n+1"
    per_joint_keys: ClassVar = ("m_scale",)
    diagnostics: ClassVar = (("S", "n"), ("H", "n"))
    citation: ClassVar[str] = (
        "T. C. Hsia and L. S. Gao, \"Robot manipulator control using decentralized linear "
        "time-invariant time-delayed joint controllers\", Proc. IEEE ICRA, 1990, "
        "pp. 2070-2075; K. Youcef-Toumi and O. Ito, \"A time delay controller for systems "
        "with unknown dynamics\", ASME J. Dyn. Syst. Meas. Control 112(1), 1990, "
        "pp. 133-142 (H^(t) = tau(t - L) - Mbar qdd(t - L))")
    units: ClassVar = {"lam": "1/s", "K_a": "rad/s^2", "phi": "rad/s", "m_scale": "1",
                       "Mbar": "kg m^2", "accel_cutoff": "Hz"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "K_a": sl.KA_RANGE,
        "phi": sl.PHI_RANGE,
        "m_scale": sl.log_range(0.05, 1.5)}


    @property
    def Mbar(self) -> tuple[float, ...]:
        """The constant inertia, ``m_scale diag M^(0)`` of the nominal model, kg m^2."""
        return tuple(float(s * v) for s, v in zip(self.m_scale,
                                                  self.nominal_mass_diagonal()))

    def __post_init__(self) -> None:
        self.validate_gains("tde-smc", positive=("lam", "K_a", "phi", "m_scale"),
                            nonneg=("accel_cutoff",))
        choice("pairing", self.pairing, tuple(PAIRINGS))
        choice("acceleration", self.acceleration, tuple(ACCELERATIONS))

    def options(self) -> tuple[int, ...]:
        return (PAIRINGS[self.pairing], ACCELERATIONS[self.acceleration])

    def check_sensor(self, sensor) -> None:
        """``acceleration = "sensor"`` reads Levant's second-order differentiator."""
        if self.acceleration == "sensor" and not (
                sensor.velocity == "levant" and sensor.velocity_order == 2):
            raise ParameterError("controller.acceleration", 'is "sensor": it needs [sensor] '
                                 'velocity = "levant" with velocity_order = 2 (the sensor '
                                 'that estimates the acceleration); or give "difference"',
                                 self.acceleration)
