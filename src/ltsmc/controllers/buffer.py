"""The compile units of the split engine and the calls between them.

A fused kernel (:func:`ltsmc.engine.build.kernel_for`) compiles one law together with the
whole plant, the law's nominal model, sensing, drives and the metric accumulators, so all
of that law-independent code is optimised again for every law.  The split engine
compiles four units instead, each cached on disk under a key of what it depends on:

* the **core** (:func:`ltsmc.engine.compiled._make_core_loop`): time loop, sensing, delay,
  drives, the metric accumulators, the divergence check; per joints, parameter counts and
  block width.  It depends on neither the law nor the plant's provider;
* the **plant** (:func:`ltsmc.engine.build.plant_unit`): the plant's RK4 step, called once
  per sample; per provider (the explicit PUMA or an arm's RNEA + CRBA + Cholesky), joints,
  parameter counts, plant friction and width;
* the **model ops** (:func:`ltsmc.engine.build.ops_unit`): the nominal model's inverse
  dynamics and mass matrix (RNEA, CRBA or the explicit PUMA formulas), per model kind,
  joints, parameter count, model friction and width;
* the **law** (:func:`ltsmc.engine.build.law_unit`): one law alone, with the law
  interface's light helpers (switching functions, the sliding tail's bookkeeping), per
  law, its layouts, joints and the block layout.

All four work on one block buffer ``WS (rows, width)``: the core's rows first (their
offsets depend only on the arm), the law's gains, state and diagnostics after.  A unit
called by another is a numba ``cfunc``; its address is passed at run time as an int64
argument (never a closure constant: numba hashes a closure's contents into the cache key,
and a cfunc baked in as a constant makes its caller uncacheable) and called through
:func:`call_void`.  Every unit rebuilds its views from the one buffer pointer with
compile-time offsets and width (:func:`view`), so its lane loops have affine, provably
disjoint accesses and vectorise as in the fused kernel (a unit that saw its rows as
unrelated pointers kept them scalar).  The law's model calls (:func:`~ltsmc.controllers.
interface.torque_of`, :func:`~ltsmc.controllers.interface.mass_matrix`) become calls of the
ops unit when the law's model is a :class:`SplitModel` (the choice is made by type, at
compile time): their arrays are copied into the ops unit's fixed rows and back, which is
exact, so every run gives the bits of the fused kernel.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, register_jitable

from ..arms._rbd import NW

__all__ = ["as_ptr", "addr_of", "call_void", "SplitModel", "CoreLayout",
           "OP_TORQUE", "OP_MASS", "LAW_SIG", "OPS_SIG", "PLANT_SIG"]

JIT = dict(error_model="numpy")

# This module's functions are compiled into the units (its text names njit and
# register_jitable, so the kernels' cache key covers it).

#: the model ops (the ``op`` argument of the ops unit): the torque, the mass matrix, the
#: sliding laws' tail (the torque and ``S``; with ``_DIAG`` ``V`` and ``eta`` as well),
#: the mass matrix and ``V`` (``interface.lyapunov_output``)
OP_TORQUE, OP_MASS, OP_SLIDING, OP_SLIDING_DIAG, OP_LYAPUNOV = 0, 1, 2, 3, 4

#: the C signatures: a law ``(ws, r, rd, rdd, dt, o0..o4, diagnose, ops)``, the ops
#: unit ``(region, op, accel_units)`` and the plant unit ``(ws, friction, motors, h,
#: substeps, friction's length, friction flag)``; pointers travel as int64
LAW_SIG = types.void(types.int64, types.int64, types.int64, types.int64, types.float64,
                     types.int64, types.int64, types.int64, types.int64, types.int64,
                     types.int64, types.int64)
OPS_SIG = types.void(types.int64, types.int64, types.int64)
PLANT_SIG = types.void(types.int64, types.int64, types.int64, types.float64, types.int64,
                       types.int64, types.float64)


@intrinsic
def as_ptr(typingctx, addr):
    """The int64 ``addr`` as a ``float64*`` (for ``numba.carray``)."""
    sig = types.CPointer(types.float64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))
    return sig, codegen


@intrinsic
def addr_of(typingctx, arr):
    """The address of an array's first element, as an int64."""
    sig = types.int64(arr)

    def codegen(context, builder, signature, args):
        a = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.ptrtoint(a.data, ir.IntType(64))
    return sig, codegen


@intrinsic
def call_void(typingctx, addr, args):
    """Call the C function at ``addr`` (an int64: a cfunc's address passed at run time)
    with the scalars of the tuple ``args``; it returns nothing."""
    sig = types.void(addr, args)

    def codegen(context, builder, signature, llargs):
        tys = signature.args[1].types
        fnty = ir.FunctionType(ir.VoidType(), [context.get_value_type(t) for t in tys])
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        builder.call(fn, [builder.extract_value(llargs[1], i) for i in range(len(tys))])
        return context.get_dummy_value()
    return sig, codegen


