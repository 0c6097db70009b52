"""The laws made for the sampled loop (implicit and discrete-time SMC), each against the
property its paper proves for the sampled system, on the paper's PUMA at 1 kHz with an
exact nominal model (so the closed loop is the law's own discrete sliding dynamics up to
the O(h^2) error of holding the torque over a sample).  Each property is also run on a
deliberately broken variant, which must fail it: the explicit law for the implicit ones,
the law that does not predict over the delay, per-joint bounds for Utkin's vector bound."""

import math

import numpy as np
import pytest

from ltsmc import ParameterError
from ltsmc.controllers import (SMC, DiscreteReaching, DiscreteSMC, ImplicitSMC,
                               ImplicitSuperTwisting, SuperTwisting, registry)
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.plant.references import Step
from ltsmc.plant.sensors import Sensor
from ltsmc.engine.run import simulate

H = 1e-3                                   # the paper's control period
STEP_ROW = 1000                            # the paper's step at t = 1 s
LAM = np.array([1.0, 6.0, 8.0])            # SMC's surface slopes (the paper's)
SAMPLED = ("implicit-smc", "implicit-super-twisting", "discrete-reaching", "discrete-smc")


def _run(ctrl, duration=10.0, **kw):
    return simulate(ctrl, duration=duration, **kw)


def _reached(S, tol):
    """Per joint, the first sample after the step with |S| <= tol (-1: never)."""
    hit = np.abs(S[STEP_ROW:]) <= tol
    return np.where(hit.any(0), STEP_ROW + hit.argmax(0), -1)


def _stays(S, first, tol):
    """Whether every joint, once reached, keeps |S| <= tol to the end."""
    return all(k >= 0 and np.abs(S[k:, j]).max() <= tol for j, k in enumerate(first))


# --------------------------------------------------------------------------- implicit SMC
def _no_numerical_chattering(tr):
    """Acary & Brogliato's property: S reaches the surface in finitely many samples and
    stays on it up to the model-and-sampling error (here O(h^2) ~ 1e-5 rad/s, far below
    the explicit law's K h = 1e-2 band)."""
    S = tr.diagnostics["S"][0]
    return _stays(S, _reached(S, 1e-4), 1e-4)


def test_implicit_smc_reaches_the_surface_and_stays_without_chattering():
    """With SMC's K and lam (K = 10 rad/s^2), the implicit law reaches S = 0 at the sample
    the continuous law predicts, |S0| / K (S0 = 5 lam after the 5 rad step), stays there,
    and its torque TV per second is at least 100x below the explicit sign law's with an
    ITAE within 5 %; the explicit law (the broken variant) fails the same property."""
    implicit = _run(ImplicitSMC(K=(10.0,) * 3))
    explicit = _run(SMC(K=(10.0,) * 3, switching="sign", gain_units="acceleration"))
    assert _no_numerical_chattering(implicit)
    assert not _no_numerical_chattering(explicit)
    first = _reached(implicit.diagnostics["S"][0], 1e-4)
    expected = STEP_ROW + 5.0 * LAM / 10.0 / H
    assert np.all(np.abs(first - expected) <= 3), (first, expected)
    ratio = explicit.metrics.tv_per_s[0] / implicit.metrics.tv_per_s[0]
    assert np.all(ratio >= 100.0), ratio
    np.testing.assert_allclose(implicit.metrics.itae, explicit.metrics.itae, rtol=0.05)


def test_implicit_smc_predicts_the_surface_over_the_loops_delay():
    """With two samples of sensor delay the prediction S~ = S - h (u_{k-1} + u_{k-2})
    keeps joint 1 on its surface, up to the equivalent control's change over the delay
    (left out of the prediction: 1.1e-4 rad/s here, a tenth of K h); the law that ignores
    the delay (delay = 0, the broken variant) overshoots the surface every sample and
    chatters 100x more."""
    sensor = Sensor(delay=2)
    good = _run(ImplicitSMC(delay=2), duration=3.0, sensor=sensor)
    blind = _run(ImplicitSMC(delay=0), duration=3.0, sensor=sensor)
    S_good, S_blind = good.diagnostics["S"][0, :, :1], blind.diagnostics["S"][0, :, :1]
    assert _stays(S_good, _reached(S_good, 1e-4), 1e-3)
    assert not _stays(S_blind, _reached(S_blind, 1e-4), 1e-3)
    assert blind.metrics.tv_per_s[0, 0] > 100.0 * good.metrics.tv_per_s[0, 0]


