"""The ``ltsmc explore`` command: its arguments and what it runs (kept out of ``ltsmc.cli``;
nothing here imports the web extra until the command runs)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..util.validation import ParameterError

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    """Add ``explore`` to the CLI's subcommands ``sub``."""
    ex = sub.add_parser("explore", help="the tuning desk in the browser: sliders, live "
                        "plots over seeds, A/B, save, tune (needs ltsmc[explore])",
                        description="Serve a page on 127.0.0.1 that runs the scenario's "
                                    "seeds on every change of a gain and draws q, the "
                                    "torque and S with their spread, and the metrics with "
                                    "95 % intervals (docs/explore.md).")
    ex.add_argument("scenario", help="a scenario .toml or a shipped name")
    ex.add_argument("--port", type=int, default=8765, help="port (default 8765)")
    ex.add_argument("--host", help="listen on this address instead of 127.0.0.1 (warns)")
    ex.add_argument("--no-browser", action="store_true", help="do not open a browser")
    ex.add_argument("--seeds", type=int, default=32,
                    help="runs per update when the scenario has batch = 1 (default 32)")
    ex.add_argument("--save-dir", default=".", help="where saved scenarios go (default .)")
    ex.add_argument("--measure", type=int, metavar="N", help="instead of serving: time N "
                    "updates through the JSON interface and print the latency")
    ex.add_argument("--json", action="store_true", help="with --measure: also as JSON")
    ex.add_argument("--screenshot", metavar="PNG", help="instead of serving: save the page "
                    "as drawn in headless Chromium")
    ex.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``ltsmc explore``: serve the desk, or measure it, or draw it."""
    try:                                             # the optional extra
        import plotly  # noqa: F401
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError as err:
        raise ParameterError("explore", "needs the web extra: pip install 'ltsmc[explore]' "
                             f"({err.name} is missing)", show_value=False) from None
    from .server import LOOPBACK, serve
    from ..scenarios.scenario import load_scenario, resolve_scenario_arg
    from .desk import Desk
    from .tune import Tuner
    host = args.host or LOOPBACK
    if args.host and args.host not in (LOOPBACK, "localhost", "::1"):
        print(f"warning: listening on {args.host}: anyone who reaches this address can run "
              "simulations and write files in the save folder", file=sys.stderr)
    desk = Desk(load_scenario(resolve_scenario_arg(args.scenario)), seeds=args.seeds)
    if args.measure or args.screenshot:
        from .measure import measure, screenshot
        if args.measure:
            res = measure(desk, args.measure)      # in a temporary folder
            if args.json:
                print(json.dumps(res))
        if args.screenshot:
            screenshot(desk, args.screenshot, args.save_dir)
        return 0
    serve(desk, host=host, port=args.port, open_browser=not args.no_browser,
          save_dir=args.save_dir, tuner=Tuner(desk, Path(args.save_dir) / ".explore"))
    return 0
