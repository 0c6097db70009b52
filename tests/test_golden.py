"""Golden trajectories: today's shipped results, pinned before the engine was redesigned.

``tests/golden/trajectories.json`` was written by ``tests/golden/make_golden.py`` with the
numpy reference engine of the commit it names.  Every case (each shipped scenario, plus
every law, uncertainty, measurement noise, substeps and reference kind) must still give
the same q to 1e-12 rad and qd to 1e-10 rad/s at the pinned times, whatever engine runs it.
A formula change that both engines share fails here.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path

GOLDEN = json.loads((Path(__file__).parent / "golden" / "trajectories.json").read_text())
CASES = GOLDEN["cases"]


def _scenario(case):
    sc = load_scenario(shipped_scenario_path(case["base"]))
    return sc.replace(case["changes"]) if case["changes"] else sc


def _check(case, traj, dt):
    idx = [int(round(t / dt)) for t in case.get("times", GOLDEN["times"])]
    np.testing.assert_allclose(traj.q[:, idx], np.array(case["q"]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.qd[:, idx], np.array(case["qd"]), rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", sorted(CASES))
def test_fast_engine_matches_pinned_trajectory_and_its_in_loop_metrics(name, monkeypatch):
    """The fast engine gives the pinned trajectory; the same run's metrics, accumulated in
    its loop, equal the sample-based definitions (``metrics_from_samples``, disabled while
    the run is made, so the two sides cannot be the same computation).  One run serves
    both checks: every shipped scenario is a case (test below)."""
    import ltsmc.records.metrics as M
    from test_inloop_metrics import assert_metrics_equal

    def forbidden(*args, **kwargs):
        raise AssertionError("the fast engine computed its metrics from samples")
    case = CASES[name]
    sc = _scenario(case)
    monkeypatch.setattr(M, "metrics_from_samples", forbidden)
    traj = sc.run(runs=case["runs"], engine_name="fast", record_every=1)
    monkeypatch.undo()
    _check(case, traj, sc.simulation.control_dt)
    assert traj.info["engine"] == "fast"
    assert_metrics_equal(traj.metrics, M.metrics_from_samples(traj))


def test_golden_file_covers_every_shipped_scenario_and_law():
    from ltsmc.scenarios.scenario import CONTROLLERS, shipped_scenarios
    assert set(shipped_scenarios()) <= set(CASES)
    laws = {_scenario(c).resolved["controller"]["type"] for c in CASES.values()}
    assert laws == set(CONTROLLERS)


@pytest.mark.parametrize("name", ["paper-ltsmc-noise", "ltsmc-scale-measurement"])
def test_reference_engine_matches_pinned_trajectory(name):
    """The numpy oracle too (two cases, shortened: the pinned times up to 1.5 s)."""
    case = CASES[name]
    sc = _scenario(case).replace({"simulation.duration": 1.5})
    traj = sc.run(runs=case["runs"], engine_name="reference", record_every=1)
    keep = [i for i, t in enumerate(GOLDEN["times"]) if t <= 1.5]
    idx = [int(round(GOLDEN["times"][i] / sc.simulation.control_dt)) for i in keep]
    np.testing.assert_allclose(traj.q[:, idx], np.array(case["q"])[:, keep], rtol=0, atol=1e-12)
