"""Elastic joints (``[robot.transmission]``, ltsmc.plant.transmission): Spong's reduced
model on the engine's own RK4 — energy kept to the integrator's order, the rigid arm as
the stiffness grows, a run that starts in equilibrium, both engines equal — and the
motor-side encoder (ltsmc.plant.sensors)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import pytest
from numba.extending import register_jitable

from ltsmc import arms
from ltsmc.arms import _rbd as R
from ltsmc.controllers import SMC, Controller
from ltsmc.engine.providers import XE_ROWS, _rk4_elastic
from ltsmc.engine.run import simulate
from ltsmc.engine.stages import ENV
from ltsmc.plant.actuators import Actuator
from ltsmc.plant.references import Step
from ltsmc.plant.sensors import Sensor
from ltsmc.plant.transmission import Transmission
from ltsmc.scenarios.scenario import parse_scenario
from ltsmc.util.validation import ParameterError

J_ROTOR = 0.1       # the test arm's armature G^2 J_m per joint (kg m^2), G = 10


@pytest.fixture(scope="module")
def geared():
    """planar-2 with a geared motor on each joint (armature 0.1 kg m^2, G = 10)."""
    d = arms.load("planar-2").description
    return arms.Arm(replace(d, links=tuple(replace(ln, armature=J_ROTOR, gear_ratio=10.0)
                                           for ln in d.links)))


@register_jitable(error_model="numpy")
def _probe_law(c, g, m, d, lanes):
    for i in range(c.n):
        for l in lanes:
            c.tau[i, l] = g.T[i, l]
            d.q[i, l] = c.q[i, l]


@dataclass(frozen=True)
class Probe(Controller):
    """A constant command ``T`` (N m) per joint, and the position the law was given
    (diagnostic ``q``)."""

    T: tuple = (0.0, 0.0)
    model: object = None

    gains: ClassVar = (("T", "n"),)
    diagnostics: ClassVar = (("q", "n"),)
    law_n = staticmethod(_probe_law)


# ------------------------------------------------------------ the plant's integrator
def _energy_error(h: float, damping: float = 0.0) -> float:
    """E(0.5 s) - E(0) of the unforced elastic planar-2 (gravity on, springs 200 / 100
    N m/rad, rotors 0.1 / 0.05 kg m^2), started off equilibrium, integrated by the
    engine's own elastic RK4 with step h (in numpy, lane by lane: numpy scalars)."""
    d = arms.load("planar-2").description
    link = arms.Arm(d)
    n, B = 2, 1
    Ks, J = np.array([200.0, 100.0]), np.array([0.1, 0.05])
    fr = np.concatenate([np.zeros(ENV), np.full(n, np.inf), np.zeros(n), Ks,
                         np.full(n, damping), J])
    pa = np.ascontiguousarray(link.params[:, None])
    q = np.array([[0.3], [0.5]])
    qd = np.zeros((n, B))
    X = np.zeros((XE_ROWS, n, B))
    X[0] = q + 0.05

    def energy():
        return float(link.energy(q.T, qd.T)[0] + 0.5 * (J * X[1, :, 0] ** 2).sum()
                     + 0.5 * (Ks * (X[0, :, 0] - q[:, 0]) ** 2).sum())

    e0 = energy()
    zero = np.zeros((n, B))
    _rk4_elastic(pa, d.mdh, n, q, qd, zero, zero, h, int(round(0.5 / h)),
                 np.zeros((11, n, B)), np.zeros((R.NW, n, B)), np.zeros((n, n, B)),
                 np.zeros((n, B)), range(B), fr, 0.0, X, 0)
    assert abs(q[0, 0] - 0.3) > 0.3           # it moved: the arm swings and the springs ring
    return energy() - e0


def test_the_unforced_elastic_arm_keeps_its_energy_to_the_integrators_order():
    """Link kinetic + rotor kinetic + gravity + spring energy of the undamped arm: its
    error falls by 2^4 or more per halving of h (measured 31.8: RK4's energy error on a
    near-harmonic mode is of order h^5); with damping the arm loses energy."""
    errs = [abs(_energy_error(h)) for h in (4e-3, 2e-3, 1e-3)]
    ratios = [a / b for a, b in zip(errs, errs[1:])]
    assert all(r > 14.0 for r in ratios), (errs, ratios)
    assert errs[-1] < 1e-7
    assert _energy_error(1e-3, damping=0.5) < -1e-2


