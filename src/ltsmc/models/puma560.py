"""PUMA 560, joints 1-3: the Armstrong-Khatib-Burdick explicit dynamic model.

Sources
-------
* B. Armstrong, O. Khatib, J. Burdick, "The Explicit Dynamic Model and Inertial Parameters
  of the PUMA 560 Arm", Proc. IEEE ICRA 1986, pp. 510-518 (equations and constants).
* The project's specification ``puma560-explicit-model.md`` (the transcription used here,
  with the m22 ``cos q3`` correction of its §7.1, and the "link-consistent" refit of §8.3).

Scope and assumptions
---------------------
Only joints 1-3 move; the wrist joints 4-6 are locked at zero and their links are lumped
into link 3.  Rigid links, no friction, no motor gyroscopic torques.  The motor/drive
inertias Im1..Im3 (joint side) are on the diagonal of M.

Units and sign conventions
--------------------------
* Angles in rad, velocities in rad/s, torques in N m, inertias in kg m^2; the gravity
  constants g1..g5 are in N m (g = 9.81 m/s^2 already included).
* Modified (Craig) DH frames as in AKB and Corke's ``mdl_puma560akb``; z0 points up,
  gravity acts along -z0.  At q = 0 the upper arm is horizontal along +x0 and the forearm
  points up ("L" pose).  Positive q2 lowers the upper arm; positive q3 tips the forearm
  forward and down.
* ``G(q)`` is the torque the joints must supply to hold the arm still: it sits on the same
  side as ``M qdd`` (as roboticstoolbox's ``gravload``).  G(0) = (0, -36.951, 0.249) N m.
* Equation form: ``tau = M(q) qdd + B(q) v_B + C(q) v_C + G(q)`` with
  ``v_B = [qd1 qd2, qd1 qd3, qd2 qd3]`` and ``v_C = [qd1^2, qd2^2, qd3^2]``.
* roboticstoolbox's built-in ``models.DH.Puma560`` is a mirrored standard-DH arm with other
  ("consensus") constants: ``q_std = -q_AKB`` and ``tau_std = -tau_AKB`` for joints 1-3.

Arrays are batch-first: every method takes arrays whose last axis has length 3 and any
leading axes, which broadcast against the leading axes of the model's parameter array.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..util.validation import ParameterError
from . import _puma560_formulas as F

__all__ = ["Puma560", "Puma560Constants", "POSES"]

#: Geometry of the wrist centre (m), modified-DH table of the model spec §3.1.
A2, A3, D23, D4 = 0.4318, -0.0203, 0.2435 - 0.0934, 0.4331
GRAVITY = 9.81  # m/s^2, as in AKB's gravity constants

#: Named poses (rad), AKB joint convention.
POSES: dict[str, tuple[float, float, float]] = {
    "zero": (0.0, 0.0, 0.0),          # "L" shape: upper arm horizontal, forearm up
    "ready": (0.0, -np.pi / 2, np.pi / 2),   # arm straight up
    "stretched": (0.0, 0.0, np.pi / 2),      # arm horizontal along x0
}


@dataclass(frozen=True)
class Puma560Constants:
    """Lumped constants of the explicit model (AKB 1986).

    Inertial constants ``I*`` and motor inertias ``Im*`` in kg m^2, gravity constants
    ``g*`` in N m.  Defaults are the published values; :meth:`tolerances` gives AKB's
    stated ± measurement tolerances (a band, not a standard deviation).
    """

    Im1: float = 1.14     # motor + drive inertia, joint 1 (±0.27)
    Im2: float = 4.71     # motor + drive inertia, joint 2 (±0.54)
    Im3: float = 0.827    # motor + drive inertia, joint 3 (±0.093)
    I1: float = 1.43      # constant part of m11 (link data suggest 1.553, spec §7.5)
    I2: float = 1.75
    I3: float = 1.38      # cos^2 q2 coefficient of m11 (link data suggest 1.602, spec §7.5)
    I4: float = 0.69
    I5: float = 0.372
    I6: float = 0.333
    I7: float = 0.298
    I8: float = -0.134
    I9: float = 0.0238
    I10: float = -0.0213
    I11: float = -0.0142
    I12: float = -0.011
    I13: float = -0.00379
    I15: float = 0.00125
    I16: float = 0.00124
    I18: float = 0.000431
    I21: float = -0.0001
    I22: float = -0.000058
    g1: float = -37.2
    g2: float = -8.44
    g3: float = 1.02
    g4: float = 0.249
    g5: float = -0.0282

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ParameterError(f.name, "must be a number", v)
            if not np.isfinite(v):
                raise ParameterError(f.name, "must be finite", v)
            object.__setattr__(self, f.name, float(v))

    # -- named sets -------------------------------------------------------------------
    @classmethod
    def published(cls) -> "Puma560Constants":
        """AKB's published constants (the model the SMC literature uses)."""
        return cls()

    @classmethod
    def link_consistent(cls) -> "Puma560Constants":
        """Constants refitted to the link-level model with Izz3 = 0.066 (spec §8.3).

        The explicit equations evaluated with these constants reproduce roboticstoolbox's
        recursive Newton-Euler torques of the link-level AKB arm (Corke's
        ``mdl_puma560akb``), up to the 5 printed digits.  Useful as a deliberately
        different "true plant".
        """
        return cls(I1=1.5533, I2=1.7481, I3=1.6019, I4=0.69031, I5=0.37213, I6=0.31374,
                   I7=0.29857, I8=-0.13406, I9=0.023751, I10=-0.021348, I11=-0.014198,
                   I12=-0.010957, I13=-0.0038088, g1=-37.235, g2=-8.4543, g3=1.0242,
                   g4=0.24893)

    @classmethod
    def tolerances(cls) -> "Puma560Constants":
        """AKB's ± tolerance of each constant (same units as the constants)."""
        return cls(Im1=0.27, Im2=0.54, Im3=0.093, I1=0.05, I2=0.07, I3=0.05, I4=0.02,
                   I5=0.031, I6=0.016, I7=0.029, I8=0.014, I9=0.012, I10=0.0022,
                   I11=0.0070, I12=0.0011, I13=0.0009, I15=0.0003, I16=0.0003,
                   I18=0.00013, I21=0.0006, I22=0.000015, g1=0.5, g2=0.20, g3=0.50,
                   g4=0.025, g5=0.0056)

    @classmethod
    def named(cls, name: str) -> "Puma560Constants":
        """``"published"`` or ``"link-consistent"``."""
        table = {"published": cls.published, "link-consistent": cls.link_consistent}
        if name not in table:
            raise ParameterError("constants", 'must be "published" or "link-consistent"', name)
        return table[name]()

    # -- conversions ------------------------------------------------------------------
    def as_array(self) -> NDArray[np.float64]:
        """Parameter vector in the order of ``PARAM_NAMES``."""
        return np.array([getattr(self, n) for n in F.PARAM_NAMES], dtype=np.float64)

    @classmethod
    def from_array(cls, p: ArrayLike) -> "Puma560Constants":
        a = np.asarray(p, dtype=np.float64)
        if a.shape != (F.N_PARAMS,):
            raise ParameterError("constants", f"must have shape ({F.N_PARAMS},)", a.shape)
        return cls(**dict(zip(F.PARAM_NAMES, a.tolist())))

    def with_overrides(self, **overrides: float) -> "Puma560Constants":
        """A copy with some constants replaced; unknown names are an error."""
        for k in overrides:
            if k not in F.PARAM_NAMES:
                raise ParameterError(f"overrides.{k}", "is not a constant of the model", k,
                                     show_value=False)
        return replace(self, **overrides)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    def draw_within_tolerance(self, rng: np.random.Generator, factor: float = 1.0
                              ) -> "Puma560Constants":
        """A uniform draw within ``factor`` times the published ± band around these values."""
        tol = self.tolerances().as_array()
        p = self.as_array() + factor * tol * rng.uniform(-1.0, 1.0, size=tol.shape)
        return self.from_array(p)

    def with_payload(self, mass: float) -> "Puma560Constants":
        """These constants plus a point mass (kg) at the wrist centre (frame 4 origin).

        The point mass lies at ``p(q)`` with horizontal reach ``rho = a2 c2 + a3 c23 +
        d4 s23``, lateral offset ``d2 + d3`` and height ``z = -a2 s2 - a3 s23 + d4 c23``;
        its inertia ``m J^T J`` and gravity ``m g dz/dq`` fall exactly on the explicit
        model's basis, so the payload is an increment of the lumped constants (the same
        increments as the link-level formulas of spec §8.5 with m_w += mass).  Verified
        against roboticstoolbox's RNE in the test suite.
        """
        m = float(mass)
        if not np.isfinite(m) or m < 0:
            raise ParameterError("payload", "must be >= 0 and finite (kg)", mass)
        inc = {
            "I1": m * (D23**2 + A3**2), "I2": m * A2**2, "I3": m * A2**2,
            "I4": m * D23 * A2, "I5": m * A2 * D4, "I6": m * (A3**2 + D4**2),
            "I7": m * (D4**2 - A3**2), "I8": -m * D23 * D4, "I10": 2 * m * A3 * D4,
            "I12": m * A2 * A3, "I13": m * D23 * A3,
            "g1": -GRAVITY * A2 * m, "g2": -GRAVITY * D4 * m, "g4": -GRAVITY * A3 * m,
        }
        return replace(self, **{k: getattr(self, k) + v for k, v in inc.items()})

    def scaled(self, factor: float) -> "Puma560Constants":
        """All inertias (I*, Im*) multiplied by ``factor``; gravity constants unchanged."""
        p = self.as_array()
        inertial = np.array([not n.startswith("g") for n in F.PARAM_NAMES])
        p[inertial] *= factor
        return self.from_array(p)


