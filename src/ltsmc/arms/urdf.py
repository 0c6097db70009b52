"""Serial chains from URDF files as robots ship them, parsed by yourdfpy (the optional
extra ``ltsmc[urdf]``).

Why yourdfpy: it is maintained, parses URDF into plain dataclasses (joint origins, axes,
limits and mimics, inertial origin, mass and tensor) without needing ROS, and can skip
loading meshes.  ltsmc only reads those fields; it never parses XML itself.

What moves: the revolute and continuous joints of the chain from ``base_link`` (default:
the root) to ``tip_link`` (default: the one leaf; a branching tree needs ``tip_link``, and
the error lists the leaves it could end at), or exactly the joints named in ``joints``
(they must lie on one path).  Everything else is *locked*, as Pinocchio's reduced model
does: every other joint of the tree (a gripper's fingers, a second arm, the joints past the
tip) is held at its neutral position (0, or the position ``lock = {name = value}`` gives; a
mimic joint follows its leader), and the bodies behind it are attached rigidly to the
moving link they hang from.  Massless, inertia-free links (``tool0``, ``panda_link8``,
frames of sensors) are frames: they carry no body.  Moving joints are limited by
``<limit>``: ``effort`` becomes the drive's torque limit, ``velocity`` the joint's speed
limit (both shown by ``ltsmc arm show``).

Errors name the link, joint or key: a moving link with no mass anywhere on it, a link
with a mass but no inertia tensor or a non-positive mass, an inertia tensor with a
negative eigenvalue, a floating or planar joint that should move (revolute, continuous and
prismatic joints move; a prismatic one needs its ``<limit>``), a ``lock`` or
``joints`` name the file does not have, a joint list that is not a chain.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from ..util.validation import ParameterError
from ._fixed import matmul, matvec, rotate_inertia
from .description import ArmDescription, Link, combine_inertia

__all__ = ["read_urdf", "urdf_path", "robot_data_dir", "ROBOT_DATA"]

#: prefix of a URDF named inside the example-robot-data package
#: (``"example-robot-data:ur_description/urdf/ur5_robot.urdf"``)
ROBOT_DATA = "example-robot-data:"


def robot_data_dir(key: str = "urdf", spec: str | None = None) -> Path:
    """The robots folder of the installed example-robot-data package, the maintained
    collection of robot descriptions (UR3/5/10, Panda, Kinova, Talos...); an error naming
    ``key`` (and showing ``spec``) when the package is not installed."""
    from importlib.metadata import PackageNotFoundError, distribution
    try:
        return Path(str(distribution("example-robot-data").locate_file(
            "cmeel.prefix/share/example-robot-data/robots")))
    except PackageNotFoundError:
        raise ParameterError(key, "needs the example-robot-data package (pip install "
                             "example-robot-data; it is in ltsmc's test extra)", spec) from None


def urdf_path(spec: str | Path, base_dir: str | Path | None = None, key: str = "urdf"
              ) -> Path:
    """The file a URDF reference names: ``"example-robot-data:<path under its robots
    folder>"`` (the package's file; an error naming ``key`` when the package or the file is
    missing), else a path, taken from ``base_dir`` when relative."""
    if isinstance(spec, str) and spec.startswith(ROBOT_DATA):
        path = robot_data_dir(key, spec) / spec[len(ROBOT_DATA):]
        if not path.is_file():
            raise ParameterError(key, "no such file in example-robot-data's robots folder",
                                 spec)
        return path
    path = Path(spec)
    return path if path.is_absolute() or base_dir is None else Path(base_dir) / path


MOVING = ("revolute", "continuous", "prismatic")
LOCKABLE = ("revolute", "continuous", "prismatic", "fixed")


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


def _body(link, where: str):
    """``(mass, com, inertia about the com)`` in the link frame, validated; None for a
    frame (no ``<inertial>``, or zero mass and zero inertia)."""
    inert = link.inertial
    if inert is None or inert.mass is None:
        return None
    m = float(inert.mass)
    Ic = np.zeros((3, 3)) if inert.inertia is None else np.asarray(inert.inertia, dtype=float)
    Ic = 0.5 * (Ic + Ic.T)
    if m == 0.0 and not Ic.any():
        return None                                 # a frame: no body
    if not m > 0:
        raise ParameterError(where, f"link {link.name!r} has a non-positive mass", m)
    scale = max(1.0, float(np.abs(Ic).max()))
    if np.linalg.eigvalsh(Ic).min() < -1e-12 * scale:
        raise ParameterError(where, f"link {link.name!r} has an inertia tensor that is not "
                             "positive semi-definite", np.round(Ic, 6).tolist())
    T = np.eye(4) if inert.origin is None else np.asarray(inert.origin, dtype=float)
    return m, T[:3, 3].copy(), rotate_inertia(T[:3, :3], Ic)


def _origin(joint) -> np.ndarray:
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def _motion(joint, q: float) -> np.ndarray:
    """The joint's own motion at position ``q`` (after its origin)."""
    T = np.eye(4)
    if q == 0.0 or joint.type == "fixed":
        return T
    u = np.array([0.0, 0.0, 1.0] if joint.axis is None else joint.axis, dtype=float)
    u /= np.linalg.norm(u)
    if joint.type == "prismatic":
        T[:3, 3] = q * u
        return T
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    T[:3, :3] = np.eye(3) + np.sin(q) * K + (1.0 - np.cos(q)) * matmul(K, K)
    return T