# ------------------------------------------------------------------ implicit super-twisting
def test_implicit_super_twisting_removes_the_discretisation_chattering():
    """At large gains (Levant's setting for L = 1000 rad/s^3) the explicit super-twisting
    chatters at the sampling rate with |S| ~ k2 h^2 ~ 1e-3 rad/s; the implicit one
    (Brogliato, Polyakov & Efimov) sits on S = 0 up to the O(h^2) model error, with 20x
    less torque TV and the same ITAE within 5 %."""
    L = 1000.0
    gains = dict(k1=(1.5 * math.sqrt(L),) * 3, k2=(1.1 * L,) * 3)
    implicit = _run(ImplicitSuperTwisting(**gains), duration=6.0)
    explicit = _run(SuperTwisting(**gains), duration=6.0)
    S_i, S_e = implicit.diagnostics["S"][0], explicit.diagnostics["S"][0]
    assert np.abs(S_i[-2000:]).max() < 1e-6
    assert np.all(np.abs(S_e[-2000:]).max(0) > 1e-4)
    ratio = explicit.metrics.tv_per_s[0] / implicit.metrics.tv_per_s[0]
    assert np.all(ratio >= 20.0), ratio
    np.testing.assert_allclose(implicit.metrics.itae, explicit.metrics.itae, rtol=0.05)


def test_implicit_super_twisting_solves_its_inclusion_at_the_next_sample():
    """One sample of the closed form against the inclusion it solves, in both cases:
    S+ = S - h v, v = k1 |S+|^(1/2) sign(S+) + z+, z+ = z + h k2 sign(S+) when S+ != 0;
    S+ = 0 with the multiplier (z+ - z) / (h k2) inside [-1, 1] otherwise.  (delay = 1
    with nothing pending leaves S~ = S and puts this sample's v in the state.)"""
    k1, k2, h = 3.0, 50.0, 1e-3
    law = ImplicitSuperTwisting(k1=(k1,) * 3, k2=(k2,) * 3, delay=1)
    cases = ((0.3, 0.0), (-0.2, 1.0), (1e-4, 0.0), (3e-5, 0.0), (-4e-5, 0.005))
    inside = 0
    for s, z in cases:
        state = np.array([[z] * 3 + [0.0] * 3])
        # e = 0 and ed = s: S = s on every joint
        out = law.step(state, np.zeros(3), np.full(3, -s), np.zeros(3), np.zeros(3),
                       np.zeros(3), h).state[0]
        z_new, v = out[:3], out[3:]
        zeta = (z_new - z) / (h * k2)
        s_next = s - h * v
        if abs(s - h * z) <= k2 * h * h:
            inside += 1
            np.testing.assert_allclose(s_next, 0.0, atol=1e-15)
            assert np.all(np.abs(zeta) <= 1.0)
        else:
            assert np.all(np.abs(s_next) > 0)
            np.testing.assert_allclose(zeta, np.sign(s_next), rtol=1e-12)
            np.testing.assert_allclose(
                v, k1 * np.sqrt(np.abs(s_next)) * np.sign(s_next) + z_new, rtol=1e-9)
    assert inside == 2


# ---------------------------------------------------------------- Gao's discrete reaching
def _band_and_cycle(tr, law):
    """(max |S| over the last 5 s / Gao's band, min |S| over the last 1 s / the 2-cycle
    amplitude eps h / (2 - q h)) per joint."""
    S = np.abs(tr.diagnostics["S"][0])
    band = np.array(law.band(H))
    cycle = H * np.array(law.eps) / (2.0 - H * np.array(law.q))
    return S[-5000:].max(0) / band, S[-1000:].min(0) / cycle


