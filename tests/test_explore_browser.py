"""`ltsmc explore` in a real browser: headless Chromium (Debian's package, which `.ci/run`
installs) driven by Playwright. Open the page, move a slider, see the plot and the metrics
table change, pin A and compare, save the setting and run it with `ltsmc run` to the same
metrics."""

import json
import shutil
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="ltsmc[explore] is not installed")
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")

from ltsmc.cli import main                                    # noqa: E402
from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path  # noqa: E402
from ltsmc.explore.desk import METRICS, Desk                  # noqa: E402
from ltsmc.explore.measure import CHROMIUM_ARGS               # noqa: E402

from test_explore import Server                               # noqa: E402

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine "
                                 "(Debian's package chromium; .ci/run installs it)"),
              # one worker opens the page (the module's fixture) for all its tests
              pytest.mark.xdist_group("explore-browser")]

ARGS = CHROMIUM_ARGS            # the flags a sandboxed machine with a closed network needs


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    folder = tmp_path_factory.mktemp("browser")
    base = load_scenario(shipped_scenario_path("paper-smc-noise")).replace(
        {"simulation.duration": 3.0})
    srv = Server(Desk(base, seeds=8), folder)
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        pg = browser.new_page(viewport={"width": 1400, "height": 900})
        errors = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(srv.url + "/")
        pg.wait_for_function("window.ltsmc && window.ltsmc.runs >= 1", timeout=120_000)
        pg.errors = errors
        pg.folder = folder
        yield pg
        browser.close()
    srv.stop()


def _runs(pg) -> int:
    return pg.evaluate("window.ltsmc.runs")


def _wait_next(pg, after: int) -> None:
    """Until a run newer than ``after`` has drawn and nothing is pending."""
    pg.wait_for_function(f"window.ltsmc.runs > {after} && !window.ltsmc.busy",
                         timeout=120_000)


def _cell(pg, metric: str, joint: int = 0) -> str:
    return pg.inner_text(f"tr[data-metric={metric}] td:nth-child({joint + 2})")


def test_moving_a_slider_redraws_the_plots_and_the_metrics(page):
    assert page.errors == []
    assert "8 runs in" in page.inner_text("[data-testid=status]")
    tv0, q0 = _cell(page, "tv_per_s"), page.evaluate(
        "document.getElementById('plot-q').data[2].y.slice(-1)[0]")
    n = _runs(page)
    slider = page.locator("[data-testid=slider-K-0]")
    slider.focus()
    for _ in range(60):                    # drag by keyboard: 60 steps up the log scale
        slider.press("ArrowRight")
    _wait_next(page, n)
    k = float(page.input_value("[data-testid=box-K-0]"))
    assert k > 12.0                                            # the box follows the slider
    assert _cell(page, "tv_per_s") != tv0                      # the table changed
    q1 = page.evaluate("document.getElementById('plot-q').data[2].y.slice(-1)[0]")
    assert q1 != q0                                            # and the plot
    assert page.evaluate("window.ltsmc.lastOverrides['controller.K'][0]") == pytest.approx(k)
    # coalesced: 60 key presses, fewer runs (never a queue of stale ones: one run per
    # press would be 60; how many fewer depends on the machine's speed, so no tighter)
    assert _runs(page) - n < 60
    assert page.errors == []


def test_pinning_a_shows_the_paired_difference_of_each_metric(page):
    n = _runs(page)
    page.click("[data-testid=pin]")
    _wait_next(page, n)
    assert page.locator("tr[data-paired=itae]").count() == 1
    same = page.inner_text("tr[data-paired=itae] td:nth-child(2)")
    assert same.startswith("0 [")                               # A against itself
    n = _runs(page)
    page.fill("[data-testid=box-phi-0]", "0.5")
    page.press("[data-testid=box-phi-0]", "Enter")
    _wait_next(page, n)
    page.wait_for_function("document.querySelector('tr[data-paired=itae] td:nth-child(2)')"
                           ".textContent.slice(0, 2) !== '0 '", timeout=120_000)
    page.click("[data-testid=unpin]")


def test_a_saved_scenario_runs_with_ltsmc_run_to_the_pages_metrics(page, tmp_path):
    n = _runs(page)
    page.fill("[data-testid=box-K-1]", "25")
    page.press("[data-testid=box-K-1]", "Enter")
    _wait_next(page, n)
    page.fill("#savename", "from-the-page")
    page.click("[data-testid=save]")
    page.wait_for_function("document.getElementById('saved').dataset.path", timeout=30_000)
    path = page.evaluate("document.getElementById('saved').dataset.path")
    assert Path(path).name == "from-the-page.toml"
    shown = page.evaluate("window.ltsmc.last.values")
    assert main(["run", path, "--out", str(tmp_path / "run")]) == 0
    records = json.loads((tmp_path / "run" / "metrics.json").read_text())["records"]
    for key, _, _ in METRICS:
        got = [[r[key] for r in records if r["run"] == b] for b in range(8)]
        assert got == shown[key], key
    page.screenshot(path=str(page.folder / "explore.png"))


def test_tune_from_here_shows_progress_and_loads_the_tuned_gains(page):
    before = page.input_value("[data-testid=box-lam-1]")
    page.fill("#budget", "16")
    n = _runs(page)
    page.click("[data-testid=tune]")
    page.wait_for_function("document.getElementById('tunestatus').textContent"
                           ".startsWith('tuned')", timeout=600_000)
    assert not page.locator("#tunebar").is_hidden()
    _wait_next(page, n)
    assert page.input_value("[data-testid=box-lam-1]") != before     # the tuned gains
    tuned = page.evaluate("window.ltsmc.lastOverrides")
    assert tuned["controller.lam"][1] == pytest.approx(float(
        page.input_value("[data-testid=box-lam-1]")), rel=1e-3)
    assert page.errors == []
