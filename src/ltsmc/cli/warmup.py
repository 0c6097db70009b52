"""``ltsmc warmup``: compile the engine's law-independent units for the shipped arms.

The split engine (:mod:`ltsmc.controllers.buffer`) compiles, once per machine, a *core* per arm shape
and block width, a *plant* unit per plant provider (rigid or elastic; its friction is read
at run time) and a
*model-ops* unit per nominal model; each law then compiles alone in seconds.  ``warmup``
builds those units ahead of time, for every shipped arm (or the ones named) and both
block widths the engine chooses (16 lanes for a batch of at most 32 runs, 64 beyond), by
running each arm's shipped SMC scenario for two samples: the same call, and so the same
compiled signature, as a real run.  The arms compile side
by side in worker processes (numba compiles one function at a time per process).
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable

from ..engine import blocks
from ..util.kernelcache import cache_base

__all__ = ["ARMS", "check_arms", "warm_arm", "warmup"]

#: the shipped arms and the shipped scenario whose plant and SMC warm each
ARMS = {"puma560": "paper-smc", "planar-2": "planar-2-smc", "puma560-6": "puma560-6-smc",
        "panda": "panda-smc", "ur5": "ur5-real-quintic"}


def warm_arm(arm: str, width: int) -> tuple[str, int, float, str]:
    """Compile (or load) the core, plant and model-ops units of ``arm`` at ``width``
    lanes, and SMC's law unit beside them: two samples of its shipped scenario.  Returns
    ``(arm, width, seconds, why it was skipped or "")``: an arm whose scenario needs a package
    that is not installed (the UR5's URDF comes with example-robot-data) is skipped with
    that one line, not raised across the process boundary."""
    from ..util.validation import ParameterError
    from ..scenarios.scenario import load_scenario, shipped_scenario_path
    t0 = time.perf_counter()
    try:
        sc = load_scenario(shipped_scenario_path(ARMS[arm]))
    except (ParameterError, ImportError) as err:
        return arm, width, time.perf_counter() - t0, str(err).splitlines()[0]
    batch = 1 if width <= blocks.SMALL_BATCH else blocks.SMALL_BATCH + 1
    sc = sc.replace({"simulation.duration": 2 * sc.simulation.control_dt,
                     "simulation.batch": batch, "simulation.record": "metrics"})
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc.run_metrics(threads=1, raise_on_failure=False)
    return arm, width, time.perf_counter() - t0, ""


def check_arms(arms: list[str] | None) -> list[str]:
    """``arms`` (None: every shipped arm), each checked against :data:`ARMS`."""
    from ..util.validation import ParameterError
    arms = list(ARMS) if not arms else list(arms)
    bad = [a for a in arms if a not in ARMS]
    if bad:
        raise ParameterError("--arm", "must be one of " + ", ".join(ARMS), bad[0])
    return arms


def warmup(arms: list[str] | None = None, jobs: int = 2,
           progress: Callable[[str, int, float, str], None] | None = None
           ) -> list[tuple[str, int, float, str]]:
    """Warm ``arms`` (default: every shipped arm) at both block widths in ``jobs`` worker
    processes; ``progress(arm, width, seconds, skipped)`` is called as each finishes.
    Returns the finished ``(arm, width, seconds, skipped)`` (:func:`warm_arm`) in order
    of completion."""
    arms = check_arms(arms)
    work = [(a, w) for a in arms for w in (blocks.LANES, blocks.NARROW)]
    done = []
    if jobs <= 1:
        for a, w in work:
            done.append(warm_arm(a, w))
            if progress:
                progress(*done[-1])
        return done
    import multiprocessing as mp
    with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn")) as pool:
        futures = [pool.submit(warm_arm, a, w) for a, w in work]
        for f in as_completed(futures):
            done.append(f.result())
            if progress:
                progress(*done[-1])
    return done


def where() -> str:
    """The folder the compiled units are cached in."""
    return cache_base()