def test_a_stiffening_transmission_tends_to_the_rigid_arm(geared):
    """SMC steps both joints of the geared planar-2 with springs K = 1e3 .. 1e6 N m/rad
    (damping ratio 0.1 of the rotor on its spring): the largest difference from the rigid
    arm (whose armature is the rotors') falls as 1/K, by 9-10x per decade (measured 9.3,
    9.8, 10.0)."""
    ctrl = SMC(model=geared, gain_units="acceleration", K=[20.0] * 2, lam=[5.0] * 2,
               phi=[2.0] * 2)
    ref = Step(final=[0.5, -0.3], joints=2, time=0.1)
    kw = dict(duration=2.0, substeps=4, metrics=False)    # the compiled engine: fast
    rigid = simulate(ctrl, ref, None, geared, **kw).q
    errs = []
    for K in (1e3, 1e4, 1e5, 1e6):
        tr = Transmission(stiffness=K, damping=0.2 * math.sqrt(K * J_ROTOR), joints=2)
        errs.append(np.abs(simulate(ctrl, ref, None, geared, transmission=tr, **kw).q
                           - rigid).max())
    ratios = [a / b for a, b in zip(errs, errs[1:])]
    assert all(8.0 < r < 12.0 for r in ratios), (errs, ratios)


def test_the_run_starts_at_rest_with_the_springs_carrying_the_arm(geared):
    """The motors start at theta = q + g(q) / K: a drive holding g(q0) keeps the elastic
    arm still (to rounding), and a motor-side encoder reads theta, not q."""
    g0 = geared.gravity_torque(np.zeros(2))
    assert np.all(np.abs(g0) > 1.0)
    tr = Transmission(stiffness=[2e3, 1e3], damping=1.0, joints=2)
    run = simulate(Probe(T=tuple(g0), model=geared), Step(final=[0.0, 0.0], joints=2), None,
                   geared, transmission=tr, sensor=Sensor(encoder_side="motor", joints=2),
                   duration=0.5, engine_name="reference", metrics=False)
    assert np.abs(run.q).max() < 1e-12 and np.abs(run.qd).max() < 1e-10
    np.testing.assert_allclose(run.diagnostics["q"][0, 0], g0 / np.array([2e3, 1e3]),
                               rtol=1e-12)
    assert run.info["transmission"]["reflected_inertia"] == [J_ROTOR, J_ROTOR]


def test_a_motor_side_encoder_resolves_counts_times_the_gear_ratio(geared):
    """2^12 counts per motor turn through G = 10: the controller's positions are
    multiples of 2 pi / (4096 * 10), not of 2 pi / 4096."""
    sen = Sensor(encoder_counts=4096, encoder_side="motor", joints=2)
    assert sen.arrays(1e-3, [10.0, -10.0])[1].tolist() == [2 * math.pi / 40960] * 2
    with pytest.raises(ParameterError, match="sensor.encoder_side"):
        sen.arrays(1e-3)
    run = simulate(Probe(T=(5.0, 1.0), model=geared), Step(final=[0.0, 0.0], joints=2),
                   None, geared, sensor=sen, duration=0.3, engine_name="reference",
                   metrics=False)
    seen = run.diagnostics["q"][0] / (2 * math.pi / 40960)
    assert np.abs(seen - np.round(seen)).max() < 1e-6
    assert np.unique(np.round(seen[:, 0])).size > 20       # it moved through many counts


def _elastic_case(name: str):
    arm = arms.load(name)
    n = arm.n
    if not all(ln.armature > 0 for ln in arm.description.links):
        arm = arms.Arm(replace(arm.description, links=tuple(
            replace(ln, armature=0.05, gear_ratio=50.0) for ln in arm.description.links)))
    from ltsmc.studies.chattering import springs_for
    q0 = np.zeros(n) if name != "panda" else np.array([0, 0, 0, -1.5, 0, 1.5, 0.0])
    tr = springs_for(arm, 20.0, q0, 0.1)             # every joint's spring alone at 20 Hz
    ref = Step(initial=q0.tolist(), final=(q0 + 0.2).tolist(), joints=n, time=0.05)
    ctrl = SMC(model=arm, gain_units="acceleration", K=[10.0] * n, lam=[5.0] * n,
               phi=[1.0] * n)
    lim = np.maximum(3.0 * np.abs(arm.gravity_torque(q0)), 5.0)
    act = Actuator(torque_limit=lim.tolist(), no_load_speed=2.0, stall_torque=(2 * lim).tolist(),
                   joints=n)
    sen = Sensor(encoder_counts=2 ** 12, encoder_side="motor", velocity="difference",
                 delay=1, joints=n)
    return dict(controller=ctrl, reference=ref, plant=arm, transmission=tr, actuator=act,
                sensor=sen, duration=0.6, batch=3, substeps=2)


@pytest.mark.parametrize("name", ["planar-2", pytest.param("puma560-6", marks=pytest.mark.slow),
                                  pytest.param("panda", marks=pytest.mark.slow)])
def test_both_engines_agree_on_an_elastic_arm(name):
    """Springs, a motor envelope, a motor-side encoder with a differenced velocity and a
    sample of delay: the compiled engine gives numpy's bits."""
    kw = _elastic_case(name)
    runs = [simulate(engine_name=e, **kw) for e in ("reference", "fast")]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
    for f in ("tv_per_s", "peak_speed", "itae"):
        np.testing.assert_allclose(getattr(runs[1].metrics, f), getattr(runs[0].metrics, f),
                                   rtol=1e-9, err_msg=f)
    assert np.ptp(runs[1].q[:, :, 0]) > 0.05          # the arm moved


