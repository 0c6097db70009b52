"""The metrics accumulated inside the compiled loop, for every arm.

The arm kernel (:mod:`ltsmc.engine.compiled`) updates, at every sample of every run and joint,
each metric's own accumulators (:func:`accumulate`, generated from the ``update`` of every
metric of :data:`ltsmc.records.metric_registry.METRICS`) instead of recording the full-rate
trajectory: sums, maxima, the indices and values around the step's crossings.
:func:`metrics_from_accumulators` turns them into :class:`ltsmc.records.metrics.StepMetrics` with
each metric's ``finish``: the same definitions and floating-point formulas as its
``samples`` (:func:`ltsmc.records.metrics.metrics_from_samples`, the oracle; they differ only in
summation order, tested to 1e-9 relative on every law and every shipped arm).  Only the
spectral ``hf_power`` needs the torque history, which the kernel keeps per chunk of runs
(:func:`ltsmc.records.metrics.hf_power_rows`).
"""

from __future__ import annotations

import ast
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

from ..records.metric_registry import METRICS, Span
from ..records.metrics import (LAST_WINDOW_S, METRIC_FIELDS, StepMetrics, boundary_layer_rows,
                      step_levels, with_failures)

__all__ = ["MetricArgs", "metric_args", "accumulate", "reset_lanes", "store_lanes",
           "metrics_from_accumulators", "N_FACC", "N_IACC"]

Array = NDArray[np.float64]

def _layout() -> tuple[dict[str, tuple[int, int]], tuple[float, ...], tuple[int, ...]]:
    """Each accumulating metric's first float and int slot, and every slot's start value."""
    offsets, fl, il = {}, [], []
    for m in METRICS:
        if m.update is not None:
            offsets[m.name] = (len(fl), len(il))
            fl.extend(m.floats)
            il.extend(m.ints)
    return offsets, tuple(fl), tuple(il)


#: ``name -> (first float slot, first int slot)`` of every metric with an accumulator
SLOTS, F_START, I_START = _layout()
N_FACC = max(1, len(F_START))     # float accumulators per run and joint
N_IACC = max(1, len(I_START))     # int accumulators


class MetricArgs(NamedTuple):
    """What the in-loop metrics need (step indices, levels, windows) and where they go."""

    mk: np.ndarray         # (n,) int: first sample of each joint's post-step window
    my0: np.ndarray        # (n,) initial reference value
    mdy: np.ndarray        # (n,) step size (0: no step)
    k_last: int            # first sample of the last-second window
    s_off: int             # offset of S in the diagnostics (-1: none)
    eta_off: int           # offset of eta (-1: none)
    phi: np.ndarray        # (1 or B, n) boundary layer for the reaching time, per run
    use_phi: bool
    FACC: np.ndarray       # (B, N_FACC, n) float accumulators (output)
    IACC: np.ndarray       # (B, N_IACC, n) int accumulators (output)


def _generate(name: str, source: str, env: dict):
    code = compile(source, f"<ltsmc.engine.metrics_loop.{name}: generated from the metric registry>",
                   "exec")
    exec(code, env)
    fn = env[name]
    fn.__ltsmc_source__ = source            # the text behind it, for readers and errors
    return register_jitable(error_model="numpy")(fn)


def _literal(v: float) -> str:
    return repr(float(v)) if np.isfinite(v) else ("np.inf" if v > 0 else "-np.inf")


def _reset_source() -> str:
    lines = ["def reset_lanes(FA, IA, nj, nl):",
             "    for j in range(nj):",
             "        for l in range(nl):"]
    lines += [f"            FA[{r}, j, l] = {_literal(v)}" for r, v in enumerate(F_START)]
    lines += [f"            IA[{r}, j, l] = {int(v)}" for r, v in enumerate(I_START)]
    return "\n".join(lines + ["            pass"]) + "\n"


