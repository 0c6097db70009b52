"""Compiling a unit with its helpers optimised once: :func:`lazy_callees`.

numba compiles every jitable helper a unit calls (``register_jitable`` functions and
``@overload`` implementations) as a code library of its own: typed, lowered, its module
optimised in full and turned into machine code; the caller links the helper's module into
its own and optimises the whole again.  Code ``d`` calls deep is so optimised ``d + 1``
times and emitted ``d + 1`` times, and only the outermost copy ever runs.

Inside :func:`lazy_callees` those helpers' libraries are linked as they come from lowering
(after numba's per-function passes), with no optimisation or machine code of their own;
the unit's final module, holding everything, is optimised once by numba's pipeline and
emitted once.  The arithmetic is the same, so the runs' bits are (the golden trajectories
and the fast = reference tests check it).

Used for the engine's **core** only (:func:`ltsmc.engine.compiling._compile`).  Measured
on the 2-core first-generation EPYC (25 December 2026, one shell, each unit compiled in a
fresh process on an empty cache): puma560-6's core 18.6 s before, 12.8 s so; its runs
(64 x 1 s, one thread, best of 3, three processes each) 0.201-0.203 s before and
0.201-0.204 s so.  For the other units it was tried and left out: it cut their compile as
well (the model ops 22.3 to 13.4 s, the plant 36.3 to 17.3 s, a law 5.3 to 3.7 s), but
their lane loops, met by the vectoriser only once inlined into the unit, ran slower
(the ops 8 % on puma560-6; the plant or the law 75 %).

Only helpers nobody calls from Python are deferred: the private dispatchers numba makes
for ``@overload`` / ``register_jitable`` implementations (their Python entry point is left
empty).  A public ``njit`` dispatcher compiled inside the window compiles as always, and
outside the window numba behaves as always.
"""

from __future__ import annotations

import threading
import weakref
from contextlib import contextmanager

import llvmlite.binding as ll
from numba import _dynfunc
from numba.core import codegen as _cg
from numba.core import cpu as _cpu
from numba.core import dispatcher as _disp
from numba.core.typing import templates as _templates

__all__ = ["lazy_callees"]

_state = threading.local()
#: the dispatchers numba makes for overload implementations (never called from Python)
_PRIVATE: "weakref.WeakSet" = weakref.WeakSet()


def _active() -> bool:
    return getattr(_state, "depth", 0) > 0


@contextmanager
def lazy_callees():
    """Compile, inside the block, with the overload helpers linked unoptimised (see the
    module's text).  Re-entrant; per thread (numba's compiler lock serialises compiles)."""
    _state.depth = getattr(_state, "depth", 0) + 1
    try:
        yield
    finally:
        _state.depth -= 1


# --- the patches: each acts only inside the window, or on a library made in it ----------

_orig_jit_decorator = _templates._OverloadFunctionTemplate._get_jit_decorator


def _get_jit_decorator(self):
    jitter = _orig_jit_decorator(self)

    def private_jitter(**options):
        decorate = jitter(**options)

        def wrap(fn):
            disp = decorate(fn)
            _PRIVATE.add(disp)
            return disp
        return wrap
    return private_jitter


_orig_compile = _disp.Dispatcher.compile


def _compile(self, sig):
    stack = getattr(_state, "stack", None)
    if stack is None:
        stack = _state.stack = []
    stack.append(self)                  # the dispatcher whose code is being made
    try:
        return _orig_compile(self, sig)
    finally:
        stack.pop()


_orig_get_executable = _cpu.CPUContext.get_executable


def _get_executable(self, library, fndesc, env):
    stack = getattr(_state, "stack", None)
    if _active() and stack and stack[-1] in _PRIVATE:
        library._ltsmc_lazy = True          # linked by its callers, never run by itself
        return _dynfunc.make_function(fndesc.lookup_module(), fndesc.qualname.split(".")[-1],
                                      "linked into its callers only", 0, env, (library,))
    return _orig_get_executable(self, library, fndesc, env)


def _normalise(library) -> None:
    """Make a helper linked lazily an ordinary library again, its own helpers first: a
    unit compiled outside the window that calls the same helper (the same signature, from
    numba's per-process cache) links it optimised, as it would without this module."""
    if getattr(library, "_ltsmc_lazy", False):
        library._ltsmc_lazy = False
        library._shared_module = None
        for dep in library._linking_libraries:
            _normalise(dep)


def _add_linking_library(self, library):
    if not _active():
        _normalise(library)
    if not getattr(library, "_ltsmc_lazy", False):
        library._ensure_finalized()
    self._linking_libraries.append(library)


_orig_module_for_linking = _cg.CPUCodeLibrary._get_module_for_linking


def _get_module_for_linking(self):
    if self._finalized or not getattr(self, "_ltsmc_lazy", False):
        return _orig_module_for_linking(self)
    if self._shared_module is None:         # its module with its own helpers linked in
        mod = self._final_module.clone()
        seen = set()
        for lib in self._linking_libraries:
            if lib not in seen:
                seen.add(lib)
                self._reload_init.update(lib._reload_init)
                mod.link_in(lib._get_module_for_linking(), preserve=True)
        for fn in mod.functions:            # as numba's: many definitions may meet
            if not fn.is_declaration and fn.linkage == ll.Linkage.external:
                fn.linkage = "linkonce_odr"
        self._shared_module = mod
    return self._shared_module


_templates._OverloadFunctionTemplate._get_jit_decorator = _get_jit_decorator
_disp.Dispatcher.compile = _compile
_cpu.CPUContext.get_executable = _get_executable
_cg.CPUCodeLibrary.add_linking_library = _add_linking_library
_cg.CPUCodeLibrary._get_module_for_linking = _get_module_for_linking
