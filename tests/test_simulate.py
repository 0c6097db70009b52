"""The sampled-data simulator: integrator order, energy, determinism, batching, noise."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from ltsmc.engine import puma_integrator
from ltsmc.controllers import SMC, LTSMC, AdaptiveSMC, ComputedTorque, SuperTwisting
from ltsmc.plant.disturbances import BandLimitedWhiteNoise, hold_ratio
from ltsmc.models import Puma560, Puma560Constants
from ltsmc.plant.references import Quintic, Sine, Step
from ltsmc.engine.inputs import run_streams
from ltsmc.engine.run import SimulationError, simulate
from ltsmc.plant.uncertainty import Tolerance
from ltsmc.util.validation import ParameterError

P = Puma560().params
NOISE = BandLimitedWhiteNoise(rms=2.0, hold=0.1)


def free_motion(h: float, t_end: float, q0=(0.2, -0.4, 0.9), qd0=(1.0, -0.5, 0.8),
                tau=(0.0, 0.0, 0.0)):
    """Integrate the unforced (or constant-torque) arm with the engine's RK4."""
    q, qd = np.array(q0, float), np.array(qd0, float)
    n = round(t_end / h)
    hist = [np.concatenate([q, qd])]
    for _ in range(n):
        puma_integrator.integrate(P, q, qd, *tau, h, 1)
        hist.append(np.concatenate([q, qd]))
    return np.array(hist)


def _no_torque(c, g, m, d, lanes):
    """A law that applies no torque: the arm falls under gravity."""
    for i in range(c.n):
        for l in lanes:
            c.tau[i, l] = 0.0


@dataclass(frozen=True)
class NoTorque(SMC):
    law_n = staticmethod(_no_torque)


def _fall(substeps: int, engine_name: str, duration: float = 0.5, dt: float = 0.05):
    """The paper's PUMA falling from rest at q = 0 under no torque, simulated by the engine
    (its sampled loop and RK4 with ``substeps`` steps per sample of ``dt``)."""
    return simulate(NoTorque(), duration=duration, control_dt=dt, substeps=substeps,
                    engine_name=engine_name)


@pytest.mark.parametrize("engine_name", ["fast", "reference"])
def test_the_engines_rk4_converges_with_order_four(engine_name):
    """The order of the integrator both engines run (``providers._rk4``), measured on the
    engines themselves: the final state of a fall against a 64-substep reference (h =
    0.78 ms: its own error is 8**4 times below the finest step's), as the substeps double
    (h = 50 ms ... 6.25 ms)."""
    ref = _fall(64, engine_name)
    final = np.concatenate([ref.q[0, -1], ref.qd[0, -1]])
    assert np.abs(ref.q[0, -1] - ref.q[0, 0]).max() > 0.1          # the arm really falls
    subs = np.array([1, 2, 4, 8])
    err = [np.abs(np.concatenate([t.q[0, -1], t.qd[0, -1]]) - final).max()
           for t in (_fall(int(s), engine_name) for s in subs)]
    slope = np.polyfit(np.log(0.05 / subs), np.log(err), 1)[0]
    assert 3.7 < slope < 4.3, (slope, err)


