"""Command line: parse, call the library, print, set the exit status.

Exit status: 0 success, 1 a simulation failed (diverged), 2 bad input (one line
``error: <key>: <what is wrong> (got <value>)`` on stderr, never a traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Sequence

from . import __version__
from ._validation import ParameterError

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


def _cmd_run(args: argparse.Namespace) -> int:
    from .experiments.outputs import write_run
    from .experiments.scenario import load_scenario, resolve_scenario_arg

    path = resolve_scenario_arg(args.scenario)
    scenario = load_scenario(path)
    out = Path(args.out) if args.out else default_out(path, scenario.name)
    previous = out / "scenario.resolved.toml"
    if (not args.overwrite and previous.is_file()
            and previous.read_text(encoding="utf-8") != scenario.to_toml()):
        raise ParameterError("--out", f"{out} holds the results of a different scenario; "
                             "pass --overwrite to replace them or choose another --out",
                             show_value=False)
    summary = write_run(scenario, out, engine_name=args.engine, figure=not args.no_figure)
    print(summary)
    return 0


def default_out(path: Path, name: str) -> Path:
    """``results/<name>`` for a shipped scenario or a file named after its scenario, else
    ``results/<file stem>-<name>``: an edited copy of a scenario does not land in the
    folder of the scenario it was copied from."""
    stem = path.stem
    return Path("results") / (name if stem == name else f"{stem}-{name}")


def _cmd_plot(args: argparse.Namespace) -> int:
    import numpy as np

    from .trajectory import Trajectory
    runs = []
    for d in args.dirs:
        f = Path(d) / "trajectory.npz" if Path(d).is_dir() else Path(d)
        if not f.is_file():
            raise ParameterError("plot", f"{d} holds no trajectory.npz (was it run with "
                                 "record = \"metrics\"?)", show_value=False)
        try:
            tr = Trajectory.load(f)
        except (OSError, ValueError, KeyError) as err:
            raise ParameterError("plot", f"cannot read {f}: {err}", show_value=False) from None
        runs.append((str(tr.info.get("scenario_name") or Path(d).name), tr))
    from . import plotting
    try:
        fig = plotting.compare_figure(runs, quantity=args.quantity, title=args.title)
    except ValueError as err:
        raise ParameterError("--quantity", str(err), show_value=False) from None
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise ParameterError("--out", "must be a .png file", str(out))
    plotting.save_figure(fig, out)
    n = sum(int(np.asarray(tr.runs).size) for _, tr in runs)
    print(f"wrote {out} ({args.quantity} of {len(runs)} run set(s), {n} run(s))")
    return 0


def _shipped_files() -> dict[str, Any]:
    """The shipped scenario files by name, read without importing the simulator."""
    from importlib import resources
    folder = resources.files("ltsmc.experiments") / "scenarios"
    return {p.name[:-5]: p for p in sorted(folder.iterdir(), key=lambda p: p.name)
            if p.name.endswith(".toml")}


def _cmd_arm(args: argparse.Namespace) -> int:
    from .arms import Arm, load
    from .arms.show import chain_figure, chain_table
    lock = {}
    for item in args.lock or []:
        name, sep, value = item.partition("=")
        try:
            lock[name] = float(value)
        except ValueError:
            raise ParameterError("--lock", "must be NAME=POSITION (a number)", item) from None
        if not sep:
            raise ParameterError("--lock", "must be NAME=POSITION", item)
    arm = load(args.arm, args.base_link, args.tip_link, lock=lock or None,
               joints=args.joints.split(",") if args.joints else None)
    if not isinstance(arm, Arm):
        raise ParameterError("arm", "the paper's explicit PUMA model has no link chain to "
                             "show (puma560-6 is its link-level arm)", args.arm)
    print(chain_table(arm), end="")
    if not args.no_figure:
        out = args.out or f"{arm.description.name}-chain.png"
        print(f"drew {chain_figure(arm, out)}")
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    files = _shipped_files()
    if args.action == "list":
        import shutil
        import textwrap
        width = max(60, min(110, shutil.get_terminal_size((100, 20)).columns))
        for name, path in files.items():
            lines = path.read_text().splitlines()
            note = []
            for ln in lines:        # the leading comment block is the description
                if not ln.startswith("#"):
                    break
                note.append(ln.lstrip("#").strip())
            text = textwrap.fill(" ".join(note), width=width, initial_indent=f"{name:28s} ",
                                 subsequent_indent=" " * 29)
            print(text if note else name)
        return 0
    if not args.name:
        raise ParameterError("name", "`ltsmc scenarios show` needs a scenario name",
                             show_value=False)
    if args.name not in files:
        raise ParameterError("scenario", "no shipped scenario of that name (see `ltsmc "
                             "scenarios list`)", args.name)
    sys.stdout.write(files[args.name].read_text())
    return 0


def _cmd_laws(args: argparse.Namespace) -> int:
    from .controllers.catalogue import law_list, law_page
    if args.name:
        sys.stdout.write(law_page(args.name))
    elif args.json:
        from .controllers.catalogue import law_rows
        print(json.dumps(law_rows(), indent=1))
    else:
        sys.stdout.write(law_list())
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments.reproduce import reproduce

    reproduce(Path(args.out), quick=args.quick, progress=not args.quiet)
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from .tuning.run import run_tuning
    from .tuning.suite import is_suite, run_suite
    if is_suite(args.tuning):
        rep = run_suite(args.tuning, args.out, resume=args.resume, quiet=args.quiet,
                        scheduler=args.scheduler)
        for name, rows in rep["leaderboards"].items():
            print(f"{name}: " + ", ".join(f"{i}. {row['law']}" for i, row in
                                          enumerate(rows[:3], 1)) + " ...")
        print(f"wrote {rep['out']}/ (one tuning per member, benchmark.md/html, "
              f"leaderboard.csv, benchmark.json) in {rep['wall_s']:.1f} s")
        return 0
    rep = run_tuning(args.tuning, args.out, resume=args.resume, quiet=args.quiet,
                     scheduler=args.scheduler)
    for w, r in (rep["sweep"].items() if "sweep" in rep else [(None, rep)]):
        for law, b in r["best"].items():
            flag = "" if b["feasible"] else " (no feasible candidate)"
            at = "" if w is None else f" at weight {w:g}"
            print(f"{law}{at}: best objective {b['objective']:.6g}{flag}")
    what = ("one tuning per weight in <metric>-<weight>/, sweep.png, sweep.csv"
            if "sweep" in rep else "tuned/*.toml, history.csv, convergence.png, pareto.png")
    print(f"wrote {rep['out']}/ ({what}, summary.md/html, tuning.sqlite) in "
          f"{rep['wall_s']:.1f} s")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from .studies import run_study, shipped_studies

    if args.list:
        print("\n".join(shipped_studies()))
        return 0
    if not args.study:
        raise ParameterError("study", "name a study file or a shipped study (--list)",
                             show_value=False)
    if args.workers < 1:
        raise ParameterError("--workers", "must be an integer >= 1", args.workers)
    from .studies.run import StudyInterrupted
    try:
        rep = run_study(args.study, Path(args.out) if args.out else None,
                        workers=args.workers, resume=args.resume, scheduler=args.scheduler,
                        quiet=args.quiet)
    except StudyInterrupted as err:
        print(str(err), file=sys.stderr)
        return 130
    print(f"{rep['runs_stored']} runs stored ({rep['skipped_runs']} resumed, "
          f"{rep['retried']} retries, {rep['failed_runs']} failed) in "
          f"{rep.get('wall_s', 0.0):.1f} s; summary: {rep['out']}/summary.html")
    return EXIT_FAILED if rep["failed_runs"] else 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_report, run_bench
    from .bench_arm import format_arm_report, run_arm_bench

    if args.cold:
        if args.arm:
            raise ParameterError("--cold", "times both dynamics providers on shipped "
                                 "scenarios of its own; leave out --arm", args.arm)
        from .bench_cold import cold_compile, format_cold_report
        rows = cold_compile(progress=None if args.json else
                            (lambda m: print(m, file=sys.stderr, flush=True)))
        print(json.dumps(rows, indent=2) if args.json else format_cold_report(rows))
        return 0
    if args.arm:
        r = run_arm_bench(args.arm, repeat=max(1, args.repeat), with_rtb=not args.no_rtb,
                          batch=args.batch, duration=args.duration, threads=args.threads)
        print(json.dumps(r, indent=2) if args.json else format_arm_report(r))
        return 0
    for key in ("batch", "threads", "repeat"):
        if getattr(args, key) < 1 and not (key == "batch" and args.arm):
            raise ParameterError(f"--{key}", "must be an integer >= 1", getattr(args, key))
    if not args.duration > 0:
        raise ParameterError("--duration", "must be > 0", args.duration)
    result = run_bench(batch=args.batch, duration=args.duration, threads=args.threads,
                       repeat=args.repeat, with_rtb=not args.no_rtb,
                       with_processes=not args.no_processes, progress=not args.json)
    print(json.dumps(result, indent=2) if args.json else format_report(result))
    return 0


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
    r.add_argument("--engine", choices=("fast", "reference"), default="fast",
                   help="compiled engine (default) or the numpy reference loop")
    r.add_argument("--overwrite", action="store_true",
                   help="replace results of a different scenario already in --out")
    r.set_defaults(func=_cmd_run)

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
    pl.set_defaults(func=_cmd_plot)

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
    am.set_defaults(func=_cmd_arm)

    s = sub.add_parser("scenarios", help="list or show the shipped scenarios")
    s.add_argument("action", choices=("list", "show"))
    s.add_argument("name", nargs="?", help="scenario name (for show)")
    s.set_defaults(func=_cmd_scenarios)

    lw = sub.add_parser("laws", help="list the control laws (shipped and installed), or "
                        "show one: gains, units, defaults per arm, search space, equations")
    lw.add_argument("name", nargs="?", help="a law's type name (as in [controller] type)")
    lw.add_argument("--json", action="store_true", help="the list as JSON")
    lw.set_defaults(func=_cmd_laws)

    rp = sub.add_parser("reproduce", help="run the paper's experiment and write the report",
                        description="Run the paper's four scenarios and the sensitivity runs, "
                                    "compute the metrics, draw figures 3-7 and write "
                                    "report.md / report.html with claimed-vs-measured.")
    rp.add_argument("--out", default="results", help="output folder (default: results)")
    rp.add_argument("--quick", action="store_true", help="shorter runs (for tests)")
    rp.add_argument("--quiet", action="store_true", help="no progress output")
    rp.set_defaults(func=_cmd_reproduce)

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
    st.add_argument("--list", action="store_true", help="list the shipped studies")
    st.set_defaults(func=_cmd_study)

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
    tn.set_defaults(func=_cmd_tune)

    from .explore.command import add_parser as add_explore
    add_explore(sub)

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
    b.add_argument("--no-processes", action="store_true",
                   help="skip the fresh-process rows (whole run, start-up)")
    b.set_defaults(func=_cmd_bench)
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
