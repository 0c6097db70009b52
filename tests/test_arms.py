"""Arms with n joints: the generic rigid-body algorithms (RNEA, CRBA, forward dynamics)
against roboticstoolbox-python, closed forms, the explicit PUMA model and physics.

roboticstoolbox is an optional extra: the two tests that compare with it skip, saying so,
when it is missing; the physics tests (mass matrix, Christoffel consistency, energy) run
without it.
"""

import math
import warnings

import numpy as np
import pytest

from ltsmc import arms
from ltsmc.util.validation import ParameterError
from ltsmc.arms.arm import lock_joints
from ltsmc.arms.description import ArmDescription, Link
from ltsmc.arms.interop import to_roboticstoolbox as to_rtb


def _rtb():
    """roboticstoolbox, or skip the test with the reason (an optional extra)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pytest.importorskip("roboticstoolbox",
                                   reason="roboticstoolbox-python is not installed "
                                   "(pip install ltsmc[rtb])")

GENERIC = ["planar-2", "puma560-6", "panda"]
N_STATES = 100


def _states(n, count=N_STATES, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, (count, n)), rng.uniform(-2, 2, (count, n)),
            rng.uniform(-5, 5, (count, n)))


def _rtb_dynamics(robot, q, qd, qdd):
    M = np.stack([robot.inertia(x) for x in q])
    G = np.stack([robot.gravload(x) for x in q])
    tau = np.stack([robot.rne(a, b, c) for a, b, c in zip(q, qd, qdd)])
    return M, G, tau


@pytest.mark.parametrize("name", GENERIC)
def test_generic_dynamics_match_roboticstoolbox(name):
    """RNEA, CRBA and gravity equal the toolbox's rne, inertia and gravload of the same
    description at 100 random states, to 1e-10."""
    arm = arms.load(name)
    q, qd, qdd = _states(arm.n)
    _rtb()
    M, G, tau = _rtb_dynamics(to_rtb(arm.description), q, qd, qdd)
    np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=1e-10)
    np.testing.assert_allclose(arm.gravity_torque(q), G, rtol=0, atol=1e-10)
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), tau, rtol=0, atol=1e-10)
    assert np.abs(tau).max() > 1.0          # the comparison is not of zeros


@pytest.mark.parametrize("name, model", [("puma560-6", "Puma560"), ("panda", "Panda")])
def test_shipped_data_match_the_toolbox_models(name, model):
    """Our transcription of the published data against the toolbox's own models
    (independently typed): the PUMA's consensus set with Jm and G, the Panda's Gaz et al.
    parameters.  Friction off on the toolbox side (our arm files carry none)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = getattr(_rtb().models.DH, model)().nofriction(coulomb=True, viscous=True)
    arm = arms.load(name)
    q, qd, qdd = _states(arm.n, 30, seed=1)
    M, G, tau = _rtb_dynamics(robot, q, qd, qdd)
    np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=1e-10)
    np.testing.assert_allclose(arm.gravity_torque(q), G, rtol=0, atol=1e-10)
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), tau, rtol=0, atol=1e-10)
    np.testing.assert_allclose(arm.qlim, robot.qlim.T, atol=1e-4)


def test_planar_2_matches_the_closed_form():
    arm = arms.load("planar-2")
    m, l1, lc, inertia, g = 1.0, 1.0, 0.5, 0.083, 9.81
    q, qd, qdd = _states(2)
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    m11 = m * lc**2 + inertia + m * (l1**2 + lc**2 + 2 * l1 * lc * c2) + inertia
    m12 = m * (lc**2 + l1 * lc * c2) + inertia
    m22 = m * lc**2 + inertia
    M = np.stack([np.stack([m11, m12], -1), np.stack([m12, np.full_like(m12, m22)], -1)], -2)
    h = m * l1 * lc * s2
    cqd = np.stack([-h * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2), h * qd[:, 0] ** 2], -1)
    c12 = np.cos(q[:, 0] + q[:, 1])
    G = np.stack([(m * lc + m * l1) * g * np.cos(q[:, 0]) + m * lc * g * c12,
                  m * lc * g * c12], -1)
    np.testing.assert_allclose(arm.mass_matrix(q), M, atol=1e-12)
    np.testing.assert_allclose(arm.gravity_torque(q), G, atol=1e-12)
    np.testing.assert_allclose(arm.bias(q, qd), cqd + G, atol=1e-12)
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd),
                               np.einsum("bij,bj->bi", M, qdd) + cqd + G, atol=1e-12)


ALL = GENERIC + ["puma560-akb"]


