"""``simulate``: connect plant, controller, reference and disturbance; record a Trajectory.

Randomness: run ``i`` of root seed ``s`` owns ``SeedSequence(s, spawn_key=(i,))``, whose
children 0, 1 and 2 drive the disturbance, the plant uncertainty and the measurement noise
(a child depends only on its index, so adding a stream never changes the others).  A batch of runs therefore equals the same runs simulated one at a time
(``runs=[i]``), and any run can be reproduced alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, Sequence

import numpy as np

from ..util.validation import ParameterError, positive_int, rebuild_error
from ..plant.actuators import Actuator
from ..plant.sensors import Sensor
from ..controllers.base import Controller
from ..plant.disturbances import Disturbance, MeasurementNoise
from ..models import Puma560, Puma560Constants
from ..plant.references import Reference
from .inputs import QD_MAX, Q_MAX, failure_message
from ..records.trajectory import Trajectory
from ..plant.uncertainty import Uncertainty

if TYPE_CHECKING:
    from ..records.metrics import StepMetrics
    from ..plant.friction import JointFriction, StickFriction
    from ..plant.transmission import Transmission

__all__ = ["simulate", "simulate_metrics", "SimulationError"]


class SimulationError(RuntimeError):
    """A run produced a non-finite or runaway state; ``failed_runs`` lists which."""

    def __init__(self, message: str, failed_runs: list[int] | None = None) -> None:
        super().__init__(message)
        self.failed_runs = failed_runs or []

    def __reduce__(self):
        # across processes with its failed runs (see ParameterError.__reduce__)
        return rebuild_error, (type(self), self.args, dict(vars(self)))


def _plant_kind(controller, plant):
    """The plant to simulate on: a generic arm (the given one, or the controller's nominal
    arm), else the paper's explicit PUMA (its arm wrapper becomes its Puma560)."""
    from ..arms import ExplicitArm
    from .batch import arm_of
    if isinstance(plant, ExplicitArm):
        plant = plant.model
    _check_law_form(type(controller))
    arm = arm_of(controller, plant)
    return arm if arm is not None else plant


def _check_law_form(cls) -> None:
    """A class whose own ``law`` (the 3-joint positional form of ltsmc before the law
    interface) would be silently replaced by the ``law_n`` it inherits is refused."""
    for k in cls.__mro__:
        if "law_n" in vars(k):
            return
        if "law" in vars(k):
            raise ParameterError(
                "controller", f"{cls.__qualname__} defines `law`, the 3-joint form that "
                "ltsmc no longer runs (it would run the law_n it inherits instead); write "
                "it as law_n(c, g, m, d, lanes), the law interface of docs/controllers.md, "
                "which runs on the paper's PUMA and on every arm", show_value=False)


def _raise_failures(fail: np.ndarray, runs: np.ndarray, control_dt: float, q_max: float,
                    qd_max: float) -> None:
    bad = np.flatnonzero(fail[:, 0] >= 0)
    if bad.size:
        b = int(bad[0])
        raise SimulationError(
            failure_message(int(runs[b]), int(fail[b, 0]), int(fail[b, 1]), control_dt,
                            q_max, qd_max)
            + (f" ({bad.size} of {runs.size} runs failed)" if bad.size > 1 else ""),
            failed_runs=[int(runs[i]) for i in bad])