PARAM_NAMES = F.PARAM_NAMES


def _as_joint_array(name: str, x: ArrayLike) -> NDArray[np.float64]:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(name, "must be an array of numbers", x, show_value=False) from None
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ParameterError(name, "must have a trailing axis of length 3 (joints 1-3)",
                             a.shape)
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "must be finite (NaN or infinity found)", "non-finite",
                             show_value=False)
    return a


def _split(a: NDArray[np.float64]):
    return a[..., 0], a[..., 1], a[..., 2]


class Puma560:
    """The explicit model of PUMA 560 joints 1-3, batch-first.

    Parameters
    ----------
    constants
        A :class:`Puma560Constants` (default: published), or an array of parameter
        vectors of shape ``(..., 26)`` in the order of ``PARAM_NAMES`` (one plant per
        leading index, e.g. a batch of perturbed plants).

    Examples
    --------
    >>> m = Puma560()
    >>> m.mass_matrix([0.0, 0.0, 0.0]).round(4)[0]
    array([ 3.928 , -0.1106, -0.1344])
    """

    name = "puma560"
    n_joints = 3

    def __init__(self, constants: Puma560Constants | ArrayLike | None = None):
        if constants is None:
            constants = Puma560Constants.published()
        if isinstance(constants, Puma560Constants):
            params = constants.as_array()
        else:
            params = np.asarray(constants, dtype=np.float64)
            if params.ndim == 0 or params.shape[-1] != F.N_PARAMS:
                raise ParameterError("constants", f"must have a trailing axis of {F.N_PARAMS}",
                                     params.shape)
            if not np.all(np.isfinite(params)):
                raise ParameterError("constants", "must be finite", "non-finite",
                                     show_value=False)
        self.params: NDArray[np.float64] = params
        self.params.setflags(write=False)

    @classmethod
    def stack(cls, constants: list[Puma560Constants]) -> "Puma560":
        """One model holding a batch of plants, one per entry of ``constants``."""
        return cls(np.stack([c.as_array() for c in constants]))

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.params.shape[:-1]

    def constants(self) -> Puma560Constants:
        """The constants, for a model holding a single plant."""
        if self.params.ndim != 1:
            raise ValueError("constants() needs a single plant; this model holds a batch")
        return Puma560Constants.from_array(self.params)

    def __repr__(self) -> str:
        return f"Puma560(batch_shape={self.batch_shape})"

    # -- internals --------------------------------------------------------------------
    def _p(self):
        return np.moveaxis(self.params, -1, 0)

    def _terms(self, q: NDArray[np.float64]):
        return F.terms(self._p(), ..., q[..., 1], q[..., 2])

    # -- public API -------------------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> NDArray[np.float64]:
        """Inertia matrix M(q), shape ``(..., 3, 3)``, symmetric positive definite."""
        q = _as_joint_array("q", q)
        t = self._terms(q)
        m11, m12, m13, m22, m23, m33 = np.broadcast_arrays(*t[:6])
        return np.stack([np.stack([m11, m12, m13], -1),
                         np.stack([m12, m22, m23], -1),
                         np.stack([m13, m23, m33], -1)], -2)

    def coriolis_matrix(self, q: ArrayLike) -> NDArray[np.float64]:
        """Coriolis matrix B(q), shape ``(..., 3, 3)``; columns multiply
        ``[qd1 qd2, qd1 qd3, qd2 qd3]``."""
        q = _as_joint_array("q", q)
        t = self._terms(q)
        b112, b113, b123, b223 = np.broadcast_arrays(*t[6:10])
        z = np.zeros_like(b112)
        return np.stack([np.stack([b112, b113, b123], -1),
                         np.stack([z, z, b223], -1),
                         np.stack([z, z, z], -1)], -2)

    def centrifugal_matrix(self, q: ArrayLike) -> NDArray[np.float64]:
        """Centrifugal matrix C(q), shape ``(..., 3, 3)``; columns multiply
        ``[qd1^2, qd2^2, qd3^2]``."""
        q = _as_joint_array("q", q)
        t = self._terms(q)
        c12, c13, c21, c23, c31, c32 = np.broadcast_arrays(*t[10:16])
        z = np.zeros_like(c12)
        return np.stack([np.stack([z, c12, c13], -1),
                         np.stack([c21, z, c23], -1),
                         np.stack([c31, c32, z], -1)], -2)

    def gravity(self, q: ArrayLike) -> NDArray[np.float64]:
        """Gravity (holding) torque G(q) in N m, shape ``(..., 3)``."""
        q = _as_joint_array("q", q)
        return np.stack(np.broadcast_arrays(*self._terms(q)[16:19]), -1)

    def bias(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """``N(q, qd) = B v_B + C v_C + G`` in N m, shape ``(..., 3)``."""
        q = _as_joint_array("q", q)
        qd = _as_joint_array("qd", qd)
        return np.stack(np.broadcast_arrays(*F.bias(self._terms(q), *_split(qd))), -1)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike
                         ) -> NDArray[np.float64]:
        """Joint torque ``tau = M qdd + N`` in N m, shape ``(..., 3)``."""
        q = _as_joint_array("q", q)
        qd = _as_joint_array("qd", qd)
        qdd = _as_joint_array("qdd", qdd)
        out = F.inverse_dynamics(self._p(), ..., *_split(q), *_split(qd), *_split(qdd))
        return np.stack(np.broadcast_arrays(*out), -1)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike
                         ) -> NDArray[np.float64]:
        """Joint acceleration ``qdd = M^-1 (tau - N)`` in rad/s^2, shape ``(..., 3)``."""
        q = _as_joint_array("q", q)
        qd = _as_joint_array("qd", qd)
        tau = _as_joint_array("tau", tau)
        out = F.forward_dynamics(self._p(), ..., q[..., 1], q[..., 2], *_split(qd), *_split(tau))
        return np.stack(np.broadcast_arrays(*out), -1)

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """``T = 1/2 qd^T M(q) qd`` in J, shape ``(...)``."""
        q = _as_joint_array("q", q)
        qd = _as_joint_array("qd", qd)
        mq = F.mass_times(self._terms(q), *_split(qd))
        return 0.5 * (qd[..., 0] * mq[0] + qd[..., 1] * mq[1] + qd[..., 2] * mq[2])

    def potential_energy(self, q: ArrayLike) -> NDArray[np.float64]:
        """Potential energy in J (zero at q = 0) whose gradient is ``G(q)``, shape ``(...)``."""
        q = _as_joint_array("q", q)
        p = self._p()
        return F.potential(p, ..., q[..., 1], q[..., 2]) - F.potential(p, ..., 0.0, 0.0)

    def energy(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """Total mechanical energy ``T + P`` in J."""
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    def describe(self) -> dict[str, Any]:
        return {"model": self.name, "batch_shape": list(self.batch_shape)}
