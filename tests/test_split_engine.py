"""The split engine (ltsmc.units): a law-independent core, the model's ops and each law
compiled as units of their own, with the bits of the fused kernel."""

import numpy as np
import pytest

from ltsmc import kernels
from ltsmc.experiments.scenario import load_scenario, shipped_scenario_path


def _short(name: str, **changes):
    sc = load_scenario(shipped_scenario_path(name))
    return sc.replace({"simulation.duration": 0.05, **changes})


def test_a_second_law_on_the_same_arm_builds_only_a_law_unit():
    """A new law on an arm already run needs no new core and no new model ops: the units
    it adds to the process are law units (the core's key holds no law)."""
    smc = _short("paper-smc")
    smc.run_metrics()
    before = set(kernels._units)
    for law in ("ltsmc", "super-twisting"):
        smc.replace({"controller.type": law}).run_metrics()
    added = set(kernels._units) - before
    assert {k[0] for k in added} <= {"law"}          # no core, no model ops
    laws = {k[1].__name__ for k in kernels._units if k[0] == "law"}
    assert {"ltsmc_law_n", "super_twisting_law_n"} <= laws


def test_a_batch_of_at_most_32_runs_runs_in_16_lane_blocks_with_the_same_bits():
    """Small batches run in narrow blocks (a block computes all its lanes); the runs are
    the same to the bit as in 64-lane blocks."""
    from ltsmc import engine
    assert engine.block_width(1) == engine.block_width(32) == 16
    assert engine.block_width(33) == 64
    sc = _short("paper-smc-noise", **{"simulation.batch": 3})
    narrow = sc.run(record_every=1)
    wide = sc.run(record_every=1, lanes=64)
    np.testing.assert_array_equal(narrow.q, wide.q)
    np.testing.assert_array_equal(narrow.tau, wide.tau)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-smc", "paper-ltsmc-noise", "puma560-6-smc",
                                  "panda-real-quintic"])
def test_split_engine_equals_the_fused_kernel_bit_for_bit(name):
    """The fused kernel (engine "fused", the law inlined into the whole loop) and the split
    engine compute the same operations: trajectories and metrics equal to the bit."""
    sc = _short(name, **{"simulation.batch": 2})
    split = sc.run(record_every=1)
    fused = sc.run(record_every=1, engine_name="fused")
    np.testing.assert_array_equal(split.q, fused.q)
    np.testing.assert_array_equal(split.qd, fused.qd)
    np.testing.assert_array_equal(split.tau, fused.tau)
    a = sc.run_metrics()
    b = sc.run_metrics(engine_name="fused")
    for f in ("itae", "overshoot", "tv"):
        if hasattr(a, f):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
