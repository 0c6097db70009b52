"""Studies: kill and resume, executors agree, validation, statistics, retries."""

import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ltsmc.cli import main
from ltsmc.studies import describe, paired, run_study
from ltsmc.studies import execute as ex
from ltsmc.studies.store import METRIC_COLUMNS, Store
from ltsmc.util.validation import ParameterError

SMALL = """
name = "small"
base = "paper-smc-noise"
seeds = {seeds}
chunk = {chunk}
[set]
"simulation.duration" = {duration}
[grid]
"controller.type" = ["smc", "ltsmc"]
"uncertainty.type" = ["none", "tolerance"]
"""


def _write(tmp_path: Path, seeds=6, chunk=2, duration=1.5, name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text(SMALL.format(seeds=seeds, chunk=chunk, duration=duration))
    return p


def _results(out: Path) -> list[tuple]:
    """Every stored row without its timing, in a fixed order."""
    con = sqlite3.connect(out / "study.sqlite")
    cols = ["cell", "run", "params", "seed", "status", *METRIC_COLUMNS]
    rows = con.execute(f"SELECT {', '.join(cols)} FROM runs ORDER BY cell, run").fetchall()
    con.close()
    return rows


def test_one_and_two_workers_and_dask_give_identical_results(tmp_path):
    study = _write(tmp_path)
    r1 = run_study(str(study), tmp_path / "w1", workers=1, quiet=True, figures=False)
    r2 = run_study(str(study), tmp_path / "w2", workers=2, quiet=True, figures=False)
    assert r1["runs_stored"] == r2["runs_stored"] == 24
    a, b = _results(tmp_path / "w1"), _results(tmp_path / "w2")
    assert a == b and len(a) == 24
    # figures=False: the summary's tables without its figures (test_summary_and_exports
    # draws them)
    assert not (tmp_path / "w1" / "figures").exists()
    assert "## Figures" not in (tmp_path / "w1" / "summary.md").read_text()
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        run_study(str(study), tmp_path / "dask", scheduler=cluster.scheduler_address,
                  quiet=True, figures=False)
    assert _results(tmp_path / "dask") == a
    # the uncertain cells really use other plants, and pairs share the same noise
    assert {r[4] for r in a} == {"ok"}
    by_cell = {}
    for r in a:
        by_cell.setdefault(r[0], []).append(r)
    assert by_cell[0][0][5:] != by_cell[1][0][5:]


def test_the_default_chunk_is_the_engines_block():
    """A block of the engine costs the same however few of its lanes hold runs, so a study
    without a chunk runs its tasks a block each, the last one holding the rest."""
    from ltsmc.engine.blocks import LANES
    from ltsmc.studies.spec import parse_study
    study = parse_study({"name": "d", "base": "paper-smc-noise", "seeds": 130})
    assert study.chunk == LANES
    assert [len(r) for c, r in study.tasks() if c == 0] == [LANES, LANES, 130 - 2 * LANES]


def test_killed_study_resumes_without_losing_or_duplicating_runs(tmp_path):
    # 4 cells x 40 seeds in tasks of 2 runs: killed after 20 runs, 70 tasks are left
    study = _write(tmp_path, seeds=40, chunk=2, duration=0.4)   # ends before the step at 1 s
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "ltsmc.cli", "study", str(study), "--out",
                             str(killed), "--quiet", "--no-figures"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    db = killed / "study.sqlite"
    deadline = time.time() + 120
    n = 0
    while time.time() < deadline and proc.poll() is None:
        if db.exists():
            try:
                con = sqlite3.connect(db, timeout=0.1)
                n = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
                con.close()
            except sqlite3.OperationalError:
                n = 0
            if n >= 20:
                break
        time.sleep(0.01)
    assert proc.poll() is None, "the study finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = _results(killed)
    assert 20 <= len(partial) < 160
    assert len(partial) % 2 == 0  # whole chunks only: a chunk is one transaction
    # without --resume the store refuses to mix; with it, the study completes
    assert main(["study", str(study), "--out", str(killed), "--quiet"]) == 2
    rep = run_study(str(study), killed, resume=True, quiet=True, figures=False)
    assert rep["skipped_runs"] == len(partial)
    full = tmp_path / "full"
    run_study(str(study), full, quiet=True, figures=False)
    resumed, reference = _results(killed), _results(full)
    assert len(resumed) == 160 and len({(r[0], r[1]) for r in resumed}) == 160
    assert resumed == reference  # bit-identical metrics


def test_a_failing_task_is_retried_and_a_persistent_failure_is_reported(tmp_path, monkeypatch):
    study = _write(tmp_path, seeds=4, chunk=2, duration=1.0)
    real = ex.run_task
    calls = {"n": 0}

    def flaky(table, cell, runs, threads=1):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("worker lost")
        return real(table, cell, runs, threads)

    monkeypatch.setattr(ex, "run_task", flaky)
    rep = run_study(str(study), tmp_path / "flaky", quiet=True, figures=False)
    assert rep["retried"] == 1 and rep["failed_runs"] == 0 and rep["runs_stored"] == 16

    def broken(table, cell, runs, threads=1):
        if cell == 3:
            raise RuntimeError("always fails")
        return real(table, cell, runs, threads)

    monkeypatch.setattr(ex, "run_task", broken)
    rep = run_study(str(study), tmp_path / "broken", quiet=True, figures=False)
    assert rep["failed_runs"] == 4
    store = Store(tmp_path / "broken" / "study.sqlite")
    failed = [r for r in store.rows() if r["status"] == "failed"]
    assert len(failed) == 4 and all("always fails" in r["error"] for r in failed)
    assert any(e[1] == "failed" for e in store.events())
    store.close()
    assert "failed" in (tmp_path / "broken" / "summary.md").read_text()


def test_summary_and_exports(tmp_path):
    study = _write(tmp_path)
    run_study(str(study), tmp_path / "o", quiet=True)
    md = (tmp_path / "o" / "summary.md").read_text()
    assert "Paired comparison: LTSMC − SMC" in md and "Robustness" in md and "## Answer" in md
    html = (tmp_path / "o" / "summary.html").read_text()
    assert html.count("data:image/png;base64,") >= 3
    csv_text = (tmp_path / "o" / "runs.csv").read_text().splitlines()
    assert len(csv_text) == 25 and "rms_ss_j1" in csv_text[0]
    assert (tmp_path / "o" / "cells.csv").exists()


BAD = [
    ('name = "x"\nbase = "paper-smc"\nseeds = 0\n', "seeds: must be an integer >= 1"),
    ('name = "x"\nbase = "paper-smc"\nchunk = 1.5\n', "chunk"),
    ('name = "x"\nbase = "nope"\n', "scenario"),
    ('name = "x"\nbase = "paper-smc"\ncolour = 1\n', "study.colour: unknown key"),
    ('name = "x"\nbase = "paper-smc"\n[grid]\n"controller.K" = 5\n', 'grid."controller.K": must be a non-empty list'),
    ('name = "x"\nbase = "paper-smc"\n[grid]\n"controller.K" = []\n', 'grid."controller.K"'),
    ('name = "x"\nbase = "paper-smc"\n[grid]\n"controller.K" = [1, -2]\n', 'grid."controller.K": must be > 0'),
    ('name = "x"\nbase = "paper-smc"\n[grid]\n"controller.type" = ["smc", "pid"]\n', 'grid."controller.type"'),
    ('name = "x"\nbase = "paper-smc"\n[grid]\n"controller.K_alpha" = [0.5]\n', 'grid."controller.K_alpha": unknown key'),
    ('name = "x"\nbase = "paper-smc"\n[grid]\n"controller.K" = [1, 1]\n', "must not repeat"),
    ('name = "x"\nbase = "paper-smc"\n[set]\n"simulation.substeps" = 0\n', 'set."simulation.substeps"'),
    ('base = "paper-smc"\n', "name"),
]


@pytest.mark.parametrize("text, expected", BAD, ids=[b[1].split(":")[0].replace('"', "") for b in BAD])
def test_bad_study_files_exit_2_naming_the_key(tmp_path, capsys, text, expected):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    assert main(["study", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and expected in err


def test_changed_study_definition_is_refused_on_resume(tmp_path):
    a = _write(tmp_path, seeds=2, chunk=2, duration=1.0, name="a.toml")
    run_study(str(a), tmp_path / "o", quiet=True, figures=False)
    b = _write(tmp_path, seeds=2, chunk=2, duration=1.5, name="b.toml")
    b.write_text(b.read_text().replace('name = "small"', 'name = "small"'))
    with pytest.raises(ParameterError, match="different study"):
        run_study(str(b), tmp_path / "o", resume=True, quiet=True, figures=False)


def test_confidence_interval_coverage_on_synthetic_data():
    rng = np.random.default_rng(2024)
    mu, n, reps = 3.0, 20, 2000
    hits = 0
    for _ in range(reps):
        d = describe(rng.normal(mu, 2.0, n))
        hits += d["ci_lo"] <= mu <= d["ci_hi"]
    cover = hits / reps
    se = np.sqrt(0.95 * 0.05 / reps)
    assert abs(cover - 0.95) < 4 * se, cover
    d = describe([1.0, 2.0, np.nan, 3.0])
    assert d["n"] == 3 and d["mean"] == 2.0 and d["median"] == 2.0 and d["std"] == 1.0


def test_paired_comparison_detects_a_known_shift_only():
    rng = np.random.default_rng(7)
    a = rng.normal(0, 1, 200)
    noise = rng.normal(0, 0.1, 200)
    shifted = paired(a, a - 0.05 + noise)
    assert shifted["ci_hi"] < 0 and shifted["p_wilcoxon"] < 1e-3 and shifted["frac_b_lower"] > 0.6
    same = paired(a, a + noise)
    assert same["ci_lo"] < 0 < same["ci_hi"] and same["p_wilcoxon"] > 0.01


def test_shipped_study_parses_with_its_four_cells():
    from ltsmc.studies.spec import load_study, resolve_study_arg
    s = load_study(resolve_study_arg("paper-robustness"))
    assert s.seeds == 200 and len(s.cells) == 4 and s.n_runs == 800
    kinds = {(c.params["controller.type"], c.params["uncertainty.type"]) for c in s.cells}
    assert kinds == {("smc", "none"), ("smc", "tolerance"), ("ltsmc", "none"),
                     ("ltsmc", "tolerance")}
    assert s.cells[2].scenario.controller.switching == "sign"
    assert s.cells[0].scenario.disturbance.rms == 2.0
    assert json.loads(json.dumps(s.table)) == s.table


def test_every_shipped_study_parses():
    from ltsmc.studies import shipped_studies
    from ltsmc.studies.spec import load_study, resolve_study_arg
    names = shipped_studies()
    assert {"paper-robustness", "same-switching"} <= set(names)
    for name in names:
        s = load_study(resolve_study_arg(name))
        assert s.n_runs == s.seeds * len(s.cells) > 0
    ss = load_study(resolve_study_arg("same-switching"))
    assert {(c.scenario.controller.__class__.__name__, c.scenario.controller.switching)
            for c in ss.cells} == {("SMC", "sign"), ("SMC", "sat"), ("LTSMC", "sign"),
                                   ("LTSMC", "sat")}


def test_numeric_grid_axis_gets_a_curve_and_payload_is_a_valid_axis(tmp_path):
    p = tmp_path / "payload.toml"
    p.write_text('name = "pl"\nbase = "paper-smc-noise"\nseeds = 3\nchunk = 3\n'
                 '[set]\n"simulation.duration" = 1.0\n'
                 '[grid]\n"controller.type" = ["smc", "ltsmc"]\n"uncertainty.payload" = [0.0, 2.0]\n')
    rep = run_study(str(p), tmp_path / "o", quiet=True)
    assert rep["runs_stored"] == 12
    assert (tmp_path / "o" / "figures" / "curve_uncertainty_payload.png").exists()
    rows = _results(tmp_path / "o")
    light, heavy = [r for r in rows if r[0] == 0], [r for r in rows if r[0] == 1]
    assert light[0][5:] != heavy[0][5:]  # the payload changes the response


@pytest.mark.parametrize("sig, workers", [(signal.SIGINT, 2), (signal.SIGTERM, 1)])
def test_interrupt_stops_cleanly_and_says_how_to_resume(tmp_path, sig, workers):
    # 4 cells x 50 seeds in tasks of 2 runs: interrupted after 10 runs, 95 tasks are left
    study = _write(tmp_path, seeds=50, chunk=2, duration=0.4)   # ends before the step at 1 s
    out = tmp_path / "stopped"
    # the study gets SIGINT's default disposition: started from a background job (`cmd &`
    # in a non-interactive shell, as a CI script may be), it would inherit SIGINT ignored,
    # Python would then install no KeyboardInterrupt handler, and Ctrl-C could not reach it
    proc = subprocess.Popen([sys.executable, "-m", "ltsmc.cli", "study", str(study), "--out",
                             str(out), "--quiet", "--no-figures", "--workers", str(workers)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    db = out / "study.sqlite"
    # wait for stored runs, not for a time: on a loaded machine the workers' first kernel
    # load (or compile) can take minutes; the deadline only guards against a hang
    deadline = time.time() + 900
    n = 0
    while time.time() < deadline and proc.poll() is None:
        try:
            con = sqlite3.connect(db, timeout=0.1)
            n = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            con.close()
            if n >= 10:
                break
        except sqlite3.OperationalError:
            pass
        time.sleep(0.02)
    assert proc.poll() is None, "the study finished before it could be interrupted"
    assert n >= 10, "no run was stored within 15 minutes"
    os.killpg(proc.pid, sig)   # the whole process group, as a terminal's Ctrl-C does
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert re.search(r"interrupted: \d+ of 200 runs stored in .*study.sqlite; continue with: "
                     r"ltsmc study .* --resume", lines[0]), lines[0]
    stored = int(re.search(r"interrupted: (\d+)", lines[0]).group(1))
    assert stored == len(_results(out)) > 0
    import shlex
    cmd = shlex.split(lines[0].split("continue with: ")[1])
    assert cmd[0] == "ltsmc" and main([*cmd[1:], "--quiet"]) == 0
    assert len(_results(out)) == 200


def test_study_messages_name_the_users_keys_and_files(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nbase = "paper-smc"\n[grid]\n"controller.typo" = [1, 2]\n')
    assert main(["study", str(bad)]) == 2
    assert capsys.readouterr().err.startswith('error: grid."controller.typo": unknown key')
    bad.write_text('name = "x"\nbase = "paper-smx"\n')
    assert main(["study", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: base: no shipped scenario of that name") and "'paper-smx'" in err
    bad.write_text('name = "x"\nbase = "sub/missing.toml"\n')
    assert main(["study", str(bad)]) == 2
    assert str(tmp_path / "sub" / "missing.toml") in capsys.readouterr().err


def test_summary_shows_the_base_apart_from_the_grid(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text('name = "g"\nbase = "paper-smc-noise"\nseeds = 2\nchunk = 2\n'
                 '[set]\n"simulation.duration" = 1.5\n'
                 '[grid]\n"disturbance.rms" = [1.0, 3.0]\n')
    run_study(str(p), tmp_path / "o", quiet=True, figures=False)
    md = (tmp_path / "o" / "summary.md").read_text()
    assert '"rms": 2.0' in md and 'disturbance.rms = [1.0, 3.0]' in md


def test_resume_refuses_results_of_other_code(tmp_path):
    """The store records the code version (package version + source hash): resuming under
    other code would mix results, so it is refused; the same code resumes."""
    from ltsmc.util.codeversion import code_version
    from ltsmc.studies.store import Store
    store = Store(tmp_path / "s.sqlite")
    store.bind("x", "d1", {}, resume=False, code="0.1.0+aaaa")
    store.write([{"study": "x", "cell": 0, "params": "{}", "run": 0, "seed": 0,
                  "status": "ok", "error": None, "wall_s": 0.1}])
    with pytest.raises(ParameterError, match=r"computed by other code \(ltsmc 0.1.0\+aaaa; "
                       r"this is 0.1.0\+bbbb\)"):
        store.bind("x", "d1", {}, resume=True, code="0.1.0+bbbb")
    store.bind("x", "d1", {}, resume=True, code="0.1.0+aaaa")
    assert code_version().startswith("0.") and "+" in code_version()


def test_a_study_of_any_laws_compares_every_pair(tmp_path):
    """A grid over three laws (none of them LTSMC) gets the paired comparison and the
    degradation under uncertainty for each of the three pairs (the user had computed
    them by hand from runs.csv)."""
    (tmp_path / "s.toml").write_text(
        'name = "three"\nbase = "paper-smc-noise"\nseeds = 4\nchunk = 4\n[set]\n'
        '"simulation.duration" = 1.5\n[grid]\n'
        '"controller.type" = ["smc", "computed-torque", "super-twisting"]\n'
        '"uncertainty.type" = ["none", "tolerance"]\n')
    run_study(str(tmp_path / "s.toml"), tmp_path / "out", quiet=True, figures=False)
    md = (tmp_path / "out" / "summary.md").read_text()
    for b, a in (("computed-torque", "SMC"), ("super-twisting", "SMC"),
                 ("super-twisting", "computed-torque")):
        assert f"## Paired comparison: {b} − {a} on the same seeds" in md
        assert f"| uncertainty | joint | {a} degradation | {b} degradation | {b} − {a} | p |" \
            in md
        assert f"{b}'s settled RMS error is" in md


def _own_law_study(tmp_path, name: str, seeds: int, duration: float, grid: str) -> dict:
    """A study beside a copy of examples/own_law's law module, whose ``[grid]`` is
    ``grid``, run on two spawned workers."""
    import shutil
    ex_dir = Path(__file__).resolve().parents[1] / "examples" / "own_law"
    shutil.copy(ex_dir / "integral_smc.py", tmp_path)
    (tmp_path / "study.toml").write_text(
        f'name = "{name}"\nbase = "paper-smc-noise"\nseeds = {seeds}\nchunk = 2\n[set]\n'
        f'"simulation.duration" = {duration}\n[grid]\n{grid}\n')
    return run_study(str(tmp_path / "study.toml"), tmp_path / "out", workers=2, quiet=True,
                     figures=False)


def test_a_study_compares_your_own_law_with_a_shipped_one_on_two_workers(tmp_path):
    """The law module lies beside the study file, not on the workers' path: the grid names
    it by its module, the study's table by its file, so spawned workers import it and
    every run is stored (before: every run failed, BrokenProcessPool); the summary has
    the paired comparison of the two laws."""
    rep = _own_law_study(tmp_path, "own-vs-smc", 4, 1.0,
                         '"controller.type" = ["smc", "integral_smc:IntegralSMC"]')
    assert rep["runs_stored"] == 8 and {r[4] for r in _results(tmp_path / "out")} == {"ok"}
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "## Paired comparison: IntegralSMC − SMC on the same seeds" in md


def test_a_grid_of_whole_controller_tables_naming_your_law_runs_on_two_workers(tmp_path):
    """A grid whose values are whole ``controller`` tables (the form a scenario uses)
    naming a law beside the study file: the spawned workers import it (its type is
    resolved to its file as the base's is), so every run is stored."""
    rep = _own_law_study(tmp_path, "own-vs-smc-tables", 2, 0.2,
                         'controller = [{ type = "smc" }, '
                         '{ type = "integral_smc:IntegralSMC", ki = 2.0 }]')
    assert rep["runs_stored"] == 4 and {r[4] for r in _results(tmp_path / "out")} == {"ok"}


BAD_LAWS = '''
from dataclasses import dataclass

from ltsmc.controllers import SMC


def _law_numba_cannot_compile(c, g, m, d, lanes):
    import math  # noqa: F401  (runs in Python; numba compiles no import statement)
    for i in range(c.n):
        for l in lanes:
            c.tau[i, l] = 0.0


class GainTableMissing(Exception):
    def __init__(self, joint, why):        # not its message: does not unpickle
        super().__init__(f"joint {joint}: {why}")


def _law_that_raises(c, g, m, d, lanes):
    raise GainTableMissing(2, "no gain table for this pose")


@dataclass(frozen=True)
class Uncompilable(SMC):
    law_n = staticmethod(_law_numba_cannot_compile)


@dataclass(frozen=True)
class Raising(SMC):
    law_n = staticmethod(_law_that_raises)
'''


def _bad_study(tmp_path, law: str):
    from ltsmc.studies.execute import execute
    from ltsmc.studies.spec import load_study
    from ltsmc.studies.store import Store
    (tmp_path / "bad_laws.py").write_text(BAD_LAWS)
    (tmp_path / "study.toml").write_text(
        'name = "bad"\nbase = "paper-smc"\nseeds = 2\nchunk = 2\n[set]\n'
        f'"simulation.duration" = 0.1\n[grid]\n"controller.type" = ["bad_laws:{law}"]\n')
    logged: list[str] = []
    study = load_study(tmp_path / "study.toml")
    rep = execute(study, Store(tmp_path / "s.sqlite"), workers=2, quiet=True,
                  log=logged.append)
    return rep, [m for m in logged if "failed" in m]


def test_a_law_numba_cannot_compile_in_a_worker_is_reported_with_its_own_message(tmp_path):
    """The compiled engine's refusal (NotCompiledError, raised in the worker process that
    runs the law) reaches the parent as itself, not retried (the same input fails again);
    before, it could not be unpickled and the pool said only BrokenProcessPool."""
    rep, failed = _bad_study(tmp_path, "Uncompilable")
    assert rep["failed_runs"] == 2 and rep["retried"] == 0, failed[0]
    assert len(failed) == 1 and "NotCompiledError: engine:" in failed[0], failed
    assert "could not be compiled by numba" in failed[0] and "not retried" in failed[0]
    assert "BrokenProcessPool" not in failed[0]


def test_a_law_raising_an_exception_the_parent_cannot_rebuild_is_reported_by_its_message(
        tmp_path):
    """A user's law raises, in the worker, an exception whose ``__init__`` is not its
    message: it crosses as a RuntimeError naming its type and message (retried, as any
    error that is not the study's input), never as BrokenProcessPool."""
    rep, failed = _bad_study(tmp_path, "Raising")
    assert rep["failed_runs"] == 2 and rep["retried"] == 2, (rep, failed)
    assert len(failed) == 1 and "RuntimeError: GainTableMissing: joint 2: no gain table " \
        "for this pose" in failed[0], failed
    assert "BrokenProcessPool" not in failed[0]


class Odd(Exception):
    """Pickles, but does not unpickle: its ``__init__`` takes two arguments."""

    def __init__(self, a, b):
        super().__init__(f"{a}/{b}")


def test_an_exception_that_cannot_cross_processes_is_sent_as_its_type_and_message():
    """An exception whose ``__init__`` takes other arguments than its message cannot be
    rebuilt by the parent; a worker sends it as a RuntimeError naming its type and
    message instead.  ltsmc's own errors cross as themselves, with their fields."""
    import pickle

    from ltsmc.util.validation import ParameterError
    from ltsmc.studies.execute import _portable

    sent = _portable(Odd(1, 2))
    assert type(sent) is RuntimeError and str(sent) == "Odd: 1/2"
    bad_k = ParameterError("controller.K", "must be > 0", -1)
    err = pickle.loads(pickle.dumps(_portable(bad_k)))
    assert (type(err), err.key, err.problem, err.value) == (ParameterError, "controller.K",
                                                           "must be > 0", -1)
