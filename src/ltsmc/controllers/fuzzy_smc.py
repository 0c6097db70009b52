"""Fuzzy sliding-mode control: Palm's fuzzy boundary layer, the rule base written out::

    S     = lam e + ed,   sigma = clip(S / phi, -1, 1)
    u_f   = K f(sigma),   f(x) = sign(x) (2 kappa min(|x|, 1/2) + 2 (1 - kappa) max(|x| - 1/2, 0))
    tau   = M^(q) (qdd_d + lam ed) + N^(q, qd) + u_f

The rule base (one input, as Palm's "diagonal form": a rule table on ``(e, ed)`` whose
entries depend only on the distance to the sliding line is a function of ``S``): five
triangular sets on ``sigma`` — NB, NS, ZE, PS, PB peaking at -1, -1/2, 0, 1/2, 1, each of
half-width 1/2 (NB and PB stay at 1 beyond +-1) — and five rules ``IF sigma is X THEN u is
X`` with singleton outputs ``-K, -kappa K, 0, kappa K, K``; product inference and the
weighted mean (the memberships sum to one), which is the piecewise-linear ``f`` above.
``kappa = 1/2`` makes ``f`` the saturation: the fuzzy layer is then the boundary layer of
Slotine & Sastry exactly.  ``kappa < 1/2`` lowers the gain near the surface (``2 kappa K /
phi`` per unit of ``S``) and raises it towards the layer's edge: less chattering from the
inner band, the same gain ``K`` outside.  The paper's authors (Piltan et al.) build many
variants on this structure; this is Palm's, with the output spacing as the one tunable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import between
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import Controller


@register_jitable(**sl.JIT)
def fuzzy_layer(sigma, kappa):
    """The rule base's output for ``sigma = S / phi``, in units of ``K`` (module doc)."""
    x = np.minimum(np.abs(sigma), 1.0)
    return np.sign(sigma) * (2.0 * kappa * np.minimum(x, 0.5)
                             + 2.0 * (1.0 - kappa) * np.maximum(x - 0.5, 0.0))


@register_jitable(**sl.JIT)
def fuzzy_smc_law_n(c, g, m, d, lanes):
    """Fuzzy SMC (the law interface): ``tau = M^ (qdd_d + lam ed) + N^ + K f(S/phi)``."""
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            lam = g.lam[i, l]
            s = lam * e + ed
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed
            m.RB[i, l] = g.K[i, l] * fuzzy_layer(s / g.phi[i, l], g.kappa[i, l])
    li.sliding_output(m, c, g.K, 0, d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class FuzzySMC(Controller):
    """Fuzzy SMC: a five-rule fuzzy boundary layer (Palm) in place of the saturation."""

    lam: tuple[float, ...] = (1.0, 6.0, 8.0)
    K: tuple[float, ...] = (50.0, 50.0, 50.0)
    phi: tuple[float, ...] = (0.1, 0.1, 0.1)
    kappa: tuple[float, ...] = (0.25, 0.25, 0.25)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    gains: ClassVar = (("lam", "n"), ("K", "n"), ("phi", "n"), ("kappa", "n"))
    law_n = staticmethod(fuzzy_smc_law_n)
    layer_always: ClassVar = True
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"))
    joint_specific_defaults: ClassVar = ("lam",)
    citation: ClassVar[str] = (
        "R. Palm, \"Robust control by fuzzy sliding mode\", Automatica 30(9), 1994, "
        "pp. 1429-1437 (the fuzzy controller as a nonlinear boundary layer of the sliding "
        "line; the paper's ref. [23])")
    units: ClassVar = {"lam": "1/s", "K": "N m", "phi": "rad/s", "kappa": "1"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "K": sl.log_range(0.1, 300.0),
        "phi": sl.PHI_RANGE,
        "kappa": {"low": 0.05, "high": 0.95, "per_joint": True}}


    def __post_init__(self) -> None:
        self.validate_gains("fuzzy-smc", positive=("lam", "K", "phi"),
                            joints={"kappa": between(0.0, 1.0)})
