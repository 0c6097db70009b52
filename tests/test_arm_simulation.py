"""Every law on every arm: the n-joint simulator (``engine.compiled``), its engines and inputs."""

import numpy as np
import pytest

from ltsmc import arms

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.controllers import LTSMC, SMC, AdaptiveSMC, ComputedTorque, SuperTwisting
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.plant.references import Step

from test_inloop_metrics import assert_metrics_equal

LAWS = [SMC, LTSMC, ComputedTorque, SuperTwisting, AdaptiveSMC]
NOISE = BandLimitedWhiteNoise(rms=0.5)


@pytest.fixture(scope="module")
def planar():
    return arms.load("planar-2")


@pytest.mark.parametrize("cls", LAWS, ids=lambda c: c.__name__)
def test_fast_engine_equals_reference_on_planar_2(cls, planar):
    """The compiled n-joint kernel and the numpy loop run the same functions: identical
    trajectories, torques and diagnostics, run by run."""
    kw = dict(duration=0.8, batch=2, disturbance=NOISE, seed=3,
              reference=Step(final=(1.0, 0.5), time=0.2, joints=2))
    a = simulate(cls(model=planar), engine_name="reference", **kw)
    b = simulate(cls(model=planar), **kw)
    assert a.info["engine"] == "reference" and b.info["engine"] == "fast"
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    for k in a.diagnostics:
        np.testing.assert_array_equal(a.diagnostics[k], b.diagnostics[k])
    # the fast engine's metrics are accumulated in its loop, the reference's are computed
    # from its full-rate record (the oracle): equal up to summation order
    assert_metrics_equal(b.metrics, a.metrics)
    assert np.isfinite(b.metrics.rise_time).all() or np.isfinite(b.metrics.itae).all()
    assert a.q.shape == (2, 801, 2)
    assert np.all(np.abs(b.q[:, -1] - [1.0, 0.5]) < 0.6 * np.array([1.0, 0.5]))  # on its way


@pytest.mark.parametrize("name", ["puma560-6", "panda"])
def test_fast_engine_equals_reference_on_six_and_seven_joints(name):
    arm = arms.load(name)
    ref = Step(initial=tuple(np.mean(arm.qlim, axis=1)), final=tuple(np.mean(arm.qlim, axis=1)
                                                                     + 0.2), joints=arm.n)
    kw = dict(duration=0.12, batch=2, disturbance=NOISE, reference=ref)
    a = simulate(SMC(model=arm), engine_name="reference", **kw)
    b = simulate(SMC(model=arm), **kw)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.q.shape[2] == arm.n


# the Panda's case compiles a 7-joint computed-torque kernel for this test alone (27 s of a
# cold suite; its reference engine takes 18 s): -m slow
@pytest.mark.parametrize("name", ["planar-2", pytest.param("panda", marks=pytest.mark.slow)])
def test_computed_torque_with_an_exact_model_gives_the_linear_error_dynamics(name):
    """With the plant equal to the nominal model, computed torque makes every joint's error
    obey e'' + Kv e' + Kp e = 0 whatever the arm: Kp = 100, Kv = 20 is critically damped,
    e(t) = e0 (1 + 10 t) exp(-10 t) after a step (the physics through RNEA, CRBA and the
    forward dynamics; the zero-order hold at 1 kHz costs O(dt))."""
    arm = arms.load(name)
    mid = np.mean(arm.qlim, axis=1)
    e0 = 0.1
    ref = Step(initial=tuple(mid), final=tuple(mid + e0), time=0.0, joints=arm.n)
    tr = simulate(ComputedTorque(model=arm), reference=ref, duration=1.0)
    t = tr.t
    expected = e0 * (1 + 10 * t) * np.exp(-10 * t)
    err = tr.e[0]
    assert np.abs(err - expected[:, None]).max() < 5e-3 * e0
    assert np.abs(err[-1]).max() < 1e-4


