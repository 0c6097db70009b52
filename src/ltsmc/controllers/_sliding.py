"""Pieces shared by the sliding-mode family, written once for numpy and numba.

Law functions are written on per-joint components of *lane-major* arrays: ``q[i, l]`` is
joint ``i`` of lane ``l``.  In numpy ``l`` is ``slice(None)`` (every run of the batch at
once); inside the compiled engine ``l`` is one run of a block, and the engine's loop over
lanes is what LLVM vectorises.  Discrete options (switching function, units, ...) are a
tuple of ints shared by the whole batch, never per-run floats.

``allow_tanh`` is a compile-time switch of the engine: a loop over lanes that contains a
call to ``tanh`` (libm) cannot be vectorised, so the engine runs laws whose options need
no tanh with ``allow_tanh=False`` (the tanh branch is then dead code) and the others with
``True``.  numpy always passes ``True``.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from .._validation import choice, nonneg, per_joint, positive

from . import interface as _li
from ..models import _puma560_formulas as F

# Codes of the discrete options (parsed once from names at the edge).
SWITCHING = {"sign": 0, "sat": 1, "tanh": 2}
GAIN_UNITS = {"torque": 0, "acceleration": 1}
INTEGRAL = {"continuous": 0, "sum": 1}
TANH = SWITCHING["tanh"]

terms = F.terms
bias = F.bias
mass_times = F.mass_times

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


psi = _li.switch                    # switching function (SIGN, SAT, TANH)
integrate_error = _li.integrate_error


@register_jitable(**JIT)
def model_torque(t, n, a0, a1, a2, r0, r1, r2, accel_units):
    """``M a + N + r`` (torque units) or ``M (a + r) + N`` (acceleration units).

    Written without a branch (``u`` = 1.0 or 0.0 selects; multiplying by 0 or 1 and adding
    0 are exact, so each case gives exactly the formula it names): a branch on a run-time
    option around two matrix products keeps LLVM from vectorising the loop over runs."""
    u = 1.0 * accel_units
    m0, m1, m2 = mass_times(t, a0 + u * r0, a1 + u * r1, a2 + u * r2)
    v = 1.0 - u
    return m0 + n[0] + v * r0, m1 + n[1] + v * r1, m2 + n[2] + v * r2


@register_jitable(**JIT)
def lyapunov(t, s0, s1, s2):
    """``V = 1/2 S^T M S`` with the controller's nominal M."""
    m0, m1, m2 = mass_times(t, s0, s1, s2)
    return 0.5 * (s0 * m0 + s1 * m1 + s2 * m2)


@register_jitable(**JIT)
def reach_rate(t, k, i, accel_units):
    """Guaranteed reaching rate of |S_i| from the switching gain alone: K_i / M_ii (torque
    units) or K_i (acceleration units); the reaching-time bound is |S_i(0)| / rate.
    Branch-free, as :func:`model_torque`."""
    u = 1.0 * accel_units
    mii = t[0] if i == 0 else (t[3] if i == 1 else t[5])
    return u * k + (1.0 - u) * (k / mii)


@register_jitable(**JIT)
def sliding_output(ph, q, qd, a0, a1, a2, r0, r1, r2, s0, s1, s2, k0, k1, k2, accel_units,
                   tau, dg, l):
    """The common tail of the sliding laws: ``tau = M^ a + N^ + r`` (or ``M^ (a + r) + N^``)
    and the diagnostics ``S`` (dg[0:3]), ``V`` (dg[3]) and the reaching rate of the
    switching gains ``k`` (dg[4:7])."""
    t = terms(ph, l, q[1, l], q[2, l])
    n = bias(t, qd[0, l], qd[1, l], qd[2, l])
    tau[0, l], tau[1, l], tau[2, l] = model_torque(t, n, a0, a1, a2, r0, r1, r2, accel_units)
    dg[0, l], dg[1, l], dg[2, l] = s0, s1, s2
    dg[3, l] = lyapunov(t, s0, s1, s2)
    dg[4, l] = reach_rate(t, k0, 0, accel_units)
    dg[5, l] = reach_rate(t, k1, 1, accel_units)
    dg[6, l] = reach_rate(t, k2, 2, accel_units)


# --------------------------------------------------------------------- n-joint arms
# On a generic arm the nominal model is the arm's RNEA/CRBA (``ltsmc.arms._rbd``), and the
# laws loop over joints.  ``nm`` is the nominal model and its scratch space, one tuple:
#   (mdh, n, ph (n_params, lanes), W (NW, n, lanes), A, RB, S, T (n, lanes), M (n, n, lanes))
# ``mdh`` is the arm's DH convention (0 standard, 1 modified), or EXPLICIT (-1) for the
# paper's explicit PUMA model (n = 3, ``ph`` its constants), so that a law written in this
# n-joint form also runs on the paper's benchmark.  A law writes the per-joint desired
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
                     dg[n + 1:2 * n + 1], (l,))