@pytest.mark.parametrize("name", ALL)
def test_mass_matrix_is_symmetric_positive_definite(name):
    arm = arms.load(name)
    q, _, _ = _states(arm.n)
    M = arm.mass_matrix(q)
    np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), rtol=0, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("name", ALL)
def test_velocity_terms_are_consistent_with_the_mass_matrix(name):
    """Christoffel consistency along qd: qd^T C(q, qd) qd = 1/2 qd^T Mdot qd (the
    velocity terms do no work; Mdot - 2C is skew along qd), Mdot by central differences."""
    arm = arms.load(name)
    q, qd, _ = _states(arm.n, 40)
    cqd = arm.bias(q, qd) - arm.gravity_torque(q)
    h = 1e-6
    mdot = (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2 * h)
    lhs = np.einsum("bi,bi->b", qd, cqd)
    rhs = 0.5 * np.einsum("bi,bij,bj->b", qd, mdot, qd)
    scale = np.abs(rhs).max()
    assert scale > 1e-3
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-7 * scale)


@pytest.mark.parametrize("name", ALL)
def test_forward_dynamics_inverts_inverse_dynamics(name):
    arm = arms.load(name)
    q, qd, qdd = _states(arm.n)
    tau = arm.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", GENERIC)
def test_unforced_arm_conserves_energy(name):
    """RK4 on the unforced, frictionless arm: the total energy drifts by O(dt^4)."""
    arm = arms.load(name)
    q, qd, _ = _states(arm.n, 4, seed=3)
    qd = 0.5 * qd
    zero = np.zeros_like(q)

    def f(x, v):
        return v, arm.forward_dynamics(x, v, zero)

    e0 = arm.energy(q, qd)
    drift = []
    for steps in (64, 128):          # 0.128 s with h = 2 ms and 1 ms
        x, v = q.copy(), qd.copy()
        h = 0.128 / steps
        for _ in range(steps):
            k1 = f(x, v)
            k2 = f(x + 0.5 * h * k1[0], v + 0.5 * h * k1[1])
            k3 = f(x + 0.5 * h * k2[0], v + 0.5 * h * k2[1])
            k4 = f(x + h * k3[0], v + h * k3[1])
            x = x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        drift.append(np.abs(arm.energy(x, v) - e0).max())
    scale = np.abs(e0).max() + np.abs(arm.kinetic_energy(q, qd)).max()
    assert drift[1] < 1e-6 * scale
    assert drift[1] < drift[0] / 8 or drift[0] < 1e-11 * scale   # 4th order: ~16x


def _akb_link_level(izz3: float = 0.066) -> ArmDescription:
    """Spec §3.1 frames and §8.2 link data, motor inertia as AKB's Im (spec §7.6)."""
    from test_rtb_crosscheck import akb_link_data

    from ltsmc.models import Puma560Constants
    pub = Puma560Constants.published()
    geo, mass, com, inertia = akb_link_data(izz3)
    arm_ = [pub.Im1, pub.Im2, pub.Im3, 0.0, 0.0, 0.0]
    links = tuple(Link(name=f"j{i + 1}", alpha=al, a=a, d=d, mass=m, com=c,
                       inertia=(*ii, 0.0, 0.0, 0.0), armature=ar)
                  for i, ((al, a, d), m, c, ii, ar) in enumerate(zip(geo, mass, com, inertia,
                                                                     arm_)))
    return ArmDescription("akb-link-level", links, convention="modified")


def test_generic_akb_link_data_equal_the_explicit_model():
    """The generic path on the AKB link data with the wrist locked equals the explicit
    model with the link-consistent constants (fitted to it, spec §8.3) to 1e-10 N m; the
    fit agrees with the one from roboticstoolbox and with the printed link-consistent set."""
    from test_rtb_crosscheck import fitted_constants

    from ltsmc.models import Puma560, Puma560Constants
    arm = arms.Arm(lock_joints(_akb_link_level(), 3))
    assert arm.n == 3
    q, qd, qdd = _states(3, 500)
    fitted, resid = fitted_constants(q, arm.mass_matrix(q), arm.gravity_torque(q))
    assert resid < 1e-12
    explicit = Puma560(fitted)
    np.testing.assert_allclose(explicit.inverse_dynamics(q, qd, qdd),
                               arm.inverse_dynamics(q, qd, qdd), rtol=0, atol=1e-10)
    printed = Puma560Constants.link_consistent()
    for k in ("I1", "I2", "I3", "I4", "I6", "I7", "I8", "I9", "I12", "I13", "g1", "g2"):
        assert abs(getattr(printed, k) - getattr(fitted, k)) <= 6e-5 * abs(getattr(printed, k))


