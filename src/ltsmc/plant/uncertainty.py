"""How the plant differs from the controller's nominal model, drawn per run (spec §6).

On the paper's PUMA each uncertainty changes the explicit model's constants (``apply``).
On a generic arm (``ltsmc.arms``) those that have a meaning there change its description
(``apply_arm``): :class:`Scale` the links' rotational inertias about their centres of mass
and the armatures (masses, centres of mass and so gravity unchanged; on the PUMA the scaled
constants also hold the links' parallel-axis terms, which an arm cannot scale without its
masses), :class:`WithPayload` a point mass at the last link's frame origin.
:class:`Tolerance` draws within AKB's published ± band of the PUMA's constants, and on
another arm each link's mass, inertia and centre of mass within given bounds."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from ..util.validation import ParameterError, positive
from ..models import Puma560Constants

if TYPE_CHECKING:
    from ..arms.description import ArmDescription

__all__ = ["Uncertainty", "NoUncertainty", "Tolerance", "Scale", "WithPayload"]


@runtime_checkable
class Uncertainty(Protocol):
    def apply(self, constants: Puma560Constants, rng: np.random.Generator) -> Puma560Constants:
        """The plant's constants for one run."""
        ...


@dataclass(frozen=True)
class NoUncertainty:
    """The plant is the given constants."""

    def apply(self, constants: Puma560Constants, rng: np.random.Generator) -> Puma560Constants:
        return constants

    def apply_arm(self, desc: "ArmDescription", rng: np.random.Generator) -> "ArmDescription":
        return desc


@dataclass(frozen=True)
class Tolerance:
    """On the PUMA, each constant drawn uniformly within ``factor`` times AKB's published ±
    band.  On a generic arm, each link's mass within ``factor × mass`` (relative), its
    inertia tensor about the centre of mass scaled within ``factor × inertia`` (relative,
    one factor per link, so it stays positive semi-definite) and each coordinate of its
    centre of mass within ``factor × com`` metres; drawn per run from the run's own
    uncertainty stream, link by link (mass, inertia, then com x y z)."""

    factor: float = 1.0
    mass: float = 0.2
    inertia: float = 0.2
    com: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", positive("factor", self.factor))
        for key, hi in (("mass", 1.0), ("inertia", 1.0), ("com", float("inf"))):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < hi:
                raise ParameterError(key, f"must be a number in [0, {hi:g})" if hi < 2 else
                                     "must be a number >= 0 (m)", v)
            object.__setattr__(self, key, float(v))

    def apply(self, constants: Puma560Constants, rng: np.random.Generator) -> Puma560Constants:
        return constants.draw_within_tolerance(rng, self.factor)

    def apply_arm(self, desc: "ArmDescription", rng: np.random.Generator) -> "ArmDescription":
        """The arm with every link's mass, inertia and centre of mass drawn (see above)."""
        f = self.factor
        if f * max(self.mass, self.inertia) >= 1.0:      # (the PUMA's band has no such bound)
            raise ParameterError("uncertainty.factor", "times uncertainty.mass / .inertia must "
                                 "stay below 1 on an arm (a mass or inertia drawn to zero or "
                                 "below)", f)
        links = []
        for ln in desc.links:
            u_m, u_i = rng.uniform(-1.0, 1.0, 2)
            u_c = rng.uniform(-1.0, 1.0, 3)
            s = 1.0 + f * self.inertia * u_i
            links.append(replace(ln, mass=ln.mass * (1.0 + f * self.mass * u_m),
                                 inertia=tuple(s * x for x in ln.inertia),
                                 com=tuple(c + f * self.com * u for c, u in zip(ln.com, u_c))))
        return replace(desc, links=tuple(links))


@dataclass(frozen=True)
class Scale:
    """All inertias (I*, Im*) multiplied by ``factor`` (gravity constants unchanged)."""

    factor: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", positive("factor", self.factor))

    def apply(self, constants: Puma560Constants, rng: np.random.Generator) -> Puma560Constants:
        return constants.scaled(self.factor)

    def apply_arm(self, desc: "ArmDescription", rng: np.random.Generator) -> "ArmDescription":
        """Each link's inertia tensor about its centre of mass and its armature times
        ``factor`` (masses and centres of mass, hence gravity, unchanged)."""
        f = self.factor
        return replace(desc, links=tuple(
            replace(ln, inertia=tuple(f * x for x in ln.inertia), armature=f * ln.armature)
            for ln in desc.links))


@dataclass(frozen=True)
class WithPayload:
    """Another uncertainty, then a point mass (kg) at the wrist centre of the plant only:
    the controller's nominal model does not know the payload."""

    inner: Uncertainty
    mass: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.mass, (int, float)) and 0 <= self.mass < float("inf")):
            raise ParameterError("payload", "must be >= 0 and finite (kg)", self.mass)

    def apply(self, constants: Puma560Constants, rng: np.random.Generator) -> Puma560Constants:
        return self.inner.apply(constants, rng).with_payload(self.mass)

    def apply_arm(self, desc: "ArmDescription", rng: np.random.Generator) -> "ArmDescription":
        """The inner uncertainty's arm, then the point mass at the last link's frame origin
        (the flange of the shipped arms) folded into that link."""
        from ..arms.description import combine_inertia
        inner = getattr(self.inner, "apply_arm", None)
        if inner is None:
            raise ParameterError("uncertainty", f"{type(self.inner).__name__} is for the "
                                 "PUMA model's constants; on a generic arm use scale or "
                                 "payload", show_value=False)
        desc = inner(desc, rng)
        if self.mass == 0:
            return desc
        last = desc.links[-1]
        m, c, ic = combine_inertia([(last.mass, np.array(last.com), last.inertia_matrix()),
                                    (float(self.mass), np.zeros(3), np.zeros((3, 3)))])
        merged = replace(last, mass=m, com=tuple(c), inertia=(
            ic[0, 0], ic[1, 1], ic[2, 2], ic[0, 1], ic[1, 2], ic[0, 2]))
        return replace(desc, links=desc.links[:-1] + (merged,))
