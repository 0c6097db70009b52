"""Plant uncertainty on every arm: each run's links drawn within the given bounds from the
run's own stream (the controller's model unchanged), in simulations and scenarios."""

import numpy as np
import pytest

from ltsmc import arms

from ltsmc import simulate
from ltsmc.util.validation import ParameterError
from ltsmc.controllers import SMC
from ltsmc.plant.references import Step
from ltsmc.engine.inputs import run_streams
from ltsmc.plant.uncertainty import Tolerance


def test_each_run_draws_its_own_links_within_the_bounds_from_its_stream():
    arm = arms.load("planar-2")
    unc = Tolerance(mass=0.2, inertia=0.3, com=0.01)
    ref = Step(final=(0.5, 0.5), time=0.0, joints=2)
    tr = simulate(SMC(model=arm), reference=ref, duration=0.01, batch=30, seed=5,
                  uncertainty=unc, engine_name="reference")
    d0 = arm.description
    masses, seen = [], set()
    for b in range(30):
        drawn = unc.apply_arm(d0, run_streams(5, b).uncertainty)
        np.testing.assert_array_equal(tr.plant_params[b], drawn.params())   # its own stream
        for ln, ln0 in zip(drawn.links, d0.links):
            assert abs(ln.mass / ln0.mass - 1) <= 0.2
            i0 = np.array(ln0.inertia)
            s = np.array(ln.inertia)[i0 != 0] / i0[i0 != 0]
            assert np.allclose(s, s[0]) and abs(s[0] - 1) <= 0.3           # one scale per link
            assert np.abs(np.array(ln.com) - ln0.com).max() <= 0.01
        masses.append(drawn.links[0].mass)
        seen.add(tuple(tr.plant_params[b]))
    assert len(seen) == 30 and np.ptp(masses) > 0.1 * d0.links[0].mass
    # the same run alone draws the same plant
    alone = simulate(SMC(model=arm), reference=ref, duration=0.01, seed=5, runs=[17],
                     uncertainty=unc, engine_name="reference")
    np.testing.assert_array_equal(alone.plant_params[0], tr.plant_params[17])
    # the controller's model is the nominal arm
    np.testing.assert_array_equal(SMC(model=arm).model.params, d0.params())


def test_a_scenario_draws_an_arm_within_bounds_and_bad_bounds_name_the_key(tmp_path):
    from ltsmc.scenarios.scenario import parse_scenario
    table = {"robot": {"arm": "planar-2"},
             "reference": {"final": [0.5, 0.5], "time": 0.0},
             "uncertainty": {"type": "tolerance", "mass": 0.1, "com": 0.02}}
    sc = parse_scenario(table)
    assert sc.resolved["uncertainty"] == {"type": "tolerance", "factor": 1.0, "mass": 0.1,
                                          "inertia": 0.2, "com": 0.02, "payload": 0.0}
    with pytest.raises(ParameterError, match=r"uncertainty.mass: must be a number in \[0, 1\)"):
        parse_scenario({**table, "uncertainty": {"type": "tolerance", "mass": 1.5}})
    wide = parse_scenario({**table, "uncertainty": {"type": "tolerance", "factor": 5.0}})
    with pytest.raises(ParameterError, match=r"uncertainty.factor: times uncertainty.mass / "
                       r".inertia must stay below 1 on an arm"):
        wide.run_metrics(engine_name="reference")
    # the PUMA's band takes any factor (its draw has no such bound)
    puma = parse_scenario({"uncertainty": {"type": "tolerance", "factor": 5.0}})
    assert puma.uncertainty.factor == 5.0


def test_the_controllers_model_may_be_another_description_of_the_arm(tmp_path):
    """[controller.model] arm = another arm file: the law runs on its own (wrong) model of
    the plant; the file is stored resolved; a model of another joint count is refused."""
    from importlib import resources
    from ltsmc.scenarios.scenario import parse_scenario
    text = (resources.files("ltsmc.arms") / "shipped" / "planar-2.toml").read_text()
    heavier = text.replace("mass = 1.0", "mass = 1.3", 1)
    assert heavier != text
    (tmp_path / "mine.toml").write_text(heavier)
    table = {"robot": {"arm": "planar-2"}, "reference": {"final": [0.5, 0.5], "time": 0.0},
             "simulation": {"duration": 0.2},
             "controller": {"type": "computed-torque", "model": {"arm": "mine.toml"}}}
    sc = parse_scenario(table, str(tmp_path))
    assert sc.resolved["controller"]["model"] == {"arm": str((tmp_path / "mine.toml").resolve())}
    assert sc.controller.model.description.links[0].mass == 1.3
    assert sc.plant.description.links[0].mass == 1.0
    exact = parse_scenario({**table, "controller": {"type": "computed-torque"}})
    a = sc.run(engine_name="reference")
    b = exact.run(engine_name="reference")
    assert np.abs(a.q - b.q).max() > 1e-4            # the model error shows
    with pytest.raises(ParameterError, match=r"controller.model: has 7 joints; the plant has "
                       r"n = 2"):
        parse_scenario({**table, "controller": {"type": "smc", "model": {"arm": "panda"}}})
    with pytest.raises(ParameterError, match=r"controller.model: on a generic arm is another "
                       r"description"):
        parse_scenario({**table, "controller": {"type": "smc",
                                                "model": {"constants": "published"}}})
