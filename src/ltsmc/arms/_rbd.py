"""Rigid-body dynamics of a serial arm: RNEA, CRBA and forward dynamics, written once.

The same functions run vectorised over a batch in numpy and over the lanes of a block
inside compiled kernels, in the lane-major style of the PUMA formulas: parameters
``pa[k, c]``, joint values ``q[i, c]``, work arrays ``W[k, i, c]`` and outputs indexed by
the lane ``c``.  The algorithms (:func:`rnea`, :func:`crba`, :func:`cholesky_solve`,
:func:`forward_dynamics`, ...) take ``lanes``, an iterable of lane indices:
``(slice(None),)`` in numpy (one pass over the whole batch) and ``range(nl)`` in a kernel.
Every loop over lanes is the *innermost* loop of a joint's step and its body is
straight-line scalar arithmetic, so LLVM vectorises it across runs (when the kernel's
arrays are views of one block buffer of compile-time width, see ``ltsmc.engine.stages``).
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

from ._spatial import (  # noqa: F401  (layouts and transforms, re-exported)
    JIT, A, CA, SA, D, OFF, MASS, HX, IXX, UX, BUX, ARM, VISC, COUL, VCOUL, R0, P0, NP,
    URDF, WR, WP, WV, WA, WF, WCM, WCH, WCI, WX, NW, cross, link_transform, _to_child,
    _to_parent, _motion_to_child, _force_to_parent, _inertia_times, _body_inertia_times,
    transforms)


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


