"""The split engine (ltsmc.controllers.buffer): a law-independent core, the model's ops and each law
compiled as units of their own, with the bits of the fused kernel."""

import numpy as np
import pytest

from ltsmc.engine import kernels
from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path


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


def test_one_core_and_one_plant_unit_serve_a_plant_with_and_without_friction():
    """The plant's provider is its plant unit's, not the core's, and the plant's friction
    (its flag, a motor envelope, the friction that sticks) is read by the plant unit at
    run time: the PUMA with Corke's joint friction, after the PUMA without, adds neither a
    core nor a plant unit (the law's own unit at most); the friction reaches the runs (the
    errors differ), and leaving it out is exact (``test_golden``)."""
    smc = _short("paper-smc", **{"reference.time": 0.0})
    plain = smc.run(record_every=1)
    before = set(kernels._units)
    rough = smc.replace({"robot.friction.preset": "corke"}).run(record_every=1)
    added = {k[0] for k in set(kernels._units) - before}
    assert not added & {"core", "plant"}, added
    assert not np.array_equal(plain.q, rough.q)
    # and so does the friction that sticks (a longer friction vector)
    sticky = smc.replace({"robot.friction": {"model": "stribeck", "coulomb": 10.0,
                                             "static": 12.0, "viscous": 1.0,
                                             "stribeck_velocity": 0.01}})
    before = set(kernels._units)
    stuck = sticky.run(record_every=1)
    assert not {k[0] for k in set(kernels._units) - before} & {"core", "plant"}
    assert not np.array_equal(plain.q, stuck.q)


def test_a_batch_of_at_most_32_runs_runs_in_16_lane_blocks_with_the_same_bits(monkeypatch):
    """Small batches run in narrow blocks (a block computes all its lanes); the runs are
    the same to the bit as in 64-lane blocks.  $LTSMC_LANES fixes one width for all (the
    suite's 16), and a bad one names the choices."""
    from ltsmc.engine import blocks
    from ltsmc.util.validation import ParameterError
    monkeypatch.delenv(blocks.WIDTH_ENV, raising=False)
    assert blocks.block_width(1) == blocks.block_width(32) == 16
    assert blocks.block_width(33) == 64
    monkeypatch.setenv(blocks.WIDTH_ENV, "8")
    assert blocks.block_width(1) == blocks.block_width(1000) == 8
    monkeypatch.setenv(blocks.WIDTH_ENV, "12")
    with pytest.raises(ParameterError, match="LTSMC_LANES.*8, 16, 32, 64"):
        blocks.block_width(1)
    monkeypatch.delenv(blocks.WIDTH_ENV)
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


def test_warmup_builds_both_block_widths_of_an_arm_and_refuses_an_unknown_arm(monkeypatch):
    """``ltsmc warmup`` compiles (or loads) an arm's core at both widths the engine
    chooses (by its own rule: the suite's fixed width is lifted, else the 64-lane core
    would be there only if another test of this worker had built it); an arm it does not
    know is one line naming --arm."""
    import subprocess
    import sys

    from ltsmc.cli import warmup
    from ltsmc.engine import blocks
    from ltsmc.util.validation import ParameterError
    monkeypatch.delenv(blocks.WIDTH_ENV, raising=False)
    seen = []
    done = warmup.warmup(["puma560"], jobs=1, progress=lambda *r: seen.append(r))
    assert sorted(w for _, w, _, _ in done) == [16, 64] and seen == done
    assert all(why == "" for *_, why in done)
    cores = {k[-1] for k in kernels._units if k[0] == "core" and k[1] == 3}
    assert {16, 64} <= cores
    with pytest.raises(ParameterError, match="--arm"):
        warmup.warmup(["no-such-arm"])
    res = subprocess.run([sys.executable, "-m", "ltsmc.cli", "warmup", "--arm", "nope"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and res.stderr.strip().startswith("error: --arm:")


@pytest.mark.slow
def test_a_cold_core_compiled_in_a_child_process_is_loaded_not_compiled_again(tmp_path):
    """On an empty cache the core compiles in a child process while the law and the model
    compile in this one; this process then loads the child's core (its signature is the
    one the run needs) instead of compiling it a second time."""
    import json
    import os
    import subprocess
    import sys
    log = tmp_path / "log.json"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "LTSMC_COMPILE_LOG": str(log)}
    code = ("from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path\n"
            "load_scenario(shipped_scenario_path('planar-2-smc')).replace("
            "{'simulation.duration': 0.01}).run_metrics()\n")
    subprocess.run([sys.executable, "-c", code], env=env, check=True)
    what = [r[0] for r in json.loads(log.read_text())]
    assert any("in a child process" in w for w in what), what
    assert not any(w.startswith("the engine core") and "child" not in w for w in what), what
