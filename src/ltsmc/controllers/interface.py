"""The law interface: what a control law reads and writes, by name, on every arm.

A law is one function ``law(c, g, m, d, lanes)`` (numba's ``register_jitable``), the
controller class's ``law_n``.  It reads

* ``c``, a :class:`Context`: ``c.n`` joints, ``c.dt`` the control period, ``c.o`` the
  law's discrete options (ints, :meth:`Controller.options`), the measured ``c.q[i, l]``,
  ``c.qd[i, l]``, the reference ``c.r[i]``, ``c.rd[i]``, ``c.rdd[i]``, the law's state
  ``c.st[j, l]``, the torque the drive applied over the previous sample ``c.ta[i, l]``,
  the drive's torque limit ``c.lim[i, l]`` (inf: none), whether the drive cut that
  sample's command, ``c.sat[i, l]`` (+1 from above, -1 from below, 0), and the second-order
  differentiator's acceleration estimate ``c.qdd[i, l]`` (zeros from other sensors); it
  writes the new state
  ``c.sn[j, l]`` and the torque ``c.tau[i, l]``;
* ``g``, the gains by the names the class declares in ``gains`` (``g.lam[i, l]``; a
  gain of width 1 is ``g.K_alpha[0, l]``);
* ``m``, the controller's nominal model (a :class:`Model` workspace) through the calls
  below: :func:`model_torque`, :func:`mass_matrix`, :func:`lyapunov`,
  :func:`lyapunov_output`, :func:`sliding_output`;
* ``d``, the diagnostics by the names the class declares in ``diagnostics``
  (``d.S[i, l]``, ``d.V[0, l]``), which the law writes.  They are outputs: on a sample
  whose diagnostics nobody reads (``c.diagnose`` False: the compiled engine neither
  records this sample nor is it a step sample, where the metrics read ``eta``) a law may
  leave out work done only for them (:func:`sliding_output` and :func:`lyapunov_output`
  then skip the CRBA of ``V`` and ``eta``, and the rows keep their last values).  A law
  must not read them back.

``l`` runs over ``lanes``: the runs of a block inside the compiled engine (``range(64)``)
and ``(slice(None),)`` in numpy (every run at once).  A law loops ``for l in lanes``
innermost, around arithmetic only, so that the engine's compiler vectorises it across runs;
the model calls take ``lanes`` too and run vectorised.  Per-lane code must therefore be
branch-free on per-run values (``np.minimum``, ``np.sign``, ``a * (b > c)``); branches on
options (``c.o[k]``) and on joints are free.

The same function runs in the compiled engine and in numpy (``engine = "reference"``), on
the paper's PUMA (the explicit model, ``m.kind == EXPLICIT``) and on any arm (RNEA, CRBA).
"""

from __future__ import annotations

from collections import namedtuple
from typing import NamedTuple

import numpy as np
from numba.extending import overload, register_jitable

from ..util import libm
from . import buffer
from ._windup import ANTI_WINDUP, kept, unwound      # the anti-windup rule, by name here
from ..arms import _rbd as R
from ..models import _puma560_formulas as F

__all__ = ["Context", "Model", "SIGN", "SAT", "TANH", "EXPLICIT", "switch", "power",
           "integrate_error", "unwound", "kept", "ANTI_WINDUP", "model_torque", "mass_matrix",
           "lyapunov", "lyapunov_output", "sliding_output",
           "named_rows", "is_lanes_law", "nominal", "friction_flag"]

JIT = dict(error_model="numpy")

#: switching functions by name (``switch(SAT, s, phi, c.allow_tanh)``)
SIGN, SAT, TANH = 0, 1, 2
#: ``m.kind`` of the paper's explicit PUMA model (else the arm's DH convention, 0 or 1)
EXPLICIT = -1


