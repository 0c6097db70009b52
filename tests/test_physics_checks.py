"""The closed-form predictions the report prints, checked against simulations."""

import math

import numpy as np
import pytest

from ltsmc.plant.actuators import PUMA560_PEAK_TORQUE
from ltsmc.paper.physics import (JOINT_RANGE_DEG, bang_bang, constant_acceleration_rise,
                                       coupled_layer_offsets,
                                       fastest_constant_acceleration_rise, k_limited_rise,
                                       sign_offset_bound, switching_acceleration_bound,
                                       time_optimal_rise)
from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
from ltsmc.records.metrics import rise_time
from ltsmc.models import Puma560, Puma560Constants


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


def _joint_alone_move(model, joint, limit, switch, t_end=5.0):
    """An independent integration of joint ``joint`` alone (others held at 0): +limit up to
    ``switch`` rad, then -limit until it stops.  Returns (t, q) densely sampled and the
    stop position.  From the full model: q''_j = (tau - G_j) / M_jj with q'_k = q''_k = 0."""
    from scipy.integrate import solve_ivp

    def f(u):
        def rhs(t, y):
            q = np.array([0.0, 0.0, 0.0])
            q[joint] = y[0]
            return [y[1], (u - model.gravity(q)[joint]) / model.mass_matrix(q)[joint, joint]]
        return rhs
    ev_s = lambda t, y: y[0] - switch                                  # noqa: E731
    ev_s.terminal, ev_s.direction = True, 1
    ev_0 = lambda t, y: y[1]                                           # noqa: E731
    ev_0.terminal, ev_0.direction = True, -1
    kw = dict(method="LSODA", rtol=1e-11, atol=1e-12, dense_output=True)
    a = solve_ivp(f(limit), (0, t_end), [0.0, 0.0], events=ev_s, **kw)
    b = solve_ivp(f(-limit), (a.t[-1], a.t[-1] + t_end), a.y[:, -1], events=ev_0, **kw)
    t = np.arange(0.0, b.t[-1], 1e-5)
    q = np.where(t <= a.t[-1], a.sol(np.minimum(t, a.t[-1]))[0],
                 b.sol(np.maximum(t, a.t[-1]))[0])
    return t, q, float(b.y[0, -1])


def test_time_optimal_rise_without_gravity_is_the_constant_acceleration_closed_form():
    """Gravity removed (g1..g5 = 0), the phase-plane bound is the constant-acceleration
    move at a = L / M_jj, switched at the midpoint: rise T (1 - 2 sqrt(0.05)) with
    T = 2 sqrt(X / a) for a stop at X = 5 rad, and the closed form's value at X = 5.25."""
    model = Puma560(Puma560Constants().with_overrides(g1=0.0, g2=0.0, g3=0.0, g4=0.0, g5=0.0))
    M = model.mass_matrix(np.zeros(3))
    for j in range(3):
        a = PUMA560_PEAK_TORQUE[j] / M[j, j]
        r = time_optimal_rise(model, 5.0, PUMA560_PEAK_TORQUE, j)
        assert r["switch"] == pytest.approx(2.5, abs=1e-12)
        assert r["rise"] == pytest.approx(2 * math.sqrt(5.0 / a) * (1 - 2 * math.sqrt(0.05)),
                                          rel=1e-9)
        r5 = time_optimal_rise(model, 5.0, PUMA560_PEAK_TORQUE, j, overshoot=0.05)
        # stop at 5.25: t(x) = sqrt(2x/a) before 2.625, T - sqrt(2(5.25 - x)/a) after
        t10, t90 = math.sqrt(1.0 / a), 2 * math.sqrt(5.25 / a) - math.sqrt(1.5 / a)
        assert r5["rise"] == pytest.approx(t90 - t10, rel=1e-9)
        assert r5["rise"] == pytest.approx(constant_acceleration_rise(5.0, a, 0.05), rel=1e-9)


def test_time_optimal_switch_stops_the_joint_exactly_at_the_target():
    """With gravity: the switch (from the work-energy balance) is the root of 'where the
    joint stops' found by bisection on an independent integration, the joint stops at the
    target (or at +5 %), and the 10-90 % rise measured on that sampled trajectory with
    ltsmc.records.metrics.rise_time is the bound's."""
    from scipy.optimize import brentq
    model = Puma560()
    for j in (1, 2):                                      # the joints with gravity
        L = PUMA560_PEAK_TORQUE[j]
        for over in (0.0, 0.05):
            X = 5.0 * (1 + over)
            r = time_optimal_rise(model, 5.0, PUMA560_PEAK_TORQUE, j, overshoot=over)
            assert r["stop"] == pytest.approx(X, abs=1e-8)
            assert abs(r["switch"] - X / 2) > 1e-3          # gravity moves the switch
            if over:
                continue
            x_s = brentq(lambda x: _joint_alone_move(model, j, L, x)[2] - X, 2.0, 3.0,
                         xtol=1e-9)
            assert r["switch"] == pytest.approx(x_s, abs=1e-6)
            t, q, _ = _joint_alone_move(model, j, L, r["switch"])
            assert rise_time(t, q, 0.0, 5.0) == pytest.approx(r["rise"], abs=2e-5)


