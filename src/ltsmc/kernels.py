"""Building, caching and compiling the arm kernels, and running them.

:func:`kernel_for` wraps an n-joint law in the block loop of :mod:`ltsmc.engine_arm`
(one kernel per law, provider and arm shape), keyed on disk by the kernel sources, the
law's source, the shape and the law's layouts; :func:`run_fast` compiles it (or loads it
from the cache) under the LLVM options measured for it and runs the batch in chunks on
threads.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
from contextlib import nullcontext
from pathlib import Path

import numba
import numpy as np
from numba.extending import register_jitable

from . import engine
from . import metrics_loop as ML
from ._kernelcache import (LLVM_OPTIONS_LOCK, cache_base, compile_lock, kernel_cache,
                           source_digest)
from .controllers import interface as li
from .engine_arm import _make_block_loop

__all__ = ["kernel_for", "run_fast", "run_fused", "run_split", "core_for", "ops_unit",
           "law_unit"]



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
_LLVM_OPTIONS = engine._LLVM_OPTIONS + ("-unroll-full-max-count=7",
                                        "-unroll-threshold=20000")


_LLVM_DEFAULTS = engine._LLVM_DEFAULTS + ("-unroll-full-max-count=4294967295",
                                          "-unroll-threshold=300")


_kernels: dict = {}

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


def kernel_for(law_n, shape: tuple, layouts: tuple = ((), ())) -> tuple:
    """The block kernel (:func:`_make_block_loop`) around the n-joint law ``law_n`` for
    the arm ``shape = (n, mdh, nom_mdh, n_pa, n_ph, n_g, n_st, n_dg, plant_fric,
    nom_fric, tanh, width)`` (``tanh``: whether the law may reach tanh, a kernel constant;
    ``width`` the block's lanes) and the
    law's
    ``layouts`` (``interface.law_layouts``: its gains' and diagnostics' names and widths),
    once per process, cached on disk in a folder of its own keyed by the kernel sources,
    the law's source, the shape and the layouts (numba keys a cache entry by the loop's
    source only, so two kernels must never share a folder).  Shipped laws and user laws
    are compiled the same way.  Returns ``(dispatcher, cache folder name or None)``."""
    if len(shape) == 11:                      # no width given: the default block
        shape = tuple(shape) + (engine.LANES,)
    key = (law_n, shape, layouts)
    if key in _kernels:
        return _kernels[key]
    try:
        jit_law = law_n if hasattr(law_n, "py_func") else register_jitable(law_n)
    except Exception as err:  # pragma: no cover - register_jitable rarely fails itself
        raise engine.NotCompiledError(f"law {law_n!r}: {err}") from None

    src = _law_source_key(law_n)
    folder = None
    if src is not None:
        h = hashlib.sha1(_digest().encode())
        h.update(src)
        h.update(repr((shape, layouts)).encode())
        folder = f"arm-loop-{h.hexdigest()[:16]}"
    # every generated function gets a name of its own kernel: numba names compiled
    # functions by qualified name, argument types and a per-process counter, so two
    # kernels compiled in different processes can carry the same symbol names, and the
    # second loaded from the disk cache into one process would call the first's law
    # (measured: AdaptiveSMC's kernel, then SMC's with tanh, diverged at the first step)
    tag = folder[9:] if folder is not None else f"u{next(_anon)}"

    if li.is_lanes_law(law_n):
        make_g = li.named_rows("Gains", layouts[0])[1]
        make_d = li.named_rows("Diagnostics", layouts[1])[1]
        # the law sees the kernel's constants as constants: its joints, the model's
        # provider and friction flag, tanh and the block's width.  As arguments of this
        # function (which LLVM keeps apart from the block loop) they were run-time
        # values: the loops over joints stayed loops, every provider's branch and libm's
        # tanh stayed in the lane loops, and not one of the law's loops vectorised
        # (measured on puma560-6, SMC, 64 lanes: 2.6 -> 2.2 us per run-step)
        n_c, kind_c, fric_c = int(shape[0]), int(shape[2]), float(shape[9])
        tanh_c, width_c = bool(shape[10]), int(shape[11])

        def control(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, lanes, tanh, diag):
            m = li.Model(kind_c, n_c, nm.params, nm.W, nm.A, nm.RB, nm.S, nm.T, nm.M, fric_c)
            jit_law(li.Context(n_c, dt, o, q, qd, r, rd, rdd, st, sn, tau, tanh_c, diag),
                    make_g(g), m, make_d(dg), range(width_c))
    else:                                   # the older per-lane form
        def control(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, lanes, tanh, diag):
            for l in lanes:
                jit_law(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, tanh)

    control.__qualname__ = control.__name__ = f"control_{tag}"
    control = register_jitable(error_model="numpy")(control)
    loop = _make_block_loop(control, *shape)
    loop.__qualname__ = loop.__name__ = f"block_loop_{tag}"
    with kernel_cache(folder) if folder is not None else nullcontext():
        kernel = numba.njit(nogil=True, error_model="numpy", cache=folder is not None)(loop)
    _kernels[key] = (kernel, folder)
    return _kernels[key]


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
            with kernel_cache(folder), compile_lock(folder):
                kernel.compile(sig)
        if sum(kernel._cache_hits.values()) == hits:
            COMPILED.append((what or kernel.__name__, folder or "", time.perf_counter() - t0))
    finally:
        for opt in _LLVM_DEFAULTS:
            llvm.set_option("ltsmc", opt)


def run_fast(law_n, args: tuple, margs: ML.MetricArgs, chunks: list[tuple[int, int]],
             keep_tau: bool = False, threads: int = 1, name: str = "", tanh: bool = True,
             on_done=None, layouts: tuple = ((), ()), lanes: int = engine.LANES,
             fused: bool = False) -> None:
    """Compiled execution: the split engine (:func:`run_split`, each unit compiled alone)
    for a law of the interface, the fused kernel (:func:`run_fused`) for a law of the
    older per-lane form or when ``fused`` is asked; the same bits either way."""
    run = run_fused if fused or not li.is_lanes_law(law_n) else run_split
    run(law_n, args, margs, chunks, keep_tau=keep_tau, threads=threads, name=name,
        tanh=tanh, on_done=on_done, layouts=layouts, lanes=lanes)


def run_fused(law_n, args: tuple, margs: ML.MetricArgs, chunks: list[tuple[int, int]],
              keep_tau: bool = False, threads: int = 1, name: str = "", tanh: bool = True,
              on_done=None, layouts: tuple = ((), ()), lanes: int = engine.LANES) -> None:
    """Compiled execution in one fused kernel of the n-joint law ``law_n``: ``args`` as :func:`run_reference`
    after ``law`` (with ``ph`` the nominal arm parameters instead of ``nm``, and the
    nominal convention ``nom_mdh`` first), the metrics accumulated into ``margs``.

    ``chunks`` are ``(lo, hi)`` run ranges covering the batch, simulated on ``threads``
    threads (``engine.run_chunks``); with ``keep_tau`` each chunk keeps its full-rate
    applied torque in a buffer ``(n_samples, n, hi - lo)`` that lives while
    ``on_done(lo, hi, buffer)`` runs (the spectra).  ``tanh``: whether the law's options
    may reach ``tanh`` (a libm call, which keeps the law's lane loop scalar); ``name``
    names the law in errors; ``layouts`` the law's gains and diagnostics
    (``interface.law_layouts``); ``lanes`` the block width (a kernel of its own per
    width).  Runs are independent and every lane computes the same IEEE operations, so
    nothing depends on chunks, threads or the width."""
    nom_mdh, o, G, ph, P, mdh, n = args[:7]
    rest = args[7:]
    n_samples = rest[0].shape[0]
    st0, DG = rest[11], rest[18]
    shape = (int(n), int(mdh), int(nom_mdh), int(P.shape[1]), int(ph.size), int(G.shape[1]),
             int(st0.shape[1]), int(DG.shape[2]),
             # friction left out of the plant / the model where neither has any (exact)
             li.friction_flag(mdh, P, n, rest[-1]), li.friction_flag(nom_mdh, ph, n),
             bool(tanh), int(lanes))
    kernel, folder = kernel_for(law_n, shape, layouts)
    # a read-only input (a broadcast view: q0 of a single run) is another numba type, and
    # so another compile of the same kernel: inputs are made writable copies
    call = tuple(np.array(a) if isinstance(a, np.ndarray) and not a.flags.writeable else a
                 for a in (o, G, ph, P, mdh, n, *rest, *margs))
    empty = np.empty((0, 0, 0))
    sig = tuple(numba.typeof(a) for a in (*call, empty, 0, 0, 0))
    try:
        _compile(kernel, folder, sig, what=f"the kernel of {name or 'the law'} for {int(n)} "
                 "joints")
    except numba.core.errors.NumbaError as err:
        first = str(err).strip().splitlines()[0][:200]
        raise engine.NotCompiledError(
            f"{name or 'the law'} could not be compiled by numba ({first}); engine "
            '"reference" (--engine reference) runs any Python law') from None

    def one(lo: int, hi: int) -> None:
        tauf = np.empty((n_samples, int(n), hi - lo)) if keep_tau else empty
        kernel(*call, tauf, lo, lo, hi)
        if on_done is not None:
            on_done(lo, hi, tauf)

    if chunks:
        engine.run_chunks(one, chunks, threads)


# ------------------------------------------------------------------ the split engine
_units: dict = {}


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


def ops_unit(kind: int, n: int, n_ph: int, fric: float, width: int):
    """The model-ops unit (:mod:`ltsmc.units`) of a nominal model of ``kind`` (an arm's DH
    convention or ``EXPLICIT``), ``n`` joints and ``n_ph`` parameters, with its friction
    (``fric`` 0.0: none, left out) on blocks of ``width`` lanes: a cfunc ``(region, op,
    accel_units)`` computing :func:`~ltsmc.controllers.interface.torque_of` or
    :func:`~ltsmc.controllers.interface.mass_matrix` on the rows of its region."""
    from . import units
    from .arms._rbd import NW
    key = ("ops", int(kind), int(n), int(n_ph), float(fric), int(width))
    if key in _units:
        return _units[key]
    folder = _unit_folder("ops", key)
    o_p, o_w, o_a, o_rb, o_s, o_t, o_m, o_qx, o_qdx, o_tx, rows = units.ops_rows(n, n_ph)
    kind_c, n_c, fric_c, LW = int(kind), int(n), float(fric), int(width)
    # one provider per unit (a branch on the model's kind would type and lower the other
    # provider too: the explicit PUMA's unit compiled RNEA and CRBA)
    from .arms import _rbd as R
    rigid = kind_c != li.EXPLICIT
    torque = li.torque_rigid if rigid else li.torque_explicit
    mass = R.crba if rigid else units.no_mass

    def ops_fn(region, op, accel_units):
        W = numba.carray(units.as_ptr(region), (rows, LW))
        m = li.Model(kind_c, n_c, W[o_p:o_p + n_ph],
                     W[o_w:o_w + NW * n_c].reshape((NW, n_c, LW)), W[o_a:o_a + n_c],
                     W[o_rb:o_rb + n_c], W[o_s:o_s + n_c], W[o_t:o_t + n_c],
                     W[o_m:o_m + n_c * n_c].reshape((n_c, n_c, LW)), fric_c)
        if op == units.OP_TORQUE:
            torque(m, W[o_qx:o_qx + n_c], W[o_qdx:o_qdx + n_c], W[o_tx:o_tx + n_c],
                   accel_units, range(LW))
        else:
            mass(m.params, n_c, m.M, m.W, range(LW))

    ops_fn.__qualname__ = ops_fn.__name__ = "ops_" + folder[4:]
    unit = _build_cfunc(ops_fn, units.OPS_SIG, folder,
                        f"the model of {n} joints (once for every law)", "5-15 s")
    _units[key] = unit
    return unit


def law_unit(law_n, n: int, kind: int, n_pa: int, n_ph: int, layouts: tuple, n_g: int,
             n_st: int, n_dg: int, fric: float, tanh: bool, width: int, name: str = ""):
    """The law unit (:mod:`ltsmc.units`) of the interface law ``law_n`` on a block buffer
    of the arm shape ``(n, n_pa, n_ph)`` and the law's ``layouts``, gains, state and
    diagnostics sizes: a cfunc ``units.LAW_SIG`` the core calls once per sample.  Its
    model calls go to the ops unit whose address it receives; cached in a folder keyed by
    the kernel sources, the law's source and all of the above."""
    from . import units
    from .arms._rbd import NW
    key = ("law", law_n, int(n), int(kind), int(n_pa), int(n_ph), layouts, int(n_g),
           int(n_st), int(n_dg), float(fric), bool(tanh), int(width))
    if key in _units:
        return _units[key]
    jit_law = law_n if hasattr(law_n, "py_func") else register_jitable(law_n)
    src = _law_source_key(law_n)
    folder = None if src is None else _unit_folder("law", src, key[2:])
    tag = folder[4:] if folder is not None else f"u{next(_anon)}"
    lay = units.core_layout(n, n_pa, n_ph)
    o_p, o_w, o_a, o_rb, o_s, o_t, o_m, o_qx, o_qdx, o_tx, _ = [
        lay.o_mo + x for x in units.ops_rows(n, n_ph)]
    ns, nd = max(int(n_st), 1), max(int(n_dg), 1)
    o_g = lay.rows
    o_st = o_g + int(n_g)
    o_sn = o_st + ns
    o_dg = o_sn + ns
    rows = o_dg + nd
    make_g = li.named_rows("Gains", layouts[0])[1]
    make_d = li.named_rows("Diagnostics", layouts[1])[1]
    n_c, kind_c, fric_c, tanh_c, LW = int(n), int(kind), float(fric), bool(tanh), int(width)
    region_off = 8 * LW * lay.o_mo

    def law_fn(ws, pr, prd, prdd, dt, o0, o1, o2, o3, o4, diag, ops):
        W = numba.carray(units.as_ptr(ws), (rows, LW))
        m = units.SplitModel(
            kind_c, n_c, W[o_p:o_p + n_ph], W[o_w:o_w + NW * n_c].reshape((NW, n_c, LW)),
            W[o_a:o_a + n_c], W[o_rb:o_rb + n_c], W[o_s:o_s + n_c], W[o_t:o_t + n_c],
            W[o_m:o_m + n_c * n_c].reshape((n_c, n_c, LW)), fric_c, ops, ws + region_off,
            W[o_qx:o_qx + n_c], W[o_qdx:o_qdx + n_c], W[o_tx:o_tx + n_c])
        c = li.Context(n_c, dt, (o0, o1, o2, o3, o4), W[2 * n_c:3 * n_c],
                       W[3 * n_c:4 * n_c], numba.carray(units.as_ptr(pr), (n_c,)),
                       numba.carray(units.as_ptr(prd), (n_c,)),
                       numba.carray(units.as_ptr(prdd), (n_c,)), W[o_st:o_st + ns],
                       W[o_sn:o_sn + ns], W[4 * n_c:5 * n_c], tanh_c, diag != 0)
        jit_law(c, make_g(W[o_g:o_g + n_g]), m, make_d(W[o_dg:o_dg + nd]), range(LW))

    law_fn.__qualname__ = law_fn.__name__ = "law_" + tag
    try:
        unit = _build_cfunc(law_fn, units.LAW_SIG, folder,
                            f"{name or 'the law'} for {n} joints")
    except numba.core.errors.NumbaError as err:
        first = str(err).strip().splitlines()[0][:200]
        raise engine.NotCompiledError(
            f"{name or 'the law'} could not be compiled by numba ({first}); engine "
            '"reference" (--engine reference) runs any Python law') from None
    _units[key] = unit
    return unit


def core_for(n: int, mdh: int, n_pa: int, n_ph: int, plant_fric: float, width: int):
    """The split engine's core (:func:`ltsmc.engine_arm._make_core_loop`) for a plant of
    provider ``mdh``, ``n`` joints, ``n_pa`` plant and ``n_ph`` nominal parameters, plant
    friction on or off, and ``width`` lanes: ``(dispatcher, cache folder)``."""
    from .engine_arm import _make_core_loop
    key = ("core", int(n), int(mdh), int(n_pa), int(n_ph), float(plant_fric), int(width))
    if key in _units:
        return _units[key]
    folder = _unit_folder("core", key)
    loop = _make_core_loop(*key[1:])
    loop.__qualname__ = loop.__name__ = "core_" + folder[5:]
    with kernel_cache(folder):
        kernel = numba.njit(nogil=True, error_model="numpy", cache=True)(loop)
    _units[key] = (kernel, folder)
    return _units[key]


def _cached(folder: str | None) -> bool:
    """Whether ``folder`` holds a compiled unit already (numba's index files)."""
    if folder is None:
        return False
    path = Path(cache_base()) / folder
    return path.is_dir() and any(path.rglob("*.nbi"))


#: set to 0 to compile every unit in this process (``LTSMC_COMPILE_ASIDE``)
_ASIDE_ENV = "LTSMC_COMPILE_ASIDE"
_aside: dict = {}


def _core_aside(key: tuple, folder: str, sig: tuple):
    """Compile the core of ``key`` for ``sig`` in a child process (numba compiles one
    function at a time in a process, so the law and model units compile here meanwhile,
    on the other core), unless it is cached, compiled here already, being compiled aside,
    or the machine has one core; returns the child (``subprocess.Popen``) or None."""
    import os
    import pickle
    import subprocess
    import sys
    if os.environ.get(_ASIDE_ENV, "1") == "0" or (os.cpu_count() or 1) < 2 or \
            _cached(folder) or folder in _aside:
        return _aside.get(folder)
    code = ("import pickle, sys\n"
            "key, sig, path = pickle.loads(sys.stdin.buffer.read())\n"
            "sys.path[:0] = path\n"
            "from ltsmc import kernels\n"
            "kernel, folder = kernels.core_for(*key[1:])\n"
            "kernels._compile(kernel, folder, sig)\n")
    try:
        child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        child.stdin.write(pickle.dumps((key, sig, list(sys.path))))
        child.stdin.close()
    except OSError:
        return None
    _aside[folder] = child
    return child


def run_split(law_n, args: tuple, margs: ML.MetricArgs, chunks: list[tuple[int, int]],
              keep_tau: bool = False, threads: int = 1, name: str = "", tanh: bool = True,
              on_done=None, layouts: tuple = ((), ()), lanes: int = engine.LANES) -> None:
    """:func:`run_fast` on the split engine (:mod:`ltsmc.units`): the core of the plant,
    the ops unit of the controller's model and the law's own unit, each compiled (or
    loaded) alone; the same arguments, the same bits."""
    nom_mdh, o, G, ph, P, mdh, n = args[:7]
    rest = args[7:]
    n_samples = rest[0].shape[0]
    st0, DG = rest[11], rest[18]
    n, n_pa, n_ph = int(n), int(P.shape[1]), int(ph.size)
    plant_fric = li.friction_flag(mdh, P, n, rest[-1])
    nom_fric = li.friction_flag(nom_mdh, ph, n)
    key = ("core", n, int(mdh), n_pa, n_ph, float(plant_fric), int(lanes))
    core, folder = core_for(*key[1:])
    # the reference rows are read through their address: C order, rows of n
    R_, RD, RDD = (np.ascontiguousarray(a, dtype=np.float64) for a in rest[:3])
    rest = (R_, RD, RDD) + tuple(rest[3:])
    call = tuple(np.array(a) if isinstance(a, np.ndarray) and not a.flags.writeable else a
                 for a in (o, G, ph, P, *rest, *margs))
    empty = np.empty((0, 0, 0))
    sig = tuple(numba.typeof(a) for a in (*call, empty, 0, 0, 0, 0, 0))
    child = None
    if tuple(sig) not in core.overloads:
        _announce(folder, f"the engine core for {n} joints (once for every law)",
                  f"about {5 * n} s on two cores")     # measured: 12 s for 3, 36 s for 7
        child = _core_aside(key, folder, sig)
    ops = ops_unit(int(nom_mdh), n, n_ph, nom_fric, int(lanes))
    law = law_unit(law_n, n, int(nom_mdh), n_pa, n_ph, layouts, int(G.shape[1]),
                   int(st0.shape[1]), int(DG.shape[2]), nom_fric, bool(tanh), int(lanes),
                   name=name)
    if child is not None:
        import time
        t0 = time.perf_counter()
        child.wait()             # then the core loads from the cache (or, if the child
        _aside.pop(folder, None)  # failed, compiles here)
        if child.returncode == 0 and _cached(folder):
            COMPILED.append((f"the engine core for {n} joints, in a child process (the "
                             "wait after this process's own units)", folder,
                             time.perf_counter() - t0))
    try:
        _compile(core, folder, sig, what=f"the engine core for {n} joints (once for every "
                 "law)")
    except numba.core.errors.NumbaError as err:
        first = str(err).strip().splitlines()[0][:200]
        raise engine.NotCompiledError(f"the engine core could not be compiled ({first})"
                                      ) from None
    law_addr, ops_addr = int(law.address), int(ops.address)

    def one(lo: int, hi: int) -> None:
        tauf = np.empty((n_samples, n, hi - lo)) if keep_tau else empty
        core(*call, tauf, lo, lo, hi, law_addr, ops_addr)
        if on_done is not None:
            on_done(lo, hi, tauf)

    if chunks:
        engine.run_chunks(one, chunks, threads)
