"""The drive as a DC motor (``[actuator] no_load_speed``, ``stall_torque``;
ltsmc.plant.actuators): its envelope against the motor's equations, a joint at full command
against the closed-form speed of a motor with back-EMF, the braking beyond the no-load
speed, and both engines equal.  The broken variant of each property, the torque-speed line
held over the sample (``speed_limit``), is run beside it and must fail it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from numba.extending import register_jitable

from ltsmc import arms
from ltsmc.controllers import Controller
from ltsmc.engine.run import simulate
from ltsmc.engine.stages import ENV, envelope, envelope_clip
from ltsmc.plant.actuators import ENVELOPE, Actuator
from ltsmc.plant.references import Step
from ltsmc.scenarios.scenario import parse_scenario
from ltsmc.util.validation import ParameterError

M1 = 0.175          # the one-link arm's inertia about its joint (kg m^2): conftest.py


@register_jitable(error_model="numpy")
def _hold_law(c, g, m, d, lanes):
    for i in range(c.n):
        for l in lanes:
            c.tau[i, l] = g.T[i, l]


@dataclass(frozen=True)
class Hold(Controller):
    """A constant command ``T`` (N m) per joint: the drive at full command."""

    T: tuple = (50.0,)
    model: object = None

    gains: ClassVar = (("T", "n"),)
    law_n = staticmethod(_hold_law)


class Constant:
    """A constant disturbance torque ``value`` (N m) on every joint."""

    def __init__(self, value: float) -> None:
        self.value = value

    def sample_time(self, control_dt: float) -> float:
        return control_dt

    def values(self, rng, n, hold, joints=3):
        return np.full((n, joints), self.value)


# --------------------------------------------------------------- the envelope itself
def test_the_envelope_is_the_motor_circuit():
    """Peak 10 N m, stall 20 N m, no-load speed 4 rad/s: the bounds at speed w are
    -20 - 5 w and 20 - 5 w (T_s / w0 = 5 N m s/rad), so the peak holds flat up to 2 rad/s,
    the motoring torque is 0 at 4, braking beyond (at a zero command too), and beyond
    w0 (1 + peak / T_s) = 6 rad/s the back-EMF forces a braking torque past the peak."""
    act = Actuator(torque_limit=10.0, stall_torque=20.0, no_load_speed=4.0, joints=1)
    assert act.mode() & ENVELOPE
    fr = np.concatenate([np.zeros(ENV), act.envelope()])
    assert fr[ENV:].tolist() == [20.0, 5.0]
    for w, t, want in [(0.0, 10.0, 10.0), (2.0, 10.0, 10.0), (3.0, 10.0, 5.0),
                       (4.0, 10.0, 0.0), (5.0, 0.0, -5.0), (5.0, -10.0, -10.0),
                       (-5.0, 0.0, 5.0), (9.0, -10.0, -25.0), (-9.0, 10.0, 25.0),
                       (1.0, 3.0, 3.0), (-3.0, -10.0, -5.0)]:
        assert envelope_clip(fr, 1, 0, t, w) == want, (w, t)
    # where it does not bind it returns the drive's output exactly
    t = np.random.default_rng(1).uniform(-10.0, 10.0, 1000)
    ok = np.abs(t) <= 20.0 - 5.0 * 1.5
    assert np.array_equal(envelope_clip(fr, 1, 0, t, 1.5)[ok], t[ok])


def test_the_envelope_reports_its_cut_and_joints_without_one_pass():
    """The sample's stage: the torque let through, and the side it cut in ``SAT``
    (kept where it did not cut); a joint without a no-load speed is never bound."""
    act = Actuator(torque_limit=[10.0, 10.0], no_load_speed=[4.0, float("inf")], joints=2)
    fr = np.concatenate([np.zeros(ENV), act.envelope()])
    ta = np.array([[10.0, 10.0, -10.0], [10.0, 10.0, 10.0]])
    W = np.array([[0.0, 2.0, 5.0], [1e6, -1e6, 0.0]])
    EA, SAT = np.zeros((2, 3)), np.full((2, 3), 7.0)
    for l in range(3):
        envelope(fr, ta, W, EA, SAT, 2, l)
    assert EA.tolist() == [[10.0, 5.0, -10.0], [10.0, 10.0, 10.0]]
    assert SAT.tolist() == [[7.0, 1.0, 7.0], [7.0, 7.0, 7.0]]


@pytest.mark.parametrize("kw,key", [
    (dict(no_load_speed=4.0), "actuator.no_load_speed"),                 # no peak
    (dict(torque_limit=5.0, stall_torque=8.0), "actuator.stall_torque"),  # no w0
    (dict(torque_limit=5.0, no_load_speed=4.0, speed_limit=3.0), "actuator.no_load_speed"),
    (dict(torque_limit=5.0, no_load_speed=-1.0), "actuator.no_load_speed"),
    (dict(torque_limit=5.0, no_load_speed=4.0, stall_torque=0.0), "actuator.stall_torque"),
])
def test_a_bad_envelope_names_its_field(kw, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        Actuator(joints=1, **kw)


def test_a_scenario_declares_the_envelope_from_the_arm_file():
    sc = parse_scenario({"robot": {"arm": "panda"}, "controller": {"type": "smc"},
                         "reference": {"type": "step", "final": [0.1] * 7},
                         "actuator": {"torque_limit": "arm", "no_load_speed": "arm",
                                      "stall_torque": 200.0}})
    assert sc.actuator.no_load_speed == (2.175,) * 4 + (2.61,) * 3
    assert sc.actuator.stall_torque == (200.0,) * 7


# ------------------------------------------------------ a joint at full command
def _full_command(one_link, disturbance=0.0, engine="reference", **act):
    return simulate(Hold(model=one_link), Step(final=[0.0], joints=1),
                    Constant(disturbance) if disturbance else None, one_link,
                    actuator=Actuator(joints=1, **act), duration=1.0, batch=1,
                    engine_name=engine, metrics=False)


def test_at_full_command_the_joint_settles_at_its_no_load_speed(one_link):
    """M w' = T_s (1 - w / w0) from rest: w(t) = w0 (1 - exp(-t T_s / (M w0))), a time
    constant of 70 ms here; the engine's RK4 evaluates the envelope at each stage's speed,
    so it follows the closed form to the integrator's order (not to a sample's)."""
    tr = _full_command(one_link, torque_limit=10.0, no_load_speed=4.0)
    t, w = tr.t, tr.qd[0, :, 0]
    exact = 4.0 * (1.0 - np.exp(-t * 10.0 / (M1 * 4.0)))
    np.testing.assert_allclose(w, exact, rtol=0, atol=1e-9)
    assert abs(w[-1] - 4.0) < 1e-5
    # the recorded torque is the envelope's at t_k: T_s (1 - w / w0)
    np.testing.assert_allclose(tr.tau[0, :, 0], 10.0 * (1.0 - w / 4.0), atol=1e-12)
    # the broken variant, the line held over the sample: a sample behind the closed form
    held = _full_command(one_link, torque_limit=10.0, speed_limit=4.0).qd[0, :, 0]
    assert np.abs(held - exact).max() > 1e-3


def test_pushed_past_its_no_load_speed_the_motor_brakes(one_link):
    """A constant 5 N m pushing with the full command: the speed settles where the
    back-EMF's braking balances it, w0 (1 + d / T_s) = 6 rad/s, the motor's torque -5 N m
    (a brake, though the command is +50 N m).  The torque-speed line, which only cuts the
    motoring torque, lets the push accelerate the joint without bound."""
    tr = _full_command(one_link, 5.0, torque_limit=10.0, no_load_speed=4.0)
    w = tr.qd[0, :, 0]
    np.testing.assert_allclose(w, 6.0 * (1.0 - np.exp(-tr.t * 10.0 / (M1 * 4.0))),
                               atol=1e-9)
    assert tr.tau[0, -1, 0] == pytest.approx(-5.0, abs=1e-4)
    line = _full_command(one_link, 5.0, torque_limit=10.0, speed_limit=4.0).qd[0, :, 0]
    assert line[-1] > 20.0


@pytest.mark.parametrize("arm_name", ["planar-2"])
def test_both_engines_agree_with_the_envelope_bound(arm_name):
    """A high-gain SMC step on a 2-link arm under a motor envelope: the same bits in the
    compiled engine as in numpy; the joints stay below their no-load speeds, which the
    peak torque alone lets them pass."""
    from ltsmc.controllers import SMC
    from ltsmc.plant.sensors import Sensor
    arm = arms.load(arm_name)
    ctrl = SMC(model=arm, gain_units="acceleration", K=[200.0] * 2, lam=[10.0] * 2,
               phi=[0.5] * 2)
    act = Actuator(torque_limit=[30.0, 10.0], stall_torque=[45.0, 12.0],
                   no_load_speed=[2.0, 3.0], joints=2)
    step = Step(final=[1.5, -1.0], time=0.1, joints=2)
    runs = [simulate(ctrl, step, None, arm, actuator=act,
                     sensor=Sensor(delay=1, joints=2), duration=0.6, batch=2,
                     engine_name=e) for e in ("reference", "fast")]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
    for f in ("tv_per_s", "peak_speed", "itae", "saturation_fraction"):
        np.testing.assert_allclose(getattr(runs[1].metrics, f), getattr(runs[0].metrics, f),
                                   rtol=1e-9, err_msg=f)
    peak = runs[1].metrics.peak_speed[0]
    assert np.all(peak < np.array([2.0, 3.0])), peak
    free = simulate(ctrl, step, None, arm,
                    actuator=Actuator(torque_limit=[30.0, 10.0], joints=2),
                    sensor=Sensor(delay=1, joints=2), duration=0.6, batch=2)
    assert np.any(free.metrics.peak_speed[0] > np.array([2.0, 3.0])), \
        free.metrics.peak_speed[0]
    assert runs[1].info["actuator"]["no_load_speed"] == [2.0, 3.0]


def test_the_panda_under_frankas_speeds_on_the_benchmarks_quintic():
    """The benchmark's Panda problem (``panda-real-quintic``: SMC, Franka's peaks and
    1000 N m/s torque rate, noise) with the motor envelope at Franka's published speeds
    (2.175 / 2.61 rad/s) in place of the torque-speed line, 8 seeds.  Without the rate
    limit no joint reaches its no-load speed (measured: at most 0.92 w0, joint 3).  With
    it the command reverses at most 1 N m a sample, and past w0 the back-EMF brakes only
    with T_s (w / w0 - 1): the wrist runs past w0 by an amount that falls as the stall
    torque T_s grows (measured 12 % with T_s = the peak, the default; 4.3 % with 5x), the
    drive's physics, not the integrator's step."""
    import copy

    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    base = load_scenario(shipped_scenario_path("panda-real-quintic")).resolved

    def peak_ratio(**act):
        d = copy.deepcopy(base)
        d["actuator"] = {"torque_limit": "arm", "no_load_speed": "arm", **act}
        sc = parse_scenario(d)
        m = sc.run_metrics(runs=list(range(8)))
        return (m.peak_speed / np.array(sc.actuator.no_load_speed)).max()
    with pytest.warns(UserWarning, match="joint 7"):     # the wrist's layer is crossed
        free = peak_ratio()
    assert free < 1.0
    weak = peak_ratio(rate_limit=1000.0)
    strong = peak_ratio(rate_limit=1000.0, stall_torque=[435.0] * 4 + [60.0] * 3)
    assert weak > 1.05 and 1.0 < strong and strong - 1.0 < 0.5 * (weak - 1.0)
