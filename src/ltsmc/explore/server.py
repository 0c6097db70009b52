"""The tuning desk's web server: a small ASGI app (Starlette, served by uvicorn) around a
:class:`ltsmc.explore.desk.Desk`, and the page it serves.

The JSON interface (docs/explore.md):

* ``GET /api/scenario``: the resolved scenario, the law's controls (keys, units, bounds,
  choices), the page's settings and the metrics it tabulates;
* ``POST /api/run`` ``{"overrides": {"controller.K": 20.0, ...}, "pin": {...} | null,
  "joints": [0]}``: ``{"metrics", "values", "runs", "elapsed_s", "law", "controls",
  "traces"[, "paired"]}`` (traces of the listed joints, all when omitted);
* ``POST /api/save`` ``{"overrides": {...}, "name": "my-setting"}``: writes
  ``<save dir>/<name>.toml`` and answers ``{"path", "toml"}``;
* ``POST /api/tune`` ``{"overrides": {...}, "budget": 64}`` starts ``ltsmc tune`` on the
  setting in the background; ``GET /api/tune`` its progress and, when it ends, the tuned
  overrides.

A bad key or value answers 400 with ``{"error": "<the CLI's one line>"}``; a run that
diverges answers 422 with the simulator's line (which run, when, which joint); the server
never dies on bad input.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from ..util.validation import ParameterError
from .desk import Desk

__all__ = ["make_app", "serve", "Background", "LOOPBACK"]

LOOPBACK = "127.0.0.1"
_PAGE = Path(__file__).with_name("page.html")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,80}$")


def _plotly_js() -> Path:
    import plotly
    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


def make_app(desk: Desk, save_dir: str | Path = ".", tuner=None):
    """The Starlette app serving ``desk`` (``tuner``: a :class:`ltsmc.explore.tune.Tuner`
    or None for no tuning)."""
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import FileResponse, HTMLResponse, JSONResponse
    from starlette.routing import Route

    save_dir = Path(save_dir)

    def error(status: int, message: str) -> JSONResponse:
        return JSONResponse({"error": message}, status_code=status)

    async def body(request: Request) -> dict:
        raw = await request.body()
        try:
            data = json.loads(raw or b"{}")
        except ValueError:
            raise ParameterError("request", "the body must be JSON", show_value=False)
        if not isinstance(data, dict):
            raise ParameterError("request", "the body must be a JSON object",
                                 show_value=False)
        unknown = set(data) - {"overrides", "pin", "name", "budget", "joints"}
        if unknown:
            raise ParameterError(sorted(unknown)[0], "is not a field of the request "
                                 "(overrides, pin, joints, name, budget)", show_value=False)
        return data

    def guarded(fn):
        async def endpoint(request: Request):
            try:
                return await fn(request)
            except ParameterError as err:
                return error(400, str(err))
            except Exception as err:                 # noqa: BLE001 - never die on input
                if type(err).__name__ == "SimulationError":
                    return error(422, f"simulation failed: {err}")
                return error(500, f"{type(err).__name__}: {err}")
        return endpoint

    async def page(request: Request):
        return HTMLResponse(_PAGE.read_text(encoding="utf-8"))

    async def plotly_js(request: Request):
        return FileResponse(_plotly_js(), media_type="application/javascript")

    @guarded
    async def scenario(request: Request):
        return JSONResponse(desk.describe())

    @guarded
    async def run(request: Request):
        from starlette.concurrency import run_in_threadpool
        data = await body(request)
        out = await run_in_threadpool(desk.run, data.get("overrides") or {}, data.get("pin"),
                                      True, data.get("joints"))
        return JSONResponse(out)

    @guarded
    async def save(request: Request):
        data = await body(request)
        name = data.get("name") or "explored"
        if not isinstance(name, str) or not _NAME.match(name):
            raise ParameterError("name", "must be a file name of letters, digits, '_', '-' "
                                 "and '.' (it is written in the server's save folder)",
                                 name)
        text = desk.scenario_toml(data.get("overrides") or {}, name=name)
        save_dir.mkdir(parents=True, exist_ok=True)
        path = save_dir / f"{name}.toml"
        tmp = path.with_suffix(".toml.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)                                         # atomic
        return JSONResponse({"path": str(path.resolve()), "toml": text})

    @guarded
    async def tune(request: Request):
        if tuner is None:
            raise ParameterError("tune", "this server was started without tuning",
                                 show_value=False)
        if request.method == "GET":
            return JSONResponse(tuner.status())
        data = await body(request)
        return JSONResponse(tuner.start(data.get("overrides") or {}, data.get("budget")))

    async def favicon(request: Request):
        from starlette.responses import Response
        return Response(status_code=204)

    routes = [Route("/", page), Route("/favicon.ico", favicon), Route("/static/plotly.min.js", plotly_js),
              Route("/api/scenario", scenario), Route("/api/run", run, methods=["POST"]),
              Route("/api/save", save, methods=["POST"]),
              Route("/api/tune", tune, methods=["GET", "POST"])]
    return Starlette(routes=routes)


def serve(desk: Desk, host: str = LOOPBACK, port: int = 8765, open_browser: bool = True,
          save_dir: str | Path = ".", tuner: Any = None) -> None:
    """Serve the desk until interrupted (uvicorn), opening the page in a browser."""
    import threading
    import uvicorn
    url = f"http://{host}:{port}/"
    if open_browser:
        import webbrowser
        threading.Timer(1.0, lambda: webbrowser.open(url)).start()
    print(f"ltsmc explore: {desk.base.name} at {url} (Ctrl-C stops)", flush=True)
    uvicorn.run(make_app(desk, save_dir, tuner), host=host, port=port, log_level="warning")


class Background:
    """The desk's app served by uvicorn in a thread, on 127.0.0.1 and a free port (for
    ``--measure``, ``--screenshot`` and the tests); ``url``, ``stop()``, a context
    manager."""

    def __init__(self, desk: Desk, save_dir: str | Path = ".", tuner: Any = None) -> None:
        import socket
        import threading
        import time
        import uvicorn
        with socket.socket() as s:
            s.bind((LOOPBACK, 0))
            port = s.getsockname()[1]
        self.server = uvicorn.Server(uvicorn.Config(make_app(desk, save_dir, tuner),
                                                    host=LOOPBACK, port=port,
                                                    log_level="warning"))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        t0 = time.time()
        while not self.server.started:
            if not self.thread.is_alive() or time.time() - t0 > 60:
                raise RuntimeError("the explore server did not start")
            time.sleep(0.02)
        self.url = f"http://{LOOPBACK}:{port}"

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(10)

    def __enter__(self) -> "Background":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
