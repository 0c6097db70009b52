"""``ltsmc tune``: CMA-ES over each law's gains, one batch per generation, resumable."""

import sqlite3
import subprocess
import sys

import numpy as np
import pytest

from ltsmc.util.validation import ParameterError
from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
from ltsmc.tuning import load_tuning
from ltsmc.tuning.run import run_tuning

TUNE = """name = "t"
base = "base.toml"
[tune]
laws = ["smc", "ltsmc"]
budget = 12
population = 4
seeds = 2
eval_seeds = 3
seed = 1
[objective]
itae = 1.0
tv_per_s = 1e-3
[constraints]
overshoot_pct = 5.0
[space.smc]
lam = { low = 0.5, high = 50.0, log = true, per_joint = true }
K = { low = 1.0, high = 300.0, log = true }
switching = "sat"
[space.ltsmc]
lam = { low = 0.5, high = 50.0, log = true }
K = { low = 1.0, high = 300.0, log = true, per_joint = true }
switching = "sat"
"""


@pytest.fixture()
def tuning_dir(tmp_path):
    base = shipped_scenario_path("paper-smc-noise").read_text().replace(
        "duration = 10.0", "duration = 2.0")
    (tmp_path / "base.toml").write_text(base)
    (tmp_path / "t.toml").write_text(TUNE)
    return tmp_path


def test_tuning_writes_its_outputs_and_the_tuned_scenarios_run(tuning_dir):
    rep = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "out", quiet=True)
    out = tuning_dir / "out"
    for f in ("history.csv", "summary.md", "summary.html", "convergence.png", "pareto.png",
              "tuning.sqlite", "comparison.csv",
              "tuned/smc.toml", "tuned/ltsmc.toml"):
        assert (out / f).is_file(), f
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 12                     # every evaluation of both laws
    import csv
    pairs = list(csv.DictReader((out / "comparison.csv").open()))
    assert [(p["law_a"], p["law_b"]) for p in pairs] == [("smc", "ltsmc")]
    assert float(pairs[0]["ci_lo"]) <= float(pairs[0]["mean_diff"]) <= float(pairs[0]["ci_hi"])
    sc = load_scenario(out / "tuned" / "smc.toml")
    best = rep["best"]["smc"]["changes"]
    assert list(sc.controller.lam) == pytest.approx(best["controller.lam"])
    assert sc.run_metrics().rise_time.shape == (1, 3)
    # the best told value is the smallest stored for the law
    con = sqlite3.connect(out / "tuning.sqlite")
    told = [r[0] for r in con.execute("SELECT told FROM evals WHERE law='smc'")]
    assert rep["best"]["smc"]["objective"] == min(told)


def test_same_seed_same_result_and_resume_replays_without_recomputing(tuning_dir,
                                                                      monkeypatch):
    a = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "a", quiet=True)
    b = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "b", quiet=True)
    assert a["best"] == b["best"]
    # an interrupted run: drop the last generation of ltsmc, as a kill would leave it
    con = sqlite3.connect(tuning_dir / "b" / "tuning.sqlite")
    with con:
        con.execute("DELETE FROM evals WHERE law='ltsmc' AND gen=2")
    con.close()
    from ltsmc.tuning import scoring as R
    calls = []
    real = R._evaluate
    monkeypatch.setattr(R, "_evaluate", lambda *a, **k: calls.append(a[1]) or real(*a, **k))
    with pytest.raises(ParameterError, match="pass --resume"):
        run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "b", quiet=True)
    c = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "b", resume=True, quiet=True)
    assert c["best"] == a["best"]
    # only the missing generation and the two final evaluations were simulated
    assert calls == ["ltsmc", "smc", "ltsmc"]


