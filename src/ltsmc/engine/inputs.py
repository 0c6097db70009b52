"""The inputs of one batch of runs, made before the loop: every run's random streams, the
reference, disturbance and measurement noise sampled on the control grid, the PUMA plant's
per-run constants, the drives and friction as loop arrays, and a probe of the law (one
sample in numpy, so that a law that misuses its arrays fails here, clearly).

Randomness: run ``i`` of root seed ``s`` owns ``SeedSequence(s, spawn_key=(i,))``, whose
children 0, 1 and 2 drive the disturbance, the plant uncertainty and the measurement noise
(a child depends only on its index, so adding a stream never changes the others).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..util.validation import ParameterError, positive, positive_int
from ..plant.actuators import Actuator
from ..plant.transmission import RK4_REACH  # noqa: F401  (the plant's; re-exported here)
from ..plant.disturbances import NoDisturbance, hold_ratio
from ..models import Puma560
from ..plant.uncertainty import NoUncertainty

__all__ = ["RunStreams", "run_streams", "n_samples_for", "puma_plant_params",
           "SampledInputs", "sampled_inputs", "checked_actuator", "checked_sensor", "probe_law",
           "Q_MAX", "QD_MAX", "failure_message"]


class RunStreams(NamedTuple):
    disturbance: np.random.Generator
    uncertainty: np.random.Generator
    measurement: np.random.Generator


def run_streams(seed: int, run: int) -> RunStreams:
    """The generators of run ``run`` under root ``seed``."""
    ss = np.random.SeedSequence(seed, spawn_key=(run,))
    return RunStreams(*(np.random.default_rng(c) for c in ss.spawn(3)))


def n_samples_for(duration: float, control_dt: float) -> int:
    """Number of samples ``k = 0..N`` with ``N = duration / control_dt`` (must be integral)."""
    r = duration / control_dt
    n = round(r)
    if n < 1 or abs(r - n) > 1e-9 * max(1.0, r):
        raise ParameterError("simulation.duration", "must be a positive multiple of "
                             f"simulation.control_dt = {control_dt:g} s", duration)
    return n + 1


def puma_plant_params(controller, plant, uncertainty, streams, n_runs: int) -> np.ndarray:
    """The PUMA plant's constants per run, ``(1 or B, 26)``: ``plant`` (constants, a
    Puma560 holding one plant per run, or None for the controller's nominal model), each
    run's draw of ``uncertainty`` applied."""
    if isinstance(plant, Puma560) and plant.params.ndim == 2:
        if not isinstance(uncertainty, NoUncertainty):
            raise ParameterError("uncertainty", "cannot be combined with a batch of plants",
                                 type(uncertainty).__name__, show_value=False)
        if plant.params.shape[0] not in (1, n_runs):
            raise ParameterError("plant", f"must hold 1 or {n_runs} plants",
                                 plant.params.shape[0])
        P = np.ascontiguousarray(plant.params)
    else:
        if isinstance(plant, Puma560):
            base = plant.constants()
        elif plant is None:
            base = controller.model.constants()
        else:
            base = plant
        if isinstance(uncertainty, NoUncertainty):
            P = base.as_array()[None, :]
        else:
            P = np.stack([uncertainty.apply(base, s.uncertainty).as_array() for s in streams])

    return P


class SampledInputs(NamedTuple):
    """The validated simulation settings and the per-run inputs on the time grid, common to
    the PUMA path and the n-joint path."""

    control_dt: float
    duration: float
    substeps: int
    record_every: int
    runs: np.ndarray        # (B,) run indices
    t_all: np.ndarray       # (n_samples,)
    R: np.ndarray           # reference (n_samples, n) and its derivatives
    RD: np.ndarray
    RDD: np.ndarray
    ratio: int              # control samples per held disturbance value
    streams: list           # RunStreams of each run
    noise: np.ndarray       # held disturbance (B, n_held, n)
    meas: np.ndarray        # measurement noise (B, 1 or n_samples, 2n)


