"""``ltsmc study``: load, execute (resumable), analyse, write the outputs."""

from __future__ import annotations

import time
from pathlib import Path

from ..scenarios.outputs import csv_text, dumps_json
from ..records.trajectory import atomic_write_text
from .analysis import StudyData, cell_table, summarize
from .execute import execute, study_paths
from .spec import load_study, resolve_study_arg
from .store import Store

__all__ = ["run_study", "StudyInterrupted"]


class StudyInterrupted(Exception):
    """SIGINT or SIGTERM during a study; finished tasks are stored.  The message says how
    many runs are stored and the command that resumes."""


def _terminate_as_interrupt(signum, frame):  # SIGTERM -> the same path as Ctrl-C
    raise KeyboardInterrupt


def run_study(arg: str, out: Path | None = None, workers: int = 1, resume: bool = False,
              scheduler: str | None = None, quiet: bool = False,
              figures: bool = True) -> dict:
    """Run (or resume) a study and write ``study.sqlite``, ``runs.csv``, ``cells.csv``,
    ``summary.md``, ``summary.html`` and (with ``figures``) ``figures/`` under ``out``.

    Each figure takes ~1-2 s to draw on a slow machine (matplotlib), so ``figures=False``
    (``ltsmc study --no-figures``) leaves them out of a summary nobody will look at."""
    import shlex
    import signal
    study = load_study(resolve_study_arg(arg))
    out = Path(out) if out else Path("results") / "studies" / study.name
    paths = study_paths(out)
    store = Store(paths["db"])
    old_term = signal.getsignal(signal.SIGTERM)
    try:
        store.bind(study.name, study.digest(), study.table, resume)
        try:
            signal.signal(signal.SIGTERM, _terminate_as_interrupt)
            report = execute(study, store, workers=workers, scheduler=scheduler, quiet=quiet)
        except KeyboardInterrupt:
            n = len(store.done())
            cmd = ["ltsmc", "study", arg, "--out", str(out), "--resume"]
            if workers > 1:
                cmd += ["--workers", str(workers)]
            if scheduler:
                cmd += ["--scheduler", scheduler]
            if not figures:
                cmd += ["--no-figures"]
            raise StudyInterrupted(f"interrupted: {n} of {study.n_runs} runs stored in "
                                   f"{paths['db']}; continue with: {shlex.join(cmd)}") from None
        finally:
            signal.signal(signal.SIGTERM, old_term)
        rows = store.rows()
        atomic_write_text(paths["csv"], csv_text(rows))
        data = StudyData.from_rows(study, rows)
        stats = cell_table(data)
        atomic_write_text(out / "cells.csv", csv_text(stats))
        doc = summarize(data, store.events(), out, figures)
        atomic_write_text(paths["summary_md"], doc.markdown())
        atomic_write_text(paths["summary_html"], doc.html())
        report.update(out=str(out), runs_stored=len(rows))
        atomic_write_text(out / "execution.json", dumps_json({**report, "at": time.time(),
                                                              "study": study.table["name"]}))
        return dict(report)
    finally:
        store.close()
