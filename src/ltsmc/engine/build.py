"""Building the engine's compile units (:mod:`ltsmc.controllers.buffer`) and the fused kernel.

* :func:`core_for`: the core, a cached ``njit`` dispatcher per arm shape and block
  width;
* :func:`plant_unit`: the plant's RK4 step (per provider, arm shape, width, rigid or
  elastic; its friction read at run time), a cached
  ``cfunc`` the core calls once per sample;
* :func:`ops_unit`: the controller model's operations, a cached ``cfunc``;
* :func:`law_unit`: one law, a cached ``cfunc`` the core calls once per sample;
* :func:`kernel_for`: the *fused* kernel of one law: the same core loop calling the same
  law body directly instead of through an address, with the model's formulas inlined
  (``engine_name = "fused"``; a kernel per law, compiled as before the split).

Compiling and caching are :mod:`ltsmc.engine.compiling`'s, running :mod:`ltsmc.engine.kernels`'.
"""

from __future__ import annotations

import numba
from numba.extending import register_jitable

from . import blocks
from ..controllers import buffer
from ..arms._rbd import NW
from ..controllers import interface as li
from .compiling import (COMPILE_ERRORS, _anon, _build_cfunc, _law_source_key,
                         _unit_folder, kernel_cache)

# This module's functions are compiled (numba.njit, cfunc): its text names njit so that
# the kernels' cache key (util.kernelcache.source_digest) covers it.

__all__ = ["core_for", "plant_unit", "ops_unit", "law_unit", "kernel_for"]

_units: dict = {}      # every unit built in this process, by key
_kernels: dict = {}    # every fused kernel built in this process, by key


def core_for(n: int, n_pa: int, n_ph: int, width: int):
    """The split engine's core (:func:`ltsmc.engine.compiled._make_core_loop`) for an arm of
    ``n`` joints, ``n_pa`` plant and ``n_ph`` nominal parameters and ``width`` lanes:
    ``(dispatcher, cache folder)``.  The plant's provider and friction are the plant
    unit's (:func:`plant_unit`), so one core serves both (a plant with and one without
    friction were two cores)."""
    from .compiled import _make_core_loop
    key = ("core", int(n), int(n_pa), int(n_ph), int(width))
    if key in _units:
        return _units[key]
    folder = _unit_folder("core", key)
    # the provider and friction flag are the plant unit's: unused by the split core
    loop = _make_core_loop(int(n), 0, int(n_pa), int(n_ph), 0.0, int(width))
    loop.__qualname__ = loop.__name__ = "core_" + folder[5:]
    with kernel_cache(folder):
        kernel = numba.njit(nogil=True, error_model="numpy", cache=True)(loop)
    _units[key] = (kernel, folder)
    return _units[key]


def ops_unit(kind: int, n: int, n_ph: int, fric: float, width: int):
    """The model-ops unit (:mod:`ltsmc.controllers.buffer`) of a nominal model of ``kind`` (an arm's DH
    convention or ``EXPLICIT``), ``n`` joints and ``n_ph`` parameters, with its friction
    (``fric`` 0.0: none, left out) on blocks of ``width`` lanes: a cfunc ``(region, op,
    accel_units)`` computing :func:`~ltsmc.controllers.interface.torque_of`,
    :func:`~ltsmc.controllers.interface.mass_matrix`, ``lyapunov_output`` or the sliding
    laws' tail
    (:func:`~ltsmc.controllers.interface.sliding_tail`: the torque, then with its
    diagnostics the mass matrix, ``V`` and ``eta``) on the rows of its region.  The tail
    was compiled into every sliding law's unit (2 of a law unit's 6 s on the 2-core
    first-generation EPYC)."""
    from ..arms import _rbd as R
    key = ("ops", int(kind), int(n), int(n_ph), float(fric), int(width))
    if key in _units:
        return _units[key]
    folder = _unit_folder("ops", key)
    (o_p, o_w, o_a, o_rb, o_s, o_t, o_m, o_qx, o_qdx, o_tx, o_kx, o_vx, o_ex,
     rows) = buffer.ops_rows(n, n_ph)
    kind_c, n_c, fric_c, LW = int(kind), int(n), float(fric), int(width)
    # one provider per unit (a branch on the model's kind would type and lower the other
    # provider too: the explicit PUMA's unit compiled RNEA and CRBA)
    rigid = kind_c != li.EXPLICIT
    torque = li.torque_rigid if rigid else li.torque_explicit
    mass = R.crba if rigid else buffer.no_mass

    def ops_fn(region, op, accel_units):
        W = numba.carray(buffer.as_ptr(region), (rows, LW))
        m = li.Model(kind_c, n_c, W[o_p:o_p + n_ph],
                     W[o_w:o_w + NW * n_c].reshape((NW, n_c, LW)), W[o_a:o_a + n_c],
                     W[o_rb:o_rb + n_c], W[o_s:o_s + n_c], W[o_t:o_t + n_c],
                     W[o_m:o_m + n_c * n_c].reshape((n_c, n_c, LW)), fric_c)
        # each provider's formulas written once (three calls of the CRBA, one per op that
        # needs it, made the seven-joint unit compile 43 s instead of 14 s)
        if op != buffer.OP_MASS and op != buffer.OP_LYAPUNOV:
            torque(m, W[o_qx:o_qx + n_c], W[o_qdx:o_qdx + n_c], W[o_tx:o_tx + n_c],
                   accel_units, range(LW))
        if op != buffer.OP_TORQUE and op != buffer.OP_SLIDING:
            mass(m.params, n_c, m.M, m.W, range(LW))
        if op == buffer.OP_SLIDING_DIAG or op == buffer.OP_LYAPUNOV:
            li.lyapunov(m, W[o_vx:o_vx + 1], range(LW))
        if op == buffer.OP_SLIDING_DIAG:         # the sliding tail's reaching rates
            li.reaching_rates(m, W[o_kx:o_kx + n_c], accel_units, W[o_ex:o_ex + n_c],
                              range(LW))

    ops_fn.__qualname__ = ops_fn.__name__ = "ops_" + folder[4:]
    unit = _build_cfunc(ops_fn, buffer.OPS_SIG, folder,
                        f"the model of {n} joints (once for every law)", "5-15 s")
    _units[key] = unit
    return unit


