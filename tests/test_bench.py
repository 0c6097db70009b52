"""Performance plumbing (timings are checked by `ltsmc bench`, not by tests)."""

import json
import subprocess
import sys

import numpy as np

from ltsmc.controllers import LTSMC, SMC
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.engine.run import simulate

FIELDS = {"wall_s", "ratios", "compile_or_cache_load_s", "sim_seconds_per_wall_second",
          "ns_per_model_evaluation", "whole_run_peak_rss_mb", "baseline_python_loop_rate",
          "baseline_rtb_accel_rate", "machine"}
ROWS = {"engine", "engine_1_thread", "engine_metrics", "one_run", "limit_vector",
        "limit_scalar", "whole_run", "python_start", "cli_help", "tiny_run",
        "tiny_run_no_figure"}


def test_bench_json_runs_and_emits_the_documented_fields():
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "bench", "--json", "--batch", "8",
                          "--duration", "0.2", "--repeat", "1", "--no-rtb",
                          "--no-fused"],
                         capture_output=True, text=True, check=True)
    data = json.loads(res.stdout)
    assert FIELDS <= set(data)
    assert ROWS == set(data["wall_s"])
    assert data["batch"] == 8 and data["whole_run_peak_rss_mb"] > 0
    assert data["ratios"]["engine vs per-run python loop"] > 1
    assert "engine / limit_vector" in data["ratios"]


def test_bench_text_output_has_ratios_and_help_has_defaults():
    from ltsmc.bench import format_report
    fake = {"workload": "w", "batch": 2, "duration_s": 1.0, "threads": 2, "repeat": 1,
            "machine": {"cpu": "cpu", "cpus": 2, "flags": "avx2"},
            "wall_s": {"engine": 1.0, "limit_vector": 0.5}, "ratios": {"engine / limit_vector": 2.0},
            "ns_per_model_evaluation": 10.0, "whole_run_peak_rss_mb": None}
    text = format_report(fake)
    assert "engine / limit_vector" in text and "2" in text.splitlines()[-2]
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "bench", "--help"],
                         capture_output=True, text=True, check=True)
    assert "(default: 10.0)" in res.stdout and "limit loops" in res.stdout


def test_limit_loops_compute_the_engine_trajectory():
    """The bench's minimal loops are the same model and law: same final state."""
    from ltsmc import bench
    args = bench._limit_args(5, 0.3)
    bench._run_limit(bench._limit_vector, args, 5, 1)
    qv = args[-1].copy()
    bench._run_limit(bench._limit_scalar, args, 5, 2)
    qs = args[-1].copy()
    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    sc = load_scenario(shipped_scenario_path("paper-smc-noise"))
    tr = simulate(sc.controller, disturbance=sc.disturbance, duration=0.3, batch=5, metrics=False)
    np.testing.assert_array_equal(qv, tr.q[:, -1].T)
    np.testing.assert_array_equal(qs, tr.q[:, -1].T)


def test_thread_count_does_not_change_results():
    kw = dict(duration=1.0, batch=10, disturbance=BandLimitedWhiteNoise(rms=2.0), seed=3)
    for ctrl in (SMC(), LTSMC()):
        a = simulate(ctrl, threads=1, **kw)
        b = simulate(ctrl, threads=2, **kw)
        c = simulate(ctrl, threads=7, **kw)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.q, c.q)
        np.testing.assert_array_equal(a.diagnostics["S"], c.diagnostics["S"])


def test_a_longer_larger_batch_begins_with_the_runs_of_a_shorter_smaller_one():
    """Twice the runs for twice the time: twice the rows and samples, and its first runs'
    first samples are the shorter batch's to the bit (runs are independent of the batch
    they are in and of the duration after them).  Timing is the benchmark's job."""
    a = simulate(SMC(), duration=0.5, batch=2)
    b = simulate(SMC(), duration=1.0, batch=4)
    assert b.q.shape[0] == 2 * a.q.shape[0] and b.q.shape[1] - 1 == 2 * (a.q.shape[1] - 1)
    np.testing.assert_array_equal(b.q[:2, : a.q.shape[1]], a.q)


