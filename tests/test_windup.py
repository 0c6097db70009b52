"""Laws in a saturated, delayed loop: anti-windup for every integrating law (one rule,
``interface.kept``) and time-delay estimation paired with the torque the drive applied.
Each property is also run on the broken variant, which must fail it: ``anti_windup =
"none"`` and TDE's ``pairing = "command"`` (its own previous command, the published form
read literally)."""

from types import SimpleNamespace

import numpy as np
import pytest

from ltsmc.plant.actuators import Actuator
from ltsmc.controllers import TDESMC, interface as li
from ltsmc.engine.stages import actuate
from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
from ltsmc.plant.references import Step
from ltsmc.plant.sensors import Sensor
from ltsmc.engine.run import SimulationError, simulate

# ------------------------------------------------------------------------- the rule
def test_the_drive_reports_which_side_it_cut():
    """``actuate`` writes +1 where the command was cut from above (limit, torque-speed
    line, rate), -1 from below, 0 where it passed."""
    act = Actuator(torque_limit=10.0, speed_limit=4.0, joints=1)
    mode, lim, step, alpha, vmax = act.arrays(1e-3)
    for w, c, want in [(0.0, 50.0, 1.0), (0.0, -50.0, -1.0), (0.0, 3.0, 0.0),
                       (2.0, 7.0, 1.0), (2.0, 4.0, 0.0), (-2.0, -7.0, -1.0)]:
        sat = np.full((1, 1), 9.0)
        actuate(mode, np.array([[c]]), np.zeros((1, 1)), lim, step, alpha, vmax,
                np.array([[w]]), False, slice(None), sat)
        assert sat[0, 0] == want, (w, c)


def test_conditional_integration_holds_only_a_step_toward_the_cut_side():
    c = SimpleNamespace(sat=np.array([[1.0, -1.0, 0.0]]))
    conditional, none = li.ANTI_WINDUP["conditional"], li.ANTI_WINDUP["none"]
    got = [[li.kept(conditional, c, 0, l, d) for l in range(3)] for d in (2.0, -2.0)]
    assert got == [[0.0, 1.0, 1.0], [1.0, 0.0, 1.0]]
    assert all(li.kept(none, c, 0, l, 2.0) == 1.0 for l in range(3))
    assert li.unwound(conditional, c, 0, 0, 2.0) == 0.0
    assert li.unwound(conditional, c, 0, 1, 2.0) == 2.0


# ------------------------------------------------- the integrating laws on a real drive
_BASE = None


def _real_step(changes):
    """The shipped paper-fair-real-step base (PUMA torque-speed drives, 18-bit encoder,
    differenced velocity, one sample of delay) under the law ``changes``."""
    global _BASE
    if _BASE is None:
        _BASE = load_scenario(shipped_scenario_path("paper-fair-real-step"))
    return _BASE.replace({"controller": changes}).run()


@pytest.mark.parametrize("law", [
    {"type": "super-twisting", "k1": 20.0, "k2": 200.0},    # its defaults never saturate
    {"type": "twisting"}, {"type": "integral-smc"}, {"type": "dob-smc"}])
def test_conditional_anti_windup_overshoots_no_more_and_much_less_where_it_wound_up(law):
    """The issue's done-when on the paper's 5 rad step with real drives: with
    ``anti_windup = "conditional"`` each law overshoots no more than with ``"none"``
    (within 0.05 points of a percent), and where ``"none"`` overshoots by more than 5 %
    (super-twisting at these gains, twisting, DOB-SMC: 8-41 %) the conditional form is
    measurably lower.  Measured, all four overshoot under half as much (under 13 %, three
    of them under 0.02 %; integral SMC's 4.3 % falls to 0.006 %)."""
    none = _real_step({**law, "anti_windup": "none"}).metrics
    cond = _real_step({**law, "anti_windup": "conditional"}).metrics
    os_none, os_cond = none.overshoot_pct.max(), cond.overshoot_pct.max()
    assert os_none > 4.0                       # the broken variant winds up
    assert os_cond <= os_none + 0.05
    assert os_cond < 0.5 * os_none, (os_cond, os_none)


def test_levants_bounded_control_clause_runs_super_twisting_back_under_the_limit():
    """``anti_windup = "levant"`` (Levant 1993: ``u1' = -u`` while ``|u|`` is beyond its
    bound): on the same base as above, super-twisting overshoots no more than under the
    conditional rule plus 0.05 points (measured 0.019 % against 0.015 %, ``"none"``
    32 %); the clause itself, on a sample the drive cut, moves ``z`` by ``-dt (k1
    sqrt|S| sign S + z)`` and otherwise integrates ``k2 sign S dt``."""
    law = {"type": "super-twisting", "k1": 20.0, "k2": 200.0}
    lev = _real_step({**law, "anti_windup": "levant"}).metrics
    cond = _real_step({**law, "anti_windup": "conditional"}).metrics
    none = _real_step({**law, "anti_windup": "none"}).metrics
    assert lev.overshoot_pct.max() <= cond.overshoot_pct.max() + 0.05
    assert lev.overshoot_pct.max() < 0.1 * none.overshoot_pct.max()