@pytest.mark.parametrize("edit, msg", [
    (('laws = ["smc", "ltsmc"]', 'laws = ["smc", "pid"]'), "tune.laws: unknown law"),
    (("itae = 1.0", "itea = 1.0"), "objective.itea: unknown metric"),
    (('K = { low = 1.0, high = 300.0, log = true }', 'K = { low = 30.0, high = 3.0 }'),
     "space.smc.K: needs low < high"),
    (("budget = 12", "budget = 3"), "tune.budget: must hold at least one generation"),
    (("overshoot_pct = 5.0", "overshot = 5.0"), "constraints.overshot: unknown metric"),
])
def test_bad_tuning_files_name_the_key(tuning_dir, edit, msg):
    (tuning_dir / "t.toml").write_text(TUNE.replace(*edit))
    with pytest.raises(ParameterError, match=msg):
        load_tuning(tuning_dir / "t.toml")


def test_a_bad_torque_limit_in_the_base_is_named(tuning_dir):
    base = (tuning_dir / "base.toml").read_text() + "\n[actuator]\ntorque_limit = -3.0\n"
    (tuning_dir / "base.toml").write_text(base)
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "tune", str(tuning_dir / "t.toml"),
                          "--out", str(tuning_dir / "o")], capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip() == ("error: base.actuator.torque_limit: must be > 0 (got -3.0)")


def test_impossible_constraints_are_infeasible_not_a_crash(tuning_dir):
    (tuning_dir / "t.toml").write_text(TUNE.replace("overshoot_pct = 5.0",
                                                    "overshoot_pct = -1.0"))
    rep = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "o", quiet=True)
    assert not rep["best"]["smc"]["feasible"]
    summary = (tuning_dir / "o" / "summary.md").read_text()
    assert "| smc |" in summary and "| no | 12 of 12 (100 %) | 0 |" in summary
    assert "no (no feasible candidate)" in summary


@pytest.mark.slow
def test_paper_fair_reproduces_the_shipped_tuned_scenarios(tmp_path):
    """The shipped paper-fair-<law> scenarios are what `ltsmc tune paper-fair` finds with
    its seed (about 80 s on 2 cores: run with `python -m pytest -m slow`)."""
    rep = run_tuning("paper-fair", tmp_path / "pf", quiet=True)
    for law, best in rep["best"].items():
        shipped = load_scenario(shipped_scenario_path(f"paper-fair-{law}"))
        tuned = load_scenario(tmp_path / "pf" / "tuned" / f"{law}.toml")
        np.testing.assert_allclose(shipped.controller.gains_vector(),
                                   tuned.controller.gains_vector(), rtol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-fair-real", "paper-fair-real-quintic"])
def test_paper_fair_real_reproduces_what_ships(tmp_path, name):
    """The tuned scenarios and restarts shipped in ltsmc/paper/tuned/<name>/ are what
    `ltsmc tune <name>` finds with its seeds (24 and 10 min on 2 cores)."""
    import json

    from ltsmc.paper.report_real import tuned_dir
    from ltsmc.tuning.ship import stored_restarts
    run_tuning(name, tmp_path / "t", quiet=True)
    info = json.loads((tuned_dir(name) / "tuning.json").read_text())
    for folder, laws in info["weights"].items():
        again = stored_restarts(tmp_path / "t" / folder / "tuning.sqlite")
        for law, st in laws.items():
            assert [r["objective"] for r in again[law]["restarts"]] == pytest.approx(
                [r["objective"] for r in st["restarts"]], rel=1e-12)
            shipped = load_scenario(tuned_dir(name) / folder / f"{law}.toml")
            tuned = load_scenario(tmp_path / "t" / folder / "tuned" / f"{law}.toml")
            np.testing.assert_allclose(shipped.controller.gains_vector(),
                                       tuned.controller.gains_vector(), rtol=1e-12)


def test_a_law_of_your_own_is_tuned_beside_the_tuning_file(tmp_path):
    """examples/own_law/tune.toml's law type "integral_smc:IntegralSMC" resolves beside
    the file and its generation batches run (per-run gains through the n-joint loop)."""
    import shutil
    from pathlib import Path
    ex = Path(__file__).resolve().parents[1] / "examples" / "own_law"
    shutil.copy(ex / "integral_smc.py", tmp_path)
    text = (ex / "tune.toml").read_text().replace("budget = 64", "budget = 8").replace(
        "population = 16", "population = 4").replace("eval_seeds = 20", "eval_seeds = 2")
    text = text.replace('base = "paper-smc-noise"', 'base = "base.toml"')
    base = shipped_scenario_path("paper-smc-noise").read_text().replace(
        "duration = 10.0", "duration = 1.5")
    (tmp_path / "base.toml").write_text(base)
    (tmp_path / "tune.toml").write_text(text)
    rep = run_tuning(str(tmp_path / "tune.toml"), tmp_path / "out", quiet=True)
    assert set(rep["best"]) == {"smc", "integral-smc"}
    assert rep["best"]["integral-smc"]["changes"]["controller.type"] == \
        "integral_smc:IntegralSMC"


def test_a_dask_cluster_gives_the_same_tuning(tuning_dir):
    from dask.distributed import LocalCluster
    local = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "local", quiet=True)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        spread = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "dask", quiet=True,
                            scheduler=cluster.scheduler_address)
    assert spread["best"] == local["best"]


