"""``ltsmc tune``: CMA-ES (the ``cmaes`` package, ask/tell) over each law's gains, one
generation of candidates x tuning seeds simulated as one batch, every evaluation stored.

Why ``cmaes``: a small, maintained CMA-ES that is driven ask/tell (so a whole generation
is asked first and evaluated as one engine batch) and is deterministic under its seed, which
makes resuming exact: on ``--resume`` the stored generations are replayed through a new
optimiser with the same seed (asking the same candidates, telling the stored values), then
the search continues; the result equals an uninterrupted run's.

Scoring: the objective is ``sum_m w_m sum_joints metric`` averaged over the tuning seeds.
A candidate breaking a constraint (mean over seeds of its worst joint above the maximum)
is infeasible, and a candidate with a diverged run is infeasible too; infeasible candidates
are told ``PENALTY + violation`` and never chosen.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..util.codeversion import code_version, refuse_other_code
from ..util.validation import ParameterError
from ..records.metrics import StepMetrics
from . import scoring as S
from .scoring import PENALTY, convergence
from .spec import Tuning, load_tuning

__all__ = ["run_tuning", "PENALTY"]


class _Store:
    """The tuning's SQLite store; shared by the laws' threads (one lock around it)."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.lock = threading.Lock()
        self.conn = sqlite3.connect(path, check_same_thread=False)
        self.conn.execute("PRAGMA journal_mode=WAL")
        with self.conn:
            self.conn.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.conn.execute("CREATE TABLE IF NOT EXISTS evals (law TEXT, restart INTEGER, "
                              "gen INTEGER, idx INTEGER, x TEXT, changes TEXT, "
                              "objective REAL, feasible INTEGER, told REAL, metrics TEXT, "
                              "PRIMARY KEY (law, restart, gen, idx))")

    def bind(self, digest: str, resume: bool) -> None:
        code = code_version()
        meta = dict(self.conn.execute("SELECT key, value FROM meta"))
        n = self.conn.execute("SELECT COUNT(*) FROM evals").fetchone()[0]
        if not meta:
            with self.conn:
                self.conn.executemany("INSERT INTO meta VALUES (?, ?)",
                                      [("digest", digest), ("code", code)])
            return
        if meta.get("digest") != digest:
            raise ParameterError("tune", "the output folder holds another tuning definition; "
                                 "use another --out", show_value=False)
        if n:
            refuse_other_code("tune", "the output folder holds evaluations", meta.get("code"),
                              code)
        if n and not resume:
            raise ParameterError("tune", f"the output folder already holds {n} evaluations; "
                                 "pass --resume to continue (or use another --out)",
                                 show_value=False)

    def generation(self, law: str, restart: int, gen: int) -> list[tuple]:
        with self.lock:
            return list(self.conn.execute("SELECT idx, x, told FROM evals WHERE law=? AND "
                                          "restart=? AND gen=? ORDER BY idx",
                                          (law, restart, gen)))

    def write(self, rows: list[tuple]) -> None:
        with self.lock, self.conn:       # one generation, one transaction
            self.conn.executemany("INSERT OR REPLACE INTO evals VALUES "
                                  "(?,?,?,?,?,?,?,?,?,?)", rows)

    def all(self) -> list[dict]:
        cur = self.conn.execute("SELECT law, restart, gen, idx, changes, objective, "
                                "feasible, told, metrics FROM evals "
                                "ORDER BY law, restart, gen, idx")
        return [dict(zip(("law", "restart", "gen", "idx", "changes", "objective",
                          "feasible", "told", "metrics"), r)) for r in cur]


def _remote_evaluate(table: dict, base_dir: str | None, law: str, xs: list, runs: list
                     ) -> StepMetrics:
    """A Dask task: rebuild the tuning from its table and evaluate a chunk of candidates."""
    from .spec import parse_tuning
    tu = parse_tuning(table, None if base_dir is None else Path(base_dir))
    return S._evaluate(tu, law, [np.asarray(x) for x in xs], runs)


def _evaluate_spread(tu: Tuning, law: str, xs: list, runs: list[int], client) -> StepMetrics:
    """:func:`_evaluate` locally, or split by candidate over a Dask cluster's workers and
    put back in order (runs are independent, so the result is the same)."""
    if client is None:
        return S._evaluate(tu, law, xs, runs)
    n = max(1, len(client.scheduler_info().get("workers", {})))
    chunks = [c for c in np.array_split(np.arange(len(xs)), n) if c.size]
    futures = [client.submit(_remote_evaluate, tu.table, tu.base_dir, law,
                             [xs[i].tolist() for i in c], runs, pure=False) for c in chunks]
    return StepMetrics.concatenate(client.gather(futures))


def run_tuning(arg: str, out: str | Path | None = None, resume: bool = False,
               quiet: bool = False, scheduler: str | None = None) -> dict[str, Any]:
    """Tune every law of the tuning file ``arg`` (generations spread over the Dask cluster
    at ``scheduler`` when given); write DIR/tuning.sqlite, history.csv,
    tuned/<law>.toml, convergence.png, pareto.png and summary.md / summary.html (a progress
    bar per law shows evaluations and the best value so far).  Returns a summary dict.

    With ``[tune] sweep``, the whole tuning is run once per weight of the swept metric,
    each in its folder ``DIR/<metric>-<weight>/`` (its own store: each resumes on its
    own), and DIR/summary.md / .html and sweep.png compare the laws across the weights
    (:mod:`ltsmc.tuning.sweep`)."""
    tu = load_tuning(arg)
    out = Path(out) if out else Path("results") / "tuning" / tu.name
    client = None
    if scheduler:
        try:
            from dask.distributed import Client
        except ImportError:
            raise ParameterError("scheduler", "needs dask.distributed: pip install "
                                 "'ltsmc[dask]'", scheduler) from None
        client = Client(scheduler)
    try:
        if tu.sweep is None:
            return _tune_in(tu, out, resume, quiet, client)
        from .sweep import sweep_folder, write_sweep
        t0 = time.perf_counter()
        reps = {w: _tune_in(tu.at_weight(w), sweep_folder(out, tu.sweep[0], w), resume,
                            quiet, client) for w in tu.sweep[1]}
        write_sweep(tu, reps, out)
        return {"out": str(out), "wall_s": time.perf_counter() - t0, "sweep": reps}
    finally:
        if client is not None:
            client.close()


