"""Properties of the control laws (spec §2): signs, boundary layer, LTSMC tuning, V, state."""

import numpy as np
import pytest

from ltsmc.controllers import LTSMC, SMC, AdaptiveSMC, ComputedTorque, SuperTwisting
from ltsmc.plant.disturbances import BandLimitedWhiteNoise, SinusoidalDisturbance
from ltsmc.models import Puma560
from ltsmc.plant.references import Step
from ltsmc.engine.run import simulate
from ltsmc.util.validation import ParameterError

STEP_ROW = 1000  # t = 1 s at 1 ms
NOISE = BandLimitedWhiteNoise(rms=2.0, hold=0.1)

LAWS = [SMC(), SMC(switching="sign"), SMC(switching="tanh", surface="pid"),
        SMC(K_D=(5.0, 5.0, 5.0)), SMC(gain_units="acceleration"), LTSMC(),
        LTSMC(alpha_law="clip"), LTSMC(alpha_law="normalized"), LTSMC(alpha_law="tanh"),
        LTSMC(integral="sum"), ComputedTorque(), SuperTwisting(), AdaptiveSMC()]


def _id(c):
    return type(c).__name__ + "-" + "-".join(
        str(v) for k, v in c.describe().items() if k in ("switching", "alpha_law", "surface",
                                                          "integral", "gain_units"))


@pytest.mark.parametrize("ctrl", LAWS, ids=_id)
def test_every_law_drives_a_positive_step_error_toward_zero(ctrl):
    tr = simulate(ctrl, duration=6.0)
    e = tr.e[0]
    assert np.all(e[:STEP_ROW] == 0)
    assert np.all(e[STEP_ROW] == 5.0)
    # q moves toward the target, never away: the error stays within the step, and its
    # mean over the last second is below its mean over the first second after the step on
    # every joint; joints 1 and 3 end within a quarter of the step (joint 2 under
    # K = 10 N m is still in its reaching phase, about 20 s long: spec §2.1)
    a = np.abs(e)
    assert np.all(a[STEP_ROW:] <= 5.0 + 1e-9)
    assert np.all(tr.q[0, STEP_ROW:].min(axis=0) > -0.05)
    first, last = a[STEP_ROW:STEP_ROW + 1000].mean(axis=0), a[-1000:].mean(axis=0)
    assert np.all(last < 0.9 * first), (first, last)
    assert np.all(a[-1, [0, 2]] < 0.25 * 5.0), a[-1]


def test_boundary_layer_is_reached_kept_and_bounds_the_error():
    """Exact model, K = 50 N m > |d| (max ~6 N m here): S enters |S| <= phi and stays; then
    |e(t)| <= phi/lam + |e(t_r)| exp(-lam (t - t_r)) (e is a first-order filter of S)."""
    phi = 0.1
    tr = simulate(SMC(K=50.0, phi=phi), duration=8.0, disturbance=NOISE, seed=2)
    assert np.abs(tr.d).max() < 50.0
    S, e, t = tr.diagnostics["S"][0], tr.e[0], tr.t
    lam = np.array([1.0, 6.0, 8.0])
    for j in range(3):
        inside = np.flatnonzero(np.abs(S[STEP_ROW:, j]) <= phi)
        assert inside.size, f"joint {j + 1} never reached the layer"
        r = STEP_ROW + inside[0]
        assert np.all(np.abs(S[r:, j]) <= phi), f"joint {j + 1} left the layer"
        bound = phi / lam[j] + abs(e[r, j]) * np.exp(-lam[j] * (t[r:] - t[r]))
        assert np.all(np.abs(e[r:, j]) <= bound * (1 + 1e-9) + 1e-12)


def test_reaching_time_estimate_is_close_but_not_a_strict_bound():
    """|S(0)| M_ii / K ignores the inertial coupling (M dS/dt = -K psi couples the joints
    through M^-1): measured reaching times land within ~10 % of it, on either side."""
    tr = simulate(SMC(K=50.0), duration=6.0)
    S = tr.diagnostics["S"][0]
    est = np.abs(S[STEP_ROW]) / tr.diagnostics["eta"][0, STEP_ROW]
    reach = np.array([np.flatnonzero(np.abs(S[STEP_ROW:, j]) <= 0.1)[0] for j in range(3)]) * 1e-3
    np.testing.assert_allclose(reach, est, rtol=0.15)


