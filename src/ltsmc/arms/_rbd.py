"""Rigid-body dynamics of a serial arm: RNEA, CRBA and forward dynamics, written once.

The same functions run vectorised over a batch in numpy and over the lanes of a block
inside compiled kernels, in the lane-major style of the PUMA formulas: parameters
``pa[k, c]``, joint values ``q[i, c]``, work arrays ``W[k, i, c]`` and outputs indexed by
the lane ``c``.  The algorithms (:func:`rnea`, :func:`crba`, :func:`cholesky_solve`,
:func:`forward_dynamics`, ...) take ``lanes``, an iterable of lane indices:
``(slice(None),)`` in numpy (one pass over the whole batch) and ``range(nl)`` in a kernel.
Every loop over lanes is the *innermost* loop of a joint's step and its body is
straight-line scalar arithmetic, so LLVM vectorises it across runs (when the kernel's
arrays are views of one block buffer of compile-time width, see ``ltsmc.engine``).
Only scalar arithmetic on the elements is used, so numpy and numba evaluate the same
expressions in the same order, lane by lane.

Spatial-vector algebra (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 2-6) in
link frames.  Each joint ``i`` has a constant motion axis in its own link frame: unit
direction ``u`` through the point ``b``, motion subspace ``S = (u, b x u)``.  For modified
DH (Craig) ``u = z``, ``b = 0``; for standard DH the axis is ``z_{i-1}``, i.e. ``u = (0,
sin alpha, cos alpha)`` through ``b = -(a, d sin alpha, d cos alpha)``.  Velocities are
``(omega, v)`` with ``v`` the velocity of the body point at the frame origin; a rigid
body's inertia about its frame origin is ``(m, h = m c, Ibar = I_c - m [c]x^2)``.

Parameter layout (per joint ``i``, stride :data:`NP`, then the gravity vector)::

    a, cos alpha, sin alpha, d, offset, m, h (3), Ibar (xx yy zz xy yz xz), u (3),
    b x u (3), armature, viscous, coulomb, coulomb velocity, R0 (9, row-major), p0 (3)

``R0, p0`` are used by URDF chains (``mdh = URDF``): the joint frame sits at the fixed
origin (R0, p0) in the parent link frame and rotates about ``u`` (Rodrigues); the child
link frame is the joint frame, as URDF defines it.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from .._trig import sincos

JIT = dict(error_model="numpy")

# parameter offsets within a joint's block
A, CA, SA, D, OFF, MASS, HX, IXX, UX, BUX, ARM, VISC, COUL, VCOUL, R0, P0 = (
    0, 1, 2, 3, 4, 5, 6, 9, 15, 18, 21, 22, 23, 24, 25, 34)
NP = 37
URDF = 2     # the third "convention": a fixed origin (R0, p0), then a rotation about u
#              (or, for a prismatic joint, stored as u = 0 and b x u = its axis, a
#              translation along it)
# work-array rows per joint
WR, WP, WV, WA, WF, WCM, WCH, WCI, WX = 0, 9, 12, 18, 24, 30, 31, 34, 40
NW = 46      # WX (6 rows of joint 0's slot): scratch of the CRBA's force chain and Cholesky


def has_friction(params: np.ndarray, n: int) -> bool:
    """Whether any joint of any row of ``params (rows, n_params)`` has viscous or Coulomb
    friction; without, F(qd) = 0 and a kernel may leave it (and its libm tanh) out."""
    p = np.atleast_2d(params)
    cols = [i * NP + k for i in range(n) for k in (VISC, COUL)]
    return bool(np.any(p[:, cols] != 0.0))


def n_params(n: int) -> int:
    """Length of the parameter vector of an ``n``-joint arm."""
    return n * NP + 3


@register_jitable(**JIT)
def cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@register_jitable(**JIT)
def link_transform(pa, mdh, i, qi, W, c):
    """``R`` (child axes in the parent, row-major in W[0:9]) and ``p`` (child origin in
    the parent, W[9:12]) of joint ``i`` at angle ``qi``."""
    k = i * NP
    s, co = sincos(qi + pa[k + OFF, c])
    ca = pa[k + CA, c]
    sa = pa[k + SA, c]
    a = pa[k + A, c]
    d = pa[k + D, c]
    # a prismatic joint (its motion S = (0, u), u stored as b x u) has u = 0; read on lane
    # 0, the same for every run (uncertainty draws bodies, not axes): a branch that is the
    # same for all lanes (the kernel's lane loops stay vectorised; numpy takes one path)
    if mdh == URDF and pa[k + UX, 0] == 0.0 and pa[k + UX + 1, 0] == 0.0 \
            and pa[k + UX + 2, 0] == 0.0:
        # R0, origin p0 + R0 u q
        tx, ty, tz = qi * pa[k + BUX, c], qi * pa[k + BUX + 1, c], qi * pa[k + BUX + 2, c]
        for r in range(3):
            a0, a1, a2 = pa[k + R0 + 3 * r, c], pa[k + R0 + 3 * r + 1, c], pa[k + R0 + 3 * r + 2, c]
            W[WR + 3 * r, i, c] = a0
            W[WR + 3 * r + 1, i, c] = a1
            W[WR + 3 * r + 2, i, c] = a2
            W[WP + r, i, c] = pa[k + P0 + r, c] + a0 * tx + a1 * ty + a2 * tz
    elif mdh == URDF:     # R0 Rot(u, theta), origin p0
        ux, uy, uz = pa[k + UX, c], pa[k + UX + 1, c], pa[k + UX + 2, c]
        v = 1.0 - co
        q00, q01, q02 = co + ux * ux * v, ux * uy * v - uz * s, ux * uz * v + uy * s
        q10, q11, q12 = uy * ux * v + uz * s, co + uy * uy * v, uy * uz * v - ux * s
        q20, q21, q22 = uz * ux * v - uy * s, uz * uy * v + ux * s, co + uz * uz * v
        for r in range(3):
            a0, a1, a2 = pa[k + R0 + 3 * r, c], pa[k + R0 + 3 * r + 1, c], pa[k + R0 + 3 * r + 2, c]
            W[WR + 3 * r, i, c] = a0 * q00 + a1 * q10 + a2 * q20
            W[WR + 3 * r + 1, i, c] = a0 * q01 + a1 * q11 + a2 * q21
            W[WR + 3 * r + 2, i, c] = a0 * q02 + a1 * q12 + a2 * q22
            W[WP + r, i, c] = 0.0 * s + pa[k + P0 + r, c]
    elif mdh == 1:        # Rx(alpha) Tx(a) Rz(theta) Tz(d)
        W[WR + 0, i, c], W[WR + 1, i, c], W[WR + 2, i, c] = co, -s, 0.0 * s
        W[WR + 3, i, c], W[WR + 4, i, c], W[WR + 5, i, c] = s * ca, co * ca, 0.0 * s - sa
        W[WR + 6, i, c], W[WR + 7, i, c], W[WR + 8, i, c] = s * sa, co * sa, 0.0 * s + ca
        W[WP + 0, i, c], W[WP + 1, i, c], W[WP + 2, i, c] = (
            0.0 * s + a, 0.0 * s - sa * d, 0.0 * s + ca * d)
    else:                 # Rz(theta) Tz(d) Tx(a) Rx(alpha)
        W[WR + 0, i, c], W[WR + 1, i, c], W[WR + 2, i, c] = co, -s * ca, s * sa
        W[WR + 3, i, c], W[WR + 4, i, c], W[WR + 5, i, c] = s, co * ca, -co * sa
        W[WR + 6, i, c], W[WR + 7, i, c], W[WR + 8, i, c] = 0.0 * s, 0.0 * s + sa, 0.0 * s + ca
        W[WP + 0, i, c], W[WP + 1, i, c], W[WP + 2, i, c] = a * co, a * s, 0.0 * s + d


@register_jitable(**JIT)
def _to_child(W, i, c, x, y, z):
    """``R^T x`` for joint ``i``'s rotation."""
    return (W[WR + 0, i, c] * x + W[WR + 3, i, c] * y + W[WR + 6, i, c] * z,
            W[WR + 1, i, c] * x + W[WR + 4, i, c] * y + W[WR + 7, i, c] * z,
            W[WR + 2, i, c] * x + W[WR + 5, i, c] * y + W[WR + 8, i, c] * z)


