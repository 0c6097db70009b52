"""Statistics, paired comparisons and plots of a study's stored runs.

* per cell, metric and joint: n, mean, std, median and the 95 % t-interval of the mean;
* paired comparisons on the same run indices (same noise, same plant draw): the mean
  difference with its 95 % t-interval, the Wilcoxon signed-rank p-value, and the share of
  runs where the second arm is lower;
* robustness: for each controller, the paired degradation from "no uncertainty" to an
  uncertain plant, and the difference of degradations between controllers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from ..util.document import Document
from ..util.document import fmt
from ..records.metrics import METRIC_FIELDS
from ..records.plotting import plt, save_figure  # headless backend chosen there
from .spec import Study

__all__ = ["describe", "paired", "StudyData", "summarize"]

KEY_METRICS = ("rms_ss", "steady_state_error", "final_error", "rms_full", "overshoot_pct",
               "tv_per_s")


def describe(x: np.ndarray, level: float = 0.95) -> dict[str, float]:
    """n, mean, std (ddof 1), median and the t-interval of the mean (NaNs ignored)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return dict(n=0, mean=math.nan, std=math.nan, median=math.nan, ci_lo=math.nan,
                    ci_hi=math.nan)
    mean = float(x.mean())
    std = float(x.std(ddof=1)) if n > 1 else math.nan
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * std / math.sqrt(n)) if n > 1 else math.nan
    return dict(n=n, mean=mean, std=std, median=float(np.median(x)), ci_lo=mean - half,
                ci_hi=mean + half)


