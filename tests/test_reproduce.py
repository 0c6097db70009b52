"""`ltsmc reproduce --quick`: every output exists, fields present, HTML embeds its images."""

import csv
import json
import math
import re
from html.parser import HTMLParser

import numpy as np
import pytest

from ltsmc.cli import main

# one worker runs `reproduce --quick` (the module's fixture, 50 s on the 2-core
# first-generation EPYC) for every test here; under `--dist load` each worker ran it
pytestmark = pytest.mark.xdist_group("reproduce")
from ltsmc.paper.reproduce import CSV_FIELDS


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs, self.tables = [], 0

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.srcs.append(dict(attrs)["src"])
        if tag == "table":
            self.tables += 1


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """One `ltsmc reproduce --quick` for every test of this module."""
    out = tmp_path_factory.mktemp("reproduce") / "results"
    assert main(["reproduce", "--quick", "--quiet", "--out", str(out)]) == 0
    return out


_NUM = r"(—|-?[0-9.]+(?:e[+-]?[0-9]+)?)"


def _after(md: str, phrase: str, count: int = 3) -> list[float]:
    """The ``count`` numbers ``a / b / c`` that follow ``phrase`` in the report."""
    m = re.search(re.escape(phrase) + r"\s*" + r"\s*/\s*".join([_NUM] * count), md)
    assert m, phrase
    return [math.nan if g == "—" else float(g) for g in m.groups()]


def _close(printed, exact, digits=3):
    """Printed with 3 significant digits (ltsmc's fmt)."""
    for a, b in zip(printed, exact):
        assert a == pytest.approx(float(f"{b:.{digits}g}"), rel=1e-12), (printed, exact)


