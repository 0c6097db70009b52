"""Serial chains from URDF files, parsed by yourdfpy (the optional extra ``ltsmc[urdf]``).

Why yourdfpy: it is maintained, parses URDF into plain dataclasses (joint origins and
axes, inertial origin, mass and tensor) without needing ROS, and can skip loading meshes.
ltsmc only reads those fields; it never parses XML itself.

The chain runs from ``base_link`` (default: the root) to ``tip_link`` (default: the one
leaf; a branching tree needs ``tip_link``).  Revolute and continuous joints move; a fixed
joint's child is folded rigidly into the moving link before it.  Errors name the link or
joint: a moving link without ``<inertial>``, a non-positive mass, an inertia tensor that
is not positive definite, an unsupported joint type (prismatic, floating, planar) or a
branching chain without ``tip_link``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._validation import ParameterError
from ._fixed import matmul, matvec, rotate_inertia
from .description import ArmDescription, Link, combine_inertia

__all__ = ["read_urdf"]

MOVING = ("revolute", "continuous")


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a rotation matrix (URDF's Rz(y) Ry(p) Rx(r))."""
    pitch = float(np.arcsin(-np.clip(R[2, 0], -1.0, 1.0)))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        roll = float(np.arctan2(R[2, 1], R[2, 2]))
        yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    else:                                   # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = float(np.arctan2(-R[0, 1], R[1, 1]))
    return roll, pitch, yaw


def _inertial(link, where: str, required: bool):
    """``(mass, com, inertia about the com)`` in the link frame, validated."""
    inert = link.inertial
    if inert is None or inert.mass is None:
        if required:
            raise ParameterError(where, f"link {link.name!r} has no <inertial> (mass and "
                                 "inertia are needed to simulate it)", show_value=False)
        return None
    m = float(inert.mass)
    if not m > 0:
        raise ParameterError(where, f"link {link.name!r} has a non-positive mass", m)
    T = np.eye(4) if inert.origin is None else np.asarray(inert.origin, dtype=float)
    Ic = np.zeros((3, 3)) if inert.inertia is None else np.asarray(inert.inertia, dtype=float)
    Ic = 0.5 * (Ic + Ic.T)
    if np.linalg.eigvalsh(Ic).min() <= 0:
        raise ParameterError(where, f"link {link.name!r} has an inertia tensor that is not "
                             "positive definite", np.round(Ic, 6).tolist())
    R = T[:3, :3]
    return m, T[:3, 3].copy(), rotate_inertia(R, Ic)


def _chain(robot, base: str | None, tip: str | None, where: str) -> list:
    """The joints from ``base`` to ``tip``, in order."""
    by_child = {j.child: j for j in robot.joints}
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    names = {ln.name for ln in robot.links}
    roots = [n for n in names if n not in by_child]
    for key, value in (("base_link", base), ("tip_link", tip)):
        if value is not None and value not in names:
            raise ParameterError(f"{where}.{key}", "is not a link of the URDF", value)
    if base is None:
        if len(roots) != 1:
            raise ParameterError(f"{where}.base_link", "is needed: the URDF has several "
                                 "roots", sorted(roots))
        base = roots[0]
    if tip is None:
        path, link = [], base
        while link in children:
            kids = children[link]
            if len(kids) > 1:
                raise ParameterError(f"{where}.tip_link", f"is needed: link {link!r} "
                                     "branches into " + ", ".join(repr(j.child) for j in kids),
                                     show_value=False)
            path.append(kids[0])
            link = kids[0].child
        return path
    path, link = [], tip
    while link != base:
        if link not in by_child:
            raise ParameterError(f"{where}.tip_link", f"is not below base_link {base!r}", tip)
        path.append(by_child[link])
        link = by_child[link].parent
    return path[::-1]


def _origin(joint) -> np.ndarray:
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def read_urdf(path: str | Path, base_link: str | None = None, tip_link: str | None = None,
              where: str = "robot") -> ArmDescription:
    """The serial chain of a URDF file as an :class:`ArmDescription` (``convention =
    "urdf"``); errors are :class:`ParameterError` naming the key, link or joint."""
    try:
        import yourdfpy
    except ImportError:
        raise ParameterError(f"{where}.urdf", "needs the optional dependency yourdfpy: "
                             "pip install 'ltsmc[urdf]'", show_value=False) from None
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{where}.urdf", "no such file", str(path))
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False,
                                  load_collision_meshes=False)
    except Exception as err:   # yourdfpy raises several types for malformed files
        raise ParameterError(f"{where}.urdf", f"cannot parse {path.name}: {err}",
                             show_value=False) from None
    robot = urdf.robot
    links = {ln.name: ln for ln in robot.links}
    joints = _chain(robot, base_link, tip_link, where)
    # walk the chain: accumulate fixed transforms; fold fixed children into the moving link
    out: list[dict] = []
    pending = np.eye(4)      # transform from the last moving link frame (or base) so far
    for j in joints:
        T = matmul(pending, _origin(j))
        child = links[j.child]
        if j.type in MOVING:
            axis = (0.0, 0.0, 1.0) if j.axis is None else tuple(float(a) for a in j.axis)
            inert = _inertial(child, where, required=True)
            lo, hi = (-np.pi, np.pi)
            if j.type == "revolute" and j.limit is not None and j.limit.lower is not None:
                lo, hi = float(j.limit.lower), float(j.limit.upper)
            effort = float("inf")     # URDF <limit effort>: the joint's peak torque, N m
            if j.limit is not None and j.limit.effort is not None and j.limit.effort > 0:
                effort = float(j.limit.effort)
            out.append({"name": j.name, "origin": (*T[:3, 3], *_rpy(T[:3, :3])),
                        "axis": axis, "parts": [inert], "qlim": (lo, hi), "effort": effort})
            pending = np.eye(4)
        elif j.type == "fixed":
            pending = T
            inert = _inertial(child, where, required=False)
            if inert is not None and out:
                m, c, ic = inert
                R, p = T[:3, :3], T[:3, 3]
                out[-1]["parts"].append((m, matvec(R, c) + p, rotate_inertia(R, ic)))
        else:
            raise ParameterError(where, f"joint {j.name!r} is {j.type!r}: only revolute, "
                                 "continuous and fixed joints are supported",
                                 show_value=False)
    if not out:
        raise ParameterError(where, "the chain has no revolute joint", show_value=False)
    built = []
    for d in out:
        m, com, ic = combine_inertia(d["parts"])
        built.append(Link(name=d["name"], mass=m, com=tuple(com),
                          inertia=(ic[0, 0], ic[1, 1], ic[2, 2], ic[0, 1], ic[1, 2], ic[0, 2]),
                          qlim=d["qlim"], effort=d["effort"], origin=d["origin"],
                          axis=d["axis"]))
    return ArmDescription(name=robot.name or path.stem, links=tuple(built), convention="urdf",
                          source=f"URDF {path.name}")
