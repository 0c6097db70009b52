"""Back-of-the-envelope physics the report checks against the simulations.

Each function is a prediction or a bound from the model and the gains; the report puts it
beside the measured value, so no number in the report's prose is typed by hand.

The rise-time bounds, for a joint ``j`` moving alone (the other joints held by their own
drives at their start pose, q = 0 as in the paper's start, and at rest), use the fact
that such a joint obeys ``M_jj(q) q''_j + c_jj(q) q'_j^2 + G_j(q) = tau_j``, where the
explicit model has ``c_jj = 0`` and ``M_jj`` independent of ``q_j`` (nothing but gravity
varies along the move; the code still evaluates the model at every state).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arms.arm import JOINT_RANGE_DEG
from ..models import Puma560, Puma560Constants

__all__ = ["coupled_layer_offsets", "sign_offset_bound", "bang_bang",
           "fastest_constant_acceleration_rise", "constant_acceleration_rise",
           "time_optimal_rise", "time_optimal_rises", "switching_acceleration_bound",
           "k_limited_rise",
           "JOINT_RANGE_DEG"]

#: The 10-90 % rise-time levels (fractions of the step), as ltsmc.records.metrics.rise_time.
RISE_LEVELS = (0.1, 0.9)


def coupled_layer_offsets(model: Puma560, q: NDArray[np.float64], K, phi, saturated: int,
                          sign: float) -> NDArray[np.float64]:
    """Sliding variables held inside the boundary layer by one saturated joint.

    With an exact model the SMC loop is ``M(q) dS/dt = -K sat(S / phi)`` (torque units).
    When joint ``s`` is saturated (``sat = sign``, its torque ``sign K_s``) and the others
    have settled inside their layers (``dS_i/dt = 0``), the torque vector must be ``M`` times
    a vector with only component ``s``: ``K_i S_i / phi_i = M_is a``, ``K_s sign = M_ss a``,
    so ``S_i = phi_i K_s M_is / (K_i M_ss) sign`` (and ``e_i = S_i / lambda_i`` once
    ``de_i/dt = 0``).  Returns the predicted ``S`` (component ``s`` is its layer edge)."""
    M = model.mass_matrix(np.asarray(q, dtype=float))
    K = np.broadcast_to(np.asarray(K, dtype=float), (3,))
    phi = np.broadcast_to(np.asarray(phi, dtype=float), (3,))
    return phi * K[saturated] * M[:, saturated] / (K * M[saturated, saturated]) * sign


def sign_offset_bound(K: float, dt: float, m_ii: float, lam: float) -> float:
    """Largest steady offset of e a sampled sign law allows on a decoupled joint.

    Sampled, ``S_(k+1) = S_k - (K dt / M_ii) sign(S_k)``: S settles into a period-2 cycle
    of amplitude ``K dt / M_ii`` whose centre can sit anywhere within half of it, so the mean
    of S is at most ``K dt / (2 M_ii)`` from 0 and e = S / lambda on the surface."""
    return K * dt / (2.0 * m_ii * lam)


def bang_bang(model: Puma560, step: float, rise: float, joints=(0, 1, 2),
              n: int = 4001) -> dict:
    """Torque a bang-bang move of ``step`` rad needs for a 10-90 % rise in ``rise`` s.

    Constant acceleration ``+a`` for ``T/2`` then ``-a`` for ``T/2`` covers ``a T^2 / 4``;
    its 10-90 % time is ``T (1 - 2 sqrt(0.05))``, so ``T = rise / (1 - 2 sqrt(0.05))`` and
    ``a = 4 step / T^2``.  The joints in ``joints`` move together on that profile from
    q = 0 (the others stay at 0); the torque is the model's inverse dynamics.  Returns
    ``T``, ``a`` and the peak ``|tau|`` per joint."""
    T = rise / (1.0 - 2.0 * math.sqrt(0.05))
    a = 4.0 * step / T ** 2
    t = np.linspace(0.0, T, n)
    first = t <= T / 2
    x = np.where(first, 0.5 * a * t ** 2, step - 0.5 * a * (T - t) ** 2)
    v = np.where(first, a * t, a * (T - t))
    acc = np.where(first, a, -a)
    mask = np.zeros(3)
    mask[list(joints)] = 1.0
    tau = model.inverse_dynamics(x[:, None] * mask, v[:, None] * mask, acc[:, None] * mask)
    return {"T": T, "a": a, "peak_tau": np.abs(tau).max(axis=0)}


def fastest_constant_acceleration_rise(model: Puma560, step: float, limit, joint: int,
                                       lo: float = 0.01, hi: float = 20.0) -> float:
    """The shortest 10-90 % rise of a *constant-acceleration* bang-bang move (``+a`` then
    ``-a``, :func:`bang_bang`) of ``joint`` alone (the others at 0) whose inverse-dynamics
    torque stays within ``limit[joint]`` along the whole profile, by bisection on the rise.

    Not the fastest move the drive allows: with gravity the joint can accelerate and brake
    at different rates; :func:`time_optimal_rise` is that bound, and never slower."""
    lim = float(np.asarray(limit)[joint])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if bang_bang(model, step, mid, joints=(joint,))["peak_tau"][joint] <= lim:
            hi = mid
        else:
            lo = mid
    return hi


def constant_acceleration_rise(step: float, accel: float, overshoot: float = 0.0) -> float:
    """10-90 % rise of a rest-to-rest move at constant acceleration ``+accel`` then
    ``-accel`` that stops at ``step (1 + overshoot)`` (closed form).

    Parameters
    ----------
    step
        Step size (rad); the 10 % and 90 % levels are fractions of it.
    accel
        Acceleration and braking magnitude (rad/s^2), > 0.
    overshoot
        Where the move stops, as a fraction of ``step`` past it; ``math.inf`` means it
        never brakes (accelerates all the way through the 90 % level).

    Returns
    -------
    float
        ``t90 - t10`` in s.  From rest, ``x = accel t^2 / 2`` up to the midpoint ``X / 2``
        of the stop ``X``, then ``X - x = accel (T - t)^2 / 2`` with ``T = 2 sqrt(X / accel)``;
        with ``overshoot = 0`` this is ``T (1 - 2 sqrt(0.05))``.
    """
    stop = step * (1.0 + overshoot)

    def t_at(x: float) -> float:
        if x <= stop / 2:
            return math.sqrt(2.0 * x / accel)
        return 2.0 * math.sqrt(stop / accel) - math.sqrt(2.0 * (stop - x) / accel)
    lo, hi = RISE_LEVELS
    return t_at(hi * step) - t_at(lo * step)


def _joint_alone(model: Puma560, joint: int, start: ArrayLike | None):
    """Pose and acceleration of ``joint`` moving alone from ``start`` (others held)."""
    q0 = np.zeros(3) if start is None else np.asarray(start, dtype=float).copy()

    def pose(x: float) -> NDArray[np.float64]:
        q = q0.copy()
        q[joint] += x
        return q

    def accel(x: float, v: float, tau: float) -> float:
        q, qd = pose(x), np.zeros(3)
        qd[joint] = v
        return (tau - float(model.bias(q, qd)[joint])) / float(model.mass_matrix(q)[joint, joint])
    return pose, accel


def time_optimal_rise(model: Puma560, step: float, limit, joint: int, overshoot: float = 0.0,
                      start: ArrayLike | None = None, rtol: float = 1e-12) -> dict:
    """The fastest 10-90 % rise of ``joint`` alone within its torque limit, with gravity.

    The joint starts at rest at ``start`` (default q = 0; the other joints are held there
    at rest, as in the paper's start) and must come to rest at ``step (1 + overshoot)``
    past it.  With the torque bounded by ``|tau| <= L`` the time-optimal rest-to-rest move
    is bang-bang: ``tau = +L`` (accelerate), then ``tau = -L`` (brake), switched once.
    Because every level is reached as fast as the drive allows (the speed at each position
    is the largest any admissible move can have there), the same move also minimises the
    10-90 % time among moves that do not pass the stop.

    The switch comes from the work-energy balance of the joint alone (its velocity terms do
    no work): ``L x_s - L (X - x_s) = P(X) - P(0)``, so ``x_s = (X + (P(X) - P(0)) / L) / 2``
    with ``P`` the model's potential energy along the joint.  The phase-plane trajectory is
    then integrated in time with the joint's own ``M_jj(q)`` and ``c_jj q'^2 + G_j(q)`` from
    the model (scipy ``solve_ivp``, DOP853, events at the switch, at the stop ``q' = 0``
    and at the 10 % and 90 % levels), and the stop is checked to land on ``X``.

    Parameters
    ----------
    model
        The explicit PUMA model.
    step
        Step size (rad), > 0.
    limit
        Torque limits per joint (N m), e.g. :data:`ltsmc.plant.actuators.PUMA560_PEAK_TORQUE`.
    joint
        Joint index (0, 1 or 2).
    overshoot
        Where the move stops, as a fraction of ``step`` past it (0.05: the tuning's 5 %).
    start
        Start pose (default q = 0).
    rtol
        Relative (and absolute) tolerance of the integration.

    Returns
    -------
    dict
        ``rise`` (s), ``t10``, ``t90``, ``switch`` (rad from the start), ``t_switch``,
        ``stop`` (where ``q' = 0``, rad from the start), ``T`` (the move's duration).

    Raises
    ------
    ValueError
        If the drive cannot accelerate the joint against gravity all the way to the switch.
    """
    from scipy.integrate import solve_ivp
    lim = float(np.asarray(limit, dtype=float)[joint])
    pose, accel = _joint_alone(model, joint, start)
    X = step * (1.0 + overshoot)
    P = lambda x: float(model.potential_energy(pose(x)))            # noqa: E731
    x_s = 0.5 * (X + (P(X) - P(0.0)) / lim)
    levels = [f * step for f in RISE_LEVELS]

    def crossing(level):
        ev = lambda t, y: y[0] - level                                  # noqa: E731
        ev.direction = 1
        return ev
    switch = lambda t, y: y[0] - x_s                                    # noqa: E731
    switch.terminal, switch.direction = True, 1
    halt = lambda t, y: y[1]                                            # noqa: E731
    halt.terminal, halt.direction = True, -1
    kw = dict(method="DOP853", rtol=rtol, atol=rtol * max(step, 1.0))
    t_max = 1e3
    up = solve_ivp(lambda t, y: (y[1], accel(y[0], y[1], lim)), (0.0, t_max), (0.0, 0.0),
                   events=[switch, halt] + [crossing(x) for x in levels], **kw)
    if not up.t_events[0].size:
        raise ValueError(f"joint {joint + 1}: the drive ({lim:g} N m) cannot carry the joint "
                         f"to its switching point {x_s:.4g} rad")
    t_s, y_s = float(up.t_events[0][0]), up.y_events[0][0]
    down = solve_ivp(lambda t, y: (y[1], accel(y[0], y[1], -lim)), (t_s, t_max), y_s,
                     events=[halt] + [crossing(x) for x in levels], **kw)
    stop = float(down.y_events[0][0][0])
    if abs(stop - X) > 1e-6 * X:
        raise ValueError(f"joint {joint + 1}: the move stops at {stop:.9g}, not {X:.9g} rad")
    t10, t90 = (float(np.concatenate([up.t_events[2 + i], down.t_events[1 + i]])[0])
                for i in range(2))
    return {"rise": t90 - t10, "t10": t10, "t90": t90, "switch": x_s, "t_switch": t_s,
            "stop": stop, "T": float(down.t_events[0][0])}


@functools.lru_cache(maxsize=16)
def time_optimal_rises(constants: Puma560Constants, step: float, limit: tuple[float, ...],
                       overshoot: float = 0.0) -> tuple[float, float, float]:
    """:func:`time_optimal_rise` of joints 1-3 from q = 0, cached (the report quotes the
    same figures in several sections).

    Parameters
    ----------
    constants
        The model's constants (hashable, e.g. ``Puma560Constants()``).
    step, limit, overshoot
        As for :func:`time_optimal_rise` (``limit`` a tuple).

    Returns
    -------
    tuple of float
        The 10-90 % rise per joint, s.
    """
    model = Puma560(constants)
    return tuple(time_optimal_rise(model, step, limit, j, overshoot)["rise"] for j in range(3))


def switching_acceleration_bound(model: Puma560, K, grid: int = 181
                                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The largest acceleration a switching torque ``|tau_k| <= K_k`` can give each joint,
    over every pose: ``a_j = max_q sum_k |(M(q)^-1)_jk| K_k``.

    The worst signs of the three switching torques are taken, so the bound holds for any
    ``psi`` with ``|psi_k| <= 1`` (sign, sat, tanh) and with all three joints moving.  ``M``
    does not depend on q1; the maximum over (q2, q3) is searched on a ``grid`` x ``grid``
    grid over the full circle and refined from its best point (Nelder-Mead).

    Parameters
    ----------
    model
        The explicit PUMA model.
    K
        Switching gains (N m), a number or one per joint.
    grid
        Grid points per angle.

    Returns
    -------
    accel, pose
        ``(3,)`` rad/s^2 and the ``(3, 3)`` poses where each maximum is attained.
    """
    from scipy.optimize import minimize
    K = np.broadcast_to(np.asarray(K, dtype=float), (3,))

    def f(j: int, q23: NDArray[np.float64]) -> NDArray[np.float64]:
        q = np.zeros(np.shape(q23)[:-1] + (3,))
        q[..., 1:] = q23
        return (np.abs(np.linalg.inv(model.mass_matrix(q))[..., j, :]) * K).sum(axis=-1)
    g = np.linspace(-np.pi, np.pi, grid, endpoint=False)
    Q = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1)
    accel, poses = np.empty(3), np.zeros((3, 3))
    for j in range(3):
        F = f(j, Q)
        best = Q[np.unravel_index(np.argmax(F), F.shape)]
        r = minimize(lambda x: -float(f(j, x)), best, method="Nelder-Mead",
                     options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000})
        x = r.x if -r.fun >= F.max() else best
        accel[j], poses[j, 1:] = float(f(j, x)), x
    return accel, poses


