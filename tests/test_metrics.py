"""Metrics against analytic responses, python-control's step_info, and known signals."""

import warnings

import numpy as np
import pytest

from ltsmc.controllers import ComputedTorque, SMC
from ltsmc.records.metrics import (compute_metrics, high_frequency_power, overshoot_pct, rise_time,
                           settling_time, sign_change_rate, total_variation_rate)
from ltsmc.engine.run import simulate

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import control


T = np.arange(0, 10.0 + 1e-12, 1e-3)


def test_first_order_step():
    """y = 1 - exp(-t/tc): rise 10-90 % = tc ln 9, settling (2 %) = tc ln 50, no overshoot."""
    tc = 0.7
    y = 1 - np.exp(-T / tc)
    assert rise_time(T, y, 0, 1) == pytest.approx(tc * np.log(9), abs=1e-6)
    assert settling_time(T, y, 0, 1) == pytest.approx(tc * np.log(50), abs=1.1e-3)
    assert overshoot_pct(y, 0, 1) == 0.0
    # a negative step of another size gives the same times
    assert rise_time(T, 2 - 3 * y, 2, -1) == pytest.approx(tc * np.log(9), abs=1e-6)


def test_second_order_step_overshoot():
    """Underdamped unit step: overshoot 100 exp(-zeta pi / sqrt(1 - zeta^2)) %."""
    zeta, wn = 0.3, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * T))
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert overshoot_pct(y, 0, 1) == pytest.approx(expected, rel=1e-5)
    # settling: envelope bound exp(-zeta wn t)/sqrt(1-zeta^2) = 0.02 is an upper estimate
    ts = settling_time(T, y, 0, 1)
    assert ts <= -np.log(0.02 * np.sqrt(1 - zeta**2)) / (zeta * wn) + 1e-3
    assert ts > 2.0


def test_never_rising_response_gives_nan():
    y = 0.5 * (1 - np.exp(-T))
    assert np.isnan(rise_time(T, y, 0, 1))
    assert np.isnan(settling_time(T, y, 0, 1))


@pytest.mark.parametrize("zeta", [0.3, 0.7, 1.0, 2.0])
def test_agrees_with_python_control_step_info(zeta):
    """Our interpolated rise time against step_info's sample-based one (within a sample);
    settling and overshoot come from step_info through a wrapper that must undo its
    pitfalls: here the step starts at 2, goes down to -1, and the window starts at 3 s."""
    wn = 3.0
    sys = control.tf([wn**2], [1, 2 * zeta * wn, wn**2])
    t, y = control.step_response(sys, T)
    info = control.step_info(y, t, yfinal=1.0)
    dt = t[1] - t[0]
    assert rise_time(t, y, 0, 1) == pytest.approx(info["RiseTime"], abs=dt)
    y_moved, t_moved = 2.0 - 3.0 * y, t + 3.0
    assert rise_time(t_moved, y_moved, 2.0, -1.0) == pytest.approx(info["RiseTime"], abs=dt)
    assert settling_time(t_moved, y_moved, 2.0, -1.0) == pytest.approx(info["SettlingTime"],
                                                                       abs=1e-9)
    assert overshoot_pct(y_moved, 2.0, -1.0) == pytest.approx(info["Overshoot"], rel=1e-9,
                                                              abs=1e-12)


def test_trajectory_metrics_agree_with_step_info_on_a_noise_free_run():
    """python-control assumes the response starts at 0 at t = 0 and returns absolute times:
    shift the record to the step, pass the commanded final value."""
    tr = simulate(ComputedTorque(Kp=(25.0, 16.0, 36.0), Kv=(6.0, 4.0, 6.0)), duration=8.0)
    m = compute_metrics(tr)
    k0 = 1000
    t = tr.t[k0:] - tr.t[k0]
    for j in range(3):
        info = control.step_info(tr.q[0, k0:, j], t, yfinal=5.0)
        assert m.rise_time[0, j] == pytest.approx(info["RiseTime"], abs=1e-3)
        assert m.settling_time[0, j] == pytest.approx(info["SettlingTime"], abs=1e-12)
        assert m.overshoot_pct[0, j] == pytest.approx(info["Overshoot"], rel=1e-9)
        assert m.overshoot_pct[0, j] > 1.0  # underdamped gains: there is overshoot to compare


