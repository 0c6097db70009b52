"""The PUMA 560 explicit model, joints 1-3: every formula, written once.

These functions are the single source of the model's equations.  They use only
arithmetic and the branch-free :func:`ltsmc.util.trig.sincos` on *components*, so the same
code runs

* in numpy, where each component is an array over a batch (``q2`` of shape ``(...)``,
  parameters ``p`` of shape ``(n_params, ...)`` read as ``p[I3, ...]``), and
* inside numba-compiled kernels, where each component is a float and ``p`` holds one
  column per run of a block (``p[I3, l]`` for lane ``l``; loads across lanes are
  contiguous, which lets LLVM vectorise a loop over runs).

``c`` is that column index: ``Ellipsis`` in numpy, the lane in the kernels.

Each function is registered with ``numba.extending.register_jitable``, which leaves it a
plain Python function and makes it callable from compiled code.
Nothing here validates input: :class:`ltsmc.models.Puma560` does that at the edge.
Equations and names follow ``puma560-explicit-model.md`` §4 (Armstrong, Khatib & Burdick
1986, with the m22 ``cos q3`` correction of §7.1).
"""

from __future__ import annotations

from numba.extending import register_jitable

from ..util.trig import sincos

# Order of the model constants in a parameter vector ``p``.  Only the constants that enter
# the 3-joint, wrist-locked model are kept (I14, I17, I19, I20, I23, Im4..Im6 only enter the
# wrist rows).
PARAM_NAMES: tuple[str, ...] = (
    "Im1", "Im2", "Im3",
    "I1", "I2", "I3", "I4", "I5", "I6", "I7", "I8", "I9", "I10", "I11", "I12", "I13",
    "I15", "I16", "I18", "I21", "I22",
    "g1", "g2", "g3", "g4", "g5",
)
N_PARAMS = len(PARAM_NAMES)

(IM1, IM2, IM3, I1, I2, I3, I4, I5, I6, I7, I8, I9, I10, I11, I12, I13,
 I15, I16, I18, I21, I22, G1, G2, G3, G4, G5) = range(N_PARAMS)

# Number of values returned by ``terms``.
N_TERMS = 19


@register_jitable(error_model="numpy")
def terms(p, c, q2, q3):
    """Entries of M, B, C and G at (q2, q3); M, B, C, G do not depend on q1.

    Returns
    -------
    tuple
        ``(m11, m12, m13, m22, m23, m33, b112, b113, b123, b223,
        c12, c13, c21, c23, c31, c32, G1, G2, G3)``.
    """
    s2, c2 = sincos(q2)
    s3, c3 = sincos(q3)
    s23, c23 = sincos(q2 + q3)
    s223, c223 = sincos(2.0 * q2 + q3)

    # §4.1 inertia matrix
    m11 = (p[IM1, c] + p[I1, c] + p[I3, c] * c2 * c2 + p[I7, c] * s23 * s23 + p[I10, c] * s23 * c23
           + p[I11, c] * s2 * c2 + p[I21, c] * s23 * s23
           + 2.0 * (p[I5, c] * c2 * s23 + p[I12, c] * c2 * c23 + p[I15, c] * s23 * s23
                    + p[I16, c] * c2 * s23 + p[I22, c] * s23 * c23))
    m12 = p[I4, c] * s2 + p[I8, c] * c23 + p[I9, c] * c2 + p[I13, c] * s23 - p[I18, c] * c23
    m13 = p[I8, c] * c23 + p[I13, c] * s23 - p[I18, c] * c23
    m22 = p[IM2, c] + p[I2, c] + p[I6, c] + 2.0 * (p[I5, c] * s3 + p[I12, c] * c3 + p[I15, c] + p[I16, c] * s3)
    m23 = p[I5, c] * s3 + p[I6, c] + p[I12, c] * c3 + p[I16, c] * s3 + 2.0 * p[I15, c]
    m33 = p[IM3, c] + p[I6, c] + 2.0 * p[I15, c] + 0.0 * q3  # keep the batch shape of q

    # §4.2 Coriolis matrix (columns multiply qd1*qd2, qd1*qd3, qd2*qd3)
    one_m_2s23sq = 1.0 - 2.0 * s23 * s23
    b112 = (2.0 * (-p[I3, c] * s2 * c2 + p[I5, c] * c223 + p[I7, c] * s23 * c23 - p[I12, c] * s223
                   + 2.0 * p[I15, c] * s23 * c23 + p[I16, c] * c223 + p[I21, c] * s23 * c23
                   + p[I22, c] * one_m_2s23sq)
            + p[I10, c] * one_m_2s23sq + p[I11, c] * (1.0 - 2.0 * s2 * s2))
    b113 = (2.0 * (p[I5, c] * c2 * c23 + p[I7, c] * s23 * c23 - p[I12, c] * c2 * s23
                   + 2.0 * p[I15, c] * s23 * c23 + p[I16, c] * c2 * c23 + p[I21, c] * s23 * c23
                   + p[I22, c] * one_m_2s23sq)
            + p[I10, c] * one_m_2s23sq)
    b123 = 2.0 * (-p[I8, c] * s23 + p[I13, c] * c23 + p[I18, c] * s23)
    b223 = 2.0 * (-p[I12, c] * s3 + p[I5, c] * c3 + p[I16, c] * c3)

    # §4.3 centrifugal matrix (columns multiply qd1^2, qd2^2, qd3^2)
    c12 = p[I4, c] * c2 - p[I8, c] * s23 - p[I9, c] * s2 + p[I13, c] * c23 + p[I18, c] * s23
    c13 = 0.5 * b123
    c21 = -0.5 * b112
    c23_ = 0.5 * b223
    c31 = -0.5 * b113
    c32 = -c23_

    # §4.4 gravity (holding torque, same side as M qdd)
    gg1 = 0.0 * q2
    gg3 = p[G2, c] * s23 + p[G4, c] * c23 + p[G5, c] * s23
    gg2 = p[G1, c] * c2 + p[G3, c] * s2 + gg3
    return (m11, m12, m13, m22, m23, m33, b112, b113, b123, b223,
            c12, c13, c21, c23_, c31, c32, gg1, gg2, gg3)