def test_sigkill_then_resume_ends_with_the_same_tuned_gains(tuning_dir):
    """A real kill: `ltsmc tune` is SIGKILLed once generations are stored; `--resume`
    loses nothing and ends where an uninterrupted run ends."""
    import os
    import signal
    import time
    text = TUNE.replace("budget = 12", "budget = 80")
    (tuning_dir / "t.toml").write_text(text)
    db = tuning_dir / "k" / "tuning.sqlite"
    proc = subprocess.Popen([sys.executable, "-m", "ltsmc.cli", "tune",
                             str(tuning_dir / "t.toml"), "--out", str(tuning_dir / "k"),
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stored = 0
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if db.is_file():
            try:
                with sqlite3.connect(db) as con:
                    stored = con.execute("SELECT COUNT(*) FROM evals").fetchone()[0]
            except sqlite3.OperationalError:
                stored = 0
            if stored >= 8:
                break
        time.sleep(0.02)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    with sqlite3.connect(db) as con:
        kept = con.execute("SELECT COUNT(*) FROM evals").fetchone()[0]
    assert 0 < kept < 2 * 80, "the kill must land mid-run"
    resumed = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "k", resume=True, quiet=True)
    whole = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "w", quiet=True)
    assert resumed["best"] == whole["best"]
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT COUNT(*) FROM evals").fetchone()[0] == 2 * 80


ARM_TUNE = """name = "arm"
base = "base.toml"
[tune]
laws = ["smc", "computed-torque"]
budget = 8
population = 4
seeds = 2
eval_seeds = 2
seed = 3
[objective]
itae = 1.0
[constraints]
overshoot_pct = 20.0
[space.smc]
lam = { low = 1.0, high = 30.0, log = true, per_joint = true }
K = { low = 1.0, high = 50.0, log = true, per_joint = true }
switching = "sat"
phi = 0.1
[space.computed-torque]
Kp = { low = 4.0, high = 400.0, log = true, per_joint = true }
Kv = { low = 1.0, high = 40.0, log = true }
"""