def test_bench_arm_rows_and_the_explicit_model_refused():
    from importlib.util import find_spec

    from ltsmc.bench.arm import format_arm_report, run_arm_bench
    r = run_arm_bench("planar-2", states=50, repeat=1, batch=4, duration=0.2, fused=False)
    has_rtb = find_spec("roboticstoolbox") is not None
    assert set(r["per_evaluation_us"]) == {"compiled_fd_us", "numpy_fd_us"} | (
        {"rtb_accel_us"} if has_rtb else set())
    assert r["roboticstoolbox"] == ("measured" if has_rtb else
                                    "not installed (pip install ltsmc[rtb])")
    c = r["closed_loop"]
    assert c["batch"] == 4 and c["wall_s"] > 0 and c["user_law_wall_s"] > 0
    assert c["user_law / shipped"] == c["user_law_wall_s"] / c["wall_s"]
    assert all(v > 0 for v in r["per_evaluation_us"].values())
    text = format_arm_report(r)
    assert "user's copy of the SMC law" in text
    assert ("rtb_accel_us / compiled_fd_us" in text) == has_rtb
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "bench", "--arm", "puma560"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and res.stderr.strip().startswith("error: --arm:")


def test_bench_cold_times_each_provider_on_an_empty_cache_of_its_own(monkeypatch, tmp_path):
    """``ltsmc bench --cold``'s plumbing (the compiles themselves take minutes: run it by
    hand): each provider's short run goes to a fresh process whose kernel cache is an
    empty folder of its own, not the user's; compile_s is cold minus the best warm run."""
    import os
    from pathlib import Path

    from ltsmc.bench import cold
    seen = []
    walls = iter([50.0, 3.0, 2.5, 6.0, 20.0, 2.0, 2.2, 4.5])

    def fake_process(cmd, cwd, env):
        cache = Path(env["NUMBA_CACHE_DIR"])
        scen = Path(cmd[cmd.index("run") + 1]).read_text()
        seen.append((cache, cache.exists() and any(cache.iterdir()), scen))
        if "LTSMC_COMPILE_LOG" in env:                 # the cold run logs its units
            Path(env["LTSMC_COMPILE_LOG"]).write_text('[["the core", "core-x", 40.0]]')
        cache.mkdir(exist_ok=True)
        (cache / "kernel.nbi").write_text("")          # the first run fills its cache
        return next(walls), 100.0                      # wall, peak RSS

    monkeypatch.setattr(cold, "_process", fake_process)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "users-cache"))
    rows = cold.cold_compile()
    assert list(rows) == list(cold.COLD_SCENARIOS)
    first, second = rows.values()
    assert (first["cold_s"], first["warm_s"], first["compile_s"]) == (50.0, 2.5, 47.5)
    assert (second["cold_s"], second["warm_s"], second["compile_s"]) == (20.0, 2.0, 18.0)
    # a new law's first run on the filled cache, minus the warm run
    assert (first["new_law_s"], second["new_law_s"]) == (3.5, 2.5)
    assert first["units"] == [["the core", "core-x", 40.0]]
    assert [filled for _, filled, _ in seen] == [False, True, True, True] * 2
    assert len({c for c, _, _ in seen}) == 2                      # a cache per provider
    assert all(c != tmp_path / "users-cache" for c, _, _ in seen)
    assert not (tmp_path / "users-cache").exists()
    assert all("duration = 0.05" in s and s.count("duration = ") == 1
               for _, _, s in (seen[0], seen[4]))
    assert all('type = "super-twisting"' in s for _, _, s in (seen[3], seen[7]))
    assert 'arm = "puma560-6"' in seen[4][2] and "[robot]" not in seen[0][2]
    text = cold.format_cold_report(rows)
    assert "47.50" in text and "puma560-6-smc" in text and "unit: the core" in text
    assert "a new law (super-twisting) on the compiled engine: 3.50 s" in text
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "users-cache")
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "bench", "--cold", "--arm",
                          "panda"], capture_output=True, text=True)
    assert res.returncode == 2 and res.stderr.strip().startswith("error: --cold:")