def _leaves(children: dict, start: str) -> list[str]:
    out, todo = [], [start]
    while todo:
        link = todo.pop()
        kids = children.get(link, [])
        if not kids:
            out.append(link)
        todo.extend(j.child for j in kids)
    return sorted(out)


def _path(by_child: dict, base: str, link: str, where: str, key: str, value) -> list:
    """The joints from ``base`` down to ``link``."""
    path = []
    while link != base:
        if link not in by_child:
            raise ParameterError(f"{where}.{key}", f"is not below base_link {base!r}", value)
        path.append(by_child[link])
        link = by_child[link].parent
    return path[::-1]


def _moving_joints(robot, by_child, children, base, tip, joints, where) -> list:
    """The joints that move, in order from the base."""
    by_name = {j.name: j for j in robot.joints}
    if joints is not None:
        if not isinstance(joints, (list, tuple)) or not joints:
            raise ParameterError(f"{where}.joints", "must be a non-empty list of joint names",
                                 joints)
        for name in joints:
            if name not in by_name:
                raise ParameterError(f"{where}.joints", "is not a joint of the URDF", name)
        last = by_name[joints[-1]].child
        chain = _path(by_child, base, last, where, "joints", list(joints))
        names = [j.name for j in chain]
        if [n for n in names if n in joints] != list(joints):
            raise ParameterError(f"{where}.joints", "must lie on one path from the base, in "
                                 "order from the base: the list is not a chain", list(joints))
        return [by_name[n] for n in joints]
    if tip is None:
        link = base
        while link in children:
            kids = children[link]
            if len(kids) > 1:
                raise ParameterError(
                    f"{where}.tip_link", f"is needed: link {link!r} branches into "
                    + ", ".join(repr(j.child) for j in kids) + "; the chain could end at "
                    + ", ".join(repr(x) for x in _leaves(children, link)), show_value=False)
            link = kids[0].child
        tip = link
    return [j for j in _path(by_child, base, tip, where, "tip_link", tip) if j.type != "fixed"]


def _lock_positions(robot, lock: dict, moving: set, where: str) -> dict[str, float]:
    """Each locked joint's position: ``lock``'s, else its neutral (0, clipped into its
    limits); a mimic joint follows its leader."""
    by_name = {j.name: j for j in robot.joints}
    for name, value in lock.items():
        if name not in by_name:
            raise ParameterError(f"{where}.lock.{name}", "is not a joint of the URDF",
                                 show_value=False)
        if name in moving:
            raise ParameterError(f"{where}.lock.{name}", "is a joint that moves (leave it out "
                                 "of joints / the chain to lock it)", show_value=False)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not np.isfinite(value):
            raise ParameterError(f"{where}.lock.{name}", "must be a finite number", value)
    pos = {}
    for j in robot.joints:
        if j.name in moving or j.type == "fixed":
            continue
        if j.type not in LOCKABLE:
            raise ParameterError(where, f"joint {j.name!r} is {j.type!r}: it can be neither "
                                 "moved nor locked", show_value=False)
        q = float(lock.get(j.name, 0.0))
        if j.name not in lock and j.limit is not None and j.limit.lower is not None \
                and j.limit.upper is not None and j.type != "continuous":
            q = float(np.clip(q, j.limit.lower, j.limit.upper))
        pos[j.name] = q
    for j in robot.joints:                 # mimics follow their (locked) leaders
        if j.mimic is not None and j.name in pos and j.name not in lock:
            if j.mimic.joint in moving:
                raise ParameterError(where, f"joint {j.name!r} mimics {j.mimic.joint!r}, which "
                                     "moves (a coupled joint is not a serial chain): lock the "
                                     f"leader too, or give {j.name!r} a position in lock",
                                     show_value=False)
            lead = pos.get(j.mimic.joint, 0.0)
            pos[j.name] = (1.0 if j.mimic.multiplier is None else j.mimic.multiplier) * lead \
                + (0.0 if j.mimic.offset is None else j.mimic.offset)
    return pos


@lru_cache(maxsize=16)
def _parse(path: str, mtime_ns: int, size: int):
    """yourdfpy's parse of a URDF file, once per version of the file (a tuning validates
    its scenario, and so reads its arm, for every candidate); read only, never changed."""
    import yourdfpy
    return yourdfpy.URDF.load(path, build_scene_graph=False, load_meshes=False,
                              build_collision_scene_graph=False, load_collision_meshes=False)