def test_tuning_on_a_generic_arm_under_its_torque_limits(tmp_path):
    """Tuning works on any arm: per-joint gains get one value per joint of the base arm
    (planar-2: 2), the candidates run under the base scenario's drives, every stored
    candidate is inside its bounds, and the tuned scenarios run with the limits on."""
    base = shipped_scenario_path("planar-2-smc").read_text().replace(
        "duration = 5.0", "duration = 2.0") + "\n[actuator]\ntorque_limit = [15.0, 6.0]\n"
    (tmp_path / "base.toml").write_text(base)
    (tmp_path / "arm.toml").write_text(ARM_TUNE)
    tu = load_tuning(tmp_path / "arm.toml")
    assert tu.dim("smc") == 4 and tu.dim("computed-torque") == 3
    rep = run_tuning(str(tmp_path / "arm.toml"), tmp_path / "out", quiet=True)
    sc = load_scenario(tmp_path / "out" / "tuned" / "smc.toml")
    assert len(sc.controller.lam) == 2 and sc.actuator.torque_limit == (15.0, 6.0)
    for law in ("smc", "computed-torque"):
        ch = rep["best"][law]["changes"]
        for p in tu.params[law]:
            v = np.atleast_1d(ch[f"controller.{p.key}"])
            assert v.size == p.width and np.all((v >= p.low) & (v <= p.high))
    tr = sc.run(runs=[0])
    assert np.all(np.abs(tr.tau) <= np.array([15.0, 6.0]))
    assert tr.metrics.rise_time.shape == (1, 2)


def test_the_panda_example_tuning_file_stays_valid():
    """examples/panda-fair (documented in docs/tuning.md with its measured results) parses
    against the current code: six laws, per-joint gains seven wide, the Panda's drives."""
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "examples" / "panda-fair" / "tune.toml"
    tu = load_tuning(path)
    assert tu.base.plant.n == 7
    assert tu.base.actuator.torque_limit == (87.0,) * 4 + (12.0,) * 3
    assert tu.base.actuator.speed_limit == (2.175,) * 4 + (2.61,) * 3
    assert tu.base.actuator.rate_limit == (1000.0,) * 7
    assert tu.restarts == 3
    assert {law: tu.dim(law) for law in tu.laws} == {        # K_D in the SMC family's
        "smc-sat": 22, "smc-sign": 21, "ltsmc": 22, "super-twisting": 21,
        "adaptive-smc": 10, "computed-torque": 14}


@pytest.mark.parametrize("tuning", ["examples/panda-fair/tune.toml",
                                    "src/ltsmc/tuning/shipped/paper-fair-real.toml"])
def test_a_candidates_controller_is_the_one_its_whole_scenario_builds(tuning):
    """A generation builds its first candidate's whole scenario and only the controller of
    the others (``Scenario.controller_with``): the same law, fields and gains, to the bit,
    as each candidate's own ``replace``; a change outside ``controller.*`` is refused."""
    import cmaes
    from pathlib import Path
    tu = load_tuning(Path(__file__).resolve().parents[1] / tuning)
    for law in tu.laws:
        opt = cmaes.CMA(mean=np.full(tu.dim(law), 0.5), sigma=0.3, seed=3,
                        bounds=np.tile([0.0, 1.0], (tu.dim(law), 1)), population_size=4)
        changes = [tu.decode(law, opt.ask()) for _ in range(4)]
        first = tu.base.replace(changes[0])
        for ch in changes[1:]:
            whole, alone = tu.base.replace(ch).controller, first.controller_with(ch)
            assert type(whole) is type(alone) and repr(whole) == repr(alone), law
            np.testing.assert_array_equal(whole.gains_vector(), alone.gains_vector())
        assert not np.array_equal(first.controller.gains_vector(),
                                  first.controller_with(changes[1]).gains_vector())
    with pytest.raises(ParameterError, match="simulation.duration"):
        tu.base.controller_with({"simulation.duration": 1.0})