class Context(NamedTuple):
    """What the law sees at one sample (arrays lane-major: ``[joint, lane]``)."""

    n: int                  # joints
    dt: float               # control period, s
    o: tuple                # the law's options, ints
    q: np.ndarray           # (n, lanes) measured position, rad
    qd: np.ndarray          # (n, lanes) measured speed, rad/s
    r: np.ndarray           # (n,) reference position, and its derivatives:
    rd: np.ndarray
    rdd: np.ndarray
    st: np.ndarray          # (n_state, lanes) the law's state (read)
    sn: np.ndarray          # (n_state, lanes) its new state (write every row)
    tau: np.ndarray         # (n, lanes) torque, N m (write)
    allow_tanh: bool        # whether tanh may be reached (see ``switch``)
    diagnose: bool = True   # whether this sample's diagnostics are read (see below)
    ta: np.ndarray = None   # (n, lanes) torque the drive applied over the previous
    #                         sample, N m (zeros at the first): what anti-windup and
    #                         time-delay estimation pair with the measured motion
    lim: np.ndarray = None  # (n, lanes) the drive's torque limit the law knows, N m
    #                         (inf: none), from [actuator] torque_limit
    sat: np.ndarray = None  # (n, lanes) +1 / -1 where the drive cut the previous command
    #                         from above / below (saturation, speed line, rate), else 0
    qdd: np.ndarray = None  # (n, lanes) measured acceleration, rad/s^2: the estimate of
    #                         [sensor] velocity = "levant", velocity_order = 2 (zeros from
    #                         every other sensor; Controller.check_sensor refuses them)


class Model(NamedTuple):
    """The controller's nominal model and its workspace; a law fills ``A`` (desired
    acceleration), ``RB`` (robust term) and ``S`` (sliding variable) per joint and calls
    :func:`sliding_output` or :func:`model_torque`."""

    kind: int               # DH convention of the arm (0, 1) or EXPLICIT
    n: int
    params: np.ndarray      # (n_params, lanes)
    W: np.ndarray           # (NW, n, lanes) work rows (link transforms, forces)
    A: np.ndarray           # (n, lanes)
    RB: np.ndarray          # (n, lanes)
    S: np.ndarray           # (n, lanes)
    T: np.ndarray           # (n, lanes) scratch
    M: np.ndarray           # (n, n, lanes) mass matrix (after mass_matrix)
    friction: float = 1.0   # 0.0: the model has no joint friction (left out, exactly)


@register_jitable(**JIT)
def _switch(code, s, phi, allow_tanh):
    """Switching function ``SIGN``: sign(s) (sign(0) = 0), ``SAT``: sat(s/phi), ``TANH``:
    tanh(s/phi).  ``allow_tanh`` False (the engine's choice when the options need no
    tanh, a libm call that keeps a lane loop scalar) makes the tanh branch dead code."""
    if code == 0:
        return np.sign(s)
    if code == 1 or not allow_tanh:
        return np.minimum(np.maximum(s / phi, -1.0), 1.0)
    return np.tanh(s / phi)


switch = _switch


def power(x, p):
    """``x ** p`` for ``x >= 0`` and a fractional ``p``, the same to the last bit in numpy
    and in the compiled engine: both are the C library's ``pow`` (numpy's own vectorised
    power differs from it by an ulp on some machines, which would part the two engines;
    :mod:`ltsmc.util.libm`)."""
    return libm.power(x, p)


@overload(power, jit_options=JIT)
def _power_compiled(x, p):
    return lambda x, p: x ** p


@register_jitable(**JIT)
def integrate_error(code, i_prev, e, dt):
    """Error integral updated with the current sample: ``I + e dt`` (0) or the sum (1)."""
    if code == 1:
        return i_prev + e
    return i_prev + e * dt


@register_jitable(**JIT)
def model_torque(m, c, accel_units, lanes):
    """``c.tau = M^ A + N^ + RB`` (torque units, 0) or ``M^ (A + RB) + N^`` (acceleration
    units, 1) in one inverse-dynamics call on ``lanes``, branch-free (multiplying by 0 or 1
    and adding 0 are exact); leaves the link transforms in ``m.W`` for
    :func:`mass_matrix`."""
    torque_of(m, c.q, c.qd, c.tau, accel_units, lanes)