def test_the_test_integrator_is_the_engines_to_rounding():
    """``puma_integrator.integrate`` (the 3-joint RK4 the energy tests below use) computes the
    engine's step: one fall, both ways, agree to rounding."""
    tr = _fall(4, "reference", duration=0.2)
    x = free_motion(0.05 / 4, 0.2, q0=tuple(tr.q[0, 0]), qd0=tuple(tr.qd[0, 0]))
    np.testing.assert_allclose(x[-1, :3], tr.q[0, -1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(x[-1, 3:], tr.qd[0, -1], rtol=0, atol=1e-11)


def test_unforced_motion_conserves_energy():
    model = Puma560()
    x = free_motion(1e-3, 3.0)
    E = model.energy(x[:, :3], x[:, 3:])
    drift = np.abs(E - E[0]).max()
    # measured: ~1e-10 J over 3 s at h = 1 ms, against an energy swing of tens of J
    assert drift < 1e-8
    assert np.ptp(model.kinetic_energy(x[:, :3], x[:, 3:])) > 1.0  # the arm really moves


def test_work_energy_balance_with_torque():
    """dE/dt = qd . tau: the energy gained equals the work of a constant torque (the work
    integrated by Simpson's rule, O(h^4) like the RK4: measured 8.9e-12 J at h = 0.5 ms
    over a 7.6 J swing; the trapezoid rule needed h = 0.1 ms for 7e-8 J)."""
    from scipy.integrate import cumulative_simpson
    model = Puma560()
    tau = np.array([3.0, -20.0, 4.0])
    h = 5e-4
    x = free_motion(h, 1.0, tau=tuple(tau))
    E = model.energy(x[:, :3], x[:, 3:])
    power = x[:, 3:] @ tau
    work = cumulative_simpson(power, dx=h, initial=0.0)
    assert np.abs(E - E[0]).max() > 1.0
    np.testing.assert_allclose(E - E[0], work, rtol=0, atol=1e-9)


def test_substeps_converge_on_paper_scenario():
    a = simulate(SMC(), duration=3.0, substeps=1)
    b = simulate(SMC(), duration=3.0, substeps=10)
    diff = np.abs(a.q - b.q).max()
    assert diff < 1e-10  # spec §3: about 5e-13 rad over 3 s
    assert np.abs(a.q).max() > 0.5


def test_time_grid_and_record_layout():
    tr = simulate(SMC(), duration=0.5, control_dt=0.001, record_every=10)
    np.testing.assert_array_equal(tr.t, np.arange(0, 501, 10) * 0.001)
    assert tr.q.shape == (1, 51, 3) and tr.diagnostics["S"].shape == (1, 51, 3)
    assert tr.diagnostics["V"].shape == (1, 51)
    np.testing.assert_array_equal(tr.q[0, 0], 0.0)


def test_row_k_holds_state_and_the_torque_applied_after_it():
    """Row 0 is the initial state and the torque computed from it; integrating that torque
    over one sample gives row 1."""
    tr = simulate(SMC(), duration=0.01, disturbance=NOISE, seed=3)
    q, qd = tr.q[0, 0].copy(), tr.qd[0, 0].copy()
    u = tr.tau[0, 0] + tr.d[0, 0]
    puma_integrator.integrate(P, q, qd, *u, 0.001, 1)
    np.testing.assert_array_equal(q, tr.q[0, 1])
    tau0 = SMC().step(np.zeros(3), tr.q[0, 0], tr.qd[0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], 1e-3)
    np.testing.assert_array_equal(tau0.tau[0], tr.tau[0, 0])


CONTROLLERS = [SMC(), SMC(switching="sign", surface="pid"), LTSMC(),
               LTSMC(alpha_law="normalized", integral="sum", gain_units="acceleration"),
               ComputedTorque(), SuperTwisting(), AdaptiveSMC()]


@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=lambda c: type(c).__name__)
def test_fast_engine_equals_reference_engine(ctrl):
    """Bit for bit: the compiled lanes perform numpy's IEEE operations (no fastmath)."""
    kw = dict(duration=0.6, disturbance=NOISE, batch=3, seed=7, uncertainty=Tolerance(),
              reference=Step(time=0.2))            # the paper's step, at 0.2 s (not 1 s)
    fast = simulate(ctrl, engine_name="fast", **kw)
    ref = simulate(ctrl, engine_name="reference", **kw)
    assert fast.info["engine"] == "fast" and ref.info["engine"] == "reference"
    for name in ("q", "qd", "tau", "d"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name))
    for k in fast.diagnostics:
        np.testing.assert_array_equal(fast.diagnostics[k], ref.diagnostics[k])


