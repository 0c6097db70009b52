"""Metrics accumulated inside the compiled loop equal the readable per-run definitions.

``metrics_from_samples`` (scipy's periodogram, python-control's step_info, one run and
joint at a time) is the oracle; the fast engine's accumulators must give the same numbers
to 1e-9 relative (they differ only in summation order), from full-rate samples whatever
is recorded, for any thread count and chunking, and a diverged run must not take the rest
of its batch with it.
"""

import numpy as np
import pytest

from ltsmc import simulate
from ltsmc.controllers import SMC, LTSMC, AdaptiveSMC, ComputedTorque, SuperTwisting
from ltsmc.plant.disturbances import BandLimitedWhiteNoise
from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
from ltsmc.records.metrics import METRIC_FIELDS, metrics_from_samples
from ltsmc.models import Puma560, Puma560Constants
from ltsmc.plant.references import Quintic, Sine, Step
from ltsmc.engine.run import SimulationError, simulate_metrics
from ltsmc.plant.uncertainty import Tolerance

NOISE = BandLimitedWhiteNoise(rms=2.0, hold=0.1)
LAWS = [SMC(), SMC(switching="sign", surface="pid"), SMC(switching="tanh"), LTSMC(),
        LTSMC(switching="sat", alpha_law="tanh"), ComputedTorque(), SuperTwisting(),
        AdaptiveSMC()]


def assert_metrics_equal(a, b, rtol=1e-9):
    for name in METRIC_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y), err_msg=name)
        np.testing.assert_allclose(x, y, rtol=rtol, atol=1e-300, equal_nan=True, err_msg=name)


@pytest.mark.parametrize("ctrl", LAWS, ids=lambda c: f"{type(c).__name__}-{c.describe().get('switching', '')}")
def test_in_loop_metrics_equal_the_per_run_definitions(ctrl):
    tr = simulate(ctrl, disturbance=NOISE, duration=6.0, batch=3, seed=3,
                  uncertainty=Tolerance())
    assert tr.info["engine"] == "fast"
    assert_metrics_equal(tr.metrics, metrics_from_samples(tr))
    assert np.isfinite(tr.metrics.rise_time).any()  # something real was compared


# every shipped scenario's in-loop metrics are checked on its golden run
# (test_golden.test_fast_engine_matches_pinned_trajectory_and_its_in_loop_metrics)


@pytest.mark.parametrize("ref", [Quintic(), Sine()], ids=["quintic", "sine"])
def test_in_loop_metrics_for_other_references(ref):
    tr = simulate(LTSMC(), reference=ref, disturbance=NOISE, duration=3.0, batch=2)
    assert_metrics_equal(tr.metrics, metrics_from_samples(tr))


def test_metrics_use_every_sample_whatever_is_recorded():
    kw = dict(disturbance=NOISE, duration=10.0, batch=2, seed=1)
    full = simulate(LTSMC(), **kw)
    thin = simulate(LTSMC(), record_every=10, **kw)
    only = simulate_metrics(LTSMC(), **kw)
    assert thin.q.shape[1] == 1001
    assert_metrics_equal(thin.metrics, full.metrics, rtol=1e-12)
    assert_metrics_equal(only, full.metrics, rtol=1e-12)
    # what the thinned record alone would give is far off: chattering is lost
    assert (metrics_from_samples(thin).tv_per_s[:, 0] < 0.2 * full.metrics.tv_per_s[:, 0]).all()


def test_reference_engine_metrics_equal_fast_engine_metrics():
    kw = dict(disturbance=NOISE, duration=1.5, batch=2, seed=4, record_every=7,
              reference=Step(time=0.3))            # the paper's step, at 0.3 s (not 1 s)
    fast = simulate(SMC(switching="sign"), **kw)
    ref = simulate(SMC(switching="sign"), engine_name="reference", **kw)
    np.testing.assert_array_equal(fast.q, ref.q)
    assert_metrics_equal(fast.metrics, ref.metrics)


