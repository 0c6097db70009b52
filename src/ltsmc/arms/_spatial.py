"""Spatial-vector algebra of a serial arm's links, and the layouts every rigid-body kernel
shares (:mod:`ltsmc.arms._rbd` has the algorithms and the conventions in its docstring).

The parameter layout per joint (stride :data:`NP`), the work-array rows per joint (stride
:data:`NW`), each link's transform from its joint value (modified or standard DH, or a
URDF origin and axis; revolute or prismatic) and the motion and force transforms between
a link and its parent, all lane-major and ``register_jitable``, as in ``_rbd``.
"""

from __future__ import annotations

from numba.extending import register_jitable

from ..util.trig import sincos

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
