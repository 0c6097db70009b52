"""The plant's drives: torque limit, rate limit, lag; the applied torque and the command;
and the metrics that read them (iae, itae, peak_torque, saturation_fraction)."""

import math

import numpy as np
import pytest

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.plant.actuators import PUMA560_PEAK_TORQUE, Actuator
from ltsmc.controllers import SMC
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.plant.references import Step
from ltsmc.records.metrics import metrics_from_samples
from ltsmc.records.trajectory import Trajectory

NOISE = BandLimitedWhiteNoise(rms=2.0)
STRONG = SMC(K=(300.0, 300.0, 300.0))          # asks for more than the drives give
# the paper's step, at 0.2 s instead of 1 s: the drives bind from the step on (the
# fast = reference comparison runs the numpy loop, 10 ms a sample)
KW = dict(duration=0.8, batch=2, disturbance=NOISE, seed=4, reference=Step(time=0.2))

CASES = {
    "limit": Actuator(torque_limit="puma560"),
    "rate": Actuator(rate_limit=3000.0),
    "lag": Actuator(lag=0.01),
    "all": Actuator(torque_limit=80.0, rate_limit=4000.0, lag=0.005),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_fast_equals_reference_and_the_bounds_hold(name):
    act = CASES[name]
    a = simulate(STRONG, actuator=act, **KW)
    b = simulate(STRONG, actuator=act, engine_name="reference", **KW)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.diagnostics["tau_cmd"], b.diagnostics["tau_cmd"])
    lim = np.array(act.torque_limit)
    assert np.all(np.abs(a.tau) <= lim)
    if math.isfinite(act.rate_limit[0]):
        step = np.abs(np.diff(a.tau, axis=1))
        assert step.max() <= act.rate_limit[0] * 1e-3 * (1 + 1e-12)
    # the actuator matters here: the command and the applied torque differ
    assert np.abs(a.diagnostics["tau_cmd"] - a.tau).max() > 1.0
    for f in ("iae", "itae", "peak_torque", "saturation_fraction"):
        np.testing.assert_allclose(getattr(a.metrics, f), getattr(b.metrics, f), rtol=1e-9)


def test_saturation_fraction_and_peak_against_the_record():
    a = simulate(STRONG, actuator=CASES["limit"], **KW)
    k0 = int(np.flatnonzero(a.q_ref[0, :, 0] != a.q_ref[0, 0, 0])[0])
    cmd = a.diagnostics["tau_cmd"][:, k0:]
    expected = np.mean(np.abs(cmd) >= np.array(PUMA560_PEAK_TORQUE), axis=1)
    np.testing.assert_allclose(a.metrics.saturation_fraction, expected, rtol=0, atol=1e-15)
    assert np.all(a.metrics.saturation_fraction > 0.05)
    np.testing.assert_allclose(a.metrics.peak_torque, np.abs(a.tau[:, k0:]).max(axis=1))
    # the ideal drive saturates nothing and records no separate command
    ideal = simulate(STRONG, **KW)
    assert np.all(ideal.metrics.saturation_fraction == 0.0)
    assert "tau_cmd" not in ideal.diagnostics


def test_an_ideal_actuator_changes_nothing():
    a = simulate(SMC(), actuator=Actuator(), **KW)
    b = simulate(SMC(), **KW)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_the_lag_is_the_exact_first_order_discretisation():
    """With a held command c the applied torque follows a_k - c = (1 - alpha)^k (a_0 - c),
    alpha = 1 - exp(-dt / T): the sampled step response of T a' = c - a."""
    from ltsmc.engine.stages import actuate
    T, dt = 0.02, 1e-3
    mode, lim, step, alpha, vmax = Actuator(lag=T).arrays(dt)
    C = np.array([[0.0], [0.0], [0.0]])
    A = np.empty((3, 1))
    W = np.zeros((3, 1))
    actuate(mode, C, A, lim, step, alpha, vmax, W, True, slice(None), np.zeros_like(C))
    C[:] = 10.0
    out = []
    for _ in range(50):
        actuate(mode, C, A, lim, step, alpha, vmax, W, False, slice(None), np.zeros_like(C))
        out.append(A[0, 0])
    k = np.arange(1, 51)
    np.testing.assert_allclose(out, 10.0 * (1 - np.exp(-k * dt / T)), rtol=1e-12)


