"""Scenario files and the command line: bad input exits 2 with one line naming the key."""

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ltsmc.cli import main
from ltsmc.scenarios import load_scenario, parse_scenario, shipped_scenarios
from ltsmc.records.trajectory import Trajectory

BAD = [
    ("[controller]\nphi = -0.1\n", "controller.phi: must be > 0 (got -0.1)"),
    ("[controller]\nlam = [1.0, 2.0]\n", "controller.lam"),
    ("[controller]\nlam = [1.0, nan, 2.0]\n", "controller.lam"),
    ("[controller]\nK = inf\n", "controller.K"),
    ("[controller]\nswitching = \"sgn\"\n", "controller.switching"),
    ("[controller]\ntype = \"pid\"\n", "controller.type"),
    ("[controller]\ntype = \"smc\"\nK_alpha = 0.5\n", "controller.K_alpha: unknown key"),
    ("[controller]\ntype = \"ltsmc\"\nalpha_bounds = [1.0, 0.5]\n", "controller.alpha_bounds"),
    ("[controller]\ntype = \"ltsmc\"\nalpha_law = \"recursive\"\n", "controller.alpha_law"),
    ("[controller]\ntype = \"ltsmc\"\nK_alpha = 0\n", "controller.K_alpha: must be > 0"),
    ("[controller]\nKD = 1.0\n", "controller.KD: unknown key"),
    ("[controller]\ngain_units = \"Nm\"\n", "controller.gain_units"),
    ("[controller.model]\nconstants = \"other\"\n", "controller.model.constants"),
    ("[simulation]\nsubsteps = 2.5\n", "simulation.substeps"),
    ("[simulation]\nbatch = 0\n", "simulation.batch"),
    ("[simulation]\nseed = -3\n", "simulation.seed"),
    ("[simulation]\nduration = 0.0\n", "simulation.duration"),
    ("[simulation]\nrecord = \"every:0\"\n", "simulation.record"),
    ("[simulation]\ncontrol_dt = 0.003\n", "simulation.duration"),
    ("[simulation]\ndurtion = 3.0\n", "simulation.durtion: unknown key"),
    ("[disturbance]\ntype = \"band-limited-white-noise\"\nrms = 2.0\nnoise_power = 0.4\n",
     "disturbance.noise_power: give rms or noise_power, not both"),
    ("[disturbance]\ntype = \"band-limited-white-noise\"\nsample_time = 0.0015\n",
     "disturbance.sample_time: must be a positive multiple"),
    ("[disturbance]\ntype = \"band-limited-white-noise\"\nrms = -1.0\n", "disturbance.rms"),
    ("[disturbance]\ntype = \"pink\"\n", "disturbance.type"),
    ("[reference]\ntype = \"step\"\nfinal = [1, 2, 3, 4]\n", "reference.final"),
    ("[reference]\ntype = \"quintic\"\nduration = -1\n", "reference.duration"),
    ("[robot]\nconstants = \"published\"\noverrides = { I99 = 1.0 }\n", "robot.overrides.I99"),
    ("[robot]\nmodel = \"kuka\"\n", "robot.model"),
    ("[uncertainty]\ntype = \"tolerance\"\nfactor = -1\n", "uncertainty.factor"),
    ("[uncertainty]\ntype = \"gaussian\"\n", "uncertainty.type"),
    ("[uncertainty]\npayload = -2.0\n", "uncertainty.payload: must be >= 0"),
    ("colour = \"red\"\n", "scenario.colour: unknown key"),
    ("[measurement]\ntype = \"white\"\nq_std = -1e-3\n", "measurement.q_std: must be >= 0"),
    ("[measurement]\ntype = \"pink\"\n", "measurement.type"),
    ("[measurement]\ntype = \"none\"\nq_std = 1e-3\n", "measurement.q_std: unknown key"),
    ("[controller\nphi = 1\n", "toml:"),
]