def torque_of(m, q, qd, tau, accel_units, lanes):
    """:func:`model_torque` on explicit arrays ``q, qd, tau (n, lanes)``."""
    if m[0] == EXPLICIT:
        torque_explicit(m, q, qd, tau, accel_units, lanes)
    else:
        torque_rigid(m, q, qd, tau, accel_units, lanes)


@register_jitable(**JIT)
def _accel_of(m, accel_units, lanes):
    """``T = A + u RB`` (u = 1: acceleration units, 0: torque units)."""
    u = 1.0 * accel_units
    for i in range(m[1]):
        for l in lanes:
            m[7][i, l] = m[4][i, l] + u * m[5][i, l]


@register_jitable(**JIT)
def _add_robust(m, tau, accel_units, lanes):
    """``tau += (1 - u) RB`` (the robust term in torque units)."""
    v = 1.0 - 1.0 * accel_units
    for i in range(m[1]):
        for l in lanes:
            tau[i, l] = tau[i, l] + v * m[5][i, l]


@register_jitable(**JIT)
def torque_explicit(m, q, qd, tau, accel_units, lanes):
    """:func:`torque_of` of the explicit PUMA model (``m.kind == EXPLICIT``); it fills the
    mass matrix too."""
    ph, T, M = m[2], m[7], m[8]
    _accel_of(m, accel_units, lanes)
    for l in lanes:
        t = F.terms(ph, l, q[1, l], q[2, l])
        n0, n1, n2 = F.bias(t, qd[0, l], qd[1, l], qd[2, l])
        m0, m1, m2 = F.mass_times(t, T[0, l], T[1, l], T[2, l])
        tau[0, l] = m0 + n0
        tau[1, l] = m1 + n1
        tau[2, l] = m2 + n2
        # the mass matrix too, from the same terms (mass_matrix reads it: computing
        # the terms again there doubled the law's trigonometry)
        M[0, 0, l], M[0, 1, l], M[0, 2, l] = t[0], t[1], t[2]
        M[1, 0, l], M[1, 1, l], M[1, 2, l] = t[1], t[3], t[4]
        M[2, 0, l], M[2, 1, l], M[2, 2, l] = t[2], t[4], t[5]
    _add_robust(m, tau, accel_units, lanes)


@register_jitable(**JIT)
def torque_rigid(m, q, qd, tau, accel_units, lanes):
    """:func:`torque_of` of an arm's rigid-body model (RNEA)."""
    _accel_of(m, accel_units, lanes)
    R.rnea(m[2], m[0], m[1], q, qd, m[7], 1.0, m[9], tau, m[3], lanes)
    _add_robust(m, tau, accel_units, lanes)


def mass_matrix(m, lanes):
    """The nominal mass matrix into ``m.M[i, j, l]`` at the state of the last
    :func:`model_torque` (CRBA on an arm, from the link transforms it left; the explicit
    PUMA model's was filled by it)."""
    kind, n, ph, W, A, RB, S, T, M = m[:9]
    if kind != EXPLICIT:            # the explicit model's is filled by model_torque
        R.crba(ph, n, M, W, lanes)


@register_jitable(**JIT)
def lyapunov(m, out, lanes):
    """``out[0, l] = 1/2 S^T M^ S`` (needs :func:`mass_matrix` first)."""
    kind, n, ph, W, A, RB, S, T, M = m[:9]
    for l in lanes:                     # lanes innermost: the loops vectorise across runs
        out[0, l] = 0.0 * S[0, l]
    for i in range(n):
        for j in range(n):
            for l in lanes:
                out[0, l] = out[0, l] + S[i, l] * M[i, j, l] * S[j, l]
    for l in lanes:
        out[0, l] = 0.5 * out[0, l]