def test_puma560_alias_is_the_explicit_model():
    a, b = arms.load("puma560"), arms.load("puma560-akb")
    assert isinstance(a, arms.ExplicitArm) and type(a) is type(b)
    q = np.array([0.1, -0.4, 0.7])
    from ltsmc.models import Puma560
    np.testing.assert_array_equal(a.mass_matrix(q), Puma560().mass_matrix(q))


def test_akb_joints_are_the_mirror_of_corkes_standard_dh_joints():
    """The sign relation q_AKB = -q_std behind ExplicitArm.qlim, verified, not assumed:
    with q_std = s q_AKB and tau_std = s tau_AKB the puma560-6 arm (Corke's standard DH,
    another parameter set) must match the explicit model's gravity torques and inertia
    matrix within the two data sets' gap (model spec §8.4: |dG2| <= 2.6, |dG3| <= 0.58 N m,
    off-diagonal |dM| <= 0.06 kg m^2); every other sign vector misses by far more.  Joint
    1's sign shows only in M's off-diagonal terms (nothing depends on q1)."""
    import itertools
    from ltsmc.arms.arm import AKB_FROM_DH_SIGN
    from ltsmc.models import Puma560
    std, akb = arms.load("puma560-6"), Puma560()
    q, _, _ = _states(3, 300, seed=3)

    def gaps(sign):
        s = np.array(sign)
        q6 = np.zeros((q.shape[0], 6))
        q6[:, :3] = s * q
        g = std.gravity_torque(q6)[:, :3] * s
        m = std.mass_matrix(q6)[:, :3, :3] * np.outer(s, s)
        off = ~np.eye(3, dtype=bool)
        return (np.abs(g - akb.gravity(q)).max(),
                np.abs(m - akb.mass_matrix(q))[:, off].max())

    g_ok, m_ok = gaps(AKB_FROM_DH_SIGN)
    assert g_ok < 3.0 and m_ok < 0.06
    for sign in itertools.product((1.0, -1.0), repeat=3):
        if sign != tuple(AKB_FROM_DH_SIGN):
            g, m = gaps(sign)
            assert g > 15.0 or m > 0.25, sign


def test_explicit_arm_range_is_corkes_range_through_the_sign_relation():
    """ExplicitArm.qlim is the puma560-6 arm's (Corke's standard-DH) range mapped through
    q_AKB = -q_std: joint 2 stops at +45 deg, joint 3 at +225 deg.  The start pose q = 0
    is inside; the paper's 5 rad step leaves every joint's range, a 0.5 rad step does
    not."""
    from ltsmc.arms.arm import AKB_FROM_DH_SIGN, DH_JOINT_RANGE_DEG, JOINT_RANGE_DEG
    dh = arms.load("puma560-6").qlim[:3]            # = roboticstoolbox's qlim (tested above)
    np.testing.assert_allclose(np.deg2rad(DH_JOINT_RANGE_DEG), dh, atol=1e-12)
    s = np.array(AKB_FROM_DH_SIGN)[:, None]
    expected = np.sort(s * dh, axis=1)
    qlim = arms.load("puma560-akb").qlim
    np.testing.assert_allclose(qlim, expected, atol=1e-12)
    np.testing.assert_allclose(np.rad2deg(qlim), JOINT_RANGE_DEG, atol=1e-9)
    np.testing.assert_allclose(np.rad2deg(qlim[1:, 1]), [45.0, 225.0], atol=1e-9)
    assert np.all(qlim[:, 0] < 0) and np.all(qlim[:, 1] > 0)
    for lo, hi in qlim:
        assert not lo <= 5.0 <= hi and lo <= 0.5 <= hi
        # a pose inside the AKB range is inside Corke's range after the mapping
    inside = np.random.default_rng(0).uniform(qlim[:, 0], qlim[:, 1], (200, 3))
    q_std = inside * np.array(AKB_FROM_DH_SIGN)
    assert np.all((q_std >= dh[:, 0]) & (q_std <= dh[:, 1]))


def test_batch_shapes_and_broadcasting():
    arm = arms.load("panda")
    q, qd, qdd = _states(7, 6)
    tau = arm.inverse_dynamics(q.reshape(2, 3, 7), qd.reshape(2, 3, 7), qdd.reshape(2, 3, 7))
    assert tau.shape == (2, 3, 7)
    np.testing.assert_array_equal(tau.reshape(6, 7), arm.inverse_dynamics(q, qd, qdd))
    one = arm.inverse_dynamics(q[2], qd[2], qdd[2])
    assert one.shape == (7,)
    np.testing.assert_allclose(one, tau.reshape(6, 7)[2], rtol=0, atol=1e-13)
    assert arm.mass_matrix(q[0]).shape == (7, 7)


