"""Friction that sticks (``[robot.friction] model = "lugre" | "stribeck"``;
ltsmc.plant.friction.StickFriction) against the LuGre paper's equations.

Canudas de Wit, Olsson, Astrom & Lischinsky, "A new model for control of systems with
friction", IEEE TAC 40(3), 1995: ``dz/dt = v - sigma0 |v| z / g(v)``, ``F = sigma0 z +
sigma1 dz/dt + sigma2 v``, ``g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2)``, with the paper's
own parameters (its stick-slip example: a unit mass, sigma0 = 1e5, sigma1 = sqrt(1e5),
sigma2 = 0.4, Fc = 1, Fs = 1.5, vs = 0.001, pulled through a spring k = 2 at 0.1 per s),
here on one joint of unit inertia.  Each run is checked against an independent solution
of those equations (scipy's LSODA at rtol 1e-10, the torque held over each 1 ms sample
as the engine holds it); pre-sliding, breakaway at the static level and the stick-slip
cycle are then read off the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from numba.extending import register_jitable
from scipy.integrate import odeint

from ltsmc import arms
from ltsmc.controllers import SMC, Controller
from ltsmc.engine.run import simulate
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.plant.friction import StickFriction
from ltsmc.plant.references import Step
from ltsmc.scenarios.scenario import parse_scenario
from ltsmc.util.validation import ParameterError

from conftest import ONE_LINK

PAPER = dict(coulomb=1.0, static=1.5, stribeck_velocity=1e-3, viscous=0.4, sigma0=1e5,
             sigma1=1e5 ** 0.5)
LUGRE = StickFriction("lugre", joints=1, **PAPER)
DT = 1e-3
SUBSTEPS = 16      # the bristles' sliding rate sigma0 |v| / g up to 3.7e4 1/s: h = 62.5 us


@pytest.fixture(scope="module")
def unit_arm(tmp_path_factory):
    """One joint of inertia 1 kg m^2 about a vertical axis (the paper's unit mass)."""
    path = tmp_path_factory.mktemp("arm") / "unit.toml"
    path.write_text(ONE_LINK.replace('name = "one-link"', 'name = "unit-link"').replace(
        "inertia = [0.01, 0.05, 0.05", "inertia = [0.01, 0.875, 0.875"))
    arm = arms.load(str(path))
    assert arm.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(1.0)
    return arm


@register_jitable(error_model="numpy")
def _pull_law(c, g, m, d, lanes):
    for i in range(c.n):
        for l in lanes:
            t = c.st[i, l]
            c.tau[i, l] = g.T0[i, l] + g.r[i, l] * t + g.k[i, l] * (g.v[i, l] * t - c.q[i, l])
            c.sn[i, l] = t + c.dt


@dataclass(frozen=True)
class Pull(Controller):
    """``tau = T0 + r t + k (v t - q)``: a constant torque, a ramp, and a spring pulled at
    the speed ``v`` (an integral law on the velocity: ``k (v t - q) = k int (v - q') dt``)."""

    T0: tuple = (0.0,)
    r: tuple = (0.0,)
    k: tuple = (0.0,)
    v: tuple = (0.0,)
    model: object = None

    gains: ClassVar = (("T0", "n"), ("r", "n"), ("k", "n"), ("v", "n"))
    state_size: ClassVar = "n"
    law_n = staticmethod(_pull_law)


def _paper(t, x, tau):
    """The LuGre paper's unit mass (eqs. 1-4), state (q, v, z)."""
    q, v, z = x
    g = PAPER["coulomb"] + (PAPER["static"] - PAPER["coulomb"]) * math.exp(
        -(v / PAPER["stribeck_velocity"]) ** 2)
    zd = v - PAPER["sigma0"] * abs(v) * z / g
    F = PAPER["sigma0"] * z + PAPER["sigma1"] * zd + PAPER["viscous"] * v
    return [v, tau - F, zd]


def _independent(law, duration: float) -> np.ndarray:
    """(q, v) at every sample of the paper's equations under ``law(t, q)`` held per
    sample, by ODEPACK's LSODA (``odeint``: scipy's ``solve_ivp(method="LSODA")`` is the
    same solver behind three times the overhead per call, one call per sample)."""
    x = np.zeros(3)
    out = [x[:2].copy()]
    for k in range(int(round(duration / DT))):
        t = k * DT
        x = odeint(_paper, x, (t, t + DT), args=(law(t, x[0]),), rtol=1e-10, atol=1e-14,
                   tfirst=True)[-1]
        out.append(x[:2].copy())
    return np.array(out)


def _same(a, b) -> None:
    """The two engines' runs equal to the last bits of ``exp`` and ``tanh``: numba calls
    libm's, numpy its own (SIMD on some machines), so they agree to rounding, not always
    bit for bit (as for the smooth friction, tests/test_friction.py)."""
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)