def lyapunov_output(m, c, V_out, lanes):
    """The diagnostic ``V_out[0, l] = 1/2 S^T M^ S`` (:func:`mass_matrix`, then
    :func:`lyapunov`) on the samples whose diagnostics are read (``c.diagnose``);
    elsewhere nothing is computed and ``V_out`` keeps its last values (in a split-engine
    law, one call of the ops unit)."""
    if c.diagnose:
        mass_matrix(m, lanes)
        lyapunov(m, V_out, lanes)


@register_jitable(**JIT)
def sliding_output(m, c, k, accel_units, S_out, V_out, eta_out, lanes):
    """The common tail of the sliding laws: the torque as :func:`model_torque`, and the
    diagnostics ``S``, ``V = 1/2 S^T M^ S`` and the reaching rate of the switching gains
    ``k (n, lanes)``: ``K_i / M^_ii`` (torque units) or ``K_i`` (acceleration units)."""
    sliding_tail(m, c.q, c.qd, c.tau, k, accel_units, S_out, V_out, eta_out, lanes,
                 c.diagnose)


def sliding_tail(m, q, qd, tau, k, accel_units, S_out, V_out, eta_out, lanes, diagnose):
    """:func:`sliding_output` on explicit arrays; ``diagnose`` False leaves ``V`` and
    ``eta`` as they were (``Context.diagnose``).  In a split-engine law (its model a
    :class:`~ltsmc.controllers.buffer.SplitModel`) it is one call of the ops unit."""
    kind, n, ph, W, A, RB, S, T, M = m[:9]
    torque_of(m, q, qd, tau, accel_units, lanes)
    for i in range(n):
        for l in lanes:
            S_out[i, l] = S[i, l]
    if not diagnose:            # V and eta read by nobody at this sample: no CRBA for them
        return
    mass_matrix(m, lanes)
    lyapunov(m, V_out, lanes)
    reaching_rates(m, k, accel_units, eta_out, lanes)


@register_jitable(**JIT)
def reaching_rates(m, k, accel_units, eta_out, lanes):
    """The reaching rates ``eta`` of the switching gains ``k``: ``K_i / M^_ii`` (torque
    units) or ``K_i`` (acceleration units), after :func:`mass_matrix`."""
    n, M = m[1], m[8]
    u = 1.0 * accel_units
    for i in range(n):
        for l in lanes:
            ki = k[i, l]
            eta_out[i, l] = u * ki + (1.0 - u) * (ki / M[i, i, l])


# ------------------------------------------------------------------ named rows
_row_makers: dict = {}


def named_rows(name: str, layout: tuple[tuple[str, int], ...]):
    """``(type, make)``: a NamedTuple type with one field per ``(name, width)`` of
    ``layout`` and a jitable ``make(a)`` that returns it with each field the rows
    ``a[off:off + width]`` of a flat lane-major array (a view: no copy)."""
    key = (name, tuple(layout))
    if key in _row_makers:
        return _row_makers[key]
    names = [f for f, _ in layout]
    bad = [f for f in names if not f.isidentifier() or f.startswith("_")]
    if bad:
        from ..util.validation import ParameterError
        raise ParameterError(name.lower(), "names must be Python identifiers not starting "
                             "with '_' (they are the law's field names)", bad)
    # the type and its maker are module attributes under a name made of the layout, so
    # that they pickle by reference: numba's disk cache keys a kernel by its closure's
    # pickle, which must be the same in every process for the cache to load
    ident = f"_{name}__" + "__".join(f"{f}_{int(w)}" for f, w in layout)
    cls = None
    if names:
        cls = namedtuple(name, names)
        cls.__module__ = __name__
        cls.__qualname__ = ident + "_T"
        globals()[ident + "_T"] = cls
    parts, off = [], 0
    for _, w in layout:
        parts.append(f"a[{off}:{off + int(w)}]")
        off += int(w)
    src = f"def make(a):\n    return T({', '.join(parts)})\n" if names else \
        "def make(a):\n    return ()\n"
    env: dict = {"T": cls}
    exec(src, env)                                   # noqa: S102 - fields are identifiers
    fn = env["make"]
    fn.__module__ = __name__
    fn.__qualname__ = fn.__name__ = ident + "_make"
    make = register_jitable(**JIT)(fn)
    globals()[ident + "_make"] = make
    _row_makers[key] = (cls, make)
    return cls, make