def test_determinism_and_batch_equals_single_runs():
    kw = dict(duration=2.0, disturbance=NOISE, seed=11, uncertainty=Tolerance())
    a = simulate(LTSMC(), batch=4, **kw)
    b = simulate(LTSMC(), batch=4, **kw)
    np.testing.assert_array_equal(a.q, b.q)
    for i in range(4):
        one = simulate(LTSMC(), runs=[i], **kw)
        np.testing.assert_array_equal(one.q[0], a.q[i])
        np.testing.assert_array_equal(one.d[0], a.d[i])
        np.testing.assert_array_equal(one.plant_params[0], a.plant_params[i])
    assert not np.array_equal(a.d[0], a.d[1])
    c = simulate(LTSMC(), batch=4, **{**kw, "seed": 12})
    assert not np.array_equal(a.d, c.d)


def test_noise_is_held_per_sample_with_the_right_statistics():
    ratio = 10
    tr = simulate(SMC(), duration=200.0, control_dt=0.01, disturbance=BandLimitedWhiteNoise(
        rms=2.0, hold=0.1), seed=5, reference=Step(final=0.0))
    d = tr.d[0]
    blocks = d[: (d.shape[0] - 1)].reshape(-1, ratio, 3)
    np.testing.assert_array_equal(blocks, np.repeat(blocks[:, :1], ratio, axis=1))  # held
    values = blocks[:, 0]
    assert np.all(values[1:] != values[:-1])  # a new value at every boundary
    n = values.shape[0]
    std = values.std(axis=0, ddof=1)
    # sample std of n Gaussian draws: relative standard error 1/sqrt(2(n-1)); 5 sigma
    assert np.all(np.abs(std / 2.0 - 1) < 5 / np.sqrt(2 * (n - 1)))
    assert np.all(np.abs(values.mean(axis=0)) < 5 * 2.0 / np.sqrt(n))
    corr = np.corrcoef(values.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 5 / np.sqrt(n))  # independent


def test_noise_power_and_rms_are_the_same_thing():
    a = BandLimitedWhiteNoise(noise_power=0.4, hold=0.1)
    assert a.rms == pytest.approx(2.0) and BandLimitedWhiteNoise(rms=2.0).noise_power == pytest.approx(0.4)
    rng_a = run_streams(0, 0).disturbance
    rng_b = run_streams(0, 0).disturbance
    np.testing.assert_array_equal(a.values(rng_a, 5, 0.1), BandLimitedWhiteNoise(rms=2.0).values(rng_b, 5, 0.1))
    with pytest.raises(ParameterError, match="not both"):
        BandLimitedWhiteNoise(rms=1.0, noise_power=0.1)
    with pytest.raises(ParameterError, match="multiple of simulation.control_dt"):
        hold_ratio(0.0015, 0.001)


def test_divergence_stops_with_a_clear_error():
    wild = SMC(K=1e6, switching="sign")
    with pytest.raises(SimulationError, match=r"run 0 diverged at t = [0-9.]+ s: joint \d"):
        simulate(wild, duration=2.0, qd_max=50.0)
    with pytest.raises(SimulationError, match="run 0 diverged"):
        simulate(wild, duration=2.0, qd_max=50.0, engine_name="reference")


@pytest.mark.parametrize("kw, key", [
    (dict(duration=-1.0), "simulation.duration"),
    (dict(duration=1.0005), "simulation.duration"),
    (dict(control_dt=0.0), "simulation.control_dt"),
    (dict(substeps=0), "simulation.substeps"),
    (dict(substeps=1.5), "simulation.substeps"),
    (dict(batch=0), "simulation.batch"),
    (dict(seed=-1), "simulation.seed"),
])
def test_bad_simulation_settings(kw, key):
    with pytest.raises(ParameterError, match=key):
        simulate(SMC(), **kw)