def _run(arm, duration, engine="fast", friction=LUGRE, substeps=SUBSTEPS, **gains):
    law = Pull(model=arm, **{k: (float(v),) for k, v in gains.items()})
    tr = simulate(law, Step(final=[0.0], joints=1), None, arm, friction=friction,
                  duration=duration, batch=1, engine_name=engine, metrics=False,
                  substeps=substeps)
    return tr.q[0, :, 0], tr.qd[0, :, 0], tr


# ------------------------------------------------------------------ the paper's three
def test_presliding_a_small_torque_stretches_the_bristles_and_stops(unit_arm):
    """0.5 N m, half the Coulomb level, from rest: the joint moves by the bristles'
    deflection, of the order of T / sigma0 = 5e-6 rad (the static balance sigma0 z = T;
    the joint's own displacement is larger by the bristles' slip, ``dz/dq = 1 - sigma0 z /
    g``), and stops there: no sliding.  Both engines agree (to rounding), and the paper's
    equations the same trajectory to 1e-10 rad."""
    q, v, tr = _run(unit_arm, 0.3, T0=0.5)
    q_ref, v_ref, _ = _run(unit_arm, 0.3, engine="reference", T0=0.5)
    _same(q, q_ref)
    _same(v, v_ref)
    X = _independent(lambda t, q: 0.5, 0.3)
    assert np.abs(q - X[:, 0]).max() < 1e-10
    z_ss = 0.5 / PAPER["sigma0"]
    assert z_ss < q[-1] < 2.0 * z_ss                 # measured 7.3e-6 rad
    assert abs(v[-1]) < 1e-9 and np.abs(v[-50:]).max() < 1e-6
    assert tr.info["friction"]["model"] == "lugre"


def test_the_breakaway_comes_at_the_static_level(unit_arm):
    """A torque ramp of 0.5 N m/s from rest: the joint holds (pre-sliding) until the
    torque nears Fs = 1.5 N m, well above the Coulomb level 1, and then breaks away
    (its speed passes the Stribeck velocity); the paper's equations break at the same
    sample.  Measured: 1.4765 N m, 98.4 % of Fs (a slow ramp breaks away just below
    Fs: the bristles yield as they near g / sigma0)."""
    q, v, _ = _run(unit_arm, 3.5, r=0.5)
    X = _independent(lambda t, q: 0.5 * t, 3.5)
    assert np.abs(q - X[:, 0]).max() < 1e-8 and np.abs(v - X[:, 1]).max() < 1e-8
    k = int(np.argmax(v > PAPER["stribeck_velocity"]))
    assert k == int(np.argmax(X[:, 1] > PAPER["stribeck_velocity"]))
    torque = 0.5 * k * DT
    assert 0.95 * PAPER["static"] < torque <= PAPER["static"]
    assert np.abs(v[: int(0.9 * k)]).max() < 1e-4     # held until then: no creep