@register_jitable(**JIT)
def _to_parent(W, i, c, x, y, z):
    """``R x`` for joint ``i``'s rotation."""
    return (W[WR + 0, i, c] * x + W[WR + 1, i, c] * y + W[WR + 2, i, c] * z,
            W[WR + 3, i, c] * x + W[WR + 4, i, c] * y + W[WR + 5, i, c] * z,
            W[WR + 6, i, c] * x + W[WR + 7, i, c] * y + W[WR + 8, i, c] * z)


@register_jitable(**JIT)
def _motion_to_child(W, i, c, wx, wy, wz, vx, vy, vz):
    """Spatial motion ``(w, v)`` of the parent frame expressed in child frame ``i``."""
    px, py, pz = W[WP + 0, i, c], W[WP + 1, i, c], W[WP + 2, i, c]
    cx, cy, cz = cross(wx, wy, wz, px, py, pz)
    w0, w1, w2 = _to_child(W, i, c, wx, wy, wz)
    v0, v1, v2 = _to_child(W, i, c, vx + cx, vy + cy, vz + cz)
    return w0, w1, w2, v0, v1, v2


@register_jitable(**JIT)
def _force_to_parent(W, i, c, nx, ny, nz, fx, fy, fz):
    """Spatial force ``(n, f)`` in child frame ``i`` expressed in its parent frame."""
    f0, f1, f2 = _to_parent(W, i, c, fx, fy, fz)
    n0, n1, n2 = _to_parent(W, i, c, nx, ny, nz)
    c0, c1, c2 = cross(W[WP + 0, i, c], W[WP + 1, i, c], W[WP + 2, i, c], f0, f1, f2)
    return n0 + c0, n1 + c1, n2 + c2, f0, f1, f2


