"""An integral sliding-mode controller written outside ltsmc, run by its compiled engine.

    S   = lam e + ed + ki I          (I the error integral, a state of the law)
    tau = M^(q) (qdd_d + lam ed + ki e) + N^(q, qd) + K sat(S / phi)

The law is one function of the law interface (``ltsmc.controllers.interface``): the
context ``c`` (measured state, reference, dt, the law's state), the gains ``g`` by the
names declared below, the nominal model ``m`` (RNEA on an arm, the explicit formulas on the
paper's PUMA) and the diagnostics ``d`` by name.  ``l`` runs over the lanes (runs) of a
block, innermost, so that the engine vectorises the law across runs.
"""

from dataclasses import dataclass, field
from typing import ClassVar

from numba.extending import register_jitable

from ltsmc.controllers import Controller, interface as law
from ltsmc.models import Puma560


@register_jitable(error_model="numpy")
def integral_smc_law(c, g, m, d, lanes):
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            integral = law.integrate_error(0, c.st[i, l], e, c.dt)
            s = g.lam[i, l] * e + ed + g.ki[i, l] * integral
            c.sn[i, l] = integral                      # the new state (c.st is the old)
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + g.lam[i, l] * ed + g.ki[i, l] * e  # desired acceleration
            m.RB[i, l] = g.K[i, l] * law.switch(law.SAT, s, g.phi[i, l], c.allow_tanh)
    # tau = M^ A + N^ + RB, and the diagnostics S, V = S^T M^ S / 2, eta = K / M^_ii
    law.sliding_output(m, c, g.K, 0, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class IntegralSMC(Controller):
    """Integral SMC; gains per joint: lam (1/s), K (N m), ki (1/s^2), phi (rad/s)."""

    lam: tuple = (1.0, 6.0, 8.0)
    K: tuple = (10.0, 10.0, 10.0)
    ki: tuple = (0.25, 9.0, 16.0)
    phi: tuple = (0.1, 0.1, 0.1)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("K", "n"), ("ki", "n"), ("phi", "n"))
    state_size: ClassVar = "n"
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    joint_specific_defaults: ClassVar = ("lam", "ki")
    law_n = staticmethod(integral_smc_law)

    def __post_init__(self) -> None:
        self.validate_gains("integral-smc", positive=("lam", "K", "phi"), nonneg=("ki",))
