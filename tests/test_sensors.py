"""What the controller measures (ltsmc.plant.sensors) and the drives' speed limit: each stage
against its equation, both engines equal, on the PUMA and on a generic arm, and the
closed-loop properties a reviewer asks for (a delay makes a sign law chatter more; a
speed limit bounds the joint's speed)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.plant.actuators import PUMA560_PEAK_TORQUE, Actuator
from ltsmc.controllers import SMC
from ltsmc.controllers.smc import smc_law_n
from numba.extending import register_jitable
from ltsmc.engine.stages import actuate, delay_command, sense
from ltsmc.scenarios.scenario import parse_scenario
from ltsmc.plant.disturbances import MeasurementNoise
from ltsmc.plant.sensors import Sensor

KW = dict(duration=2.0, batch=2)


@register_jitable(error_model="numpy")
def _probe_law(c, g, m, d, lanes):
    """SMC's law, and the velocity and the acceleration the law was given into ``d.v``
    and ``d.a``."""
    smc_law_n(c, g, m, d, lanes)
    for i in range(c.n):
        for l in lanes:
            d.v[i, l] = c.qd[i, l]
            d.a[i, l] = c.qdd[i, l]


def _sense_series(sen: Sensor, q: np.ndarray, qd: np.ndarray, dt: float, noise=None,
                  acceleration: bool = False):
    """Feed one joint's q[k], qd[k] (plus the position noise ``noise[k]``) through
    ``engine.stages.sense``; return the measured series (and the measured acceleration's, with
    ``acceleration``)."""
    mode, step, par, _ = sen.arrays(dt)
    n = sen.joints
    Q, QD = np.zeros((n, 1)), np.zeros((n, 1))
    qm, qdm, qddm, qp = (np.zeros((n, 1)) for _ in range(4))
    vf = np.zeros((4 * n, 1))
    nz = np.zeros((2 * n, 1))
    out_q, out_v, out_a = [], [], []
    for k in range(q.size):
        Q[:, 0], QD[:, 0] = q[k], qd[k]
        if noise is not None:
            nz[0, 0] = noise[k]
        sense(mode, Q, QD, nz, qm, qdm, qddm, qp, vf, step, par, dt, k == 0, n,
              slice(None))
        out_q.append(qm[0, 0])
        out_v.append(qdm[0, 0])
        out_a.append(qddm[0, 0])
    if acceleration:
        return np.array(out_q), np.array(out_v), np.array(out_a)
    return np.array(out_q), np.array(out_v)


def test_the_encoder_rounds_to_the_nearest_count():
    counts = 1000
    s = 2 * math.pi / counts
    q = np.linspace(-1.0, 1.0, 2001)
    qm, _ = _sense_series(Sensor(encoder_counts=counts, joints=1), q, np.zeros_like(q), 1e-3)
    np.testing.assert_allclose(qm / s, np.round(qm / s), atol=1e-9)      # whole counts
    assert np.max(np.abs(qm - q)) <= s / 2 * (1 + 1e-12)
    assert np.max(np.abs(qm - q)) > 0.45 * s                            # it does quantise
    assert np.unique(np.round(qm / s)).size == np.unique(np.round(q / s)).size


def test_the_difference_velocity_is_the_backward_difference_of_the_measured_q():
    dt = 1e-3
    t = np.arange(200) * dt
    q = np.sin(3 * t)
    qm, v = _sense_series(Sensor(velocity="difference", joints=1), q, 3 * np.cos(3 * t), dt)
    assert v[0] == 3.0                                   # k = 0: the arm's own qd(0)
    np.testing.assert_array_equal(v[1:], (qm[1:] - qm[:-1]) / dt)


def test_the_filter_is_the_matched_pole_first_order_low_pass():
    """A unit step of the velocity after k = 0: v_f[k] = 1 - (1 - a)^k,
    a = 1 - exp(-2 pi f_c dt)."""
    dt, fc = 1e-3, 20.0
    qd = np.ones(100)
    qd[0] = 0.0
    _, v = _sense_series(Sensor(velocity_cutoff=fc, joints=1), np.zeros(100), qd, dt)
    a = 1 - math.exp(-2 * math.pi * fc * dt)
    k = np.arange(100)
    np.testing.assert_allclose(v, 1 - (1 - a) ** k, rtol=1e-12, atol=1e-15)


def test_the_delay_shifts_the_command_by_whole_samples():
    d, n = 3, 2
    DB = np.zeros((d + 1, n, 1))
    out = np.zeros((n, 1))
    got = []
    for k in range(10):
        tau = np.full((n, 1), float(k + 1))
        delay_command(DB, tau, out, k, d, n, slice(None))
        got.append(out[0, 0])
    assert got == [1.0] * (d + 1) + [float(k + 1 - d) for k in range(d + 1, 10)]


def test_the_speed_limit_is_a_torque_speed_line():
    """Motoring torque at most L (1 - |w| / v), zero beyond v; braking up to L."""
    L, v = 10.0, 4.0
    act = Actuator(torque_limit=L, speed_limit=v, joints=1)
    mode, lim, step, alpha, vmax = act.arrays(1e-3)
    for w, c, want in [(0.0, 50.0, 10.0), (2.0, 50.0, 5.0), (2.0, -50.0, -10.0),
                       (-3.0, -50.0, -2.5), (-3.0, 50.0, 10.0), (5.0, 50.0, 0.0),
                       (5.0, -3.0, -3.0), (1.0, 2.0, 2.0)]:
        A = np.zeros((1, 1))
        actuate(mode, np.array([[c]]), A, lim, step, alpha, vmax, np.array([[w]]), False,
                slice(None), np.zeros((1, 1)))
        assert A[0, 0] == pytest.approx(want, abs=1e-12), (w, c)


# ------------------------------------------------------------- Levant's differentiator
def _levant(q, qd0, h, L, order, taylor=True, acceleration=False):
    """Levant's differentiator written out here from its equations (``ltsmc.plant.sensors``),
    independently of the engine: the velocity it gives at each sample (and the
    acceleration ``z2``, with ``acceleration``); ``taylor=False`` drops Livne & Levant's
    term h^2/2 z2 (the broken variant)."""
    if order == 1:
        c0, c1 = 1.5 * math.sqrt(L), 1.1 * L
    else:
        c0, c1, c2 = 2.0 * L ** (1 / 3), 1.5 * math.sqrt(2.0) * L ** (2 / 3), 1.1 * L
    z0, z1, z2, out, acc = q[0], qd0, 0.0, [], []
    for x in q:
        out.append(z1)
        acc.append(z2)
        s = z0 - x
        sg = float(np.sign(s))
        if order == 1:
            z0, z1 = z0 + h * (z1 - c0 * math.sqrt(abs(s)) * sg), z1 - h * c1 * sg
        else:
            t = abs(s) ** (1 / 3)
            z0, z1, z2 = (z0 + h * (z1 - c0 * (t * t) * sg) + taylor * 0.5 * h * h * z2,
                          z1 + h * (z2 - c1 * t * sg), z2 - h * c2 * sg)
    if acceleration:
        return np.array(out), np.array(acc)
    return np.array(out)


def _sine(h, seconds=6.0):
    """q = 0.5 sin 2t sampled every h: its acceleration is within 2 rad/s^2, its jerk
    within 4 rad/s^3."""
    t = np.arange(int(round(seconds / h))) * h
    return 0.5 * np.sin(2.0 * t), np.cos(2.0 * t)


def _levant_sensor(order, L):
    return Sensor(velocity="levant", velocity_lipschitz=L, velocity_order=order, joints=1)


@pytest.mark.parametrize("order,L", [(1, 4.0), (2, 8.0)])
def test_the_engines_levant_is_its_equations(order, L):
    h = 1e-3
    q, qd = _sine(h, 2.0)
    _, v = _sense_series(_levant_sensor(order, L), q, qd, h)
    np.testing.assert_allclose(v, _levant(q, qd[0], h, L, order), rtol=1e-12, atol=1e-14)


def test_the_second_order_gives_its_acceleration_to_the_law():
    """``qddm`` (the law's ``c.qdd``) is the differentiator's ``z2`` at each sample, as the
    equations written out here give it, and 0 from the first order and the other sensors;
    on exact samples of a signal whose jerk is within L its error after convergence is
    O(h) (Levant 2003: the i-th derivative's error is of order L h^(n - i + 1), here n =
    2, i = 2): halving h halves it."""
    h, L = 1e-3, 8.0
    q, qd = _sine(h, 2.0)
    _, _, a = _sense_series(_levant_sensor(2, L), q, qd, h, acceleration=True)
    np.testing.assert_allclose(a, _levant(q, qd[0], h, L, 2, acceleration=True)[1],
                               rtol=1e-12, atol=1e-14)
    for sen in (_levant_sensor(1, 4.0), Sensor(velocity="difference", joints=1),
                Sensor(encoder_counts=2 ** 18, joints=1)):
        assert not _sense_series(sen, q, qd, h, acceleration=True)[2].any()
    errs = []
    for h in (2e-3, 1e-3, 5e-4):
        t = np.arange(int(round(6.0 / h))) * h
        q, qd = 0.5 * np.sin(2.0 * t), np.cos(2.0 * t)
        keep = slice(int(2.0 / h), None)
        _, _, a = _sense_series(_levant_sensor(2, L), q, qd, h, acceleration=True)
        errs.append(np.abs(a[keep] + 2.0 * np.sin(2.0 * t[keep])).max())
    np.testing.assert_allclose(np.array(errs[:-1]) / np.array(errs[1:]), 2.0, rtol=0.15)
    assert errs[-1] < 0.05


@pytest.mark.parametrize("order,expected", [(1, 2.0), (2, 4.0)])
def test_levants_sampled_accuracy_is_of_order_h_to_the_order(order, expected):
    """Exact samples of a signal whose derivative of order ``order + 1`` is within L: after
    convergence the velocity error is O(h^order) (Levant 2003; Livne & Levant 2014), so
    halving h divides it by 2 (first order) or 4 (second); without the Taylor term the
    second order's falls back to O(h) (the broken variant)."""
    L = 4.0 * order
    errs, broken = [], []
    for h in (2e-3, 1e-3, 5e-4):
        q, qd = _sine(h)
        keep = slice(int(2.0 / h), None)
        _, v = _sense_series(_levant_sensor(order, L), q, qd, h)
        errs.append(np.abs(v[keep] - qd[keep]).max())
        broken.append(np.abs(_levant(q, qd[0], h, L, order, taylor=False)[keep]
                             - qd[keep]).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    np.testing.assert_allclose(ratios, expected, rtol=0.1)
    if order == 2:
        assert np.all(np.array(broken[:-1]) / np.array(broken[1:]) < 2.5)
        assert broken[-1] > 20 * errs[-1]


def test_levants_error_grows_with_the_noise_as_its_theory_and_the_differences_linearly():
    """Bounded noise eps on the position: the difference's velocity error grows as eps /
    h (exponent 1), the first-order differentiator's as eps^(1/2), the second order's as
    eps^(2/3) (Levant 1998, 2003); measured as the slope of log(max error) over log eps
    for eps = 1e-3 .. 1e-1 rad (the maximum over one noise sequence approaches the
    worst case from below: the slopes run a little under the theory's)."""
    h = 1e-3
    q, qd = _sine(h)
    u = np.random.default_rng(0).uniform(-1.0, 1.0, q.size)
    eps = np.array([1e-3, 1e-2, 1e-1])

    def slope(sen):
        err = [np.abs(_sense_series(sen, q, qd, h, e * u)[1][2000:] - qd[2000:]).max()
               for e in eps]
        return np.polyfit(np.log(eps), np.log(err), 1)[0]
    assert 0.95 < slope(Sensor(velocity="difference", joints=1)) < 1.05
    assert 0.35 < slope(_levant_sensor(1, 4.0)) < 0.55
    assert 0.5 < slope(_levant_sensor(2, 8.0)) < 0.72


@dataclass(frozen=True)
class _Probe(SMC):
    """SMC that also records the velocity and the acceleration it is given (diagnostics
    ``v``, ``a``)."""

    law_n = staticmethod(_probe_law)
    diagnostics: ClassVar = (("S", "n"), ("V", 1), ("eta", "n"), ("v", "n"), ("a", "n"))


def test_levant_on_the_shipped_encoder_estimates_the_velocity_better_than_the_difference():
    """In the loop (the paper's PUMA under SMC, a step, 18-bit encoders, one sample of
    delay): the second-order differentiator (L = 300 rad/s^3) gives the velocity with a
    fifth to two thirds of the difference's rms error (measured: 0.24, 0.19, 0.63), and a
    smaller largest error than the difference filtered at 20 Hz."""
    from ltsmc.plant.references import Step

    def error(**sensor):
        sen = Sensor(encoder_counts=2 ** 18, delay=1, **sensor)
        tr = simulate(_Probe(), Step(final=(1.0, 0.5, 0.5), time=0.5), duration=3.0,
                      sensor=sen, metrics=False)
        return tr.diagnostics["v"][0] - tr.qd[0]
    lev = error(velocity="levant", velocity_lipschitz=300.0, velocity_order=2)
    diff = error(velocity="difference")
    low = error(velocity="difference", velocity_cutoff=20.0)

    def rms(e):
        return np.sqrt((e ** 2).mean(0))
    assert np.all(rms(lev) < 0.7 * rms(diff)), (rms(lev), rms(diff))
    assert np.all(np.abs(lev).max(0) < np.abs(low).max(0))


# both orders run on the default suite's arms (the differentiator is per joint); the 6- and
# 7-joint arms compile a probe law each for it alone: -m slow
@pytest.mark.parametrize("arm", ["puma", "planar-2", pytest.param("puma560-6", marks=pytest.mark.slow),
                                 pytest.param("panda", marks=pytest.mark.slow)])
def test_both_engines_agree_with_levants_differentiator(arm):
    from ltsmc.plant.references import Step
    from ltsmc.arms import load
    order = 2 if arm in ("puma", "puma560-6") else 1
    if arm == "puma":
        plant, ctrl, ref = None, _Probe(), Step(final=0.5, time=0.1)
    else:
        plant = load(arm)
        ctrl = _Probe(model=plant)
        lo, hi = np.array([link.qlim for link in plant.description.links]).T
        mid = (lo + hi) / 2
        ref = Step(initial=tuple(mid), final=tuple(mid + 0.1), time=0.1, joints=plant.n)
    sen = Sensor(encoder_counts=2 ** 18, velocity="levant", velocity_lipschitz=50.0 * order,
                 velocity_order=order, velocity_cutoff=100.0, joints=ctrl.n)
    runs = [simulate(ctrl, ref, None, plant, sensor=sen, engine_name=e, duration=0.3,
                     batch=2, metrics=False) for e in ("reference", "fast")]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
    # the law's c.qdd: the second order's estimate, the same bits in both engines
    np.testing.assert_array_equal(runs[0].diagnostics["a"], runs[1].diagnostics["a"])
    assert runs[1].diagnostics["a"].any() == (order == 2)
    assert runs[1].info["sensor"]["velocity_order"] == order


@pytest.mark.parametrize("arm", ["puma", "planar-2"])
def test_both_engines_agree_with_every_stage_on(arm):
    from ltsmc.plant.references import Step
    sen = Sensor(encoder_counts=2 ** 14, velocity="difference", velocity_cutoff=80.0,
                 delay=2, joints=3 if arm == "puma" else 2)
    meas = MeasurementNoise(q_std=1e-4, qd_std=0.0, joints=sen.joints)
    if arm == "puma":
        kw = dict(actuator=Actuator(torque_limit="puma560", speed_limit="puma560"))
        ctrl, plant, ref = SMC(switching="sign"), None, Step(final=0.5, time=0.1)
    else:
        from ltsmc.arms import load
        plant = load("planar-2")
        ctrl = SMC(model=plant, switching="sign", K=[5.0, 2.0], lam=[5.0, 5.0])
        ref = Step(final=[0.5, 0.3], time=0.1, joints=2)
        kw = dict(actuator=Actuator(torque_limit=[30.0, 10.0], speed_limit=[2.0, 3.0],
                                    joints=2))
    runs = [simulate(ctrl, ref, None, plant, sensor=sen, measurement=meas, engine_name=e,
                     duration=0.5, batch=2, **kw) for e in ("reference", "fast")]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
    for f in ("tv_per_s", "peak_speed", "itae", "saturation_fraction"):
        np.testing.assert_allclose(getattr(runs[1].metrics, f), getattr(runs[0].metrics, f),
                                   rtol=1e-9, err_msg=f)
    assert runs[1].info["sensor"]["delay"] == 2


def test_no_sensor_stage_changes_nothing():
    a = simulate(SMC(), sensor=Sensor(), **KW)
    b = simulate(SMC(), **KW)
    np.testing.assert_array_equal(a.q, b.q)


def test_a_delay_makes_a_sign_law_chatter_more():
    """Property: one sample between measuring and applying widens a sign-SMC's chattering
    band (the peak-to-peak of S while sliding, over the last second) on every joint, by
    more than 2x (measured: 3-4x), and slows its switching (the limit cycle lengthens):
    so the torque's total variation per second *falls* although the arm chatters more, a
    reason TV per second is not the whole story (docs/tuning.md)."""
    from ltsmc.plant.references import Step
    ctrl, ref = SMC(switching="sign", lam=[5.0, 5.0, 5.0]), Step(final=0.1)
    runs = [simulate(ctrl, ref, sensor=Sensor(delay=d), duration=3.0) for d in (0, 1)]
    band = [np.ptp(tr.diagnostics["S"][0, -1000:], axis=0) for tr in runs]
    assert np.all(band[1] > 2.0 * band[0]), band
    rate = [tr.metrics.switch_rate[0] for tr in runs]
    assert np.all(rate[1] < 0.5 * rate[0]), rate
    assert np.all(runs[1].metrics.tv_per_s[0] < runs[0].metrics.tv_per_s[0])


def test_the_speed_limit_bounds_the_waist_on_a_fast_step():
    """A high-gain SMC throws the waist at its target (6.5 rad/s within the torque
    limit); under the torque-speed line it stays at the speed limit (within the speed one
    held sample adds: the torque is set at t_k), and it still gets there."""
    from ltsmc.plant.references import Step
    ctrl = SMC(gain_units="acceleration", K=[200.0] * 3, lam=[10.0] * 3, phi=[0.5] * 3)
    ref = Step(final=[1.5, 0.0, 0.0])
    vlim = 2.0
    free = simulate(ctrl, ref, actuator=Actuator(torque_limit=PUMA560_PEAK_TORQUE),
                    duration=3.0).metrics
    capped = simulate(ctrl, ref, actuator=Actuator(torque_limit=PUMA560_PEAK_TORQUE,
                                                   speed_limit=[vlim, 10.0, 10.0]),
                      duration=3.0).metrics
    assert free.peak_speed[0, 0] > 3 * vlim
    assert vlim * 0.99 < capped.peak_speed[0, 0] <= vlim * (1 + 1e-3)
    assert capped.rise_time[0, 0] > 2 * free.rise_time[0, 0]      # slower, and it rises


@pytest.mark.parametrize("table,key", [
    ({"encoder_counts": 0}, "sensor.encoder_counts"),
    ({"encoder_counts": 100.5}, "sensor.encoder_counts"),
    ({"velocity": "kalman"}, "sensor.velocity"),
    ({"velocity_cutoff": -1}, "sensor.velocity_cutoff"),
    ({"delay": 1.5}, "sensor.delay"),
    ({"delay": -1}, "sensor.delay"),
    ({"delay": float("nan")}, "sensor.delay"),
    ({"lag": 1}, "sensor.lag"),
    ({"velocity": "levant"}, "sensor.velocity_lipschitz"),
    ({"velocity": "levant", "velocity_lipschitz": 0.0}, "sensor.velocity_lipschitz"),
    ({"velocity": "levant", "velocity_lipschitz": 5.0, "velocity_order": 3},
     "sensor.velocity_order"),
    ({"velocity_lipschitz": 5.0}, "sensor.velocity_lipschitz"),
])
def test_bad_sensor_keys_name_the_key(table, key):
    with pytest.raises(ParameterError) as err:
        parse_scenario({"sensor": table})
    assert err.value.key == key


def test_a_differenced_velocity_takes_no_velocity_noise():
    with pytest.raises(ParameterError, match="measurement.qd_std"):
        parse_scenario({"sensor": {"velocity": "difference"},
                        "measurement": {"type": "white", "q_std": 1e-4, "qd_std": 1e-3}})


def test_a_speed_limit_needs_a_torque_limit():
    with pytest.raises(ParameterError, match="actuator.speed_limit"):
        parse_scenario({"actuator": {"speed_limit": 5.0}})


def test_scenario_keys_reach_the_run():
    sc = parse_scenario({"simulation": {"duration": 1.0},
                         "sensor": {"encoder_counts": 4096, "delay": 1},
                         "actuator": {"torque_limit": "arm", "speed_limit": "arm"}})
    assert sc.sensor.delay == 1 and sc.actuator.speed_limit == (8.0, 10.0, 10.0)
    assert sc.resolved["sensor"]["encoder_counts"] == [4096] * 3
    again = parse_scenario(sc.resolved)
    assert again.sensor == sc.sensor
    tr = sc.run()
    assert tr.info["sensor"]["delay"] == 1
    assert tr.info["actuator"]["speed_limit"] == [8.0, 10.0, 10.0]


def test_the_cli_refuses_a_bad_sensor_key_with_exit_2(tmp_path):
    import subprocess
    import sys
    f = tmp_path / "bad.toml"
    f.write_text('[simulation]\nduration = 1.0\n[sensor]\ndelay = 2.5\n')
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "run", str(f), "--out",
                          str(tmp_path / "o")], capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip() == ("error: sensor.delay: must be a whole number of samples, "
                                  "0 to 1000 (got 2.5)")
