"""``ltsmc bench --arm``: an arm's forward dynamics per evaluation and its closed loop,
side by side in one process (the paper's kernel rows are :mod:`ltsmc.bench`).

Rows: the compiled forward dynamics over a batch of states, the numpy path, and baselines
(roboticstoolbox's ``accel`` per state from Python, when installed; Pinocchio's ``aba`` is
not built here); with ``--batch`` the closed loop of the arm's shipped ``<arm>-smc``
scenario, metrics included, and the same work run by a *user's* copy of the shipped SMC
law (the law interface, compiled outside the shipped set) to show that a user's law runs
at the shipped laws' speed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numba.extending import register_jitable

from ..util.validation import ParameterError
from . import _best
from ..controllers import SMC
from ..controllers import interface as law

__all__ = ["run_arm_bench", "format_arm_report"]

_SW, _SURF, _UNITS, _INTEG = 0, 1, 2, 3       # SMC's options (controllers.smc)


@register_jitable(error_model="numpy")
def user_smc_law(c, g, m, d, lanes):
    """SMC's law as a user would write it in a file of their own (the same arithmetic as
    the shipped ``smc_law_n``, so the two rows do the same work)."""
    for i in range(c.n):
        for l in lanes:
            e = c.r[i] - c.q[i, l]
            ed = c.rd[i] - c.qd[i, l]
            integral = law.integrate_error(c.o[_INTEG], c.st[i, l], e, c.dt)
            lam = g.lam[i, l]
            k_i = 0.25 * lam * lam * c.o[_SURF]
            s = lam * e + ed + k_i * integral
            c.sn[i, l] = integral
            m.S[i, l] = s
            m.A[i, l] = c.rdd[i] + lam * ed + k_i * e
            m.RB[i, l] = (g.K[i, l] * law.switch(c.o[_SW], s, g.phi[i, l], c.allow_tanh)
                          + g.K_D[i, l] * s)
    law.sliding_output(m, c, g.K, c.o[_UNITS], d.S, d.V, d.eta, lanes)


@dataclass(frozen=True)
class UserSMC(SMC):
    """SMC with :func:`user_smc_law`: not a shipped law to the engine."""

    law_n = staticmethod(user_smc_law)


def run_arm_bench(name: str, states: int = 4000, repeat: int = 3,
                  with_rtb: bool = True, batch: int = 0, duration: float = 10.0,
                  threads: int = 2, fused: bool = True) -> dict[str, Any]:
    """Forward dynamics of one arm, per evaluation, side by side in one process: the
    compiled kernels over a batch of ``states``, the numpy path, and baselines
    (roboticstoolbox's ``accel`` per state from Python; Pinocchio's ``aba`` is not built
    here and is reported absent).  With ``batch`` > 0 also the closed loop: ``batch`` runs
    x ``duration`` s of the arm's shipped ``<name>-smc`` scenario (SMC with its
    disturbance), metrics included, timed once after a warm-up run."""
    from ..arms import Arm, compiled, load

    arm = load(name)
    if not isinstance(arm, Arm):
        raise ParameterError("--arm", "needs a generic arm (puma560-akb is the explicit "
                             "model the main bench measures)", name)
    rng = np.random.default_rng(0)
    q, qd, tau = (rng.uniform(-2, 2, (states, arm.n)) for _ in range(3))
    compiled.forward_dynamics(arm, q, qd, tau)     # compile or load from the cache
    per = {"compiled_fd_us": _best(lambda: compiled.forward_dynamics(arm, q, qd, tau),
                                   repeat) / states * 1e6,
           "numpy_fd_us": _best(lambda: arm.forward_dynamics(q, qd, tau), repeat)
           / states * 1e6}
    rtb = "not asked for"
    if with_rtb:
        try:
            from ..arms.interop import to_roboticstoolbox
            robot = to_roboticstoolbox(arm.description)
        except ImportError:
            rtb = "not installed (pip install ltsmc[rtb])"
        else:
            rtb = "measured"
            k = min(states, 200)

            def loop() -> None:
                for i in range(k):
                    robot.accel(q[i], qd[i], tau[i])
            per["rtb_accel_us"] = _best(loop, repeat) / k * 1e6
    ratios = {f"{k} / compiled_fd_us": v / per["compiled_fd_us"] for k, v in per.items()
              if k != "compiled_fd_us"}
    out = {"arm": name, "n": arm.n, "states": states, "repeat": repeat,
           "per_evaluation_us": per, "ratios": ratios, "pinocchio": "not measured"}
    out["roboticstoolbox"] = rtb
    if batch > 0:
        from dataclasses import replace

        from ..scenarios.scenario import load_scenario, shipped_scenario_path
        sc = load_scenario(shipped_scenario_path(f"{name}-smc")).replace(
            {"simulation.duration": duration, "simulation.batch": batch})
        rows = {}
        laws = [("shipped SMC", sc.controller, "fast")]
        if fused:                 # the same law on the fused kernel (compiled once)
            laws.append(("shipped SMC, fused kernel", sc.controller, "fused"))
        for label, ctrl, eng in (*laws,
                            ("user's copy of SMC", UserSMC(**{
                                f.name: getattr(sc.controller, f.name)
                                for f in fields(sc.controller) if f.init}), "fast")):
            run = replace(sc, controller=ctrl)
            # compile / load from the cache: a short run of the same law (Scenario.replace
            # rebuilds the controller from the table, i.e. the shipped SMC, so the law is
            # put back; without it the user law's timed run included its compile)
            replace(sc.replace({"simulation.duration": 0.1}), controller=ctrl).run_metrics(
                threads=threads, engine_name=eng)
            t0 = time.perf_counter()
            run.run_metrics(threads=threads, engine_name=eng)
            rows[label] = time.perf_counter() - t0
        wall = rows["shipped SMC"]
        out["closed_loop"] = {"scenario": f"{name}-smc", "batch": batch,
                              "duration_s": duration, "threads": threads, "wall_s": wall,
                              "run_seconds_per_wall_second": batch * duration / wall,
                              "user_law_wall_s": rows["user's copy of SMC"],
                              "user_law / shipped": rows["user's copy of SMC"] / wall,
                              **({"fused_wall_s": rows["shipped SMC, fused kernel"],
                                  "split / fused": wall / rows["shipped SMC, fused kernel"]}
                                 if fused else {}),
                              "us_per_run_step_per_thread": wall * threads
                              / (batch * duration / sc.simulation.control_dt) * 1e6}
    return out


def format_arm_report(r: dict[str, Any]) -> str:
    lines = [f"ltsmc bench --arm {r['arm']}: forward dynamics, n = {r['n']}, "
             f"{r['states']} states, best of {r['repeat']}", "",
             f"{'row':<34}{'us per evaluation':>18}"]
    lines += [f"{k:<34}{v:>18.3f}" for k, v in r["per_evaluation_us"].items()]
    lines += ["", f"{'ratio':<44}{'value':>10}"]
    lines += [f"{k:<44}{v:>10.3g}" for k, v in r["ratios"].items()]
    lines.append(f"pinocchio: {r['pinocchio']}; roboticstoolbox: {r['roboticstoolbox']}")
    c = r.get("closed_loop")
    if c:
        lines += ["", f"closed loop {c['scenario']}: {c['batch']} runs x {c['duration_s']:g} s "
                  f"on {c['threads']} threads, metrics included: {c['wall_s']:.1f} s "
                  f"({c['run_seconds_per_wall_second']:.0f} run-seconds per second, "
                  f"{c['us_per_run_step_per_thread']:.2f} us per run-step and thread)",
                  f"the same work with a user's copy of the SMC law: "
                  f"{c['user_law_wall_s']:.1f} s ({c['user_law / shipped']:.2f} x the shipped)"]
        if "fused_wall_s" in c:
            lines.append(f"the same work on the fused kernel (one per law): "
                         f"{c['fused_wall_s']:.1f} s (split / fused {c['split / fused']:.2f})")
    return "\n".join(lines)
