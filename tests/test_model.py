"""Physics of the explicit PUMA 560 model: SPD inertia, Christoffel consistency, energy."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ltsmc.models import POSES, Puma560, Puma560Constants
from ltsmc.util.validation import ParameterError
from conftest import random_q, tolerance_draws

angles = arrays(np.float64, (3,), elements=st.floats(-2 * np.pi, 2 * np.pi))


def test_spec_nominal_values(model):
    """Spec §6 numbers: M(0), G(0) and G at "stretched"."""
    M0 = model.mass_matrix(POSES["zero"])
    expected = [[3.928, -0.1106, -0.1344], [-0.1106, 6.7735, 0.3245], [-0.1344, 0.3245, 1.1625]]
    np.testing.assert_allclose(M0, expected, atol=6e-5)
    np.testing.assert_allclose(model.gravity(POSES["zero"]), [0, -36.951, 0.249], atol=1e-12)
    np.testing.assert_allclose(model.gravity(POSES["stretched"]), [0, -45.67, -8.47], atol=6e-3)
    # exact closed forms at q = 0: m11 = Im1 + I1 + I3 + 2 I12, G2 = g1 + g4
    c = Puma560Constants()
    assert M0[0, 0] == pytest.approx(c.Im1 + c.I1 + c.I3 + 2 * c.I12, abs=1e-15)
    assert model.gravity(POSES["zero"])[1] == pytest.approx(c.g1 + c.g4, abs=1e-14)


def test_m22_uses_cos_q3_not_cos_q2(model):
    """Correction §7.1: m22 must not depend on q2 (it is the inertia about joint 2)."""
    q = np.array([[0.3, -1.0, 0.7], [0.3, 2.0, 0.7]])
    M = model.mass_matrix(q)
    assert M[0, 1, 1] == pytest.approx(M[1, 1, 1], abs=1e-15)
    c = Puma560Constants()
    expected = c.Im2 + c.I2 + c.I6 + 2 * (c.I5 * np.sin(0.7) + c.I12 * np.cos(0.7) + c.I15
                                          + c.I16 * np.sin(0.7))
    assert M[0, 1, 1] == pytest.approx(expected, abs=1e-14)


@settings(max_examples=200, deadline=None)
@given(angles)
def test_mass_matrix_symmetric_positive_definite(q):
    M = Puma560().mass_matrix(q)
    np.testing.assert_array_equal(M, M.T)
    eig = np.linalg.eigvalsh(M)
    # spec §6: eigenvalues lie in [1.08, 7.75] kg m^2 over all q
    assert eig.min() > 1.07 and eig.max() < 7.76


def test_mass_matrix_spd_within_tolerance_band(rng):
    plants = tolerance_draws(rng, 500)
    q = random_q(rng, 500)
    M = plants.mass_matrix(q)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.linalg.eigvalsh(M).min() > 0.9  # spec §8.1: worst case seen 0.97


def _dM(model, q, h=1e-6):
    """dM/dq_k by central differences, shape (..., 3(k), 3, 3)."""
    out = []
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = h
        out.append((model.mass_matrix(q + dq) - model.mass_matrix(q - dq)) / (2 * h))
    return np.stack(out, axis=-3)


@pytest.mark.parametrize("plant", ["published", "link-consistent", "draw"])
def test_christoffel_consistency(plant, rng):
    """B and C follow from M: b_ijk = dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i (j<k) and
    c_ij = dM_ij/dq_j - 1/2 dM_jj/dq_i (model spec §3.3), for any constants."""
    consts = (Puma560Constants.published().draw_within_tolerance(rng) if plant == "draw"
              else Puma560Constants.named(plant))
    model = Puma560(consts)
    for q in random_q(rng, 20):
        d = _dM(model, q)  # d[k, i, j] = dM_ij / dq_k
        B = model.coriolis_matrix(q)
        C = model.centrifugal_matrix(q)
        pairs = [(0, 1), (0, 2), (1, 2)]
        for i in range(3):
            for col, (j, k) in enumerate(pairs):
                b = d[k, i, j] + d[j, i, k] - d[i, j, k]
                assert B[i, col] == pytest.approx(b, abs=2e-8)
            for j in range(3):
                c = d[j, i, j] - 0.5 * d[i, j, j]
                assert C[i, j] == pytest.approx(c, abs=2e-8)


def test_velocity_terms_do_no_work(model, rng):
    """qd . (B v_B + C v_C) = 1/2 qd^T Mdot qd (the skew-symmetry property)."""
    q = random_q(rng, 50)
    qd = rng.uniform(-2, 2, size=(50, 3))
    h = 1e-6
    Mdot = (model.mass_matrix(q + h * qd) - model.mass_matrix(q - h * qd)) / (2 * h)
    w = model.bias(q, qd) - model.gravity(q)
    lhs = np.einsum("ni,ni->n", qd, w)
    rhs = 0.5 * np.einsum("ni,nij,nj->n", qd, Mdot, qd)
    np.testing.assert_allclose(lhs, rhs, atol=1e-7)


def test_gravity_is_gradient_of_potential(model, rng):
    q = random_q(rng, 50)
    h = 1e-6
    grad = np.stack([(model.potential_energy(q + h * e) - model.potential_energy(q - h * e))
                     / (2 * h) for e in np.eye(3)], -1)
    np.testing.assert_allclose(grad, model.gravity(q), atol=1e-7)
    assert model.potential_energy(np.zeros(3)) == 0.0


def test_inverse_and_forward_dynamics_are_inverses(model, rng):
    q, qd = random_q(rng, 100), rng.uniform(-2, 2, (100, 3))
    qdd = rng.uniform(-5, 5, (100, 3))
    tau = model.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(model.forward_dynamics(q, qd, tau), qdd, atol=1e-12)
    # and against the matrix form
    vB = np.stack([qd[:, 0] * qd[:, 1], qd[:, 0] * qd[:, 2], qd[:, 1] * qd[:, 2]], -1)
    tau2 = (np.einsum("nij,nj->ni", model.mass_matrix(q), qdd)
            + np.einsum("nij,nj->ni", model.coriolis_matrix(q), vB)
            + np.einsum("nij,nj->ni", model.centrifugal_matrix(q), qd**2) + model.gravity(q))
    np.testing.assert_allclose(tau, tau2, atol=1e-12)
    np.testing.assert_allclose(model.forward_dynamics(q, qd, tau),
                               np.linalg.solve(model.mass_matrix(q), (tau - model.bias(q, qd))
                                               [..., None])[..., 0], atol=1e-12)


def test_batch_and_broadcast_shapes(model, rng):
    q = rng.uniform(-1, 1, (4, 5, 3))
    assert model.mass_matrix(q).shape == (4, 5, 3, 3)
    assert model.gravity(q).shape == (4, 5, 3)
    assert model.kinetic_energy(q, q).shape == (4, 5)
    single = np.stack([model.mass_matrix(x) for x in q.reshape(-1, 3)]).reshape(4, 5, 3, 3)
    np.testing.assert_array_equal(model.mass_matrix(q), single)
    # a batch of plants broadcasts against a batch of configurations
    plants = tolerance_draws(rng, 5)
    assert plants.mass_matrix(q).shape == (4, 5, 3, 3)
    for b in range(5):
        one = Puma560(plants.params[b])
        np.testing.assert_array_equal(plants.mass_matrix(q)[:, b], one.mass_matrix(q[:, b]))


@pytest.mark.parametrize("bad, match", [
    (np.zeros(2), "trailing axis of length 3"),
    (np.zeros((4, 6)), "trailing axis of length 3"),
    (np.array([0.0, np.nan, 0.0]), "finite"),
    (np.array([0.0, np.inf, 0.0]), "finite"),
    (5.0, "trailing axis"),
])
def test_bad_input_is_a_clear_error(model, bad, match):
    with pytest.raises(ValueError, match=match) as info:
        model.mass_matrix(bad)
    assert str(info.value).startswith("q:")
    with pytest.raises(ParameterError, match="qd"):
        model.bias(np.zeros(3), bad)


def test_constants_validation_and_sets():
    with pytest.raises(ParameterError, match="I3: must be finite"):
        Puma560Constants(I3=float("nan"))
    with pytest.raises(ParameterError, match="overrides.I99"):
        Puma560Constants().with_overrides(I99=1.0)
    with pytest.raises(ParameterError, match="constants"):
        Puma560Constants.named("nonsense")
    lc = Puma560Constants.link_consistent()
    assert lc.I3 == 1.6019 and lc.Im1 == Puma560Constants().Im1
    s = Puma560Constants().scaled(2.0)
    assert s.I1 == 2 * 1.43 and s.Im2 == 2 * 4.71 and s.g1 == -37.2