def read_urdf(path: str | Path, base_link: str | None = None, tip_link: str | None = None,
              where: str = "robot", lock: dict | None = None,
              joints: list[str] | None = None) -> ArmDescription:
    """The moving chain of a URDF file as an :class:`ArmDescription` (``convention =
    "urdf"``), every other joint locked and its bodies attached (module docstring);
    errors are :class:`ParameterError` naming the key, link or joint.  The description's
    ``notes`` say what was locked or treated as a frame."""
    try:
        import yourdfpy
    except ImportError:
        raise ParameterError(f"{where}.urdf", "needs the optional dependency yourdfpy: "
                             "pip install 'ltsmc[urdf]'", show_value=False) from None
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{where}.urdf", "no such file", str(path))
    try:
        st = path.stat()
        urdf = _parse(str(path.resolve()), st.st_mtime_ns, st.st_size)
    except Exception as err:   # yourdfpy raises several types for malformed files
        raise ParameterError(f"{where}.urdf", f"cannot parse {path.name}: {err}",
                             show_value=False) from None
    robot = urdf.robot
    links = {ln.name: ln for ln in robot.links}
    by_child = {j.child: j for j in robot.joints}
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    roots = sorted(n for n in links if n not in by_child)
    for key, value in (("base_link", base_link), ("tip_link", tip_link)):
        if value is not None and value not in links:
            raise ParameterError(f"{where}.{key}", "is not a link of the URDF", value)
    base = base_link
    if base is None:
        if len(roots) != 1:
            raise ParameterError(f"{where}.base_link", "is needed: the URDF has several "
                                 "roots", roots)
        base = roots[0]
    chain = _moving_joints(robot, by_child, children, base, tip_link, joints, where)
    for j in chain:
        if j.type not in MOVING:
            raise ParameterError(where, f"joint {j.name!r} is {j.type!r}: only revolute, "
                                 "continuous and prismatic joints move (lock it: leave it out "
                                 "of the chain)", show_value=False)
    moving = {j.name for j in chain}
    pos = _lock_positions(robot, dict(lock or {}), moving, where)
    # every link below the base: its owner (the last moving joint above it) and its pose in
    # the owner's frame (or in the base's, before the first moving joint)
    owner = {base: None}
    pose = {base: np.eye(4)}
    joint_origin = {}           # a moving joint's frame in the previous moving link's frame
    order = [base]
    for link in order:
        for j in children.get(link, []):
            if j.name in moving:
                owner[j.child], pose[j.child] = j.name, np.eye(4)
                joint_origin[j.name] = matmul(pose[link], _origin(j))
            else:
                owner[j.child] = owner[link]
                pose[j.child] = matmul(pose[link], matmul(_origin(j),
                                                          _motion(j, pos.get(j.name, 0.0))))
            order.append(j.child)
    parts: dict[str, list] = {j.name: [] for j in chain}
    notes: list[str] = []
    for link in order[1:]:
        body = _body(links[link], where)
        if body is None:
            if owner[link] is not None:
                notes.append(f"frame {link!r} (no mass)")
            continue
        if owner[link] is None:
            continue                                  # carried by the fixed base
        m, c, ic = body
        T = pose[link]
        parts[owner[link]].append((m, matvec(T[:3, :3], c) + T[:3, 3],
                                   rotate_inertia(T[:3, :3], ic)))
    for name, q in pos.items():
        notes.append(f"locked {name!r} at {q:g}")
    built = []
    for j in chain:
        if not parts[j.name]:
            raise ParameterError(where, f"link {j.child!r} moves (joint {j.name!r}) but has "
                                 "no mass, nor has anything attached to it", show_value=False)
        m, com, ic = combine_inertia(parts[j.name])
        axis = (0.0, 0.0, 1.0) if j.axis is None else tuple(float(a) for a in j.axis)
        lo, hi = (-np.pi, np.pi)
        if j.type in ("revolute", "prismatic") and j.limit is not None \
                and j.limit.lower is not None:
            lo, hi = float(j.limit.lower), float(j.limit.upper)
        elif j.type == "prismatic":
            raise ParameterError(where, f"joint {j.name!r} is prismatic and has no <limit "
                                 "lower upper>: its range is needed", show_value=False)
        lim = j.limit
        effort = float(lim.effort) if lim is not None and lim.effort else float("inf")
        velocity = float(lim.velocity) if lim is not None and lim.velocity else float("inf")
        T = joint_origin[j.name]
        built.append(Link(name=j.name, mass=m, com=tuple(com),
                          inertia=(ic[0, 0], ic[1, 1], ic[2, 2], ic[0, 1], ic[1, 2], ic[0, 2]),
                          qlim=(lo, hi), effort=effort, velocity=velocity,
                          origin=(*T[:3, 3], *_rpy(T[:3, :3])), axis=axis,
                          prismatic=j.type == "prismatic"))
    return ArmDescription(name=robot.name or path.stem, links=tuple(built), convention="urdf",
                          source=f"URDF {path.name}", notes=tuple(notes))