def test_bad_input_names_the_key():
    arm = arms.load("planar-2")
    with pytest.raises(ParameterError, match=r"q: must have a trailing axis of n = 2"):
        arm.mass_matrix([0.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match="arm: unknown arm; shipped: panda"):
        arms.load("kuka")
    with pytest.raises(ParameterError, match=r"link 'x'.inertia: must be a positive semi"):
        Link(name="x", mass=1.0, inertia=(1.0, 1.0, 1.0, 2.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="link 'x'.mass: must be >= 0"):
        Link(name="x", mass=-1.0)
    with pytest.raises(ParameterError, match="an arm has at least one joint"):
        ArmDescription("none", ())
    assert ArmDescription("long", tuple(Link(name=f"j{i}") for i in range(12))).n == 12


def test_arm_file_errors(tmp_path):
    p = tmp_path / "arm.toml"
    p.write_text('name = "a"\n[[link]]\nmass = 1.0\nfoo = 2\n')
    with pytest.raises(ParameterError, match=r"link\[0\].foo: unknown key"):
        arms.load(p)
    p.write_text('name = "a"\n[[link]]\nmass = 1.0\nmotor_inertia = 1e-4\ngear_ratio = 10\n'
                 'com = [0.1, 0, 0]\ninertia = [0.01, 0.01, 0.01, 0, 0, 0]\n')
    arm = arms.load(p)
    assert arm.description.links[0].armature == pytest.approx(0.01)
    assert arm.joint_names == ("joint1",)
    assert math.isclose(arm.mass_matrix([0.0])[0, 0], 0.01 + 1.0 * 0.1**2 + 0.01)  # Izz + m r^2 + armature


@pytest.mark.parametrize("name", GENERIC)
def test_compiled_kernels_equal_numpy_bit_for_bit(name):
    """numba runs the same _rbd functions per run: identical results (no friction, so
    no libm call differs)."""
    from ltsmc.arms import compiled
    arm = arms.load(name)
    q, qd, qdd = _states(arm.n, 50, seed=5)
    np.testing.assert_array_equal(compiled.inverse_dynamics(arm, q, qd, qdd),
                                  arm.inverse_dynamics(q, qd, qdd))
    np.testing.assert_array_equal(compiled.mass_matrix(arm, q), arm.mass_matrix(q))
    np.testing.assert_array_equal(compiled.forward_dynamics(arm, q, qd, qdd),
                                  arm.forward_dynamics(q, qd, qdd))


def test_docstring_examples_run():
    import doctest

    import ltsmc.arms.arm
    for mod in (arms, ltsmc.arms.arm):
        result = doctest.testmod(mod)
        assert result.attempted > 0 and result.failed == 0, mod.__name__


def test_shipped_arm_files_are_installed_as_package_data():
    """The arm files must ship in the wheel, not only in the source tree."""
    import tomllib
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    data = tomllib.loads((root / "pyproject.toml").read_text())
    assert "shipped/*.toml" in data["tool"]["setuptools"]["package-data"]["ltsmc.arms"]
    assert len(arms.shipped_arms()) == 4


_PARAMS_DIGEST = """
import hashlib
from ltsmc import arms
from ltsmc.arms.arm import lock_joints
h = hashlib.sha1()
for name in ("panda", "puma560-6", "planar-2"):
    d = arms.load(name).description
    h.update(d.params().tobytes())
    k = min(3, d.n - 1)
    h.update(lock_joints(d, k, [0.3, -0.2, 0.5, 0.1][:d.n - k]).params().tobytes())
print(h.hexdigest())
"""


def test_arm_parameters_do_not_depend_on_the_machines_blas():
    """The parameter vector is the same bits whichever BLAS kernels the CPU selects (the
    Panda's chattering SMC turns a last-bit difference into millimetres: the golden
    trajectories need the same bits on every machine).  OpenBLAS's Prescott kernels run on
    every x86-64 CPU and sum differently from the default ones."""
    import os
    import platform
    import subprocess
    import sys
    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("OPENBLAS_CORETYPE=Prescott is an x86-64 kernel set")
    import contextlib
    import io
    here = io.StringIO()
    with contextlib.redirect_stdout(here):
        exec(_PARAMS_DIGEST, {})                     # noqa: S102 - this module's text
    env = {**os.environ, "OPENBLAS_CORETYPE": "Prescott"}
    other = subprocess.run([sys.executable, "-c", _PARAMS_DIGEST], env=env,
                           capture_output=True, text=True, check=True).stdout
    assert here.getvalue() == other and len(other) == 41