def test_time_optimal_bound_is_below_the_constant_acceleration_figure():
    """At the PUMA's limits: the review's figures (0.496 / 0.444 / 0.274 s, and 0.473 /
    0.426 / 0.261 s with the 5 % overshoot), the 5 % bound below the exact-stop bound, and
    both no slower than the fastest constant-acceleration move within the same limit
    (equal on joint 1, which has no gravity)."""
    model = Puma560()
    exact = [time_optimal_rise(model, 5.0, PUMA560_PEAK_TORQUE, j)["rise"] for j in range(3)]
    over = [time_optimal_rise(model, 5.0, PUMA560_PEAK_TORQUE, j, overshoot=0.05)["rise"]
            for j in range(3)]
    const = [fastest_constant_acceleration_rise(model, 5.0, PUMA560_PEAK_TORQUE, j)
             for j in range(3)]
    np.testing.assert_allclose(exact, [0.496, 0.444, 0.274], atol=6e-4)
    np.testing.assert_allclose(over, [0.473, 0.426, 0.261], atol=6e-4)
    assert all(o < e <= c + 1e-9 for o, e, c in zip(over, exact, const))
    assert exact[0] == pytest.approx(const[0], abs=1e-6)
    assert const[1] - exact[1] > 0.05 and const[2] - exact[2] > 0.01


def test_switching_acceleration_bound_holds_at_every_pose_and_is_attained():
    """a_j = max_q sum_k |M^-1_jk| K_k bounds (M^-1 K psi)_j for any |psi| <= 1 at random
    poses, is attained at the pose it reports, and exceeds the joint-alone K / M_jj(0)
    (the coupling through M^-1 matters)."""
    model = Puma560()
    K = np.array([10.0, 10.0, 10.0])
    a, pose = switching_acceleration_bound(model, K)
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (20000, 3))
    psi = rng.uniform(-1, 1, (20000, 3))
    Minv = np.linalg.inv(model.mass_matrix(q))
    acc = np.einsum("bij,bj->bi", Minv, K * psi)
    assert np.all(np.abs(acc) <= a + 1e-12)
    best = (np.abs(Minv) * K).sum(axis=-1).max(axis=0)
    assert np.all(best <= a + 1e-12) and np.all(best > 0.995 * a)
    at = np.abs(np.linalg.inv(model.mass_matrix(pose))) * K
    np.testing.assert_allclose([at[j, j].sum() for j in range(3)], a, rtol=1e-12)
    assert np.all(a > K / np.diag(model.mass_matrix(np.zeros(3))) * 1.15)


def test_k_limited_bound_holds_on_the_sliding_runs_and_not_where_it_says_it_does_not():
    """The derivation's closed loop, measured: on the PD-surface runs with K = 10 N m the
    joints moving forward never accelerate faster than a_j (though faster than the
    joint-alone K / M_jj(0) on joints 1 and 3), while the PID surface (an accelerating
    (lam/2)^2 e term) and the literal K_alpha = 10 law (lam_t dt > 2) do; the K-limited
    rise bound is slower than the torque-limit one, and the rest-to-rest figure is the
    review's 1.13 / 1.50 / 0.78 s."""
    model = Puma560()
    b = k_limited_rise(model, 10.0, 5.0)
    np.testing.assert_allclose(b["rise_rest_to_rest"], [1.13, 1.50, 0.78], atol=6e-3)
    assert np.all(b["rise"] < b["rise_rest_to_rest"])
    limit = [time_optimal_rise(model, 5.0, PUMA560_PEAK_TORQUE, j)["rise"] for j in range(3)]
    assert np.all(b["rise"] > np.array(limit))
    alone = 10.0 / np.diag(model.mass_matrix(np.zeros(3)))

    def peak_forward_accel(name):
        sc, tr = _run(name)
        qdd = np.diff(tr.qd[0], axis=0) / sc.simulation.control_dt
        k = (tr.t[:-1] >= 1.0)[:, None] & (tr.qd[0, :-1] > 0)
        return np.where(k, qdd, -np.inf).max(axis=0), tr.metrics.rise_time[0]
    for name in ("paper-smc", "paper-ltsmc", "smc-sign"):
        peak, rise = peak_forward_accel(name)
        assert np.all(peak <= b["accel"]), name
        assert np.all(np.nan_to_num(rise, nan=np.inf) >= b["rise"]), name
    assert peak[0] > alone[0] and peak[2] > alone[2]        # smc-sign: coupling shows
    for name in ("smc-pid-surface", "ltsmc-alpha-unbounded-k10"):
        peak, _ = peak_forward_accel(name)
        assert peak[1] > 5 * b["accel"][1], name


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
    from ltsmc.paper.continuous import continuous_run
    sc = load_scenario(shipped_scenario_path("paper-smc-noise")).replace(
        {"simulation.duration": 2.0})
    r = continuous_run(sc)
    tr = sc.run()
    assert r["stalled_at"] is None and r["reached"] == pytest.approx(2.0)
    np.testing.assert_allclose(r["q"][-1], tr.q[0, -1], atol=1e-3)
    assert r["t"].size == tr.t.size


def test_continuous_time_sign_law_stalls_and_says_where():
    from ltsmc.paper.continuous import continuous_run
    sc = load_scenario(shipped_scenario_path("paper-ltsmc-noise"))
    r = continuous_run(sc, max_evals=300)
    assert r["stalled_at"] is not None and 0 <= r["stalled_at"] < 1.0 and r["evals"] == 301
