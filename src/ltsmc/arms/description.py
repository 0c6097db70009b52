"""Descriptions of serial arms: links, kinematics, inertia, armature, friction, gravity.

A description is plain validated data; :func:`read_arm_file` reads one from an arm TOML
file (the shipped arms are such files, each citing its source), and :meth:`ArmDescription.
params` packs it into the parameter vector the dynamics kernels read (``_rbd``).

Arm file format (SI units: m, rad, kg, kg m^2, N m s/rad, N m)::

    name = "planar-2"
    source = "Spong, Hutchinson, Vidyasagar (2006) ..."
    convention = "standard"          # DH convention: "standard" or "modified" (Craig)
    gravity = [0.0, -9.81, 0.0]      # gravity vector in the base frame, m/s^2
    coulomb_velocity = 0.01          # v_c of the smoothed Coulomb friction, rad/s

    [[link]]                         # one table per joint, base to tip
    name = "shoulder"
    a = 1.0                          # DH link length, m
    alpha = 0.0                      # DH link twist, rad
    d = 0.0                          # DH link offset, m
    offset = 0.0                     # joint angle at q = 0, rad
    mass = 1.0                       # kg, >= 0
    com = [-0.5, 0.0, 0.0]           # centre of mass in the link frame, m
    inertia = [0.0, 0.083, 0.083, 0.0, 0.0, 0.0]  # Ixx Iyy Izz Ixy Iyz Ixz about the COM
    armature = 0.0                   # reflected motor inertia G^2 Jm, kg m^2 (or give
                                     # motor_inertia = Jm and gear_ratio = G)
    viscous = 0.0                    # joint-side viscous friction, N m s/rad
    coulomb = 0.0                    # joint-side Coulomb friction, N m
    qlim = [-3.14, 3.14]             # joint range, rad
    effort = 87.0                    # the drive's peak joint torque, N m (> 0; default:
                                     # none).  ``[actuator] torque_limit = "arm"`` uses it
    velocity = 2.175                 # the joint's speed limit, rad/s (> 0; default: none)
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..util.validation import ParameterError, read_toml
from . import _rbd as R
from ._fixed import dot

__all__ = ["Link", "ArmDescription", "read_arm_file"]

CONVENTIONS = ("standard", "modified", "urdf")


def _num(key: str, value: Any, low: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(key, "must be a finite number", value)
    if low is not None and value < low:
        raise ParameterError(key, f"must be >= {low:g}", value)
    return float(value)


def _vec(key: str, value: Any, size: int) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != size:
        raise ParameterError(key, f"must be a list of {size} numbers", value)
    return tuple(_num(key, v) for v in value)


@dataclass(frozen=True)
class Link:
    """One revolute joint and the link it moves (DH parameters in the arm's convention).

    ``inertia`` is ``(Ixx, Iyy, Izz, Ixy, Iyz, Ixz)`` about the centre of mass, in the
    link frame; it must be positive semi-definite.
    """

    name: str
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    offset: float = 0.0
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    armature: float = 0.0
    gear_ratio: float = 1.0                    # motor turns per joint turn (signed); for
    #                                            a motor-side encoder and the transmission
    viscous: float = 0.0
    coulomb: float = 0.0
    qlim: tuple[float, float] = (-math.pi, math.pi)
    effort: float = math.inf                   # peak joint torque of the drive, N m
    velocity: float = math.inf                 # the joint's speed limit, rad/s
    origin: tuple[float, ...] = (0.0,) * 6     # URDF chains: joint origin xyz, rpy
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)   # URDF chains: joint axis
    prismatic: bool = False                    # URDF chains: the joint slides along axis

    def __post_init__(self) -> None:
        w = f"link {self.name!r}"
        object.__setattr__(self, "origin", _vec(f"{w}.origin", self.origin, 6))
        ax = _vec(f"{w}.axis", self.axis, 3)
        norm = math.sqrt(sum(x * x for x in ax))
        if not norm > 0:
            raise ParameterError(f"{w}.axis", "must be a non-zero vector", list(ax))
        object.__setattr__(self, "axis", tuple(x / norm for x in ax))
        if not isinstance(self.prismatic, bool):
            raise ParameterError(f"{w}.prismatic", "must be true or false", self.prismatic)
        for k in ("a", "alpha", "d", "offset"):
            object.__setattr__(self, k, _num(f"{w}.{k}", getattr(self, k)))
        for k in ("mass", "armature", "viscous", "coulomb"):
            object.__setattr__(self, k, _num(f"{w}.{k}", getattr(self, k), 0.0))
        g = _num(f"{w}.gear_ratio", self.gear_ratio)
        if g == 0.0:
            raise ParameterError(f"{w}.gear_ratio", "must be a number != 0 (motor turns per "
                                 "joint turn)", g)
        object.__setattr__(self, "gear_ratio", g)
        object.__setattr__(self, "com", _vec(f"{w}.com", self.com, 3))
        object.__setattr__(self, "inertia", _vec(f"{w}.inertia", self.inertia, 6))
        lo, hi = _vec(f"{w}.qlim", self.qlim, 2)
        if not lo < hi:
            raise ParameterError(f"{w}.qlim", "must satisfy low < high", [lo, hi])
        object.__setattr__(self, "qlim", (lo, hi))
        e = self.effort
        if isinstance(e, bool) or not isinstance(e, (int, float)) or not e > 0:
            raise ParameterError(f"{w}.effort", "must be a number > 0 (N m)", e)
        object.__setattr__(self, "effort", float(e))
        v = self.velocity
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise ParameterError(f"{w}.velocity", "must be a number > 0 (rad/s)", v)
        object.__setattr__(self, "velocity", float(v))
        if np.linalg.eigvalsh(self.inertia_matrix()).min() < -1e-12 * max(
                1.0, max(abs(x) for x in self.inertia)):
            raise ParameterError(f"{w}.inertia", "must be a positive semi-definite tensor "
                                 "(Ixx Iyy Izz Ixy Iyz Ixz about the COM)", list(self.inertia))

    def inertia_matrix(self) -> NDArray[np.float64]:
        xx, yy, zz, xy, yz, xz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


@dataclass(frozen=True)
class ArmDescription:
    """A serial arm of ``n >= 1`` revolute joints.  ``notes``: what its reader did beyond
    the moving chain (joints locked, links that are only frames), for ``ltsmc arm show``."""

    name: str
    links: tuple[Link, ...]
    convention: str = "standard"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    coulomb_velocity: float = 0.01
    source: str = ""
    defaults: dict[str, dict[str, Any]] = field(default_factory=dict, compare=False)
    notes: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if len(self.links) < 1:
            raise ParameterError("link", "an arm has at least one joint", len(self.links))
        if self.convention not in CONVENTIONS:
            raise ParameterError("convention", 'must be "standard", "modified" or "urdf"',
                                 self.convention)
        object.__setattr__(self, "gravity", _vec("gravity", self.gravity, 3))
        v = _num("coulomb_velocity", self.coulomb_velocity)
        if v <= 0:
            raise ParameterError("coulomb_velocity", "must be > 0", v)
        slides = [ln.name for ln in self.links if ln.prismatic]
        if slides and self.convention != "urdf":
            raise ParameterError(f"link {slides[0]!r}.prismatic", "is for URDF chains (the DH "
                                 "conventions here are revolute)", True)
        names = [ln.name for ln in self.links]
        if len(set(names)) != len(names):
            raise ParameterError("link.name", "joint names must be unique", names)
        object.__setattr__(self, "links", tuple(self.links))

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(ln.name for ln in self.links)

    @property
    def mdh(self) -> int:
        """The kernels' switch: 0 standard DH, 1 modified DH, 2 a URDF chain."""
        return CONVENTIONS.index(self.convention)

    @property
    def effort(self) -> tuple[float, ...]:
        """The drives' peak joint torques, N m (``inf`` where the file gives none)."""
        return tuple(ln.effort for ln in self.links)

    @property
    def velocity(self) -> tuple[float, ...]:
        """The joints' speed limits, rad/s (``inf`` where the file gives none)."""
        return tuple(ln.velocity for ln in self.links)

    @property
    def has_friction(self) -> bool:
        return any(ln.viscous or ln.coulomb for ln in self.links)

    def params(self) -> NDArray[np.float64]:
        """The parameter vector of the dynamics kernels (layout in ``_rbd``)."""
        p = np.zeros(R.n_params(self.n))
        for i, ln in enumerate(self.links):
            k = i * R.NP
            ca, sa = math.cos(ln.alpha), math.sin(ln.alpha)
            p[k + R.A], p[k + R.CA], p[k + R.SA], p[k + R.D] = ln.a, ca, sa, ln.d
            p[k + R.OFF], p[k + R.MASS] = ln.offset, ln.mass
            c = np.array(ln.com)
            m = ln.mass
            p[k + R.HX:k + R.HX + 3] = m * c
            ibar = ln.inertia_matrix() + m * (dot(c, c) * np.eye(3) - np.outer(c, c))
            p[k + R.IXX:k + R.IXX + 6] = [ibar[0, 0], ibar[1, 1], ibar[2, 2], ibar[0, 1],
                                          ibar[1, 2], ibar[0, 2]]
            if self.convention == "urdf":
                u, b = np.array(ln.axis), np.zeros(3)
                p[k + R.R0:k + R.R0 + 9] = rpy_matrix(*ln.origin[3:]).ravel()
                p[k + R.P0:k + R.P0 + 3] = ln.origin[:3]
            elif self.mdh:
                u, b = np.array([0.0, 0.0, 1.0]), np.zeros(3)
            else:
                u = np.array([0.0, sa, ca])
                b = -np.array([ln.a, ln.d * sa, ln.d * ca])
            if ln.prismatic:          # S = (0, u): no rotation, a translation along u
                p[k + R.UX:k + R.UX + 3] = 0.0
                p[k + R.BUX:k + R.BUX + 3] = u
            else:
                p[k + R.UX:k + R.UX + 3] = u
                p[k + R.BUX:k + R.BUX + 3] = np.cross(b, u)
            p[k + R.ARM], p[k + R.VISC], p[k + R.COUL] = ln.armature, ln.viscous, ln.coulomb
            p[k + R.VCOUL] = self.coulomb_velocity
        p[self.n * R.NP:] = self.gravity
        return p


def rpy_matrix(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """URDF's fixed-axis roll-pitch-yaw: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def combine_inertia(parts: list[tuple[float, NDArray, NDArray]]
                    ) -> tuple[float, NDArray, NDArray]:
    """Rigid bodies ``(mass, com, inertia about the com)``, all in one frame, as one body:
    total mass, its centre of mass and its inertia about it (parallel-axis theorem)."""
    mass = sum(m for m, _, _ in parts)
    first = sum((m * c for m, c, _ in parts), np.zeros(3))
    com = first / mass if mass > 0 else np.zeros(3)
    inertia = np.zeros((3, 3))
    for m, c, ic in parts:
        r = c - com
        inertia += ic + m * (dot(r, r) * np.eye(3) - np.outer(r, r))
    return mass, com, inertia


_LINK_KEYS = {"name", "a", "alpha", "d", "offset", "mass", "com", "inertia", "armature",
              "motor_inertia", "gear_ratio", "viscous", "coulomb", "qlim",
              "effort", "velocity"}
_ARM_KEYS = {"name", "source", "convention", "gravity", "coulomb_velocity", "link", "defaults"}


def _link(i: int, t: Any) -> Link:
    where = f"link[{i}]"
    if not isinstance(t, dict):
        raise ParameterError(where, "must be a table", t)
    unknown = sorted(set(t) - _LINK_KEYS)
    if unknown:
        raise ParameterError(f"{where}.{unknown[0]}", "unknown key; allowed: "
                             + ", ".join(sorted(_LINK_KEYS)), t[unknown[0]])
    t = dict(t)
    t.setdefault("name", f"joint{i + 1}")
    if "motor_inertia" in t or "gear_ratio" in t:
        if "armature" in t:
            raise ParameterError(f"{where}.armature", "give armature or motor_inertia and "
                                 "gear_ratio, not both", t["armature"])
        jm = _num(f"{where}.motor_inertia", t.pop("motor_inertia", 0.0), 0.0)
        g = _num(f"{where}.gear_ratio", t.pop("gear_ratio", 1.0))
        t["armature"] = g * g * jm
        t["gear_ratio"] = g
    return Link(**t)


def read_arm_file(path: str | Path) -> ArmDescription:
    """Read an arm TOML file (format in this module's docstring).  A file is read and
    checked once per version (its size and modification time): a tuning re-validates
    its scenario, and so reads its arm, for every candidate (0.1 s of a Panda
    generation's 0.55 s, measured with cProfile, before)."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError:
        return _read_arm_file(path)    # read_toml names the file that is not there
    desc = _read_arm_file_once(str(path.resolve()), st.st_mtime_ns, st.st_size)
    return replace(desc, defaults=copy.deepcopy(desc.defaults))


@lru_cache(maxsize=64)
def _read_arm_file_once(path: str, mtime_ns: int, size: int) -> ArmDescription:
    return _read_arm_file(Path(path))


def _read_arm_file(path: Path) -> ArmDescription:
    data = read_toml(path, "arm")
    unknown = sorted(set(data) - _ARM_KEYS)
    if unknown:
        raise ParameterError(unknown[0], "unknown key; allowed: " + ", ".join(sorted(_ARM_KEYS)),
                             data[unknown[0]])
    links = data.get("link")
    if not isinstance(links, list) or not links:
        raise ParameterError("link", "an arm file needs one [[link]] table per joint",
                             show_value=False)
    return ArmDescription(
        name=str(data.get("name", path.stem)),
        links=tuple(_link(i, t) for i, t in enumerate(links)),
        convention=data.get("convention", "standard"),
        gravity=tuple(data.get("gravity", (0.0, 0.0, -9.81))),
        coulomb_velocity=data.get("coulomb_velocity", 0.01),
        source=str(data.get("source", "")),
        defaults=data.get("defaults", {}))