#: the names each group's ``update`` receives its sample under, in the generated loop
_PARAMS = {"last": ("e",), "step": ("m", "z", "yy", "dy", "sgn"),
           "post": ("k", "m", "n", "e", "u", "c", "lim", "sat_on", "v"),
           "sliding": ("m", "s", "sg", "eta", "phi", "use_phi")}


class _Offsets(ast.NodeTransformer):
    """An update's body with its slot bases ``f``, ``i`` as the metric's numbers."""

    def __init__(self, f: int, i: int) -> None:
        self.values = {"f": f, "i": i}

    def visit_Name(self, node: ast.Name) -> ast.AST:
        if node.id in self.values and isinstance(node.ctx, ast.Load):
            return ast.copy_location(ast.Constant(self.values[node.id]), node)
        return node


def _body(m, indent: str) -> list[str]:
    """The text of metric ``m``'s ``update`` body, inlined: its parameters are the loop's
    names (checked), its slot bases its own numbers.  (Calling each update as a function
    cost 11 % of the paper kernel's time, measured; the text is the same arithmetic.)"""
    import inspect
    import textwrap
    fn = ast.parse(textwrap.dedent(inspect.getsource(m.update))).body[0]
    names = tuple(a.arg for a in fn.args.args)
    want = ("FA", "IA", "f", "i", "j", "l", *_PARAMS[m.group])
    if names != want:
        raise TypeError(f"metric {m.name!r}: update must take {', '.join(want)}; it takes "
                        f"{', '.join(names)}")
    f, i = SLOTS[m.name]
    body = [_Offsets(f, i).visit(stmt) for stmt in fn.body
            if not (isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant))]
    text = "\n".join(ast.unparse(ast.fix_missing_locations(stmt)) for stmt in body)
    return [f"{indent}# {m.name}"] + [indent + ln for ln in text.splitlines()]


def _calls(group: str, indent: str) -> list[str]:
    out = []
    for m in METRICS:
        if m.group == group:
            out += _body(m, indent)
    return out or [f"{indent}pass"]


def _accumulate_source() -> str:
    """One pass over the joints: the last second, the step, every post-step sample and S,
    each a lane loop calling the ``update`` of every metric of that group in registry
    order."""
    lines = [
        "def accumulate(k, X, V, R, TAU, DG, FA, IA, mk, my0, mdy, k_last, n, s_off, eta_off,",
        "               PHI, use_phi, C, LIM, sat_on, nj, nl):",
        "    for j in range(nj):",
        "        k0 = mk[j]",
        "        rj = R[k, j]",
        "        if k >= k_last:",
        "            for l in range(nl):",
        "                e = rj - X[j, l]",
        *_calls("last", "                "),
        "        if k < k0:",
        "            continue",
        "        m = k - k0",
        "        y0 = my0[j]",
        "        dy = mdy[j]",
        "        if dy != 0.0:",
        "            sgn = np.sign(dy)",
        "            for l in range(nl):",
        "                yy = X[j, l] - y0",
        "                z = yy / dy",
        *_calls("step", "                "),
        "        lim = LIM[j]",
        "        for l in range(nl):",
        "            e = rj - X[j, l]",
        "            u = TAU[j, l]",
        "            c = C[j, l]",
        "            v = V[j, l]",
        *_calls("post", "            "),
        "        if s_off >= 0:",
        "            for l in range(nl):",
        "                s = DG[s_off + j, l]",
        "                sg = np.sign(s)",
        "                eta = DG[eta_off + j, l] if eta_off >= 0 else 0.0",
        "                phi = PHI[j, l]",
        *_calls("sliding", "                "),
    ]
    return "\n".join(lines) + "\n"


