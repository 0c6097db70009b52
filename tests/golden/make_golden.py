"""Write ``trajectories.json``: today's trajectories at named times, pinned before a redesign.

Run from the repository root with the code whose results are to be pinned::

    python tests/golden/make_golden.py                 # rewrite the whole file
    python tests/golden/make_golden.py --append NAME   # pin a newly shipped scenario
    python tests/golden/make_golden.py --repin NAME "why"   # pin one case anew
    python tests/golden/make_golden.py --append-law TYPE  # pin a newly shipped law

Each case is a shipped scenario (optionally with dotted-key changes), simulated for the
listed runs with the reference (numpy) engine; the file keeps q, qd and tau of every
run at the named times, with 17 significant digits.  ``tests/test_golden.py`` compares
both engines of the current code against it.

Scenarios and laws shipped after the pin (cases with an ``added_at`` commit) were appended
with the reference engine of that commit (``--append``, ``--append-law``: the paper's noisy
experiment under the law's defaults), so that they too are pinned from then on;
the cases pinned first keep the values of the commit named at the top of the file.  A case
pinned anew (``--repin``, only for a reason that is not a change of result: e.g. inputs
that depended on the machine) keeps its ``repinned_at`` commit and the reason.  A
scenario shorter than the last named time keeps its own ``times`` (those it reaches).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path, shipped_scenarios

HERE = Path(__file__).resolve().parent
TIMES = (0.5, 1.0, 1.001, 1.2, 1.5, 2.0, 3.0, 5.0, 7.5, 10.0)
NOISE = {"disturbance.type": "band-limited-white-noise", "disturbance.rms": 2.0}

# (case name, shipped scenario, changes, runs)
EXTRA = [
    ("super-twisting-noise", "paper-smc-noise", {"controller.type": "super-twisting"}, [0, 1]),
    ("adaptive-smc-noise", "paper-smc-noise", {"controller.type": "adaptive-smc"}, [0, 1]),
    ("computed-torque-noise", "paper-smc-noise", {"controller.type": "computed-torque"}, [0, 1]),
    ("smc-sign-noise", "paper-smc-noise", {"controller.switching": "sign"}, [0]),
    ("smc-tanh-pid-sum", "paper-smc-noise", {"controller.switching": "tanh",
                                             "controller.surface": "pid",
                                             "controller.integral": "sum"}, [0]),
    ("smc-tolerance-payload", "paper-smc-noise", {"uncertainty.type": "tolerance",
                                                  "uncertainty.payload": 2.0}, [0, 1, 2]),
    ("ltsmc-scale-measurement", "paper-ltsmc-noise", {
        "uncertainty.type": "scale", "uncertainty.factor": 1.2,
        "measurement.type": "white", "measurement.q_std": 1e-4,
        "measurement.qd_std": 1e-3}, [0, 1]),
    ("ltsmc-sat-substeps-3", "paper-ltsmc-noise", {"controller.switching": "sat",
                                                   "simulation.substeps": 3}, [0]),
    ("adaptive-quintic", "paper-smc", {"controller.type": "adaptive-smc",
                                       "reference.type": "quintic"}, [0]),
    ("smc-sine", "paper-smc", {"reference.type": "sine"}, [0]),
]


def cases():
    for name in shipped_scenarios():
        yield name, name, {}, [0, 1]
    yield from EXTRA


def build(base: str, changes: dict):
    sc = load_scenario(shipped_scenario_path(base))
    return sc.replace(changes) if changes else sc


def pin(base: str, changes: dict, runs: list[int]) -> dict:
    """One case: the reference engine's q, qd, tau at the named times the run reaches."""
    sc = build(base, changes)
    traj = sc.run(runs=runs, engine_name="reference", record_every=1)
    times = [t for t in TIMES if t <= sc.simulation.duration]
    idx = [int(round(t / sc.simulation.control_dt)) for t in times]
    case = {"base": base, "changes": changes, "runs": runs}
    if times != list(TIMES):
        case["times"] = times
    case.update(q=np.asarray(traj.q[:, idx]).tolist(), qd=np.asarray(traj.qd[:, idx]).tolist(),
                tau=np.asarray(traj.tau[:, idx]).tolist())
    return case


def _commit() -> str:
    return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                          cwd=HERE).stdout.strip()


def main(argv: list[str]) -> None:
    path = HERE / "trajectories.json"
    if argv[:1] == ["--repin"]:
        out = json.loads(path.read_text())
        name, why = argv[1], " ".join(argv[2:])
        if not why:
            raise SystemExit("--repin NAME REASON: say why the pinned values change")
        old = out["cases"][name]
        keep = {k: v for k, v in old.items() if k not in ("q", "qd", "tau", "times")}
        out["cases"][name] = {**keep, **pin(old["base"], old["changes"], old["runs"]),
                              "repinned_at": _commit(), "repin_reason": why}
        print(name, flush=True)
    elif argv[:1] == ["--append-law"]:
        out = json.loads(path.read_text())
        for law in argv[1:]:         # the paper's noisy experiment under the new law
            out["cases"][f"{law}-noise"] = {
                **pin("paper-smc-noise", {"controller.type": law}, [0, 1]),
                "added_at": _commit()}
            print(law, flush=True)
    elif argv[:1] == ["--append"]:
        out = json.loads(path.read_text())
        for name in argv[1:]:
            out["cases"][name] = {**pin(name, {}, [0, 1]), "added_at": _commit()}
            print(name, flush=True)
    else:
        out = {"commit": _commit(), "times": list(TIMES), "engine": "reference", "cases": {}}
        for name, base, changes, runs in cases():
            out["cases"][name] = pin(base, changes, runs)
            print(name, flush=True)
    path.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