def test_ltsmc_alpha_stays_within_bounds_and_varies_with_default_k_alpha():
    for law in ("abs-clip", "clip", "normalized", "tanh"):
        c = LTSMC(alpha_law=law, alpha_bounds=(0.5, 1.0))
        tr = simulate(c, duration=10.0, disturbance=NOISE, seed=1)
        a = tr.diagnostics["alpha"][0]
        assert a.min() >= 0.5 and a.max() <= 1.0, law
        np.testing.assert_allclose(tr.diagnostics["lambda_tune"][0], a * np.array([1, 6, 8]),
                                   rtol=1e-15)
    tr = simulate(LTSMC(), duration=10.0)
    a = tr.diagnostics["alpha"][0, STEP_ROW:]
    # joints 1 and 3 sweep the band during the transient; joint 2 (slow reaching, large
    # error) stays at 1; once the integral has grown, |a| > 1 and alpha returns to 1
    assert a[:, 0].min() < 0.6 and a[:, 2].min() == 0.5
    assert np.all(a[:, 1] == 1.0)
    assert np.all(a[-1] == 1.0)
    a25 = simulate(LTSMC(K_alpha=0.25), duration=10.0).diagnostics["alpha"][0, STEP_ROW:]
    assert np.ptp(a25[:, [0, 2]], axis=0).min() == 0.5 and np.all(a25[:, 1] == 1.0)


@pytest.mark.parametrize("alpha", [1.0, 0.5])
def test_alpha_on_boundary_layer_with_alpha_held_is_smc_with_that_layer(alpha):
    """alpha_on = "boundary-layer": the surface keeps lambda and alpha scales phi.  With
    alpha held at a constant c (bounds [c, c]) the law is SMC-sat with layer c phi, bit for
    bit (c = 1 and 0.5 scale phi exactly), in both engines."""
    phi = (0.1, 0.2, 0.4)
    lt = LTSMC(switching="sat", phi=phi, alpha_on="boundary-layer", alpha_law="clip",
               alpha_bounds=(alpha, alpha))
    smc = SMC(switching="sat", phi=tuple(alpha * p for p in phi))
    kw = dict(duration=0.5, disturbance=NOISE, seed=2, batch=3, reference=Step(time=0.2))
    for engine in ("fast", "reference"):
        a, b = simulate(lt, engine_name=engine, **kw), simulate(smc, engine_name=engine, **kw)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.tau, b.tau)
    # on the surface instead, alpha = 0.5 halves the slope: a different run
    on_s = simulate(LTSMC(switching="sat", phi=phi, alpha_law="clip",
                          alpha_bounds=(0.5, 0.5)), **kw)
    np.testing.assert_array_equal(on_s.diagnostics["lambda_tune"][0, -1], [0.5, 3.0, 4.0])
    if alpha == 0.5:
        assert np.abs(on_s.q - a.q).max() > 1e-3


def test_alpha_on_boundary_layer_needs_a_layer():
    with pytest.raises(ParameterError, match="alpha_on.*sat"):
        LTSMC(switching="sign", alpha_on="boundary-layer")
    with pytest.raises(ParameterError, match="alpha_on"):
        LTSMC(alpha_on="phi")


def test_ltsmc_with_large_k_alpha_is_sign_switching_smc():
    """A real property: with K_alpha = 10 and abs-clip, |a| >= 1 at every sample after the
    step, so alpha == 1, lambda_tune == lambda and LTSMC is SMC with sign switching.  Before
    the step e = 0 and both laws give the same torque, so the runs are identical.  (With a
    disturbance before the step alpha is 0.5 there, so the identity needs the step at 0.)"""
    lt = simulate(LTSMC(K_alpha=10.0), duration=10.0)
    smc = simulate(SMC(switching="sign"), duration=10.0)
    assert np.all(lt.diagnostics["alpha"][0, STEP_ROW:] == 1.0)
    np.testing.assert_array_equal(lt.q, smc.q)
    np.testing.assert_array_equal(lt.tau, smc.tau)
    kw = dict(duration=5.0, disturbance=NOISE, seed=4, reference=Step(time=0.0))
    lt = simulate(LTSMC(K_alpha=10.0), **kw)
    np.testing.assert_array_equal(lt.q, simulate(SMC(switching="sign"), **kw).q)
    assert np.all(lt.diagnostics["alpha"][0] == 1.0)


def test_lyapunov_function_follows_its_derivative_identity():
    """With the exact model, M dS/dt = -K psi(S), so dV/dt = -sum K_i S_i psi(S_i)
    + 1/2 S^T Mdot S.  V falls whenever the switching term dominates; the second term is
    not cancelled by this law (nor the paper's), and V does rise briefly early in the
    reaching phase (documented in docs/controllers.md)."""
    tr = simulate(SMC(), duration=10.0)
    S, V = tr.diagnostics["S"][0], tr.diagnostics["V"][0]
    m = Puma560()
    q = tr.q[0]
    k = np.arange(STEP_ROW + 2, q.shape[0] - 2)
    Mdot = (m.mass_matrix(q[k + 1]) - m.mass_matrix(q[k - 1])) / 2e-3
    psi = np.clip(S[k] / 0.1, -1, 1)
    pred = -np.sum(10.0 * S[k] * psi, axis=1) + 0.5 * np.einsum("ni,nij,nj->n", S[k], Mdot, S[k])
    meas = (V[k + 1] - V[k - 1]) / 2e-3
    assert np.abs(pred - meas).max() < 0.01 * np.abs(meas).max()
    outside = (np.abs(S[k]) > 0.1).any(axis=1)
    dominates = -np.sum(10.0 * S[k] * psi, axis=1) + 0.5 * np.einsum(
        "ni,nij,nj->n", S[k], Mdot, S[k]) < -0.05 * np.abs(meas).max()
    assert np.all(meas[outside & dominates] < 0)
    assert V[-1] < 0.5 * V[STEP_ROW]


