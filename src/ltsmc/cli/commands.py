"""What each ``ltsmc`` command does: call the library, print, return the exit status
(:mod:`ltsmc.cli` parses the arguments and turns bad input into one line).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..util.validation import ParameterError

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


def cmd_run(args: argparse.Namespace) -> int:
    from ..scenarios.outputs import write_run
    from ..scenarios.scenario import load_scenario, resolve_scenario_arg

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


def cmd_warmup(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from . import warmup as W
    arms = W.check_arms(args.arm)
    t0 = time.perf_counter()
    bar = tqdm(total=2 * len(arms), unit="unit", desc="warmup", file=sys.stderr,
               disable=None)

    def done(arm: str, width: int, seconds: float, skipped: str) -> None:
        bar.update(1)
        bar.write(f"{arm}: skipped ({skipped})" if skipped else
                  f"{arm}: {width}-lane engine ready ({seconds:.1f} s)", file=sys.stderr)

    rows = W.warmup(arms, jobs=max(1, int(args.jobs)), progress=done)
    bar.close()
    warm = sorted({a for a, _, _, why in rows if not why})
    print(f"warmed {len(warm)} arm(s) in {time.perf_counter() - t0:.0f} s; compiled units "
          f"cached in {W.where()}")
    return 0


def default_out(path: Path, name: str) -> Path:
    """``results/<name>`` for a shipped scenario or a file named after its scenario, else
    ``results/<file stem>-<name>``: an edited copy of a scenario does not land in the
    folder of the scenario it was copied from."""
    stem = path.stem
    return Path("results") / (name if stem == name else f"{stem}-{name}")


def cmd_plot(args: argparse.Namespace) -> int:
    import numpy as np

    from ..records.trajectory import Trajectory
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
    from ..records import plotting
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
    folder = resources.files("ltsmc.scenarios") / "shipped"
    return {p.name[:-5]: p for p in sorted(folder.iterdir(), key=lambda p: p.name)
            if p.name.endswith(".toml")}


def cmd_arm(args: argparse.Namespace) -> int:
    from ..arms import Arm, load
    from ..records.arm_figures import chain_figure, chain_table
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


def cmd_scenarios(args: argparse.Namespace) -> int:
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


def cmd_laws(args: argparse.Namespace) -> int:
    from ..controllers.catalogue import law_list, law_page
    if args.name:
        sys.stdout.write(law_page(args.name))
    elif args.json:
        from ..controllers.catalogue import law_rows
        print(json.dumps(law_rows(), indent=1))
    else:
        sys.stdout.write(law_list())
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ..paper.reproduce import reproduce

    reproduce(Path(args.out), quick=args.quick, progress=not args.quiet)
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    from ..tuning.run import run_tuning
    from ..tuning.suite import is_suite, run_suite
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


def cmd_study(args: argparse.Namespace) -> int:
    from ..studies import run_study, shipped_studies

    if args.list:
        print("\n".join(shipped_studies()))
        return 0
    if not args.study:
        raise ParameterError("study", "name a study file or a shipped study (--list)",
                             show_value=False)
    if args.workers < 1:
        raise ParameterError("--workers", "must be an integer >= 1", args.workers)
    from ..studies.run import StudyInterrupted
    try:
        rep = run_study(args.study, Path(args.out) if args.out else None,
                        workers=args.workers, resume=args.resume, scheduler=args.scheduler,
                        quiet=args.quiet, figures=not args.no_figures)
    except StudyInterrupted as err:
        print(str(err), file=sys.stderr)
        return 130
    print(f"{rep['runs_stored']} runs stored ({rep['skipped_runs']} resumed, "
          f"{rep['retried']} retries, {rep['failed_runs']} failed) in "
          f"{rep.get('wall_s', 0.0):.1f} s; summary: {rep['out']}/summary.html")
    return EXIT_FAILED if rep["failed_runs"] else 0


def cmd_chatter(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..studies.chattering import chattering_study, write_chattering
    for key, values in (("--frequency", args.frequency), ("--dt", args.dt)):
        if not all(v > 0 for v in values):
            raise ParameterError(key, "must be numbers > 0", values)
    if not args.duration > 1.0:
        raise ParameterError("--duration", "must be > 1 s (the last second is analysed)",
                             args.duration)
    bar = tqdm(total=len(args.dt) * (1 + len(args.frequency)), unit="run",
               desc="chatter", file=sys.stderr, disable=None)
    rows, modes = chattering_study(args.arm, tuple(args.frequency), tuple(args.dt),
                                   args.duration, progress=lambda i, total: bar.update(1),
                                   switching=args.switching, phi=args.phi)
    bar.close()
    paths = write_chattering(rows, modes, args.out, args.arm,
                             law=f"{args.switching}-SMC")
    print(paths["md"].read_text(encoding="utf-8"))
    print(f"written: {', '.join(str(p) for p in paths.values())}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from ..bench import format_report, run_bench
    from ..bench.arm import format_arm_report, run_arm_bench

    if args.cold:
        if args.arm:
            raise ParameterError("--cold", "times both dynamics providers on shipped "
                                 "scenarios of its own; leave out --arm", args.arm)
        from ..bench.cold import cold_compile, format_cold_report
        rows = cold_compile(progress=None if args.json else
                            (lambda m: print(m, file=sys.stderr, flush=True)))
        print(json.dumps(rows, indent=2) if args.json else format_cold_report(rows))
        return 0
    if args.arm:
        r = run_arm_bench(args.arm, repeat=max(1, args.repeat), with_rtb=not args.no_rtb,
                          batch=args.batch, duration=args.duration, threads=args.threads,
                          fused=not args.no_fused)
        print(json.dumps(r, indent=2) if args.json else format_arm_report(r))
        return 0
    for key in ("batch", "threads", "repeat"):
        if getattr(args, key) < 1 and not (key == "batch" and args.arm):
            raise ParameterError(f"--{key}", "must be an integer >= 1", getattr(args, key))
    if not args.duration > 0:
        raise ParameterError("--duration", "must be > 0", args.duration)
    result = run_bench(batch=args.batch, duration=args.duration, threads=args.threads,
                       repeat=args.repeat, with_rtb=not args.no_rtb,
                       with_processes=not args.no_processes, progress=not args.json,
                       fused=not args.no_fused)
    print(json.dumps(result, indent=2) if args.json else format_report(result))
    return 0