def plant_unit(n: int, mdh: int, n_pa: int, n_ph: int, width: int, elastic: bool = False):
    """The plant unit of the split engine's core: ``substeps`` RK4 steps of the plant (the
    explicit PUMA's forward dynamics or an arm's RNEA + CRBA + Cholesky) on the block
    buffer's rows (q, qd advanced in place under the torque ``u``, the stages and work
    rows of :func:`buffer.core_layout`), a cfunc :data:`buffer.PLANT_SIG` ``(ws, friction,
    motors, h, substeps, n_fr, pf)`` the core calls once per sample.  Compiled beside the
    core's own loop (most of a rigid-body core's compile was the plant's).  The same RK4 as
    the fused kernel's (``providers``): the same bits.  ``elastic``: the elastic-joint
    plant (``providers._rk4_elastic``), its motors' rows at ``motors``
    (:data:`providers.XE_ROWS` rows of ``width``).

    What the plant's friction vector holds is read at run time, so one unit serves every
    plant of its provider and shape: its length ``n_fr`` (a motor envelope, the friction
    that sticks, ``stages.stick_code``, LuGre's bristles after the motors' rows,
    :data:`providers.ZB_ROWS`) and the joint friction's flag ``pf`` (0.0 leaves it out,
    exactly).  These were compile-time constants, and the suite compiled eight plant units
    of two joints, 20-55 s each on the 2-core first-generation EPYC."""
    from . import providers
    from . import stages
    key = ("plant", int(n), int(mdh), int(n_pa), int(n_ph), int(width), bool(elastic))
    if key in _units:
        return _units[key]
    folder = _unit_folder("plant", key)
    lay = buffer.core_layout(n, n_pa, n_ph)
    n_c, mdh_c, LW, rows = int(n), int(mdh), int(width), lay.rows
    o_k, o_pw, o_pa = lay.o_k, lay.o_pw, lay.o_pa
    o_m = o_pw + NW * n_c
    # the RK4 step of the plant (the three take the same arguments)
    step = providers._rk4_elastic if elastic else (
        providers._rk4_explicit if mdh_c == li.EXPLICIT else providers._rk4_rigid)
    elastic_c = bool(elastic)
    n_motor = providers.XE_ROWS if elastic_c else 0

    def plant_fn(ws, pfr, xe, h, substeps, n_fr, pf):
        W = numba.carray(buffer.as_ptr(ws), (rows, LW))
        fr = numba.carray(buffer.as_ptr(pfr), (n_fr,))
        stick = stages.stick_code(fr, n_c, elastic_c)
        n_xe = max(n_motor + (providers.ZB_ROWS if stick == 2 else 0), 1)
        step(W[o_pa:o_pa + n_pa], mdh_c, n_c, W[0:n_c], W[n_c:2 * n_c],
             W[6 * n_c:7 * n_c], W[5 * n_c:6 * n_c], h, substeps,
             W[o_k:o_k + 11 * n_c].reshape((11, n_c, LW)),
             W[o_pw:o_m].reshape((NW, n_c, LW)),
             W[o_m:o_m + n_c * n_c].reshape((n_c, n_c, LW)), W[o_m + n_c * n_c:o_pa],
             range(LW), fr, pf, numba.carray(buffer.as_ptr(xe), (n_xe, n_c, LW)), stick)

    plant_fn.__qualname__ = plant_fn.__name__ = "plant_" + folder[6:]
    unit = _build_cfunc(plant_fn, buffer.PLANT_SIG, folder,
                        f"the {'elastic-joint ' if elastic else ''}plant of {n} joints "
                        "(once for every law)", f"about {3 * n} s")
    _units[key] = unit
    return unit


