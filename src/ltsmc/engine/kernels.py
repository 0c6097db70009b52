"""Compiling and caching the engine's units and kernels, and running them.

:func:`run_fast` runs a batch in the split engine (:mod:`ltsmc.controllers.buffer`: the plant's core,
the controller model's ops and the law, each a unit of its own, built by
:mod:`ltsmc.engine.build`) or in a law's fused kernel, compiling each unit (or loading it
from the disk cache) under the LLVM options measured for it, a cold core in a child
process beside the rest, and runs the batch in chunks on threads.  Each unit caches in a
folder of its own keyed by the kernel sources and what the unit depends on.
"""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np

from . import blocks
from . import metrics_loop as ML
from . import providers
from .compiling import (_LLVM_OPTIONS, COMPILE_ERRORS, COMPILED,  # noqa: F401
                         _announce, _compile, _digest, _unit_folder)
from ..util.kernelcache import cache_base
from ..controllers import interface as li
from .build import (_kernels, _units, core_for, kernel_for,  # noqa: F401
                         law_unit, ops_unit, plant_unit)

__all__ = ["kernel_for", "run_fast", "core_for", "plant_unit", "ops_unit", "law_unit",
           "COMPILED"]



def _cached(folder: str | None) -> bool:
    """Whether ``folder`` holds a compiled unit already (numba's index files)."""
    if folder is None:
        return False
    path = Path(cache_base()) / folder
    return path.is_dir() and any(path.rglob("*.nbi"))


#: set to 0 to compile every unit in this process (``LTSMC_COMPILE_ASIDE``)
_ASIDE_ENV = "LTSMC_COMPILE_ASIDE"
_children: dict = {}   # the children compiling a unit, by its cache folder


def _aside(key: tuple, folder: str, sig: tuple | None = None):
    """Compile the law-independent unit of ``key`` in a child process (numba compiles one
    function at a time in a process, so the law and model units compile here meanwhile,
    on the other core): the core (``key[0] == "core"``) for the signature ``sig``, or the
    plant unit (``"plant"``).  Nothing is started when the unit is cached, being compiled
    aside, or the machine has one core; returns the child (``subprocess.Popen``) or
    None."""
    import os
    import pickle
    import subprocess
    import sys
    if os.environ.get(_ASIDE_ENV, "1") == "0" or (os.cpu_count() or 1) < 2 or \
            _cached(folder) or folder in _children:
        return _children.get(folder)
    code = ("import pickle, sys\n"
            "key, sig, path = pickle.loads(sys.stdin.buffer.read())\n"
            "sys.path[:0] = path\n"
            "from ltsmc.engine import kernels\n"
            "if key[0] == 'core':\n"
            "    kernel, folder = kernels.core_for(*key[1:])\n"
            "    kernels._compile(kernel, folder, sig)\n"
            "else:\n"
            "    kernels.plant_unit(*key[1:])\n")
    try:
        child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        child.stdin.write(pickle.dumps((key, sig, list(sys.path))))
        child.stdin.close()
    except OSError:
        return None
    _children[folder] = child
    return child


def _join(child, folder: str, what: str) -> None:
    """Wait for the ``child`` compiling the unit cached in ``folder`` (None: nothing to
    wait for); then the unit loads from the cache (or, if the child failed, compiles in
    this process)."""
    import time
    if child is None:
        return
    t0 = time.perf_counter()
    child.wait()
    _children.pop(folder, None)
    if child.returncode == 0 and _cached(folder):
        COMPILED.append((f"{what}, in a child process (the wait after this process's "
                         "own units)", folder, time.perf_counter() - t0))