def test_a_spring_pulled_slowly_sticks_and_slips(unit_arm):
    """The paper's stick-slip example: a spring k = 2 pulled at 0.1 rad/s (pre-loaded by
    0.5 N m so that the first breakaway comes after 5 s, not 7.5): the joint sticks,
    breaks away near Fs, slips ahead of the spring, sticks again - a limit cycle.  The
    paper's equations give the same trajectory to 1e-6 rad; the cycles repeat with the
    same period (measured 6.364 and 6.365 s, each break at 1.4875 N m); the joint is
    stuck most of the time (60 %)."""
    dur = 18.0
    q, v, _ = _run(unit_arm, dur, T0=0.5, k=2.0, v=0.1)
    X = _independent(lambda t, q: 0.5 + 2.0 * (0.1 * t - q), dur)
    assert np.abs(q - X[:, 0]).max() < 1e-6
    stuck = np.abs(v) < PAPER["stribeck_velocity"]
    onsets = np.flatnonzero(stuck[:-1] & ~stuck[1:]) + 1
    assert onsets.size >= 3, onsets * DT
    periods = np.diff(onsets) * DT
    assert np.ptp(periods) < 0.002 * periods.mean(), periods
    force = 0.5 + 2.0 * (0.1 * onsets * DT - q[onsets])
    assert np.all(force > 0.9 * PAPER["static"]), force     # each break near the static level
    assert stuck.mean() > 0.5 and v.max() > 2.0 * 0.1      # sticks; slips faster than the pull


# ------------------------------------------------------------------ the Stribeck map
def test_the_stribeck_map_holds_below_its_peak_and_says_its_smoothing(unit_arm):
    """``model = "stribeck"``: its smoothing by default puts the stuck joint's pole at
    ``|h lambda| = 1`` (``v_e = h Fs / m``), so the map ``g(v) tanh(v / v_e) + B v`` peaks
    below Fs by as much as ``v_e`` is not small against ``vs`` (the paper's vs = 1e-3
    rad/s needs 16 substeps for a peak at 96 % of Fs; at 4 it is 81 %).  A torque between
    Fc and that peak leaves the joint creeping below the Stribeck velocity (where the
    smooth Coulomb model of the same Fc would slide), and under the ramp it breaks away
    at the map's peak, each as computed from the map itself."""
    sb = StickFriction("stribeck", joints=1, **{k: v for k, v in PAPER.items()
                                                if not k.startswith("sigma")})
    for substeps in (4, 16):
        h = DT / substeps
        v_e = h * 1.5 / 1.0
        w = np.linspace(0.0, 0.01, 200001)
        peak = ((1.0 + 0.5 * np.exp(-(w / 1e-3) ** 2)) * np.tanh(w / v_e) + 0.4 * w).max()
        q, v, tr = _run(unit_arm, 3.5, friction=sb, substeps=substeps, r=0.5)
        assert tr.info["friction"]["smoothing"] == [pytest.approx(v_e)]
        torque = 0.5 * int(np.argmax(v > PAPER["stribeck_velocity"])) * DT
        # breaks at the peak; its speed reaches vs some 30 ms later (0.5 N m/s ramp)
        assert peak - 0.005 < torque < peak + 0.03, (substeps, torque, peak)
    assert peak > 0.95 * PAPER["static"]
    q, v, _ = _run(unit_arm, 1.0, friction=sb, substeps=16, T0=1.3)
    assert 0.0 < v[-1] < PAPER["stribeck_velocity"] and q[-1] < 1e-3