def test_gains_of_the_wrong_length_name_the_key_and_n(planar):
    with pytest.raises(ParameterError, match=r"lam: must be a number or a list of n = 2"):
        SMC(model=planar, lam=[1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match=r"reference.final: must be a number or a list "
                       r"of n = 2"):
        simulate(SMC(model=planar), reference=Step(final=(1.0, 2.0, 3.0)), duration=0.1)


def test_uniform_defaults_spread_and_others_come_from_the_arm_file(planar, tmp_path):
    c = SMC(model=planar)
    assert c.lam == (5.0, 5.0) and c.K == (20.0, 10.0) and c.phi == (0.1, 0.1)
    p = tmp_path / "one.toml"
    p.write_text('name = "one"\n[[link]]\nmass = 1.0\ncom = [0.5, 0, 0]\n'
                 'inertia = [0.0, 0.01, 0.01, 0, 0, 0]\n')
    one = arms.load(p)
    with pytest.raises(ParameterError, match=r"lam: has no default for a 1-joint arm"):
        SMC(model=one)
    assert SMC(model=one, lam=2.0).lam == (2.0,)


def test_plant_uncertainty_on_a_generic_arm(planar):
    """Scale multiplies the links' inertias about their COMs and the armatures (gravity
    unchanged); a payload is a point mass at the last link's frame origin, whose gravity
    torque on planar-2 at q = 0 (tip at x = 2 m, gravity along -y) is p g (2, 1) N m; both
    engines agree with a payload; the tolerance draw varies the plant per run."""
    from ltsmc.arms import Arm
    from ltsmc.plant.references import Step
    from ltsmc.plant.uncertainty import Scale, Tolerance, WithPayload
    rng = np.random.default_rng(0)
    desc = planar.description
    same = Scale(1.0).apply_arm(desc, rng)
    np.testing.assert_array_equal(same.params(), desc.params())
    big = Arm(Scale(2.0).apply_arm(desc, rng))
    q = np.array([[0.3, -0.7]])
    np.testing.assert_allclose(big.gravity_torque(q), planar.gravity_torque(q), rtol=1e-14)
    rot = np.array([[ln.inertia_matrix()[2, 2] for ln in desc.links]])   # about z
    dM = big.mass_matrix(q) - planar.mass_matrix(q)
    np.testing.assert_allclose(dM[0], [[rot.sum(), rot[0, 1]], [rot[0, 1], rot[0, 1]]],
                               rtol=1e-12)
    p = 0.7
    loaded = Arm(WithPayload(Scale(1.0), p).apply_arm(desc, rng))
    extra = loaded.gravity_torque(np.zeros((1, 2))) - planar.gravity_torque(np.zeros((1, 2)))
    np.testing.assert_allclose(extra, [[p * 9.81 * 2.0, p * 9.81 * 1.0]], rtol=1e-12)
    kw = dict(reference=Step(final=(1.0, 0.5), time=0.2, joints=2), duration=0.6,
              uncertainty=WithPayload(Scale(1.2), 0.5), batch=2)
    a = simulate(SMC(model=planar), **kw)
    b = simulate(SMC(model=planar), engine_name="reference", **kw)
    np.testing.assert_array_equal(a.q, b.q)
    nominal = simulate(SMC(model=planar), **{**kw, "uncertainty": None})
    assert np.abs(a.q - nominal.q).max() > 1e-3
    # the tolerance draw exists on every arm (tests/test_arm_uncertainty.py): seeded runs
    # of planar-2 differ
    drawn = simulate(SMC(model=planar), uncertainty=Tolerance(1.0), duration=0.1, batch=2,
                     reference=Step(final=(1.0, 0.5), time=0.0, joints=2),
                     engine_name="reference")
    assert not np.array_equal(drawn.plant_params[0], drawn.plant_params[1])


def test_measurement_noise_on_a_generic_arm(planar):
    """The controller of planar-2 sees noisy q and qd (n = 2 joints); both engines agree
    bit for bit; the noise changes the run; a 3-joint noise on a 2-joint arm is one line."""
    from ltsmc.plant.disturbances import MeasurementNoise
    from ltsmc.plant.references import Step
    noise = MeasurementNoise(q_std=1e-3, qd_std=(1e-2, 2e-2), joints=2)
    kw = dict(reference=Step(final=(1.0, 0.5), time=0.2, joints=2), duration=0.6, batch=2,
              seed=3)
    a = simulate(SMC(model=planar), measurement=noise, **kw)
    b = simulate(SMC(model=planar), measurement=noise, engine_name="reference", **kw)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    clean = simulate(SMC(model=planar), **kw)
    assert np.abs(a.tau - clean.tau).max() > 1e-3
    with pytest.raises(ParameterError, match="measurement: must be for the plant's n = 2"):
        simulate(SMC(model=planar), measurement=MeasurementNoise(q_std=1e-3), **kw)
    with pytest.raises(ParameterError, match="qd_std: must be a number or a list of n = 2"):
        MeasurementNoise(qd_std=(1.0, 2.0, 3.0), joints=2)


def test_scenario_with_an_arm_runs_and_resolves(tmp_path):
    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    sc = load_scenario(shipped_scenario_path("planar-2-smc"))
    assert sc.resolved["robot"] == {"arm": "planar-2"}
    m = sc.replace({"simulation.duration": 2.0}).run_metrics()
    assert m.rise_time.shape == (1, 2) and np.all(m.rise_time < 1.0)
    with pytest.raises(ParameterError, match=r"reference.final: must be a number or a list "
                       r"of n = 2"):
        sc.replace({"reference.final": [1.0, 2.0, 3.0]})
    with pytest.raises(ParameterError, match=r"controller.K: must be a number or a list of "
                       r"n = 2"):
        sc.replace({"controller.K": [1.0, 2.0, 3.0]})
    with pytest.raises(ParameterError, match=r"robot.arm: unknown arm"):
        sc.replace({"robot.arm": "kuka"})
    loaded = sc.replace({"simulation.duration": 2.0, "uncertainty.type": "scale",
                         "uncertainty.factor": 1.5, "uncertainty.payload": 0.5})
    assert loaded.run_metrics().rise_time.shape == (1, 2)
    noisy = sc.replace({"simulation.duration": 1.5, "measurement.type": "white",
                        "measurement.q_std": 1e-3, "measurement.qd_std": [1e-2, 2e-2]})
    assert noisy.measurement.joints == 2 and noisy.resolved["measurement"]["qd_std"] == \
        [1e-2, 2e-2]
    assert np.isfinite(noisy.run_metrics().rms_full).all()
    toler = sc.replace({"simulation.duration": 0.5, "uncertainty.type": "tolerance",
                        "simulation.batch": 2})
    assert toler.run(engine_name="reference").plant_params.shape[0] == 2


def test_a_study_runs_on_a_generic_arm(tmp_path):
    """Studies store and analyse n joints (planar-2: two)."""
    p = tmp_path / "s.toml"
    p.write_text('name = "a"\nbase = "planar-2-smc"\nseeds = 3\nchunk = 3\n'
                 '[set]\n"simulation.duration" = 1.5\n'
                 '[grid]\n"controller.type" = ["smc", "super-twisting"]\n')
    from ltsmc.studies.run import run_study
    rep = run_study(str(p), tmp_path / "out", quiet=True, figures=False)
    assert rep["runs_stored"] == 6 and not rep["failed_runs"]
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "| cell | joint 1 | joint 2 |" in summary and "joint 3" not in summary


def test_blocks_of_runs_equal_the_reference_and_single_runs():
    """A block's width + 6 runs span two blocks of the lane-blocked kernel (a full one and
    a partial 6): every run, each with its own disturbance, equals the numpy loop's and the
    same run simulated alone, to the bit (lanes do not depend on their block or its
    width)."""
    from ltsmc.engine.blocks import block_width
    arm = arms.load("puma560-6")
    runs = block_width(1000) + 6
    ref = Step(initial=tuple(np.mean(arm.qlim, axis=1)), final=tuple(np.mean(arm.qlim, axis=1)
                                                                     + 0.2), joints=arm.n)
    kw = dict(duration=0.05, disturbance=NOISE, reference=ref, seed=5)
    a = simulate(SMC(model=arm), engine_name="reference", batch=runs, **kw)
    b = simulate(SMC(model=arm), batch=runs, **kw)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    last = runs - 4                                      # in the partial block
    assert not np.array_equal(b.q[0], b.q[last])        # the runs do differ
    alone = simulate(SMC(model=arm), runs=[last], **kw)
    np.testing.assert_array_equal(alone.q[0], b.q[last])


def test_an_arm_file_is_read_once_per_version_of_the_file(tmp_path):
    """A tuning re-validates its scenario for every candidate: the arm file is read once
    per version (size and modification time); a changed file is read again, and a
    caller's description is its own (its per-law defaults are not shared)."""
    import os
    from ltsmc.arms.description import read_arm_file
    src = (arms.__path__[0] + "/shipped/planar-2.toml")
    p = tmp_path / "arm.toml"
    p.write_text(open(src).read())
    a, b = read_arm_file(p), read_arm_file(p)
    assert a == b and a.defaults == b.defaults and a.defaults is not b.defaults
    a.defaults["smc"] = {"K": 1.0}
    assert read_arm_file(p).defaults.get("smc") != {"K": 1.0}
    text = open(src).read().replace('name = "planar-2"', 'name = "planar-2b"')
    assert text != open(src).read()
    p.write_text(text)
    st = p.stat()
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert read_arm_file(p).name == "planar-2b"


def test_the_one_sample_layer_warning_is_the_controllers_not_a_batch_of_gains():
    """The warning that S crosses the boundary layer in one sample speaks of the
    controller's gains; a batch with per-run gains (a tuning's candidates) runs other
    gains, and warns of none."""
    import warnings
    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    from ltsmc.engine.run import simulate_metrics
    sc = load_scenario(shipped_scenario_path("panda-real-quintic")).replace(
        {"simulation.duration": 0.01})
    with pytest.warns(UserWarning, match="crosses the boundary layer in one sample"):
        sc.run(engine_name="reference")
    G = np.repeat(sc.controller.gains_vector()[None], 2, axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = simulate_metrics(sc.controller, sc.reference, sc.disturbance, sc.plant,
                             duration=0.01, control_dt=0.001, runs=[0, 1], gains=G,
                             actuator=sc.actuator, sensor=sc.sensor, engine_name="reference")
    assert m.itae.shape == (2, 7)


def test_a_sinusoidal_disturbance_has_as_many_joints_as_its_amplitudes():
    """On a 2-joint arm the held sine is the arm's (before, its lists were forced to the
    PUMA's 3 joints and the run refused): the recorded disturbance is the formula."""
    import math
    from ltsmc import arms
    from ltsmc.plant.disturbances import SinusoidalDisturbance
    from ltsmc.plant.references import Step
    arm = arms.load("planar-2")
    d = SinusoidalDisturbance(amplitude=(1.0, 0.5), frequency=(0.5, 2.0), phase=(0.0, 1.0))
    tr = simulate(SMC(model=arm), Step(final=(0.2, 0.1), time=0.1, joints=2), d, arm,
                  duration=0.5, metrics=False, engine_name="reference")
    t = tr.t[:, None]
    want = np.array([1.0, 0.5]) * np.sin(2 * math.pi * np.array([0.5, 2.0]) * t
                                          + np.array([0.0, 1.0]))
    np.testing.assert_allclose(tr.d[0], want, rtol=0, atol=1e-12)
    assert len(SinusoidalDisturbance().amplitude) == 3          # one number: the PUMA's


def test_the_reference_engine_lane_by_lane_equals_it_all_at_once(planar, monkeypatch):
    """Small batches go through the numpy loop lane by lane (numpy scalars), larger ones
    all at once (arrays over the batch): the same operations in the same order, so the
    same trajectories to the bit whichever way a batch goes."""
    from ltsmc.engine import numpy_loop
    kw = dict(duration=0.1, batch=3, disturbance=NOISE, seed=5, engine_name="reference",
              reference=Step(final=(1.0, 0.5), time=0.02, joints=2))
    assert isinstance(numpy_loop.numpy_lanes(3), range)
    lane_by_lane = simulate(AdaptiveSMC(model=planar), **kw)
    monkeypatch.setattr(numpy_loop, "PER_LANE", 0)
    assert not isinstance(numpy_loop.numpy_lanes(3), range)
    at_once = simulate(AdaptiveSMC(model=planar), **kw)
    np.testing.assert_array_equal(lane_by_lane.q, at_once.q)
    np.testing.assert_array_equal(lane_by_lane.tau, at_once.tau)
    for k in at_once.diagnostics:
        np.testing.assert_array_equal(lane_by_lane.diagnostics[k], at_once.diagnostics[k])