def _tune_in(tu: Tuning, out: Path, resume: bool, quiet: bool, client) -> dict[str, Any]:
    store = _Store(out / "tuning.sqlite")
    store.bind(tu.digest(), resume)
    return _tune(tu, store, out, quiet, client)


def _tune(tu: Tuning, store: "_Store", out: Path, quiet: bool, client) -> dict[str, Any]:
    """Every law of ``tu``; the laws are independent (each its own CMA-ES seed and
    kernel), so locally they are tuned side by side, one thread per core (the kernels
    release the GIL: a generation of 16 candidates x 4 runs is one block of lanes, one
    thread's work), with the same results as one after the other."""
    from concurrent.futures import ThreadPoolExecutor
    t0 = time.perf_counter()
    jobs = [(li, law, r) for li, law in enumerate(tu.laws) for r in range(tu.restarts)]
    workers = 1 if client is not None else max(1, min(len(jobs), os.cpu_count() or 1))
    stop = threading.Event()          # Ctrl-C or an error: the other laws stop too
    pool = ThreadPoolExecutor(workers)
    try:
        futures = [pool.submit(_tune_law, tu, store, li, law, quiet, client, stop, r, j)
                   for j, (li, law, r) in enumerate(jobs)]
        runs: dict[str, list[dict]] = {law: [] for law in tu.laws}
        for (_, law, _), f in zip(jobs, futures):
            runs[law].append(f.result())
    except BaseException:
        stop.set()                    # each law ends after its current generation (stored)
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown()
    # the best restart of each law (the first of equals)
    best = {law: min(rs, key=lambda b: b["told"]) for law, rs in runs.items()}
    from .summary import write_outputs
    disguised, evals = write_outputs(tu, store.all(), best, out, runs)
    return {"out": str(out), "wall_s": time.perf_counter() - t0, "evaluation": evals,
            "disguised": {law: {k: d[k] for k in ("changes", "evidence", "share", "paired")}
                          for law, d in disguised.items()},
            "best": {law: {"objective": b["told"], "feasible": b["told"] < PENALTY,
                           "changes": tu.decode(law, b["x"]), "restart": b["restart"]}
                     for law, b in best.items()},
            "restarts": {law: [{"objective": b["told"], "verdict": b["verdict"]}
                               for b in rs] for law, rs in runs.items()}}


def _tune_law(tu: Tuning, store: "_Store", li: int, law: str, quiet: bool, client,
              stop: threading.Event, restart: int = 0, position: int = 0) -> dict:
    """CMA-ES on one law (restart ``restart``, its own seed): its generations, stored (or
    replayed on resume); the best, with the best-so-far after each generation and the
    convergence verdict (:func:`convergence`).  Ends after a stored generation once
    ``stop`` is set."""
    import cmaes
    tuning_runs = list(range(tu.seeds))
    dim = tu.dim(law)
    opt = cmaes.CMA(mean=np.full(dim, 0.5), sigma=0.3, bounds=np.tile([0.0, 1.0], (dim, 1)),
                    seed=tu.restart_seed(li, restart), population_size=tu.population)
    best_law = {"told": math.inf, "restart": restart}
    trace: list[float] = []
    bar = None
    if not quiet:
        from tqdm import tqdm
        bar = tqdm(total=tu.generations * tu.population,
                   desc=law if tu.restarts == 1 else f"{law} #{restart + 1}", unit="eval",
                   file=sys.stderr, leave=True, position=position)
    for gen in range(tu.generations):
        if stop.is_set():
            raise KeyboardInterrupt
        xs = [opt.ask() for _ in range(tu.population)]
        stored = store.generation(law, restart, gen)
        if len(stored) == tu.population:          # resumed: replay, do not recompute
            for (_, xj, _), x in zip(stored, xs):
                if not np.allclose(json.loads(xj), x, rtol=0, atol=1e-12):
                    raise ParameterError("tune", "the stored candidates do not replay "
                                         "(another optimiser version?); use another "
                                         "--out", show_value=False)
            told = [r[2] for r in stored]
        else:
            m = _evaluate_spread(tu, law, xs, tuning_runs, client)
            obj, feas, told_a, summ = S._score(tu, m, tu.population)
            told = told_a.tolist()
            store.write([(law, restart, gen, i, json.dumps(x.tolist()),
                          json.dumps(tu.decode(law, x)), float(obj[i]), int(feas[i]),
                          float(told[i]), json.dumps(summ[i]))
                         for i, x in enumerate(xs)])
        opt.tell(list(zip(xs, told)))
        i_best = int(np.argmin(told))
        if told[i_best] < best_law["told"]:
            best_law = {"told": told[i_best], "x": xs[i_best], "gen": gen,
                        "restart": restart}
        trace.append(best_law["told"])
        if bar is not None:
            bar.update(tu.population)
            bar.set_postfix(best=f"{best_law['told']:.4g}")
    if bar is not None:
        bar.close()
    best_law["trace"] = trace
    best_law["verdict"] = convergence(trace)
    return best_law
