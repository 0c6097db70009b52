"""Ship a finished tuning into the package, so that ``ltsmc reproduce`` can evaluate it
without tuning again: ``python -m ltsmc.tuning.ship OUT DEST``.

``OUT`` is the output folder of ``ltsmc tune`` (a single tuning, or a sweep with one
folder per weight).  ``DEST`` receives, per weight, the tuned scenarios
``<metric>-<weight>/<law>.toml`` (a single tuning: ``tuned/<law>.toml``) and one
``tuning.json``: the code that tuned and shipped it, and for every law (and weight) each restart's
best tuning objective and convergence verdict, read back from the stored evaluations
(``tuning.sqlite``), the share of infeasible candidates and the best restart.  A slow
test reruns the tuning and compares it with what is shipped.
"""

from __future__ import annotations

import json
import math
import sqlite3
import sys
from pathlib import Path

from ..util.codeversion import code_version
from ..records.trajectory import atomic_write_text
from .scoring import PENALTY, convergence

__all__ = ["stored_restarts", "ship"]


def stored_restarts(db: Path) -> dict[str, dict]:
    """Per law, from a tuning's store: each restart's best told value and its convergence
    verdict (from the best-so-far after each generation), the infeasible share."""
    con = sqlite3.connect(db)
    rows = list(con.execute("SELECT law, restart, gen, told, feasible FROM evals "
                            "ORDER BY law, restart, gen, idx"))
    con.close()
    out: dict[str, dict] = {}
    for law in sorted({r[0] for r in rows}):
        mine = [r for r in rows if r[0] == law]
        restarts = []
        for rs in sorted({r[1] for r in mine}):
            gens: dict[int, float] = {}
            for _, _, g, told, _ in (r for r in mine if r[1] == rs):
                gens[g] = min(gens.get(g, math.inf), told)
            trace, best = [], math.inf
            for g in sorted(gens):
                best = min(best, gens[g])
                trace.append(best)
            restarts.append({"objective": best, "feasible": best < PENALTY,
                             "verdict": convergence(trace)})
        objs = [r["objective"] for r in restarts]
        out[law] = {"restarts": restarts, "best_restart": objs.index(min(objs)),
                    "candidates": len(mine),
                    "infeasible": sum(1 for r in mine if not r[4])}
    return out


def ship(out: Path, dest: Path) -> None:
    """Copy the tuned scenarios of the tuning in ``out`` to ``dest`` with ``tuning.json``."""
    out, dest = Path(out), Path(dest)
    folders = sorted(p.parent for p in out.glob("*/tuning.sqlite")) or (
        [out] if (out / "tuning.sqlite").is_file() else [])
    if not folders:
        raise SystemExit(f"{out}: no tuning.sqlite found")
    with sqlite3.connect(folders[0] / "tuning.sqlite") as con:
        meta = dict(con.execute("SELECT key, value FROM meta"))
    info = {"code_tuned": meta.get("code"), "code_shipped": code_version(), "weights": {}}
    for f in folders:
        key = f.name if f != out else "tuned"
        info["weights"][key] = stored_restarts(f / "tuning.sqlite")
        for toml in sorted((f / "tuned").glob("*.toml")):
            atomic_write_text(dest / key / toml.name, toml.read_text())
    atomic_write_text(dest / "tuning.json", json.dumps(info, indent=1, sort_keys=True) + "\n")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m ltsmc.tuning.ship OUT DEST", file=sys.stderr)
        return 2
    ship(Path(args[0]), Path(args[1]))
    return 0


if __name__ == "__main__":          # pragma: no cover
    raise SystemExit(main())
