"""`ltsmc explore`: the desk's JSON interface through a real server on 127.0.0.1 (uvicorn in
a thread), what it answers to bad input, and that a saved setting is the same experiment
for `ltsmc run`."""

import json
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

pytest.importorskip("starlette", reason="ltsmc[explore] is not installed")
pytest.importorskip("uvicorn", reason="ltsmc[explore] is not installed")

from ltsmc.cli import main                                    # noqa: E402
from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path  # noqa: E402
from ltsmc.explore.desk import METRICS, Desk                  # noqa: E402
from ltsmc.explore.server import Background                   # noqa: E402
from ltsmc.explore.tune import Tuner                          # noqa: E402

#: a short version of the paper's noisy SMC experiment, 8 seeds (the desk's own batch)
SHORT = {"simulation.duration": 3.0}


class Server(Background):
    """The desk's app on a real server (uvicorn in a thread), with a JSON client."""

    def __init__(self, desk, save_dir):
        super().__init__(desk, save_dir, Tuner(desk, save_dir / ".explore"))

    def call(self, path, body=None, raw=None):
        data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
        req = urllib.request.Request(self.url + path, data=data,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=300) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as err:
            return err.code, json.loads(err.read())


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    base = load_scenario(shipped_scenario_path("paper-smc-noise")).replace(SHORT)
    srv = Server(Desk(base, seeds=8), tmp_path_factory.mktemp("explore"))
    yield srv
    srv.stop()


def test_the_scenario_answer_lists_the_laws_controls_with_units_bounds_and_choices(server):
    code, info = server.call("/api/scenario")
    assert code == 200 and info["law"] == "smc" and info["joints"] == 3
    assert "slotine-li" in info["laws"] and "ltsmc" in info["laws"]
    ctl = {c["key"]: c for c in info["controls"]}
    assert ctl["K"]["kind"] == "joints" and ctl["K"]["value"] == [10.0, 10.0, 10.0]
    assert ctl["K"]["unit"].startswith("N m") and ctl["K"]["log"] is True
    assert ctl["K"]["low"] < 10.0 < ctl["K"]["high"]
    assert ctl["phi"]["low"] == pytest.approx(1e-3)                  # the declared space
    assert ctl["switching"]["choices"] == ["sign", "sat", "tanh"]
    assert info["settings"] == {"simulation.batch": 8, "simulation.duration": 3.0,
                                "disturbance.rms": 2.0}
    assert [m["key"] for m in info["metrics"]] == [k for k, _, _ in METRICS]


def test_a_run_returns_metrics_over_the_seeds_and_traces_and_follows_the_gain(server):
    code, a = server.call("/api/run", {"overrides": {}})
    assert code == 200 and a["runs"] == 8 and a["elapsed_s"] > 0
    assert len(a["traces"]["joints"]) == 3 and len(a["traces"]["t"]) > 100
    j0 = a["traces"]["joints"][0]
    assert set(j0) >= {"q_ref", "q", "tau", "S", "phi"}
    assert all(lo <= m <= hi for lo, m, hi in zip(j0["q"]["lo"], j0["q"]["mean"],
                                                  j0["q"]["hi"]))
    tv = a["metrics"]["tv_per_s"][0]
    assert tv["n"] == 8 and tv["ci_lo"] < tv["mean"] < tv["ci_hi"]
    code, b = server.call("/api/run", {"overrides": {"controller.K": 40.0}})
    assert code == 200
    assert b["metrics"]["tv_per_s"][0]["mean"] > 1.5 * tv["mean"]        # more chattering
    assert b["metrics"]["itae"][0]["mean"] < a["metrics"]["itae"][0]["mean"]


def test_the_page_asks_for_one_joints_traces_and_gets_only_those(server):
    code, one = server.call("/api/run", {"overrides": {}, "joints": [2]})
    assert code == 200 and [j["index"] for j in one["traces"]["joints"]] == [2]
    assert len(one["metrics"]["itae"]) == 3                        # the table: every joint
    code, ans = server.call("/api/run", {"overrides": {}, "joints": [3]})
    assert code == 400 and ans["error"].startswith("joints: must be a list of joint "
                                                   "indices 0 .. 2")


def test_bad_keys_and_values_answer_400_with_the_clis_line_and_the_server_lives_on(server):
    cases = [({"overrides": {"controller.Kx": 1.0}}, "controller.Kx: unknown key"),
             ({"overrides": {"controller.K": -1.0}}, "controller.K: must be > 0 (got -1"),
             ({"overrides": {"controller.K": "x"}}, "controller.K: must be a number"),
             ({"overrides": {"nope.K": 1.0}}, "nope.K: is not a scenario key"),
             ({"overrides": {"controller.switching": "bang"}}, "controller.switching: must be "
                                                               "one of"),
             ({"overrides": [1, 2]}, "overrides: must be a table"),
             ({"gains": {}}, "gains: is not a field of the request")]
    for body, line in cases:
        code, ans = server.call("/api/run", body)
        assert code == 400 and ans["error"].startswith(line), (body, ans)
        assert "\n" not in ans["error"]
    code, ans = server.call("/api/run", raw=b"{not json")
    assert code == 400 and ans["error"] == "request: the body must be JSON"
    code, ans = server.call("/api/save", {"overrides": {}, "name": "../escape"})
    assert code == 400 and ans["error"].startswith("name: must be a file name")
    assert server.call("/api/run", {"overrides": {}})[0] == 200           # still serving


