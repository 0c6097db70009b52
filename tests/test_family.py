"""The sliding-mode family: the property each law's source proves or claims, measured on the
paper's PUMA with an exact nominal model (so that the closed loop is the law's own error
dynamics, up to sampling), and each law's identity (citation, declared gains, a search space
that builds valid laws)."""

import math

import numpy as np
import pytest

from ltsmc.controllers import (DOBSMC, SMC, TDESMC, ExponentialReaching, FastTerminalSMC,
                               FixedTimeSMC, FuzzySMC, IntegralSMC, ComputedTorque,
                               NonsingularTerminalSMC, PowerRateReaching, QuasiContinuous,
                               TerminalSMC, Twisting, registry)
from ltsmc.plant.disturbances import BandLimitedWhiteNoise, SinusoidalDisturbance
from ltsmc.models import Puma560
from ltsmc.plant.references import Sine, Step
from ltsmc.engine.run import SimulationError, simulate

STEP_ROW = 1000                                  # the paper's step at t = 1 s, 1 ms samples
NOISE = BandLimitedWhiteNoise(rms=2.0, hold=0.1)


def _run(ctrl, **kw):
    kw.setdefault("duration", 6.0)
    return simulate(ctrl, metrics=False, **kw)


def _first(mask):
    """Index of the first True (or None)."""
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _surface_convergence(tr, j, s_tol, e_tol, phi):
    """(e at the first sample after the step with |S| <= s_tol, seconds from there until
    |e| <= e_tol) on joint j; and the check that the law's equivalent control is the
    surface's own derivative: 0.1 s after reaching, the switching term holds only the
    sampling error, |S| < 5 % of the layer (a wrong term leaves S offset by phi x the
    mismatch / K_a)."""
    S, e = tr.diagnostics["S"][0, :, j], tr.e[0, :, j]
    r = STEP_ROW + _first(np.abs(S[STEP_ROW:]) <= s_tol)
    assert np.abs(S[r + 100:]).max() < 0.05 * phi
    k = r + _first(np.abs(e[r:]) <= e_tol)
    return e[r], (k - r) * (tr.t[1] - tr.t[0])


# --------------------------------------------------------------------------- terminal
@pytest.mark.parametrize("j", [0, 1, 2])
def test_terminal_surface_reaches_zero_error_at_its_finite_time(j):
    """On S = 0, ed = -beta |e|^gamma sign e reaches e = 0 at |e_r|^(1-gamma) / (beta
    (1 - gamma)) (Man et al.); a linear surface would take for ever."""
    law = TerminalSMC(beta=2.0, gamma=0.6, K_a=20.0, phi=0.02)
    e_r, t = _surface_convergence(_run(law, duration=8.0), j, 0.05, 1e-6, 0.02)
    expected = abs(e_r) ** 0.4 / (2.0 * 0.4) - 1e-6 ** 0.4 / (2.0 * 0.4)
    assert t == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize("j", [0, 2])
def test_fast_terminal_surface_time_and_it_is_sooner_than_terminal(j):
    """t_s = ln((alpha |e_r|^(1-gamma) + beta) / beta) / (alpha (1 - gamma)) (Yu & Man)."""
    fast = FastTerminalSMC(alpha=2.0, beta=2.0, gamma=0.6, K_a=20.0, phi=0.02)
    e_r, t = _surface_convergence(_run(fast), j, 0.05, 1e-6, 0.02)
    g1 = 0.4

    def t_to(x):
        return math.log((2.0 * x ** g1 + 2.0) / 2.0) / (2.0 * g1)
    assert t == pytest.approx(t_to(abs(e_r)) - t_to(1e-6), rel=0.03)
    _, t_terminal = _surface_convergence(
        _run(TerminalSMC(beta=2.0, gamma=0.6, K_a=20.0, phi=0.02), duration=8.0), j, 0.05,
        1e-6, 0.02)
    assert t < 0.7 * t_terminal


