"""How a batch is cut into blocks of lanes and chunks of runs, and the LLVM options under
which ltsmc's units compile (used by both loops and by the compile machinery)."""

from __future__ import annotations

from ..util.validation import ParameterError


class NotCompiledError(ParameterError):
    """The controller's law cannot run in the compiled engine (one line, naming why)."""

    def __init__(self, problem: str):
        super().__init__("engine", problem, show_value=False)


N_OPTIONS = 5          # options tuples are padded to this length (one kernel signature)
LANES = 64             # runs per block of the compiled kernel (simulate(lanes=...))
WIDTHS = (8, 16, 32, 64)   # the block widths a caller may ask for
NARROW = 16            # the block of a small batch (at most SMALL_BATCH runs)
SMALL_BATCH = 32


#: the environment variable that fixes the default block width for every batch (one of
#: WIDTHS): one set of compiled units then serves small and large batches alike (the test
#: suite sets 16); results do not depend on it
WIDTH_ENV = "LTSMC_LANES"


def fixed_width() -> int | None:
    """The block width ``$LTSMC_LANES`` (:data:`WIDTH_ENV`) fixes for every batch, or None
    when it is not set; a value not in :data:`WIDTHS` is an error naming them."""
    import os
    fixed = os.environ.get(WIDTH_ENV)
    if not fixed:
        return None
    if fixed not in {str(w) for w in WIDTHS}:
        raise ParameterError(WIDTH_ENV, "must be one of " + ", ".join(
            str(w) for w in WIDTHS) + " (runs per block of the compiled engine)", fixed)
    return int(fixed)


def block_width(n_runs: int) -> int:
    """The block width of a batch of ``n_runs`` when the caller names none: a block
    computes all its lanes however few runs it holds, so a small batch runs in blocks of
    :data:`NARROW` (measured on the paper's SMC, one thread, 2.0 GHz EPYC: 0.32 us per
    run-step at 16 lanes against 0.23 us at 64, so one run costs 5.2 us per step instead
    of 15 us, and 32 runs fill two 16-lane blocks, one per core), a larger one in blocks of
    :data:`LANES`; ``$LTSMC_LANES`` (:data:`WIDTH_ENV`), when set, for every batch.
    Results do not depend on it."""
    fixed = fixed_width()
    if fixed is not None:
        return fixed
    return NARROW if n_runs <= SMALL_BATCH else LANES



_LLVM_OPTIONS = ("-inline-threshold=400000", "-runtime-memory-check-threshold=1024",
                 "-memory-check-merge-threshold=1024",
                 "-pragma-vectorize-memory-check-threshold=1024",
                 "-vectorize-memory-check-threshold=1024")
_LLVM_DEFAULTS = ("-inline-threshold=250", "-runtime-memory-check-threshold=8",
                  "-memory-check-merge-threshold=100",
                  "-pragma-vectorize-memory-check-threshold=128",
                  "-vectorize-memory-check-threshold=128")


def run_chunks(one, chunks: list[tuple[int, int]], threads: int) -> None:
    """``one(lo, hi)`` for every chunk of runs, on up to ``threads`` threads (the kernels
    release the GIL); the first error raised in a chunk is raised here."""
    threads = max(1, min(int(threads), len(chunks)))
    if threads == 1:
        for lo, hi in chunks:
            one(lo, hi)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(threads) as pool:
        for f in [pool.submit(one, lo, hi) for lo, hi in chunks]:
            f.result()


def chunks_for(n_runs: int, threads: int, keep_tau: bool, size: int, lanes: int = LANES
               ) -> list[tuple[int, int]]:
    """Run ranges for :func:`run_chunks`: when each keeps a full-rate torque buffer
    (``keep_tau``), chunks of whole blocks of at most ``size`` runs, small enough that
    every thread has one; else one range of whole blocks of ``lanes`` runs per thread."""
    if keep_tau:                    # at most ``size``, and enough chunks for the threads
        share = -(-n_runs // max(1, int(threads)))
        size = max(lanes, min(size, -(-share // lanes) * lanes))
        return [(lo, min(n_runs, lo + size)) for lo in range(0, n_runs, size)]
    n_blocks = -(-n_runs // lanes)
    per = -(-n_blocks // max(1, int(threads))) * lanes
    return [(lo, min(n_runs, lo + per)) for lo in range(0, n_runs, per)]
