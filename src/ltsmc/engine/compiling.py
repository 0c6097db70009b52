"""Compiling and caching ltsmc's kernels and units: the kernel sources' key, the LLVM
options they compile under, the notice a terminal gets, the record of what a process
compiled (:data:`COMPILED`), and building a cached ``cfunc``.  Used by
:mod:`ltsmc.engine.build` (which builds the units) and :mod:`ltsmc.engine.kernels` (which runs
them); this module holds no compiled code.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import itertools
from pathlib import Path

import numba

from . import blocks
from . import metrics_loop as ML
from ..util.kernelcache import (LLVM_OPTIONS_LOCK, cache_base, compile_lock, kernel_cache,
                           source_digest)
from ..util.lazylink import lazy_callees

__all__ = ["COMPILED"]


@functools.lru_cache(maxsize=None)
def _digest() -> str:
    """Hash of the kernel's source files, read once per process, when this module is
    imported (the code the process runs): a file edited while a process runs must not
    put that process's kernels under the new code's key.  The metrics' loop code is
    generated from the metric registry, so its text is part of the key as well."""
    return source_digest(" ".join(_LLVM_OPTIONS).encode(),
                         ML.accumulate.__ltsmc_source__.encode(),
                         ML.reset_lanes.__ltsmc_source__.encode())


# LLVM settings while an arm kernel compiles: inline the formulas into the lane loops,
# allow the vectoriser the run-time alias checks of the block buffer's views, and unroll
# the loops over joints fully (trip count n <= 7, known at compile time).  The lane loops
# run 64 lanes, 8 vector iterations: a full-unroll limit of 8 unrolled those too and one
# kernel took 164 s to compile.  Measured on puma560-6 (SMC, one thread, per run-step):
# 3.1 us and 22 s of compile with numba's unrolling, 2.6 us and 37 s with these; on
# planar-2 both compile in 19 s.
_LLVM_OPTIONS = blocks._LLVM_OPTIONS + ("-unroll-full-max-count=7",
                                        "-unroll-threshold=20000")


_LLVM_DEFAULTS = blocks._LLVM_DEFAULTS + ("-unroll-full-max-count=4294967295",
                                          "-unroll-threshold=300")


#: what numba raises when it cannot compile a law (its bytecode checks, e.g. an import
#: statement in the law, raise an error that is not a NumbaError)
COMPILE_ERRORS = (numba.core.errors.NumbaError, numba.core.errors.UnsupportedBytecodeError)

#: every unit or kernel this process really compiled (not loaded from the disk cache):
#: ``(what, cache folder, seconds)``, in order (the test suite prints it at its end)
COMPILED: list[tuple[str, str, float]] = []


def _write_compile_log() -> None:
    """At exit, the units this process compiled as JSON into ``$LTSMC_COMPILE_LOG``."""
    import json
    import os
    path = os.environ.get("LTSMC_COMPILE_LOG")
    if path:
        Path(path).write_text(json.dumps([list(x) for x in COMPILED]))


import atexit  # noqa: E402  (beside the function it registers)
atexit.register(_write_compile_log)

_anon = itertools.count()     # names of kernels without a source file (not cached)
_digest()                   # at import: see its docstring


def _law_source_key(law_n) -> bytes | None:
    """The law function's source file contents and name (None: no source file)."""
    import inspect
    fn = getattr(law_n, "py_func", law_n)
    try:
        data = Path(inspect.getsourcefile(fn) or "").read_bytes()
    except (OSError, TypeError):
        return None
    return data + f"{fn.__module__}.{fn.__qualname__}".encode()


def _announce(folder, what: str, wait: str = "tens of seconds") -> None:
    """On a terminal, say that a kernel compiles (``wait``: how long it is expected to
    take; once: it is cached) when its cache folder holds no compiled kernel yet."""
    import sys
    if not what or not sys.stderr.isatty():
        return
    path = None if folder is None else Path(cache_base()) / folder
    if path is not None and path.is_dir() and any(path.rglob("*.nbi")):
        return                                   # in the disk cache: it only loads
    where = "not cached" if path is None else f"cached in {path}"
    print(f"ltsmc: compiling {what} (once, {where}; {wait})", file=sys.stderr, flush=True)


def _compile(kernel, folder, sig, options: tuple = _LLVM_OPTIONS, what: str = "") -> None:
    """Compile ``kernel`` for ``sig`` (or load it from the disk cache in ``folder``) under
    the LLVM ``options`` (default :data:`_LLVM_OPTIONS`), every option put back after;
    ``what`` names it in the notice a terminal gets when it really compiles."""
    if folder is not None and tuple(sig) in kernel.overloads:
        return                                   # compiled in this process already
    with LLVM_OPTIONS_LOCK:
        _compile_locked(kernel, folder, sig, options, what)


def _compile_locked(kernel, folder, sig, options: tuple, what: str) -> None:
    import llvmlite.binding as llvm
    if folder is not None and tuple(sig) in kernel.overloads:
        return
    import time
    _announce(folder, what)
    for opt in options:
        llvm.set_option("ltsmc", opt)
    try:
        t0 = time.perf_counter()
        hits = sum(kernel._cache_hits.values())
        if folder is None:
            kernel.compile(sig)
        else:
            # a core with its helpers optimised once (util.lazylink: 31 % less compile,
            # the same speed; the other units' lane loops were slower so)
            lazy = lazy_callees() if folder.startswith("core-") else contextlib.nullcontext()
            with kernel_cache(folder), compile_lock(folder), lazy:
                kernel.compile(sig)
        if sum(kernel._cache_hits.values()) == hits:
            COMPILED.append((what or kernel.__name__, folder or "", time.perf_counter() - t0))
    finally:
        for opt in _LLVM_DEFAULTS:
            llvm.set_option("ltsmc", opt)


def _unit_folder(prefix: str, *parts) -> str:
    """A unit's cache folder: ``prefix`` and a hash of the kernel sources and ``parts``."""
    h = hashlib.sha1(_digest().encode())
    for p in parts:
        h.update(p if isinstance(p, bytes) else repr(p).encode())
    return f"{prefix}-{h.hexdigest()[:16]}"


def _build_cfunc(fn, sig, folder: str | None, what: str, wait: str = "a few seconds"):
    """``numba.cfunc(sig)`` of ``fn`` (which compiles at once), cached in ``folder``
    (None: not cached) under the kernels' LLVM options."""
    import time

    import llvmlite.binding as llvm
    with LLVM_OPTIONS_LOCK:
        _announce(folder, what, wait)
        for opt in _LLVM_OPTIONS:
            llvm.set_option("ltsmc", opt)
        try:
            t0 = time.perf_counter()
            if folder is None:
                unit = numba.cfunc(sig, error_model="numpy")(fn)
            else:
                with kernel_cache(folder), compile_lock(folder):
                    unit = numba.cfunc(sig, error_model="numpy", cache=True)(fn)
            if unit.cache_hits == 0:
                COMPILED.append((what, folder or "", time.perf_counter() - t0))
            unit.ltsmc_folder = folder             # where it is cached (None: nowhere)
            return unit
        finally:
            for opt in _LLVM_DEFAULTS:
                llvm.set_option("ltsmc", opt)