def paired(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> dict[str, float]:
    """Paired comparison of ``b - a`` over runs where both are finite."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = b[ok] - a[ok]
    out = describe(d, level)
    out = {"n": out["n"], "mean_diff": out["mean"], "ci_lo": out["ci_lo"], "ci_hi": out["ci_hi"]}
    if d.size >= 2 and np.any(d != 0):
        out["p_wilcoxon"] = float(stats.wilcoxon(d).pvalue)
    else:
        out["p_wilcoxon"] = math.nan
    out["frac_b_lower"] = float(np.mean(d < 0)) if d.size else math.nan
    return out


@dataclass
class StudyData:
    """Stored runs as arrays: ``values[cell][metric]`` of shape (seeds, 3), NaN where a run
    diverged or failed; ``status[cell]`` the run statuses."""

    study: Study
    values: dict[int, dict[str, np.ndarray]]
    status: dict[int, list[str]]

    @classmethod
    def from_rows(cls, study: Study, rows: list[dict]) -> "StudyData":
        nj = study.n_joints
        values = {c.index: {m: np.full((study.seeds, nj), np.nan) for m in METRIC_FIELDS}
                  for c in study.cells}
        status = {c.index: ["missing"] * study.seeds for c in study.cells}
        for r in rows:
            c, i = r["cell"], r["run"]
            status[c][i] = r["status"]
            if r["status"] == "ok":
                for m in METRIC_FIELDS:
                    values[c][m][i] = [r[f"{m}_j{j}"] for j in range(1, nj + 1)]
        return cls(study, values, status)

    def pairs(self, key: str, a, b) -> list[tuple[int, int]]:
        """Cells (x, y) identical except ``params[key]`` = a in x and b in y."""
        out = []
        for cx in self.study.cells:
            if cx.params.get(key) != a:
                continue
            for cy in self.study.cells:
                if cy.params.get(key) == b and all(
                        cy.params[k] == v for k, v in cx.params.items() if k != key):
                    out.append((cx.index, cy.index))
        return out


def _ci(d: dict) -> str:
    return f"{fmt(d['mean'])} [{fmt(d['ci_lo'])}, {fmt(d['ci_hi'])}]"


def _dci(d: dict) -> str:
    return f"{fmt(d['mean_diff'])} [{fmt(d['ci_lo'])}, {fmt(d['ci_hi'])}]"


def _boxplots(data: StudyData, metric: str, path: Path) -> Path:
    cells = data.study.cells
    nj = data.study.n_joints
    fig, axes = plt.subplots(1, nj, figsize=(4.4 * nj, 0.6 * len(cells) + 2.5), squeeze=False)
    for j in range(nj):
        ax = axes[0, j]
        series = [data.values[c.index][metric][:, j] for c in cells]
        series = [s[np.isfinite(s)] for s in series]
        ax.boxplot(series, orientation="horizontal", showmeans=True)
        ax.set_yticks(range(1, len(cells) + 1))
        ax.set_yticklabels([c.label for c in cells] if j == 0 else [""] * len(cells), fontsize=8)
        ax.set_title(f"{metric}, joint {j + 1}", fontsize=9)
        pooled = np.concatenate(series) if series else np.array([])
        if pooled.size and np.all(pooled > 0) and pooled.max() > 10 * pooled.min():
            ax.set_xscale("log")  # only when the data span more than a decade
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{data.study.name}: {metric} over {data.study.seeds} seeds per cell")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def _curves(data: StudyData, key: str, metric: str, path: Path) -> Path | None:
    values = data.study.grid[key]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return None
    nj = data.study.n_joints
    fig, axes = plt.subplots(1, nj, figsize=(4.4 * nj, 3.6), squeeze=False)
    axes = axes[0]
    others: dict[str, list] = {}
    for c in data.study.cells:
        rest = json.dumps({k: v for k, v in c.params.items() if k != key}, sort_keys=True)
        others.setdefault(rest, []).append(c)
    for rest, cells in others.items():
        cells = sorted(cells, key=lambda c: c.params[key])
        x = [c.params[key] for c in cells]
        for j in range(nj):
            d = [describe(data.values[c.index][metric][:, j]) for c in cells]
            m = np.array([v["mean"] for v in d])
            lo, hi = np.array([v["ci_lo"] for v in d]), np.array([v["ci_hi"] for v in d])
            axes[j].plot(x, m, marker="o", label=rest if rest != "{}" else "mean")
            axes[j].fill_between(x, lo, hi, alpha=0.2)
    for j in range(nj):
        axes[j].set_xlabel(key)
        axes[j].set_title(f"{metric}, joint {j + 1} (mean, 95 % CI)", fontsize=9)
        axes[j].grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def cell_table(data: StudyData) -> list[dict]:
    """Long table of statistics: one row per (cell, metric, joint)."""
    out = []
    for c in data.study.cells:
        for m in METRIC_FIELDS:
            for j in range(data.study.n_joints):
                d = describe(data.values[c.index][m][:, j])
                out.append({"cell": c.index, "params": json.dumps(c.params, sort_keys=True),
                            "metric": m, "joint": j + 1, **d})
    return out


def summarize(data: StudyData, events: list, out: Path, figures: bool = True) -> Document:
    """The summary document (and, with ``figures``, its figures under ``out/figures``)."""
    study = data.study
    doc = Document(f"Study {study.name}")
    base = (study.base or study.cells[0].scenario).resolved
    counts: dict[str, int] = {}
    for st in data.status.values():
        for s in st:
            counts[s] = counts.get(s, 0) + 1
    doc.p(f"{study.seeds} seeded runs per cell × {len(study.cells)} cells = {study.n_runs} runs "
          f"(root seed {study.seed}; run i of every cell uses the same disturbance and plant "
          f"draw, so comparisons are paired). Base scenario {base['name']!r}: "
          f"{base['simulation']['duration']:g} s at {base['simulation']['control_dt']:g} s, "
          f"controller {json.dumps(base['controller'])}, disturbance "
          f"{json.dumps(base['disturbance'])}, uncertainty {json.dumps(base['uncertainty'])}. "
          f"Grid (each cell replaces these keys of the base): "
          + "; ".join(f"{k} = {json.dumps(v)}" for k, v in study.grid.items())
          + ". Run status: "
          + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
          + (f"; {sum(1 for e in events if e[1] == 'retry')} task retries" if events else "")
          + ".")
    if counts.get("failed") or counts.get("missing"):
        doc.p("Some runs are missing or failed (see `runs.csv` and the `events` table): the "
              "statistics below use only finished runs.")
    doc.h2("Per-cell statistics (mean [95 % CI])")
    nj = study.n_joints
    for m in KEY_METRICS:
        rows_m = [[c.label, *[_ci(describe(data.values[c.index][m][:, j])) for j in range(nj)]]
                  for c in study.cells]
        doc.p(f"**{m}**")
        doc.table(["cell", *[f"joint {j + 1}" for j in range(nj)]], rows_m)
    answers: list[str] = []
    laws = list(data.study.grid.get("controller.type", []))
    law_pairs = [(x, y) for i, x in enumerate(laws) for y in laws[i + 1:]]
    for la, lb in law_pairs:
        A, B = _law_label(la), _law_label(lb)
        ctrl_pairs = data.pairs("controller.type", la, lb)
        if not ctrl_pairs:
            continue
        doc.h2(f"Paired comparison: {B} − {A} on the same seeds")
        doc.p(f"Mean difference {B} − {A} [95 % CI], Wilcoxon signed-rank p, share of runs "
              f"where {B} is lower (better for errors and chattering).")
        for a, b in ctrl_pairs:
            rest = {k: v for k, v in study.cells[a].params.items() if k != "controller.type"}
            tbl = []
            for m in KEY_METRICS:
                for j in range(nj):
                    d = paired(data.values[a][m][:, j], data.values[b][m][:, j])
                    tbl.append([m, str(j + 1), _dci(d), fmt(d["p_wilcoxon"]),
                                fmt(d["frac_b_lower"])])
                    if m == "rms_ss":
                        answers.append(_verdict(rest, j, d, A, B))
            doc.p(f"**{json.dumps(rest) if rest else 'all cells'}**")
            doc.table(["metric", "joint", f"{B} − {A}", "p", f"{B} lower"], tbl)
    unc = data.study.grid.get("uncertainty.type", [])
    if "none" in unc and len(unc) > 1 and law_pairs:
        doc.h2("Robustness: degradation under plant uncertainty")
        doc.p("Paired change of rms_ss from the nominal plant to the uncertain plant, per "
              "controller, and the difference of degradations for every pair of laws. A "
              "controller is more robust if its error grows less.")
        for u in unc:
            if u == "none":
                continue
            deg = {}
            for a, b in data.pairs("uncertainty.type", "none", u):
                ctrl = study.cells[a].params.get("controller.type")
                deg[ctrl] = data.values[b]["rms_ss"] - data.values[a]["rms_ss"]
            for la, lb in law_pairs:
                A, B = _law_label(la), _law_label(lb)
                tbl = []
                for j in range(nj):
                    row = [u, str(j + 1)]
                    for ctrl in (la, lb):
                        row.append(_ci(describe(deg[ctrl][:, j])) if ctrl in deg else "—")
                    if la in deg and lb in deg:
                        d = paired(deg[la][:, j], deg[lb][:, j])
                        row += [_dci(d), fmt(d["p_wilcoxon"])]
                        how = ("less" if d["ci_hi"] < 0 else "more" if d["ci_lo"] > 0
                               else "neither more nor less (CI contains 0)")
                        answers.append(f"Under uncertainty '{u}', joint {j + 1}: {B}'s rms_ss "
                                       f"degrades {how} than {A}'s (difference {_dci(d)} "
                                       "rad).")
                    tbl.append(row)
                doc.table(["uncertainty", "joint", f"{A} degradation", f"{B} degradation",
                           f"{B} − {A}", "p"], tbl)
    if answers:
        doc.h2("Answer")
        doc.ul(answers)
    if not figures:
        return doc
    doc.h2("Figures")
    figdir = out / "figures"
    for m in ("rms_ss", "steady_state_error", "tv_per_s"):
        p = _boxplots(data, m, figdir / f"box_{m}.png")
        doc.image(p, f"figures/{p.name}", f"{m}: distribution over seeds, per cell and joint")
    for key in study.grid:
        p = _curves(data, key, "rms_ss", figdir / f"curve_{key.replace('.', '_')}.png")
        if p is not None:
            doc.image(p, f"figures/{p.name}", f"rms_ss against {key} (mean and 95 % CI)")
    return doc


def _law_label(kind: str) -> str:
    """A law's name in the summary: SMC, LTSMC, a class name for "module:Class", else the
    type as written."""
    if ":" in kind:
        return kind.rpartition(":")[2]
    return {"smc": "SMC", "ltsmc": "LTSMC"}.get(kind, kind)


def _verdict(rest: dict, j: int, d: dict, A: str = "SMC", B: str = "LTSMC") -> str:
    where = ", ".join(f"{k}={v}" for k, v in rest.items()) or "all cells"
    if d["ci_hi"] < 0:
        word = "lower (better)"
    elif d["ci_lo"] > 0:
        word = "higher (worse)"
    else:
        word = "not different at 95 % (CI contains 0)"
    return (f"{where}, joint {j + 1}: {B}'s settled RMS error is {word} than {A}'s: "
            f"{_dci(d)} rad, p = {fmt(d['p_wilcoxon'])}, {B} lower in "
            f"{fmt(100 * d['frac_b_lower'])} % of runs.")