# ------------------------------------------------------------- both engines, every plant
def test_both_engines_agree_with_friction_that_sticks_on_every_plant():
    """The explicit PUMA under SMC and noise with the Stribeck map, and the elastic
    planar-2 (a motor envelope, a motor-side encoder, a delay) with LuGre on its motors:
    the compiled engine gives numpy's numbers (to the rounding of exp and tanh), and the
    friction changes the run."""
    from test_elastic import _elastic_case
    sb = StickFriction("stribeck", coulomb=[5.0, 8.0, 3.0], static=[8.0, 12.0, 5.0],
                       stribeck_velocity=0.05, viscous=[2.0, 4.0, 1.0])
    kw = dict(controller=SMC(K=(50.0, 50.0, 50.0)), duration=0.5, batch=2, seed=3,
              disturbance=BandLimitedWhiteNoise(rms=2.0), friction=sb)
    runs = [simulate(engine_name=e, **kw) for e in ("reference", "fast")]
    _same(runs[0].q, runs[1].q)
    assert np.abs(runs[1].q - simulate(**{**kw, "friction": None}).q).max() > 1e-4
    lg = StickFriction("lugre", coulomb=0.5, static=0.8, stribeck_velocity=0.05,
                       viscous=0.1, sigma0=1e3, sigma1=7.0, joints=2)
    kw = {**_elastic_case("planar-2"), "friction": lg}
    runs = [simulate(engine_name=e, **kw) for e in ("reference", "fast")]
    _same(runs[0].q, runs[1].q)
    _same(runs[0].tau, runs[1].tau)
    assert np.abs(runs[1].q - simulate(**{**kw, "friction": None}).q).max() > 1e-4


# ------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("kw,key", [
    (dict(model="lugre", coulomb=1.0, static=1.5), "robot.friction.sigma0"),
    (dict(model="lugre", coulomb=0.0, sigma0=1e4), "robot.friction.coulomb"),
    (dict(model="stribeck", coulomb=1.0, static=0.5), "robot.friction.static"),
    (dict(model="stribeck", coulomb=1.0, stribeck_velocity=0.0),
     "robot.friction.stribeck_velocity"),
    (dict(model="stribeck", coulomb=1.0, sigma0=1e4), "robot.friction.sigma0"),
    (dict(model="lugre", coulomb=1.0, sigma0=1e4, smoothing=0.01), "robot.friction.smoothing"),
    (dict(model="coulomb", coulomb=1.0), "robot.friction.model"),
])
def test_a_bad_friction_names_its_field(kw, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        StickFriction(joints=1, **kw)


def test_a_scenario_declares_it_on_an_arm_and_the_smooth_model_stays_the_pumas():
    sc = parse_scenario({"robot": {"arm": "planar-2", "friction": {
        "model": "lugre", "coulomb": [1.0, 0.5], "static": [1.5, 0.8], "sigma0": 1e4,
        "sigma1": 50.0}}, "reference": {"type": "step", "final": [0.1, 0.1]}})
    assert isinstance(sc.friction, StickFriction) and sc.friction.sigma0 == (1e4, 1e4)
    with pytest.raises(ParameterError, match="robot.friction"):
        parse_scenario({"robot": {"arm": "planar-2", "friction": {"coulomb": 1.0}},
                        "reference": {"type": "step", "final": [0.1, 0.1]}})
    with pytest.raises(ParameterError, match=r"robot\.friction"):
        parse_scenario({"robot": {"arm": "planar-2", "friction": {
            "model": "stribeck", "coulomb": 1.0, "sigma1": 3.0}},
            "reference": {"type": "step", "final": [0.1, 0.1]}})


def test_stiff_bristles_or_a_sharp_map_name_what_the_integrator_needs(unit_arm):
    """Bristles whose pre-sliding mode lies beyond the RK4 at the step are refused,
    naming the substeps; so is a Stribeck smoothing sharper than the step allows."""
    stiff = StickFriction("lugre", joints=1, **{**PAPER, "sigma0": 1e11, "sigma1": 0.0})
    with pytest.raises(ParameterError, match=r"simulation\.substeps.*substeps >= \d+"):
        _run(unit_arm, 0.01, friction=stiff, T0=0.5)
    sharp = StickFriction("stribeck", joints=1, coulomb=1.0, static=1.5, smoothing=1e-6)
    with pytest.raises(ParameterError, match=r"robot\.friction\.smoothing"):
        _run(unit_arm, 0.01, friction=sharp, T0=0.5)
    with pytest.raises(ParameterError, match="fused"):
        _run(unit_arm, 0.01, engine="fused", T0=0.5)