def sampled_inputs(reference, disturbance, measurement, n: int, duration, control_dt,
                   substeps, record_every, record_min: int, seed, runs, batch,
                   engine_name) -> SampledInputs:
    """Validate the settings (each error names its key) and draw every run's inputs from
    its own streams: reference on the grid ``k * control_dt``, held disturbance,
    measurement noise."""
    disturbance = disturbance if disturbance is not None else NoDisturbance()
    control_dt = positive("simulation.control_dt", control_dt)
    duration = positive("simulation.duration", duration)
    substeps = positive_int("simulation.substeps", substeps)
    record_every = positive_int("simulation.record", record_every, minimum=record_min)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError("simulation.seed", "must be an integer >= 0", seed)
    if runs is None:
        runs = range(positive_int("simulation.batch", batch))
    runs_arr = np.asarray(list(runs), dtype=np.int64)
    if runs_arr.ndim != 1 or runs_arr.size == 0 or (runs_arr < 0).any():
        raise ParameterError("runs", "must be a non-empty list of integers >= 0", list(runs))
    if engine_name not in ("fast", "fused", "reference"):
        raise ParameterError("engine", 'must be "fast", "fused" or "reference"', engine_name)
    n_t = n_samples_for(duration, control_dt)
    t_all = np.arange(n_t) * control_dt
    R, RD, RDD = (np.ascontiguousarray(a, dtype=np.float64) for a in reference.evaluate(t_all))
    hold = disturbance.sample_time(control_dt)
    ratio = hold_ratio(hold, control_dt)
    n_held = (n_t - 1) // ratio + 1
    streams = [run_streams(int(seed), int(r)) for r in runs_arr]
    noise = np.ascontiguousarray(np.stack([disturbance.values(s.disturbance, n_held, hold, n)
                                           for s in streams]))
    if measurement is None:
        meas = np.zeros((runs_arr.size, 1, 2 * n))
    else:
        if getattr(measurement, "joints", n) != n:
            raise ParameterError("measurement", f"must be for the plant's n = {n} joints",
                                 measurement.joints)
        meas = np.ascontiguousarray(np.stack([measurement.values(s.measurement, n_t)
                                              for s in streams]))
    return SampledInputs(control_dt, duration, substeps, record_every, runs_arr, t_all, R, RD,
                         RDD, ratio, streams, noise, meas)


def checked_actuator(actuator, n: int) -> Actuator:
    """The drives of an ``n``-joint plant (ideal when None), or one line naming the key."""
    return _checked("actuator", actuator, Actuator, n)


def _checked(key: str, obj, cls, n: int):
    """``obj`` (``cls(joints=n)`` when None) if it is a ``cls`` of ``n`` joints, or one
    line naming ``key``."""
    obj = obj if obj is not None else cls(joints=n)
    if not isinstance(obj, cls):
        raise ParameterError(key, f"must be an {cls.__module__}.{cls.__name__}",
                             type(obj).__name__, show_value=False)
    if obj.joints != n:
        raise ParameterError(key, f"must be for the plant's n = {n} joints", obj.joints)
    return obj


def checked_sensor(sensor, n: int, measurement=None):
    """The sensor of an ``n``-joint plant (exact when None), or one line naming the key;
    a velocity by differencing takes no velocity noise (it is computed from the noisy
    positions)."""
    from ..plant.sensors import Sensor
    sen = _checked("sensor", sensor, Sensor, n)
    qd_std = getattr(measurement, "qd_std", ())
    if sen.velocity in ("difference", "levant") and any(x > 0 for x in qd_std):
        raise ParameterError("measurement.qd_std", f'must be 0 with sensor.velocity = '
                             f'"{sen.velocity}" (the velocity is computed from the measured '
                             'positions, whose noise is measurement.q_std)', list(qd_std))
    return sen


def _friction_vector(friction) -> np.ndarray:
    from ..plant.friction import NO_FRICTION, JointFriction, StickFriction
    if friction is None or isinstance(friction, StickFriction):
        return NO_FRICTION.copy()
    if not isinstance(friction, JointFriction):
        raise ParameterError("friction", "must be an ltsmc.plant.friction.JointFriction or "
                             "StickFriction",
                             type(friction).__name__, show_value=False)
    return friction.vector()