class SplitModel(NamedTuple):
    """The law's nominal model inside a law unit: :class:`~ltsmc.controllers.interface.
    Model`'s fields (views of the ops unit's rows), then the ops unit's address, its rows'
    address and the in/out rows of its calls."""

    kind: int
    n: int
    params: np.ndarray
    W: np.ndarray
    A: np.ndarray
    RB: np.ndarray
    S: np.ndarray
    T: np.ndarray
    M: np.ndarray
    friction: float
    ops: int                # address of the ops unit (a cfunc)
    region: int             # address of the ops unit's first row
    QX: np.ndarray          # (n, lanes) the call's q
    QDX: np.ndarray         # (n, lanes) the call's qd
    TX: np.ndarray          # (n, lanes) the call's torque
    KX: np.ndarray          # (n, lanes) the sliding tail's switching gains
    VX: np.ndarray          # (1, lanes) its V
    EX: np.ndarray          # (n, lanes) its reaching rates eta


class CoreLayout(NamedTuple):
    """Row offsets of the block buffer (all compile-time constants of the units).

    Rows ``0..12n``: q, qd, qm, qdm, tau, ta, u, tc, lim, sat, qddm, ea (the torque the
    motor envelope lets through at the sample's start, ``ta`` without one); then the ops unit's region (``o_mo``,
    :func:`ops_rows`), the RK4 stages, the plant's work rows, the plant's parameters; the
    law's rows start at ``rows`` (gains, state, new state, diagnostics)."""

    n: int
    n_pa: int
    n_ph: int
    o_mo: int
    o_k: int
    o_pw: int
    o_pa: int
    rows: int


def ops_rows(n: int, n_ph: int) -> tuple[int, ...]:
    """Offsets inside the ops unit's region: params, W, A, RB, S, T, M, QX, QDX, TX, KX,
    VX, EX, and the region's rows."""
    o_p = 0
    o_w = o_p + n_ph
    o_a = o_w + NW * n
    o_rb = o_a + n
    o_s = o_rb + n
    o_t = o_s + n
    o_m = o_t + n
    o_qx = o_m + n * n
    o_qdx = o_qx + n
    o_tx = o_qdx + n
    o_kx = o_tx + n
    o_vx = o_kx + n
    o_ex = o_vx + 1
    return (o_p, o_w, o_a, o_rb, o_s, o_t, o_m, o_qx, o_qdx, o_tx, o_kx, o_vx, o_ex,
            o_ex + n)


def core_layout(n: int, n_pa: int, n_ph: int) -> CoreLayout:
    """The block buffer's core rows for an arm of ``n`` joints, ``n_pa`` plant and
    ``n_ph`` nominal parameters."""
    o_mo = 12 * n                 # state, measured, torques, the drive's limit and cut,
    #                               the measured acceleration, the envelope's torque
    o_k = o_mo + ops_rows(n, n_ph)[-1]
    o_pw = o_k + 11 * n
    o_pa = o_pw + NW * n + n * n + n
    return CoreLayout(n, n_pa, n_ph, o_mo, o_k, o_pw, o_pa, o_pa + n_pa)


@register_jitable(**JIT)
def copy_rows(src, dst, n, lanes):
    """``dst[i, l] = src[i, l]`` for the ``n`` rows (exact)."""
    for i in range(n):
        for l in lanes:
            dst[i, l] = src[i, l]


@register_jitable(**JIT)
def split_torque_of(m, q, qd, tau, accel_units, lanes):
    """``interface.torque_of`` through the ops unit: q, qd in its rows, the torque out."""
    copy_rows(q, m.QX, m.n, lanes)
    copy_rows(qd, m.QDX, m.n, lanes)
    call_void(m.ops, (m.region, OP_TORQUE, np.int64(accel_units)))
    copy_rows(m.TX, tau, m.n, lanes)


@register_jitable(**JIT)
def split_sliding_tail(m, q, qd, tau, k, accel_units, S_out, V_out, eta_out, lanes,
                       diagnose):
    """``interface.sliding_tail`` through the ops unit (one call: the torque, and with
    ``diagnose`` the mass matrix, ``V`` and ``eta``); ``S`` is in its rows already."""
    copy_rows(q, m.QX, m.n, lanes)
    copy_rows(qd, m.QDX, m.n, lanes)
    if diagnose:
        copy_rows(k, m.KX, m.n, lanes)
        call_void(m.ops, (m.region, OP_SLIDING_DIAG, np.int64(accel_units)))
    else:
        call_void(m.ops, (m.region, OP_SLIDING, np.int64(accel_units)))
    copy_rows(m.TX, tau, m.n, lanes)
    copy_rows(m.S, S_out, m.n, lanes)
    if diagnose:
        copy_rows(m.VX, V_out, 1, lanes)
        copy_rows(m.EX, eta_out, m.n, lanes)


@register_jitable(**JIT)
def split_lyapunov_output(m, c, V_out, lanes):
    """``interface.lyapunov_output`` through the ops unit (``S`` is in its rows)."""
    if c.diagnose:
        call_void(m.ops, (m.region, OP_LYAPUNOV, np.int64(0)))
        copy_rows(m.VX, V_out, 1, lanes)


@register_jitable(**JIT)
def split_mass_matrix(m, lanes):
    """``interface.mass_matrix`` through the ops unit (the explicit model's was filled by
    its torque call, as in ``interface.mass_matrix``)."""
    if m.kind != -1:
        call_void(m.ops, (m.region, OP_MASS, np.int64(0)))


@register_jitable(**JIT)
def no_mass(ph, n, M, W, lanes):
    """The explicit model's mass matrix call: nothing (its torque call filled it)."""
    return