@pytest.mark.parametrize("delay", [0, 2])
def test_gao_reaching_law_stays_in_its_quasi_sliding_band(delay):
    """Gao, Wang & Homaifa: once inside |S| <= eps h / (1 - q h) the sliding variable
    never leaves, crossing the surface every sample, and (no disturbance) settles on the
    2-cycle +-eps h / (2 - q h).  Under two samples of sensor delay the law predicting
    over it keeps both; the law that does not (the broken variant) leaves the band."""
    sensor = Sensor(delay=delay) if delay else None
    law = DiscreteReaching(delay=delay)
    in_band, cycle = _band_and_cycle(_run(law, sensor=sensor), law)
    assert np.all(in_band <= 1.0), in_band
    np.testing.assert_allclose(cycle, 1.0, atol=0.01)
    if delay:
        blind = DiscreteReaching(delay=0)
        assert np.all(_band_and_cycle(_run(blind, sensor=sensor), blind)[0] > 2.0)


def test_gao_band_is_printed_and_needs_q_h_below_one(capsys):
    from ltsmc.cli import main
    assert main(["laws", "discrete-reaching"]) == 0
    out = capsys.readouterr().out
    assert "quasi-sliding band" in out and "0.00102" in out      # 1e-3 / (1 - 0.02)
    with pytest.raises(ParameterError, match="q h < 1"):
        DiscreteReaching(q=(2000.0,) * 3).band(H)


# --------------------------------------------------------------- Utkin's discrete SMC
def test_utkin_discrete_smc_brings_every_joint_to_its_surface_at_once():
    """The bounded discrete equivalent control keeps the direction of u_eq: |S| falls by
    beta K per sample and every joint reaches S = 0 at the same sample, |S0| / (beta K)
    after the step (S0 = 5 lam), then stays.  Bounding each joint alone (implicit SMC
    with the same K per joint, the broken variant) reaches them one by one."""
    K = 20.0
    tr = _run(DiscreteSMC(K=K))
    S = tr.diagnostics["S"][0]
    first = _reached(S, 1e-4)
    assert _stays(S, first, 1e-4)
    beta = H * (1.0 + 0.5 * LAM * H)
    expected = STEP_ROW + np.linalg.norm(5.0 * LAM / beta) / K
    assert first.max() - first.min() <= 1 and abs(first.mean() - expected) <= 3
    per_joint = _reached(_run(ImplicitSMC(K=(K,) * 3)).diagnostics["S"][0], 1e-4)
    assert per_joint.max() - per_joint.min() > 100


# --------------------------------------------------------------- both engines, the delay
@pytest.mark.parametrize("name", SAMPLED)
def test_sampled_laws_predicting_over_a_delay_are_the_same_in_both_engines(name):
    law = registry.shipped()[name](delay=1)
    kw = dict(duration=0.3, batch=2, disturbance=BandLimitedWhiteNoise(rms=0.5), seed=3,
              reference=Step(final=(1.0, 0.5, 0.5), time=0.1), metrics=False,
              sensor=Sensor(delay=1))
    a = simulate(law, engine_name="reference", **kw)
    b = simulate(law, **kw)
    assert b.info["engine"] == "fast"
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


@pytest.mark.parametrize("name", SAMPLED)
def test_a_scenarios_sensor_delay_is_the_laws_unless_the_file_says_otherwise(name):
    from ltsmc.scenarios.scenario import parse_scenario
    base = {"controller": {"type": name}, "sensor": {"delay": 2}}
    sc = parse_scenario(base)
    assert sc.controller.delay == 2 and sc.resolved["controller"]["delay"] == 2
    own = parse_scenario({**base, "controller": {"type": name, "delay": 0}})
    assert own.controller.delay == 0
    assert parse_scenario({"controller": {"type": name}}).controller.delay == 0
    for bad in (-1, 1.5, 1001, True, "x", float("nan")):
        with pytest.raises(ParameterError, match="delay"):
            registry.shipped()[name](delay=bad)