@register_jitable(**JIT)
def _inertia_times(m, hx, hy, hz, ixx, iyy, izz, ixy, iyz, ixz, wx, wy, wz, vx, vy, vz):
    """Spatial inertia (about the frame origin) times motion ``(w, v)``: ``(n, f)`` with
    ``n = Ibar w + h x v`` and ``f = m v + w x h``."""
    a0, a1, a2 = cross(hx, hy, hz, vx, vy, vz)
    b0, b1, b2 = cross(wx, wy, wz, hx, hy, hz)
    return (ixx * wx + ixy * wy + ixz * wz + a0,
            ixy * wx + iyy * wy + iyz * wz + a1,
            ixz * wx + iyz * wy + izz * wz + a2,
            m * vx + b0, m * vy + b1, m * vz + b2)


@register_jitable(**JIT)
def _body_inertia_times(pa, i, c, wx, wy, wz, vx, vy, vz):
    k = i * NP
    return _inertia_times(pa[k + MASS, c], pa[k + HX, c], pa[k + HX + 1, c], pa[k + HX + 2, c],
                          pa[k + IXX, c], pa[k + IXX + 1, c], pa[k + IXX + 2, c],
                          pa[k + IXX + 3, c], pa[k + IXX + 4, c], pa[k + IXX + 5, c],
                          wx, wy, wz, vx, vy, vz)


@register_jitable(**JIT)
def transforms(pa, mdh, n, q, W, lanes):
    """Fill the link transforms of all joints (W[0:12])."""
    for i in range(n):
        for c in lanes:
            link_transform(pa, mdh, i, q[i, c], W, c)


