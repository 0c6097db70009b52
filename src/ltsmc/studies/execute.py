"""Running a study: one task function, three ways to execute it.

A task simulates a chunk of runs of one cell and returns their rows; it depends only on
(study definition, cell, run indices), so any executor (in process, local processes, a
Dask cluster) gives the same rows.  Rows are written by the coordinating process only, one
transaction per task.  A task that fails is retried; if it keeps failing its runs are
stored with status "failed" and the error, and the study reports it.
"""

from __future__ import annotations

import json
import multiprocessing
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..records.metrics import METRIC_FIELDS
from ..engine.inputs import failure_message
from .spec import Study, parse_study
from .store import Store

__all__ = ["run_task", "pool_task", "execute", "StudyReport"]

RETRIES = 2
_CACHE: dict[str, Study] = {}


def _study(table: dict) -> Study:
    key = json.dumps(table, sort_keys=True)
    if key not in _CACHE:
        _CACHE.clear()
        _CACHE[key] = parse_study(table)
    return _CACHE[key]


def _rows(study: Study, cell: int, runs: list[int], metrics, status: list[str],
          errors: list[str | None], wall: float) -> list[dict[str, Any]]:
    c = study.cells[cell]
    params = json.dumps(c.params, sort_keys=True)
    out = []
    for b, run in enumerate(runs):
        row = {"study": study.name, "cell": cell, "params": params, "run": run,
               "seed": study.seed, "status": status[b], "error": errors[b],
               "wall_s": wall / len(runs)}
        nj = study.n_joints
        for m in METRIC_FIELDS:
            vals = getattr(metrics, m)[b] if metrics is not None else [np.nan] * nj
            for j in range(nj):
                row[f"{m}_j{j + 1}"] = float(vals[j])
        out.append(row)
    return out


def run_task(table: dict, cell: int, runs: list[int], threads: int | None = 1
             ) -> list[dict[str, Any]]:
    """Simulate runs ``runs`` of cell ``cell`` and return one row per run.

    A run that diverges is stored with status "diverged" (its metrics NaN); the other runs
    of the chunk are unaffected.
    """
    study = _study(table)
    sc = study.cells[cell].scenario
    t0 = time.perf_counter()
    m = sc.run_metrics(runs=runs, threads=threads, raise_on_failure=False)
    dt = sc.simulation.control_dt
    status, errors = [], []
    for b, run in enumerate(runs):
        k, j = (int(x) for x in m.failed[b])
        if k < 0:
            status.append("ok")
            errors.append(None)
        else:
            status.append("diverged")
            errors.append(failure_message(run, k, j, dt))
    return _rows(study, cell, runs, m, status, errors, time.perf_counter() - t0)


def _portable(err: BaseException) -> BaseException:
    """``err`` if it survives pickling (it crosses back from a worker process as itself),
    else a RuntimeError carrying its type and message: an exception the parent cannot
    rebuild (an ``__init__`` taking other arguments than its message) breaks the whole
    pool, and the user then sees only ``BrokenProcessPool``."""
    import io
    import pickle
    try:
        # the classes' own reductions only: a process where dask installed tblib's
        # reducers for every exception type would round-trip what a worker cannot send
        buf = io.BytesIO()
        pickler = pickle.Pickler(buf)
        pickler.dispatch_table = {}
        pickler.dump(err)
        pickle.loads(buf.getvalue())
        return err
    except Exception:  # noqa: BLE001 - any failure to round-trip
        return RuntimeError(f"{type(err).__name__}: {err}")


def pool_task(table: dict, cell: int, runs: list[int], threads: int | None = 1
              ) -> list[dict[str, Any]]:
    """:func:`run_task` in a worker process: an exception reaches the parent as itself
    (:func:`_portable`)."""
    try:
        return run_task(table, cell, runs, threads)
    except Exception as err:  # noqa: BLE001 - re-raised, portable
        raise _portable(err) from None


def _retry(err: BaseException) -> bool:
    """Whether a failed task is worth another attempt: not when the study's own input is
    wrong (a ParameterError is raised again on every attempt)."""
    from ..util.validation import ParameterError
    return not isinstance(err, ParameterError)


class StudyReport(dict):
    """Counts of what an execution did: tasks run, skipped, retried, failed."""


def _progress(total: int, quiet: bool):
    from tqdm import tqdm
    return tqdm(total=total, unit="run", disable=quiet or not sys.stderr.isatty(),
                dynamic_ncols=True, smoothing=0.1)


