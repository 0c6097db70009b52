"""``ltsmc explore SCENARIO --measure N`` and ``--screenshot PATH``: the desk's latency as a
user's page sees it, and a picture of the page, each from a real server on 127.0.0.1.

``--measure`` posts ``N`` updates to ``/api/run`` (each a new ``controller.K``, after one
warm-up that loads the compiled kernel) and prints the median and 90th percentile of the
round trip (HTTP, JSON of the traces and the metrics) and of the simulation alone
(``elapsed_s``).  ``--screenshot`` opens the page in headless Chromium (Playwright), pins the
scenario as A, doubles its first gain (B), and saves the page as drawn.
"""

from __future__ import annotations

import json
import shutil
import time
import urllib.request
from pathlib import Path

import numpy as np

from .desk import Desk
from .server import Background

__all__ = ["measure", "screenshot"]

#: Chromium's flags on a sandboxed machine with a closed network (no background requests)
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]


def _post(url: str, body: dict) -> dict:
    req = urllib.request.Request(url, data=json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=600) as r:
        return json.loads(r.read())


class _Child:
    """``ltsmc explore`` serving ``desk``'s scenario in a child process (the page's view:
    a client in another process than the server), on a free port of 127.0.0.1."""

    def __init__(self, desk: Desk, folder: Path) -> None:
        import socket
        import subprocess
        import sys
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "measured-scenario.toml"
        path.write_text(desk.scenario_toml(), encoding="utf-8")
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.url = f"http://127.0.0.1:{port}"
        self.proc = subprocess.Popen([sys.executable, "-m", "ltsmc.cli", "explore", str(path),
                                      "--no-browser", "--port", str(port),
                                      "--save-dir", str(folder)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t0 = time.time()
        while True:
            try:
                urllib.request.urlopen(self.url + "/api/scenario", timeout=5).read()
                break
            except OSError:
                if self.proc.poll() is not None or time.time() - t0 > 120:
                    raise RuntimeError("the explore server did not start") from None
                time.sleep(0.1)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.proc.terminate()
        self.proc.wait(10)


def measure(desk: Desk, n: int = 20, save_dir: str | Path | None = None) -> dict:
    """Latency of ``n`` updates through the JSON interface of a server in a child
    process (one joint's traces, as the page asks); prints and returns it.  The child
    serves a copy of the scenario in a temporary folder (``save_dir``, when given, holds
    it instead): a measurement leaves nothing in the folder it was started from."""
    import tempfile
    key = next(c for c in desk.describe()["controls"] if c["kind"] in ("joints", "number"))
    base = key["value"]
    with tempfile.TemporaryDirectory(prefix="ltsmc-measure-") as tmp, \
            _Child(desk, Path(save_dir) if save_dir is not None else Path(tmp)) as srv:
        _post(srv.url + "/api/run", {"overrides": {}, "joints": [0]})   # warm-up
        trip, sim = [], []
        for i in range(n):
            f = 1.0 + 0.5 * (i + 1) / n
            value = [v * f for v in base] if isinstance(base, list) else base * f
            t0 = time.perf_counter()
            out = _post(srv.url + "/api/run", {"overrides": {f"controller.{key['key']}": value},
                                               "joints": [0]})
            trip.append(time.perf_counter() - t0)
            sim.append(out["elapsed_s"])
    res = {"scenario": desk.base.name, "runs": out["runs"],
           "duration_s": desk.base.simulation.duration, "updates": n,
           "round_trip_ms": {"median": 1e3 * float(np.median(trip)),
                             "p90": 1e3 * float(np.percentile(trip, 90))},
           "simulation_ms": {"median": 1e3 * float(np.median(sim)),
                             "p90": 1e3 * float(np.percentile(sim, 90))}}
    print(f"{res['scenario']}: {res['runs']} runs x {res['duration_s']:g} s, {n} updates: "
          f"round trip median {res['round_trip_ms']['median']:.0f} ms "
          f"(p90 {res['round_trip_ms']['p90']:.0f}), of which the simulation and metrics "
          f"{res['simulation_ms']['median']:.0f} ms (p90 {res['simulation_ms']['p90']:.0f})")
    return res


def screenshot(desk: Desk, path: str | Path, save_dir: str | Path = ".") -> Path:
    """The page with the scenario pinned as A and its first gain doubled as B, as a PNG
    at ``path`` (needs playwright and Chromium)."""
    from playwright.sync_api import sync_playwright
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        from ..util.validation import ParameterError
        raise ParameterError("screenshot", "needs Chromium (Debian: apt-get install "
                             "chromium)", show_value=False)
    path = Path(path)
    with Background(desk, Path(save_dir)) as srv, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 1240})
        page.goto(srv.url + "/")
        def settled(after: int) -> None:
            page.wait_for_function(f"window.ltsmc && window.ltsmc.runs > {after} && "
                                   "!window.ltsmc.busy", timeout=300_000)

        settled(0)
        page.click("[data-testid=pin]")             # A: the scenario as it is
        settled(1)
        first = page.locator("[data-testid^=box-]").first       # B: its first gain x 2
        first.fill(str(2 * float(first.input_value())))
        first.press("Enter")
        settled(2)
        path.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(path))
        browser.close()
    print(f"wrote {path}")
    return path