def run_fast(law_n, args: tuple, margs: ML.MetricArgs, chunks: list[tuple[int, int]],
             keep_tau: bool = False, threads: int = 1, name: str = "", tanh: bool = True,
             on_done=None, layouts: tuple = ((), ()), lanes: int = blocks.LANES,
             fused: bool = False) -> None:
    """Compiled execution of the n-joint law ``law_n``: ``args`` as :func:`run_reference`
    after ``law`` (with ``ph`` the nominal arm parameters instead of ``nm``, and the
    nominal convention ``nom_mdh`` first), the metrics accumulated into ``margs``.

    The split engine (:mod:`ltsmc.controllers.buffer`): the core, the plant unit, the controller
    model's ops unit and the law's own unit, each compiled (or loaded) alone; a core and a
    rigid-body plant unit that are not cached compile in child processes meanwhile
    (:func:`_aside`).  ``fused``: the law's fused kernel instead (:func:`kernel_for`), the
    same bits.

    ``chunks`` are ``(lo, hi)`` run ranges covering the batch, simulated on ``threads``
    threads (``blocks.run_chunks``); with ``keep_tau`` each chunk keeps its full-rate
    applied torque in a buffer ``(n_samples, n, hi - lo)`` that lives while
    ``on_done(lo, hi, buffer)`` runs (the spectra).  ``tanh``: whether the law's options
    may reach ``tanh`` (a libm call, which keeps the law's lane loop scalar); ``name``
    names the law in errors; ``layouts`` the law's gains and diagnostics
    (``interface.law_layouts``); ``lanes`` the block width (a core of its own per
    width).  Runs are independent and every lane computes the same IEEE operations, so
    nothing depends on chunks, threads or the width."""
    nom_mdh, o, G, ph, P, mdh, n = args[:7]
    rest = args[7:]
    n_samples = rest[0].shape[0]
    st0, DG = rest[11], rest[18]
    n, n_pa, n_ph = int(n), int(P.shape[1]), int(ph.size)
    plant_fric = li.friction_flag(mdh, P, n, rest[-2])
    nom_fric = li.friction_flag(nom_mdh, ph, n)
    sizes = (int(G.shape[1]), int(st0.shape[1]), int(DG.shape[2]))
    # the reference rows and the friction vector are read through their addresses
    R_, RD, RDD = (np.ascontiguousarray(a, dtype=np.float64) for a in rest[:3])
    fr = np.ascontiguousarray(rest[-2], dtype=np.float64)
    xe0 = np.ascontiguousarray(rest[-1], dtype=np.float64)
    elastic = xe0.shape[1] >= providers.XE_ROWS * n   # an elastic-joint plant's motors
    rest = (R_, RD, RDD) + tuple(rest[3:-2]) + (fr, xe0)
    # a read-only input (a broadcast view: q0 of a single run) is another numba type, and
    # so another compile of the same kernel: inputs are made writable copies
    call = tuple(np.array(a) if isinstance(a, np.ndarray) and not a.flags.writeable else a
                 for a in (o, G, ph, P, *rest, *margs))
    empty = np.empty((0, 0, 0))
    sig = tuple(numba.typeof(a) for a in (*call, empty, 0, 0, 0, 0, 0, 0, 0.0))
    what = f"the engine core for {n} joints (once for every law)"
    if fused:
        kernel, folder = kernel_for(law_n, (n, int(mdh), int(nom_mdh), n_pa, n_ph, *sizes,
                                            plant_fric, nom_fric, bool(tanh), int(lanes)),
                                    layouts)
        what = f"the fused kernel of {name or 'the law'} for {n} joints"
        law_addr = ops_addr = plant_addr = 0
    else:
        key = ("core", n, n_pa, n_ph, int(lanes))
        kernel, folder = core_for(*key[1:])
        child = None
        if tuple(sig) not in kernel.overloads:
            _announce(folder, what, f"about {5 * n} s on two cores")  # 12 s: 3, 36 s: 7
            child = _aside(key, folder, sig)
        # the plant's friction (its flag, a motor envelope, the friction that sticks) is
        # read at run time: one plant unit per provider, shape, width, rigid or elastic
        pkey = ("plant", n, int(mdh), n_pa, n_ph, int(lanes), elastic)
        # a rigid-body plant (RNEA + CRBA + Cholesky, 10-19 s) compiles aside as well; the
        # explicit PUMA's (2 s) compiles here, quicker than a child process starts; one
        # built in this process already is not looked for on disk (a tuning calls this
        # every generation)
        pchild = pfolder = None
        if pkey not in _units and int(mdh) != li.EXPLICIT:
            pfolder = _unit_folder("plant", pkey)
            pchild = _aside(pkey, pfolder)
        ops = ops_unit(int(nom_mdh), n, n_ph, nom_fric, int(lanes))
        law = law_unit(law_n, n, int(nom_mdh), n_pa, n_ph, layouts, *sizes, nom_fric,
                       bool(tanh), int(lanes), name=name)
        _join(pchild, pfolder, f"the plant of {n} joints (once for every law)")
        plant = plant_unit(*pkey[1:])
        law_addr, ops_addr = int(law.address), int(ops.address)
        plant_addr = int(plant.address)
        _join(child, folder, what)
    try:
        _compile(kernel, folder, sig, what=what)
    except COMPILE_ERRORS as err:
        first = str(err).strip().splitlines()[0][:200]
        raise blocks.NotCompiledError(
            f"{name or 'the law'} could not be compiled by numba ({first}); engine "
            '"reference" (--engine reference) runs any Python law') from None

    def one(lo: int, hi: int) -> None:
        tauf = np.empty((n_samples, n, hi - lo)) if keep_tau else empty
        kernel(*call, tauf, lo, lo, hi, law_addr, ops_addr, plant_addr, plant_fric)
        if on_done is not None:
            on_done(lo, hi, tauf)

    if chunks:
        blocks.run_chunks(one, chunks, threads)