@pytest.mark.parametrize("j", [0, 1, 2])
def test_nonsingular_terminal_surface_time(j):
    """On S = 0, |e|' = -(beta |e|)^(1/gamma): zero at |e_r|^(1 - 1/gamma) / ((1 - 1/gamma)
    beta^(1/gamma)) (Feng, Yu & Man)."""
    law = NonsingularTerminalSMC(beta=5.0, gamma=5.0 / 3.0, K_a=30.0, phi=0.05)
    tr = _run(law, duration=8.0)
    S = tr.diagnostics["S"][0, :, j]
    e_r = tr.e[0, STEP_ROW + _first(np.abs(S[STEP_ROW:]) <= 0.005), j]
    # S' vanishes with ed (the price of the nonsingular form): near e = 0 the last
    # micro-radians are held by the layer, so the time is taken to 1e-3 of e_r
    e_r, t = _surface_convergence(tr, j, 0.005, 1e-3 * abs(e_r), 0.05)
    rho = 0.6

    def t_to(x):
        return x ** (1 - rho) / ((1 - rho) * 5.0 ** rho)
    assert t == pytest.approx(t_to(abs(e_r)) - t_to(1e-3 * abs(e_r)), rel=0.03)


def test_nonsingular_form_is_bounded_where_the_terminal_form_blows_up():
    """At e -> 0 with ed != 0 terminal SMC's equivalent control grows as |e|^(gamma - 1)
    (bounded only by eps); the nonsingular form's has no negative power anywhere, ed = 0
    included."""
    q = np.zeros((6, 3))
    q_d = np.array([[1e-10] * 3, [1e-10] * 3, [0.0] * 3, [0.5] * 3, [-5.0] * 3, [1e-300] * 3])
    qd = np.array([[1.0] * 3, [0.0] * 3, [0.0] * 3, [1e-300] * 3, [-3.0] * 3, [2.0] * 3])
    state = np.zeros((6, 0))
    ns = NonsingularTerminalSMC().step(state, q, qd, q_d, 0.0 * q, 0.0 * q, 1e-3).tau
    assert np.isfinite(ns).all() and np.abs(ns).max() < 500.0
    ts = TerminalSMC(eps=1e-12).step(state, q, qd, q_d, 0.0 * q, 0.0 * q, 1e-3).tau
    assert np.abs(ts[0]).max() > 100 * np.abs(ns[0]).max()      # e = 1e-10, ed = -1


# ------------------------------------------------------------------------- reaching laws
def test_fixed_time_reaching_is_bounded_whatever_the_initial_distance():
    """Polyakov's bound 1/(k1 (1-a)) + 1/(k2 (b-1)) holds for steps spanning three decades
    of S(0); the constant-plus-proportional law's reaching time grows with S(0)."""
    law = FixedTimeSMC(K_a=0.0)
    bound = max(law.settling_bound())
    times = []
    for size in (0.02, 0.2, 2.0, 20.0):
        S = _run(law, reference=Step(final=size), duration=4.0).diagnostics["S"][0]
        times.append(max(_first(np.abs(S[STEP_ROW:, j]) <= 1e-3 * 5.0 * size)
                         for j in range(3)) * 1e-3)
    assert max(times) <= bound
    exp_times = []
    for size in (0.2, 20.0):
        S = _run(ExponentialReaching(eps=1.0, k=1.0, phi=1e-3), reference=Step(final=size),
                 duration=12.0).diagnostics["S"][0]
        exp_times.append(_first(np.abs(S[STEP_ROW:, 0]) <= 1e-3 * 5.0 * size) * 1e-3)
    assert exp_times[1] > exp_times[0] + 1.0