def test_the_candidates_summaries_are_the_means_over_their_seeds():
    """``_score`` takes every candidate's mean of each metric over its seeds in one call
    per metric; it equals the mean taken candidate by candidate, NaNs (a diverged run, a
    joint that never settles) left out and an all-NaN candidate NaN."""
    import json
    import warnings
    from types import SimpleNamespace

    from ltsmc.records.metrics import METRIC_FIELDS
    from ltsmc.tuning.scoring import _score
    rng = np.random.default_rng(0)
    pop, seeds, n = 5, 3, 4
    m = {}
    for name in METRIC_FIELDS:
        a = rng.standard_normal((pop * seeds, n)) * 10.0 ** rng.uniform(-6, 6, (pop * seeds, n))
        a[rng.random(a.shape) < 0.2] = np.nan
        a[3:6] = np.nan                                  # candidate 1: every run diverged
        m[name] = a
    tu = SimpleNamespace(seeds=seeds, objective={"itae": 1.0}, constraints={})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        one_by_one = [{name: np.nanmean(m[name][c * seeds:(c + 1) * seeds], axis=0).tolist()
                       for name in METRIC_FIELDS} for c in range(pop)]
    summaries = _score(tu, SimpleNamespace(**m), pop)[3]
    assert json.dumps(summaries) == json.dumps(one_by_one)    # NaN == NaN, bit for bit
    assert all(np.isnan(v) for v in summaries[1]["itae"])


@pytest.mark.parametrize("arm_name", ["puma560", "planar-2"])
@pytest.mark.parametrize("law", ["smc", "ltsmc", "computed-torque", "super-twisting",
                                 "adaptive-smc"])
def test_a_batch_of_candidates_equals_each_candidate_alone(law, arm_name):
    """What a tuning generation relies on: candidates with different gains run as one batch
    (``gains``, one row per run) give each candidate's own metrics, bit for bit, for every
    shipped law, including a law whose memory starts from a gain (adaptive SMC's K0)."""
    from dataclasses import replace

    from ltsmc import arms, simulate_metrics
    from ltsmc.plant.disturbances import BandLimitedWhiteNoise
    from ltsmc.scenarios.scenario import CONTROLLERS
    from ltsmc.records.metrics import METRIC_FIELDS
    from ltsmc.plant.references import Step
    cls = CONTROLLERS[law]
    if arm_name == "puma560":
        a, ref = cls(), Step(final=(0.5, 0.5, 0.5), time=0.2)
    else:
        a, ref = cls(model=arms.load("planar-2")), Step(final=(1.0, 0.5), time=0.2, joints=2)
    b = replace(a, **{name: tuple(1.3 * np.asarray(getattr(a, name)))
                      for name, width in cls.gains if width == "n"})
    assert not np.array_equal(a.gains_vector(), b.gains_vector())
    kw = dict(reference=ref, disturbance=BandLimitedWhiteNoise(rms=0.5), duration=1.5,
              raise_on_failure=False)
    both = simulate_metrics(a, runs=[2, 2], gains=np.stack([a.gains_vector(),
                                                            b.gains_vector()]), **kw)
    alone = simulate_metrics(b, runs=[2], **kw)
    assert np.isfinite(alone.itae).all() and np.isfinite(alone.overshoot_pct).all()
    if law in ("smc", "adaptive-smc"):          # boundary-layer laws: a reaching time
        assert np.isfinite(alone.reaching_time).any()
    for f in METRIC_FIELDS:
        np.testing.assert_array_equal(getattr(both, f)[1:], getattr(alone, f), err_msg=f)
    if law in ("adaptive-smc", "smc") and arm_name == "puma560":   # the reference
        # engine's metric path too (on an arm both engines take metrics from the samples),
        # over the step's first 0.4 s (the numpy loop takes 10 ms a sample)
        kw = {**kw, "duration": 0.6}
        ref = simulate_metrics(a, runs=[2, 2], gains=np.stack([a.gains_vector(),
                                                               b.gains_vector()]),
                               engine_name="reference", **kw)
        ref_alone = simulate_metrics(b, runs=[2], engine_name="reference", **kw)
        for f in METRIC_FIELDS:
            np.testing.assert_array_equal(getattr(ref, f)[1:], getattr(ref_alone, f),
                                          err_msg=f)


