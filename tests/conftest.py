import numpy as np
import pytest

from ltsmc.models import Puma560, Puma560Constants


@pytest.fixture(scope="session")
def model() -> Puma560:
    return Puma560()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, size=(n, 3))


def tolerance_draws(rng: np.random.Generator, n: int) -> Puma560:
    base = Puma560Constants.published()
    return Puma560.stack([base.draw_within_tolerance(rng) for _ in range(n)])
