"""The batch-first Python API of an arm: ``M(q)``, bias, inverse and forward dynamics.

:class:`Arm` evaluates the shared kernels of ``_rbd`` with numpy (one vectorised pass
over the batch per joint); the compiled engine runs the same functions per run.
:class:`ExplicitArm` gives the paper's explicit PUMA 560 model the same interface.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..util.validation import ParameterError
from . import _kinematics as K
from . import _rbd as R
from ._fixed import inverse_transform, matmul, matvec, rotate_inertia
from .description import ArmDescription, Link, combine_inertia

__all__ = ["Arm", "ExplicitArm", "lock_joints", "JOINT_RANGE_DEG", "DH_JOINT_RANGE_DEG",
           "AKB_FROM_DH_SIGN", "akb_range_from_dh"]

Array = NDArray[np.float64]

#: Joint ranges of the PUMA 560 (joints 1-3), degrees, as Corke's model gives them
#: (roboticstoolbox-python, ``models/DH/Puma560.py``, ``qlim``; also in puma560-6.toml):
#: in *his* standard-DH joint convention ``q_std``, not in the explicit model's.
DH_JOINT_RANGE_DEG: tuple[tuple[float, float], ...] = ((-160.0, 160.0), (-45.0, 225.0),
                                                       (-225.0, 45.0))
#: ``q_AKB = sign * q_std`` per joint (joints 1-3): the explicit model's arm is the mirror
#: of Corke's standard-DH PUMA (model spec §3.1 and §8.4).  Checked in tests/test_arms.py
#: against the ``puma560-6`` arm: only this sign vector makes its gravity torques and
#: inertia matrix agree with the explicit model's (within the two parameter sets' gap).
AKB_FROM_DH_SIGN: tuple[float, float, float] = (-1.0, -1.0, -1.0)


def akb_range_from_dh(dh_range, sign=AKB_FROM_DH_SIGN) -> tuple[tuple[float, float], ...]:
    """Joint ranges ``(lo, hi)`` in the AKB convention from ranges in the DH convention.

    Parameters
    ----------
    dh_range
        ``(lo, hi)`` per joint, in the standard-DH convention (any unit).
    sign
        ``q_AKB = sign * q_std`` per joint.

    Returns
    -------
    tuple of (lo, hi)
        The mapped interval per joint (a sign of -1 swaps and negates its ends).
    """
    out = []
    for (lo, hi), s in zip(dh_range, sign):
        a, b = sorted((s * lo, s * hi))
        out.append((a + 0.0, b + 0.0))          # + 0.0: no -0.0
    return tuple(out)


#: The PUMA 560's joint ranges in the explicit (AKB) model's convention, degrees: joint 2
#: stops at +45 deg (arm lowered) and joint 3 at +225 deg.  ``ExplicitArm.qlim``.
JOINT_RANGE_DEG: tuple[tuple[float, float], ...] = akb_range_from_dh(DH_JOINT_RANGE_DEG)


class _Batch:
    """Inputs of shape ``(n,)`` or ``(..., n)`` as lane-major ``(n, B)`` arrays."""

    def __init__(self, n: int, **arrays: ArrayLike):
        conv = {}
        for key, x in arrays.items():
            a = np.asarray(x, dtype=np.float64)
            if a.ndim == 0 or a.shape[-1] != n:
                raise ParameterError(key, f"must have a trailing axis of n = {n} (the arm's "
                                     "joints)", a.shape)
            if not np.all(np.isfinite(a)):
                raise ParameterError(key, "must be finite", "non-finite", show_value=False)
            conv[key] = a
        shape = np.broadcast_shapes(*(a.shape[:-1] for a in conv.values()))
        self.shape = shape
        self.size = int(np.prod(shape)) if shape else 1
        self.lanes = {k: np.ascontiguousarray(
            np.broadcast_to(a, shape + (n,)).reshape(self.size, n).T) for k, a in conv.items()}

    def out(self, lane_major: Array) -> Array:
        """``(..., B)`` lane-major result back to ``shape + (...)``."""
        moved = np.moveaxis(lane_major, -1, 0)
        return moved.reshape(self.shape + moved.shape[1:])


class Arm:
    """A serial arm with its dynamics, batch-first.

    Parameters
    ----------
    description
        The arm (:class:`ArmDescription`, e.g. from :func:`ltsmc.arms.load`).

    Examples
    --------
    >>> from ltsmc import arms
    >>> arm = arms.load("planar-2")
    >>> arm.n, arm.joint_names
    (2, ('shoulder', 'elbow'))
    >>> arm.mass_matrix([0.0, 0.0]).round(3)
    array([[2.666, 0.833],
           [0.833, 0.333]])
    """

    def __init__(self, description: ArmDescription):
        self.description = description
        self.params: Array = description.params()
        self.params.setflags(write=False)

    @property
    def name(self) -> str:
        return self.description.name

    @property
    def n(self) -> int:
        return self.description.n

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.description.joint_names

    @property
    def qlim(self) -> Array:
        """Joint ranges, ``(n, 2)`` rad."""
        return np.array([ln.qlim for ln in self.description.links])

    def __repr__(self) -> str:
        return f"Arm({self.name!r}, n={self.n}, convention={self.description.convention!r})"

    # -- internals --------------------------------------------------------------------
    def _pa(self, size: int) -> Array:
        return np.broadcast_to(self.params[:, None], (self.params.size, size))

    def _work(self, size: int) -> Array:
        return np.zeros((R.NW, self.n, size))

    def _rnea(self, q, qd, qdd, gravity: float, friction: float) -> Array:
        b = _Batch(self.n, q=q, qd=qd, qdd=qdd)
        tau = np.empty((self.n, b.size))
        R.rnea(self._pa(b.size), self.description.mdh, self.n, b.lanes["q"], b.lanes["qd"],
               b.lanes["qdd"], gravity, friction, tau, self._work(b.size), (slice(None),))
        return b.out(tau)

    # -- public API -------------------------------------------------------------------
    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Array:
        """``tau = M(q) qdd + C(q, qd) qd + G(q) + F(qd)`` by RNEA, shape ``(..., n)``."""
        return self._rnea(q, qd, qdd, 1.0, 1.0)

    def bias(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """``C(q, qd) qd + G(q)`` plus friction where the arm has it, ``(..., n)``."""
        q = np.asarray(q, dtype=np.float64)
        return self._rnea(q, qd, np.zeros(q.shape), 1.0, 1.0)

    def gravity_torque(self, q: ArrayLike) -> Array:
        """``G(q)``, the torque that holds the arm still against gravity, ``(..., n)``."""
        q = np.asarray(q, dtype=np.float64)
        z = np.zeros(q.shape)
        return self._rnea(q, z, z, 1.0, 0.0)

    def mass_matrix(self, q: ArrayLike) -> Array:
        """``M(q)`` by CRBA (armature on the diagonal), shape ``(..., n, n)``."""
        b = _Batch(self.n, q=q)
        W = self._work(b.size)
        M = np.empty((self.n, self.n, b.size))
        pa = self._pa(b.size)
        R.transforms(pa, self.description.mdh, self.n, b.lanes["q"], W, (slice(None),))
        R.crba(pa, self.n, M, W, (slice(None),))
        return b.out(M)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Array:
        """``qdd = M(q)^-1 (tau - C qd - G - F)`` by RNEA + CRBA + Cholesky, ``(..., n)``."""
        b = _Batch(self.n, q=q, qd=qd, tau=tau)
        qdd = np.empty((self.n, b.size))
        R.forward_dynamics(self._pa(b.size), self.description.mdh, self.n, b.lanes["q"],
                           b.lanes["qd"], b.lanes["tau"], qdd, np.zeros((self.n, b.size)),
                           np.empty((self.n, self.n, b.size)), self._work(b.size),
                           (slice(None),))
        return b.out(qdd)

    def link_poses(self, q: ArrayLike) -> Array:
        """Base-frame pose of each link frame, ``(..., n, 4, 4)``."""
        b = _Batch(self.n, q=q)
        X = np.empty((12, self.n, b.size))
        K.kinematics(self._pa(b.size), self.description.mdh, self.n, b.lanes["q"], X,
                     self._work(b.size), (slice(None),))
        T = np.zeros((b.size, self.n, 4, 4))
        T[..., :3, :3] = np.moveaxis(X[:9], (0, 1, 2), (2, 1, 0)).reshape(b.size, self.n, 3, 3)
        T[..., :3, 3] = np.moveaxis(X[9:12], (0, 1, 2), (2, 1, 0))
        T[..., 3, 3] = 1.0
        return T.reshape(b.shape + (self.n, 4, 4))

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """``1/2 qd^T M(q) qd`` (armature included), J."""
        qd = np.asarray(qd, dtype=np.float64)
        return 0.5 * np.einsum("...i,...ij,...j->...", qd, self.mass_matrix(q), qd)

    def potential_energy(self, q: ArrayLike) -> Array:
        """``-sum_i m_i g . c_i(q)`` (zero at the base origin), J."""
        T = self.link_poses(q)
        com = np.array([ln.com for ln in self.description.links])          # (n, 3)
        mass = np.array([ln.mass for ln in self.description.links])
        c = np.einsum("...ij,...j->...i", T[..., :3, :3], com) + T[..., :3, 3]
        return -np.einsum("i,...ij,j->...", mass, c, np.array(self.description.gravity))

    def energy(self, q: ArrayLike, qd: ArrayLike) -> Array:
        return self.kinetic_energy(q, qd) + self.potential_energy(q)


class ExplicitArm:
    """The paper's explicit AKB model of PUMA 560 joints 1-3 behind the :class:`Arm`
    interface (``puma560-akb``; ``"puma560"`` is its alias).  No friction.

    Parameters
    ----------
    model
        A :class:`ltsmc.models.Puma560` (default: published constants).
    """

    name = "puma560-akb"
    n = 3
    joint_names = ("waist", "shoulder", "elbow")

    def __init__(self, model=None):
        from ..models import Puma560
        self.model = Puma560() if model is None else model

    def __repr__(self) -> str:
        return "ExplicitArm('puma560-akb', n=3)"

    @property
    def qlim(self) -> Array:
        """Joint ranges, ``(3, 2)`` rad, in the AKB convention (Corke's standard-DH ranges
        mapped through ``q_AKB = -q_std``: :data:`JOINT_RANGE_DEG`)."""
        return np.deg2rad(np.array(JOINT_RANGE_DEG))

    def mass_matrix(self, q: ArrayLike) -> Array:
        return self.model.mass_matrix(q)

    def bias(self, q: ArrayLike, qd: ArrayLike) -> Array:
        return self.model.bias(q, qd)

    def gravity_torque(self, q: ArrayLike) -> Array:
        return self.model.gravity(q)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Array:
        return self.model.inverse_dynamics(q, qd, qdd)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Array:
        return self.model.forward_dynamics(q, qd, tau)

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> Array:
        return self.model.kinetic_energy(q, qd)

    def potential_energy(self, q: ArrayLike) -> Array:
        return self.model.potential_energy(q)

    def energy(self, q: ArrayLike, qd: ArrayLike) -> Array:
        return self.model.energy(q, qd)


def lock_joints(desc: ArmDescription, keep: int, angles: list[float] | None = None
                ) -> ArmDescription:
    """The arm with joints ``keep+1 .. n`` locked at ``angles`` (default 0): their links
    are folded rigidly into link ``keep`` (mass, COM and inertia combined with the
    parallel-axis theorem).  The explicit PUMA model is the 6-joint arm locked this way at
    ``keep = 3``."""
    n = desc.n
    if not 1 <= keep <= n:
        raise ParameterError("keep", f"must be in 1..{n}", keep)
    if keep == n:
        return desc
    q = np.zeros(n)
    if angles is not None:
        q[keep:] = np.asarray(angles, dtype=np.float64)
    poses = Arm(desc).link_poses(q)
    base = poses[keep - 1]
    inv = inverse_transform(base)
    last = desc.links[keep - 1]
    parts = [(last.mass, np.array(last.com), last.inertia_matrix())]
    for j in range(keep, n):
        ln = desc.links[j]
        T = matmul(inv, poses[j])
        Rj, pj = T[:3, :3], T[:3, 3]
        parts.append((ln.mass, matvec(Rj, ln.com) + pj,
                      rotate_inertia(Rj, ln.inertia_matrix())))
    mass, com, inertia = combine_inertia(parts)
    merged = Link(name=last.name, a=last.a, alpha=last.alpha, d=last.d, offset=last.offset,
                  mass=mass, com=tuple(com), inertia=(inertia[0, 0], inertia[1, 1],
                                                      inertia[2, 2], inertia[0, 1],
                                                      inertia[1, 2], inertia[0, 2]),
                  armature=last.armature, viscous=last.viscous, coulomb=last.coulomb,
                  qlim=last.qlim, effort=last.effort, origin=last.origin, axis=last.axis)
    return ArmDescription(name=f"{desc.name}-locked-{keep}", links=desc.links[:keep - 1]
                          + (merged,), convention=desc.convention, gravity=desc.gravity,
                          coulomb_velocity=desc.coulomb_velocity, source=desc.source)