def test_exponential_reaching_time_and_identity_with_smc():
    """S' = -eps - k S outside the layer reaches phi at ln((k S0 + eps)/(k phi + eps)) / k
    (Gao & Hung); the law is SMC in acceleration units with K = eps, K_D = k, bit for bit."""
    law = ExponentialReaching(eps=20.0, k=2.0, phi=0.05)
    tr = _run(law, disturbance=NOISE, seed=4)
    smc = _run(SMC(lam=5.0, K=20.0, K_D=2.0, phi=0.05, gain_units="acceleration"),
               disturbance=NOISE, seed=4)
    np.testing.assert_array_equal(tr.tau, smc.tau)
    quiet = _run(law)
    S = quiet.diagnostics["S"][0]
    for j in range(3):
        s0 = S[STEP_ROW, j]
        t = _first(np.abs(S[STEP_ROW:, j]) <= 0.05) * 1e-3
        assert t == pytest.approx(math.log((2.0 * s0 + 20.0) / (2.0 * 0.05 + 20.0)) / 2.0,
                                  rel=0.01, abs=2e-3)


def test_power_rate_reaching_time_grows_with_the_exponents_power():
    """t_r = |S0|^(1-alpha) / (k (1-alpha)): reaching time as the (1-alpha)-th power of the
    initial distance (Gao & Hung), measured for two step sizes and two exponents."""
    for alpha in (0.3, 0.7):
        law = PowerRateReaching(k=10.0, alpha=alpha)
        for size in (0.5, 5.0):
            S = _run(law, reference=Step(final=size), duration=5.0).diagnostics["S"][0]
            s0, thr = S[STEP_ROW, 1], 1e-3 * S[STEP_ROW, 1]
            t = _first(np.abs(S[STEP_ROW:, 1]) <= thr) * 1e-3
            expected = (s0 ** (1 - alpha) - thr ** (1 - alpha)) / (10.0 * (1 - alpha))
            assert t == pytest.approx(expected, rel=0.02, abs=2e-3), (alpha, size)


# ------------------------------------------------------------------- higher-order laws
def test_twisting_shrinks_each_half_turn_by_its_contraction():
    """For S'' = -r1 sign S - r2 sign S' each peak of |S| is (r1 - r2)/(r1 + r2) of the one
    before (Levant's twisting); here r2 = rho r1."""
    rho = 0.4
    tr = _run(Twisting(lam=5.0, r1=400.0, rho=rho), duration=4.0)
    S = tr.diagnostics["S"][0, STEP_ROW:, 0]
    peaks = []
    for k in range(1, S.size - 1):
        if abs(S[k]) >= abs(S[k - 1]) and abs(S[k]) > abs(S[k + 1]) and abs(S[k]) > 1e-3:
            if not peaks or np.sign(S[k]) != np.sign(peaks[-1]):
                peaks.append(S[k])
    ratios = [abs(b / a) for a, b in zip(peaks, peaks[1:4])]
    assert len(ratios) == 3
    np.testing.assert_allclose(ratios, (1 - rho) / (1 + rho), rtol=0.05)
    w = tr.diagnostics["w"][0]
    assert np.abs(np.diff(w, axis=0)).max() <= 400.0 * (1 + rho) * 1e-3 * (1 + 1e-12)


def test_quasi_continuous_regularised_at_the_origin_does_not_chatter_at_rest():
    """Levant's law is discontinuous at e = ed = 0, where the sampled loop sits at rest, so
    it chatters there like sign-SMC; with epsilon > 0 it is continuous at the origin too:
    on the paper's step at 1 kHz (exact model) the torque's TV over the last second falls
    by over 100x on every joint while the error stays settled (measured: 1.6e5 / 3.7e5 /
    7.0e4 against 631 / 1558 / 354 N m/s; |e| <= 4.9e-5 and 1.3e-6 rad).  A law whose
    epsilon were not in its denominator would chatter as before and fail."""
    def last_second(law):
        tr = _run(law, duration=6.0)
        tail = slice(tr.t.size - 1000, None)
        return (np.abs(np.diff(tr.tau[0, tail], axis=0)).sum(axis=0),
                np.abs(tr.e[0, tail]).max(axis=0))
    tv0, e0 = last_second(QuasiContinuous())
    tv, e = last_second(QuasiContinuous(epsilon=0.2))
    assert np.all(tv < tv0 / 100), (tv, tv0)
    assert np.all(e0 < 1e-4) and np.all(e < 1e-4), (e0, e)