def _actuator_info(mode: int, dt: float, lim: np.ndarray, step: np.ndarray,
                   alpha: np.ndarray, vmax: np.ndarray | None = None, act=None
                   ) -> dict[str, Any]:
    """``{"actuator": {...}}`` for a trajectory's info when the drives are not ideal, from
    the loop's actuator arrays (``Actuator.arrays``) and, with a motor envelope, the
    ``act``'s no-load speeds and stall torques."""
    if not mode:
        return {}
    lag = [(-dt / math.log(1.0 - x)) if 0.0 < x < 1.0 else 0.0 for x in alpha]
    out = {"torque_limit": lim.tolist(), "rate_limit": (step / dt).tolist(), "lag": lag}
    if vmax is not None and np.isfinite(vmax).any():
        out["speed_limit"] = vmax.tolist()
    if act is not None and act.envelope().size:
        out["no_load_speed"] = list(act.no_load_speed)
        out["stall_torque"] = list(act.stall_torque)
    return {"actuator": out}


def probe_law(controller, attr: str, o, G, nominal, n: int, dt: float, R, RD, RDD, st0,
              n_dg: int, detect_tanh: bool = False) -> bool:
    """One control sample of the law ``type(controller).<attr>`` in numpy on one run with
    the declared widths: the compiled engines do not check bounds, so a law that writes
    more diagnostics, state or torque entries than it declares must fail here, clearly,
    not corrupt memory there.  ``nominal`` is the law's model argument for one lane.

    With ``detect_tanh`` (a law that declares nothing about tanh: a user's), returns
    whether the law, with these options, reaches ``tanh`` through its
    ``allow_tanh`` switch: a second sample off the reference (every sliding variable
    nonzero, where tanh and sat differ) is run with tanh allowed and not; equal outputs
    mean the compiled engine may leave tanh out (a libm call that keeps the law's lane
    loops scalar) exactly.  Without, returns False."""
    from ..controllers import interface as li
    cls = type(controller)
    layouts = li.law_layouts(controller)
    law = li.positional(getattr(cls, attr), layouts)
    n_st = st0.shape[1]
    q = np.zeros((n, 1))
    try:
        with np.errstate(all="ignore"):
            law(o, G[:1].T.copy(), nominal, dt, q, q.copy(), R[0], RD[0], RDD[0],
                st0[:1].T.copy(), np.zeros((n_st, 1)), np.zeros((n, 1)), np.zeros((n_dg, 1)),
                slice(None), True)
    except IndexError as err:
        gains = ", ".join(f"{k} {w}" for k, w in layouts[0])
        diags = ", ".join(f"{k} {w}" for k, w in layouts[1])
        raise ParameterError(
            "controller", f"{cls.__qualname__}.{attr} reads or writes outside its declared "
            f"arrays ({err}); it declares gains [{gains}], diagnostics [{diags}], state "
            f"size {n_st}, {n} joints", show_value=False) from None
    except AttributeError as err:
        raise ParameterError(
            "controller", f"{cls.__qualname__}.{attr} uses a name it does not declare "
            f"({err}); gains: {[k for k, _ in layouts[0]]}, diagnostics: "
            f"{[k for k, _ in layouts[1]]}", show_value=False) from None
    if not detect_tanh:
        return False
    off = (0.1 + 0.05 * np.arange(n))[:, None]
    outs = []
    for allow in (True, False):
        st, tau, dg = np.zeros((n_st, 1)), np.zeros((n, 1)), np.zeros((n_dg, 1))
        with np.errstate(all="ignore"):
            law(o, G[:1].T.copy(), nominal, dt, R[0][:, None] + off, -off, R[0], RD[0],
                RDD[0], st0[:1].T.copy(), st, tau, dg, slice(None), allow)
        outs.append((st, tau, dg))
    return any(not np.array_equal(a, b, equal_nan=True) for a, b in zip(*outs))