def test_levants_clause_is_its_equation(monkeypatch):
    """The law's state update read off one sample (its model calls stubbed): ``z`` moves
    by ``-dt (k1 sqrt|S| sign S + z)`` on a joint whose previous command the drive cut,
    and integrates ``k2 sign S dt`` on one it did not."""
    import ltsmc.controllers.super_twisting as mod
    from ltsmc.controllers import SuperTwisting
    monkeypatch.setattr(mod.li, "model_torque", lambda *a: None)
    monkeypatch.setattr(mod.li, "lyapunov_output", lambda *a: None)
    dt, z0 = 1e-3, np.array([[4.0], [-4.0], [4.0]])
    q = np.array([[0.1], [0.2], [0.3]])
    lam = np.array(SuperTwisting().lam)[:, None]
    S = -lam * q                                          # r = rd = qd = 0
    sat = np.array([[1.0], [0.0], [-1.0]])                # joints 0 and 2 were cut
    g = SimpleNamespace(lam=lam, k1=np.full((3, 1), 2.0), k2=np.full((3, 1), 30.0))
    sn, rows = np.zeros((3, 1)), (lambda: np.zeros((3, 1)))
    c = SimpleNamespace(n=3, dt=dt, o=SuperTwisting(anti_windup="levant").options(), q=q,
                        qd=rows(), r=np.zeros(3), rd=np.zeros(3), rdd=np.zeros(3), st=z0,
                        sn=sn, sat=sat)
    m = SimpleNamespace(S=rows(), A=rows(), RB=rows())
    d = SimpleNamespace(S=rows(), z=rows(), V=np.zeros((1, 1)))
    mod.super_twisting_law_n(c, g, m, d, (slice(None),))
    p = 2.0 * np.sqrt(np.abs(S)) * np.sign(S)
    want = np.where(sat != 0.0, z0 - dt * (p + z0), z0 + 30.0 * np.sign(S) * dt)
    np.testing.assert_allclose(sn, want, rtol=0, atol=1e-15)
    assert not np.allclose(want[0], z0[0] + 30.0 * np.sign(S[0]) * dt)   # a real cut


def test_tde_paired_with_the_applied_torque_overshoots_no_more_on_the_real_step():
    """TDE's mend on the same base: its defaults barely saturate there, so both pairings
    overshoot by under 0.05 % of the step (measured 0.004 % and 0.012 %)."""
    cmd = _real_step({"type": "tde-smc", "pairing": "command"}).metrics
    app = _real_step({"type": "tde-smc", "pairing": "applied"}).metrics
    assert app.overshoot_pct.max() <= cmd.overshoot_pct.max() + 0.05


# ----------------------------------------------------------------------- TDE, mended
def _tde(arm, m_scale, pairing, cutoff=0.0, **kw):
    """TDE on one joint with a sample of delay; unfiltered unless ``cutoff`` (Hz) is given:
    Hsia & Gao's range is the plain estimator's."""
    law = TDESMC(model=arm, m_scale=(m_scale,), pairing=pairing, lam=(5.0,), K_a=(20.0,),
                 phi=(0.05,), accel_cutoff=(cutoff,))
    return simulate(law, Step(final=(kw.pop("step", 0.5),), time=0.1, joints=1), None, arm,
                    duration=3.0, sensor=Sensor(delay=1, joints=1), **kw)


@pytest.mark.parametrize("m_scale", [0.5, 1.0, 1.5, 1.95])
def test_tde_with_the_applied_torque_is_stable_over_hsias_range_with_a_sample_of_delay(
        one_link, m_scale):
    """Hsia & Gao: stable for 0 < Mbar / M < 2.  On one joint with one sample of delay,
    pairing the speed change with the applied torque keeps that range (the error settles
    below 1e-3 rad up to 1.95, with the default 20 Hz filter too); pairing it with the
    law's own command (the broken variant) diverges from Mbar / M = 1.2 on (measured:
    quiet only below 0.7)."""
    tr = _tde(one_link, m_scale, "applied", metrics=False)
    assert abs(tr.e[0, -1, 0]) < 1e-3
    filtered = _tde(one_link, m_scale, "applied", cutoff=20.0, metrics=False)
    assert abs(filtered.e[0, -1, 0]) < 1e-3               # the default filter keeps it
    if m_scale >= 1.2:
        with pytest.raises(SimulationError):
            _tde(one_link, m_scale, "command", metrics=False)


def test_tde_past_hsias_bound_diverges(one_link):
    with pytest.raises(SimulationError):
        _tde(one_link, 2.05, "applied", metrics=False)


def test_tde_with_the_applied_torque_does_not_wind_up_under_a_torque_limit(one_link):
    """A 2 rad step under a 1 N m limit (one sample of delay): paired with the applied
    torque the command peaks at a few times the limit and the error settles; paired with
    its own command it climbs past a thousand times the limit, stays at the limit and
    never settles (the issue's 1-DOF finding)."""
    kw = dict(actuator=Actuator(torque_limit=1.0, joints=1), step=2.0, metrics=False)
    app = _tde(one_link, 1.0, "applied", **kw)
    cmd = _tde(one_link, 1.0, "command", **kw)
    assert np.abs(app.diagnostics["tau_cmd"]).max() < 20.0
    assert abs(app.e[0, -1, 0]) < 1e-3
    assert np.abs(cmd.diagnostics["tau_cmd"]).max() > 1000.0
    assert abs(cmd.e[0, -1, 0]) > 1.0