def test_quasi_continuous_converges_in_finite_time_scaling_with_homogeneity():
    """nu(k^2 e, k ed) = nu(e, ed): four times the step takes twice the time to the same
    relative error (Levant 2005); |nu| <= alpha always."""
    law = QuasiContinuous(alpha=50.0, beta=2.0)
    times = []
    for size in (1.25, 5.0):
        tr = _run(law, reference=Step(final=size), duration=6.0)
        assert np.abs(tr.diagnostics["nu"]).max() <= 50.0 * (1 + 1e-15)
        e = tr.e[0, STEP_ROW:, 2]
        times.append(_first(np.abs(e) <= 1e-3 * size) * 1e-3)
    assert times[1] / times[0] == pytest.approx(2.0, rel=0.03)


# ----------------------------------------------------------- integral, observer, TDE, fuzzy
def test_integral_smc_has_no_reaching_phase():
    """S(0) = 0 by construction (Utkin & Shi): on a moving reference (ed(0) != 0) and under
    a disturbance below K_a, |S| never leaves the layer; the PD's response is kept."""
    ref = Sine(amplitude_=(1.0, 0.5, 0.5), frequency=(0.5, 0.5, 0.5))
    dist = SinusoidalDisturbance(amplitude=(1.0, 1.0, 1.0), frequency=(2.0, 3.0, 5.0))
    ism = _run(IntegralSMC(K_a=40.0, phi=0.05), reference=ref, disturbance=dist)
    S = ism.diagnostics["S"][0]
    assert abs(S[0]).max() < 1e-12 and np.abs(S).max() <= 0.05
    ct = _run(ComputedTorque(), reference=ref, disturbance=dist)
    late = ism.t >= 2.0                  # the PD's own transient (rate 10 /s) has died out
    assert np.abs(ism.e[0, late]).max() < 0.2 * np.abs(ct.e[0, late]).max()


def test_disturbance_observer_estimates_the_disturbance_and_removes_its_error():
    """delta^' = L (delta - delta^): under a nearly constant torque the estimate reaches
    delta = -M(q)^-1 d (the disturbance adds to the torque; e = q_d - q), and with K_a below the disturbance the error still vanishes (it does not
    under SMC with the same gain)."""
    d = SinusoidalDisturbance(amplitude=(4.0, 8.0, 3.0), frequency=(1e-4,) * 3,
                              phase=(math.pi / 2,) * 3)
    law = DOBSMC(K_a=1.0, L=20.0)
    tr = _run(law, disturbance=d, duration=8.0)
    q_end = tr.q[0, -1]
    delta = -np.linalg.solve(Puma560().mass_matrix(q_end), tr.d[0, -1])
    np.testing.assert_allclose(tr.diagnostics["delta_hat"][0, -1], delta, rtol=0.01)
    smc = _run(SMC(lam=5.0, K=1.0, phi=0.05, gain_units="acceleration"), disturbance=d,
               duration=8.0)
    assert np.abs(tr.e[0, -1]).max() < 1e-3 * np.abs(smc.e[0, -1]).min()


def test_time_delay_estimation_needs_hsias_condition():
    """Mbar below 2 M keeps the estimate's error recursion stable (the error converges
    with no model); Mbar well above it makes the plain estimator's loop diverge (the
    default 20 Hz filter holds this one: tests/test_windup.py has the range)."""
    good = _run(TDESMC(m_scale=0.5), disturbance=NOISE, seed=1)
    assert np.abs(good.e[0, -1]).max() < 1e-3
    # at rest the estimate is the whole load (gravity): no offset is left to the sliding term
    quiet = _run(TDESMC(m_scale=0.5))
    assert np.abs(quiet.diagnostics["S"][0, -1]).max() < 1e-9
    np.testing.assert_allclose(quiet.diagnostics["H"][0, -1], quiet.tau[0, -1], atol=1e-6)
    assert np.abs(quiet.tau[0, -1]).max() > 1.0                # there is a load to carry
    with pytest.raises(SimulationError):
        _run(TDESMC(m_scale=4.0, accel_cutoff=(0.0,) * 3))