def test_references_have_analytic_derivatives():
    t = np.linspace(0, 3, 30001)
    for ref in (Quintic(time=1.0, duration=1.0), Sine(frequency=(0.5, 1.0, 2.0))):
        q, qd, qdd = ref.evaluate(t)
        np.testing.assert_allclose(np.gradient(q, t, axis=0)[1:-1], qd[1:-1], atol=2e-3)
        np.testing.assert_allclose(np.gradient(qd, t, axis=0)[5:-5], qdd[5:-5], atol=5e-2)
    q, qd, qdd = Step(time=1.0).evaluate([0.999, 1.0])
    np.testing.assert_array_equal(q, [[0, 0, 0], [5, 5, 5]])
    assert not qd.any() and not qdd.any()
    q, _, _ = Quintic(time=1.0, duration=2.0).evaluate([1.0, 2.0, 3.0])
    np.testing.assert_allclose(q[:, 0], [0.0, 2.5, 5.0])


def test_inputs_take_the_c_librarys_pow_exp_log_on_every_machine():
    """numpy's AVX-512 pow, exp and log differ from the C library's by an ulp on some
    inputs (ltsmc.util.libm); the compiled engine calls the C library. The quintic reference,
    the tuning's decoded gains and the reference engine's powers must be the C library's
    bits, or a quantising encoder turns the ulp into a count (the golden Panda and UR5
    cases parted by 1e-8 rad on an AVX-512 machine before)."""
    import math
    from ltsmc.util import libm
    from ltsmc.controllers import interface as li
    from ltsmc.tuning.spec import Param
    rng = np.random.default_rng(0)
    s = rng.uniform(0.0, 1.0, 4000)
    x = rng.uniform(-5.0, 5.0, 4000)
    assert libm.power(s, 3.0).tolist() == [math.pow(v, 3.0) for v in s]
    assert li.power(s, 0.7).tolist() == [math.pow(v, 0.7) for v in s]
    assert libm.exp(x).tolist() == [math.exp(v) for v in x]
    assert libm.log(s).tolist() == [math.log(v) for v in s]
    assert libm.exp(np.array([1e4]))[0] == math.inf          # overflow: inf, no raise
    ref = Quintic(initial=(0.0,), final=(0.3,), time=0.5, duration=1.0, joints=1)
    t = np.arange(2001) * 1e-3
    u = np.clip((t - 0.5) / 1.0, 0.0, 1.0)
    expect = [0.3 * (math.pow(v, 3.0) * (10.0 - 15.0 * v + 6.0 * v**2)) for v in u]
    assert ref.evaluate(t)[0][:, 0].tolist() == expect
    p = Param("controller.K", 0.1, 100.0, True, 1)
    lo, hi = math.log(0.1), math.log(100.0)
    assert p.from_unit(s).tolist() == [math.exp(lo + v * (hi - lo)) for v in s]


def test_plant_mismatch_uses_the_plant_not_the_nominal_model():
    same = simulate(ComputedTorque(), duration=3.0)
    other = simulate(ComputedTorque(), duration=3.0, plant=Puma560Constants.link_consistent())
    assert np.abs(same.q - other.q).max() > 1e-4
    # exact model: the error obeys e'' + 20 e' + 100 e = 0, e(t) = 5 (1 + 10 t) exp(-10 t)
    t = same.t[1000:] - 1.0
    analytic = 5 * (1 + 10 * t) * np.exp(-10 * t)
    np.testing.assert_allclose(same.e[0, 1000:], analytic[:, None] * np.ones(3), atol=2e-2)
    assert np.abs(same.e[0, -1]).max() < 1e-5


def test_payload_changes_the_plant_not_the_controller():
    from ltsmc.scenarios import parse_scenario
    base = {"simulation": {"duration": 2.0}, "controller": {"type": "computed-torque"}}
    a = parse_scenario(base).run()
    b = parse_scenario({**base, "uncertainty": {"payload": 2.0}}).run()
    from ltsmc.models.puma560 import PARAM_NAMES
    assert b.plant_params[0][PARAM_NAMES.index("I3")] == pytest.approx(
        1.38 + 2.0 * 0.4318**2)
    np.testing.assert_array_equal(a.tau[0, 0], b.tau[0, 0])  # same controller at t = 0
    assert np.abs(a.q - b.q).max() > 1e-4                     # a heavier arm moves differently


