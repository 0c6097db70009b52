"""util.lazylink: a unit compiled with its helpers linked unoptimised computes what it
computes without, and numba outside the window is unchanged (the same helper, compiled
lazily inside, is linked optimised by a function compiled after it)."""

import numba
import numpy as np
from numba.extending import register_jitable

from ltsmc.util.lazylink import lazy_callees


@register_jitable
def _leaf(x):
    return 2.0 * x + 1.0


@register_jitable
def _mid(a, out):
    for i in range(a.shape[0]):
        out[i] = _leaf(a[i]) * a[i]


@register_jitable
def _outer(a):
    out = np.empty_like(a)
    _mid(a, out)
    return out.sum()


def test_a_function_compiled_lazily_and_one_compiled_after_agree_with_python():
    a = np.linspace(-3.0, 2.0, 37)
    expected = float(sum((2.0 * x + 1.0) * x for x in a))
    inside = numba.njit(lambda a: _outer(a))
    with lazy_callees():
        got_inside = inside(a)                 # compiles here: _mid and _leaf linked raw
    outside = numba.njit(lambda a: _outer(a) + 0.0)
    got_outside = outside(a)                   # reuses _mid's library, made ordinary again
    assert np.isclose(got_inside, expected, rtol=1e-14)
    assert got_inside == got_outside
    assert got_inside == inside(a)             # the public dispatcher runs from Python


def test_the_window_is_reentrant_and_closes():
    from ltsmc.util import lazylink
    with lazy_callees():
        with lazy_callees():
            assert lazylink._active()
        assert lazylink._active()
    assert not lazylink._active()