def _law_body(jit_law, n: int, kind: int, n_pa: int, n_ph: int, layouts: tuple, n_g: int,
              n_st: int, n_dg: int, fric: float, tanh: bool, width: int, split: bool, name):
    """The function ``(ws, r, rd, rdd, dt, o0..o4, diagnose, ops)`` (:data:`buffer.
    LAW_SIG`) that runs ``jit_law`` on the block buffer at ``ws``: its views at the
    buffer's compile-time offsets (:func:`buffer.core_layout`, then the law's gains,
    state, new state and diagnostics), the law's model a :class:`buffer.SplitModel`
    (``split``: its calls go to the ops unit at ``ops``) or an inline
    :class:`~ltsmc.controllers.interface.Model` (the fused kernel).  A law of the older
    per-lane form (15 positional arguments) runs lane by lane."""
    lay = buffer.core_layout(n, n_pa, n_ph)
    o_p, o_w, o_a, o_rb, o_s, o_t, o_m, o_qx, o_qdx, o_tx, o_kx, o_vx, o_ex, _ = [
        lay.o_mo + x for x in buffer.ops_rows(n, n_ph)]
    ns, nd = max(int(n_st), 1), max(int(n_dg), 1)
    o_g = lay.rows
    o_st = o_g + int(n_g)
    o_sn = o_st + ns
    o_dg = o_sn + ns
    rows = o_dg + nd
    n_c, kind_c, fric_c, tanh_c, LW = int(n), int(kind), float(fric), bool(tanh), int(width)
    region_off = 8 * LW * lay.o_mo

    split_c, lanes_c = bool(split), li.is_lanes_law(jit_law)
    make_g = make_d = None                  # the older per-lane form reads flat rows
    if lanes_c:
        make_g = li.named_rows("Gains", layouts[0])[1]
        make_d = li.named_rows("Diagnostics", layouts[1])[1]

    # One function, its model and the law's call written out in it (``split_c`` and
    # ``lanes_c`` are constants: numba prunes the branches not taken before typing).  As
    # functions of their own, the model's and the call's were each compiled and optimised
    # alone first: a law unit took 4.8 s against 3.5 s so (the 2-core first-generation
    # EPYC).
    def law_fn(ws, pr, prd, prdd, dt, o0, o1, o2, o3, o4, diag, ops):
        W = numba.carray(buffer.as_ptr(ws), (rows, LW))
        c = li.Context(n_c, dt, (o0, o1, o2, o3, o4), W[2 * n_c:3 * n_c],
                       W[3 * n_c:4 * n_c], numba.carray(buffer.as_ptr(pr), (n_c,)),
                       numba.carray(buffer.as_ptr(prd), (n_c,)),
                       numba.carray(buffer.as_ptr(prdd), (n_c,)), W[o_st:o_st + ns],
                       W[o_sn:o_sn + ns], W[4 * n_c:5 * n_c], tanh_c, diag != 0,
                       W[11 * n_c:12 * n_c], W[8 * n_c:9 * n_c], W[9 * n_c:10 * n_c],
                       W[10 * n_c:11 * n_c])
        P, A = W[o_p:o_p + n_ph], W[o_a:o_a + n_c]
        Wr = W[o_w:o_w + NW * n_c].reshape((NW, n_c, LW))
        RB, S, T = W[o_rb:o_rb + n_c], W[o_s:o_s + n_c], W[o_t:o_t + n_c]
        M = W[o_m:o_m + n_c * n_c].reshape((n_c, n_c, LW))
        if split_c:       # the model's calls go to the ops unit at ``ops``
            m = buffer.SplitModel(kind_c, n_c, P, Wr, A, RB, S, T, M, fric_c, ops,
                                  ws + region_off, W[o_qx:o_qx + n_c], W[o_qdx:o_qdx + n_c],
                                  W[o_tx:o_tx + n_c], W[o_kx:o_kx + n_c], W[o_vx:o_vx + 1],
                                  W[o_ex:o_ex + n_c])
        else:             # the fused kernel: the model's formulas inline
            m = li.Model(kind_c, n_c, P, Wr, A, RB, S, T, M, fric_c)
        if lanes_c:
            jit_law(c, make_g(W[o_g:o_g + n_g]), m, make_d(W[o_dg:o_dg + nd]), range(LW))
        else:             # the older per-lane form, lane by lane
            for l in range(LW):
                jit_law(c.o, W[o_g:o_g + n_g], m, c.dt, c.q, c.qd, c.r, c.rd, c.rdd, c.st,
                        c.sn, c.tau, W[o_dg:o_dg + nd], l, tanh_c)

    law_fn.__qualname__ = law_fn.__name__ = f"law_{name}"
    return law_fn


