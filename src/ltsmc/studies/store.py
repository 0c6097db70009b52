"""The results store: an embedded SQLite database, one row per run.

Each finished task (a chunk of runs of one cell) is written in one transaction, so a killed
study loses at most the chunks in flight; resuming skips every (cell, run) already stored.
The database is in WAL mode, which keeps committed rows safe if the process is killed.
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path
from typing import Any, Iterable

from ..util.validation import ParameterError
from ..records.metrics import METRIC_FIELDS

__all__ = ["Store", "METRIC_COLUMNS", "STORED_JOINTS"]

#: joints per run a study stores (its SQLite columns: one per metric and joint, unused ones
#: NULL); a study of a longer chain is refused when it is read
STORED_JOINTS = 7
METRIC_COLUMNS = tuple(f"{m}_j{j}" for m in METRIC_FIELDS for j in range(1, STORED_JOINTS + 1))
_BASE_COLUMNS = ("study", "cell", "params", "run", "seed", "status", "error", "wall_s")


class Store:
    """SQLite store of a study's runs."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(self.path)
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=NORMAL")
        cols = ", ".join(f"{c} REAL" for c in METRIC_COLUMNS)
        with self.conn:
            self.conn.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.conn.execute(
                "CREATE TABLE IF NOT EXISTS runs (study TEXT, cell INTEGER, params TEXT, "
                "run INTEGER, seed INTEGER, status TEXT, error TEXT, wall_s REAL, "
                f"{cols}, PRIMARY KEY (cell, run))")
            self.conn.execute("CREATE TABLE IF NOT EXISTS events (t REAL, kind TEXT, detail TEXT)")
            have = {r[1] for r in self.conn.execute("PRAGMA table_info(runs)")}
            for c in METRIC_COLUMNS:       # a store written before a column existed
                if c not in have:
                    self.conn.execute(f"ALTER TABLE runs ADD COLUMN {c} REAL")

    def close(self) -> None:
        self.conn.close()

    # -- identity -----------------------------------------------------------------
    def bind(self, name: str, digest: str, definition: dict, resume: bool,
             code: str | None = None) -> None:
        """Tie the database to one study and one version of the code
        (:func:`ltsmc.util.codeversion.code_version`); refuse to mix studies, to mix results
        of different code, or to overwrite silently."""
        from ..util.codeversion import code_version, refuse_other_code
        code = code_version() if code is None else code
        row = self.conn.execute("SELECT value FROM meta WHERE key='digest'").fetchone()
        stored_code = self.conn.execute("SELECT value FROM meta WHERE key='code'").fetchone()
        n = self.conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        if row is None:
            with self.conn:
                self.conn.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", [
                    ("name", name), ("digest", digest), ("code", code),
                    ("definition", json.dumps(definition, sort_keys=True))])
            return
        if row[0] != digest:
            raise ParameterError("study", f"{self.path} holds results of a different study "
                                 "definition; use another --out", name)
        if not n:
            with self.conn:
                self.conn.execute("INSERT OR REPLACE INTO meta VALUES ('code', ?)", (code,))
        else:
            refuse_other_code("study", f"{self.path} holds results",
                              None if stored_code is None else stored_code[0], code)
        if n and not resume:
            raise ParameterError("study", f"{self.path} already holds {n} runs of this study; "
                                 "pass --resume to continue it (or use another --out)", name)

    # -- runs -------------------------------------------------------------------
    def done(self) -> set[tuple[int, int]]:
        return {(c, r) for c, r in self.conn.execute(
            "SELECT cell, run FROM runs WHERE status IN ('ok', 'diverged')")}

    def write(self, rows: Iterable[dict[str, Any]]) -> None:
        """Insert one task's rows in a single transaction."""
        cols = _BASE_COLUMNS + METRIC_COLUMNS
        sql = (f"INSERT OR REPLACE INTO runs ({', '.join(cols)}) "
               f"VALUES ({', '.join('?' for _ in cols)})")
        data = [tuple(_sql(r.get(c)) for c in cols) for r in rows]
        with self.conn:
            self.conn.executemany(sql, data)

    def event(self, t: float, kind: str, detail: str) -> None:
        with self.conn:
            self.conn.execute("INSERT INTO events VALUES (?, ?, ?)", (t, kind, detail))

    def events(self) -> list[tuple[float, str, str]]:
        return list(self.conn.execute("SELECT t, kind, detail FROM events ORDER BY t"))

    def rows(self) -> list[dict[str, Any]]:
        cur = self.conn.execute("SELECT * FROM runs ORDER BY cell, run")
        names = [d[0] for d in cur.description]
        return [{k: (math.nan if v is None and k in METRIC_COLUMNS else v)
                 for k, v in zip(names, r)} for r in cur]


def _sql(v: Any) -> Any:
    if isinstance(v, float) and math.isnan(v):
        return None
    return v