def test_threads_and_chunks_do_not_change_a_bit():
    kw = dict(disturbance=NOISE, duration=2.0, batch=150, seed=9, uncertainty=Tolerance())
    a = simulate_metrics(LTSMC(), threads=1, **kw)
    b = simulate_metrics(LTSMC(), threads=2, **kw)
    for name in METRIC_FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # a run inside a block of 64 lanes equals the same run simulated alone
    one = simulate_metrics(LTSMC(), **{**kw, "batch": 1}, runs=[137])
    for name in METRIC_FIELDS:
        np.testing.assert_array_equal(getattr(one, name)[0], getattr(a, name)[137])
    t1 = simulate(LTSMC(), threads=1, **{**kw, "batch": 70})
    t2 = simulate(LTSMC(), threads=2, **{**kw, "batch": 70})
    np.testing.assert_array_equal(t1.q, t2.q)


def test_a_diverged_run_keeps_the_rest_of_its_batch():
    base = Puma560Constants.published()
    plants = Puma560.stack([base, base.scaled(0.05), base.scaled(1.1)])
    ctrl = SMC(K=300.0, switching="sign")
    kw = dict(plant=plants, duration=3.0, batch=3, qd_max=25.0)
    m = simulate_metrics(ctrl, raise_on_failure=False, **kw)
    assert m.failed[1, 0] > 0 and m.failed[1, 1] in (0, 1, 2)
    assert (m.failed[[0, 2]] == -1).all()
    assert np.isnan(m.rms_full[1]).all() and np.isfinite(m.rms_full[[0, 2]]).all()
    alone = simulate_metrics(ctrl, plant=Puma560.stack([base, base.scaled(1.1)]),
                             duration=3.0, batch=2, qd_max=25.0)
    np.testing.assert_array_equal(alone.rms_full, m.rms_full[[0, 2]])
    with pytest.raises(SimulationError, match=r"run 1 diverged at t = 1\.\d+ s: joint") as err:
        simulate_metrics(ctrl, **kw)
    assert err.value.failed_runs == [1]


def test_an_arm_records_only_what_is_asked_and_its_metrics_use_every_sample():
    """On a generic arm (planar-2) as on the PUMA: the metrics are the same whether every
    sample, every tenth or none is recorded, on one thread or two, and equal the
    reference engine's from its full-rate record; a metrics-only run of 256 x 2 s holds
    no full-rate record (q, qd, tau, d: 4 x 256 x 2001 x 2 doubles, 33 MB), only its
    inputs (the held disturbance) and a chunk of torque for the spectra."""
    import tracemalloc

    from ltsmc import arms
    arm = arms.load("planar-2")
    ref = Step(final=(1.0, 0.5), time=0.2, joints=2)
    kw = dict(reference=ref, disturbance=NOISE, duration=0.6, batch=40, seed=2)
    full = simulate(SMC(model=arm), **kw)
    thin = simulate(SMC(model=arm), record_every=10, **kw)
    only = simulate_metrics(SMC(model=arm), threads=2, **kw)
    one = simulate_metrics(SMC(model=arm), threads=1, **kw)
    oracle = simulate(SMC(model=arm), engine_name="reference", **kw)
    assert thin.q.shape == (40, 61, 2) and thin.info["engine"] == "fast"
    np.testing.assert_array_equal(thin.q, full.q[:, ::10])
    np.testing.assert_array_equal(thin.tau, full.tau[:, ::10])
    for name in METRIC_FIELDS:
        np.testing.assert_array_equal(getattr(thin.metrics, name), getattr(full.metrics, name))
        np.testing.assert_array_equal(getattr(only, name), getattr(one, name))
    assert_metrics_equal(only, full.metrics, rtol=1e-12)
    assert_metrics_equal(full.metrics, oracle.metrics)
    assert_metrics_equal(full.metrics, metrics_from_samples(full))
    long = {**kw, "duration": 2.0, "batch": 256}

    def peak(fn, *args, **kwargs) -> int:
        tracemalloc.start()
        try:
            fn(*args, **kwargs)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    recorded = peak(simulate, SMC(model=arm), **long)
    metrics_only = peak(simulate_metrics, SMC(model=arm), **long)
    assert recorded > 4 * 256 * 2001 * 2 * 8
    assert metrics_only < 0.4 * recorded, (metrics_only, recorded)