@register_jitable(**JIT)
def _rnea_base(pa, n, q, qd, qdd, gravity, W, c):
    """RNEA's outward step for joint 0 on lane ``c``: its parent, the base, is at rest
    and accelerates upwards against gravity."""
    g = n * NP
    z = 0.0 * q[0, c]
    _rnea_forward(pa, q, qd, qdd, W, 0, c, z, z, z, z, z, z, z, z, z,
                  -gravity * pa[g, c], -gravity * pa[g + 1, c], -gravity * pa[g + 2, c])


@register_jitable(**JIT)
def _rnea_child(pa, q, qd, qdd, W, i, c):
    """RNEA's outward step for joint ``i > 0`` on lane ``c`` (its parent: joint i - 1)."""
    j = i - 1
    _rnea_forward(pa, q, qd, qdd, W, i, c,
                  W[WV + 0, j, c], W[WV + 1, j, c], W[WV + 2, j, c],
                  W[WV + 3, j, c], W[WV + 4, j, c], W[WV + 5, j, c],
                  W[WA + 0, j, c], W[WA + 1, j, c], W[WA + 2, j, c],
                  W[WA + 3, j, c], W[WA + 4, j, c], W[WA + 5, j, c])


@register_jitable(**JIT)
def _rnea_forward(pa, q, qd, qdd, W, i, c, wx, wy, wz, vx, vy, vz, awx, awy, awz, avx, avy,
                  avz):
    """RNEA's outward step for joint ``i`` on lane ``c`` from its parent's velocity
    ``(w, v)`` and acceleration ``(aw, av)``: its velocity (W[WV]), its acceleration
    (W[WA]) and its body force ``f = I a + v x* (I v)`` (W[WF])."""
    k = i * NP
    ux, uy, uz = pa[k + UX, c], pa[k + UX + 1, c], pa[k + UX + 2, c]
    sx, sy, sz = pa[k + BUX, c], pa[k + BUX + 1, c], pa[k + BUX + 2, c]
    qdi, qddi = qd[i, c], qdd[i, c]
    w0, w1, w2, v0, v1, v2 = _motion_to_child(W, i, c, wx, wy, wz, vx, vy, vz)
    # joint velocity S qd
    jw0, jw1, jw2, jv0, jv1, jv2 = ux * qdi, uy * qdi, uz * qdi, sx * qdi, sy * qdi, sz * qdi
    wx, wy, wz = w0 + jw0, w1 + jw1, w2 + jw2
    vx, vy, vz = v0 + jv0, v1 + jv1, v2 + jv2
    # a = X a_parent + S qdd + v x_m (S qd)
    a0, a1, a2, b0, b1, b2 = _motion_to_child(W, i, c, awx, awy, awz, avx, avy, avz)
    x0, x1, x2 = cross(wx, wy, wz, jw0, jw1, jw2)
    y0, y1, y2 = cross(wx, wy, wz, jv0, jv1, jv2)
    z0, z1, z2 = cross(vx, vy, vz, jw0, jw1, jw2)
    awx, awy, awz = a0 + ux * qddi + x0, a1 + uy * qddi + x1, a2 + uz * qddi + x2
    avx = b0 + sx * qddi + y0 + z0
    avy = b1 + sy * qddi + y1 + z1
    avz = b2 + sz * qddi + y2 + z2
    W[WV + 0, i, c], W[WV + 1, i, c], W[WV + 2, i, c] = wx, wy, wz
    W[WV + 3, i, c], W[WV + 4, i, c], W[WV + 5, i, c] = vx, vy, vz
    W[WA + 0, i, c], W[WA + 1, i, c], W[WA + 2, i, c] = awx, awy, awz
    W[WA + 3, i, c], W[WA + 4, i, c], W[WA + 5, i, c] = avx, avy, avz
    # f = I a + v x* (I v)
    n0, n1, n2, f0, f1, f2 = _body_inertia_times(pa, i, c, awx, awy, awz, avx, avy, avz)
    m0, m1, m2, p0, p1, p2 = _body_inertia_times(pa, i, c, wx, wy, wz, vx, vy, vz)
    c0, c1, c2 = cross(wx, wy, wz, m0, m1, m2)
    d0, d1, d2 = cross(vx, vy, vz, p0, p1, p2)
    e0, e1, e2 = cross(wx, wy, wz, p0, p1, p2)
    W[WF + 0, i, c], W[WF + 1, i, c], W[WF + 2, i, c] = n0 + c0 + d0, n1 + c1 + d1, n2 + c2 + d2
    W[WF + 3, i, c], W[WF + 4, i, c], W[WF + 5, i, c] = f0 + e0, f1 + e1, f2 + e2


