"""Serial arms: descriptions, shipped arms and their dynamics.

>>> from ltsmc import arms
>>> sorted(arms.shipped_arms())
['panda', 'planar-2', 'puma560-6', 'puma560-akb']
>>> arms.load("puma560-6").n
6

``"puma560-akb"`` is the paper's explicit 3-joint model (:class:`ExplicitArm`); its alias
``"puma560"`` is what existing scenario files mean.  The other shipped arms are arm files
in ``arms/shipped/`` (format in :mod:`ltsmc.arms.description`), evaluated by the generic
rigid-body algorithms of :mod:`ltsmc.arms._rbd`; ``load`` also takes the path of an arm
file of your own.
"""

from __future__ import annotations

from pathlib import Path

from ..util.validation import ParameterError
from .arm import Arm, ExplicitArm
from .description import ArmDescription, Link, read_arm_file

__all__ = ["Arm", "ExplicitArm", "ArmDescription", "Link", "load", "read_arm_file",
           "shipped_arms", "ALIASES"]

_SHIPPED = Path(__file__).resolve().parent / "shipped"
EXPLICIT = "puma560-akb"
ALIASES = {"puma560": EXPLICIT}


def shipped_arms() -> list[str]:
    """Names of the shipped arms (aliases excluded)."""
    return sorted([EXPLICIT] + [p.stem for p in _SHIPPED.glob("*.toml")])


def load(name_or_path: str | Path, base_link: str | None = None,
         tip_link: str | None = None, lock: dict | None = None,
         joints: list[str] | None = None) -> Arm | ExplicitArm:
    """A shipped arm by name (``"planar-2"``, ``"puma560-6"``, ``"panda"``,
    ``"puma560-akb"`` alias ``"puma560"``), an arm TOML file, or a URDF file (``.urdf``, or
    ``"example-robot-data:<path>"`` for one of that package's;
    the chain from ``base_link`` to ``tip_link``, or the ``joints`` named, every other
    joint locked at its neutral or ``lock`` position: :func:`ltsmc.arms.urdf.read_urdf`;
    needs ``ltsmc[urdf]``)."""
    name = str(name_or_path)
    if name.endswith(".urdf"):
        from .urdf import read_urdf, urdf_path
        return Arm(read_urdf(urdf_path(name), base_link, tip_link, lock=lock, joints=joints))
    name = ALIASES.get(name, name)
    if name == EXPLICIT:
        return ExplicitArm()
    shipped = _SHIPPED / f"{name}.toml"
    if shipped.is_file():
        return Arm(read_arm_file(shipped))
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.is_file():
        return Arm(read_arm_file(path))
    raise ParameterError("arm", "unknown arm; shipped: " + ", ".join(shipped_arms())
                         + " (or the path of an arm .toml file)", name)
