"""The fast engine runs a controller's own law or refuses, clearly (never a silent
fallback to the reference engine, never the parent's law, never an out-of-bounds write)."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from numba.extending import register_jitable

from ltsmc import simulate
from ltsmc._validation import ParameterError
from ltsmc.controllers import LTSMC, SMC, AdaptiveSMC, ComputedTorque, SuperTwisting
from ltsmc.engine import NotCompiledError, fast_law_id


@register_jitable
def zero_law(o, g, ph, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh):
    for i in range(3):
        tau[i, l] = 0.0 * q[0, l]
        sn[i, l] = st[i, l]
    for k in range(7):
        dg[k, l] = 0.0 * q[0, l]


@register_jitable
def too_wide_law(o, g, ph, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh):
    zero_law(o, g, ph, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh)
    dg[7, l] = 1.0


@dataclass(frozen=True)
class ZeroTorque(SMC):
    """Overrides the law, inherits SMC's law_id."""
    law = staticmethod(zero_law)


@dataclass(frozen=True)
class TooWide(SMC):
    law = staticmethod(too_wide_law)


@dataclass(frozen=True)
class BadId(SMC):
    law_id: ClassVar[int] = 5
    law_n = None            # no n-joint law either: nothing the fast engine could compile


@dataclass(frozen=True)
class BadIdWithLawN(SMC):
    """law_id 5 but SMC's n-joint law: the fast engine compiles that law (its own) as a
    user law instead of guessing from the id."""
    law_id: ClassVar[int] = 5


def test_subclass_with_its_own_law_is_refused_not_run_as_the_parent():
    with pytest.raises(NotCompiledError, match=r"ZeroTorque is not compiled .*law_id 1 is "
                       r"smc_law, but its law is zero_law.*--engine reference"):
        simulate(ZeroTorque(), duration=0.1)
    # the reference engine runs the subclass's own law: zero torque
    ref = simulate(ZeroTorque(), duration=0.1, engine_name="reference", metrics=False)
    assert np.all(ref.tau == 0.0)


def test_unknown_law_id_is_a_clear_error_not_a_crash():
    with pytest.raises(ParameterError, match=r"law_id 5 is not a compiled law"):
        simulate(BadId(), duration=0.1)


def test_unknown_law_id_with_an_n_joint_law_runs_that_law():
    """Routed to the n-joint loop (the reference engine here, to keep the suite fast; the
    compiled user-law path is tested in test_user_laws)."""
    a = simulate(BadIdWithLawN(), duration=0.5, metrics=False, engine_name="reference")
    b = simulate(SMC(), duration=0.5, metrics=False)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_writes_beyond_the_declared_diagnostics_are_caught(engine):
    with pytest.raises(ParameterError, match=r"TooWide.law reads or writes outside "
                       r"its declared arrays \(index 7 .*diagnostics \[S 3, V 1, eta 3\]"):
        simulate(TooWide(), duration=0.1, engine_name=engine)


@pytest.mark.parametrize("cls", [SMC, LTSMC, ComputedTorque, SuperTwisting, AdaptiveSMC])
def test_shipped_laws_keep_their_compiled_ids(cls):
    assert fast_law_id(cls()) == cls.law_id
