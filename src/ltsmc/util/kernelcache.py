"""The folders of ltsmc's compiled-kernel disk caches: where they are, compiling under
one, and removing those no code version uses any more.

Each compiled kernel (the PUMA engine, the arm kernels, each user law) caches into a folder
of its own, named by a prefix and a hash of the sources it is built from; see
:func:`kernel_cache`.
"""

from __future__ import annotations

import os
import threading
from contextlib import contextmanager

import numba

__all__ = ["cache_base", "kernel_cache", "compile_lock", "source_digest",
           "prune_kernel_caches", "CACHE_KEEP_DAYS", "LLVM_OPTIONS_LOCK"]

#: LLVM's options are process-wide: a compile that sets its own (the arm kernels') and one
#: that needs the defaults (``arms.compiled``) must not overlap; the threads of a tuning
#: compile their laws' kernels side by side (numba's lock covers only its compile step)
LLVM_OPTIONS_LOCK = threading.RLock()

# numba's cache folder (``numba.config.CACHE_DIR``) is process-wide as well, and a dispatcher
# binds to the folder set when it is created: two threads building kernels side by side (a
# tuning's laws) put each other's kernels in the wrong folders, and a warm tuning compiled
# again at random (found 2026-12-20: LTSMC's kernel stored in SMC's folder; a 20-generation
# tuning of the two took 72-94 s warm instead of 8.5 s).  Held for as long as a folder is set.
_CACHE_DIR_LOCK = threading.RLock()


#: a module whose text names one of these holds compiled code (or compiles it): its source
#: is part of the kernels' key (engine/compiling.py builds the cfuncs and names only
#: ``cfunc``: it was left out of the key until a test edited it)
_KERNEL_WORDS = (b"register_jitable", b"njit", b"cfunc", b"overload", b"intrinsic")


def source_digest(*extra: bytes, root=None) -> str:
    """16 hex digits of a hash of numba's version, ``extra`` (compile options) and the
    source of every ltsmc module that holds compiled code (its text names
    ``register_jitable``, ``njit``, ``cfunc``, ``overload`` or ``intrinsic``): a kernel inlines helpers from many modules, and
    numba's own cache checks only the kernel's file.  Found by scanning, so a new module
    of kernel code cannot be left out of the key by a list that forgot it.  This module
    names the words only to scan for them and holds no compiled code, so it is left
    out (an edit of its folder handling recompiled every kernel).  ``root``: another copy
    of the package to hash (the tests'; default this one)."""
    import hashlib
    from pathlib import Path
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    h = hashlib.sha1(numba.__version__.encode())
    for e in extra:
        h.update(e)
    here = (root / "util" / "kernelcache.py").resolve()
    for f in sorted(root.rglob("*.py")):
        if f.resolve() == here:
            continue
        text = f.read_bytes()
        if any(w in text for w in _KERNEL_WORDS):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(text)
    return h.hexdigest()[:16]


def cache_base() -> str:
    """The folder of ltsmc's kernel caches: ``$NUMBA_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/ltsmc`` or ``~/.cache/ltsmc``."""
    return os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "ltsmc")


@contextmanager
def kernel_cache(folder: str):
    """Compile under numba's disk cache in ``folder`` (a name in :func:`cache_base`, or a
    path), one folder at a time in a process (threads wait for each other), touched so
    that :func:`prune_kernel_caches` sees it in use; creating a folder (a new code
    version) prunes the unused ones beside it.  Numba's disk cache
    checks only a kernel's own file, not the helpers it inlines; each kernel's folder is
    keyed by a hash of all of them, so an edited formula never runs from a stale kernel."""
    path = folder if os.path.isabs(folder) else os.path.join(cache_base(), folder)
    new = not os.path.isdir(path)
    try:
        os.makedirs(path, exist_ok=True)
        os.utime(path)
    except OSError:            # a read-only cache: numba falls back to no caching
        new = False
    if new:                    # new code compiles here: old versions' folders may go
        prune_kernel_caches(os.path.dirname(path))
    with _CACHE_DIR_LOCK:      # one folder at a time in this process (see the lock)
        old = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = path
        try:
            yield
        finally:
            numba.config.CACHE_DIR = old


@contextmanager
def compile_lock(folder: str):
    """Hold an exclusive lock on ``folder``'s kernels (a file lock, across processes) while
    a kernel of it compiles or loads: a second process that needs the same kernel at the
    same time (the test suite's two workers, two studies) waits and then loads the first's
    cached result instead of compiling it again.  Without ``fcntl`` (Windows) or where the
    folder cannot be written, nothing is locked."""
    try:
        import fcntl
    except ImportError:                     # pragma: no cover - not POSIX
        yield
        return
    path = folder if os.path.isabs(folder) else os.path.join(cache_base(), folder)
    try:
        fd = os.open(os.path.join(path, ".compile.lock"), os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)                        # closing releases the lock


CACHE_KEEP_DAYS = 30.0
_CACHE_PREFIXES = ("numba-", "arms-", "arm-loop-", "user-law-", "bench-", "core-", "ops-",
                   "law-", "plant-")


def prune_kernel_caches(base: str | None = None, keep_days: float = CACHE_KEEP_DAYS
                        ) -> list[str]:
    """Remove the kernel-cache folders (a prefix of :data:`_CACHE_PREFIXES` and 16 hex
    digits) not used for ``keep_days``; return their names.  Every code version compiles
    into folders of its own (:func:`kernel_cache` touches them on use), so the folders of
    versions no longer run would otherwise pile up (96 MB after a day of development)."""
    import shutil
    import time
    base = base or cache_base()
    cutoff = time.time() - keep_days * 86400.0
    gone = []
    try:
        entries = list(os.scandir(base))
    except OSError:
        return gone
    for e in entries:
        pre = next((p for p in _CACHE_PREFIXES if e.name.startswith(p)), None)
        tail = e.name[len(pre):] if pre else ""
        if pre is None or len(tail) != 16 or any(c not in "0123456789abcdef" for c in tail):
            continue
        try:
            if e.is_dir(follow_symlinks=False) and e.stat().st_mtime < cutoff:
                shutil.rmtree(e.path, ignore_errors=True)
                gone.append(e.name)
        except OSError:
            continue
    return gone