def test_fuzzy_layer_with_half_spacing_is_the_saturation_and_softer_spacing_chatters_less():
    """kappa = 1/2 puts the rule base's singletons where sat's line passes: the same law;
    kappa < 1/2 lowers the gain near S = 0, and the torque's variation falls."""
    kw = dict(disturbance=NOISE, seed=2, duration=6.0)
    sat = simulate(SMC(K=50.0), **kw)
    half = simulate(FuzzySMC(K=50.0, kappa=0.5), **kw)
    np.testing.assert_allclose(half.tau, sat.tau, atol=1e-9)
    soft = simulate(FuzzySMC(K=50.0, kappa=0.15), **kw)
    assert (soft.metrics.tv_per_s < sat.metrics.tv_per_s).all()


# ------------------------------------------------------------------------ Slotine-Li
SMOOTH = Sine(amplitude_=(0.5, 0.4, 0.4), frequency=(0.3, 0.4, 0.5), phase=(0.0, 1.0, 2.0))


def _christoffel_regressor(model, q, qd, qd_r, qdd_r, h=1e-6):
    """M(q) qdd_r + C(q, qd) qd_r with C from the Christoffel symbols of M, by central
    differences of the model's mass matrix (independent of the law's polarisation)."""
    n = q.size
    dM = np.stack([(np.asarray(model.mass_matrix(q + h * np.eye(n)[k]))
                    - np.asarray(model.mass_matrix(q - h * np.eye(n)[k]))) / (2 * h)
                   for k in range(n)], axis=-1)              # dM[i, j, k] = dM_ij / dq_k
    gam = 0.5 * (dM + dM.transpose(0, 2, 1) - dM.transpose(2, 0, 1))
    return np.asarray(model.mass_matrix(q)) @ qdd_r + np.einsum("ijk,j,k->i", gam, qd_r, qd)


@pytest.mark.parametrize("arm_name", [None, "planar-2"])
def test_slotine_li_regressor_is_the_christoffel_form(arm_name):
    """Y_d = M^ qdd_r + C^(q, qd) qd_r with the Christoffel C (the one that makes M' - 2C
    skew, which the proof needs), Y_g = G^(q): on the AKB model and on an RNEA arm."""
    from ltsmc import arms
    from ltsmc.controllers import SlotineLi
    if arm_name is None:
        law, ref = SlotineLi(), SMOOTH
    else:
        law = SlotineLi(model=arms.load(arm_name))
        ref = Sine(amplitude_=(0.5, 0.4), frequency=(0.3, 0.4), phase=(0.0, 1.0), joints=2)
    tr = _run(law, reference=ref, duration=2.0)
    d, lam = tr.diagnostics, np.array(law.lam)
    for k in (100, 700, 1500):
        q, qd = tr.q[0, k], tr.qd[0, k]
        r, rd, rdd = ref.evaluate(tr.t[k])
        S = lam * (r - q) + (rd - qd)
        want = _christoffel_regressor(law.model, q, qd, qd + S, rdd + lam * (rd - qd))
        np.testing.assert_allclose(d["Y_d"][0, k], want, rtol=1e-6, atol=1e-6)
        grav = getattr(law.model, "gravity_torque", getattr(law.model, "gravity", None))
        np.testing.assert_allclose(d["Y_g"][0, k], np.asarray(grav(q)), rtol=1e-9,
                                   atol=1e-12)


def _slotine_li_energy(law, tr, theta_true):
    """V = 1/2 S^T M S + 1/2 (theta^ - theta)^T Gam^-1 (theta^ - theta) per sample, and
    the integral of S^T K_D S dt up to each sample."""
    d = tr.diagnostics
    S, gam, kd = d["S"][0], np.array(law.Gam), np.array(law.K_D)
    err = (d["theta_d"][0] - theta_true[0]) ** 2 + (d["theta_g"][0] - theta_true[1]) ** 2
    V = theta_true[0] * np.ravel(d["V"][0]) + 0.5 * (err / gam).sum(-1)
    dt = tr.t[1] - tr.t[0]
    spent = np.concatenate([[0.0], np.cumsum((kd * S * S).sum(-1)[:-1]) * dt])
    return V, spent