@pytest.mark.parametrize("text, expected", BAD, ids=[b[1].split(":")[0] for b in BAD])
def test_bad_scenarios_exit_2_with_one_line(tmp_path, capsys, text, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert expected in err
    assert "Traceback" not in err
    assert not (tmp_path / "out" / "trajectory.npz").exists()


def test_missing_file_is_a_clear_error(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "cannot read file" in capsys.readouterr().err


def test_run_writes_outputs_and_resolved_scenario_round_trips(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text('name = "t"\n[simulation]\nduration = 1.5\nbatch = 2\n'
                    '[disturbance]\ntype = "band-limited-white-noise"\nnoise_power = 0.4\n')
    assert main(["run", str(scen), "--out", str(tmp_path / "o")]) == 0
    assert "wrote" in capsys.readouterr().out
    out = tmp_path / "o"
    tr = Trajectory.load(out / "trajectory.npz")
    assert tr.q.shape == (2, 1501, 3) and "S" in tr.diagnostics
    resolved = tomllib.loads((out / "scenario.resolved.toml").read_text())
    assert resolved["controller"]["phi"] == [0.1, 0.1, 0.1]
    assert resolved["disturbance"]["noise_power"] == pytest.approx(0.4)
    again = parse_scenario(resolved).run()
    np.testing.assert_array_equal(again.q, tr.q)
    metrics = json.loads((out / "metrics.json").read_text())
    assert len(metrics["records"]) == 6 and "rms_full" in metrics["records"][0]
    assert not list(out.glob(".*.tmp"))


def test_shipped_scenarios_are_valid_and_listed(capsys):
    names = shipped_scenarios()
    assert {"paper-smc", "paper-ltsmc", "paper-smc-noise", "paper-ltsmc-noise"} <= set(names)
    assert main(["scenarios", "list"]) == 0
    assert "paper-ltsmc-noise" in capsys.readouterr().out
    assert main(["scenarios", "show", "paper-smc"]) == 0
    text = capsys.readouterr().out
    assert parse_scenario(tomllib.loads(text)).controller.K == (10.0, 10.0, 10.0)
    assert main(["scenarios", "show", "nope"]) == 2


def test_scenario_replace_revalidates():
    s = load_scenario(Path(__file__).parent / ".." / "src/ltsmc/scenarios/shipped/paper-ltsmc.toml")
    t = s.replace({"controller.K_alpha": 10.0, "simulation.duration": 2.0})
    assert t.controller.K_alpha == 10.0 and t.simulation.duration == 2.0
    u = s.replace({"controller.type": "smc"})
    assert u.controller.switching == "sat"  # type change resets the section to defaults


def test_console_script_help_and_version():
    for args in (["--help"], ["run", "--help"], ["--version"], ["reproduce", "--help"]):
        res = subprocess.run([sys.executable, "-m", "ltsmc.cli", *args], capture_output=True,
                             text=True, check=False)
        assert res.returncode == 0, res.stderr
        assert res.stdout.strip()


def test_readme_quick_start_matches_ci():
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    block = readme.split("## Quick start", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    lines = [ln for ln in block.strip().splitlines() if ln.strip() and not ln.startswith("#")]
    assert len(lines) == 2
    assert "ltsmc" in lines[0] and "pytest" in lines[1]
    ci = (root / ".ci" / "run").read_text()
    assert "README.md" in ci  # CI reads line 2 from the README itself


def test_record_metrics_mode_chunks_runs_and_matches_full_recording(tmp_path, capsys):
    """record = "metrics" keeps no trajectory; chunking (64 runs) does not change a number."""
    text = ('name = "m"\n[simulation]\nduration = 1.5\nbatch = 70\nrecord = "metrics"\n'
            '[disturbance]\ntype = "band-limited-white-noise"\n')
    (tmp_path / "m.toml").write_text(text)
    assert main(["run", str(tmp_path / "m.toml"), "--out", str(tmp_path / "o")]) == 0
    assert not (tmp_path / "o" / "trajectory.npz").exists()
    recs = json.loads((tmp_path / "o" / "metrics.json").read_text())["records"]
    assert len(recs) == 70 * 3
    from ltsmc.records.metrics import compute_metrics
    full = compute_metrics(parse_scenario(tomllib.loads(text.replace('"metrics"', '"full"'))).run())
    got = np.array([r["rms_full"] for r in recs]).reshape(70, 3)
    np.testing.assert_array_equal(got, full.rms_full)


@pytest.mark.parametrize("table", [
    {"type": "smc", "surface": "pid", "switching": "tanh", "K_D": [1.0, 2.0, 3.0],
     "gain_units": "acceleration", "integral": "sum"},
    {"type": "ltsmc", "K_alpha": 0.25, "alpha_law": "normalized", "alpha_bounds": [0.4, 0.9],
     "switching": "sat", "phi": 0.05},
    {"type": "computed-torque", "Kp": 49.0, "Kv": 14.0},
    {"type": "super-twisting", "k1": 3.0, "k2": 8.0},
    {"type": "adaptive-smc", "gamma": 5.0, "K0": 5.0, "K_max": 50.0},
], ids=lambda t: t["type"])
def test_every_law_runs_from_a_scenario_and_its_resolution_round_trips(table):
    s = parse_scenario({"simulation": {"duration": 0.5}, "controller": table,
                        "reference": {"type": "quintic", "time": 0.1, "duration": 0.3}})
    for k, v in table.items():
        got = s.resolved["controller"][k]
        assert got == (v if not isinstance(v, float) else [v] * 3) or got == v, (k, got, v)
    again = parse_scenario(tomllib.loads(s.to_toml()))
    assert again.resolved == s.resolved
    np.testing.assert_array_equal(s.run().q, again.run().q)


def test_help_and_scenarios_list_load_no_simulator():
    """Start-up stays light: neither numba (the compiled kernel), scipy, matplotlib nor
    python-control is imported to print help or list the shipped scenarios."""
    import subprocess
    import sys
    code = ("import sys, io, contextlib; import ltsmc.cli as c\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    c.main(['scenarios', 'list']); c.main(['scenarios', 'show', 'paper-smc'])\n"
            "heavy = [m for m in ('numba', 'scipy', 'matplotlib', 'control') if m in sys.modules]\n"
            "assert 'paper-ltsmc-noise' in out.getvalue(), out.getvalue()\n"
            "print(','.join(heavy))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert res.stdout.strip() == ""


def test_package_names_are_the_functions_and_no_module_shares_their_name():
    import importlib.util
    import ltsmc
    import ltsmc.engine.run
    from ltsmc import simulate
    assert callable(simulate) and ltsmc.simulate is simulate is ltsmc.engine.run.simulate
    assert importlib.util.find_spec("ltsmc.simulate") is None


def test_the_public_modules_of_the_flat_layout_are_the_layered_ones():
    """``import ltsmc.references`` (the layout before the layers) is the same module as
    ``ltsmc.plant.references``, for every module the docs named that way."""
    import importlib
    import ltsmc
    for old, new in ltsmc.MOVED.items():
        assert importlib.import_module(old) is importlib.import_module(new), old
        assert importlib.import_module(new).__spec__.name == new     # its own spec kept
    from ltsmc.references import Step
    from ltsmc.plant.references import Step as Step2
    assert Step is Step2


def test_readme_python_snippet_runs_and_imports_only_what_it_uses(tmp_path, monkeypatch):
    import ast
    import re
    from pathlib import Path
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    tree = ast.parse(code)
    imported = {a.asname or a.name for node in ast.walk(tree)
                if isinstance(node, ast.ImportFrom) for a in node.names}
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert imported <= used, imported - used
    monkeypatch.chdir(tmp_path)
    env: dict = {}
    exec(compile(tree, "README.md", "exec"), env)
    assert env["m"].rms_full.shape == (20, 3) and (tmp_path / "ltsmc.npz").is_file()


def _short(tmp_path, name="short", K=10.0, batch=1, record="full"):
    p = tmp_path / f"{name}.toml"
    p.write_text(f'name = "{name}"\n[simulation]\nduration = 1.5\nbatch = {batch}\n'
                 f'record = "{record}"\n[controller]\ntype = "smc"\nK = {K}\n')
    return p


def test_run_writes_a_figure_and_metrics_with_units(tmp_path, capsys):
    import csv
    out = tmp_path / "o"
    assert main(["run", str(_short(tmp_path, batch=3)), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "rms_ss [rad]" in text and "rms_full [rad]" in text and "mean over runs" in text
    png = (out / "figure.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["units"]["rise_time"] == "s" and set(doc["units"]) == set(doc["fields"])
    with open(out / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 9 and "tv_per_s [N m/s]" in rows[0]


def test_an_edited_copy_never_overwrites_other_results(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(_short(tmp_path, "paper-smc"))]) == 0
    assert (tmp_path / "results" / "paper-smc" / "metrics.json").is_file()
    before = (tmp_path / "results" / "paper-smc" / "metrics.json").read_text()
    # same file name and scenario name, different content: refused, results kept
    assert main(["run", str(_short(tmp_path, "paper-smc", K=30.0))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--overwrite" in err[0] and "--out" in err[0]
    assert (tmp_path / "results" / "paper-smc" / "metrics.json").read_text() == before
    assert main(["run", str(_short(tmp_path, "paper-smc", K=30.0)), "--overwrite"]) == 0
    # a copy under another file name goes to its own folder
    copy = tmp_path / "c.toml"
    copy.write_text(_short(tmp_path, "paper-smc", K=20.0).read_text())
    assert main(["run", str(copy)]) == 0
    assert (tmp_path / "results" / "c-paper-smc" / "figure.png").is_file()
    # re-running the same scenario into its folder is fine
    assert main(["run", str(copy)]) == 0


def test_plot_compares_saved_runs(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", str(_short(tmp_path, "fast", K=30.0)), "--out", str(a),
                 "--no-figure"]) == 0
    assert not (a / "figure.png").exists()
    assert main(["run", str(_short(tmp_path, "slow", batch=4)), "--out", str(b)]) == 0
    png = tmp_path / "cmp.png"
    assert main(["plot", str(a), str(b), "--out", str(png), "--quantity", "S"]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG" and "2 run set(s), 5 run(s)" in capsys.readouterr().out
    assert main(["plot", str(a), "--out", str(png), "--quantity", "alpha"]) == 2
    assert "choose from" in capsys.readouterr().err
    m = tmp_path / "m"
    assert main(["run", str(_short(tmp_path, "m", record="metrics")), "--out", str(m)]) == 0
    assert main(["plot", str(m), "--out", str(png)]) == 2
    assert 'record = "metrics"' in capsys.readouterr().err


def test_plotting_functions_take_trajectories_or_labelled_pairs():
    from ltsmc.records import plotting
    from ltsmc import simulate
    from ltsmc.controllers import SMC
    tr = simulate(SMC(), duration=1.2, batch=2)
    for fig in (plotting.joint_figure([tr]), plotting.compare_figure(tr, "tau"),
                plotting.compare_figure([("a", tr), ("b", tr)], "e"), plotting.run_figure(tr)):
        assert fig.axes
        plotting.plt.close(fig)
    with pytest.raises(TypeError, match="Trajectories or"):
        plotting.compare_figure([1, 2])


def test_scenarios_list_wraps_descriptions_instead_of_cutting(capsys):
    assert main(["scenarios", "list"]) == 0
    out = capsys.readouterr().out
    joined = " ".join(ln.strip() for ln in out.splitlines())
    assert "sign switching (no boundary layer" in joined   # the whole comment block


def test_every_commands_help_prints_as_written():
    """argparse %-formats argument help but not a parser's description: a "%%" written in
    a description is printed as "%%" (the plot and explore pages showed "95 %%")."""
    import argparse
    from ltsmc.cli import build_parser
    p = build_parser()
    subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)][0]
    for name, sp in subs.choices.items():
        text = sp.format_help()
        assert "%%" not in text, name
        assert "%(" not in text, name