@register_jitable(**JIT)
def _rnea_backward(pa, n, qdd, tau, W, i, c):
    """RNEA's inward step for joint ``i`` on lane ``c``: its torque ``S^T f + armature
    qdd`` (friction is added by :func:`_friction`), and ``f`` passed to the parent."""
    k = i * NP
    nx, ny, nz = W[WF + 0, i, c], W[WF + 1, i, c], W[WF + 2, i, c]
    fx, fy, fz = W[WF + 3, i, c], W[WF + 4, i, c], W[WF + 5, i, c]
    tau[i, c] = (pa[k + UX, c] * nx + pa[k + UX + 1, c] * ny + pa[k + UX + 2, c] * nz
                 + pa[k + BUX, c] * fx + pa[k + BUX + 1, c] * fy + pa[k + BUX + 2, c] * fz
                 + pa[k + ARM, c] * qdd[i, c])


@register_jitable(**JIT)
def _rnea_to_parent(W, i, c):
    """Add joint ``i``'s spatial force (W[WF]) into its parent's, ``i - 1``."""
    nx, ny, nz = W[WF + 0, i, c], W[WF + 1, i, c], W[WF + 2, i, c]
    fx, fy, fz = W[WF + 3, i, c], W[WF + 4, i, c], W[WF + 5, i, c]
    n0, n1, n2, f0, f1, f2 = _force_to_parent(W, i, c, nx, ny, nz, fx, fy, fz)
    j = i - 1
    W[WF + 0, j, c] += n0
    W[WF + 1, j, c] += n1
    W[WF + 2, j, c] += n2
    W[WF + 3, j, c] += f0
    W[WF + 4, j, c] += f1
    W[WF + 5, j, c] += f2


@register_jitable(**JIT)
def _friction(pa, i, qd, c):
    """Joint ``i``'s friction ``B qd + Tc tanh(qd / v_c)`` on lane ``c`` (``tanh`` is a
    libm call: kept in a lane loop of its own, so that the others stay vectorised)."""
    k = i * NP
    qdi = qd[i, c]
    return pa[k + VISC, c] * qdi + pa[k + COUL, c] * np.tanh(qdi / pa[k + VCOUL, c])


@register_jitable(**JIT)
def rnea(pa, mdh, n, q, qd, qdd, gravity, friction, tau, W, lanes):
    """Inverse dynamics ``tau = M(q) qdd + C(q, qd) qd + gravity G(q) + friction F(qd)``
    (``gravity``, ``friction`` are 0.0 or 1.0).  Fills the transforms first."""
    transforms(pa, mdh, n, q, W, lanes)
    for c in lanes:
        _rnea_base(pa, n, q, qd, qdd, gravity, W, c)
    for i in range(1, n):
        for c in lanes:
            _rnea_child(pa, q, qd, qdd, W, i, c)
    for i in range(n - 1, -1, -1):
        for c in lanes:
            _rnea_backward(pa, n, qdd, tau, W, i, c)
        if i > 0:
            for c in lanes:
                _rnea_to_parent(W, i, c)
        if friction != 0.0:
            for c in lanes:
                tau[i, c] = tau[i, c] + friction * _friction(pa, i, qd, c)