@register_jitable(error_model="numpy")
def potential(p, c, q2, q3):
    """Potential energy (up to a constant) whose gradient is G: ``G = dP/dq``."""
    s2, c2 = sincos(q2)
    s23, c23 = sincos(q2 + q3)
    return p[G1, c] * s2 - p[G3, c] * c2 - (p[G2, c] + p[G5, c]) * c23 + p[G4, c] * s23


@register_jitable(error_model="numpy")
def velocity_torque(t, v0, v1, v2):
    """``B v_B + C v_C`` from the entries ``t`` returned by :func:`terms`."""
    b112, b113, b123, b223 = t[6], t[7], t[8], t[9]
    c12, c13, c21, c23, c31, c32 = t[10], t[11], t[12], t[13], t[14], t[15]
    w0 = b112 * v0 * v1 + b113 * v0 * v2 + b123 * v1 * v2 + c12 * v1 * v1 + c13 * v2 * v2
    w1 = b223 * v1 * v2 + c21 * v0 * v0 + c23 * v2 * v2
    w2 = c31 * v0 * v0 + c32 * v1 * v1
    return w0, w1, w2


@register_jitable(error_model="numpy")
def mass_times(t, a0, a1, a2):
    """``M a`` from the entries ``t`` returned by :func:`terms`."""
    m11, m12, m13, m22, m23, m33 = t[0], t[1], t[2], t[3], t[4], t[5]
    return (m11 * a0 + m12 * a1 + m13 * a2,
            m12 * a0 + m22 * a1 + m23 * a2,
            m13 * a0 + m23 * a1 + m33 * a2)


@register_jitable(error_model="numpy")
def bias(t, v0, v1, v2):
    """``N = B v_B + C v_C + G``."""
    w0, w1, w2 = velocity_torque(t, v0, v1, v2)
    return w0 + t[16], w1 + t[17], w2 + t[18]


@register_jitable(error_model="numpy")
def solve_mass(t, r0, r1, r2):
    """Solve ``M x = r`` for the symmetric positive definite 3x3 M (adjugate / determinant)."""
    a, b, c, d, e, f = t[0], t[1], t[2], t[3], t[4], t[5]
    k11 = d * f - e * e
    k12 = c * e - b * f
    k13 = b * e - c * d
    k22 = a * f - c * c
    k23 = b * c - a * e
    k33 = a * d - b * b
    inv_det = 1.0 / (a * k11 + b * k12 + c * k13)
    return ((k11 * r0 + k12 * r1 + k13 * r2) * inv_det,
            (k12 * r0 + k22 * r1 + k23 * r2) * inv_det,
            (k13 * r0 + k23 * r1 + k33 * r2) * inv_det)


@register_jitable(error_model="numpy")
def inverse_dynamics(p, c, q1, q2, q3, v0, v1, v2, a0, a1, a2):
    """``tau = M(q) a + B v_B + C v_C + G`` (q1 does not enter the model)."""
    t = terms(p, c, q2, q3)
    n0, n1, n2 = bias(t, v0, v1, v2)
    m0, m1, m2 = mass_times(t, a0, a1, a2)
    return m0 + n0, m1 + n1, m2 + n2


@register_jitable(error_model="numpy")
def forward_dynamics(p, c, q2, q3, v0, v1, v2, u0, u1, u2):
    """``qdd = M^-1 (u - B v_B - C v_C - G)``."""
    t = terms(p, c, q2, q3)
    n0, n1, n2 = bias(t, v0, v1, v2)
    return solve_mass(t, u0 - n0, u1 - n1, u2 - n2)