def test_adaptive_gain_is_monotone_and_bounded():
    c = AdaptiveSMC(K_max=(40.0, 40.0, 40.0))
    tr = simulate(c, duration=8.0, disturbance=NOISE, seed=3)
    K = tr.diagnostics["K_hat"][0]
    assert np.all(np.diff(K, axis=0) >= 0)
    assert np.all(K <= 40.0) and np.all(K >= 10.0)
    assert K[-1].max() == 40.0  # it did adapt, up to the bound
    S = tr.diagnostics["S"][0]
    frozen = np.abs(S[1:]) <= 0.1
    assert np.all(np.diff(K, axis=0)[frozen] == 0)  # dead zone


def test_super_twisting_converges_on_a_smooth_disturbance():
    d = SinusoidalDisturbance(amplitude=(2.0, 2.0, 2.0), frequency=(0.3, 0.5, 0.7))
    tr = simulate(SuperTwisting(), duration=10.0, disturbance=d)
    S = tr.diagnostics["S"][0]
    assert np.abs(S[-1000:]).max() < 5e-3       # second-order sliding: S ~ 0
    assert np.abs(tr.e[0, -1000:]).max() < 5e-3


@pytest.mark.parametrize("ctrl", LAWS, ids=_id)
def test_batch_equals_single_runs_and_state_is_not_shared(ctrl):
    kw = dict(duration=1.5, disturbance=NOISE, seed=9)
    batch = simulate(ctrl, batch=3, **kw)
    for i in range(3):
        one = simulate(ctrl, runs=[i], **kw)
        np.testing.assert_array_equal(one.q[0], batch.q[i])
        np.testing.assert_array_equal(one.tau[0], batch.tau[i])
    # step() is pure: the same state in gives the same torque out, twice
    st = ctrl.initial_state(2)
    q = np.array([[0.1, 0.2, 0.3], [1.0, -1.0, 0.5]])
    a = ctrl.step(st, q, q, [5, 5, 5], [0, 0, 0], [0, 0, 0], 1e-3)
    b = ctrl.step(st, q, q, [5, 5, 5], [0, 0, 0], [0, 0, 0], 1e-3)
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(st, ctrl.initial_state(2))


@pytest.mark.parametrize("cls, kw, key", [
    (SMC, dict(lam=0.0), "lam"), (SMC, dict(lam=[1, 2]), "lam"), (SMC, dict(K=-1), "K"),
    (SMC, dict(K_D=-1), "K_D"), (SMC, dict(phi=0), "phi"), (SMC, dict(switching="x"), "switching"),
    (SMC, dict(surface="pdd"), "surface"), (SMC, dict(gain_units="N"), "gain_units"),
    (SMC, dict(integral="x"), "integral"), (LTSMC, dict(K_alpha=-0.5), "K_alpha"),
    (LTSMC, dict(alpha_law="rec"), "alpha_law"), (LTSMC, dict(alpha_bounds=(0.0, 1.0)), "alpha_bounds"),
    (LTSMC, dict(alpha_bounds=(1.0, 0.5)), "alpha_bounds"), (LTSMC, dict(alpha_bounds=(1.0,)), "alpha_bounds"),
    (ComputedTorque, dict(Kp=0), "Kp"), (ComputedTorque, dict(Kv=float("nan")), "Kv"),
    (SuperTwisting, dict(k1=0), "k1"), (SuperTwisting, dict(k2=-1), "k2"),
    (AdaptiveSMC, dict(gamma=0), "gamma"), (AdaptiveSMC, dict(K0=50.0, K_max=40.0), "K_max"),
])
def test_gain_validation_names_the_field(cls, kw, key):
    with pytest.raises(ParameterError) as info:
        cls(**kw)
    assert str(info.value).startswith(f"{key}: ")


def test_nominal_model_mismatch_changes_the_torque_only_through_the_model():
    from ltsmc.models import Puma560Constants
    nominal = Puma560(Puma560Constants.link_consistent())
    a = SMC().step(np.zeros(3), [0.1, 0.2, 0.3], [0, 0, 0], [5, 5, 5], [0, 0, 0], [0, 0, 0], 1e-3)
    b = SMC(model=nominal).step(np.zeros(3), [0.1, 0.2, 0.3], [0, 0, 0], [5, 5, 5], [0, 0, 0],
                                [0, 0, 0], 1e-3)
    np.testing.assert_array_equal(a.diagnostics["S"], b.diagnostics["S"])
    assert np.abs(a.tau - b.tau).max() > 1e-3