def test_tde_with_the_differentiators_acceleration_needs_the_second_order():
    """``acceleration = "sensor"`` reads Levant's second-order estimate (``c.qdd``): any
    other sensor is refused, naming the key, in a scenario file and in ``simulate``."""
    from ltsmc.util.validation import ParameterError
    from ltsmc.scenarios.scenario import parse_scenario
    for sensor in ({}, {"velocity": "difference"},
                   {"velocity": "levant", "velocity_lipschitz": 100.0}):
        with pytest.raises(ParameterError, match="controller.acceleration"):
            parse_scenario({"controller": {"type": "tde-smc", "acceleration": "sensor"},
                            "sensor": sensor})
    with pytest.raises(ParameterError, match="controller.acceleration"):
        simulate(TDESMC(acceleration="sensor"), Step(final=0.5, time=0.1), duration=0.1)
    with pytest.raises(ParameterError, match='"difference" | "sensor"'):
        TDESMC(acceleration="levant")


def test_tde_with_the_differentiators_acceleration_chatters_less_on_the_encoder():
    """On the paper's PUMA with 18-bit encoders and a sample of delay, the speed change
    taken from Levant's second-order differentiator (L = 1e3 rad/s^3) instead of the
    encoder's difference, with the default 20 Hz filter on both, cuts the torque TV by
    over 2x on every joint (measured 3.1-3.3x) at an ITAE within 10 % (measured -2 % ..
    +1 %).  The fast engine and the numpy one give the same bits."""
    ref = Step(final=(1.0, 0.5, 0.5), time=0.5)
    diff = simulate(TDESMC(), ref, duration=4.0, sensor=Sensor(
        encoder_counts=2 ** 18, velocity="difference", delay=1)).metrics
    lev_sensor = Sensor(encoder_counts=2 ** 18, velocity="levant", velocity_order=2,
                        velocity_lipschitz=1e3, delay=1)
    lev = simulate(TDESMC(acceleration="sensor"), ref, duration=4.0,
                   sensor=lev_sensor).metrics
    assert np.all(diff.tv_per_s > 2.0 * lev.tv_per_s), (diff.tv_per_s, lev.tv_per_s)
    assert np.all(np.abs(lev.itae / diff.itae - 1.0) < 0.1)
    runs = [simulate(TDESMC(acceleration="sensor"), ref, duration=0.3, sensor=lev_sensor,
                     engine_name=e, batch=2, metrics=False) for e in ("reference", "fast")]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)


def test_the_differentiators_lag_narrows_tdes_stable_range(one_link):
    """Hsia & Gao's range (Mbar / M < 2, kept by the speed difference above) does not
    carry over to the differentiator's acceleration: its lag adds to the loop's delay.
    Measured on one joint with a sample of delay and the 20 Hz filter, L = 1e4 rad/s^3:
    settled to < 2e-4 rad up to Mbar / M = 1.0, diverged from 1.2 on; L = 1e3 (more lag)
    diverged from 0.5.  docs/controllers.md states the range."""
    def run(m_scale, L):
        law = TDESMC(model=one_link, m_scale=(m_scale,), lam=(5.0,), K_a=(20.0,),
                     phi=(0.05,), acceleration="sensor")
        sen = Sensor(delay=1, joints=1, velocity="levant", velocity_order=2,
                     velocity_lipschitz=L)
        return simulate(law, Step(final=(0.5,), time=0.1, joints=1), None, one_link,
                        duration=3.0, sensor=sen, metrics=False)
    for m_scale in (0.3, 0.5, 1.0):
        assert abs(run(m_scale, 1e4).e[0, -1, 0]) < 1e-3
    with pytest.raises(SimulationError):
        run(1.5, 1e4)
    with pytest.raises(SimulationError):
        run(0.8, 1e3)


def test_tde_acceleration_filter_damps_the_delayed_estimates_nyquist_mode():
    """On an 18-bit encoder with a sample of delay, the applied-torque pairing without a
    filter chatters at the Nyquist mode of its recursion (poles +-sqrt(1 - Mbar / M));
    the default 20 Hz filter on the paired speed change and torque cuts the torque TV by
    over 100x on every joint (measured 160-580x), the ITAE rising by under 20 %."""
    sen = Sensor(encoder_counts=2 ** 18, velocity="difference", delay=1)
    ref = Step(final=(1.0, 0.5, 0.5), time=0.5)
    raw = simulate(TDESMC(accel_cutoff=(0.0,) * 3), ref, duration=4.0, sensor=sen).metrics
    low = simulate(TDESMC(), ref, duration=4.0, sensor=sen).metrics
    assert np.all(raw.tv_per_s > 100.0 * low.tv_per_s)
    assert np.all(low.itae < 1.2 * raw.itae)