@pytest.mark.parametrize("factor", [1.0, 1.5])
def test_slotine_li_lyapunov_function_falls_by_exactly_the_damping(factor):
    """Slotine & Li's proof, measured: the plant's inertia is ``factor`` x the model's (an
    error the regressor spans, theta = (factor, 1)); V = 1/2 S^T M S + 1/2 theta~^T Gam^-1
    theta~ never rises and falls by the integral of S^T K_D S (to 0.5 %, the sampling); the
    adaptation tracks better than the same law with its estimates frozen."""
    from ltsmc.controllers import SlotineLi
    from ltsmc.plant.uncertainty import Scale
    law = SlotineLi(gamma=0.2, theta_bounds=(0.0, 10.0))
    tr = _run(law, reference=SMOOTH, duration=10.0, uncertainty=Scale(factor))
    V, spent = _slotine_li_energy(law, tr, (factor, 1.0))
    assert np.diff(V).max() <= 1e-6 * V[0]
    assert abs(V[-1] - V[0] + spent[-1]) <= 5e-3 * spent[-1]
    assert V[-1] < 0.2 * V[0]
    if factor != 1.0:
        frozen = _run(SlotineLi(gamma=1e-9, theta_bounds=(0.0, 10.0)), reference=SMOOTH,
                      duration=10.0, uncertainty=Scale(factor))
        late = slice(-2000, None)
        assert np.abs(tr.e[0, late]).max() < 0.6 * np.abs(frozen.e[0, late]).max()


def test_slotine_li_projection_keeps_the_estimates_in_their_box():
    """theta^ stays inside theta_bounds (a box projection) on the paper's step."""
    from ltsmc.controllers import SlotineLi
    d = _run(SlotineLi(theta_bounds=(0.8, 1.25))).diagnostics
    for key in ("theta_d", "theta_g"):
        assert d[key].min() >= 0.8 and d[key].max() <= 1.25
    assert d["theta_d"].min() == 0.8 or d["theta_d"].max() == 1.25     # it is reached


def test_an_arm_file_sets_a_laws_option_but_never_one_the_user_gave():
    """[defaults.ltsmc] switching = "sat" on the Panda replaces the paper's sign only when
    the user left it at its default; an explicit "sign" (the same name) is kept."""
    from ltsmc import arms
    from ltsmc.controllers import LTSMC
    panda = arms.load("panda")
    assert LTSMC(model=panda).switching == "sat"
    assert LTSMC(model=panda, switching="sign").switching == "sign"
    assert LTSMC().switching == "sign"                                  # the paper's PUMA


# --------------------------------------------------------------------------- identity
@pytest.mark.parametrize("name", sorted(registry.shipped()))
def test_every_shipped_law_cites_its_source_and_declares_units_and_a_space(name):
    cls = registry.shipped()[name]
    assert len(cls.citation) > 40 and any(str(y) in cls.citation for y in range(1980, 2026))
    declared = {k for k, _ in cls.gains}
    from dataclasses import fields
    settable = {f.name for f in fields(cls)} - {"model"}
    assert set(cls.units) >= (declared & settable)
    assert set(cls.tuning_space) <= settable
    assert cls.__doc__ and cls.__module__.startswith("ltsmc.controllers.")


# ------------------------------------------------------------------- every arm, defaults
def _in_range_step(arm):
    """A step from the middle of every joint's range by a fifth of its half-width."""
    lo, hi = np.array([l.qlim for l in arm.description.links]).T
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    n = arm.n
    return Step(initial=tuple(mid), final=tuple(mid + 0.2 * half), time=0.5, joints=n), \
        0.2 * half