def test_a_diverging_setting_answers_422_with_the_run_the_time_and_the_joint(server):
    code, ans = server.call("/api/run", {"overrides": {"controller.K": 1e7,
                                                       "controller.switching": "sign"}})
    assert code == 422 and ans["error"].startswith("simulation failed: run ")
    assert "joint" in ans["error"] and server.call("/api/scenario")[0] == 200


def test_pinning_a_compares_on_the_same_seeds_with_paired_differences(server):
    pin = {"controller.K": 20.0}
    code, same = server.call("/api/run", {"overrides": pin, "pin": pin})
    assert code == 200
    assert all(d["mean_diff"] == 0.0 for d in same["paired"]["itae"])
    code, b = server.call("/api/run", {"overrides": {"controller.K": 5.0}, "pin": pin})
    d = b["paired"]["itae"][0]
    assert d["n"] == 8 and d["ci_lo"] <= d["mean_diff"] <= d["ci_hi"] and d["mean_diff"] > 0
    want = np.subtract([r[0] for r in b["values"]["itae"]],
                       [r[0] for r in same["values"]["itae"]]).mean()
    assert d["mean_diff"] == pytest.approx(want, rel=1e-12)
    code, ans = server.call("/api/run", {"overrides": {"simulation.batch": 4}, "pin": pin})
    assert code == 400 and ans["error"].startswith("pin: A and B must run the same seeds")


def test_a_saved_setting_is_the_experiment_ltsmc_run_reproduces_to_the_last_bit(server,
                                                                               tmp_path):
    ov = {"controller.K": [12.5, 30.0, 8.0], "controller.phi": 0.05,
          "disturbance.rms": 1.0}
    code, page = server.call("/api/run", {"overrides": ov})
    assert code == 200
    code, saved = server.call("/api/save", {"overrides": ov, "name": "my-setting"})
    assert code == 200 and saved["path"].endswith("my-setting.toml")
    assert main(["run", saved["path"], "--out", str(tmp_path / "run")]) == 0
    records = json.loads((tmp_path / "run" / "metrics.json").read_text())["records"]
    for key, _, _ in METRICS:
        got = [[r[key] for r in records if r["run"] == b] for b in range(8)]
        assert got == page["values"][key], key                      # the same floats


def test_the_server_listens_on_loopback_unless_told_and_then_warns(monkeypatch, capsys):
    from ltsmc.explore import server as srv
    seen = {}
    monkeypatch.setattr(srv, "serve", lambda desk, **kw: seen.update(kw))
    assert main(["explore", "paper-smc", "--no-browser"]) == 0
    assert seen["host"] == "127.0.0.1" and seen["open_browser"] is False
    assert capsys.readouterr().err == ""
    assert main(["explore", "paper-smc", "--no-browser", "--host", "0.0.0.0"]) == 0
    assert seen["host"] == "0.0.0.0" and "warning: listening on 0.0.0.0" in \
        capsys.readouterr().err


def test_tune_from_here_runs_ltsmc_tune_in_the_background_and_returns_its_gains(server):
    code, st = server.call("/api/tune", {"overrides": {"controller.K": 20.0}, "budget": 16})
    assert code == 200 and st["state"] == "running" and st["total"] == 16
    code, again = server.call("/api/tune", {"overrides": {}, "budget": 16})
    assert code == 400 and again["error"] == "tune: a tuning is running already"
    t0 = time.time()
    while st["state"] == "running":
        assert time.time() - t0 < 600
        time.sleep(0.5)
        code, st = server.call("/api/tune")
    assert st["state"] == "done", st
    tuned = st["overrides"]
    assert set(tuned) >= {"controller.lam", "controller.K", "controller.phi"}
    assert tuned["controller.K"] != [20.0, 20.0, 20.0]
    assert server.call("/api/run", {"overrides": tuned})[0] == 200
    code, bad = server.call("/api/tune", {"overrides": {}, "budget": 3})
    assert code == 400 and bad["error"].startswith("budget: must be a whole number")


def test_without_the_web_extra_the_command_says_what_to_install(monkeypatch, capsys):
    import sys
    monkeypatch.setitem(sys.modules, "uvicorn", None)          # as if not installed
    assert main(["explore", "paper-smc", "--no-browser"]) == 2
    assert capsys.readouterr().err.strip() == (
        "error: explore: needs the web extra: pip install 'ltsmc[explore]' (uvicorn is "
        "missing)")


def test_measure_times_updates_through_a_child_server_and_leaves_the_folder_clean(
        tmp_path, monkeypatch, capsys):
    """``ltsmc explore --measure N``: N updates through the JSON interface of a server in
    a child process, the round trip and the simulation's share; the scenario the child
    serves lies in a temporary folder, not in the folder the command was started from
    (it had written .explore/measured-scenario.toml there)."""
    from ltsmc.explore.measure import measure
    monkeypatch.chdir(tmp_path)
    base = load_scenario(shipped_scenario_path("paper-smc-noise")).replace(SHORT)
    res = measure(Desk(base, seeds=8), 3)
    assert res["updates"] == 3 and res["runs"] == 8
    trip, sim = res["round_trip_ms"], res["simulation_ms"]
    assert 0 < sim["median"] <= trip["median"] and trip["median"] <= trip["p90"]
    assert "3 updates: round trip median" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []
