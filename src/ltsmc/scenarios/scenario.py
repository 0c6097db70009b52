"""Scenario files (TOML, ``scenario-format.md``) -> validated objects.

A scenario is parsed once, at the edge: every key is checked (unknown keys are errors),
every default is filled in, and the result holds ready objects (controller, reference,
disturbance, plant, uncertainty) plus the fully resolved table that ``ltsmc run`` writes
back as ``scenario.resolved.toml``.  Errors are :class:`ParameterError` with the dotted
key, e.g. ``controller.phi: must be > 0 (got -0.1)``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from ..util.validation import ParameterError, choice, positive, positive_int, read_toml
from ..plant.actuators import Actuator
from ..plant.sensors import Sensor
from ..controllers import Controller, registry
from ..plant.disturbances import Disturbance, MeasurementNoise
from ..plant.friction import JointFriction, StickFriction
from ..plant.transmission import Transmission
from ..records.metrics import StepMetrics
from ..models import Puma560
from ..plant.references import Reference
from ..engine.inputs import n_samples_for
from ..engine.run import simulate, simulate_metrics
from ..records.trajectory import Trajectory
from ..plant.uncertainty import Uncertainty
from .tables import (_actuator, _arm, _build, _check_keys, _constants, _dataclass_table,
                     _disturbance, _friction, _measurement, _reference, _sensor, _table,
                     _transmission, _uncertainty)

__all__ = ["Scenario", "Simulation", "load_scenario", "parse_scenario", "shipped_scenarios",
           "shipped_scenario_path", "resolve_scenario_arg"]

#: the shipped laws by their ``controller.type`` (ltsmc's ``ltsmc.controllers`` entry points)
CONTROLLERS: dict[str, type[Controller]] = registry.shipped()


@dataclass(frozen=True)
class Simulation:
    """The ``[simulation]`` table."""

    duration: float = 10.0
    control_dt: float = 0.001
    substeps: int = 1
    batch: int = 1
    seed: int = 0
    record: str = "full"

    @property
    def record_every(self) -> int:
        """Row stride for ``record = "every:N"`` (1 for "full" and "metrics")."""
        return int(self.record.split(":")[1]) if self.record.startswith("every:") else 1


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: ready objects plus the resolved table."""

    name: str
    simulation: Simulation
    plant: Any   # Puma560Constants (the paper's model) or an ltsmc.arms.Arm
    reference: Reference
    controller: Controller
    disturbance: Disturbance
    uncertainty: Uncertainty
    resolved: dict[str, Any]
    measurement: MeasurementNoise | None = None
    base_dir: str | None = None      # the scenario file's folder (for "module:Class" laws)
    actuator: Actuator | None = None
    friction: JointFriction | StickFriction | None = None
    sensor: Sensor | None = None
    transmission: Transmission | None = None

    def setup(self) -> dict[str, Any]:
        """What this scenario gives :func:`ltsmc.simulate` and
        :func:`ltsmc.simulate_metrics`, by their keyword names: the one place a scenario is
        spelled out as a run's arguments (its runs, records and engine are the caller's)."""
        s = self.simulation
        return dict(controller=self.controller, reference=self.reference,
                    disturbance=self.disturbance, plant=self.plant, duration=s.duration,
                    control_dt=s.control_dt, substeps=s.substeps, batch=s.batch, seed=s.seed,
                    uncertainty=self.uncertainty, measurement=self.measurement,
                    actuator=self.actuator, friction=self.friction, sensor=self.sensor,
                    transmission=self.transmission)

    def run(self, runs: list[int] | None = None, engine_name: str = "fast",
            record_every: int | None = None, threads: int | None = None,
            spectra: bool = True, lanes: int | None = None) -> Trajectory:
        """Simulate this scenario (all ``batch`` runs unless ``runs`` is given;
        ``spectra``, ``lanes``: as :func:`ltsmc.simulate`)."""
        every = self.simulation.record_every if record_every is None else record_every
        return simulate(
            **self.setup(), runs=runs, record_every=every,
            engine_name=engine_name,  # type: ignore[arg-type]
            info={"scenario": self.resolved, "scenario_name": self.name}, threads=threads,
            spectra=spectra, lanes=lanes)

    def run_metrics(self, runs: list[int] | None = None, engine_name: str = "fast",
                    threads: int | None = None, raise_on_failure: bool = True,
                    lanes: int | None = None) -> StepMetrics:
        """The metrics of this scenario's runs, without materialising trajectories
        (``lanes``: as :func:`ltsmc.simulate`)."""
        return simulate_metrics(
            **self.setup(), runs=runs,
            engine_name=engine_name,  # type: ignore[arg-type]
            threads=threads, raise_on_failure=raise_on_failure, name=self.name, lanes=lanes)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.resolved)

    def replace(self, changes: dict[str, Any]) -> "Scenario":
        """A new, re-validated scenario with dotted keys replaced.

        ``{"controller.K": 20}`` sets one key; setting a section's ``type`` resets that
        section to its defaults first; setting one of ``disturbance.rms`` /
        ``disturbance.noise_power`` drops the other.
        """
        return parse_scenario(_changed(self.resolved, changes), self.base_dir)

    def controller_with(self, changes: dict[str, Any]) -> Controller:
        """The controller of ``self.replace(changes)`` for changes of ``controller.*``
        keys only, built without re-reading the rest of the scenario (its plant is this
        scenario's): a tuner's candidates differ only in their law's keys."""
        other = [k for k in changes if not k.startswith("controller.")]
        if other:
            raise ParameterError(other[0], "controller_with changes controller.* keys; "
                                 "use replace", show_value=False)
        table = _changed({"controller": self.resolved["controller"]}, changes)
        return _controller(_table(table, "controller", ""), self.reference, self.plant,
                           self.base_dir)[0]


