"""Pieces shared by the sliding-mode family: the option codes, the gains' validation,
and the tails of the older per-lane law form (``ltsmc.controllers.sliding``).

Laws are written in the interface of :mod:`ltsmc.controllers.interface`.  Discrete options
(switching function, units, ...) are a tuple of ints shared by the whole batch, never
per-run floats.  ``allow_tanh`` is a compile-time switch of the engine: a loop over lanes
that contains a call to ``tanh`` (libm) cannot be vectorised, so the engine runs laws whose
options need no tanh with ``allow_tanh=False`` (the tanh branch is then dead code) and the
others with ``True``.  numpy always passes ``True``.
"""

from __future__ import annotations

from numba.extending import register_jitable

from ..util.validation import choice, nonneg, per_joint, positive

from . import interface as _li

# Codes of the discrete options (parsed once from names at the edge).
SWITCHING = {"sign": 0, "sat": 1, "tanh": 2}
GAIN_UNITS = {"torque": 0, "acceleration": 1}
INTEGRAL = {"continuous": 0, "sum": 1}
TANH = SWITCHING["tanh"]

JIT = dict(error_model="numpy")


def validate_sliding_gains(obj) -> None:
    """Normalise and check the gains shared by the sliding laws (on a frozen dataclass):
    ``lam``, ``K`` (> 0), ``K_D`` (>= 0), ``phi`` (> 0) per joint, and the options
    ``switching``, ``gain_units`` and ``integral``."""
    for name, check in (("lam", positive), ("K", positive), ("K_D", nonneg), ("phi", positive)):
        object.__setattr__(obj, name, per_joint(name, getattr(obj, name), check, n=obj.n))
    choice("switching", obj.switching, tuple(SWITCHING))
    choice("gain_units", obj.gain_units, tuple(GAIN_UNITS))
    choice("integral", obj.integral, tuple(INTEGRAL))


def log_range(low: float, high: float, per_joint: bool = True) -> dict:
    """A gain's search range for a law's ``tuning_space``, log scale (``[space]`` form)."""
    return {"low": low, "high": high, "log": True, "per_joint": per_joint}


#: the search ranges the sliding laws share: surface slope (1/s), switching gain in
#: acceleration units (rad/s^2), boundary layer (rad/s)
LAM_RANGE, KA_RANGE, PHI_RANGE = log_range(0.5, 50.0), log_range(0.1, 500.0), \
    log_range(1e-3, 1.0)


psi = _li.switch                    # switching function (SIGN, SAT, TANH)
integrate_error = _li.integrate_error


# ------------------------------------------------------------- the older per-lane form
# ``nm`` is the nominal model and its workspace (``interface.Model``, read by index in
# that form: (kind, n, params, W, A, RB, S, T, M)); a law writes the per-joint desired
# acceleration A, robust term RB and sliding variable S, then calls a tail below.
EXPLICIT = _li.EXPLICIT

# The per-lane tails of the older law form (15 positional arguments, one lane ``l``),
# kept so that laws written in it still run: each is the interface's call on lane (l,).
@register_jitable(**JIT)
def model_torque_n(nm, q, qd, accel_units, tau, l):
    """:func:`ltsmc.controllers.interface.model_torque` on lane ``l``."""
    _li.torque_of(nm, q, qd, tau, accel_units, (l,))


@register_jitable(**JIT)
def lyapunov_n(nm, dg, at, l):
    """``V = 1/2 S^T M^ S`` into ``dg[at, l]`` (after :func:`model_torque_n`)."""
    _li.mass_matrix(nm, (l,))
    _li.lyapunov(nm, dg[at:at + 1], (l,))


@register_jitable(**JIT)
def sliding_output_n(nm, q, qd, g, k_off, accel_units, tau, dg, l):
    """:func:`ltsmc.controllers.interface.sliding_output` on lane ``l``: diagnostics ``S``
    (dg[0:n]), ``V`` (dg[n]) and the reaching rate of the switching gains
    ``g[k_off:k_off + n]`` (dg[n+1:2n+1])."""
    n = nm[1]
    _li.sliding_tail(nm, q, qd, tau, g[k_off:k_off + n], accel_units, dg[0:n], dg[n:n + 1],
                     dg[n + 1:2 * n + 1], (l,), True)