def is_lanes_law(fn) -> bool:
    """Whether ``fn`` is a law in this interface's form ``(c, g, m, d, lanes)`` (else the
    older per-lane form of 15 positional arguments, still run)."""
    import inspect
    f = getattr(fn, "py_func", fn)
    try:
        return len(inspect.signature(f).parameters) == 5
    except (TypeError, ValueError):
        return False


def law_layouts(controller) -> tuple[tuple, tuple]:
    """``(gains, diagnostics)`` layouts of a controller, ``((name, width), ...)`` each."""
    gains = tuple((k, int(w)) for k, (_, w) in controller.gains_layout().items())
    return gains, tuple(controller.diagnostic_layout())


def positional(law, layouts: tuple[tuple, tuple]):
    """A law of this interface as a function of the older positional form ``(o, g, nm, dt,
    q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh)``, for the numpy loops (``l`` is
    ``slice(None)``, or the lanes in turn: ``engine.numpy_loop.numpy_lanes``), and four
    optional last arguments ``ta, lim, sat, qdd`` (the previous
    applied torque, the drive's limit and its cut, the measured acceleration,
    :class:`Context`; zeros, inf, zeros and zeros when left out); a law already in the
    older form is called without them."""
    def lanes_of(l):            # a lane (slice(None): every run), or the lanes in turn
        return l if isinstance(l, (range, tuple)) else (l,)

    if not is_lanes_law(law):
        def older(*args, ta=None, lim=None, sat=None, qdd=None):
            for lane in lanes_of(args[13]):     # the older form takes none of the four
                law(*args[:13], lane, args[14])
        return older
    make_g = named_rows("Gains", layouts[0])[1]
    make_d = named_rows("Diagnostics", layouts[1])[1]
    fn = getattr(law, "py_func", law)

    def run(o, g, nm, dt, q, qd, r, rd, rdd, st, sn, tau, dg, l, allow_tanh, ta=None,
            lim=None, sat=None, qdd=None):
        ta = np.zeros_like(q) if ta is None else ta
        lim = np.full_like(q, np.inf) if lim is None else lim
        sat = np.zeros_like(q) if sat is None else sat
        qdd = np.zeros_like(q) if qdd is None else qdd
        c = Context(int(nm[1]), dt, tuple(o), q, qd, r, rd, rdd, st, sn, tau, allow_tanh,
                    True, ta, lim, sat, qdd)
        fn(c, make_g(g), Model(*nm), make_d(dg), lanes_of(l))

    run.__name__ = getattr(fn, "__name__", "law")
    run.__qualname__ = getattr(fn, "__qualname__", run.__name__)
    return run


def friction_flag(mdh: int, params: np.ndarray, n: int, fr: np.ndarray | None = None
                  ) -> float:
    """1.0 when a model's joint friction must be evaluated, 0.0 when it has none (left
    out, exactly): an arm's is in its parameters; the explicit PUMA plant's is ``fr``
    (``ltsmc.plant.friction``, on when ``fr[0]`` is set; the controller's explicit model has
    none)."""
    if mdh == EXPLICIT:
        return 1.0 if fr is not None and fr[0] != 0.0 else 0.0
    return 1.0 if R.has_friction(params, n) else 0.0


def nominal(mdh: int, n: int, ph: np.ndarray, lanes: int) -> Model:
    """The nominal-model workspace the n-joint laws receive (``interface.Model``)."""
    return Model(mdh, n, np.ascontiguousarray(np.broadcast_to(ph[:, None],
                                                                 (ph.size, lanes))),
                    np.zeros((R.NW, n, lanes)), np.zeros((n, lanes)), np.zeros((n, lanes)),
                    np.zeros((n, lanes)), np.zeros((n, lanes)), np.zeros((n, n, lanes)),
                    friction_flag(mdh, ph, n))