def test_laws_tuned_side_by_side_give_the_one_by_one_result(tuning_dir, monkeypatch):
    """The laws of a tuning run on one thread each (a generation is one block of lanes,
    one thread's work): the stored evaluations are those of tuning them one after the
    other, bit for bit."""
    import os
    two = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "two", quiet=True)
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    one = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "one", quiet=True)
    assert two["best"] == one["best"]
    rows = [list(sqlite3.connect(tuning_dir / d / "tuning.sqlite").execute(
        "SELECT law, gen, idx, x, told, metrics FROM evals ORDER BY law, gen, idx"))
        for d in ("two", "one")]
    assert rows[0] == rows[1] and len(rows[0]) == 24


def test_restarts_keep_the_best_and_show_their_spread(tuning_dir):
    """R independent CMA-ES runs per law, each its own seed: restart 0 is the tuning
    without restarts (bit for bit), the kept law is the best restart, and the summary
    shows every restart's best, their spread and a convergence verdict."""
    one = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "one", quiet=True)
    (tuning_dir / "t3.toml").write_text(TUNE.replace("seed = 1\n", "seed = 1\nrestarts = 3\n"))
    three = run_tuning(str(tuning_dir / "t3.toml"), tuning_dir / "three", quiet=True)
    q = "SELECT law, gen, idx, x, told FROM evals {} ORDER BY law, gen, idx"
    rows_one = list(sqlite3.connect(tuning_dir / "one" / "tuning.sqlite").execute(q.format("")))
    con = sqlite3.connect(tuning_dir / "three" / "tuning.sqlite")
    assert list(con.execute(q.format("WHERE restart = 0"))) == rows_one
    assert con.execute("SELECT COUNT(*) FROM evals").fetchone()[0] == 3 * len(rows_one)
    for law in ("smc", "ltsmc"):
        objs = [r["objective"] for r in three["restarts"][law]]
        assert len(objs) == 3 and len(set(objs)) == 3          # the seeds differ
        assert objs[0] == one["best"][law]["objective"]
        assert three["best"][law]["objective"] == min(objs)
        assert three["best"][law]["restart"] == objs.index(min(objs))
    summary = (tuning_dir / "three" / "summary.md").read_text()
    objs = [r["objective"] for r in three["restarts"]["smc"]]
    assert " / ".join(f"{o:.4g}" for o in objs) in summary
    assert f"{max(objs) - min(objs):.4g}" in summary
    assert "Search spaces" in summary and "| smc | lam | [0.5, 50] log, per joint (3) |" \
        in summary
    assert "Tuned gains" in summary


def test_the_convergence_verdict_reads_the_last_quarter():
    from ltsmc.tuning.scoring import PENALTY, convergence
    flat = convergence([5.0, 4.0, 3.0, 3.0, 3.0, 2.995, 2.99, 2.99])
    assert flat["converged"] and flat["window"] == 2
    assert flat["improvement"] == pytest.approx((2.995 - 2.99) / 2.99)
    falling = convergence([8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0])
    assert not falling["converged"] and falling["improvement"] == pytest.approx(2.0)
    assert not convergence([PENALTY + 1] * 8)["feasible"]
    late = convergence([PENALTY + 1] * 7 + [1.0])
    assert not late["converged"] and late["feasible"]


def test_ltsmc_is_reported_as_smc_when_alpha_never_leaves_a_bound():
    from ltsmc.controllers import LTSMC
    ctrl = LTSMC(lam=[2.0, 3.0, 4.0], alpha_bounds=[0.5, 1.0])
    at_hi = np.ones((4, 100, 3))
    d = ctrl.disguised_as({"alpha": at_hi})
    assert d["changes"]["controller.type"] == "smc"
    assert d["changes"]["controller.lam"] == [2.0, 3.0, 4.0]
    assert d["changes"]["controller.switching"] == "sign" and d["share"] == [1.0] * 3
    at_lo = np.full((4, 100, 3), 0.5)
    assert ctrl.disguised_as({"alpha": at_lo})["changes"]["controller.lam"] == [1.0, 1.5, 2.0]
    mixed = at_hi.copy()
    mixed[:, :5, 1] = 0.7                         # 5 % of joint 2's samples: alpha moves
    assert ctrl.disguised_as({"alpha": mixed}) is None
    assert LTSMC.DISGUISE_SHARE == 0.99


