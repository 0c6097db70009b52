"""Small vector and matrix products in a fixed order of IEEE operations.

An arm's parameter vector is built from its file with a few 3-vector and 3x3 products
(parallel-axis shifts, rotated inertias, merged links).  numpy's ``@`` hands those to the
BLAS, whose kernels are chosen by the CPU and may fuse or reorder the sums: measured, the
Panda's parameters differ in their last bits between OpenBLAS's Prescott and Haswell
kernels on one machine, and the Panda's SMC trajectory (chattering inside its boundary
layer) turns a last-bit difference of one inertia into 4e-3 rad within a second.  These
functions sum left to right in plain elementwise arithmetic, so the same file gives the
same bits on every machine.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["dot", "matmul", "rotate_inertia", "inverse_transform", "matvec"]


def dot(a: NDArray, b: NDArray) -> float:
    """``a . b`` of two 1-D vectors, summed left to right."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    s = 0.0
    for x, y in zip(a.tolist(), b.tolist()):
        s = s + x * y
    return s


def matmul(a: NDArray, b: NDArray) -> NDArray[np.float64]:
    """``a @ b`` of two 2-D matrices, each entry summed left to right."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    out = a[:, :1] * b[:1, :]
    for k in range(1, a.shape[1]):
        out = out + a[:, k:k + 1] * b[k:k + 1, :]
    return out


def matvec(a: NDArray, v: NDArray) -> NDArray[np.float64]:
    """``a @ v`` of a 2-D matrix and a 1-D vector, summed left to right."""
    return matmul(a, np.asarray(v, dtype=np.float64)[:, None])[:, 0]


def rotate_inertia(R: NDArray, inertia: NDArray) -> NDArray[np.float64]:
    """``R I R^T``: an inertia tensor expressed in the frame that ``R`` rotates into."""
    R = np.asarray(R, dtype=np.float64)
    return matmul(matmul(R, inertia), R.T)


def inverse_transform(T: NDArray) -> NDArray[np.float64]:
    """The inverse of a 4x4 homogeneous rigid transform: ``[R^T, -R^T p]``."""
    T = np.asarray(T, dtype=np.float64)
    Rt = T[:3, :3].T.copy()
    out = np.eye(4)
    out[:3, :3] = Rt
    out[:3, 3] = -matvec(Rt, T[:3, 3])
    return out