_ENV = {"np": np}
#: accumulators of lanes 0..nl-1 to their start values: ``reset_lanes(FA, IA, nj, nl)``
reset_lanes = _generate("reset_lanes", _reset_source(), dict(_ENV))
#: update the accumulators ``FA (N_FACC, nj, lanes)``, ``IA (N_IACC, nj, lanes)`` of lanes
#: 0..nl-1 with sample ``k`` of ``n``: positions ``X[j]``, speeds ``V[j]``, the reference ``R (n, nj)``, the
#: applied torque ``TAU`` and the command ``C (nj, lanes)``, the diagnostics ``DG`` (S at
#: row ``s_off + j``, eta at ``eta_off + j``; -1: none), ``phi (nj, lanes)`` each lane's
#: boundary layer, ``lim (nj,)`` the torque limit (counted when ``sat_on``)
accumulate = _generate("accumulate", _accumulate_source(), dict(_ENV))


@register_jitable(error_model="numpy")
def store_lanes(FACC, IACC, FA, IA, b0, nj, nl):
    """Copy lanes 0..nl-1 to runs ``b0..b0+nl-1`` of the outputs."""
    for l in range(nl):
        for j in range(nj):
            for a in range(N_FACC):
                FACC[b0 + l, a, j] = FA[a, j, l]
            for a in range(N_IACC):
                IACC[b0 + l, a, j] = IA[a, j, l]


def metric_args(controller, t_all: Array, R: Array, n_runs: int, G: Array | None = None):
    """Step indices, levels and windows the compiled loop needs, and its output buffers
    (``G``: each run's gains, for each run's own boundary layer)."""
    nj = R.shape[1]
    mk = np.zeros(nj, dtype=np.int64)
    my0 = np.zeros(nj)
    mdy = np.zeros(nj)
    last = np.flatnonzero(t_all >= t_all[-1] - LAST_WINDOW_S - 1e-9 * (t_all[1] - t_all[0])
                          if t_all.size > 1 else np.ones(1, bool))
    for j in range(nj):
        mk[j], my0[j], mdy[j] = step_levels(R[:, j], last)
    layout = controller.diagnostic_layout()
    names = [n for n, _ in layout]
    offsets, k = {}, 0
    for name, width in layout:
        offsets[name] = k
        k += width
    phi = boundary_layer_rows(controller, G)
    return MetricArgs(mk, my0, mdy, int(last[0]), offsets.get("S", -1) if "S" in names else -1,
                      offsets.get("eta", -1) if "eta" in names else -1,
                      phi if phi is not None else np.zeros((1, nj)),
                      phi is not None, np.zeros((n_runs, N_FACC, nj)),
                      np.zeros((n_runs, N_IACC, nj), dtype=np.int64))


def metrics_from_accumulators(margs, hf: Array, t_all: Array,
                              fail: NDArray[np.int64]) -> StepMetrics:
    """StepMetrics from the compiled loop's accumulators: each metric's ``finish`` (the
    same definitions and floating-point formulas as its ``samples``, up to summation
    order) on its own slots; ``hf`` the spectral ``hf_power`` of every run."""
    FA, IA = margs.FACC, margs.IACC
    n_runs = FA.shape[0]
    n = t_all.size
    nj = FA.shape[2]
    out = {name: np.full((n_runs, nj), np.nan) for name in METRIC_FIELDS}
    dt = t_all[1] - t_all[0] if n > 1 else 0.0
    for j in range(nj):
        k0 = int(margs.mk[j])
        tw = t_all[k0:] - t_all[k0]
        dy = float(margs.mdy[j])
        span = Span(tw, n - k0, n - margs.k_last, tw[-1] - tw[0], dt, dy)
        for m in METRICS:
            if m.group == "spectral":
                out[m.name][:, j] = hf[:, j]
                continue
            if (m.group == "step" and dy == 0.0) or (m.group == "sliding" and margs.s_off < 0) \
                    or (m.needs_eta and margs.eta_off < 0):
                continue
            f, i = SLOTS[m.name]
            out[m.name][:, j] = m.finish(FA[:, f:f + len(m.floats), j],
                                         IA[:, i:i + len(m.ints), j], span)
    return with_failures(StepMetrics(**out), fail, dt)
