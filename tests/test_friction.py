"""Joint friction of the PUMA plant: Corke's values at the joint side, smoothed Coulomb,
energy dissipation, convergence in substeps, both engines."""

import math

import numpy as np
import pytest

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.controllers import SMC
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.plant.friction import CORKE_PUMA560, JointFriction
from ltsmc.plant.references import Step

FR = JointFriction.preset("corke")
KW = dict(duration=2.0, disturbance=BandLimitedWhiteNoise(rms=2.0), seed=1)
CTRL = SMC(K=(50.0, 50.0, 50.0))


def test_corke_values_are_referred_to_the_joint_side():
    """B_joint = G^2 B_motor, Tc_joint = |G| mean(|Tc+|, |Tc-|) (roboticstoolbox's
    Puma560 data)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import roboticstoolbox as rtb
        robot = rtb.models.DH.Puma560()
    for j in range(3):
        link = robot.links[j]
        assert math.isclose(CORKE_PUMA560[0][j], link.G**2 * link.B, rel_tol=1e-12)
        assert math.isclose(CORKE_PUMA560[1][j],
                            abs(link.G) * 0.5 * (abs(link.Tc[0]) + abs(link.Tc[1])),
                            rel_tol=1e-12)


def test_friction_changes_the_run_and_both_engines_agree():
    # the paper's step at 0.2 s, not 1 s: the same second after it, 0.8 s less of the
    # numpy loop
    kw = {**KW, "duration": 1.2, "reference": Step(time=0.2)}
    a = simulate(CTRL, friction=FR, batch=2, **kw)
    b = simulate(CTRL, friction=FR, batch=2, engine_name="reference", **kw)
    # numba's tanh is libm's, numpy's its own: equal to rounding, not bit for bit
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    none = simulate(CTRL, batch=2, **kw)
    assert np.abs(a.q - none.q).max() > 0.1
    zero = simulate(CTRL, friction=JointFriction(), batch=2, **kw)
    np.testing.assert_array_equal(zero.q, none.q)      # zero friction is the old path


def test_trajectories_converge_as_the_substeps_double():
    """The smoothed Coulomb term keeps the fixed-step integrator accurate: the error
    against 16 substeps falls by about an order per doubling (measured 13x, 7x, 19x)."""
    ref = simulate(CTRL, friction=FR, substeps=16, **KW).q
    err = [np.abs(simulate(CTRL, friction=FR, substeps=s, **KW).q - ref).max()
           for s in (1, 2, 4, 8)]
    assert err[0] < 1e-4
    assert all(b < a / 4 for a, b in zip(err, err[1:]))


def test_friction_dissipates_the_energy_of_the_unforced_arm():
    """With zero torque (a law that commands nothing) and an initial velocity the total
    energy can only fall, at the rate qd . F(qd) >= 0."""
    from ltsmc.engine import puma_integrator
    from ltsmc.models import Puma560
    m = Puma560()
    p = m.params
    q = np.array([[0.1], [-0.3], [0.5]])
    qd = np.array([[1.0], [-0.8], [0.6]])
    e = [float(m.energy(q[:, 0], qd[:, 0]))]
    z = np.zeros(1)
    for _ in range(200):
        puma_integrator.integrate(p, q, qd, z, z, z, 1e-3, 1, FR.vector())
        e.append(float(m.energy(q[:, 0], qd[:, 0])))
    assert np.all(np.diff(e) < 0) and e[0] - e[-1] > 1.0


def test_bad_friction_names_the_key():
    with pytest.raises(ParameterError, match="robot.friction.viscous: must be >= 0"):
        JointFriction(viscous=-1.0)
    with pytest.raises(ParameterError, match="robot.friction.velocity: must be > 0"):
        JointFriction(velocity=0.0)
    with pytest.raises(ParameterError, match='robot.friction.preset: must be "corke"'):
        JointFriction.preset("abb")
