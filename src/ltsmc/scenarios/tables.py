"""The tables of a scenario file, one parser each (``scenario-format.md``): every key
checked, every default filled in, each returning the ready object and its resolved table
(:mod:`ltsmc.scenarios.scenario` assembles them into a :class:`Scenario`)."""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path
from typing import Any, Callable

from ..util.validation import ParameterError, choice, finite
from ..plant.actuators import PUMA560_PEAK_TORQUE, PUMA560_SPEED_LIMIT, Actuator
from ..plant.disturbances import (BandLimitedWhiteNoise, Disturbance, MeasurementNoise, NoDisturbance,
                            hold_ratio)
from ..plant.friction import JointFriction
from ..models import Puma560Constants
from ..plant.references import Quintic, Reference, Sine, Step
from ..plant.uncertainty import NoUncertainty, Scale, Tolerance, Uncertainty, WithPayload


# ----------------------------------------------------------------------------- helpers
def _table(d: dict, key: str, where: str) -> dict:
    v = d.get(key, {})
    if not isinstance(v, dict):
        raise ParameterError(f"{where}{key}", "must be a table", v)
    return v


def _check_keys(section: str, table: dict, allowed: set[str]) -> None:
    for k in table:
        if k not in allowed:
            opts = ", ".join(sorted(allowed))
            raise ParameterError(f"{section}.{k}", f"unknown key (allowed: {opts})", table[k],
                                 show_value=False)


def _build(section: str, cls: Callable, kwargs: dict) -> Any:
    try:
        return cls(**kwargs)
    except ParameterError as err:
        raise err.prefixed(section) from None