def test_a_tuned_ltsmc_in_disguise_is_named_with_the_evidence(tuning_dir):
    """K_alpha tuned high holds alpha at 1 after the step: the summary says which law it
    is, and that law run on the same evaluation runs scores the same (paired)."""
    (tuning_dir / "t.toml").write_text(TUNE.replace(
        '[space.ltsmc]\nlam = { low = 0.5, high = 50.0, log = true }',
        '[space.ltsmc]\nK_alpha = { low = 20.0, high = 40.0, log = true }\n'
        'lam = { low = 0.5, high = 50.0, log = true }'))
    rep = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "d", quiet=True)
    dz = rep["disguised"]["ltsmc"]
    assert dz["changes"]["controller.type"] == "smc" and min(dz["share"]) >= 0.99
    p = dz["paired"]
    assert abs(p["mean_diff"]) < 0.01 * rep["best"]["ltsmc"]["objective"]
    summary = (tuning_dir / "d" / "summary.md").read_text()
    assert "**ltsmc is another law in disguise.**" in summary
    assert "smc" not in rep["disguised"]


def test_a_weight_sweep_tunes_again_at_each_weight(tuning_dir):
    """[tune] sweep: one complete tuning per weight in its own folder (the one at a
    weight equals a tuning written with that weight), and a summary across them."""
    (tuning_dir / "s.toml").write_text(TUNE.replace(
        "seed = 1\n", "seed = 1\nsweep = { tv_per_s = [0.0, 1e-3] }\n"))
    rep = run_tuning(str(tuning_dir / "s.toml"), tuning_dir / "s", quiet=True)
    assert set(rep["sweep"]) == {0.0, 1e-3}
    for w in (0.0, 1e-3):
        assert (tuning_dir / "s" / f"tv_per_s-{w:g}" / "summary.md").is_file()
    single = run_tuning(str(tuning_dir / "t.toml"), tuning_dir / "t", quiet=True)
    assert rep["sweep"][1e-3]["best"] == single["best"]           # TUNE's weight is 1e-3
    assert rep["sweep"][0.0]["best"] != single["best"]
    text = (tuning_dir / "s" / "summary.md").read_text()
    assert "Best law at each weight" in text and "hf_power" in text
    assert (tuning_dir / "s" / "sweep.png").is_file()
    import csv
    rows = list(csv.DictReader((tuning_dir / "s" / "sweep.csv").open()))
    assert len(rows) == 4 and {r["law"] for r in rows} == {"smc", "ltsmc"}


@pytest.mark.parametrize("sweep, msg", [
    ("{ tv_per_s = [1e-3] }", "tune.sweep.tv_per_s: must be a list of at least two"),
    ("{ tv = [0.0, 1e-3] }", "tune.sweep.tv: unknown metric"),
    ("{ tv_per_s = [0.0, -1.0] }", "tune.sweep.tv_per_s"),
    ("{ tv_per_s = [0.0, 1e-3], itae = [1.0, 2.0] }", "tune.sweep: must be a table of one"),
])
def test_a_bad_sweep_names_the_key(tuning_dir, sweep, msg):
    (tuning_dir / "s.toml").write_text(TUNE.replace("seed = 1\n", f"seed = 1\nsweep = {sweep}\n"))
    with pytest.raises(ParameterError, match=msg.replace("[", r"\[")):
        load_tuning(tuning_dir / "s.toml")


def _member(name, laws):
    return f"""name = "{name}"
base = "base.toml"
[tune]
laws = {laws!r}
budget = 8
population = 4
seeds = 2
eval_seeds = 4
seed = 2
restarts = 2
[objective]
itae = 1.0
tv_per_s = 1e-4
""".replace("'", '"')


