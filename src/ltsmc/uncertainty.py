"""How the plant differs from the controller's nominal model, drawn per run (spec §6)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ._validation import ParameterError, positive
from .models import Puma560Constants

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


@dataclass(frozen=True)
class Tolerance:
    """Each constant drawn uniformly within ``factor`` times AKB's published ± band."""

    factor: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", positive("factor", self.factor))

    def apply(self, constants: Puma560Constants, rng: np.random.Generator) -> Puma560Constants:
        return constants.draw_within_tolerance(rng, self.factor)


@dataclass(frozen=True)
class Scale:
    """All inertias (I*, Im*) multiplied by ``factor`` (gravity constants unchanged)."""

    factor: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", positive("factor", self.factor))

    def apply(self, constants: Puma560Constants, rng: np.random.Generator) -> Puma560Constants:
        return constants.scaled(self.factor)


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