_NEW_METRIC = '''
import json, sys
import numpy as np
from numba.extending import register_jitable
import ltsmc.records.metric_registry as MR


@register_jitable(error_model="numpy")
def _update(FA, IA, f, i, j, l, k, m, n, e, u, c, lim, sat_on, v):
    FA[f, j, l] = max(FA[f, j, l], abs(e))


MR.METRICS = MR.METRICS + (MR.Metric(
    "max_abs_error", "rad", "largest |e| after the step", "post",
    lambda w: np.max(np.abs(w.e)), _update, lambda fa, ia, s: fa[:, 0], floats=(0.0,)),)

from ltsmc import arms

from ltsmc import simulate
from ltsmc.controllers import ComputedTorque
from ltsmc.records.metrics import METRIC_UNITS, metrics_from_samples
from ltsmc.plant.references import Step
kw = dict(reference=Step(final=(1.0, 0.5), time=0.2, joints=2), duration=1.0, batch=2)
ctrl = ComputedTorque(model=arms.load("planar-2"))
fast = simulate(ctrl, **kw)
ref = simulate(ctrl, engine_name="reference", **kw)
print(json.dumps({"unit": METRIC_UNITS["max_abs_error"], "engine": fast.info["engine"],
                  "fast": fast.metrics.max_abs_error.tolist(),
                  "reference": ref.metrics.max_abs_error.tolist(),
                  "samples": metrics_from_samples(fast).max_abs_error.tolist(),
                  "by_hand": np.abs(fast.e[:, 200:]).max(axis=1).tolist()}))
'''


def test_a_new_metric_is_one_definition(tmp_path):
    """One Metric appended to the registry (name, unit, sample definition, accumulator)
    is a field of the results, has its unit, is accumulated in the compiled loop and
    computed from samples by the reference engine, the two equal (and equal to the
    definition by hand).  In a subprocess: the registry
    is read when ltsmc's metrics are imported."""
    import json
    import subprocess
    import sys
    script = tmp_path / "new_metric.py"        # a file: the loop is built from its text
    script.write_text(_NEW_METRIC)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["unit"] == "rad" and r["engine"] == "fast"
    np.testing.assert_allclose(r["fast"], r["reference"], rtol=1e-12)
    np.testing.assert_allclose(r["fast"], r["samples"], rtol=1e-12)
    np.testing.assert_allclose(r["fast"], r["by_hand"], rtol=1e-12)
    assert min(min(row) for row in r["fast"]) > 0.1


@pytest.mark.parametrize("name", ["planar-2-smc", "puma560-6-smc"])
def test_diagnostics_left_out_where_nobody_reads_them_change_nothing_read(name):
    """``Context.diagnose``: the sliding laws' CRBA of V and eta runs only on recorded
    samples and at each joint's step.  Metrics-only (eta read at the step only), a thinned
    record and the full record give the same metrics and the same diagnostics where
    recorded; a broken rule (a stale eta at the step, or V skipped on a recorded sample)
    would differ here."""
    sc = load_scenario(shipped_scenario_path(name)).replace({"simulation.batch": 3,
                                                             "simulation.duration": 2.0})
    full = sc.run(record_every=1)
    thin = sc.run(record_every=7)
    only = sc.run_metrics()
    assert_metrics_equal(only, full.metrics, rtol=0.0)
    assert np.isfinite(only.reaching_bound).all()       # eta at the step was computed
    for key in ("V", "eta", "S"):
        np.testing.assert_array_equal(np.asarray(thin.diagnostics[key]),
                                      np.asarray(full.diagnostics[key])[:, ::7], err_msg=key)
    assert np.all(np.asarray(full.diagnostics["V"])[:, 1:] > 0.0)   # V really computed
