"""Inference across the benchmark's problems (ltsmc.tuning.inference), checked against
Demšar's formulas and table (JMLR 7, 2006), on constructed rankings whose answer is known,
and on the shipped benchmark."""

import json
import math

import numpy as np
import pytest

from ltsmc.tuning import inference as inf

# Demšar 2006, Table 5(a): q_0.05 of the Nemenyi test, k = 2..10
DEMSAR_Q05 = {2: 1.960, 3: 2.343, 4: 2.569, 5: 2.728, 6: 2.850, 7: 2.949, 8: 3.031,
              9: 3.102, 10: 3.164}


def _tunings(X, laws=None):
    """A benchmark's ``tunings`` from an objective matrix (problems x laws)."""
    laws = laws or [f"law{j}" for j in range(X.shape[1])]
    return {f"p{i}": {"leaderboard": [{"law": law, "objective": float(x)}
                                      for law, x in zip(laws, row)]}
            for i, row in enumerate(X)}


@pytest.mark.parametrize("k", sorted(DEMSAR_Q05))
def test_the_nemenyi_q_is_demsars_table(k):
    q, cd = inf.critical_difference(k, 10)
    assert q == pytest.approx(DEMSAR_Q05[k], abs=1e-3)
    assert cd == pytest.approx(q * math.sqrt(k * (k + 1) / 60.0))


def test_friedmans_statistic_is_its_formula_and_ranks_run_from_the_best():
    """chi2_F = 12 N / (k (k + 1)) [sum_j R_j^2 - k (k + 1)^2 / 4] on ranks without ties,
    F_F = (N - 1) chi2_F / (N (k - 1) - chi2_F); the lowest objective has rank 1."""
    rng = np.random.default_rng(3)
    X = rng.permuted(np.tile(np.arange(6.0), (5, 1)), axis=1)
    res = inf.across_problems(_tunings(X))
    n, k = X.shape
    R = np.array(res["ranks"])
    np.testing.assert_array_equal(R, X + 1.0)            # objective 0 is rank 1
    Rj = R.mean(axis=0)
    chi2 = 12 * n / (k * (k + 1)) * ((Rj ** 2).sum() - k * (k + 1) ** 2 / 4)
    assert res["friedman_chi2"] == pytest.approx(chi2, rel=1e-12)
    assert res["iman_davenport_F"] == pytest.approx((n - 1) * chi2 / (n * (k - 1) - chi2))


def test_a_law_best_everywhere_is_told_apart_and_random_ranks_are_not():
    """A consistent order on 12 problems: Friedman rejects, and the first and last laws
    lie more than CD apart; independent random orders (seeded): it does not."""
    order = np.tile(np.arange(5.0), (12, 1))
    res = inf.across_problems(_tunings(order))
    assert res["friedman_p"] < 1e-6
    assert res["mean_rank"][0] == 1.0 and res["mean_rank"][4] == 5.0
    assert res["largest_gap"] > res["critical_difference"]
    rng = np.random.default_rng(0)
    noise = inf.across_problems(_tunings(rng.permuted(order, axis=1)))
    assert noise["friedman_p"] > 0.05
    assert noise["pairs_apart"] == 0


def test_infeasible_laws_rank_after_the_feasible_ones_as_on_the_leaderboard():
    """A law with no feasible candidate ranks after every feasible law of its problem,
    however low its least bad objective (the broken variant, ranking on the objective
    alone, would put it first)."""
    t = _tunings(np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]))
    t["p0"]["leaderboard"][0]["feasible"] = False
    res = inf.across_problems(t)
    assert res["ranks"][0] == [3.0, 1.0, 2.0] and res["ranks"][1] == [1.0, 2.0, 3.0]
    assert res["infeasible_rows"] == 1


def test_ties_share_their_mean_rank_and_laws_missing_from_a_problem_are_left_out():
    X = np.array([[1.0, 1.0, 3.0, 4.0], [2.0, 1.0, 3.0, 5.0], [1.0, 2.0, 2.0, 0.5]])
    t = _tunings(X)
    t["p0"]["leaderboard"].append({"law": "only-here", "objective": 0.0})
    res = inf.across_problems(t)
    assert "only-here" not in res["laws"]
    assert res["ranks"][0][:2] == [1.5, 1.5]
    with pytest.raises(ValueError):
        inf.across_problems({"p0": t["p0"]})


def test_the_shipped_benchmark_section_and_its_diagram(tmp_path, capsys):
    """On the shipped family benchmark (issue 39's reviewer: no significant ranking
    across its four problems): the command prints the section and draws the diagram."""
    from importlib import resources
    path = resources.files("ltsmc.paper") / "tuned" / "sliding-mode-family" / "benchmark.json"
    res = inf.across_problems(json.loads(path.read_text())["tunings"])
    assert len(res["problems"]) == 4 and len(res["laws"]) >= 18
    assert 0.0 <= res["friedman_p"] <= 1.0
    fig = tmp_path / "cd.png"
    assert inf.main([str(path), "--figure", str(fig)]) == 0
    out = capsys.readouterr().out
    assert "Friedman" in out and "Nemenyi" in out and "](cd.png)" in out
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_benchmark_report_carries_the_section(tmp_path):
    """``ltsmc tune`` of a suite writes the section, its diagram and its statistics (its
    writer's helper, on two problems of three laws; one problem alone has none)."""
    from ltsmc.tuning.suite import _across
    from ltsmc.util.document import Document
    doc = Document("b")
    res = _across(_tunings(np.array([[1.0, 2.0, 3.0], [2.0, 1.0, 3.0]])), doc, tmp_path)
    assert res["laws"] == ["law0", "law1", "law2"]
    assert "## Across the problems" in doc.markdown()
    assert (tmp_path / "critical-difference.png").is_file()
    assert _across(_tunings(np.array([[1.0, 2.0, 3.0]])), Document("c"), tmp_path) is None