def execute(study: Study, store: Store, workers: int = 1, scheduler: str | None = None,
            quiet: bool = False, log: Callable[[str], None] | None = None) -> StudyReport:
    """Run every task not yet in ``store``; write each finished task in one transaction."""
    log = log or (lambda msg: None if quiet else print(msg, file=sys.stderr, flush=True))
    done = store.done()
    pending = [(c, [r for r in runs if (c, r) not in done]) for c, runs in study.tasks()]
    pending = [(c, runs) for c, runs in pending if runs]
    skipped = study.n_runs - sum(len(r) for _, r in pending)
    report = StudyReport(tasks=len(pending), skipped_runs=skipped, retried=0, failed_runs=0)
    if skipped:
        log(f"resuming: {skipped} of {study.n_runs} runs already stored")
    if not pending:
        return report
    bar = _progress(sum(len(r) for _, r in pending), quiet)
    t_start = time.time()

    def finish(rows: list[dict]) -> None:
        store.write(rows)
        bar.update(len(rows))

    def give_up(cell: int, runs: list[int], err: BaseException) -> None:
        msg = f"{type(err).__name__}: {err}"
        why = (f"after {RETRIES} retries" if _retry(err) else
               "(not retried: the same input fails again)")
        store.write(_rows(study, cell, runs, None, ["failed"] * len(runs), [msg] * len(runs), 0.0))
        store.event(time.time(), "failed", f"cell {cell} runs {runs[0]}-{runs[-1]}: {msg}")
        report["failed_runs"] += len(runs)
        log(f"task cell {cell} runs {runs[0]}-{runs[-1]} failed {why}: {msg}")

    try:
        if scheduler:
            _run_dask(study, pending, scheduler, finish, give_up, report, store, log)
        elif workers <= 1:
            for cell, runs in pending:
                for attempt in range(RETRIES + 1):
                    try:
                        finish(run_task(study.table, cell, runs, threads=None))
                        break
                    except Exception as err:  # noqa: BLE001 - reported, retried, stored
                        if attempt == RETRIES or not _retry(err):
                            give_up(cell, runs, err)
                        else:
                            report["retried"] += 1
                            store.event(time.time(), "retry", f"cell {cell}: {err}")
        else:
            _run_pool(study, pending, workers, finish, give_up, report, store, log)
    finally:
        bar.close()
    report["wall_s"] = time.time() - t_start
    return report


def _worker_init() -> None:
    """Workers leave SIGINT to the parent (which stops them): no traceback per worker."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_pool(study, pending, workers, finish, give_up, report, store, log) -> None:
    ctx = multiprocessing.get_context("spawn")
    attempts = {i: 0 for i in range(len(pending))}
    queue = list(range(len(pending)))

    def new_pool():
        return ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                   initializer=_worker_init)

    pool = new_pool()
    running: dict[Any, int] = {}
    try:
        while queue or running:
            while queue and len(running) < 2 * workers:
                i = queue.pop(0)
                cell, runs = pending[i]
                running[pool.submit(pool_task, study.table, cell, runs, 1)] = i
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = False
            for fut in finished:
                i = running.pop(fut)
                try:
                    finish(fut.result())
                except Exception as err:  # noqa: BLE001 - a worker died or raised
                    broken |= "BrokenProcessPool" in type(err).__name__
                    attempts[i] += 1
                    if attempts[i] > RETRIES or not _retry(err):
                        give_up(*pending[i], err)
                    else:
                        report["retried"] += 1
                        store.event(time.time(), "retry", f"task {i}: {type(err).__name__}: {err}")
                        log(f"retrying task {i} ({type(err).__name__}: {err})")
                        queue.append(i)
            if broken:  # the pool cannot take work any more: requeue and start a new one
                queue.extend(running.values())
                running.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = new_pool()
    except BaseException:
        # interrupted: stop the workers now (finished tasks are already stored)
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_dask(study, pending, scheduler, finish, give_up, report, store, log) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        from ..util.validation import ParameterError
        raise ParameterError("scheduler", "needs dask.distributed: pip install 'ltsmc[dask]'",
                             scheduler) from None
    with Client(scheduler) as client:
        futures = {client.submit(pool_task, study.table, cell, runs, 1, pure=False,
                                 retries=RETRIES): (cell, runs) for cell, runs in pending}
        for fut in as_completed(futures):
            cell, runs = futures[fut]
            try:
                finish(fut.result())
            except Exception as err:  # noqa: BLE001 - dask already retried it
                give_up(cell, runs, err)


def study_paths(out: Path) -> dict[str, Path]:
    return {"db": out / "study.sqlite", "csv": out / "runs.csv", "summary_md": out / "summary.md",
            "summary_html": out / "summary.html", "figures": out / "figures"}