# ------------------------------------------------------------------------ bad input
def test_a_scenario_declares_the_transmission_with_the_arm_files_rotors():
    sc = parse_scenario({"robot": {"arm": "puma560-6", "transmission": {"stiffness": 2e4,
                                                                         "damping": 10.0}},
                         "controller": {"type": "smc"},
                         "reference": {"type": "step", "final": [0.1] * 6}})
    G = [ln.gear_ratio for ln in sc.plant.description.links]
    assert G[0] == -62.6111 and sc.transmission.gear_ratios(sc.plant)[0] == -62.6111
    J = sc.transmission.reflected_inertia(sc.plant)
    assert J[0] == pytest.approx(62.6111 ** 2 * 200e-6)
    again = sc.replace({"simulation.duration": 1.0})        # the resolved table re-parses
    assert again.transmission == sc.transmission


@pytest.mark.parametrize("robot,key", [
    ({"transmission": {"stiffness": 1e4}}, "robot.transmission"),               # the PUMA's
    ({"arm": "planar-2", "transmission": {"damping": 1.0}}, "robot.transmission.stiffness"),
    ({"arm": "planar-2", "transmission": {"stiffness": 1e4}},
     "robot.transmission.motor_inertia"),                                  # no armature
    ({"arm": "planar-2", "transmission": {"stiffness": -1.0, "motor_inertia": 1e-3}},
     "robot.transmission.stiffness"),
    ({"arm": "planar-2", "transmission": {"stiffness": 1e4, "motor_inertia": 1e-3,
                                          "gear_ratio": 0}}, "robot.transmission.gear_ratio"),
    ({"arm": "planar-2", "transmission": {"stiffness": 1e4, "spring": 1}},
     "robot.transmission"),
])
def test_a_bad_transmission_names_its_key(robot, key):
    final = [0.1, 0.1] if "arm" in robot else [0.1] * 3
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        parse_scenario({"robot": robot, "reference": {"type": "step", "final": final}})


def test_a_spring_beyond_the_integrator_names_the_substeps_it_needs(geared):
    ctrl = SMC(model=geared)
    tr = Transmission(stiffness=1e7, joints=2)
    with pytest.raises(ParameterError, match=r"simulation\.substeps.*substeps >= \d+"):
        simulate(ctrl, Step(final=[0.1, 0.1], joints=2), None, geared, transmission=tr,
                 duration=0.1, engine_name="reference")
    with pytest.raises(ParameterError, match="engine"):
        simulate(ctrl, Step(final=[0.1, 0.1], joints=2), None, geared,
                 transmission=Transmission(stiffness=1e3, joints=2), duration=0.1,
                 engine_name="fused")
    with pytest.raises(ParameterError, match="sensor.encoder_side"):
        Sensor(encoder_side="shaft", joints=2)


# ------------------------------------------------------- where chattering comes from
def test_a_sign_law_chatters_at_the_transmissions_frequency_not_the_samples(tmp_path):
    """Sign-SMC on planar-2 with geared motors (ltsmc.studies.chattering): rigid, S
    switches at 1 / (2 dt), so halving dt doubles the frequency; behind springs of 32 and
    64 Hz the limit cycle sits among the elastic arm's modes, moves by under 5 % when dt
    halves, and doubles with the transmission frequency (four times the stiffness):
    measured 34.7 / 35.2 and 71.1 / 71.4 Hz."""
    from ltsmc.studies.chattering import chattering_study, sensitivities, write_chattering
    text = open(arms.__path__[0] + "/shipped/planar-2.toml").read().replace(
        'name = "planar-2"', 'name = "planar-2-geared"').replace(
        "inertia = [0.0, 0.083, 0.083, 0.0, 0.0, 0.0]\n",
        "inertia = [0.0, 0.083, 0.083, 0.0, 0.0, 0.0]\nmotor_inertia = 1e-3\ngear_ratio = 10.0\n")
    path = tmp_path / "planar-2-geared.toml"
    path.write_text(text)
    rows, modes = chattering_study(str(path), (32.0, 64.0), (1e-3, 5e-4), duration=2.0)
    for r in rows:
        if math.isnan(r.f_transmission):
            assert r.f_chatter == pytest.approx(0.5 / r.dt, rel=0.01), r
        else:
            m = modes[r.f_transmission]
            assert 0.9 * min(m) < r.f_chatter < 1.1 * max(m), (r, m)
    s = sensitivities(rows, 2)
    assert s["rigid_dt"] == pytest.approx(2.0, rel=0.01)
    assert s["elastic_dt"] < 0.05
    assert 1.8 < s["sqrt_k_lo"] <= s["sqrt_k_hi"] < 2.3, s
    paths = write_chattering(rows, modes, tmp_path / "out", "planar-2-geared", joints=2)
    assert "moves by x2" in paths["md"].read_text() and paths["png"].stat().st_size > 1e4
