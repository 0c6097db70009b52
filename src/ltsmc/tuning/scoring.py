"""How tuning candidates are simulated and scored, and how an optimiser run is judged
converged: one generation of candidates x tuning seeds is one engine batch
(:func:`_evaluate`); its objective, feasibility and the value told to CMA-ES
(:func:`_score`); the verdict on a run's best-so-far (:func:`convergence`)."""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..engine.blocks import LANES, fixed_width
from ..records.metrics import METRIC_FIELDS, StepMetrics
from ..engine.run import simulate_metrics
from .spec import Tuning

__all__ = ["PENALTY", "convergence", "CONVERGED_WINDOW", "CONVERGED_REL"]



PENALTY = 1e9


def _score(tu: Tuning, m: StepMetrics, pop: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                           list[dict]]:
    """Objective, feasibility and the value told to CMA-ES per candidate (runs are
    candidate-major: ``pop`` blocks of ``seeds`` runs)."""
    s = tu.seeds
    obj = np.zeros(pop)
    feas = np.ones(pop, dtype=bool)
    told = np.zeros(pop)
    means = {}                               # per candidate, over its seeds
    with warnings.catch_warnings():          # a diverged candidate's metrics are NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        for name in METRIC_FIELDS:
            a = np.asarray(getattr(m, name))
            means[name] = np.nanmean(a.reshape((pop, s) + a.shape[1:]), axis=1)
    summaries = [{name: means[name][c].tolist() for name in METRIC_FIELDS}
                 for c in range(pop)]
    for c in range(pop):
        rows = slice(c * s, (c + 1) * s)
        total = np.zeros(s)
        for name, w in tu.objective.items():
            total = total + w * getattr(m, name)[rows].sum(axis=1)
        value = float(np.mean(total))
        violation = 0.0
        for name, lim in tu.constraints.items():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                worst = float(np.mean(np.nanmax(getattr(m, name)[rows], axis=1)))
            violation += max(0.0, worst - lim) if math.isfinite(worst) else 1e3
        diverged = not math.isfinite(value)
        obj[c] = value
        feas[c] = (violation == 0.0) and not diverged
        told[c] = value if feas[c] else PENALTY + (1e3 if diverged else violation)
    return obj, feas, told, summaries


def tuning_lanes() -> int:
    """The block width of every batch a tuning runs (see :func:`_evaluate`): the engine's
    wide block (``LANES``), or the width ``$LTSMC_LANES`` fixes for every batch
    (``engine.blocks.fixed_width``; the test suite's 16, so that its tunings and its
    other runs share one set of compiled units).  Results do not depend on it."""
    fixed = fixed_width()
    return LANES if fixed is None else fixed


def _evaluate(tu: Tuning, law: str, candidates: list[np.ndarray], runs: list[int]
              ) -> StepMetrics:
    """One batch: every candidate on every run in ``runs`` (candidate-major), in blocks
    of :func:`tuning_lanes` whatever its size: a generation (16 candidates x 4 runs) and
    an evaluation (one candidate x 20-32 runs) then run on one set of compiled units (a
    narrow block for the small batch had compiled every unit a second time: a cold
    tuning of two laws compiled 26 s instead of 13 s)."""
    changes = [tu.decode(law, u) for u in candidates]
    first = tu.base.replace(changes[0])     # the whole scenario, validated once
    ctrls = [first.controller] + [first.controller_with(ch) for ch in changes[1:]]
    G = np.concatenate([np.repeat(c.gains_vector()[None, :], len(runs), axis=0)
                        for c in ctrls])
    return simulate_metrics(**first.setup(), runs=runs * len(candidates),
                            raise_on_failure=False, gains=G, lanes=tuning_lanes())


def convergence(trace: list[float]) -> dict:
    """The verdict on one optimiser run from its best-so-far after each generation: the
    relative improvement of the best over the last quarter of the generations (at least
    one); ``converged`` when it is under 1 % and the best is feasible."""
    g = len(trace)
    q = max(1, int(round(CONVERGED_WINDOW * g)))
    final = trace[-1] if trace else math.inf
    if not trace or final >= PENALTY or q >= g:
        return {"converged": False, "improvement": math.nan, "window": q,
                "feasible": bool(trace) and final < PENALTY}
    before = trace[g - 1 - q]
    if before >= PENALTY:                       # first feasible inside the window
        return {"converged": False, "improvement": math.inf, "window": q, "feasible": True}
    rel = (before - final) / abs(final) if final != 0 else (0.0 if before == final
                                                             else math.inf)
    return {"converged": rel < CONVERGED_REL, "improvement": rel, "window": q,
            "feasible": True}


#: the share of the generations whose improvement decides the verdict, and the relative
#: improvement of the best objective over them below which a run counts as converged
CONVERGED_WINDOW, CONVERGED_REL = 0.25, 0.01


