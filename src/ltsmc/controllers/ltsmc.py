"""Linear error-based tuning sliding-mode control, LTSMC (paper eq. 41; spec §2.2).

Per joint::

    a        = K_alpha e + ed + (K_alpha^2 / 2) I        (the paper's alpha before bounding)
    alpha    = bound(a) in [alpha_min, alpha_max]        (alpha_law, below)
    lam_tune = lam alpha
    S        = lam_tune e + ed
    tau      = M^(q) (qdd_d + lam_tune ed) + N^(q, qd) + K psi(S) + K_D S

``alpha_law``: ``"abs-clip"`` clip(|a|, lo, hi) (default); ``"clip"`` clip(a, lo, hi);
``"normalized"`` clip(|a| / (K_alpha |dr|), lo, hi) with ``dr`` the commanded step size;
``"tanh"`` lo + (hi - lo) tanh(|a|); ``"unbounded"`` alpha = a (the printed eq. 41 read
literally, bounds ignored).

``alpha_on``: ``"surface"`` (default, eq. 41: lam_tune = lam alpha, above) or
``"boundary-layer"`` (a reading the paper's words also allow: the surface keeps lam, and
alpha scales the boundary layer, psi(S / (alpha phi)); only sat/tanh switching have one).  The term ``d(lam_tune)/dt e`` of dS/dt is left out
of the equivalent control (lam_tune treated as slowly varying, as the paper does).
The paper's recursive reading ``lam_k = lam_{k-1} alpha_k`` drives lam to 0 geometrically
and is not offered.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba.extending import register_jitable

from ..util.validation import ParameterError, choice, finite, per_joint, positive
from ..models import Puma560
from . import _sliding as sl
from . import interface as li
from .base import ArmOption, Controller

# the options tuple's layout (the gains are named: ``gains`` below)
_SW, _UNITS, _LAW, _INTEG, _ON = 0, 1, 2, 3, 4
ALPHA_LAWS = {"abs-clip": 0, "clip": 1, "normalized": 2, "tanh": 3, "unbounded": 4}
ALPHA_ON = {"surface": 0, "boundary-layer": 1}


@register_jitable(**sl.JIT)
def alpha_of(law, a, lo, hi, k_alpha, step, allow_tanh):
    """The tuning factor alpha of the error measure ``a = K_alpha e + ed + K_alpha^2 I / 2``
    (spec §2.2) under the alpha law ``law`` (:data:`ALPHA_LAWS`), bounds ``lo, hi``."""
    if law == 0:
        return np.minimum(np.maximum(np.abs(a), lo), hi)
    if law == 1:
        return np.minimum(np.maximum(a, lo), hi)
    if law == 4:
        return a + 0.0 * lo        # the literal eq. 41: alpha = a, no bound
    if law == 2 or not allow_tanh:
        return np.minimum(np.maximum(np.abs(a) / (k_alpha * step), lo), hi)
    return lo + (hi - lo) * np.tanh(np.abs(a))


@register_jitable(**sl.JIT)
def ltsmc_law_n(c, g, m, d, lanes):
    """LTSMC on any arm (the law interface, :mod:`ltsmc.controllers.interface`):

        alpha = alpha_law(K_alpha e + ed + K_alpha^2 I / 2)
        lam_t = lam alpha (or phi_t = phi alpha on the boundary layer), S = lam_t e + ed
        tau = M^ (qdd_d + lam_t ed) + N^ + K psi(S / phi_t) + K_D S
    """
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            integral = li.integrate_error(c.o[_INTEG], c.st[i, l], e, c.dt)
            ka = g.K_alpha[0, l]
            alpha = alpha_of(c.o[_LAW], ka * e + ed + 0.5 * ka * ka * integral,
                             g.alpha_bounds[0, l], g.alpha_bounds[1, l], ka,
                             g.step_size[i, l], c.allow_tanh)
            lam = g.lam[i, l]
            phi = g.phi[i, l]
            if c.o[_ON] == 0:
                lam_t = lam * alpha
            else:
                lam_t = lam + 0.0 * alpha
                phi = phi * alpha
            s = lam_t * e + ed
            c.sn[i, l] = integral
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam_t * ed
            m.RB[i, l] = (g.K[i, l] * li.switch(c.o[_SW], s, phi, c.allow_tanh)
                          + g.K_D[i, l] * s)
            d.alpha[i, l] = alpha
            d.lambda_tune[i, l] = lam_t
    li.sliding_output(m, c, g.K, c.o[_UNITS], d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class LTSMC(Controller):
    """LTSMC; defaults follow spec §2.2 (sign switching, K_alpha = 0.5, abs-clip).

    Parameters
    ----------
    lam, K, K_D, phi, gain_units, integral
        As for :class:`ltsmc.controllers.SMC` (``phi`` only matters for sat/tanh).
    switching : "sign" | "sat" | "tanh"
        Default ``"sign"``: the paper claims no boundary layer is needed.
    K_alpha : > 0
        The paper's unnamed coefficient "K" of the tuning law.
    alpha_law : "abs-clip" | "clip" | "normalized" | "tanh" | "unbounded"
    alpha_on : "surface" | "boundary-layer"
        What alpha tunes: the surface slope (eq. 41) or the boundary-layer width.
    alpha_bounds : (low, high), 0 < low <= high
    step_size : per joint, > 0
        ``|dr|`` of the ``"normalized"`` law (commanded motion per joint).
    """

    lam: tuple[float, float, float] = (1.0, 6.0, 8.0)
    K: tuple[float, float, float] = (10.0, 10.0, 10.0)
    K_D: tuple[float, float, float] = (0.0, 0.0, 0.0)
    phi: tuple[float, float, float] = (0.1, 0.1, 0.1)
    switching: str = ArmOption("sign")   # the paper's; an arm file may set another
    gain_units: str = "torque"
    K_alpha: float = 0.5
    alpha_law: str = "abs-clip"
    alpha_bounds: tuple[float, float] = (0.5, 1.0)
    alpha_on: str = "surface"
    integral: str = "continuous"
    step_size: tuple[float, float, float] = (5.0, 5.0, 5.0)
    model: Puma560 = field(default_factory=Puma560, compare=False, repr=False)

    #: the gains vector, in order (the law functions index it with these widths)
    gains: ClassVar[tuple[tuple[str, int | str], ...]] = (
        ("lam", "n"), ("K", "n"), ("K_D", "n"), ("phi", "n"), ("K_alpha", 1),
        ("alpha_bounds", 2), ("step_size", "n"))
    law_n = staticmethod(ltsmc_law_n)
    state_size: ClassVar[int | str] = "n"
    diagnostics: ClassVar[tuple[tuple[str, int | str], ...]] = (
        ("S", "n"), ("V", 1), ("eta", "n"), ("alpha", "n"), ("lambda_tune", "n"))

    joint_specific_defaults: ClassVar[tuple[str, ...]] = ("lam",)
    citation: ClassVar[str] = (
        "F. Piltan et al., \"Methodology of Robust Linear On-line High Speed Tuning for "
        "Stable Sliding Mode Controller: Applied to Nonlinear System\" (the paper "
        "reproduced here; 2012 or later, its newest references being of 2012), eq. 41, "
        "interpreted in experiment-spec sec. 2.2")
    units: ClassVar = {"lam": "1/s", "K": "N m", "K_D": "N m s/rad", "phi": "rad/s",
                       "K_alpha": "1/s", "alpha_bounds": "1", "step_size": "rad"}
    tuning_space: ClassVar = {
        "lam": sl.LAM_RANGE,
        "K": sl.log_range(0.1, 300.0),
        "K_alpha": {"low": 0.01, "high": 20.0, "log": True}}
    from_scenario: ClassVar[tuple[str, ...]] = ("step_size",)

    @classmethod
    def scenario_fields(cls, reference) -> dict:
        """``step_size``: the reference's commanded motion per joint (``|dr|`` of the
        ``"normalized"`` tuning law), at least 1e-12."""
        return {"step_size": [max(a, 1e-12) for a in reference.amplitude.tolist()]}

    def __post_init__(self) -> None:
        self._resolve_joint_defaults("ltsmc")
        sl.validate_sliding_gains(self)
        object.__setattr__(self, "K_alpha", positive("K_alpha", self.K_alpha))
        object.__setattr__(self, "step_size", per_joint("step_size", self.step_size, positive,
                                                           n=self.n))
        choice("alpha_law", self.alpha_law, tuple(ALPHA_LAWS))
        choice("alpha_on", self.alpha_on, tuple(ALPHA_ON))
        if self.alpha_on == "boundary-layer" and self.switching == "sign":
            raise ParameterError("alpha_on", '"boundary-layer" needs switching = "sat" or '
                                 '"tanh" (sign has no boundary layer)', self.alpha_on)
        b = self.alpha_bounds
        if not isinstance(b, (list, tuple)) or len(b) != 2:
            raise ParameterError("alpha_bounds", "must be a list [low, high]", b)
        lo, hi = finite("alpha_bounds", b[0]), finite("alpha_bounds", b[1])
        if not (0 < lo <= hi):
            raise ParameterError("alpha_bounds", "must satisfy 0 < low <= high", list(b))
        object.__setattr__(self, "alpha_bounds", (lo, hi))


    disguise_diagnostics: ClassVar[tuple[str, ...]] = ("alpha",)
    #: share of post-step samples at one bound of alpha, on every joint, from which the
    #: law is reported as SMC
    DISGUISE_SHARE: ClassVar[float] = 0.99

    def disguised_as(self, post: dict) -> dict | None:
        """SMC, when alpha sits at one of its bounds ``c`` in at least
        :attr:`DISGUISE_SHARE` of the post-step samples on every joint: then, after the
        step, ``lam_tune = lam c`` (or ``phi c`` on the boundary layer) and the law is SMC
        with the same switching, K, K_D, gain units and integral, and ``lam c`` (or ``phi
        c``); a bound held in every sample makes it that SMC exactly (up to the samples
        before the step)."""
        a = np.asarray(post["alpha"])
        if a.size == 0:
            return None
        lo, hi = self.alpha_bounds
        for c in (hi, lo):
            share = (a == c).mean(axis=(0, 1))
            if np.all(share >= self.DISGUISE_SHARE):
                break
        else:
            return None
        d = self.describe()
        on_layer = self.alpha_on == "boundary-layer"
        changes = {"controller.type": "smc",
                   "controller.lam": list(d["lam"]) if on_layer else
                   [float(x) * c for x in d["lam"]],
                   "controller.phi": [float(x) * c for x in d["phi"]] if on_layer else
                   list(d["phi"]),
                   **{f"controller.{k}": d[k] for k in ("K", "K_D", "switching",
                                                       "gain_units", "integral")}}
        where = "boundary layer φ" if on_layer else "surface slope λ"
        pct = " / ".join(f"{100 * x:.4g}" for x in share)
        return {"changes": changes, "share": share.tolist(), "alpha": float(c),
                "evidence": f"α = {c:g} (its {'upper' if c == hi else 'lower'} bound) in "
                            f"{pct} % of the post-step samples (joints in order), so after "
                            f"the step the law is SMC-{self.switching} with its {where} "
                            f"× {c:g}"}

    def options(self) -> tuple[int, ...]:
        return (sl.SWITCHING[self.switching], sl.GAIN_UNITS[self.gain_units],
                ALPHA_LAWS[self.alpha_law], sl.INTEGRAL[self.integral], ALPHA_ON[self.alpha_on])

    def needs_tanh(self) -> bool:
        return self.switching == "tanh" or self.alpha_law == "tanh"