Q_MAX = 1e3      # default divergence bounds: |q| (rad) and |qd| (rad/s)
QD_MAX = 1e4


def failure_message(run: int, sample: int, joint: int, control_dt: float,
                    q_max: float = Q_MAX, qd_max: float = QD_MAX) -> str:
    """``run 3 diverged at t = 1.2 s: joint 2 left ...`` for a ``fail`` row of the loop."""
    return (f"run {run} diverged at t = {sample * control_dt:.6g} s: joint {joint + 1} "
            f"left |q| <= {q_max:g} rad, |qd| <= {qd_max:g} rad/s or became non-finite")


def elastic_plant(transmission, plant, P: np.ndarray, q0: np.ndarray, env: np.ndarray,
                  engine_name: str, control_dt: float = 1e-3, substeps: int = 1
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The elastic-joint plant's arrays (``ltsmc.plant.transmission``): the plant's
    parameters ``P`` with the links' armature moved to the motors (zeroed), the tail of
    the friction vector (the motor envelope ``env``, unbounded where there is none, then
    ``(K, D, J)``) and the motors' start ``(B, 2 n)``: at rest, the springs carrying the
    arm's weight, ``theta = q + g(q) / K`` (each run's own plant).  Without a
    transmission: ``P`` itself, ``env`` and ``(B, 0)``.

    Each joint's transmission mode, ``m x'' + D x' + K x = 0`` with ``1 / m = 1 / J +
    (M(q0)^-1)_ii`` (the link's inverse inertia at the start, the largest over the runs),
    must lie inside the RK4's stability region at ``h = control_dt /
    substeps`` (``|h lambda| <= RK4_REACH``): a stiffer spring is refused, naming the
    substeps it needs, rather than left to diverge."""
    from ..arms import Arm, _rbd as R
    from ..plant.transmission import Transmission
    B = q0.shape[0]
    if transmission is None:
        return P, env, np.zeros((B, 0))
    if not isinstance(transmission, Transmission):
        raise ParameterError("transmission", "must be an ltsmc.plant.transmission."
                             "Transmission", type(transmission).__name__, show_value=False)
    if not isinstance(plant, Arm):
        raise ParameterError("robot.transmission", "is for an arm (an arm file or a URDF): "
                             "the paper's explicit PUMA model holds its motor inertias in "
                             'its lumped constants; use arm = "puma560-6"', show_value=False)
    if engine_name == "fused":
        raise ParameterError("engine", '"fused" runs rigid plants only; an elastic plant '
                             'runs on "fast" (the split engine) and "reference"',
                             engine_name)
    n, mdh = plant.n, plant.description.mdh
    tr = transmission.vector(plant)
    P = np.array(P, dtype=np.float64)
    P[:, [k * R.NP + R.ARM for k in range(n)]] = 0.0
    pa = np.ascontiguousarray(np.broadcast_to(P.T, (P.shape[1], B)))
    g = np.empty((n, B))
    z = np.zeros((n, B))
    R.rnea(pa, mdh, n, np.ascontiguousarray(q0.T), z, z, 1.0, 0.0, g, np.zeros((R.NW, n, B)),
           (slice(None),))
    theta = q0 + g.T / tr[:n]
    h = control_dt / substeps
    Minv = np.linalg.inv(_start_mass(P, mdh, n, q0))
    for i in range(n):
        Kt, D, J = tr[i], tr[n + i], tr[2 * n + i]
        m = 1.0 / (1.0 / J + Minv[:, i, i].max())
        lam = np.abs(np.roots([m, D, Kt])).max()
        if h * lam > RK4_REACH:
            need = int(np.ceil(control_dt * lam / RK4_REACH))
            raise ParameterError("simulation.substeps", f"joint {i + 1}: the transmission's "
                                 f"mode (|lambda| = {lam:.4g} 1/s: stiffness {Kt:g} N m/rad, "
                                 f"damping {D:g} N m s/rad, J = {J:g} kg m^2 against a link "
                                 f"inertia {1.0 / Minv[:, i, i].max():.4g}) is beyond the RK4's "
                                 "stability "
                                 f"at h = {h:g} s; give substeps >= {need}", substeps)
    if env.size == 0:
        env = np.concatenate([np.full(n, np.inf), np.zeros(n)])
    from .providers import XE_ROWS
    return (np.ascontiguousarray(P), np.concatenate([env, tr]),
            np.ascontiguousarray(np.hstack([theta, np.zeros((B, (XE_ROWS - 1) * n))])))


def _smallest_inertias(plant, P: np.ndarray, q0: np.ndarray, transmission) -> np.ndarray:
    """Each joint's smallest effective inertia at the start, over the runs' plants: ``1 /
    max (M(q0)^-1)_ii``, or with elastic joints the motor's reflected inertia ``J`` (the
    friction that sticks acts on the motor)."""
    from ..arms import Arm
    if transmission is not None:
        n = plant.n
        return transmission.vector(plant)[2 * n:]
    if not isinstance(plant, Arm):
        from ..models import Puma560
        M = np.stack([Puma560(p).mass_matrix(q) for p, q in zip(P, q0)])
    else:
        M = _start_mass(P, plant.description.mdh, plant.n, q0)
    return 1.0 / np.diagonal(np.linalg.inv(M), axis1=1, axis2=2).max(axis=0)


def _start_mass(P: np.ndarray, mdh: int, n: int, q0: np.ndarray) -> np.ndarray:
    """Each run's arm inertia matrix ``M(q0)`` (CRBA), ``(B, n, n)``, for the runs'
    parameters ``P (B, NP n)`` and starts ``q0 (B, n)``."""
    from ..arms import _rbd as R
    B = q0.shape[0]
    pa = np.ascontiguousarray(np.broadcast_to(P.T, (P.shape[1], B)))
    M = np.empty((n, n, B))
    W = np.zeros((R.NW, n, B))
    R.transforms(pa, mdh, n, np.ascontiguousarray(q0.T), W, (slice(None),))
    R.crba(pa, n, M, W, (slice(None),))
    return np.moveaxis(M, 2, 0)


def stick_friction(friction, plant, P: np.ndarray, q0: np.ndarray, transmission,
                   control_dt: float, substeps: int, engine_name: str
                   ) -> tuple[np.ndarray, np.ndarray, dict]:
    """The friction that sticks (:class:`ltsmc.plant.friction.StickFriction`, or None) as
    the plant's arrays: its block of the friction vector (``stages.stick_code``; empty
    without), the start of LuGre's bristles ``(B, ZB_ROWS n)`` (relaxed: zeros; ``(B,
    0)`` otherwise) and its description for the run's info (with the Stribeck model's
    smoothing as used).  The Stribeck smoothing and LuGre's bristles are checked against
    the RK4 at ``h = control_dt / substeps`` on each joint's smallest effective inertia
    (:func:`_smallest_inertias`)."""
    from ..plant.friction import StickFriction
    from .providers import ZB_ROWS
    B = q0.shape[0]
    if not isinstance(friction, StickFriction):          # None, or the smooth friction
        return np.zeros(0), np.zeros((B, 0)), {}
    n = q0.shape[1]
    if friction.joints != n:
        raise ParameterError("robot.friction", f"has {friction.joints} joints; the plant has "
                             f"n = {n}", friction.joints)
    if engine_name == "fused":
        raise ParameterError("engine", '"fused" runs the plants without friction that '
                             'sticks; they run on "fast" (the split engine) and "reference"',
                             engine_name)
    h = control_dt / substeps
    m = _smallest_inertias(plant, P, q0, transmission)
    smoothing = friction.smoothing_for(h, m)
    friction.check_bristles(h, m, substeps)
    z0 = np.zeros((B, ZB_ROWS * n if friction.model == "lugre" else 0))
    return friction.block(smoothing), z0, friction.describe(
        smoothing if friction.model == "stribeck" else None)