def _changed(resolved: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """A copy of the scenario table ``resolved`` with the dotted keys of ``changes`` set
    (the rules of :meth:`Scenario.replace`)."""
    table = copy.deepcopy(resolved)
    exclusive = {"rms": "noise_power", "noise_power": "rms"}
    for key, value in changes.items():
        *path, last = key.split(".")
        node = table
        for part in path:
            node = node.setdefault(part, {})
        if last == "type" and path:
            keep = {"model"} if path == ["controller"] else set()
            for k in [k for k in node if k not in keep]:
                del node[k]
        if path == ["disturbance"] and last in exclusive:
            node.pop(exclusive[last], None)
        node[last] = value
    return table


# ----------------------------------------------------------------------------- sections
def _simulation(t: dict) -> Simulation:
    _check_keys("simulation", t, {f.name for f in fields(Simulation)})
    d = Simulation()
    duration = positive("simulation.duration", t.get("duration", d.duration))
    dt = positive("simulation.control_dt", t.get("control_dt", d.control_dt))
    n_samples_for(duration, dt)
    substeps = positive_int("simulation.substeps", t.get("substeps", d.substeps))
    batch = positive_int("simulation.batch", t.get("batch", d.batch))
    seed = positive_int("simulation.seed", t.get("seed", d.seed), minimum=0)
    record = t.get("record", d.record)
    if not isinstance(record, str) or not (
            record in ("full", "metrics") or (record.startswith("every:")
                                              and record[6:].isdigit() and int(record[6:]) >= 1)):
        raise ParameterError("simulation.record", 'must be "full", "every:N" (N >= 1) or '
                             '"metrics"', record)
    return Simulation(duration, dt, substeps, batch, seed, record)


def _law_file(module: str, base_dir: str | None) -> Path | None:
    """The file of a law module: ``path/file.py`` as given (relative to the scenario
    file), or ``module`` as ``module.py`` beside the scenario file; None otherwise."""
    if module.endswith(".py"):
        p = Path(module)
        return p if p.is_absolute() or base_dir is None else Path(base_dir) / p
    if base_dir is not None and (Path(base_dir) / f"{module}.py").is_file():
        return Path(base_dir) / f"{module}.py"
    return None


def _import_file(path: Path, kind: str):
    import hashlib
    import importlib.util
    import sys
    if not path.is_file():
        raise ParameterError("controller.type", f"no law module file {str(path)!r}", kind)
    # named by the file's text, not its path: two files of one name but other texts never
    # share a module, an edited file is a new module, and the same file copied to another
    # folder (a study's workers import it by its path, a test from its temporary folder)
    # is the same module name, so its kernel, whose cache entries numba keys by the law's
    # module and name (ltsmc.engine.kernels), loads from the disk cache instead of compiling
    # again (a path-named module compiled a new kernel for every new folder: 60-80 s)
    name = f"{path.stem}_{hashlib.sha1(path.read_bytes()).hexdigest()[:8]}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except Exception as err:
        del sys.modules[name]
        raise ParameterError("controller.type", f"cannot import {path.name}: "
                             f"{type(err).__name__}: {err}", kind) from None
    return mod


def resolved_law_type(kind: str, base_dir: str | None) -> str:
    """``controller.type`` as a written scenario stores it: a law module found beside the
    scenario file becomes ``"/absolute/path/module.py:ClassName"``, so that the written
    file (``scenario.resolved.toml``, ``tuned/*.toml``, a study's worker) finds it from
    anywhere; shipped names, installed modules and entry points stay as they are."""
    if not isinstance(kind, str) or ":" not in kind:
        return kind
    module, _, name = kind.partition(":")
    path = _law_file(module, base_dir)
    return kind if path is None else f"{path.resolve()}:{name}"


def controller_class(kind: Any, base_dir: str | None = None) -> type[Controller]:
    """The class behind ``controller.type``: a shipped law's name, ``"module:ClassName"``
    (the module found beside the scenario file, then on ``sys.path``),
    ``"path/module.py:ClassName"`` (a file, relative to the scenario file), or the name of
    an ``ltsmc.controllers`` entry point of an installed package."""
    import importlib
    import sys
    if isinstance(kind, str) and kind in CONTROLLERS:
        return CONTROLLERS[kind]
    if not isinstance(kind, str) or not kind:
        choice("controller.type", kind, tuple(CONTROLLERS))
    if ":" in kind and kind.partition(":")[0].endswith(".py"):
        module, _, name = kind.rpartition(":")
        mod = _import_file(_law_file(module, base_dir), kind)
        where = Path(module).name
    elif ":" in kind:
        module, _, name = kind.partition(":")
        added = base_dir is not None and base_dir not in sys.path
        if added:
            sys.path.insert(0, base_dir)
        try:
            mod = importlib.import_module(module)
        except ImportError as err:
            raise ParameterError("controller.type", f"cannot import module {module!r} "
                                 f"(looked beside the scenario file and on sys.path): {err}",
                                 kind) from None
        finally:
            if added:
                sys.path.remove(base_dir)
        where = f"module {module!r}"
    else:
        cls = registry.lookup(kind)
        if cls is None:
            opts = " | ".join(f'"{a}"' for a in CONTROLLERS)
            raise ParameterError("controller.type", f"must be one of {opts}, "
                                 '"module:ClassName" or an ltsmc.controllers entry point',
                                 kind)
    if ":" in kind:
        cls = getattr(mod, name, None)
        if cls is None:
            raise ParameterError("controller.type", f"{where} has no {name!r}", kind)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ParameterError("controller.type", "must name a subclass of "
                             "ltsmc.controllers.Controller", kind)
    return cls


def _controller(t: dict, reference: Reference, plant: Any, base_dir: str | None = None,
                sensor_delay: int = 0) -> tuple[Controller, dict]:
    kind = t.get("type", "smc")
    cls = controller_class(kind, base_dir)
    hidden = {"model", *cls.from_scenario}     # fields the scenario sets, not the user
    keys = {f.name for f in fields(cls)} - hidden
    _check_keys("controller", t, {"type", "model", *keys})
    model_table = _table(t, "model", "controller.")
    from ..arms import Arm
    if isinstance(plant, Arm) and model_table:
        # the controller's own description of the arm (another arm file or URDF): real
        # model error; it must have the plant's joints
        if not ("arm" in model_table or "urdf" in model_table):
            raise ParameterError("controller.model", "on a generic arm is another description "
                                 "of it: arm = \"name\" | \"file.toml\" or urdf = \"file\"",
                                 model_table, show_value=False)
        nominal, model_resolved = _arm(model_table, base_dir, "controller.model")
        if nominal.n != plant.n:
            raise ParameterError("controller.model", f"has {nominal.n} joints; the plant has "
                                 f"n = {plant.n}", nominal.n)
    elif model_table:
        nominal, model_resolved = _constants("controller.model", model_table)
    else:  # default: the controller's model is the plant's
        nominal, model_resolved = plant, None
    kwargs = {**cls.sensor_fields(sensor_delay),     # a value the user gave wins
              **{k: v for k, v in t.items() if k not in ("type", "model")}}
    kwargs.update(cls.scenario_fields(reference))
    model = nominal if isinstance(nominal, Arm) else Puma560(nominal)
    ctrl = _build("controller", cls, {**kwargs, "model": model})
    resolved = {"type": resolved_law_type(kind, base_dir), **_dataclass_table(ctrl, hidden)}
    if model_resolved is not None:
        resolved["model"] = model_resolved
    return ctrl, resolved


def parse_scenario(data: dict[str, Any], base_dir: str | None = None) -> Scenario:
    """Validate a scenario table (as read from TOML) and build its objects; ``base_dir``
    (the scenario file's folder) is where a ``"module:ClassName"`` law is looked for
    first."""
    if not isinstance(data, dict):
        raise ParameterError("scenario", "must be a table", data, show_value=False)
    _check_keys("scenario", data, {"name", "simulation", "robot", "reference", "controller",
                                   "disturbance", "uncertainty", "measurement", "actuator",
                                   "sensor"})
    name = data.get("name", "scenario")
    if not isinstance(name, str) or not name.strip():
        raise ParameterError("name", "must be a non-empty string", name)
    sim = _simulation(_table(data, "simulation", ""))
    robot = dict(_table(data, "robot", ""))
    fric_table = robot.pop("friction", None)
    trans_table = robot.pop("transmission", None)
    explicit = "urdf" not in robot and robot.get("arm", "puma560") in ("puma560",
                                                                       "puma560-akb")
    if explicit:
        plant, robot_resolved = _constants("robot", {k: v for k, v in robot.items()
                                                     if k != "arm"})
        n_joints = 3
    else:
        plant, robot_resolved = _arm(robot, base_dir)
        n_joints = plant.n
    fric, fric_resolved = _friction(fric_table, n_joints, explicit)
    trans, trans_resolved = _transmission(trans_table, plant)
    robot_resolved = {**robot_resolved, **{k: v for k, v in (
        ("friction", fric_resolved), ("transmission", trans_resolved)) if v}}
    reference, ref_resolved = _reference(_table(data, "reference", ""), n_joints)
    sen, sen_resolved = _sensor(_table(data, "sensor", ""), n_joints)
    ctrl, ctrl_resolved = _controller(_table(data, "controller", ""), reference, plant,
                                      base_dir, 0 if sen is None else sen.delay)
    dist, dist_resolved = _disturbance(_table(data, "disturbance", ""), sim.control_dt)
    unc, unc_resolved = _uncertainty(_table(data, "uncertainty", ""))
    meas, meas_resolved = _measurement(_table(data, "measurement", ""), n_joints)
    act, act_resolved = _actuator(_table(data, "actuator", ""), plant)
    resolved = {
        "name": name,
        "simulation": _dataclass_table(sim),
        "robot": robot_resolved,
        "reference": ref_resolved,
        "controller": ctrl_resolved,
        "disturbance": dist_resolved,
        "uncertainty": unc_resolved,
        "measurement": meas_resolved,
    }
    if act_resolved:
        resolved["actuator"] = act_resolved
    if sen_resolved:
        resolved["sensor"] = sen_resolved
    from ..engine.inputs import checked_sensor
    ctrl.check_sensor(checked_sensor(sen, n_joints, meas))
    return Scenario(name, sim, plant, reference, ctrl, dist, unc, resolved, meas, base_dir,
                    act, fric, sen, trans)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    data = read_toml(path, "scenario", "toml")
    return parse_scenario(data, str(path.resolve().parent))


# ----------------------------------------------------------------------------- shipped
def _scenario_dir():
    return resources.files("ltsmc.scenarios") / "shipped"


def shipped_scenarios() -> list[str]:
    """Names of the scenarios that ship with the package."""
    return sorted(p.name[:-5] for p in _scenario_dir().iterdir() if p.name.endswith(".toml"))


def shipped_scenario_path(name: str) -> Path:
    path = Path(str(_scenario_dir() / f"{name}.toml"))
    if not path.is_file():
        raise ParameterError("scenario", "no shipped scenario of that name (see `ltsmc "
                             "scenarios list`)", name)
    return path


def resolve_scenario_arg(arg: str) -> Path:
    """A path to a scenario file, or the name of a shipped one."""
    p = Path(arg)
    if p.suffix == ".toml" or p.exists():
        return p
    return shipped_scenario_path(arg)
