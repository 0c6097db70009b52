import os

import numpy as np
import pytest

# One block width for every batch of the suite (ltsmc.engine.blocks.block_width): results do
# not depend on it (tests/test_split_engine.py runs a batch at 64 against the default), and
# one set of compiled units then serves every test instead of one per width (an empty
# cache compiled each arm's core, plant, model and laws twice).  Set before any worker or
# child process starts, so that they inherit it.
os.environ.setdefault("LTSMC_LANES", "16")

from ltsmc.models import Puma560, Puma560Constants


@pytest.fixture(scope="session")
def model() -> Puma560:
    return Puma560()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


ONE_LINK = """name = "one-link"
source = "a test arm: one link turning about a vertical axis (no gravity torque)"
convention = "standard"
gravity = [0.0, 0.0, -9.81]

[[link]]
name = "turn"
a = 0.5
mass = 2.0
com = [-0.25, 0.0, 0.0]
inertia = [0.01, 0.05, 0.05, 0.0, 0.0, 0.0]
"""


@pytest.fixture(scope="session")
def one_link(tmp_path_factory):
    """One joint of constant inertia M = 0.175 kg m^2 about a vertical axis (no gravity
    torque): TDE's Mbar / M is its m_scale, a motor's closed forms hold on it."""
    from ltsmc import arms
    path = tmp_path_factory.mktemp("arm") / "one-link.toml"
    path.write_text(ONE_LINK)
    arm = arms.load(str(path))
    assert arm.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.175)
    return arm


def random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, size=(n, 3))


def tolerance_draws(rng: np.random.Generator, n: int) -> Puma560:
    base = Puma560Constants.published()
    return Puma560.stack([base.draw_within_tolerance(rng) for _ in range(n)])


# ---------------------------------------------------------------- what the session compiled
# Each process records the engine units and kernels it really compiled (not loaded from the
# disk cache) in ltsmc.engine.kernels.COMPILED; the xdist workers hand theirs to the controller,
# which prints them all at the end, so that a test that starts compiling shows at once.
def _compiled() -> list:
    import sys
    k = sys.modules.get("ltsmc.engine.kernels")
    return [list(x) for x in getattr(k, "COMPILED", [])]


_FROM_WORKERS: list = []


def pytest_sessionfinish(session, exitstatus):
    out = getattr(session.config, "workeroutput", None)
    if out is not None:                       # an xdist worker: hand the list over
        import json
        out["ltsmc_compiled"] = json.dumps(_compiled())


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    import json
    _FROM_WORKERS.extend(json.loads(getattr(node, "workeroutput", {}).get("ltsmc_compiled",
                                                                           "[]")))


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    rows = _FROM_WORKERS + _compiled()
    total = sum(r[2] for r in rows)
    terminalreporter.section("ltsmc: engine units compiled in this session")
    terminalreporter.write_line(f"{len(rows)} compiled (not loaded from the disk cache), "
                                f"{total:.0f} s in all")
    for what, folder, sec in sorted(rows, key=lambda r: -r[2]):
        terminalreporter.write_line(f"  {sec:7.1f} s  {what}  [{folder}]")