def _jit(law_n):
    try:
        return law_n if hasattr(law_n, "py_func") else register_jitable(law_n)
    except Exception as err:  # pragma: no cover - register_jitable rarely fails itself
        raise blocks.NotCompiledError(f"law {law_n!r}: {err}") from None


def law_unit(law_n, n: int, kind: int, n_pa: int, n_ph: int, layouts: tuple, n_g: int,
             n_st: int, n_dg: int, fric: float, tanh: bool, width: int, name: str = ""):
    """The law unit (:mod:`ltsmc.controllers.buffer`) of ``law_n`` on a block buffer of the arm shape
    ``(n, n_pa, n_ph)`` and the law's ``layouts``, gains, state and diagnostics sizes: a
    cfunc :data:`buffer.LAW_SIG` the core calls once per sample.  Its model calls go to the
    ops unit whose address it receives; cached in a folder keyed by the kernel sources,
    the law's source and all of the above."""
    key = ("law", law_n, int(n), int(kind), int(n_pa), int(n_ph), layouts, int(n_g),
           int(n_st), int(n_dg), float(fric), bool(tanh), int(width))
    if key in _units:
        return _units[key]
    src = _law_source_key(law_n)
    folder = None if src is None else _unit_folder("law", src, key[2:])
    tag = folder[4:] if folder is not None else f"u{next(_anon)}"
    fn = _law_body(_jit(law_n), *key[2:], split=True, name=tag)
    try:
        unit = _build_cfunc(fn, buffer.LAW_SIG, folder, f"{name or 'the law'} for {n} joints")
    except COMPILE_ERRORS as err:
        first = str(err).strip().splitlines()[0][:200]
        raise blocks.NotCompiledError(
            f"{name or 'the law'} could not be compiled by numba ({first}); engine "
            '"reference" (--engine reference) runs any Python law') from None
    _units[key] = unit
    return unit


def kernel_for(law_n, shape: tuple, layouts: tuple = ((), ())) -> tuple:
    """The fused kernel of the n-joint law ``law_n``: the core loop of the arm ``shape =
    (n, mdh, nom_mdh, n_pa, n_ph, n_g, n_st, n_dg, plant_fric, nom_fric, tanh, width)``
    calling the law's body (:func:`_law_body`, its model inline) directly, once per
    process, cached on disk in a folder of its own keyed by the kernel sources, the law's
    source, the shape and the ``layouts``.  Every generated function is named after that
    folder: numba names compiled functions by qualified name, argument types and a
    per-process counter, so two kernels compiled in two processes and loaded into a third
    could otherwise call each other's law.  Returns ``(dispatcher, folder or None)``."""
    from .compiled import _make_core_loop
    if len(shape) == 11:                      # no width given: the default block
        shape = tuple(shape) + (blocks.LANES,)
    key = (law_n, tuple(shape), layouts)
    if key in _kernels:
        return _kernels[key]
    n, mdh, nom_mdh, n_pa, n_ph, n_g, n_st, n_dg, plant_fric, nom_fric, tanh, width = shape
    src = _law_source_key(law_n)
    folder = None if src is None else _unit_folder("arm-loop", src, repr((shape, layouts)))
    tag = folder[9:] if folder is not None else f"u{next(_anon)}"
    body = register_jitable(error_model="numpy")(_law_body(
        _jit(law_n), n, nom_mdh, n_pa, n_ph, layouts, n_g, n_st, n_dg, nom_fric, tanh,
        width, split=False, name=tag))
    loop = _make_core_loop(int(n), int(mdh), int(n_pa), int(n_ph), float(plant_fric),
                           int(width), law_body=body)
    loop.__qualname__ = loop.__name__ = f"block_loop_{tag}"
    if folder is None:
        kernel = numba.njit(nogil=True, error_model="numpy")(loop)
    else:
        with kernel_cache(folder):
            kernel = numba.njit(nogil=True, error_model="numpy", cache=True)(loop)
    _kernels[key] = (kernel, folder)
    return _kernels[key]
