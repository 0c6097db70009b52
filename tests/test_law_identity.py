"""The engine runs a controller's own law or refuses, clearly (never a silent fallback,
never the parent's law, never an out-of-bounds write), and kernels of different laws never
share a compiled name."""

from dataclasses import dataclass

import numpy as np
import pytest
from numba.extending import register_jitable

from ltsmc.engine import compiled

from ltsmc.engine import kernels

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.controllers import LTSMC, SMC, AdaptiveSMC, ComputedTorque, SuperTwisting


@register_jitable
def zero_law(c, g, m, d, lanes):
    for i in range(c.n):
        for l in lanes:
            c.tau[i, l] = 0.0 * c.q[0, l]
            c.sn[i, l] = c.st[i, l]
            d.S[i, l] = 0.0
            d.eta[i, l] = 0.0
    for l in lanes:
        d.V[0, l] = 0.0


@register_jitable
def too_wide_law(c, g, m, d, lanes):
    zero_law(c, g, m, d, lanes)
    for l in lanes:
        d.eta[3, l] = 1.0                  # eta has 3 entries on the PUMA


def _old_three_joint_law(o, g, ph, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh):
    tau[:, l] = 0.0


@dataclass(frozen=True)
class ZeroTorque(SMC):
    """Overrides the law (the interface form): its own law must run, not SMC's."""
    law_n = staticmethod(zero_law)


@dataclass(frozen=True)
class TooWide(SMC):
    law_n = staticmethod(too_wide_law)


@dataclass(frozen=True)
class OldForm(SMC):
    """The 3-joint positional ``law`` of ltsmc before the law interface."""
    law = staticmethod(_old_three_joint_law)


@dataclass(frozen=True)
class NoLaw(SMC):
    law_n = None


def test_subclass_with_its_own_law_runs_it_not_the_parent():
    ref = simulate(ZeroTorque(), duration=0.1, engine_name="reference", metrics=False)
    assert np.all(ref.tau == 0.0)
    smc = simulate(SMC(), duration=0.1, engine_name="reference", metrics=False)
    assert np.abs(smc.tau).max() > 1.0


def test_kernels_of_different_laws_are_different_kernels_with_different_names():
    """The compiled engine keys its kernels by the law function, and names each kernel's
    generated functions by its cache key: numba names compiled functions by qualified name,
    types and a per-process counter, so kernels compiled in two processes and loaded into
    a third must not carry the same symbols (it happened: a cached SMC kernel called
    AdaptiveSMC's law).  Building a kernel compiles nothing."""
    from ltsmc.controllers.interface import law_layouts as layouts
    shape = (3, -1, -1, 26, 26, 12, 3, 7, 0.0, 0.0, False)
    k1, f1 = kernels.kernel_for(SMC.law_n, shape, layouts(SMC()))
    k2, f2 = kernels.kernel_for(ZeroTorque.law_n, shape, layouts(ZeroTorque()))
    k3, f3 = kernels.kernel_for(SMC.law_n, shape[:-1] + (True,), layouts(SMC()))
    assert len({id(k1), id(k2), id(k3)}) == 3 and len({f1, f2, f3}) == 3
    names = {k.py_func.__qualname__ for k in (k1, k2, k3)}
    assert len(names) == 3 and all(f[len("arm-loop-"):] in n for f, n in
                                   zip((f1, f2, f3), [k.py_func.__qualname__
                                                      for k in (k1, k2, k3)]))


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_the_old_three_joint_law_form_is_refused_clearly(engine):
    with pytest.raises(ParameterError, match=r"OldForm defines `law`, the 3-joint form "
                       r".*law_n\(c, g, m, d, lanes\)"):
        simulate(OldForm(), duration=0.1, engine_name=engine)


def test_a_class_without_a_law_is_a_clear_error_not_a_crash():
    with pytest.raises(ParameterError, match=r"NoLaw has no n-joint law"):
        simulate(NoLaw(), duration=0.1)


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_writes_beyond_the_declared_diagnostics_are_caught(engine):
    with pytest.raises(ParameterError, match=r"TooWide.law_n reads or writes outside "
                       r"its declared arrays \(index 3 .*diagnostics \[S 3, V 1, eta 3\]"):
        simulate(TooWide(), duration=0.1, engine_name=engine)


@pytest.mark.parametrize("cls", [SMC, LTSMC, ComputedTorque, SuperTwisting, AdaptiveSMC])
def test_every_shipped_law_is_written_once_in_the_interface(cls):
    """No 3-joint twin, no law id: one law function of the interface form per class."""
    from ltsmc.controllers import interface as li
    assert compiled.is_shipped(cls()) and li.is_lanes_law(cls.law_n)
    assert not hasattr(cls, "law") and not hasattr(cls, "law_id")