@pytest.mark.slow
@pytest.mark.parametrize("arm_name", ["planar-2", "puma560-6", "panda"])
@pytest.mark.parametrize("name", sorted(registry.shipped()))
def test_every_law_converges_with_its_defaults_on_every_shipped_arm(name, arm_name):
    """The done-when of the family: each shipped law with its defaults (class defaults, or
    the arm file's [defaults]) settles a step inside the joints' ranges, no disturbance."""
    from ltsmc import arms
    arm = arms.load(arm_name)
    ref, size = _in_range_step(arm)
    cls = registry.shipped()[name]
    kw = {"step_size": tuple(size)} if "step_size" in {f for f in cls.from_scenario} else {}
    tr = simulate(cls(model=arm, **kw), ref, duration=6.0, metrics=False)
    settled = (np.abs(tr.e[0, -1]) <= 0.02 * size).all()
    assert settled, np.abs(tr.e[0, -1]) / size


# On the paper's PUMA each law's kernel is the one its golden trajectory and its property
# tests above compile (the same law, provider, shape and flags); on ``planar-2`` (the
# rigid-body provider) each is a kernel of its own, 20-66 s of compile apiece on the 2-core
# machine, 13 of them: -m slow.  The laws meet the rigid-body provider in the default suite
# through SMC and the four laws of test_arm_simulation, Slotine-Li, and a user's law.
FAMILY = sorted(set(registry.shipped()) - {
    "smc", "ltsmc", "computed-torque", "super-twisting", "adaptive-smc"})


@pytest.mark.parametrize("arm_name", [None, pytest.param("planar-2", marks=pytest.mark.slow)])
@pytest.mark.parametrize("name", FAMILY)
def test_each_new_law_is_the_same_in_the_compiled_engine_and_numpy_on_an_arm(name, arm_name):
    """The compiled n-joint kernel and the numpy loop run the law's one function: the same
    trajectories, torques and diagnostics, bit for bit, on the AKB PUMA and on an RNEA
    arm."""
    from ltsmc import arms
    cls = registry.shipped()[name]
    if arm_name is None:
        law = cls
        ref = Step(final=(1.0, 0.5, 0.5), time=0.1)
    else:
        arm = arms.load(arm_name)
        law = lambda: cls(model=arm)                          # noqa: E731
        ref = Step(final=(1.0, 0.5), time=0.1, joints=2)
    kw = dict(duration=0.3, batch=2, disturbance=BandLimitedWhiteNoise(rms=0.5), seed=3,
              reference=ref, metrics=False)
    a = simulate(law(), engine_name="reference", **kw)
    b = simulate(law(), **kw)
    assert b.info["engine"] == "fast"
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    for k in a.diagnostics:
        np.testing.assert_array_equal(a.diagnostics[k], b.diagnostics[k])


def test_ltsmc_laws_lists_every_law_with_its_source_and_shows_one(capsys):
    from ltsmc.cli import main
    assert len(registry.shipped()) >= 15
    assert main(["laws"]) == 0
    out = capsys.readouterr().out
    for name, cls in registry.shipped().items():
        assert f"\n{name} " in "\n" + out and cls.citation.split(",")[0] in out
    assert f"{len(registry.shipped())} laws" in out
    assert main(["laws", "twisting"]) == 0
    page = capsys.readouterr().out
    for part in ("r1", "rad/s^3", "default on panda", "tuned in 1 .. 5000", "equations:",
                 "Levant"):
        assert part in page
    assert main(["laws", "no-such-law"]) == 2
    assert capsys.readouterr().err.startswith("error: law: not a registered law")


def test_a_tuning_without_a_space_table_tunes_the_laws_declared_space():
    from ltsmc.tuning.spec import parse_tuning
    data = {"name": "t", "base": "paper-smc-noise", "tune": {"laws": ["twisting", "tde-smc"],
            "budget": 16, "population": 8}, "objective": {"itae": 1.0},
            "space": {"tde-smc": {"type": "tde-smc"}}}
    tu = parse_tuning(data)
    assert [p.key for p in tu.params["twisting"]] == list(Twisting.tuning_space)
    assert [p.key for p in tu.params["tde-smc"]] == list(TDESMC.tuning_space)
    assert tu.table["space"]["twisting"] == Twisting.tuning_space      # hashed as resolved
