"""Performance plumbing (timings are checked by `ltsmc bench`, not by tests)."""

import json
import subprocess
import sys

import numpy as np

from ltsmc.controllers import LTSMC, SMC
from ltsmc.disturbances import BandLimitedWhiteNoise
from ltsmc.simulate import simulate

FIELDS = {"wall_s", "per_run_ms", "single_run_ms", "compile_s", "sim_seconds_per_wall_second",
          "model_evaluations", "ns_per_model_evaluation", "peak_memory_mb",
          "baseline_python_loop_rate", "speedup_vs_python_loop", "baseline_rtb_accel_rate",
          "speedup_vs_rtb_accel", "machine", "linearity_ms_per_run_second"}


def test_bench_json_runs_and_emits_the_documented_fields():
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "bench", "--json", "--batch", "8",
                          "--duration", "0.5"], capture_output=True, text=True, check=True)
    data = json.loads(res.stdout)
    assert FIELDS <= set(data)
    assert data["batch"] == 8 and data["model_evaluations"] == 8 * 500 * 4
    assert data["speedup_vs_python_loop"] > 1


def test_thread_count_does_not_change_results():
    kw = dict(duration=1.0, batch=10, disturbance=BandLimitedWhiteNoise(rms=2.0), seed=3)
    for ctrl in (SMC(), LTSMC()):
        a = simulate(ctrl, threads=1, **kw)
        b = simulate(ctrl, threads=2, **kw)
        c = simulate(ctrl, threads=7, **kw)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.q, c.q)
        np.testing.assert_array_equal(a.diagnostics["S"], c.diagnostics["S"])


def test_cost_is_linear_in_batch_and_duration_smoke():
    """Shapes and work scale linearly (timing linearity itself is shown by the benchmark)."""
    a = simulate(SMC(), duration=0.5, batch=2)
    b = simulate(SMC(), duration=1.0, batch=4)
    assert b.q.shape[0] == 2 * a.q.shape[0] and b.q.shape[1] - 1 == 2 * (a.q.shape[1] - 1)
    np.testing.assert_array_equal(b.q[:2, : a.q.shape[1]], a.q)
