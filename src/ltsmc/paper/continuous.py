"""The paper's scenarios in continuous time with a variable-step solver.

Simulink integrates a model like the paper's with ode45 (Dormand-Prince RK45, relative
tolerance 1e-3 by default) unless told otherwise, the controller evaluated at every solver
stage rather than held over a sample.  :func:`continuous_run` does the same with scipy's
``solve_ivp(method="RK45")``: state ``(q, q̇, I)`` with ``dI/dt = e`` (the continuous error
integral of SMC's PID surface and of LTSMC's tuning law), the disturbance the same held
values as the sampled-data run 0, integrated one hold interval at a time (the input jumps
at their edges).  A sign law in sliding mode makes the step size collapse; the run stops
after ``max_evals`` evaluations and reports where (``stalled_at``).
"""

from __future__ import annotations

import time

import numpy as np

from ..util.validation import ParameterError
from ..models import Puma560
from ..engine.inputs import run_streams
from ..engine.numpy_loop import numpy_lanes
from ..scenarios.scenario import Scenario

__all__ = ["continuous_run"]


class _Stalled(Exception):
    pass


def continuous_run(sc: Scenario, t_end: float | None = None, rtol: float = 1e-3,
                   atol: float = 1e-6, max_evals: int = 20000,
                   output_dt: float = 1e-3) -> dict:
    """Integrate ``sc`` (run 0) in continuous time; see the module docstring.

    Returns a dict with the solver's step times ``t_steps`` and the controller torque there
    (``tau_steps``), a dense output on a grid of ``output_dt`` (``t``, ``q``, ``tau``, ``e``),
    ``evals`` (right-hand-side evaluations), ``stalled_at`` (time at which ``max_evals``
    was reached, else None) and ``wall_s``."""
    ctrl = sc.controller
    kind = sc.resolved["controller"]["type"]
    if kind not in ("smc", "ltsmc") or sc.resolved["controller"].get("integral") != "continuous":
        raise ParameterError("controller", "continuous_run supports SMC and LTSMC with the "
                             "continuous error integral", kind)
    plant = Puma560(sc.plant)
    from ..controllers.interface import EXPLICIT, law_layouts, positional
    from ..controllers.interface import nominal
    law = positional(type(ctrl).law_n, law_layouts(ctrl))
    o, g, nm = ctrl.options(), ctrl.gains_vector()[:, None], nominal(
        EXPLICIT, 3, np.asarray(ctrl.model.params, dtype=np.float64), 1)
    n_dg = ctrl.diagnostics_size()
    t_end = float(sc.simulation.duration if t_end is None else t_end)
    hold = sc.disturbance.sample_time(sc.simulation.control_dt)
    n_held = int(np.ceil(t_end / hold)) + 1
    d_vals = sc.disturbance.values(run_streams(sc.simulation.seed, 0).disturbance, n_held, hold)
    evals = 0
    lanes = numpy_lanes(1)          # run 0 alone: lane by lane, numpy scalars

    def torque(t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, rd, rdd = (a[0] for a in sc.reference.evaluate(np.array([t])))
        st = x[6:9, None].copy()
        tau = np.empty((3, 1))
        dg = np.empty((n_dg, 1))
        law(o, g, nm, 0.0, x[0:3, None], x[3:6, None], r, rd, rdd, st, st.copy(), tau, dg,
            lanes, True)
        return tau[:, 0], r - x[0:3]

    def rhs(t: float, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        nonlocal evals
        evals += 1
        if evals > max_evals:
            raise _Stalled
        tau, e = torque(t, x)
        qdd = plant.forward_dynamics(x[0:3], x[3:6], tau + d)
        return np.concatenate([x[3:6], qdd, e])

    from scipy.integrate import solve_ivp
    jumps = [float(sc.reference.time)] if hasattr(sc.reference, "time") else []
    edges = sorted({*np.arange(0.0, t_end, hold).tolist(), t_end, *jumps})
    edges = [e for e in edges if 0.0 <= e <= t_end]
    x = np.zeros(9)
    t_steps, x_steps, sols = [0.0], [x.copy()], []
    stalled_at = None
    t0 = time.perf_counter()
    for a, b in zip(edges[:-1], edges[1:]):
        d = d_vals[min(int(np.floor(a / hold + 1e-9)), n_held - 1)]
        last = [a, x]

        def f(t, y, d=d):
            out = rhs(t, y, d)
            last[0], last[1] = t, y
            return out
        try:
            sol = solve_ivp(f, (a, b), x, method="RK45", rtol=rtol, atol=atol,
                            dense_output=True)
        except _Stalled:
            stalled_at = float(last[0])
            break
        sols.append((a, b, sol.sol))
        x = sol.y[:, -1]
        t_steps += sol.t[1:].tolist()
        x_steps += [sol.y[:, k] for k in range(1, sol.t.size)]
    wall = time.perf_counter() - t0
    reached = sols[-1][1] if sols else 0.0
    grid = np.arange(0.0, reached + 1e-12, output_dt)
    xs = np.empty((grid.size, 9))
    for k, t in enumerate(grid):
        for a, b, s in sols:
            if a <= t <= b:
                xs[k] = s(t)
                break
    on_grid = [torque(t, xk) for t, xk in zip(grid, xs)]
    tau_grid = np.array([tau for tau, _ in on_grid])
    e_grid = np.array([e for _, e in on_grid])
    tau_steps = np.array([torque(t, xk)[0] for t, xk in zip(t_steps, x_steps)])
    return {"t": grid, "q": xs[:, :3], "tau": tau_grid, "e": e_grid,
            "t_steps": np.asarray(t_steps), "tau_steps": tau_steps, "evals": evals,
            "stalled_at": stalled_at, "reached": reached, "wall_s": wall}
