"""Agreement with an independent rigid-body library (roboticstoolbox-python, spec §8.2-8.3).

The link-level AKB arm (Corke's ``mdl_puma560akb`` data) is built as a modified-DH
``DHRobot``.  Its recursive Newton-Euler dynamics are fitted with the explicit model's
trigonometric basis; the explicit equations evaluated with the fitted constants must then
reproduce ``rne`` to near machine precision (the basis is complete), and the fitted
constants must equal the spec's printed "link-consistent" set to its printed digits.
"""

import warnings

import numpy as np
import pytest

from ltsmc.models import Puma560, Puma560Constants



def _toolbox_module():
    """roboticstoolbox, or skip with the reason (an optional extra; the link data and the
    fit below do not need it, and test_arms uses them without it)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pytest.importorskip("roboticstoolbox",
                                   reason="roboticstoolbox-python is not installed "
                                   "(pip install ltsmc[rtb])")

PUB = Puma560Constants.published()
GEAR = (-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686)


def akb_link_data(izz3: float = 0.066):
    """Spec §3.1 modified-DH frames ``(alpha, a, d)`` and §8.2 link data (mass, COM,
    principal inertias about the COM) of the 6-link AKB arm, as fresh lists."""
    geo = [(0.0, 0.0, 0.0), (-np.pi / 2, 0.0, 0.2435), (0.0, 0.4318, -0.0934),
           (np.pi / 2, -0.0203, 0.4331), (-np.pi / 2, 0.0, 0.0), (np.pi / 2, 0.0, 0.0)]
    mass = [0.0, 17.4, 4.8, 0.82, 0.34, 0.09]
    com = [(0, 0, 0), (0.068, 0.006, -0.016), (0, -0.070, 0.014), (0, 0, -0.019), (0, 0, 0),
           (0, 0, 0.032)]
    inertia = [(0, 0, 0.35), (0.13, 0.524, 0.539), (0.066, 0.0125, izz3),
               (1.8e-3, 1.8e-3, 1.3e-3), (0.3e-3, 0.3e-3, 0.4e-3), (0.15e-3, 0.15e-3, 0.04e-3)]
    return geo, mass, com, inertia


def akb_link_level_arm(izz3: float = 0.066, corke_jm: bool = False, payload: float = 0.0):
    """Spec §3.1 frames and §8.2 link data.  By default Jm = Im / G^2, so that the toolbox's
    reflected motor inertia equals AKB's identified Im exactly (spec §7.6); with
    ``corke_jm`` the motor inertias of ``mdl_puma560akb`` (as in the spec's §8.2 tables)."""
    if corke_jm:
        jm = [291e-6, 409e-6, 299e-6, 35e-6, 35e-6, 35e-6]
    else:
        jm = [PUB.Im1 / GEAR[0] ** 2, PUB.Im2 / GEAR[1] ** 2, PUB.Im3 / GEAR[2] ** 2, 35e-6,
              35e-6, 35e-6]
    geo, mass, com, inertia = akb_link_data(izz3)
    if payload:
        # a point mass at the origin of frame 6, which is the wrist centre with the wrist
        # locked: combine it with link 6 (new COM on its z axis, parallel-axis theorem)
        m6, rz6 = mass[5], com[5][2]
        cz = m6 * rz6 / (m6 + payload)
        ixx = inertia[5][0] + m6 * (rz6 - cz) ** 2 + payload * cz**2
        mass[5], com[5] = m6 + payload, (0, 0, cz)
        inertia[5] = (ixx, ixx, inertia[5][2])
    tb = _toolbox_module()
    links = [tb.RevoluteMDH(alpha=al, a=a, d=d, m=m, r=list(r), I=[*I, 0, 0, 0], Jm=j,
                            G=g, B=0.0, Tc=[0.0, 0.0])
             for (al, a, d), m, r, I, j, g in zip(geo, mass, com, inertia, jm, GEAR)]
    robot = tb.DHRobot(links, name="AKB link level")
    robot.gravity = [0, 0, -9.81]
    return robot


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(0)
    n = 500
    q = rng.uniform(-np.pi, np.pi, (n, 3))
    qd = rng.uniform(-2, 2, (n, 3))
    qdd = rng.uniform(-5, 5, (n, 3))
    return q, qd, qdd


def _six(x):
    return np.concatenate([x, np.zeros(3)])


def _toolbox(samples, **kw):
    robot = akb_link_level_arm(**kw)
    q, qd, qdd = samples
    M = np.stack([robot.inertia(_six(x))[:3, :3] for x in q])
    G = np.stack([robot.gravload(_six(x))[:3] for x in q])
    tau = np.stack([robot.rne(_six(a), _six(b), _six(c))[:3] for a, b, c in zip(q, qd, qdd)])
    return M, G, tau


@pytest.fixture(scope="module")
def toolbox(samples):
    return _toolbox(samples)


def _fit(basis, y):
    coef, *_ = np.linalg.lstsq(np.stack(basis, -1), y, rcond=None)
    resid = np.abs(np.stack(basis, -1) @ coef - y).max()
    return coef, resid


def fitted_constants(q, M, G) -> tuple[Puma560Constants, float]:
    """Structure test of spec §8.3: least-squares fit of the explicit basis."""
    q2, q3 = q[:, 1], q[:, 2]
    s2, c2, s3, c3 = np.sin(q2), np.cos(q2), np.sin(q3), np.cos(q3)
    s23, c23 = np.sin(q2 + q3), np.cos(q2 + q3)
    one = np.ones_like(q2)
    k11, r1 = _fit([one, c2**2, s23**2, s23 * c23, s2 * c2, c2 * s23, c2 * c23], M[:, 0, 0])
    k12, r2 = _fit([s2, c2, s23, c23], M[:, 0, 1])
    k22, r3 = _fit([one, s3, c3], M[:, 1, 1])
    k23, r4 = _fit([one, s3, c3], M[:, 1, 2])
    kg, r5 = _fit([s2, c2, s23, c23], G[:, 1])
    P = PUB  # constants that only enter in fixed combinations keep their published values
    i6 = k23[0] - 2 * P.I15
    fitted = PUB.with_overrides(
        I1=k11[0] - P.Im1, I3=k11[1], I7=k11[2] - P.I21 - 2 * P.I15, I10=k11[3] - 2 * P.I22,
        I11=k11[4], I5=k11[5] / 2 - P.I16, I12=k11[6] / 2,
        I4=k12[0], I9=k12[1], I13=k12[2], I8=k12[3] + P.I18,
        I6=i6, I2=k22[0] - P.Im2 - i6 - 2 * P.I15,
        g3=kg[0], g1=kg[1], g2=kg[2] - P.g5, g4=kg[3])
    return fitted, max(r1, r2, r3, r4, r5)


def test_basis_is_complete_and_reproduces_rne(samples, toolbox):
    q, qd, qdd = samples
    M, G, tau = toolbox
    fitted, resid = fitted_constants(q, M, G)
    assert resid < 1e-12  # spec: 1.2e-13, no term missing
    ours = Puma560(fitted)
    np.testing.assert_allclose(ours.mass_matrix(q), M, atol=1e-12)
    np.testing.assert_allclose(ours.gravity(q), G, atol=1e-12)
    # full inverse dynamics incl. every Coriolis and centrifugal term (spec: 1.3e-13 N m)
    assert np.abs(ours.inverse_dynamics(q, qd, qdd) - tau).max() < 1e-11
    # shared coefficients agree across elements, as §4 requires
    q3 = q[:, 2]
    np.testing.assert_allclose(M[:, 2, 2], PUB.Im3 + fitted.I6 + 2 * PUB.I15, atol=1e-12)
    assert np.ptp(M[:, 2, 2]) < 1e-12
    np.testing.assert_allclose(M[:, 0, 2], (fitted.I8 - fitted.I18) * np.cos(q[:, 1] + q3)
                               + fitted.I13 * np.sin(q[:, 1] + q3), atol=1e-12)


def test_printed_link_consistent_set_matches_the_fit(samples, toolbox):
    q, _, _ = samples
    M, G, _ = toolbox
    fitted, _ = fitted_constants(q, M, G)
    printed = Puma560Constants.link_consistent()
    for name in ("I1", "I2", "I3", "I4", "I5", "I6", "I7", "I8", "I9", "I10", "I11", "I12",
                 "I13", "g1", "g2", "g3", "g4"):
        p, f = getattr(printed, name), getattr(fitted, name)
        # printed to 5 significant digits
        assert abs(p - f) <= 6e-5 * abs(p) + 1e-9, (name, p, f)


def test_published_constants_differ_as_documented(samples, toolbox):
    """Spec §7.5: I1 and I3 sit 0.123 and 0.222 below the link data; §8.2 tables (built
    with Corke's motor inertias, Izz3 = 0.066) give the published model's residuals."""
    q, qd, qdd = samples
    fitted, _ = fitted_constants(q, *toolbox[:2])
    M, G, tau = _toolbox(samples, corke_jm=True)
    assert fitted.I1 - PUB.I1 == pytest.approx(0.123, abs=2e-3)
    assert fitted.I3 - PUB.I3 == pytest.approx(0.222, abs=2e-3)
    # spec §8.2 tables (Izz3 = 0.066): max |dm11| 0.347, |dG2| 0.049, |dG3| 0.014 N m
    pub = Puma560()
    assert np.abs(pub.mass_matrix(q)[:, 0, 0] - M[:, 0, 0]).max() == pytest.approx(0.347, abs=2e-3)
    dG = np.abs(pub.gravity(q) - G).max(axis=0)
    assert dG[1] == pytest.approx(0.049, abs=2e-3) and dG[2] == pytest.approx(0.014, abs=2e-3)
    dtau = np.abs(pub.inverse_dynamics(q, qd, qdd) - tau).max(axis=0)
    np.testing.assert_allclose(dtau, [1.97, 0.53, 0.18], atol=0.02)
    # replacing only I3 by the link value removes most of the velocity-term gap (§7.5)
    zero = np.zeros_like(qdd)
    gap = lambda m: np.abs(m.inverse_dynamics(q, qd, zero) - m.gravity(q)
                           - (Puma560(fitted).inverse_dynamics(q, qd, zero)
                              - Puma560(fitted).gravity(q))).max()
    assert gap(pub) == pytest.approx(0.79, abs=0.01)
    assert gap(Puma560(PUB.with_overrides(I3=1.602))) < 0.01


@pytest.mark.parametrize("mass", [0.5, 2.5])
def test_payload_at_the_wrist_centre_matches_rne(samples, mass):
    """The payload increments of the lumped constants equal what the recursive Newton-Euler
    model of the same arm with the mass added gives: M, G and full torques."""
    q, qd, qdd = samples
    n = 100
    q, qd, qdd = q[:n], qd[:n], qdd[:n]
    without = _toolbox((q, qd, qdd))
    with_p = _toolbox((q, qd, qdd), payload=mass)
    ours0, ours1 = Puma560(PUB), Puma560(PUB.with_payload(mass))
    np.testing.assert_allclose(ours1.mass_matrix(q) - ours0.mass_matrix(q),
                               with_p[0] - without[0], atol=1e-12)
    np.testing.assert_allclose(ours1.gravity(q) - ours0.gravity(q), with_p[1] - without[1],
                               atol=1e-11)
    np.testing.assert_allclose(ours1.inverse_dynamics(q, qd, qdd) - ours0.inverse_dynamics(q, qd, qdd),
                               with_p[2] - without[2], atol=1e-11)
    assert np.abs(with_p[2] - without[2]).max() > 0.1 * mass  # the payload matters
