""""Tune from here": ``ltsmc tune`` on the page's current setting, in a background process.

The current setting is written as a scenario file (the one "save as scenario" writes) and a
tuning file beside it that tunes its law over the law's declared search space
(``ltsmc laws NAME``) with the objective ITAE + 1e-4 · torque TV, as the shipped tunings do;
``ltsmc tune`` runs it in a child process (so the page stays live), its progress read from
the tuning's store, and the tuned ``[controller]`` table comes back as overrides.  The
tuner searches from the centre of the space, not from the current gains (ltsmc's CMA-ES
takes no start point); the current setting is its base (options, disturbance, drives,
seeds).
"""

from __future__ import annotations

import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from ..util.validation import ParameterError
from .desk import Desk

__all__ = ["Tuner"]

POPULATION = 8


class Tuner:
    """One background tuning at a time for a :class:`Desk`; files under ``folder``."""

    def __init__(self, desk: Desk, folder: str | Path) -> None:
        self.desk = desk
        self.folder = Path(folder)
        self._lock = threading.Lock()
        self._job: dict[str, Any] | None = None

    def start(self, overrides: dict[str, Any], budget: Any = None) -> dict:
        """Start tuning the setting ``overrides`` with ``budget`` candidates (16..4096)."""
        budget = 64 if budget is None else budget
        if isinstance(budget, bool) or not isinstance(budget, int) or not 16 <= budget <= 4096:
            raise ParameterError("budget", "must be a whole number in [16, 4096]", budget)
        sc = self.desk.scenario_for(overrides)               # validates the setting
        law = sc.resolved["controller"]["type"]
        with self._lock:
            if self._job is not None and self._job["proc"].poll() is None:
                raise ParameterError("tune", "a tuning is running already", show_value=False)
            stamp = time.strftime("%Y%m%d-%H%M%S")
            where = self.folder / f"tune-{stamp}"
            where.mkdir(parents=True, exist_ok=True)
            (where / "base.toml").write_text(self.desk.scenario_toml(overrides, "explore-base"),
                                             encoding="utf-8")
            (where / "tuning.toml").write_text(
                f'name = "explore-{law}"\nbase = "base.toml"\n\n[tune]\nlaws = ["{law}"]\n'
                f"budget = {budget}\npopulation = {POPULATION}\nseeds = 4\neval_seeds = 8\n"
                'seed = 0\noptimizer = "cmaes"\nrestarts = 1\n\n'
                "[objective]\nitae = 1.0\ntv_per_s = 1e-4\n", encoding="utf-8")
            proc = subprocess.Popen(
                [sys.executable, "-m", "ltsmc.cli", "tune", str(where / "tuning.toml"),
                 "--out", str(where / "out"), "--quiet"],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            self._job = {"proc": proc, "where": where, "law": law, "budget": budget,
                         "t0": time.time()}
        return self.status()

    def _done(self, where: Path) -> int:
        db = where / "out" / "tuning.sqlite"
        if not db.is_file():
            return 0
        try:
            with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=0.2) as conn:
                return int(conn.execute("SELECT COUNT(*) FROM evals").fetchone()[0])
        except sqlite3.Error:
            return 0

    def status(self) -> dict:
        """``{"state": "idle" | "running" | "done" | "failed", "done", "total", "message",
        "overrides"}`` (``overrides``: the tuned ``controller.*`` keys, when done)."""
        job = self._job
        if job is None:
            return {"state": "idle"}
        proc, where = job["proc"], job["where"]
        out = {"done": self._done(where), "total": job["budget"], "law": job["law"],
               "folder": str(where), "elapsed_s": time.time() - job["t0"]}
        code = proc.poll()
        if code is None:
            return {**out, "state": "running",
                    "message": f"tuning {job['law']}: {out['done']} of {job['budget']}"}
        if code != 0:
            err = (proc.stderr.read() if proc.stderr else "").strip().splitlines()
            return {**out, "state": "failed", "message": err[-1] if err else f"exit {code}"}
        from ..scenarios.scenario import load_scenario
        tuned = load_scenario(where / "out" / "tuned" / f"{job['law']}.toml")
        ctrl = tuned.resolved["controller"]
        return {**out, "state": "done", "done": job["budget"],
                "message": f"tuned {job['law']} in {out['elapsed_s']:.0f} s",
                "overrides": {f"controller.{k}": v for k, v in ctrl.items() if k != "type"}}