def _plain(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


def _dataclass_table(obj: Any, skip: set[str] = frozenset()) -> dict[str, Any]:
    out = {}
    for f in fields(obj):
        if f.name in skip:
            continue
        v = getattr(obj, f.name)
        if v is not None:
            out[f.name] = _plain(v)
    return out


def _constants(section: str, table: dict) -> tuple[Puma560Constants, dict]:
    _check_keys(section, table, {"model", "constants", "overrides"} if section == "robot"
                else {"constants", "overrides"})
    if section == "robot":
        model = table.get("model", "puma560")
        if model != "puma560":
            raise ParameterError("robot.model", 'must be "puma560" (the paper\'s explicit '
                                 'model); for another arm give robot.arm (e.g. arm = '
                                 f'"{model if isinstance(model, str) else "panda"}") or '
                                 'robot.urdf', model)
    name = table.get("constants", "published")
    try:
        base = Puma560Constants.named(name)
    except ParameterError as err:
        raise err.prefixed(section) from None
    overrides = table.get("overrides", {})
    if not isinstance(overrides, dict):
        raise ParameterError(f"{section}.overrides", "must be a table of constants", overrides)
    clean = {k: finite(f"{section}.overrides.{k}", v) for k, v in overrides.items()}
    try:
        consts = base.with_overrides(**clean)
    except ParameterError as err:
        raise err.prefixed(section) from None
    resolved = {"constants": name}
    if section == "robot":
        resolved = {"model": "puma560", **resolved}
    if clean:
        resolved["overrides"] = clean
    return consts, resolved


_REFERENCES: dict[str, tuple[type, dict[str, str]]] = {
    "step": (Step, {"initial": "initial", "final": "final", "time": "time"}),
    "quintic": (Quintic, {"initial": "initial", "final": "final", "time": "time",
                          "duration": "duration"}),
    "sine": (Sine, {"offset": "offset", "amplitude": "amplitude_", "frequency": "frequency",
                    "phase": "phase"}),
}


def _friction(t: Any, n: int = 3, explicit: bool = True) -> tuple[Any, dict]:
    """``[robot.friction]``: ``model = "smooth"`` (the default: ``preset = "corke"``, the
    PUMA's values of Corke's data set, joint side, or ``viscous`` / ``coulomb`` per joint,
    and ``velocity``, v_c, rad/s) or a friction that sticks, ``model = "stribeck"`` or
    ``"lugre"`` (``coulomb``, ``static``, ``stribeck_velocity``, ``viscous``, ``sigma0``,
    ``sigma1``, ``smoothing``: :class:`ltsmc.plant.friction.StickFriction`) on ``n``
    joints; the smooth model only on the ``explicit`` PUMA (an arm's is in its file)."""
    from ..plant.friction import StickFriction
    if t is None:
        return None, {}
    if not isinstance(t, dict):
        raise ParameterError("robot.friction", "must be a table", t)
    model = t.get("model", "smooth")
    if model != "smooth":
        if model not in ("stribeck", "lugre"):
            raise ParameterError("robot.friction.model", 'must be one of "smooth" | '
                                 '"stribeck" | "lugre"', model)
        keys = {"model", "coulomb", "static", "stribeck_velocity", "viscous", "smoothing"}
        if model == "lugre":
            keys = (keys - {"smoothing"}) | {"sigma0", "sigma1"}
        _check_keys("robot.friction", t, keys)
        return StickFriction(joints=n, **t), dict(t)
    if not explicit:
        raise ParameterError("robot.friction", "is for the PUMA 560 model; a generic "
                             "arm's friction is in its arm file (viscous, coulomb per "
                             'link), or give model = "stribeck" or "lugre"',
                             show_value=False)
    _check_keys("robot.friction", t, {"model", "preset", "viscous", "coulomb", "velocity"})
    v = t.get("velocity", 0.01)
    if "preset" in t:
        if "viscous" in t or "coulomb" in t:
            raise ParameterError("robot.friction.preset", "give a preset or viscous/coulomb, "
                                 "not both", t["preset"])
        fr = JointFriction.preset(t["preset"], v)
    else:
        fr = JointFriction(t.get("viscous", 0.0), t.get("coulomb", 0.0), v)
    return fr, dict(t)


def _transmission(t: Any, plant: Any):
    """``[robot.transmission]``: elastic joints (``ltsmc.plant.transmission``):
    ``stiffness`` (N m/rad, needed), ``damping`` (N m s/rad), ``motor_inertia`` (kg m², at
    the motor; default: the arm file's armature) and ``gear_ratio`` (default: the arm
    file's), each a number or a list per joint."""
    from ..plant.transmission import Transmission
    if t is None:
        return None, {}
    if not isinstance(t, dict):
        raise ParameterError("robot.transmission", "must be a table", t)
    keys = ("stiffness", "damping", "motor_inertia", "gear_ratio")
    _check_keys("robot.transmission", t, set(keys))
    if "stiffness" not in t:
        raise ParameterError("robot.transmission.stiffness", "is needed (N m/rad per joint, "
                             "at the link side)", show_value=False)
    from ..arms import Arm
    if not isinstance(plant, Arm):
        raise ParameterError("robot.transmission", "is for an arm (an arm file or a URDF): "
                             "the paper's explicit PUMA model holds its motor inertias in "
                             'its lumped constants; use arm = "puma560-6"', show_value=False)
    tr = Transmission(joints=plant.n, **{k: t[k] for k in keys if k in t})
    tr.vector(plant)              # a joint without a motor inertia is named here
    return tr, dict(t)


def _from_arm(kw: dict, key: str, plant: Any, field: str, puma: tuple) -> None:
    """``actuator.<key> = "arm"``: the plant's own values, its arm file's ``field`` per
    link (or ``puma`` on the paper's explicit PUMA model), in place."""
    if kw.get(key) != "arm":
        return
    desc = getattr(plant, "description", None)
    if desc is None:                              # the paper's explicit PUMA model
        kw[key] = puma
        return
    missing = [ln.name for ln in desc.links if not math.isfinite(getattr(ln, field))]
    if missing:
        raise ParameterError(f"actuator.{key}", f'"arm": the arm file of {desc.name!r} '
                             f"gives no {field} for joint {missing[0]!r}", "arm")
    kw[key] = getattr(desc, field)


def _actuator(t: dict, plant: Any) -> tuple[Actuator | None, dict]:
    """``[actuator]``: ``torque_limit`` (N m: a number, a list of n, ``"arm"`` for the
    plant's own peak torques, i.e. its arm file's ``effort`` per link or the PUMA's, or
    ``"puma560"``), ``rate_limit`` (N m/s), ``lag`` (s), ``speed_limit`` (rad/s: a number,
    a list of n, ``"arm"`` for the arm file's ``velocity`` per link or the PUMA's figures,
    or ``"puma560"``), or instead of it the motor envelope: ``no_load_speed`` (rad/s, as
    ``speed_limit``, ``"arm"`` included) and ``stall_torque`` (N m; default the torque
    limit); absent keys are ideal."""
    if not t:
        return None, {}
    keys = ("torque_limit", "rate_limit", "lag", "speed_limit", "no_load_speed",
            "stall_torque")
    _check_keys("actuator", t, set(keys))
    n_joints = getattr(plant, "n", 3)
    kw = {k: t[k] for k in keys if k in t}
    _from_arm(kw, "torque_limit", plant, "effort", PUMA560_PEAK_TORQUE)
    _from_arm(kw, "speed_limit", plant, "velocity", PUMA560_SPEED_LIMIT)
    _from_arm(kw, "no_load_speed", plant, "velocity", PUMA560_SPEED_LIMIT)
    try:
        act = Actuator(joints=n_joints, **kw)
    except ParameterError as err:
        raise err if err.key.startswith("actuator.") else err.prefixed("actuator") from None
    return act, dict(t)


def _arm(t: dict, base_dir: str | None = None, section: str = "robot"):
    """``[robot] arm = "name" | "path.toml"`` or ``urdf = "path.urdf"`` (with optional
    ``base_link`` / ``tip_link`` / ``lock`` / ``joints``): a generic n-joint arm
    (``ltsmc.arms``); ``section`` names the table in errors (``controller.model`` for the
    controller's own arm).  Relative paths are taken from the scenario file's folder and
    stored resolved, so a written scenario runs from wherever it lies."""
    from ..arms import Arm, load
    from ..arms.urdf import ROBOT_DATA, read_urdf, urdf_path
    if "urdf" in t:
        _check_keys(section, t, {"urdf", "base_link", "tip_link", "lock", "joints"})
        spec = t["urdf"]
        path = urdf_path(spec, base_dir, f"{section}.urdf")
        lock = t.get("lock", {})
        if not isinstance(lock, dict):
            raise ParameterError(f"{section}.lock", "must be a table of joint = position", lock)
        arm = Arm(read_urdf(path, t.get("base_link"), t.get("tip_link"), where=section,
                            lock=lock, joints=t.get("joints")))
        # a package's file is kept by its name (it runs where the package is installed)
        named = isinstance(spec, str) and spec.startswith(ROBOT_DATA)
        resolved = {"urdf": spec if named else str(path.resolve())}
        resolved.update({k: t[k] for k in ("base_link", "tip_link", "lock", "joints")
                         if k in t})
        return arm, resolved
    _check_keys(section, t, {"arm"})
    ref = t["arm"]
    if isinstance(ref, str) and ref.endswith(".toml") and base_dir is not None \
            and not Path(ref).is_absolute():
        ref = str(Path(base_dir) / ref)
    try:
        arm = load(ref)
    except ParameterError as err:
        raise err.prefixed(section) from None
    stored = str(Path(ref).resolve()) if isinstance(ref, str) and ref.endswith(".toml") \
        else t["arm"]
    return arm, {"arm": stored}


def _reference(t: dict, n_joints: int = 3) -> tuple[Reference, dict]:
    kind = choice("reference.type", t.get("type", "step"), tuple(_REFERENCES))
    cls, keymap = _REFERENCES[kind]
    _check_keys("reference", t, {"type", *keymap})
    kwargs = {keymap[k]: v for k, v in t.items() if k != "type"}
    if n_joints != 3:
        kwargs["joints"] = n_joints
    ref = _build("reference", cls, kwargs)
    resolved = {"type": kind}
    resolved.update({k: _plain(getattr(ref, attr)) for k, attr in keymap.items()})
    return ref, resolved


def _disturbance(t: dict, dt: float) -> tuple[Disturbance, dict]:
    kind = choice("disturbance.type", t.get("type", "none"),
                  ("none", "band-limited-white-noise"))
    if kind == "none":
        _check_keys("disturbance", t, {"type"})
        return NoDisturbance(), {"type": "none"}
    _check_keys("disturbance", t, {"type", "rms", "noise_power", "sample_time"})
    if "rms" in t and "noise_power" in t:
        raise ParameterError("disturbance.noise_power", "give rms or noise_power, not both",
                             t["noise_power"])
    kw = {"hold": t.get("sample_time", 0.1)}
    for key in ("rms", "noise_power"):
        if key in t:
            kw[key] = finite(f"disturbance.{key}", t[key])
    dist = _build("disturbance", BandLimitedWhiteNoise, kw)
    hold_ratio(dist.hold, dt)
    resolved = {"type": kind, "sample_time": dist.hold}
    if "noise_power" in t:
        resolved["noise_power"] = dist.noise_power
    else:
        resolved["rms"] = dist.rms
    return dist, resolved


def _uncertainty(t: dict) -> tuple[Uncertainty, dict]:
    kind = choice("uncertainty.type", t.get("type", "none"), ("none", "tolerance", "scale"))
    keys = {"none": {"type", "payload"}, "scale": {"type", "factor", "payload"},
            "tolerance": {"type", "factor", "payload", "mass", "inertia", "com"}}[kind]
    _check_keys("uncertainty", t, keys)
    payload = finite("uncertainty.payload", t.get("payload", 0.0))
    if payload < 0:
        raise ParameterError("uncertainty.payload", "must be >= 0 (kg at the wrist centre)",
                             t.get("payload"))
    if kind == "none":
        unc, resolved = NoUncertainty(), {"type": "none"}
    else:
        cls = Tolerance if kind == "tolerance" else Scale
        extra = {k: t[k] for k in ("mass", "inertia", "com") if k in t}
        unc = _build("uncertainty", cls, {"factor": t.get("factor", 1.0), **extra})
        resolved = {"type": kind, "factor": unc.factor}
        if kind == "tolerance":           # the arm bounds (the PUMA uses AKB's band)
            resolved.update({k: getattr(unc, k) for k in ("mass", "inertia", "com")})
    if payload > 0:
        unc = WithPayload(unc, payload)
    resolved["payload"] = payload
    return unc, resolved


def _sensor(t: dict, n_joints: int = 3):
    """``[sensor]``: ``encoder_counts`` (per joint revolution), ``velocity = "exact" |
    "difference" | "levant"`` (with ``velocity_lipschitz`` per joint and
    ``velocity_order``), ``velocity_cutoff`` (Hz, 0: none), ``delay`` (samples),
    ``encoder_side = "link" | "motor"``; absent: exact and immediate
    (``ltsmc.plant.sensors``)."""
    from ..plant.sensors import Sensor
    if not t:
        return None, {}
    keys = ("encoder_counts", "velocity", "velocity_cutoff", "delay", "velocity_lipschitz",
            "velocity_order", "encoder_side")
    _check_keys("sensor", t, set(keys))
    sen = Sensor(joints=n_joints, **{k: t[k] for k in keys if k in t})
    return sen, sen.describe()


def _measurement(t: dict, n_joints: int = 3) -> tuple[MeasurementNoise | None, dict]:
    kind = choice("measurement.type", t.get("type", "none"), ("none", "white"))
    if kind == "none":
        _check_keys("measurement", t, {"type"})
        return None, {"type": "none"}
    _check_keys("measurement", t, {"type", "q_std", "qd_std"})
    m = _build("measurement", MeasurementNoise, {"joints": n_joints, **{
        k: t[k] for k in ("q_std", "qd_std") if k in t}})
    return m, {"type": "white", "q_std": list(m.q_std), "qd_std": list(m.qd_std)}