def test_measurement_noise_is_seen_by_the_controller_only():
    from ltsmc.plant.disturbances import MeasurementNoise
    kw = dict(duration=0.5, disturbance=NOISE, seed=5, batch=3)
    clean = simulate(SMC(), **kw)
    zero = simulate(SMC(), measurement=MeasurementNoise(), **kw)
    np.testing.assert_array_equal(clean.q, zero.q)            # zero noise changes nothing
    noisy = simulate(SMC(switching="sign"), measurement=MeasurementNoise(1e-3, 1e-2), **kw)
    ref = simulate(SMC(switching="sign"), measurement=MeasurementNoise(1e-3, 1e-2),
                   engine_name="reference", **kw)
    np.testing.assert_allclose(noisy.q, ref.q, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(noisy.d, clean.d)           # its own stream: d unchanged
    assert np.abs(noisy.q - simulate(SMC(switching="sign"), **kw).q).max() > 1e-6
    # the torque at t = 0 is the law evaluated on the measured state, not the true one
    m = MeasurementNoise(1e-3, 1e-2).values(run_streams(5, 0).measurement, 1)[0]
    tau0 = SMC(switching="sign").step(np.zeros(3), m[:3], m[3:], [0, 0, 0], [0, 0, 0],
                                      [0, 0, 0], 1e-3).tau[0]
    np.testing.assert_array_equal(noisy.tau[0, 0], tau0)
    one = simulate(SMC(switching="sign"), measurement=MeasurementNoise(1e-3, 1e-2),
                   runs=[2], **{k: v for k, v in kw.items() if k != "batch"})
    np.testing.assert_array_equal(one.q[0], noisy.q[2])


def test_old_kernel_caches_are_pruned_and_used_ones_kept(tmp_path, monkeypatch):
    """Each code version compiles into cache folders of its own; those unused for 30 days
    go, those in use (touched by kernel_cache) and anything not ltsmc's stay."""
    import os
    import time

    from ltsmc.util import kernelcache
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    old = time.time() - 40 * 86400
    for name in ("numba-0123456789abcdef", "arm-loop-fedcba9876543210",
                 "user-law-00000000000000ff", "numba-aaaaaaaaaaaaaaaa", "mine", "numba-notahash"):
        (tmp_path / name).mkdir()
        os.utime(tmp_path / name, (old, old))
    with kernelcache.kernel_cache("numba-aaaaaaaaaaaaaaaa"):      # in use now: touched
        pass
    gone = kernelcache.prune_kernel_caches()
    assert sorted(gone) == ["arm-loop-fedcba9876543210", "numba-0123456789abcdef",
                            "user-law-00000000000000ff"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "numba-aaaaaaaaaaaaaaaa",
                                                           "numba-notahash"]
    # a new code version's folder prunes the old ones beside it when it is created
    (tmp_path / "arms-1111111111111111").mkdir()
    os.utime(tmp_path / "arms-1111111111111111", (old, old))
    with kernelcache.kernel_cache("arms-2222222222222222"):
        pass
    assert not (tmp_path / "arms-1111111111111111").exists()
    assert (tmp_path / "arms-2222222222222222").is_dir()


def test_threads_building_kernels_side_by_side_each_cache_in_their_own_folder(
        tmp_path, monkeypatch):
    """numba's cache folder is process-wide and a kernel binds to the one set when it is
    built: a tuning's laws, built on two threads, once put each other's kernels in the
    wrong folders (and a warm tuning compiled again at random).  A folder is now held for
    as long as it is set: a second thread waits, and every kernel lands in its own."""
    import threading

    import numba

    from ltsmc.engine import kernels
    from ltsmc.util.kernelcache import kernel_cache
    from ltsmc.controllers import LTSMC as L, SMC as S
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    before = numba.config.CACHE_DIR
    entered = threading.Event()

    def other():
        with kernel_cache("arm-loop-bbbbbbbbbbbbbbbb"):
            entered.set()

    with kernel_cache("arm-loop-aaaaaaaaaaaaaaaa"):
        t = threading.Thread(target=other)
        t.start()
        # without the lock the other thread sets its folder at once (here it must wait)
        waited = not entered.wait(0.5)
        inside = numba.config.CACHE_DIR
    t.join()
    assert waited and entered.is_set()
    assert inside == str(tmp_path / "arm-loop-aaaaaaaaaaaaaaaa")
    assert numba.config.CACHE_DIR == before

    # two laws' kernels built at the same moment on two threads (shapes no run uses)
    start = threading.Barrier(2)
    built = {}

    def build(law):
        start.wait()
        built[law] = kernels.kernel_for(law.law_n, (3, 0, 0, 9, 9, 5, 1, 1, 0.0, 0.0,
                                                    False, 8))
    threads = [threading.Thread(target=build, args=(law,)) for law in (S, L)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for law, (kernel, folder) in built.items():
        assert Path(kernel._cache._cache_path).parent == tmp_path / folder, law
    assert built[S][1] != built[L][1]
    assert numba.config.CACHE_DIR == before


def test_the_puma_starts_at_rest_at_zero_and_an_arm_where_its_reference_starts():
    """Spec §3: the paper's PUMA starts at q = q̇ = 0 whatever the reference (a sine with an
    offset included); a generic arm starts at rest at the reference's start."""
    from ltsmc import arms
    ref = Sine(offset=(0.5, -0.25, 0.1))
    puma = simulate(SMC(), reference=ref, duration=0.01, engine_name="reference",
                    metrics=False)
    np.testing.assert_array_equal(puma.q[0, 0], 0.0)
    np.testing.assert_array_equal(puma.qd[0, 0], 0.0)
    arm = arms.load("planar-2")
    on_arm = simulate(SMC(model=arm), reference=Sine(offset=(0.5, -0.25), joints=2),
                      duration=0.01, engine_name="reference", metrics=False)
    np.testing.assert_array_equal(on_arm.q[0, 0], [0.5, -0.25])


def test_without_spectra_only_hf_power_is_left_out():
    """``spectra=False`` (the explore desk's runs) leaves hf_power NaN and every other
    metric the same to the bit, recorded or not at full rate."""
    import dataclasses
    for every in (1, 10):
        kw = dict(duration=2.0, batch=3, seed=4, record_every=every,
                  disturbance=BandLimitedWhiteNoise(rms=2.0))
        a = simulate(SMC(), **kw).metrics
        b = simulate(SMC(), spectra=False, **kw).metrics
        assert np.isfinite(a.hf_power).all() and np.isnan(b.hf_power).all()
        for f in dataclasses.fields(a):
            if f.name != "hf_power":
                np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name))


def test_the_block_width_changes_no_bit_and_a_bad_one_names_the_choices():
    """simulate(lanes=16) (the explore desk's narrow blocks) runs 20 runs as two blocks
    and gives the default width's trajectories and metrics to the bit."""
    import dataclasses
    from ltsmc.util.validation import ParameterError
    kw = dict(duration=1.0, batch=20, seed=2, disturbance=BandLimitedWhiteNoise(rms=2.0))
    a = simulate(SMC(), **kw)
    b = simulate(SMC(), lanes=16, **kw)
    for k in ("q", "qd", "tau"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    for f in dataclasses.fields(a.metrics):
        np.testing.assert_array_equal(getattr(a.metrics, f.name), getattr(b.metrics, f.name))
    with pytest.raises(ParameterError, match=r"lanes: must be one of 8, 16, 32, 64"):
        simulate(SMC(), lanes=12, **kw)
