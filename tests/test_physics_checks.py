"""The closed-form predictions the report prints, checked against simulations."""

import math

import numpy as np
import pytest

from ltsmc.experiments.physics import (JOINT_RANGE_DEG, bang_bang, coupled_layer_offsets,
                                       sign_offset_bound)
from ltsmc.experiments.scenario import load_scenario, shipped_scenario_path
from ltsmc.metrics import rise_time
from ltsmc.models import Puma560


def _run(name):
    sc = load_scenario(shipped_scenario_path(name))
    return sc, sc.run()


def test_saturated_joint_holds_the_others_inside_their_layers_as_predicted():
    sc, tr = _run("paper-smc")
    last = tr.t >= tr.t[-1] - 1.0
    S = tr.diagnostics["S"][0, last].mean(axis=0)
    c = sc.controller
    pred = coupled_layer_offsets(Puma560(sc.plant), tr.q[0, -1], c.K, c.phi, 1, np.sign(S[1]))
    assert abs(S[1]) > 10 * c.phi[1]                      # joint 2 is saturated
    np.testing.assert_allclose(S[[0, 2]], pred[[0, 2]], rtol=0.05)
    np.testing.assert_allclose(tr.e[0, last, 2].mean(), pred[2] / c.lam[2], rtol=0.05)


def test_sampled_sign_offset_stays_below_its_bound_and_shrinks_with_dt():
    errs = []
    for name in ("paper-ltsmc", "ltsmc-dt-0.1ms"):
        sc, tr = _run(name)
        m33 = Puma560(sc.plant).mass_matrix(tr.q[0, -1])[2, 2]
        bound = sign_offset_bound(sc.controller.K[2], sc.simulation.control_dt, m33,
                                  sc.controller.lam[2])
        e = tr.metrics.steady_state_error[0, 2]
        assert 0 < e < bound
        errs.append(e)
    assert 1.3 < math.log10(errs[0] / errs[1]) < 2.0      # about dt^1.7 over a decade


def test_bang_bang_profile_has_the_requested_rise_and_distance():
    model = Puma560()
    r = bang_bang(model, 5.0, 0.4, joints=(2,), n=200001)
    t = np.linspace(0, r["T"], 200001)
    first = t <= r["T"] / 2
    x = np.where(first, 0.5 * r["a"] * t ** 2, 5.0 - 0.5 * r["a"] * (r["T"] - t) ** 2)
    assert x[-1] == pytest.approx(5.0)
    assert rise_time(t, x, 0.0, 5.0) == pytest.approx(0.4, abs=1e-5)
    assert r["a"] == pytest.approx(38.2, abs=0.05)
    # joint 3 alone from rest at q = 0: at t = 0 the torque is M33 a + G3
    tau0 = model.inverse_dynamics([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, r["a"]])[2]
    assert r["peak_tau"][2] >= abs(tau0) - 1e-9


def test_the_papers_step_leaves_every_joints_range():
    """In the explicit model's (AKB) convention: the 5 rad step leaves every joint's range,
    and the shipped in-range scenarios stay inside it over the whole simulated run."""
    for lo, hi in JOINT_RANGE_DEG:
        assert not (lo <= math.degrees(5.0) <= hi)
        assert lo <= math.degrees(0.5) <= hi                 # the in-range variant fits
    lim = np.deg2rad(np.array(JOINT_RANGE_DEG))
    for name in ("smc-step-in-range", "ltsmc-step-in-range"):
        _, tr = _run(name)
        q = tr.q[0]
        assert np.all((q >= lim[:, 0]) & (q <= lim[:, 1])), name
        assert np.all(np.abs(q[-1] - 0.5) < 0.01)           # and the joints got there


def test_continuous_time_boundary_layer_run_matches_the_sampled_data_run():
    from ltsmc.experiments.continuous import continuous_run
    sc = load_scenario(shipped_scenario_path("paper-smc-noise")).replace(
        {"simulation.duration": 2.0})
    r = continuous_run(sc)
    tr = sc.run()
    assert r["stalled_at"] is None and r["reached"] == pytest.approx(2.0)
    np.testing.assert_allclose(r["q"][-1], tr.q[0, -1], atol=1e-3)
    assert r["t"].size == tr.t.size


def test_continuous_time_sign_law_stalls_and_says_where():
    from ltsmc.experiments.continuous import continuous_run
    sc = load_scenario(shipped_scenario_path("paper-ltsmc-noise"))
    r = continuous_run(sc, max_evals=300)
    assert r["stalled_at"] is not None and 0 <= r["stalled_at"] < 1.0 and r["evals"] == 301