def test_reproduce_quick_writes_every_output(quick):
    out = quick
    for name in ("report.md", "report.html", "metrics.csv", "metrics.json", "claims.csv"):
        assert (out / name).stat().st_size > 0, name
    figs = {p.name for p in (out / "figures").glob("*.png")}
    assert {"fig3.png", "fig4.png", "fig5.png", "fig6.png", "fig7.png", "sliding.png",
            "sensitivity.png", "reaching.png"} <= figs
    assert (out / "runs" / "paper-ltsmc-noise" / "trajectory.npz").exists()
    assert (out / "runs" / "paper-ltsmc-noise" / "scenario.resolved.toml").exists()
    doc = json.loads((out / "metrics.json").read_text())
    assert set(CSV_FIELDS) <= set(doc["records"][0])
    with open(out / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    from ltsmc.records.metrics import csv_header
    assert rows and set(rows[0]) == {csv_header(f) for f in CSV_FIELDS}
    assert "rise_time [s]" in rows[0] and doc["units"]["tv_per_s"] == "N m/s"
    assert {r["scenario"] for r in rows} >= {"paper-smc", "paper-ltsmc", "paper-smc-noise",
                                             "paper-ltsmc-noise", "ltsmc-kalpha-10.0"}
    with open(out / "claims.csv") as fh:
        claims = list(csv.DictReader(fh))
    assert {"case", "quantity", "controller", "claimed", "measured", "ratio", "verdict"} <= set(claims[0])
    parser = _Images()
    parser.feed((out / "report.html").read_text())
    assert len(parser.srcs) >= 7 and all(s.startswith("data:image/png;base64,") for s in parser.srcs)
    assert parser.tables >= 2
    md = (out / "report.md").read_text()
    assert "Claimed vs measured" in md and "figures/fig3.png" in md
    assert "## Robustness" in md and "plant within the ± band" in md
    assert "bang-bang" in md and "K dt / (2 M₃₃ λ₃)" in md and "like for like" in md


def test_report_prints_the_rise_bounds_computed_from_the_model(quick):
    """The rise-time figures in the report are the physics functions' values (model-only,
    so the same in --quick): the time-optimal bound at the torque limits, exact stop and
    5 % past it; the per-joint torque ratios of the constant-acceleration move; the
    K-limited bound and its acceleration; the paper's rise changes under disturbance."""
    from ltsmc.plant.actuators import PUMA560_PEAK_TORQUE as L
    from ltsmc.paper.claims import CLAIMS
    from ltsmc.paper.physics import bang_bang, k_limited_rise, time_optimal_rise
    from ltsmc.models import Puma560
    md = (quick / "report.md").read_text()
    model = Puma560()
    exact = [time_optimal_rise(model, 5.0, L, j)["rise"] for j in range(3)]
    over = [time_optimal_rise(model, 5.0, L, j, overshoot=0.05)["rise"] for j in range(3)]
    _close(_after(md, "its 10–90 % rise is"), exact)
    _close(_after(md, f"{_fmt3(exact)} s, or"), over)
    _close(_after(md, "at its limit (the time-optimal bang-bang with gravity, see the tuned "
                      "section) rises in"), exact)
    alone = np.array([bang_bang(model, 5.0, 0.4, joints=(j,))["peak_tau"][j] for j in range(3)])
    ratio = _after(md, "that is")
    _close(ratio, alone / np.array(L))
    assert ratio[2] < 1 < min(ratio[:2])                      # joint 3 alone fits its drive
    kb = k_limited_rise(model, 10.0, 5.0)
    _close(_after(md, "a_j = max_q Σ_k |(M⁻¹)_jk| K_k ="), kb["accel"])
    _close(_after(md, "rises faster than accelerating at a_j all the way:"), kb["rise"])
    _close(_after(md, "braking no harder, takes"), kb["rise_rest_to_rest"])
    assert "all rise slower than their bound" in md
    assert "`ltsmc-alpha-unbounded-k10` (rise" in md and "`smc-pid-surface` (rise" in md
    rise = {c.case: c for c in CLAIMS if c.metric == "rise_time"}
    a, b = rise["no disturbance"], rise["40% disturbance"]
    assert (f"grow by {100 * (b.smc / a.smc - 1):.0f} % (SMC, {a.smc:g} → {b.smc:g} s) and "
            f"{100 * (b.ltsmc / a.ltsmc - 1):.0f} % (LTSMC") in md
    assert "grow by 25 % (SMC" in md and "and 67 % (LTSMC" in md


def _fmt3(values):
    return " / ".join(f"{v:.3g}" for v in values)


def test_report_corrected_sentences(quick):
    """The sentences the review found wrong are gone and their corrections are there:
    joint stops in the AKB convention, the robustness wording (each law's own change, joint
    2 not counted as a win, only the paper's gains tested), the tuned LTSMC's alpha share
    and its SMC-sign twin."""
    md = (quick / "report.md").read_text()
    assert "joint 3 stops at 0.785" not in md and "joint 2 stops at +45°, joint 3 at +225°" in md
    assert "joint 2 -225° … 45°, joint 3 -45° … 225°" in md
    assert "inside every joint's range" in md
    assert "0.50 / 0.51 / 0.29" not in md and "0.496 / 0.507 / 0.291" not in md
    assert "no difference in robustness was found" not in md
    assert "| SMC's change | LTSMC's change |" in md
    assert "Joint 2 is a win for neither" in md and "Only the paper's own gains" in md
    share = re.search(r"holds α at its upper bound in (every one|[0-9. /]+ %)", md)
    assert share, "alpha share"
    obj = re.search(r"LTSMC's tuned λ and K\) on the same seeds, the objective is "
                    r"([0-9.]+) \[[^]]*\] against LTSMC's ([0-9.]+)", md)
    assert obj and float(obj.group(1)) == pytest.approx(float(obj.group(2)), rel=1e-2)
    assert "the optimiser's variation, not an effect of the tuning law" in md


def test_the_tables_hold_the_runs_own_numbers(quick):
    """metrics.csv holds the metrics of the saved trajectories (recomputed here from their
    samples, the readable definitions), and every scored row of claims.csv is that
    scenario's value with the verdict of the documented rule: the report's numbers are
    the runs' own, not copied or rounded on the way."""
    from ltsmc.paper.claims import CLAIMS, _verdict
    from ltsmc.records.metrics import METRIC_UNITS, metrics_from_samples
    from ltsmc.records.trajectory import Trajectory
    with open(quick / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    table = {(r["scenario"], int(r["joint"])): r for r in rows}
    checked = 0
    for name in ("paper-smc", "paper-ltsmc", "paper-smc-noise", "paper-ltsmc-noise"):
        m = metrics_from_samples(Trajectory.load(quick / "runs" / name / "trajectory.npz"))
        for j in range(3):
            row = table[(name, j + 1)]
            for f in ("rise_time", "overshoot_pct", "rms_ss", "steady_state_error",
                      "tv_per_s"):
                printed = float(row[f"{f} [{METRIC_UNITS[f]}]"])
                np.testing.assert_allclose(printed, getattr(m, f)[0, j], rtol=1e-9,
                                           equal_nan=True, err_msg=f"{name} {f} {j + 1}")
                checked += 1
    assert checked == 60
    with open(quick / "claims.csv") as fh:
        claims = list(csv.DictReader(fh))
    scenario = {("no disturbance", "SMC"): "paper-smc", ("no disturbance", "LTSMC"): "paper-ltsmc",
                ("40% disturbance", "SMC"): "paper-smc-noise",
                ("40% disturbance", "LTSMC"): "paper-ltsmc-noise"}
    n = 0
    for c in CLAIMS:
        for row in (r for r in claims if r["case"] == c.case and r["quantity"] == c.label):
            src = table[(scenario[(c.case, row["controller"])], int(row["joint"]))]
            measured = float(src[f"{c.metric} [{METRIC_UNITS[c.metric]}]"])
            assert float(row["measured"]) == pytest.approx(measured, rel=1e-12, nan_ok=True)
            reached = math.isfinite(float(src["rise_time [s]"]))
            assert row["verdict"] == _verdict(c.metric, float(row["claimed"]), measured,
                                              reached)
            n += 1
    assert n == len(CLAIMS) * 2 * 3


def test_the_realistic_tuning_section_holds_its_own_numbers(quick):
    """paper-fair redone: the section is there, its restarts' bests are the shipped
    tuning's, and a row's objective is the tuned scenario's own on the quick runs."""
    import json as _json

    from ltsmc.paper.report_real import FIRST_RUN, tuned_dir
    from ltsmc.scenarios.scenario import load_scenario
    md = (quick / "report.md").read_text()
    assert "## Tuned fairly under drive limits and quantised, delayed sensing (paper-fair redone)" in md
    assert "**The tuned laws under perturbations that bite.**" in md
    info = _json.loads((tuned_dir("paper-fair-real") / "tuning.json").read_text())
    st = info["weights"]["tv_per_s-0.0001"]["smc-sat"]
    bests = " / ".join(f"{r['objective']:.4g}" for r in st["restarts"])
    row = re.search(r"\| 0\.0001 \| smc-sat \| ([0-9.e+-]+) \[[^]]*\] \| [^|]* \| "
                    + re.escape(bests) + r" \|", md)
    assert row, "smc-sat's row at w = 1e-4 with its restarts"
    sc = load_scenario(tuned_dir("paper-fair-real") / "tv_per_s-0.0001" / "smc-sat.toml")
    m = sc.replace({"simulation.duration": 3.0}).run_metrics(
        runs=list(range(FIRST_RUN, FIRST_RUN + 4)))
    obj = (m.itae.sum(axis=1) + 1e-4 * m.tv_per_s.sum(axis=1)).mean()
    assert float(row.group(1)) == pytest.approx(float(f"{obj:.4g}"), rel=1e-12)


def test_side_by_side_runs_give_the_bits_of_one_by_one_in_order_and_raise_the_first_error():
    """The reproduction runs its independent simulations on one thread per core
    (``paper.side_by_side``): the results come back in the items' order, each the
    same to the bit as run alone, and an error in one is raised, not lost."""
    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    from ltsmc.paper.side_by_side import side_by_side
    names = ["paper-smc", "paper-ltsmc-noise", "smc-sign", "ltsmc-sat-noise"]
    scs = [load_scenario(shipped_scenario_path(n)).replace({"simulation.duration": 0.2})
           for n in names]
    alone = [sc.run() for sc in scs]
    both = list(side_by_side(lambda sc: sc.run(), scs, threads=2))
    assert [t.info["scenario_name"] for t in both] == names
    for a, b in zip(alone, both):
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.tau, b.tau)

    def fails_on_the_second(i):
        if i == 1:
            raise ValueError("run 1 diverged")
        return i

    got = side_by_side(fails_on_the_second, range(4), threads=2)
    assert next(got) == 0
    with pytest.raises(ValueError, match="run 1 diverged"):
        next(got)


def test_the_drives_section_holds_its_own_numbers(quick):
    """The arm with its drives: the scenario's own law's row is the shipped
    ``puma560-drives`` run; a joint that barely moved under it is called stuck, and the
    torque it got stayed below its static friction; the chattering study's verdict is
    that the elastic arm's chattering is the transmission's, the rigid arm's the sample's
    (1 / (2 dt))."""
    from ltsmc.paper.report_drives import STUCK
    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    md = (quick / "report.md").read_text()
    assert "## The arm with its drives (puma560-drives)" in md
    assert (quick / "figures" / "drives.png").stat().st_size > 0
    assert (quick / "figures" / "chattering" / "chattering.png").stat().st_size > 0
    sc = load_scenario(shipped_scenario_path("puma560-drives"))
    tr = sc.run()
    target, start = np.array(sc.reference.final[:3]), np.array(sc.reference.initial[:3])
    _close(_after(md, "| SMC (sat, the scenario's) | drives |"),
           np.abs(tr.q[0, -1, :3] - target))
    static = sc.resolved["robot"]["friction"]["static"]
    for j in range(3):
        stuck = abs(tr.q[0, -1, j] - start[j]) < STUCK * abs(target[j] - start[j])
        if stuck:                                # (another law may stall it too)
            assert f"**Joint {j + 1} does not break away**" in md
            assert tr.metrics.peak_torque[0, j] < static[j]
    assert "**Joint 1 does not break away**" in md      # 20 N m against 32.5 N m
    assert "| rigid | 500 / 500 / 500 | 1e+03 / 1e+03 / 1e+03 |" in md
    assert "it is the transmission's, not the sample's." in md
