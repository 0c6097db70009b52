"""Command line: parse, call the library, print, set the exit status.

Exit status: 0 success, 1 a simulation failed (diverged), 2 bad input (one line
``error: <key>: <what is wrong> (got <value>)`` on stderr, never a traceback).
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from .. import __version__
from . import commands
from ..util.validation import ParameterError
from .commands import EXIT_BAD_INPUT, EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ltsmc",
        description="Simulate, compare and tune sliding-mode controllers on robot arms: "
                    "reproduce the LTSMC paper (PUMA 560, joints 1-3), run scenarios on any "
                    "serial arm or URDF, study, tune, benchmark.")
    p.add_argument("--version", action="version", version=f"ltsmc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser("run", help="run one scenario file",
                       description="Run a scenario (a TOML file or a shipped scenario name) "
                                   "and write trajectory.npz, figure.png, metrics.json and "
                                   "metrics.csv (with units) and scenario.resolved.toml "
                                   "under --out.  A folder holding the results of a "
                                   "different scenario is not overwritten without "
                                   "--overwrite.")
    r.add_argument("scenario", help="path to a scenario .toml, or a shipped scenario name")
    r.add_argument("--out", help="output folder (default: results/<scenario name>, or "
                                 "results/<file>-<name> when the file is named otherwise)")
    r.add_argument("--no-figure", action="store_true", help="do not write figure.png")
    r.add_argument("--engine", choices=("fast", "fused", "reference"), default="fast",
                   help="compiled split engine (default), the fused kernel (one per law, "
                   "the same bits) or the numpy reference loop")
    r.add_argument("--overwrite", action="store_true",
                   help="replace results of a different scenario already in --out")
    r.set_defaults(func=commands.cmd_run)

    pl = sub.add_parser("plot", help="compare saved runs in one figure",
                        description="Draw one quantity of saved runs (folders written by "
                                    "`ltsmc run`, or trajectory.npz files), joints as rows, "
                                    "the legend from their scenario names; a batch is drawn "
                                    "as its mean with a 5-95 % band.")
    pl.add_argument("dirs", nargs="+", metavar="DIR", help="run folders or .npz files")
    pl.add_argument("--out", required=True, help="output PNG file")
    pl.add_argument("--quantity", default="q",
                    help="q, qd, e, tau, d or a recorded diagnostic such as S or alpha "
                         "(default: q)")
    pl.add_argument("--title", help="figure title")
    pl.set_defaults(func=commands.cmd_plot)

    am = sub.add_parser("arm", help="show an arm's chain: joints, masses, limits, a drawing",
                        description="Print the moving chain of an arm (a shipped name, an "
                                    "arm .toml or a URDF file): each joint's mass moved, "
                                    "range, effort and velocity limits, what was locked or "
                                    "is only a frame; and draw it at q = 0 (a PNG).")
    am.add_argument("action", choices=("show",))
    am.add_argument("arm", help="shipped arm name, arm .toml or .urdf file")
    am.add_argument("--tip-link", help="URDF: the link the chain ends at")
    am.add_argument("--base-link", help="URDF: the link the chain starts at")
    am.add_argument("--joints", help="URDF: the moving joints, comma-separated (others locked)")
    am.add_argument("--lock", action="append", metavar="NAME=POSITION",
                    help="URDF: lock a joint at a position (repeatable; default neutral)")
    am.add_argument("--out", help="PNG of the chain (default: <name>-chain.png)")
    am.add_argument("--no-figure", action="store_true", help="only print the table")
    am.set_defaults(func=commands.cmd_arm)

    s = sub.add_parser("scenarios", help="list or show the shipped scenarios")
    s.add_argument("action", choices=("list", "show"))
    s.add_argument("name", nargs="?", help="scenario name (for show)")
    s.set_defaults(func=commands.cmd_scenarios)

    lw = sub.add_parser("laws", help="list the control laws (shipped and installed), or "
                        "show one: gains, units, defaults per arm, search space, equations")
    lw.add_argument("name", nargs="?", help="a law's type name (as in [controller] type)")
    lw.add_argument("--json", action="store_true", help="the list as JSON")
    lw.set_defaults(func=commands.cmd_laws)

    rp = sub.add_parser("reproduce", help="run the paper's experiment and write the report",
                        description="Run the paper's four scenarios and the sensitivity runs, "
                                    "compute the metrics, draw figures 3-7 and write "
                                    "report.md / report.html with claimed-vs-measured.")
    rp.add_argument("--out", default="results", help="output folder (default: results)")
    rp.add_argument("--quick", action="store_true", help="shorter runs (for tests)")
    rp.add_argument("--quiet", action="store_true", help="no progress output")
    rp.set_defaults(func=commands.cmd_reproduce)

    st = sub.add_parser("study", help="seeded Monte Carlo over a grid (resumable, parallel)",
                        description="Run a study file (or a shipped study): every cell of the "
                                    "grid for every seed, results kept in SQLite, summary with "
                                    "confidence intervals and paired comparisons.")
    st.add_argument("study", nargs="?", help="study .toml or shipped study name")
    st.add_argument("--out", help="output folder (default: results/studies/<name>)")
    st.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    st.add_argument("--resume", action="store_true", help="continue an interrupted study")
    st.add_argument("--scheduler", help="Dask scheduler address (needs ltsmc[dask])")
    st.add_argument("--quiet", action="store_true", help="no progress output")
    st.add_argument("--no-figures", action="store_true",
                    help="leave the summary's figures out (tables only)")
    st.add_argument("--list", action="store_true", help="list the shipped studies")
    st.set_defaults(func=commands.cmd_study)

    tn = sub.add_parser("tune", help="tune laws fairly (CMA-ES, same budget, resumable)",
                        description="Tune every law of a tuning file with CMA-ES under the "
                                    "same budget, objective and constraints; each generation "
                                    "of candidates x seeds runs as one batch; every "
                                    "evaluation is stored in SQLite (see docs/tuning.md). A "
                                    "suite file ([suite] tunings = [...], e.g. the shipped "
                                    "sliding-mode-family) runs each member and ranks the laws "
                                    "of each (docs/benchmark.md).")
    tn.add_argument("tuning", help="tuning or suite .toml, or a shipped name")
    tn.add_argument("--out", help="output folder (default: results/tuning/<name>)")
    tn.add_argument("--resume", action="store_true", help="continue an interrupted tuning")
    tn.add_argument("--quiet", action="store_true", help="no progress output")
    tn.add_argument("--scheduler", help="spread each generation over a Dask cluster (needs "
                    "ltsmc[dask])")
    tn.set_defaults(func=commands.cmd_tune)

    from ..explore.command import add_parser as add_explore
    add_explore(sub)

    ch = sub.add_parser(
        "chatter", help="where a sign-SMC's chattering comes from: the sample or the "
        "transmission",
        description="Run a sign-SMC on an arm with geared motors, rigid and with elastic "
                    "joints of several transmission frequencies, at two control samples; "
                    "measure the dominant frequency of each joint's S and write "
                    "chattering.csv/.json/.md/.png (ltsmc.studies.chattering).")
    ch.add_argument("--arm", default="puma560-6", help="arm (its links need motor "
                    "inertias; default puma560-6)")
    ch.add_argument("--frequency", type=float, nargs="+", default=[8.0, 16.0, 32.0],
                    metavar="HZ", help="transmission frequencies (default 8 16 32)")
    ch.add_argument("--dt", type=float, nargs="+", default=[1e-3, 5e-4], metavar="S",
                    help="control samples (default 0.001 0.0005)")
    ch.add_argument("--duration", type=float, default=2.0, help="seconds per run")
    ch.add_argument("--switching", default="sign", choices=("sign", "sat", "tanh"),
                    help="SMC's switching (default sign: the relay)")
    ch.add_argument("--phi", type=float, default=None, help="SMC's boundary layer (rad/s) "
                    "with sat or tanh (default: the arm file's)")
    ch.add_argument("--out", default="results/chattering", help="output folder")
    ch.set_defaults(func=commands.cmd_chatter)

    wu = sub.add_parser(
        "warmup", help="compile the engine for the shipped arms (once per machine)",
        description="Compile the split engine's law-independent units (a core per arm "
                    "and block width, the arm's model ops) for every shipped arm or the "
                    "ones named, side by side in worker processes, with a progress bar; "
                    "say where they are cached. A law then compiles alone in seconds.")
    wu.add_argument("--arm", nargs="+", default=None, metavar="NAME",
                    help="arms to warm (default: all): puma560 (the paper's explicit "
                    "model), planar-2, puma560-6, panda, ur5")
    wu.add_argument("--jobs", type=int, default=2, help="worker processes")
    wu.set_defaults(func=commands.cmd_warmup)

    b = sub.add_parser(
        "bench", help="measure what a user waits for, with ratios",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Time, in one process, the batch engine (with and without in-loop "
                    "metrics), a whole `ltsmc run` as a fresh process (and its peak "
                    "memory), CLI start-up, two minimal limit loops of the same model and "
                    "law (vectorised across runs, and one run at a time), and baselines "
                    "(a per-run Python loop, roboticstoolbox's accel); print the ratios.")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--batch", type=int, default=1000, help="runs in the batch")
    b.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    b.add_argument("--threads", type=int, default=2, help="engine threads")
    b.add_argument("--repeat", type=int, default=3, help="timings per row (best is kept)")
    b.add_argument("--no-rtb", action="store_true", help="skip the roboticstoolbox baseline")
    b.add_argument("--arm", default=None, help="instead: forward dynamics of this arm "
                   "(compiled, numpy, roboticstoolbox) per evaluation, and --batch runs x "
                   "--duration s of its shipped <arm>-smc scenario")
    b.add_argument("--cold", action="store_true",
                   help="instead: the compile time of each dynamics provider's kernel (a "
                   "short shipped run in a fresh process on an empty kernel cache, minus "
                   "the same run warm; minutes on a slow machine)")
    b.add_argument("--no-fused", action="store_true",
                   help="skip the fused kernel's row (the split engine's yardstick; its "
                   "first use compiles it)")
    b.add_argument("--no-processes", action="store_true",
                   help="skip the fresh-process rows (whole run, start-up)")
    b.set_defaults(func=commands.cmd_bench)
    return p


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    """A warning as the command line shows it: one line, ``warning: <message>`` (not
    Python's file, line number and source line, which point inside ltsmc)."""
    return f"warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    import warnings
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    shown = warnings.formatwarning
    warnings.formatwarning = _one_line_warning      # put back when the command ends
    try:
        return int(args.func(args))
    except ParameterError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:  # SimulationError, without importing the simulator up front
        if type(err).__name__ != "SimulationError":
            raise
        print(f"error: simulation failed: {err}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.formatwarning = shown


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