def test_a_suite_runs_its_tunings_and_ranks_the_laws_of_each(tuning_dir):
    """A benchmark (``[suite] tunings``) runs each member as ``ltsmc tune`` would, in its own
    folder, with the laws' declared spaces, and writes one leaderboard per member: the laws
    ranked by their mean objective on the evaluation runs, each paired against the best."""
    from ltsmc.cli import main
    from ltsmc.tuning.suite import run_suite
    (tuning_dir / "a.toml").write_text(_member("a", ["smc", "twisting"]))
    (tuning_dir / "b.toml").write_text(_member("b", ["dob-smc", "fuzzy-smc"]))
    (tuning_dir / "s.toml").write_text('name = "s"\n[suite]\ntunings = ["a.toml", "b.toml"]\n')
    rep = run_suite(tuning_dir / "s.toml", tuning_dir / "out", quiet=True)
    for member, laws in (("a", {"smc", "twisting"}), ("b", {"dob-smc", "fuzzy-smc"})):
        assert (tuning_dir / "out" / member / "summary.md").is_file()
        rows = rep["leaderboards"][member]
        assert {r["law"] for r in rows} == laws
        assert rows[0]["objective"] <= rows[1]["objective"] and rows[0]["vs_best"] is None
        vs = rows[1]["vs_best"]
        assert vs["ci_lo"] <= vs["mean_diff"] <= vs["ci_hi"]
        assert rows[1]["indistinguishable"] == (vs["ci_lo"] <= 0 <= vs["ci_hi"])
        assert rows[0]["ci_lo"] <= rows[0]["objective"] <= rows[0]["ci_hi"]
    md = (tuning_dir / "out" / "benchmark.md").read_text()
    assert "## a (base" in md and "vs best" in md and "a-fronts.png" in md
    assert len((tuning_dir / "out" / "leaderboard.csv").read_text().splitlines()) == 5
    # the command: the same suite again resumes from the stores and prints each leader
    assert main(["tune", str(tuning_dir / "s.toml"), "--out", str(tuning_dir / "out"),
                 "--resume", "--quiet"]) == 0


def test_a_bad_suite_names_the_key(tuning_dir):
    from ltsmc.tuning.suite import load_suite
    (tuning_dir / "s.toml").write_text('name = "s"\n[suite]\ntunings = []\n')
    with pytest.raises(ParameterError, match="suite.tunings"):
        load_suite(tuning_dir / "s.toml")
    (tuning_dir / "s.toml").write_text('name = "s"\n[suite]\ntunings = ["nope.toml"]\n')
    with pytest.raises(ParameterError, match="suite.tunings: no such tuning"):
        load_suite(tuning_dir / "s.toml")


@pytest.mark.slow
def test_the_sliding_mode_family_benchmark_reproduces_what_ships(tmp_path):
    """`ltsmc tune sliding-mode-family` ranks the laws of each member as the shipped
    leaderboards (ltsmc/paper/tuned/sliding-mode-family/benchmark.json, the numbers of
    docs/benchmark.md) say, with the same objectives on the evaluation runs."""
    import json

    from ltsmc.paper.report_real import tuned_dir
    from ltsmc.tuning.suite import run_suite
    shipped = json.loads((tuned_dir("sliding-mode-family") / "benchmark.json").read_text())
    rep = run_suite("sliding-mode-family", tmp_path / "b", quiet=True)
    assert set(rep["leaderboards"]) == set(shipped["tunings"])
    for name, rows in rep["leaderboards"].items():
        want = shipped["tunings"][name]["leaderboard"]
        assert [r["law"] for r in rows] == [r["law"] for r in want]
        assert [r["objective"] for r in rows] == pytest.approx(
            [r["objective"] for r in want], rel=1e-9)