def test_iae_and_itae_of_an_exponential_error():
    """e = e0 exp(-t / tau) after the step: IAE -> e0 tau, ITAE -> e0 tau^2 (left Riemann
    sums, O(dt) from the integrals)."""
    dt, tau, e0 = 1e-4, 0.2, 0.5
    t = np.arange(0, 3.0 + dt / 2, dt)
    ref = np.where(t >= 0.5, 1.0, 0.0)
    e = np.where(t >= 0.5, e0 * np.exp(-(t - 0.5) / tau), 0.0)
    q = (ref - e)[None, :, None].repeat(3, axis=2)
    r = ref[None, :, None].repeat(3, axis=2)
    z = np.zeros_like(q)
    tr = Trajectory(t=t, q=q, qd=z, tau=z, d=z, q_ref=r, qd_ref=z, control_dt=dt)
    m = metrics_from_samples(tr)
    tail = math.exp(-2.5 / tau)
    np.testing.assert_allclose(m.iae[0], e0 * tau * (1 - tail), rtol=2e-3)
    np.testing.assert_allclose(m.itae[0], e0 * tau**2, rtol=2e-3)


@pytest.mark.parametrize("kw, msg", [
    ({"torque_limit": 0.0}, "actuator.torque_limit: must be > 0"),
    ({"torque_limit": "kuka"}, "actuator.torque_limit: must be a number > 0"),
    ({"rate_limit": -5.0}, "actuator.rate_limit: must be > 0"),
    ({"lag": -0.1}, "actuator.lag: must be a finite number >= 0"),
])
def test_bad_actuator_values_name_the_key(kw, msg):
    with pytest.raises(ParameterError, match=msg):
        Actuator(**kw)


def test_actuator_section_in_a_scenario(tmp_path):
    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    sc = load_scenario(shipped_scenario_path("paper-smc")).replace(
        {"actuator.torque_limit": "puma560", "simulation.duration": 1.5})
    assert sc.resolved["actuator"] == {"torque_limit": "puma560"}
    assert sc.actuator.torque_limit == PUMA560_PEAK_TORQUE
    assert "actuator" not in load_scenario(shipped_scenario_path("paper-smc")).resolved
    planar = load_scenario(shipped_scenario_path("planar-2-smc")).replace(
        {"actuator.torque_limit": 5.0})
    assert planar.actuator.torque_limit == (5.0, 5.0) and planar.actuator.joints == 2


# ------------------------------------------------------------ drives on any arm, any law
def test_drives_on_a_generic_arm_fast_equals_reference_and_the_bounds_hold():
    """planar-2 under SMC with a torque limit, a rate limit and a lag: the compiled n-joint
    kernel equals the numpy engine bit for bit, the applied torque stays within the limit
    (from the first sample on: the drive starts at the first command, saturated) and
    within the rate bound, and the command is recorded as tau_cmd."""
    from ltsmc import arms
    from ltsmc.plant.references import Step
    arm = arms.load("planar-2")
    act = Actuator(torque_limit=(5.0, 3.0), rate_limit=2000.0, lag=0.005, joints=2)
    kw = dict(reference=Step(final=(1.0, 0.5), time=0.2, joints=2), duration=1.0,
              batch=2, seed=3, actuator=act)
    a = simulate(SMC(model=arm, switching="sat"), **kw)
    b = simulate(SMC(model=arm, switching="sat"), engine_name="reference", **kw)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.diagnostics["tau_cmd"], b.diagnostics["tau_cmd"])
    assert np.all(np.abs(a.tau) <= np.array([5.0, 3.0]))
    assert np.abs(np.diff(a.tau, axis=1)).max() <= 2000.0 * 1e-3 * (1 + 1e-12)
    assert np.abs(a.diagnostics["tau_cmd"]).max() > 10.0          # the limit was needed
    assert a.info["actuator"]["torque_limit"] == [5.0, 3.0]
    assert np.all(a.metrics.saturation_fraction[:, 0] > 0.0)
    # an ideal n-joint actuator changes nothing
    ideal = simulate(SMC(model=arm, switching="sat"),
                     **{**kw, "actuator": Actuator(joints=2)})
    plain = simulate(SMC(model=arm, switching="sat"), **{**kw, "actuator": None})
    np.testing.assert_array_equal(ideal.q, plain.q)


