"""Independent simulations of the reproduction run side by side, one thread per core."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from typing import TypeVar

__all__ = ["side_by_side"]

T = TypeVar("T")
R = TypeVar("R")


def side_by_side(fn: Callable[[T], R], items: Iterable[T], threads: int | None = None
                 ) -> Iterable[R]:
    """``fn(item)`` for every item, on up to ``threads`` threads (default: one per core),
    yielded in the items' order as each becomes available.

    The compiled kernels release the GIL, so independent runs of one small batch each
    (most of the reproduction's: one run, or a few seeds, one block of lanes) use both
    cores instead of one.  Every run is computed exactly as alone, so the results do not
    depend on ``threads``.  The first error raised by ``fn`` is raised here."""
    items = list(items)
    threads = max(1, min(int(threads or os.cpu_count() or 1), len(items)))
    if threads == 1:
        yield from (fn(x) for x in items)
        return
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(threads) as pool:
        futures = [pool.submit(fn, x) for x in items]
        try:
            for f in futures:
                yield f.result()
        finally:
            for f in futures:
                f.cancel()