@register_jitable(**JIT)
def _crba_composite(W, i, c):
    """Add the composite inertia of links i..n (frame i) into its parent's (frame i-1):
    ``m' = m, h' = R h + m p, Ibar' = R Ibar R^T - m [p]^2 - [p][R h] - [R h][p]``."""
    m = W[WCM, i, c]
    hx, hy, hz = _to_parent(W, i, c, W[WCH, i, c], W[WCH + 1, i, c], W[WCH + 2, i, c])
    px, py, pz = W[WP + 0, i, c], W[WP + 1, i, c], W[WP + 2, i, c]
    ixx, iyy, izz = W[WCI, i, c], W[WCI + 1, i, c], W[WCI + 2, i, c]
    ixy, iyz, ixz = W[WCI + 3, i, c], W[WCI + 4, i, c], W[WCI + 5, i, c]
    # R Ibar R^T, column by column
    c00, c10, c20 = _to_parent(W, i, c, ixx, ixy, ixz)
    c01, c11, c21 = _to_parent(W, i, c, ixy, iyy, iyz)
    c02, c12, c22 = _to_parent(W, i, c, ixz, iyz, izz)
    r00, r01, r02 = _to_parent(W, i, c, c00, c01, c02)
    _, r11, r12 = _to_parent(W, i, c, c10, c11, c12)       # symmetric: the upper
    _, _, r22 = _to_parent(W, i, c, c20, c21, c22)         # triangle is enough
    # -[a][b] - [b][a] = (a.b) E*2 - a b^T - b a^T for the cross-product matrices; with
    # a = p, b = h' + ... : -m[p]^2 = m((p.p)E - p p^T)
    pp = px * px + py * py + pz * pz
    ph = px * hx + py * hy + pz * hz
    j = i - 1
    W[WCM, j, c] += m
    W[WCH, j, c] += hx + m * px
    W[WCH + 1, j, c] += hy + m * py
    W[WCH + 2, j, c] += hz + m * pz
    W[WCI, j, c] += r00 + m * (pp - px * px) + 2.0 * (ph - px * hx)
    W[WCI + 1, j, c] += r11 + m * (pp - py * py) + 2.0 * (ph - py * hy)
    W[WCI + 2, j, c] += r22 + m * (pp - pz * pz) + 2.0 * (ph - pz * hz)
    W[WCI + 3, j, c] += r01 - m * px * py - (px * hy + py * hx)
    W[WCI + 4, j, c] += r12 - m * py * pz - (py * hz + pz * hy)
    W[WCI + 5, j, c] += r02 - m * px * pz - (px * hz + pz * hx)