def k_limited_rise(model: Puma560, K, step: float) -> dict:
    """How fast a switching law whose only accelerating term is ``K psi`` can rise.

    Derivation.  SMC, and LTSMC under any reading of alpha, on the PD surface
    ``S = lam_t e + e'`` with ``lam_t >= 0`` (``lam_t = lam`` for SMC, ``lam alpha`` for
    LTSMC), gains in torque units and ``K_D = 0``, command
    ``tau = M^(q)(q''_d + lam_t e') + N^(q, q') + K psi(S)`` with ``|psi| <= 1``.  With the
    exact model (``M^ = M``, ``N^ = N``), no disturbance and, after the step,
    ``q''_d = q'_d = 0`` (so ``e' = -q'``), the closed loop is
    ``q'' = -lam_t q' + M(q)^-1 K psi``.  While joint j moves toward its target
    (``q'_j > 0``) the first term only brakes, so ``q''_j <= a_j``, the bound of
    :func:`switching_acceleration_bound`; hence ``q'_j^2 <= 2 a_j x_j`` (x_j the distance
    from the start) and the 10-90 % time is at least that of accelerating at ``a_j`` all
    the way, ``(sqrt(1.8 step) - sqrt(0.2 step)) / sqrt(a_j)``: ``rise``.  A move that must
    also stop at the target and brakes no harder than ``a_j`` (a rest-to-rest bang-bang at
    ``+-a_j``) takes ``rise_rest_to_rest``, but the damping term ``-lam_t q'`` can brake
    harder, so only ``rise`` bounds every such law.

    Where it does not hold: a PID surface (its equivalent control adds ``M (lam/2)^2 e``,
    which accelerates), ``K_D != 0`` (``K_D S`` accelerates), acceleration-unit gains
    (``K M psi``), a disturbance (add ``|d|`` to ``K``), ``lam_t < 0``, and the sampled
    loop when ``lam_t dt >= 1``: the damping term held over a sample then reverses q'
    instead of braking it (for ``lam_t dt > 2`` it amplifies it every sample).

    Parameters
    ----------
    model
        The explicit PUMA model.
    K
        Switching gains (N m), a number or one per joint.
    step
        Step size (rad).

    Returns
    -------
    dict
        ``accel`` (3,) rad/s^2, ``pose`` (3, 3), ``rise`` (3,) s (the bound) and
        ``rise_rest_to_rest`` (3,) s.
    """
    a, pose = switching_acceleration_bound(model, K)
    return {"accel": a, "pose": pose,
            "rise": np.array([constant_acceleration_rise(step, x, math.inf) for x in a]),
            "rise_rest_to_rest": np.array([constant_acceleration_rise(step, x) for x in a])}