def simulate(
    controller: Controller,
    reference: Reference | None = None,
    disturbance: Disturbance | None = None,
    plant: Puma560Constants | Puma560 | None = None,
    *,
    duration: float = 10.0,
    control_dt: float = 1e-3,
    substeps: int = 1,
    batch: int = 1,
    seed: int = 0,
    runs: Sequence[int] | None = None,
    uncertainty: Uncertainty | None = None,
    record_every: int = 1,
    engine_name: Literal["fast", "fused", "reference"] = "fast",
    q_max: float = Q_MAX,
    qd_max: float = QD_MAX,
    info: dict[str, Any] | None = None,
    threads: int | None = None,
    measurement: MeasurementNoise | None = None,
    metrics: bool = True,
    actuator: "Actuator | None" = None,
    friction: "JointFriction | StickFriction | None" = None,
    sensor: "Sensor | None" = None,
    spectra: bool = True,
    lanes: int | None = None,
    transmission: "Transmission | None" = None,
) -> Trajectory:
    """Simulate a batch of closed-loop runs (spec §3).

    Parameters
    ----------
    controller
        A control law (e.g. :class:`ltsmc.controllers.SMC`) holding its nominal model.
    reference
        Default: the paper's step from 0 to 5 rad at 1 s on every joint.
    disturbance
        Default: none.  Held values are drawn per run from the run's own stream.
    plant
        The plant's constants (default: the controller's nominal model), or a
        :class:`Puma560` holding one plant per run.
    duration, control_dt
        Simulated time and controller sample time (s); duration must be a multiple.
    substeps
        RK4 steps per control sample (h = control_dt / substeps).
    batch, runs
        Number of runs, or explicit run indices (overrides ``batch``).
    seed
        Root seed (integer >= 0).
    uncertainty
        How each run's plant constants differ from ``plant`` (default: not at all).
    record_every
        Keep every N-th sample (N = 1 keeps all).  Metrics always use every sample.
    engine_name
        ``"fast"`` (compiled, default: the split engine, each unit compiled alone),
        ``"fused"`` (compiled: one kernel fusing the law with the plant, compiled per law;
        the same bits, kept for comparison) or ``"reference"`` (numpy loop, same
        formulas).
    q_max, qd_max
        Divergence bounds on ``|q|`` (rad) and ``|qd|`` (rad/s).
    measurement
        Noise on the measured q and qd seen by the controller (default: none).
    actuator
        Torque limit, rate limit and lag of the plant's drives
        (:class:`ltsmc.plant.actuators.Actuator`; default: ideal).  ``tau`` records the applied
        torque and the diagnostic ``tau_cmd`` the command.
    friction
        Joint friction of the plant (:class:`ltsmc.plant.friction.JointFriction`, the PUMA's
        smoothed Coulomb + viscous, or :class:`~ltsmc.plant.friction.StickFriction`, the
        Stribeck or LuGre model on any plant; default: none); the controller's nominal
        model does not know it.
    sensor
        Encoders, velocity estimate, its filter and the command's delay
        (:class:`ltsmc.plant.sensors.Sensor`; default: exact q and qd, no delay).
    transmission
        Elastic joints of a generic arm's plant (:class:`ltsmc.plant.transmission.
        Transmission`: Spong's model, a motor behind a spring on every joint; default:
        rigid); ``q`` records the links.
    spectra
        False: the fast engine leaves ``hf_power`` (a spectrum of every run's full-rate
        torque) NaN and keeps no full-rate torque for it; every other metric is the
        same to the bit (for ``ltsmc explore``, whose table does not show it).
    lanes
        Runs per block of the fast engine: 8, 16, 32 or 64 (default
        ``engine.blocks.block_width``: 16 for a batch of at most 32 runs, else 64). A block
        computes all its lanes however few runs it holds, on one thread: a small batch is
        quicker in narrow blocks (32 runs in 16-lane blocks use both cores), a large one
        in wide ones; each width is a core of its own (compiled once). Results do not
        depend on it.
    threads
        Threads of the fast engine (default: the machine's cores, at most one per 8 runs);
        results do not depend on it.
    metrics
        Compute the step and chattering metrics from the full-rate samples (in the loop
        for the fast engine) and attach them as ``Trajectory.metrics``.

    Returns
    -------
    Trajectory

    Raises
    ------
    SimulationError
        When a run's state becomes non-finite or leaves the bounds; names run, time, joint.

    Examples
    --------
    >>> from ltsmc.controllers import SMC
    >>> traj = simulate(SMC(), duration=2.0, batch=4)
    >>> traj.q.shape, traj.metrics.rms_full.shape
    ((4, 2001, 3), (4, 3))
    """
    from .batch import run_batch
    record_every = positive_int("simulation.record", record_every)
    traj, m = run_batch(
        controller, reference, disturbance, _plant_kind(controller, plant),
        duration=duration, control_dt=control_dt, substeps=substeps, batch=batch, seed=seed,
        runs=runs, uncertainty=uncertainty, record_every=record_every,
        engine_name=engine_name, q_max=q_max, qd_max=qd_max, info=info, threads=threads,
        measurement=measurement, want_metrics=metrics, actuator=actuator, friction=friction,
        sensor=sensor, spectra=spectra, lanes=lanes, transmission=transmission)
    _raise_failures(traj.info.pop("fail"), traj.runs, control_dt, q_max, qd_max)
    traj.metrics = m
    return traj


def simulate_metrics(
    controller: Controller,
    reference: Reference | None = None,
    disturbance: Disturbance | None = None,
    plant: Puma560Constants | Puma560 | None = None,
    *,
    duration: float = 10.0,
    control_dt: float = 1e-3,
    substeps: int = 1,
    batch: int = 1,
    seed: int = 0,
    runs: Sequence[int] | None = None,
    uncertainty: Uncertainty | None = None,
    engine_name: Literal["fast", "fused", "reference"] = "fast",
    q_max: float = Q_MAX,
    qd_max: float = QD_MAX,
    threads: int | None = None,
    measurement: MeasurementNoise | None = None,
    raise_on_failure: bool = True,
    actuator: "Actuator | None" = None,
    friction: "JointFriction | StickFriction | None" = None,
    gains: np.ndarray | None = None,
    sensor: "Sensor | None" = None,
    name: str | None = None,
    lanes: int | None = None,
    transmission: "Transmission | None" = None,
) -> "StepMetrics":
    """Like :func:`simulate`, but keep only the metrics (no trajectory is materialised).

    The fast engine accumulates every metric in the loop from full-rate samples; only the
    spectral ``hf_power`` needs the torque history, kept per chunk of runs while its FFT is
    taken.  With ``raise_on_failure=False`` a diverged run does not raise: its metrics are
    NaN and ``StepMetrics.failed`` says which runs failed, when and on which joint.
    ``gains`` ``(B, n_gains)``: one gains vector per run (the controller's layout and
    options; e.g. a generation of tuning candidates x seeds as one batch).  ``name``
    names the runs in warnings (a scenario's name).  ``lanes``: as :func:`simulate` (a
    caller whose batches are both large and small, a tuning, keeps one width so that
    one set of units serves all).
    """
    from .batch import run_batch
    _, (m, fail) = run_batch(
        controller, reference, disturbance, _plant_kind(controller, plant),
        duration=duration, control_dt=control_dt, substeps=substeps, batch=batch, seed=seed,
        runs=runs, uncertainty=uncertainty, record_every=1, engine_name=engine_name,
        q_max=q_max, qd_max=qd_max, info=None if name is None else {"scenario_name": name},
        threads=threads, measurement=measurement, want_metrics=True, trajectory_wanted=False,
        gains=gains, actuator=actuator, friction=friction, sensor=sensor, lanes=lanes,
        transmission=transmission)
    if raise_on_failure:
        runs_arr = np.asarray(list(runs) if runs is not None else range(batch))
        _raise_failures(fail, runs_arr, control_dt, q_max, qd_max)
    return m