@register_jitable(**JIT)
def crba(pa, n, M, W, lanes):
    """Mass matrix by the composite-rigid-body algorithm into ``M[i, j, c]`` (armature
    on the diagonal).  Needs the transforms (call :func:`transforms` or :func:`rnea`
    first).  The force chain of column ``i`` is carried in the scratch rows W[WX]."""
    for i in range(n):
        k = i * NP
        for c in lanes:
            W[WCM, i, c] = pa[k + MASS, c]
            for r in range(3):
                W[WCH + r, i, c] = pa[k + HX + r, c]
            for r in range(6):
                W[WCI + r, i, c] = pa[k + IXX + r, c]
    for i in range(n - 1, 0, -1):
        for c in lanes:
            _crba_composite(W, i, c)
    for i in range(n):
        k = i * NP
        for c in lanes:
            ux, uy, uz = pa[k + UX, c], pa[k + UX + 1, c], pa[k + UX + 2, c]
            sx, sy, sz = pa[k + BUX, c], pa[k + BUX + 1, c], pa[k + BUX + 2, c]
            n0, n1, n2, f0, f1, f2 = _inertia_times(
                W[WCM, i, c], W[WCH, i, c], W[WCH + 1, i, c], W[WCH + 2, i, c],
                W[WCI, i, c], W[WCI + 1, i, c], W[WCI + 2, i, c], W[WCI + 3, i, c],
                W[WCI + 4, i, c], W[WCI + 5, i, c], ux, uy, uz, sx, sy, sz)
            M[i, i, c] = (ux * n0 + uy * n1 + uz * n2 + sx * f0 + sy * f1 + sz * f2
                          + pa[k + ARM, c])
            W[WX, 0, c], W[WX + 1, 0, c], W[WX + 2, 0, c] = n0, n1, n2
            W[WX + 3, 0, c], W[WX + 4, 0, c], W[WX + 5, 0, c] = f0, f1, f2
        for j in range(i - 1, -1, -1):
            kj = j * NP
            for c in lanes:
                n0, n1, n2, f0, f1, f2 = _force_to_parent(
                    W, j + 1, c, W[WX, 0, c], W[WX + 1, 0, c], W[WX + 2, 0, c],
                    W[WX + 3, 0, c], W[WX + 4, 0, c], W[WX + 5, 0, c])
                W[WX, 0, c], W[WX + 1, 0, c], W[WX + 2, 0, c] = n0, n1, n2
                W[WX + 3, 0, c], W[WX + 4, 0, c], W[WX + 5, 0, c] = f0, f1, f2
                mij = (pa[kj + UX, c] * n0 + pa[kj + UX + 1, c] * n1 + pa[kj + UX + 2, c] * n2
                       + pa[kj + BUX, c] * f0 + pa[kj + BUX + 1, c] * f1
                       + pa[kj + BUX + 2, c] * f2)
                M[i, j, c] = mij
                M[j, i, c] = mij


@register_jitable(**JIT)
def cholesky_solve(n, M, b, W, lanes):
    """Solve ``M x = b`` in place (``M`` overwritten by its Cholesky factor, ``b`` by
    ``x``) for a symmetric positive-definite ``M[:, :, c]``; the running sums live in the
    scratch row W[WX, 0]."""
    for j in range(n):
        for c in lanes:
            W[WX, 0, c] = M[j, j, c]
        for k in range(j):
            for c in lanes:
                W[WX, 0, c] = W[WX, 0, c] - M[j, k, c] * M[j, k, c]
        for c in lanes:
            M[j, j, c] = np.sqrt(W[WX, 0, c])
        for i in range(j + 1, n):
            for c in lanes:
                W[WX, 0, c] = M[i, j, c]
            for k in range(j):
                for c in lanes:
                    W[WX, 0, c] = W[WX, 0, c] - M[i, k, c] * M[j, k, c]
            for c in lanes:
                M[i, j, c] = W[WX, 0, c] / M[j, j, c]
    for i in range(n):
        for k in range(i):
            for c in lanes:
                b[i, c] = b[i, c] - M[i, k, c] * b[k, c]
        for c in lanes:
            b[i, c] = b[i, c] / M[i, i, c]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            for c in lanes:
                b[i, c] = b[i, c] - M[k, i, c] * b[k, c]
        for c in lanes:
            b[i, c] = b[i, c] / M[i, i, c]


@register_jitable(**JIT)
def forward_dynamics(pa, mdh, n, q, qd, tau, qdd, zero, M, W, lanes, friction=1.0):
    """``qdd = M(q)^-1 (tau - C qd - G - F)`` into ``qdd`` by RNEA (bias) + CRBA +
    Cholesky.  ``zero`` is an ``(n, lanes)`` array of zeros (the bias pass's qdd);
    ``friction`` 0.0 leaves F out (exact when the arm has none: see
    :func:`has_friction`)."""
    rnea(pa, mdh, n, q, qd, zero, 1.0, friction, qdd, W, lanes)
    for i in range(n):
        for c in lanes:
            qdd[i, c] = tau[i, c] - qdd[i, c]
    crba(pa, n, M, W, lanes)
    cholesky_solve(n, M, qdd, W, lanes)