def test_chattering_indices_on_known_signals():
    t = np.arange(0, 2.0, 1e-3)
    const = np.full_like(t, 3.0)
    assert total_variation_rate(t, const) == 0.0
    assert high_frequency_power(t, const) == pytest.approx(0.0, abs=1e-20)
    A, f0 = 2.0, 50.0  # square wave: 20 samples per period at 1 kHz
    sq = A * np.where((np.floor(t * 2 * f0 + 1e-9) % 2) == 0, 1.0, -1.0)
    span = t[-1] - t[0]
    n_edges = np.count_nonzero(np.diff(sq))
    assert total_variation_rate(t, sq) == pytest.approx(n_edges * 2 * A / span)
    assert total_variation_rate(t, sq) == pytest.approx(4 * A * f0, rel=0.01)
    assert high_frequency_power(t, sq) == pytest.approx(A**2, rel=1e-9)  # all above 10 Hz
    slow = A * np.sin(2 * np.pi * 2.0 * t)
    assert high_frequency_power(t, slow) < 1e-20 * A**2 + 1e-12
    assert sign_change_rate(t, sq) == pytest.approx(n_edges / span)


def test_metrics_on_a_paper_run_are_consistent():
    tr = simulate(SMC(), duration=10.0)
    m = compute_metrics(tr)
    e = tr.e[0]
    assert m.final_error[0] == pytest.approx(np.abs(e[-1]))
    last = tr.t >= 9.0
    assert m.rms_ss[0] == pytest.approx(np.sqrt(np.mean(e[last] ** 2, axis=0)))
    assert np.isnan(m.rise_time[0, 1]) and np.isfinite(m.rise_time[0, [0, 2]]).all()
    np.testing.assert_allclose(m.reaching_bound[0],
                               np.abs(tr.diagnostics["S"][0, 1000]) / tr.diagnostics["eta"][0, 1000])
    assert m.records(scenario="x")[0]["scenario"] == "x"


def test_batched_spectra_equal_the_per_run_periodogram_on_an_arm():
    """The n-joint path takes hf_power from one batched FFT per joint; it equals scipy's
    periodogram run by run to rounding, on every joint of a 2-joint arm, and every other
    metric is untouched."""
    from ltsmc import arms
    from ltsmc import simulate
    from ltsmc.controllers import SMC
    from ltsmc.plant.disturbances import BandLimitedWhiteNoise
    from ltsmc.records.metrics import METRIC_FIELDS, metrics_from_samples
    from ltsmc.plant.references import Step
    arm = arms.load("planar-2")
    tr = simulate(SMC(model=arm, switching="sign"), reference=Step(final=(1.0, 0.5),
                  time=0.2, joints=2), disturbance=BandLimitedWhiteNoise(rms=0.4),
                  duration=1.0, batch=3, seed=5)
    a = metrics_from_samples(tr)
    b = metrics_from_samples(tr, batched_spectra=True)
    assert np.all(a.hf_power > 1e-3)                    # sign switching: real HF content
    np.testing.assert_allclose(b.hf_power, a.hf_power, rtol=1e-12, atol=0)
    np.testing.assert_allclose(tr.metrics.hf_power, a.hf_power, rtol=1e-12, atol=0)
    for f in METRIC_FIELDS:
        if f != "hf_power":
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_the_boundary_layer_is_each_law_s_own_declaration_not_a_name_in_metrics():
    """``Controller.boundary_layer_from``: phi under sat/tanh, none under sign, always phi
    for AdaptiveSMC; the simulator records it in the trajectory's info, where the
    metrics read it (they know no controller)."""
    from ltsmc.controllers import SMC, AdaptiveSMC
    from ltsmc.records.metrics import _phi_rows, boundary_layer_rows
    for c, want in ((SMC(switching="sat", phi=0.2), (0.2,) * 3),
                    (SMC(switching="sign"), None), (AdaptiveSMC(phi=0.3), (0.3,) * 3)):
        info = simulate(c, duration=0.01, engine_name="reference").info
        assert c.boundary_layer() == want
        assert (_phi_rows(info) is None if want is None else
                _phi_rows(info).tolist() == [list(want)])
        rows = boundary_layer_rows(c)
        assert (rows is None) == (want is None)
        if rows is not None:
            np.testing.assert_array_equal(rows, [want])


def test_tv_per_second_scales_with_the_control_rate_and_hf_power_does_not():
    """A sign law switching at the sample rate: halving control_dt doubles its torque TV
    per second (so a TV weight also weighs the rate), while the torque's power above
    10 Hz stays at the switching's K^2 scale (within 1 %, measured): the chattering
    measure shown beside TV in tuning sweeps."""
    from ltsmc import simulate
    from ltsmc.controllers import SMC
    from ltsmc.plant.references import Step
    ctrl, ref = SMC(switching="sign", lam=[5.0, 5.0, 5.0]), Step(final=0.1)
    a, b = (simulate(ctrl, ref, duration=3.0, control_dt=dt).metrics for dt in (1e-3, 5e-4))
    np.testing.assert_allclose(b.tv_per_s / a.tv_per_s, 2.0, rtol=0.02)
    np.testing.assert_allclose(b.hf_power / a.hf_power, 1.0, rtol=0.01)
