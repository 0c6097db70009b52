"""The arm kernels of :mod:`ltsmc.arms._rbd` compiled with numba, over a batch of runs.

Each run of the batch is one lane: the loop over runs calls the very functions numpy runs
(``_rbd``), on one-lane views, so the compiled and numpy results agree to the last bit
except where libm and numpy differ (``tanh`` of the smoothed Coulomb friction).  The
disk cache is keyed by a hash of the kernel sources, as the engine's is.
"""

from __future__ import annotations


import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..util.kernelcache import LLVM_OPTIONS_LOCK, compile_lock, kernel_cache, source_digest
from . import _rbd as R

__all__ = ["inverse_dynamics", "forward_dynamics", "mass_matrix"]


def _digest() -> str:
    return source_digest(b"default-llvm-options")


def _fd_loop_py(pa, mdh, n, q, qd, tau, qdd):
    W = np.zeros((R.NW, n, 1))
    M = np.zeros((n, n, 1))
    zero = np.zeros((n, 1))
    for c in range(q.shape[1]):
        R.forward_dynamics(pa[:, c:c + 1], mdh, n, q[:, c:c + 1], qd[:, c:c + 1],
                           tau[:, c:c + 1], qdd[:, c:c + 1], zero, M, W, (0,))


def _id_loop_py(pa, mdh, n, q, qd, qdd, tau):
    W = np.zeros((R.NW, n, 1))
    for c in range(q.shape[1]):
        R.rnea(pa[:, c:c + 1], mdh, n, q[:, c:c + 1], qd[:, c:c + 1], qdd[:, c:c + 1], 1.0,
               1.0, tau[:, c:c + 1], W, (0,))


def _mm_loop_py(pa, mdh, n, q, M):
    W = np.zeros((R.NW, n, 1))
    for c in range(q.shape[1]):
        R.transforms(pa[:, c:c + 1], mdh, n, q[:, c:c + 1], W, (0,))
        R.crba(pa[:, c:c + 1], n, M[:, :, c:c + 1], W, (0,))


_CACHE = f"arms-{_digest()}"
with kernel_cache(_CACHE):
    _jit = numba.njit(cache=True, nogil=True, error_model="numpy")
    _fd_loop, _id_loop, _mm_loop = _jit(_fd_loop_py), _jit(_id_loop_py), _jit(_mm_loop_py)


def _lanes(params: NDArray, *xs: ArrayLike) -> tuple[NDArray, ...]:
    """The parameters as one column per state, then each ``(B, n)`` input as ``(n, B)``."""
    ls = [np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=np.float64)).T) for x in xs]
    pa = np.ascontiguousarray(np.broadcast_to(params[:, None] if params.ndim == 1 else params.T,
                                              (params.shape[-1], ls[0].shape[1])))
    return (pa, *ls)


def _run(dispatcher, args):
    # numba's default LLVM options: under the former PUMA kernel's inlining and alias-check
    # budget these loops gave wrong results for batches > 1 once the URDF
    # branch was added to link_transform (measured; the plain compile is correct and the
    # tests check it bit for bit against numpy)
    sig = tuple(numba.typeof(a) for a in args)
    if sig not in dispatcher.overloads:
        # one process compiles, the others load its result; never under another thread's
        # LLVM options (under the arm kernels' budget these loops compiled wrongly)
        with LLVM_OPTIONS_LOCK, compile_lock(_CACHE):
            dispatcher.compile(sig)
    dispatcher(*args)


def forward_dynamics(arm, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> NDArray:
    """``arm.forward_dynamics`` for ``(B, n)`` arrays, compiled."""
    pa, ql, qdl, tl = _lanes(arm.params, q, qd, tau)
    out = np.empty_like(ql)
    _run(_fd_loop, (pa, arm.description.mdh, arm.n, ql, qdl, tl, out))
    return out.T


def inverse_dynamics(arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> NDArray:
    """``arm.inverse_dynamics`` for ``(B, n)`` arrays, compiled."""
    pa, ql, qdl, al = _lanes(arm.params, q, qd, qdd)
    out = np.empty_like(ql)
    _run(_id_loop, (pa, arm.description.mdh, arm.n, ql, qdl, al, out))
    return out.T


def mass_matrix(arm, q: ArrayLike) -> NDArray:
    """``arm.mass_matrix`` for ``(B, n)`` arrays, compiled, ``(B, n, n)``."""
    pa, ql = _lanes(arm.params, q)
    out = np.empty((arm.n, arm.n, ql.shape[1]))
    _run(_mm_loop, (pa, arm.description.mdh, arm.n, ql, out))
    return np.moveaxis(out, -1, 0)
