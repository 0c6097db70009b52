"""The runs of ``ltsmc reproduce``: which shipped scenarios, under which conditions and
for how long (read by the runner, :mod:`ltsmc.paper.reproduce`, and by the report
that describes them)."""

from __future__ import annotations

from dataclasses import dataclass

from ..engine.blocks import NARROW

__all__ = ["Run", "RUNS", "QUICK_DURATION", "ROBUST_SEEDS", "ROBUST_CONDITIONS",
           "CONTINUOUS_RUNS", "CONTINUOUS_MAX_EVALS", "LONG_RUN", "LONG_DURATION", "LANES"]


@dataclass(frozen=True)
class Run:
    scenario: str   # shipped scenario name
    label: str      # legend / table label
    group: str      # "paper" or the sensitivity group


RUNS: tuple[Run, ...] = (
    Run("paper-smc", "SMC", "paper"),
    Run("paper-ltsmc", "LTSMC", "paper"),
    Run("paper-smc-noise", "SMC", "paper-noise"),
    Run("paper-ltsmc-noise", "LTSMC", "paper-noise"),
    Run("ltsmc-kalpha-0.25", "K_alpha = 0.25", "K_alpha"),
    Run("paper-ltsmc", "K_alpha = 0.5", "K_alpha"),
    Run("ltsmc-kalpha-1.0", "K_alpha = 1", "K_alpha"),
    Run("ltsmc-kalpha-10.0", "K_alpha = 10", "K_alpha"),
    Run("paper-ltsmc", "abs-clip", "alpha_law"),
    Run("ltsmc-alpha-clip", "clip", "alpha_law"),
    Run("ltsmc-alpha-normalized", "normalized", "alpha_law"),
    Run("ltsmc-alpha-tanh", "tanh", "alpha_law"),
    Run("paper-smc", "SMC (torque units)", "SMC variants"),
    Run("smc-acceleration-units", "SMC (acceleration units)", "SMC variants"),
    Run("smc-fast-reaching", "SMC fast reaching (K_D = 50 1/s)", "SMC variants"),
    Run("smc-noise-dt-0.01", "SMC, noise held 0.01 s", "noise sample time"),
    Run("ltsmc-noise-dt-0.01", "LTSMC, noise held 0.01 s", "noise sample time"),
    Run("smc-dt-0.1ms", "SMC, control_dt 0.1 ms", "control_dt"),
    Run("ltsmc-dt-0.1ms", "LTSMC, control_dt 0.1 ms", "control_dt"),
    Run("smc-sign", "SMC sign", "switching"),
    Run("ltsmc-sat", "LTSMC sat", "switching"),
    Run("smc-sign-noise", "SMC sign, 40 % disturbance", "switching"),
    Run("ltsmc-sat-noise", "LTSMC sat, 40 % disturbance", "switching"),
    Run("smc-pid-surface", "SMC, PID surface", "readings"),
    Run("ltsmc-alpha-unbounded", "LTSMC, alpha unbounded (eq. 41 literal)", "readings"),
    Run("ltsmc-alpha-unbounded-k10", "LTSMC, alpha unbounded, K_alpha = 10", "readings"),
    Run("ltsmc-alpha-boundary-layer", "LTSMC, alpha on the boundary layer", "readings"),
    Run("smc-paper-likely", "SMC, lam = ln 9 / 0.40 s, accel. units", "readings"),
    Run("ltsmc-paper-likely", "LTSMC, same gains", "readings"),
    Run("ltsmc-paper-likely-alpha", "LTSMC, same gains, alpha held 0.83", "readings"),
    Run("smc-step-in-range", "SMC, step 0.5 rad", "in joint range"),
    Run("ltsmc-step-in-range", "LTSMC, step 0.5 rad", "in joint range"),
)

QUICK_DURATION = 3.0


ROBUST_SEEDS = 50
ROBUST_CONDITIONS: tuple[tuple[str, dict], ...] = (
    ("nominal plant", {}),
    ("plant within the ± band", {"uncertainty.type": "tolerance", "uncertainty.factor": 1.0}),
    ("2 kg payload at the wrist", {"uncertainty.payload": 2.0}),
    ("measurement noise (1e-4 rad, 1e-3 rad/s)", {"measurement.type": "white",
                                                  "measurement.q_std": 1e-4,
                                                  "measurement.qd_std": 1e-3}),
)

CONTINUOUS_RUNS = ("paper-smc-noise", "paper-ltsmc-noise", "paper-ltsmc")
CONTINUOUS_MAX_EVALS = 2000

LONG_RUN = "paper-smc-long"     # the paper's SMC run long enough to see joint 2 reach
LONG_DURATION = 30.0

#: the block width of every compiled run of ``ltsmc reproduce`` (its single runs, and its
#: batches of 50 seeds, 4 blocks of 16): one core, plant, model and law unit per law,
#: where the width each batch would pick (16 for one run, 64 for 50) compiled the paper's
#: units twice (on an empty cache 13 s more, and a second core aside, on the 2-core
#: first-generation EPYC; the 50-seed batches run 1-2 s longer at 16).  Results do not
#: depend on the width.
LANES = NARROW