def test_a_user_law_on_the_puma_with_drives_and_friction_matches_the_shipped_kernel():
    """The example integral SMC with ki = 0 is SMC-sat; run through the n-joint loop on the
    explicit PUMA with the quoted torque limits and Corke's friction it matches the shipped
    PUMA kernel with the same drives and friction (two different loops, one plant)."""
    import sys
    from pathlib import Path
    from ltsmc.plant.friction import JointFriction
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples" / "own_law"))
    from integral_smc import IntegralSMC
    kw = dict(duration=2.0, disturbance=NOISE, seed=2, actuator=CASES["limit"],
              friction=JointFriction.preset("corke"))
    own = simulate(IntegralSMC(ki=0.0, K=(300.0, 300.0, 300.0)), **kw)
    shipped = simulate(SMC(switching="sat", K=(300.0, 300.0, 300.0)), **kw)
    np.testing.assert_allclose(own.q, shipped.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(own.tau, shipped.tau, rtol=0, atol=1e-9)
    assert np.all(np.abs(own.tau) <= np.array(PUMA560_PEAK_TORQUE))
    assert own.metrics.saturation_fraction.max() > 0.0


def test_arm_effort_is_the_torque_limit_arm():
    """``torque_limit = "arm"`` takes the plant's own peak torques: the arm file's effort
    per link (the Panda's published 87/12 N m), the PUMA's for the explicit model, and a
    clear error for an arm file without effort."""
    from ltsmc.scenarios.scenario import load_scenario, resolve_scenario_arg
    panda = load_scenario(resolve_scenario_arg("panda-smc"))
    sc = panda.replace({"actuator.torque_limit": "arm"})
    assert sc.actuator.torque_limit == (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
    puma = load_scenario(resolve_scenario_arg("paper-smc-noise"))
    assert puma.replace({"actuator.torque_limit": "arm"}).actuator.torque_limit == \
        PUMA560_PEAK_TORQUE
    planar = load_scenario(resolve_scenario_arg("planar-2-smc"))
    with pytest.raises(ParameterError, match='actuator.torque_limit: "arm": the arm file of '
                       "'planar-2' gives no effort for joint 'shoulder'"):
        planar.replace({"actuator.torque_limit": "arm"})
    with pytest.raises(ParameterError,
                       match="actuator.torque_limit: must be a number or a list of n = 2"):
        planar.replace({"actuator.torque_limit": [1.0, 2.0, 3.0]})


def test_the_puma_limits_hold_the_arm_against_gravity_with_margin():
    """A physical check of the shipped PUMA limits: every joint's limit exceeds the largest
    static gravity torque of the explicit model over the joint ranges (the drives can hold
    the arm anywhere), and the 6-joint arm file carries the same values for joints 1-3."""
    from ltsmc import arms
    from ltsmc.models import Puma560
    g = np.linspace(-np.pi, np.pi, 181)
    q2, q3 = np.meshgrid(g, g)
    q = np.stack([np.zeros(q2.size), q2.ravel(), q3.ravel()], axis=1)
    worst = np.abs(Puma560().gravity(q)).max(axis=0)
    assert np.all(np.array(PUMA560_PEAK_TORQUE)[1:] > 2.0 * worst[1:])
    effort = arms.load("puma560-6").description.effort
    assert effort[:3] == PUMA560_PEAK_TORQUE
    # referred to the motors (Corke's gear ratios, in the same arm file) the limits of
    # joints 1-3 and of joints 4-6 are each nearly equal: two motor types
    import tomllib
    from importlib import resources
    text = resources.files("ltsmc.arms").joinpath("shipped/puma560-6.toml").read_text()
    gear = np.abs([ln["gear_ratio"] for ln in tomllib.loads(text)["link"]])
    motor = np.array(effort) / gear
    for group in (motor[:3], motor[3:]):
        assert group.max() / group.min() < 1.2, motor
