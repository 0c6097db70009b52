"""The batch behind :func:`ltsmc.engine.run.simulate`, on any arm: inputs to arrays, run,
record.

The plant is a generic n-joint arm (``ltsmc.arms``: RNEA, CRBA) or the paper's PUMA
(its explicit model, the AKB formulas); both run through the same kernel and the same
reference loop (:mod:`ltsmc.engine.compiled`).  The fast engine accumulates the metrics in
its loop (:mod:`ltsmc.engine.metrics_loop`) and records only what is asked for; the reference
engine records every sample and computes the metrics from them
(:func:`ltsmc.records.metrics.metrics_from_samples`, the oracle).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import blocks
from . import compiled
from . import kernels
from ..util.validation import ParameterError
from ..arms import Arm
from ..plant.friction import PUMA560_GEAR_RATIO as _PUMA_GEAR
from ..plant.references import Step, check_reference, for_joints
from ..records.trajectory import Trajectory
from ..plant.uncertainty import NoUncertainty

__all__ = ["arm_of", "run_batch", "METRICS_CHUNK"]

METRICS_CHUNK = 128    # runs per full-rate record when only metrics are wanted


def arm_of(controller, plant) -> Arm | None:
    """The generic arm a simulation runs on, or None for the paper's PUMA model (its
    explicit formulas)."""
    if isinstance(plant, Arm):
        return plant
    model = getattr(controller, "model", None)
    if plant is None and isinstance(model, Arm):
        return model
    return None


def _warn_if_the_layer_is_crossed_in_one_sample(controller, q0: np.ndarray, dt: float,
                                                name: str | None = None) -> None:
    """A torque-unit switching gain on a light joint moves S across the whole boundary
    layer in one sample (K dt / (M_ii phi) > 2): the torque chatters between +-K although
    a layer is set.  Warn, naming the scenario (``name``, when known), the joint and the
    two ways out."""
    import warnings
    g = controller.describe()
    if g.get("gain_units") != "torque" or g.get("switching") not in ("sat", "tanh") \
            or "K" not in g or "phi" not in g:
        return
    M = np.asarray(controller.model.mass_matrix(np.asarray(q0)[None]))[0]
    ratio = np.asarray(g["K"], dtype=float) * dt / (np.diag(M) * np.asarray(g["phi"], float))
    bad = np.flatnonzero(ratio > 2.0)
    if bad.size:
        j = int(bad[np.argmax(ratio[bad])])
        who = f"{name}: " if name else ""
        warnings.warn(f"{who}joint {j + 1}: K dt / (M_ii phi) = {ratio[j]:.3g} > 2 at the start "
                      f"pose ({bad.size} joint(s)): S crosses the boundary layer in one sample "
                      "and the torque will chatter; give gain_units = \"acceleration\" or a "
                      "wider phi", stacklevel=4)


def run_batch(controller, reference, disturbance, plant, *, duration, control_dt,
                 substeps, batch, seed, runs, uncertainty, record_every, engine_name, q_max,
                 qd_max, info, threads, measurement, want_metrics: bool,
                 trajectory_wanted: bool = True, gains=None, actuator=None,
                 friction=None, sensor=None, spectra: bool = True, lanes: int | None = None,
                 transmission=None) -> tuple[Trajectory | None, Any]:
    """Run the batch; return (trajectory recorded every ``record_every``, metrics or
    None).  Failures are left in ``trajectory.info["fail"]`` for the caller to raise.
    ``actuator``: the drives (:class:`ltsmc.plant.actuators.Actuator` of n joints; default
    ideal); ``friction``: joint friction of the explicit PUMA plant (a generic arm's is
    in its arm file); ``sensor``: what the controller measures
    (:class:`ltsmc.plant.sensors.Sensor`; default: exact, immediate); ``transmission``:
    elastic joints (:class:`ltsmc.plant.transmission.Transmission`; default: rigid).
    Without ``trajectory_wanted``: ``(None, (metrics, fail))``, the runs simulated in
    chunks of :data:`METRICS_CHUNK` so that memory stays bounded."""
    from ..records import metrics as M
    from . import metrics_loop as ML
    from ..controllers import interface as li
    from .inputs import (_actuator_info, _friction_vector, checked_actuator,
                         checked_sensor, elastic_plant, probe_law, sampled_inputs,
                         stick_friction)
    from ..plant.friction import StickFriction

    from ..controllers._sliding import EXPLICIT
    explicit = not isinstance(plant, Arm)         # the paper's PUMA, its explicit model
    nominal = controller.model
    if explicit:
        n, name, mdh, nom_mdh = 3, "puma560-akb", EXPLICIT, EXPLICIT
        if isinstance(nominal, Arm):
            raise ParameterError("controller.model", "must be the PUMA model when the plant "
                                 "is", type(nominal).__name__, show_value=False)
    else:
        n, name, mdh = plant.n, plant.name, plant.description.mdh
        if not isinstance(nominal, Arm):
            raise ParameterError("controller.model", f"must be an arm when the plant is "
                                 f"the {n}-joint arm {name!r}", type(nominal).__name__)
        if nominal.n != n:
            raise ParameterError("controller.model", f"has {nominal.n} joints; the plant "
                                 f"{name!r} has n = {n}", nominal.n)
        nom_mdh = nominal.description.mdh
        if uncertainty is not None and not hasattr(uncertainty, "apply_arm"):
            raise ParameterError("uncertainty", f"{type(uncertainty).__name__} is for the "
                                 "PUMA model's constants (AKB's published band); on a "
                                 "generic arm use scale or payload", show_value=False)
    act = checked_actuator(actuator, n)
    sen = checked_sensor(sensor, n, measurement)
    controller.check_sensor(sen)
    if not explicit and friction is not None and not isinstance(friction, StickFriction) \
            and friction.vector()[0]:
        raise ParameterError("friction", "of a generic arm is set in its arm file (viscous, "
                             "coulomb per link)", show_value=False)
    fr = _friction_vector(friction)
    env = act.envelope()              # the motor envelope, read by the plant's RK4 stages
    if reference is None and not explicit:
        raise ParameterError("reference", f"is needed on the {n}-joint arm {name!r} (the "
                             "default, the paper's 0 -> 5 rad step, is the PUMA's): give "
                             "e.g. reference=Step(final=..., joints=n)", show_value=False)
    reference = check_reference(for_joints(reference if reference is not None else Step(), n),
                                n)
    si = sampled_inputs(reference, disturbance, measurement, n, duration, control_dt, substeps,
                        record_every, 1, seed, runs, batch, engine_name)
    control_dt, substeps, record_every = si.control_dt, si.substeps, si.record_every
    runs_arr, t_all, R, RD, RDD, ratio, streams, noise, meas = (
        si.runs, si.t_all, si.R, si.RD, si.RDD, si.ratio, si.streams, si.noise, si.meas)
    n_runs = runs_arr.size
    act_mode, act_lim, act_step, act_alpha, act_vmax = act.arrays(control_dt)
    gear = (None if sen.encoder_side != "motor" else transmission.gear_ratios(plant)
            if transmission is not None else _PUMA_GEAR if explicit else
            [ln.gear_ratio for ln in plant.description.links])
    sens_mode, sens_step, sens_par, delay = sen.arrays(control_dt, gear)
    if explicit:
        from .inputs import puma_plant_params
        P = np.ascontiguousarray(puma_plant_params(controller, plant, uncertainty or
                                                   NoUncertainty(), streams, n_runs))
    elif uncertainty is None or isinstance(uncertainty, NoUncertainty):
        P = np.ascontiguousarray(plant.params[None, :])
    else:                                     # one drawn plant per run
        P = np.ascontiguousarray(np.stack([uncertainty.apply_arm(
            plant.description, s.uncertainty).params() for s in streams]))
    ph = np.ascontiguousarray(nominal.params, dtype=np.float64)
    if ph.ndim != 1:
        raise ParameterError("controller.model", "must hold a single nominal model",
                             ph.shape)
    G = np.ascontiguousarray(controller.gains_vector()[None, :], dtype=np.float64)
    if gains is not None:                     # one gains row per run (tuning batches)
        G = np.ascontiguousarray(gains, dtype=np.float64)
        if G.ndim != 2 or G.shape != (n_runs, controller.gains_vector().size) or \
                not np.all(np.isfinite(G)):
            raise ParameterError("gains", f"must be finite, one row per run ({n_runs} runs)",
                                 G.shape)
    opts = tuple(int(x) for x in controller.options())
    if len(opts) > blocks.N_OPTIONS:
        raise ParameterError("controller", f"a law may have at most {blocks.N_OPTIONS} "
                             "options", len(opts))
    opts = opts + (0,) * (blocks.N_OPTIONS - len(opts))
    st0 = np.ascontiguousarray(controller.initial_state(n_runs) if gains is None else
                               controller.initial_state_from_gains(G), dtype=np.float64)
    # the paper's PUMA starts at rest at q = 0 (spec §3); an arm at rest where the
    # reference starts (its `initial` level, else q_d(0): the Panda's joint 4 has no 0)
    start = np.zeros(n) if explicit else np.asarray(getattr(reference, "initial", R[0]),
                                                   dtype=np.float64)
    q0 = np.ascontiguousarray(np.broadcast_to(start, (n_runs, n)))
    qd0 = np.zeros((n_runs, n))
    stick, z0, stick_info = stick_friction(friction, plant, P, q0, transmission,
                                           float(control_dt), int(substeps), engine_name)
    if stick.size and env.size == 0:      # the stick block follows an (unbounded) envelope
        env = np.concatenate([np.full(n, np.inf), np.zeros(n)])
    P, tail, xe0 = elastic_plant(transmission, plant, P, q0, env, engine_name,
                                 float(control_dt), int(substeps))
    # the plant's vector: friction, envelope, friction that sticks, transmission; its
    # extra state: the motors, then LuGre's bristles
    fr = np.concatenate([fr, tail[:2 * n], stick, tail[2 * n:]])
    xe0 = np.ascontiguousarray(np.hstack([xe0, z0]))
    if gains is None:   # per-run gains (a tuning's candidates) are not the controller's:
        # its warning would speak of one candidate, once per generation
        _warn_if_the_layer_is_crossed_in_one_sample(controller, start, float(control_dt),
                                                    (info or {}).get("scenario_name"))
    if getattr(type(controller), "law_n", None) is None:
        raise ParameterError("controller", f"{type(controller).__qualname__} has no n-joint "
                             "law (law_n); it runs on the PUMA 560 model only",
                             show_value=False)
    shipped = compiled.is_shipped(controller)
    reaches_tanh = probe_law(controller, "law_n", opts, G, li.nominal(nom_mdh, n, ph, 1), n,
                             control_dt, R, RD, RDD, st0, controller.diagnostics_size(),
                             detect_tanh=not shipped)
    if threads is None:
        threads = min(os.cpu_count() or 1, n_runs)
    layer = controller.boundary_layer()
    meta = {"controller": type(controller).__name__, "gains": controller.describe(),
            # the boundary layer of the reaching-time metric (None: S's sign changes)
            "reaching_layer": None if layer is None else [float(x) for x in layer],
            "engine": engine_name, "substeps": substeps, "record_every": record_every,
            "duration": duration, "arm": name}
    meta.update(_actuator_info(act_mode, float(control_dt), act_lim, act_step, act_alpha,
                               act_vmax, act))
    if sens_mode or delay:
        meta["sensor"] = sen.describe()
    if transmission is not None:
        meta["transmission"] = transmission.describe(plant)
    if stick_info:
        meta["friction"] = stick_info
    meta.update(info or {})

    n_dg = controller.diagnostics_size()
    layouts = li.law_layouts(controller)

    def outputs(b: int, rec: int) -> tuple:
        """Record buffers of ``b`` runs, every ``rec`` samples (0: none), and ``fail``."""
        n_rec = t_all[::rec].size if rec > 0 else 0
        Q, QD, TAU, D = (np.full((b, n_rec, n), np.nan) for _ in range(4))
        return (Q, QD, TAU, D, np.full((b, n_rec, n_dg), np.nan),
                np.full((b, 2), -1, dtype=np.int64),
                np.full((b, n_rec if act_mode else 0, n), np.nan))

    def trajectory(rec: int, lo: int, hi: int, out: tuple, Pc: np.ndarray, **extra
                   ) -> Trajectory:
        Q, QD, TAU, D, DG, fail, TAUC = out
        rows = slice(None, None, rec)
        diags = controller.split_diagnostics(DG)
        if act_mode:
            diags["tau_cmd"] = TAUC
        return Trajectory(
            t=t_all[rows].copy(), q=Q, qd=QD, tau=TAU, d=D,
            q_ref=np.broadcast_to(R[rows], Q.shape), qd_ref=np.broadcast_to(RD[rows], Q.shape),
            diagnostics=diags, seed=int(seed), runs=runs_arr[lo:hi],
            plant_params=np.broadcast_to(Pc, (hi - lo, P.shape[1])), control_dt=control_dt,
            info={**meta, **extra})

    def common(lo: int, hi: int, rec: int, out: tuple, whole: bool) -> tuple:
        """The loop's arguments after the model (``whole``: inputs of the whole batch, the
        kernel indexing runs ``lo..hi-1`` itself; else sliced to them)."""
        Q, QD, TAU, D, DG, fail, TAUC = out
        cut = slice(None) if whole else slice(lo, hi)
        Pc = P if P.shape[0] == 1 else np.ascontiguousarray(P[cut])
        return (Pc, mdh, n, R, RD, RDD, noise[cut], meas[cut], ratio, float(control_dt),
                substeps, rec, q0[cut], qd0[cut], st0[cut], float(q_max), float(qd_max), Q,
                QD, TAU, D, DG, fail, int(act_mode), act_lim, act_step, act_alpha, act_vmax,
                int(sens_mode), sens_step, sens_par, int(delay), TAUC, fr, xe0[cut])

    if engine_name in ("fast", "fused"):
        width = blocks.block_width(n_runs) if lanes is None else lanes
        if width not in blocks.WIDTHS:
            raise ParameterError("lanes", "must be one of " + ", ".join(
                str(w) for w in blocks.WIDTHS) + " (runs per block of the compiled "
                "engine)", lanes)
        # metrics accumulated in the loop; only what is asked for is recorded
        rec = record_every if trajectory_wanted else 0
        out = outputs(n_runs, rec)
        margs = ML.metric_args(controller, t_all, R, n_runs, G)
        keep_tau = want_metrics and spectra and rec != 1
        hf = np.full((n_runs, n), np.nan)

        def on_done(lo: int, hi: int, tauf: np.ndarray) -> None:
            if keep_tau:
                hf[lo:hi] = M.hf_power_rows(tauf.transpose(2, 0, 1), t_all, margs.mk)

        kernels.run_fast(type(controller).law_n, (nom_mdh, opts, G, ph)
                            + common(0, n_runs, rec, out, True), margs,
                            blocks.chunks_for(n_runs, threads, keep_tau, M.TAU_CHUNK, width),
                            keep_tau=keep_tau, threads=threads, lanes=width,
                            name=f"{type(controller).__qualname__}.law_n",
                            # a shipped law declares it; a user law is probed
                            tanh=bool(controller.needs_tanh()) if shipped else reaches_tanh,
                            on_done=on_done,
                            layouts=layouts, fused=engine_name == "fused")
        fail = out[5]
        m = None
        if want_metrics:
            if not keep_tau and spectra:
                hf = M.hf_power_rows(out[2], t_all, margs.mk)
            m = ML.metrics_from_accumulators(margs, hf, t_all, fail)
        if not trajectory_wanted:
            return None, (m, fail)
        tr = trajectory(rec, 0, n_runs, out, P)
        tr.info["fail"] = fail
        return tr, m

    def chunk(lo: int, hi: int) -> tuple[Trajectory, tuple]:
        """Reference engine: runs lo..hi-1 at full rate (its metrics need every sample)."""
        out = outputs(hi - lo, 1)
        args = common(lo, hi, 1, out, False)
        Gc = G if G.shape[0] == 1 else np.ascontiguousarray(G[lo:hi])
        compiled.run_reference(li.positional(type(controller).law_n, layouts), opts, Gc,
                                 li.nominal(nom_mdh, n, ph, hi - lo), *args)
        tr = trajectory(1, lo, hi, out, args[0],
                        boundary_layer=M.boundary_layer_rows(controller, Gc))
        return tr, out
    if trajectory_wanted:
        full, out = chunk(0, n_runs)
        fail = out[5]
        m = M.with_failures(M.metrics_from_samples(full, batched_spectra=True), fail,
                            control_dt) if want_metrics else None
        full.info["fail"] = fail
        full.info.pop("boundary_layer", None)       # the metrics' only: not run metadata
        if record_every == 1:
            return full, m
        rows = slice(None, None, record_every)
        thin = trajectory(record_every, 0, n_runs, tuple(
            x if x.ndim < 3 or x.shape[1] == 0 else x[:, rows].copy() for x in out), P)
        thin.info["fail"] = fail
        return thin, m
    # metrics only: chunks of runs, each record dropped once its metrics are taken
    parts, fails = [], []
    for lo in range(0, n_runs, METRICS_CHUNK):
        tr, out = chunk(lo, min(n_runs, lo + METRICS_CHUNK))
        fail = out[5]
        parts.append(M.with_failures(M.metrics_from_samples(tr, batched_spectra=True), fail,
                                     control_dt))
        fails.append(fail)
    return None, (M.StepMetrics.concatenate(parts), np.concatenate(fails))
