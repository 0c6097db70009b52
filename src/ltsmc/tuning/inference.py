"""Inference across the benchmark's problems (Demšar, JMLR 7, 2006): do the laws' ranks
agree from one problem to the next beyond chance?

For k laws on N problems, each law is ranked within each problem as its leaderboard ranks
it: the feasible laws first, by their evaluated objective, then the infeasible ones by
their least bad candidate's (1 = best, ties share the mean rank); then

* Friedman's test of "every law has the same mean rank", its χ² and p-value
  (:func:`scipy.stats.friedmanchisquare`), with Iman and Davenport's F form, which Demšar
  recommends as less conservative;
* Nemenyi's critical difference: two laws differ when their mean ranks differ by at
  least ``CD = q_α sqrt(k (k + 1) / (6 N))``, ``q_α`` the studentized range's upper α
  point for k groups and infinite degrees of freedom over sqrt 2 (Demšar's Table 5);
* Spearman's ρ between every two problems' rankings.

Written with scipy.stats (already a dependency) rather than scikit-posthocs or autorank,
which would add pandas, statsmodels and seaborn to the install for three formulas; the
tests check the statistic against its formula and q_α against Demšar's table.

``python -m ltsmc.tuning.inference BENCHMARK.json [--figure CD.png]`` prints the section
for a stored benchmark (the one docs/benchmark.md shows).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["across_problems", "critical_difference", "cd_figure", "add_section"]


def critical_difference(k: int, n: int, alpha: float = 0.05) -> tuple[float, float]:
    """``(q_alpha, CD)``: Nemenyi's critical difference of mean ranks for ``k`` laws on
    ``n`` problems."""
    from scipy.stats import studentized_range
    q = float(studentized_range.ppf(1.0 - alpha, k, np.inf)) / math.sqrt(2.0)
    return q, q * math.sqrt(k * (k + 1) / (6.0 * n))


def across_problems(tunings: dict[str, Any], alpha: float = 0.05) -> dict[str, Any]:
    """The across-problems statistics of a benchmark's ``tunings`` (as in its
    benchmark.json: ``{problem: {"leaderboard": [{"law", "objective", ...}, ...]}}``),
    on the laws every problem ranked."""
    from scipy.stats import f as f_dist
    from scipy.stats import friedmanchisquare, rankdata, spearmanr
    problems = list(tunings)
    boards = {p: {r["law"]: (float(r["objective"]), bool(r.get("feasible", True)))
                  for r in tunings[p]["leaderboard"]} for p in problems}
    laws = sorted(set.intersection(*(set(b) for b in boards.values())))
    if len(problems) < 2 or len(laws) < 3:
        raise ValueError("across problems needs at least 2 problems and 3 common laws")
    X = np.array([[boards[p][law][0] for law in laws] for p in problems])   # (N, k)
    F = np.array([[boards[p][law][1] for law in laws] for p in problems])
    # the leaderboard's order: feasible first (an offset past every objective), then
    # the objective; equal keys share their mean rank
    span = np.nanmax(np.abs(X[np.isfinite(X)])) if np.isfinite(X).any() else 1.0
    key = np.where(F, 0.0, 4.0 * span + 1.0) + np.where(np.isfinite(X), X, 2.0 * span)
    R = np.vstack([rankdata(row) for row in key])                       # 1 = best
    n, k = X.shape
    mean = R.mean(axis=0)
    chi2, p = friedmanchisquare(*R.T)
    ff = (n - 1) * chi2 / (n * (k - 1) - chi2) if n * (k - 1) > chi2 else math.inf
    p_ff = float(f_dist.sf(ff, k - 1, (k - 1) * (n - 1))) if math.isfinite(ff) else 0.0
    q, cd = critical_difference(k, n, alpha)
    rho = np.eye(n)
    for a in range(n):
        for b in range(a + 1, n):
            rho[a, b] = rho[b, a] = float(spearmanr(R[a], R[b])[0])
    order = np.argsort(mean, kind="stable")
    gaps = np.abs(mean[:, None] - mean[None, :])
    return {"problems": problems, "laws": laws, "objective": X.tolist(),
            "feasible": F.tolist(), "infeasible_rows": int((~F).sum()),
            "ranks": R.tolist(), "mean_rank": mean.tolist(), "order": order.tolist(),
            "friedman_chi2": float(chi2), "friedman_p": float(p),
            "iman_davenport_F": float(ff), "iman_davenport_p": p_ff,
            "alpha": alpha, "q_alpha": q, "critical_difference": cd,
            "largest_gap": float(gaps.max()),
            "pairs_apart": int((np.triu(gaps, 1) >= cd).sum()),
            "spearman": rho.tolist()}


def cd_figure(res: dict[str, Any], path: str | Path) -> Path:
    """Demšar's critical-difference diagram: each law at its mean rank, a bar the length
    of CD, and every run of laws whose mean ranks lie within CD of each other joined by
    a line (they are not told apart)."""
    from ..records.plotting import plt, save_figure
    mean = np.array(res["mean_rank"])
    laws = res["laws"]
    k, cd = len(laws), res["critical_difference"]
    order = np.argsort(mean, kind="stable")
    half = (k + 1) // 2
    fig, ax = plt.subplots(figsize=(10.0, 1.4 + 0.2 * half))
    fig.subplots_adjust(left=0.21, right=0.79, top=0.86, bottom=0.02)
    ax.set_xlim(1, k)
    ax.set_ylim(-0.6 - 0.45 * half, 1.6)
    ax.axhline(0, color="k", lw=1)
    for r in range(1, k + 1):
        ax.plot([r, r], [0, 0.12], color="k", lw=0.8)
        ax.text(r, 0.22, str(r), ha="center", va="bottom", fontsize=7)
    ax.plot([1, 1 + cd], [1.2, 1.2], color="k", lw=2)
    ax.text(1 + cd / 2, 1.3, f"CD = {cd:.2f}", ha="center", va="bottom", fontsize=8)
    for j, i in enumerate(order):
        left = j < half
        y = -0.45 - 0.45 * (j if left else k - 1 - j)
        ax.plot([mean[i], mean[i]], [0, y], color="0.4", lw=0.6)
        ax.plot([mean[i], 1 if left else k], [y, y], color="0.4", lw=0.6)
        ax.text(0.9 if left else k + 0.1, y, f"{laws[i]} ({mean[i]:.2f})",
                ha="right" if left else "left", va="center", fontsize=7)
    # cliques: maximal runs of the sorted ranks within CD of their first
    s = mean[order]
    runs = []
    for a in range(k):
        b = a
        while b + 1 < k and s[b + 1] - s[a] < cd:
            b += 1
        if b > a and not any(r0 <= a and b <= r1 for r0, r1 in runs):
            runs.append((a, b))
    for m, (a, b) in enumerate(runs):
        y = -0.12 - 0.09 * m
        ax.plot([s[a] - 0.05, s[b] + 0.05], [y, y], color="tab:red", lw=2.5)
    ax.axis("off")
    ax.set_title(f"Mean rank over {len(res['problems'])} problems (1 = best); laws joined "
                 f"by a red line are not told apart (Nemenyi, α = {res['alpha']:g})",
                 fontsize=8)
    return save_figure(fig, path)


def add_section(res: dict[str, Any], doc, figure: Path | None = None) -> None:
    """The section's body into ``doc`` (:class:`ltsmc.util.document.Document`): the
    tests' verdict in words, the critical-difference diagram, the mean-rank table, the
    Spearman matrix."""
    k, n = len(res["laws"]), len(res["problems"])
    doc.p(f"{k} laws ranked on {n} problems (the laws every problem ranked, each ranked "
          "within a problem as its leaderboard ranks it; 1 = best). Friedman's test of "
          f"equal mean ranks: χ² = {res['friedman_chi2']:.1f}, p = {res['friedman_p']:.2g} "
          f"(Iman–Davenport F = {res['iman_davenport_F']:.2f}, p = "
          f"{res['iman_davenport_p']:.2g}). Nemenyi's critical difference at α = "
          f"{res['alpha']:g}: CD = {res['critical_difference']:.1f} ranks (q_α = "
          f"{res['q_alpha']:.3f}); the largest gap between two laws' mean ranks is "
          f"{res['largest_gap']:.1f}, and {res['pairs_apart']} of {k * (k - 1) // 2} pairs "
          f"are that far apart. {res['infeasible_rows']} of the {k * n} rows are laws that "
          "found no feasible candidate, ranked after the feasible ones as their "
          "leaderboard ranks them.")
    if figure is not None:
        doc.image(figure, figure.name, "Mean ranks over the problems; laws joined by a red "
                  "line are not told apart (Nemenyi's critical difference)")
    doc.table(["law", "mean rank", *res["problems"]],
              [[res["laws"][i], f"{res['mean_rank'][i]:.2f}",
                *(f"{res['ranks'][p][i]:g}" for p in range(n))] for i in res["order"]])
    doc.p("Spearman's ρ between the problems' rankings:")
    doc.table(["", *(str(j + 1) for j in range(n))],
              [[f"{a + 1} {p}", *("—" if a == b else f"{res['spearman'][a][b]:.2f}"
                                  for b in range(n))] for a, p in enumerate(res["problems"])])


def main(argv: list[str] | None = None) -> int:
    import argparse
    import json
    ap = argparse.ArgumentParser(prog="python -m ltsmc.tuning.inference",
                                 description="Friedman, Nemenyi and Spearman across a "
                                 "benchmark's problems, from its benchmark.json")
    ap.add_argument("benchmark", type=Path)
    ap.add_argument("--figure", type=Path, help="write the critical-difference diagram")
    a = ap.parse_args(argv)
    from ..util.document import Document
    res = across_problems(json.loads(a.benchmark.read_text())["tunings"])
    if a.figure:
        cd_figure(res, a.figure)
    doc = Document("Across the problems (Friedman, Nemenyi)")
    add_section(res, doc, a.figure)
    sys.stdout.write(doc.markdown().replace("# ", "## ", 1))
    return 0


if __name__ == "__main__":          # pragma: no cover
    raise SystemExit(main())
