"""The stages of one control sample (spec §3), which both loops call: what the controller
measures (:func:`sense`, Levant's differentiator :func:`levant`), the command's delay
(:func:`delay_command`), the drives (:func:`actuate`), the divergence check, the record of
one lane, and the explicit PUMA plant's friction.

The loops are :mod:`ltsmc.engine.compiled` (compiled, in blocks of lanes) and
:mod:`ltsmc.engine.numpy_loop` (the numpy reference); how runs are cut into blocks is
:mod:`ltsmc.engine.blocks`.

Order inside control sample k (t_k = k * control_dt): read q, qd (plus measurement noise,
when given: the controller sees only the measured values); reference at t_k; the
controller updates its memory and computes tau; the disturbance value covering t_k is
added; ``substeps`` classical RK4 steps integrate the plant to t_{k+1} with tau + d held.
Row k of the record holds the state at t_k and the torque applied over [t_k, t_{k+1}).
Compiled without ``fastmath``: every operation is the IEEE operation numpy performs, so
the two executions give the same trajectories, and a lane's result does not depend on
which block, vector lane or thread computed it.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from ..controllers.interface import power
from ..models._puma560_formulas import forward_dynamics


@register_jitable(error_model="numpy")
def actuate(mode, C, A, lim, step, alpha, vmax, W, first, l, SAT):
    """The applied torque ``A[:, l]`` from the command ``C[:, l]`` (``ltsmc.plant.actuators``):
    rate limit, saturation, the speed limit at the joint speeds ``W[:, l]``, lag, each
    only when its bit is in ``mode``; ``A`` holds the previous applied torque on entry
    (when ``first``, the first command, saturated).  ``SAT[:, l]`` receives the sign of
    what the drive cut from the command before its lag (+1: from above, -1: from below, 0:
    nothing): what an anti-windup rule reads (``Context.sat``).  Lane ``l`` is an int in
    the compiled engine and ``slice(None)`` in numpy; one row of ``C`` per joint."""
    for i in range(C.shape[0]):
        c = C[i, l]
        prev = A[i, l]
        if first:                    # the drive holds the first command (within its limit)
            prev = np.minimum(np.maximum(c, -lim[i]), lim[i]) if mode & 1 else c
        r = c
        if mode & 2:
            r = prev + np.minimum(np.maximum(c - prev, -step[i]), step[i])
        if mode & 1:
            r = np.minimum(np.maximum(r, -lim[i]), lim[i])
        if mode & 8:                 # torque-speed line: motoring torque falls to 0 at vmax
            w = W[i, l]
            cut = lim[i] - lim[i] * np.maximum(0.0, 1.0 - np.abs(w) / vmax[i])
            r = np.minimum(np.maximum(r, cut * (w < 0.0) - lim[i]), lim[i] - cut * (w > 0.0))
        SAT[i, l] = np.sign(c - r)   # +1: the drive cut the command from above, -1: below
        if mode & 4:
            r = prev + alpha[i] * (r - prev)
        A[i, l] = r


#: where the motor envelope starts in the plant's friction vector ``fr`` (``(on, B0..B2,
#: Tc0..Tc2, v_c)`` before it: ``ltsmc.plant.friction``); a vector no longer than this has
#: no envelope
ENV = 8


@register_jitable(error_model="numpy")
def envelope_clip(fr, n, i, t, w):
    """Joint ``i``'s drive output ``t`` within its motor envelope at the speed ``w``
    (``ltsmc.plant.actuators``): ``clip(t, -T_s - b w, T_s - b w)`` with ``T_s = fr[ENV +
    i]``, ``b = T_s / w0 = fr[ENV + n + i]``; ``t`` itself, exactly, where it does not
    bind.  The plant's RK4 stages and the sample's record both use it."""
    ts = fr[ENV + i]
    bw = fr[ENV + n + i] * w
    return np.minimum(np.maximum(t, -ts - bw), ts - bw)


@register_jitable(error_model="numpy")
def envelope(fr, ta, W, EA, SAT, n, l):
    """The torque the motor envelope lets through at the sample's start: ``EA[:, l]``
    from the drive's output ``ta[:, l]`` at the joint speeds ``W[:, l]``; where it cuts,
    ``SAT[:, l]`` takes the side it cut from (+1 above, -1 below), as for the other
    limits (``Context.sat``)."""
    for i in range(n):
        e = envelope_clip(fr, n, i, ta[i, l], W[i, l])
        EA[i, l] = e
        cut = np.sign(ta[i, l] - e)
        SAT[i, l] = cut + (cut == 0.0) * SAT[i, l]


@register_jitable(error_model="numpy")
def sense(mode, q, qd, nz, qm, qdm, qddm, qprev, vf, qstep, par, dt, first, n, l):
    """What the controller measures (``ltsmc.plant.sensors``, mode bits QUANT 1, DIFF 2, FILTER
    4, LEVANT 8, LEVANT2 16): from the arm's ``q, qd`` and the noise ``nz`` (rows
    ``0..n-1`` on q, ``n..2n-1`` on qd), the measured ``qm, qdm`` of lane ``l``, and
    ``qddm`` the second-order differentiator's acceleration estimate (left as it is,
    zeros, by every other sensor: ``Context.qdd``); ``qprev``
    the previous measured q, ``vf (4 n)`` the filter's state and the differentiator's
    ``z0, z1, z2`` (all updated); ``qstep`` the encoder step, ``par`` the filter factor
    per joint (1: no filter on that joint) and the differentiator's coefficients
    (``Sensor.arrays``)."""
    for i in range(n):
        x = q[i, l]
        if mode & 1:
            x = np.floor(x / qstep[i] + 0.5) * qstep[i]
        x = x + nz[i, l]
        if (mode & 2) and not first:
            v = (x - qprev[i, l]) / dt
        else:
            v = qd[i, l] + nz[n + i, l]
        if mode & 24:
            v = levant(mode, vf, x, v, par, dt, first, n, i, l, qddm)
        if mode & 4:
            if not first and par[i] < 1.0:
                v = vf[i, l] + par[i] * (v - vf[i, l])
            vf[i, l] = v
        qprev[i, l] = x
        qm[i, l] = x
        qdm[i, l] = v


@register_jitable(error_model="numpy")
def levant(mode, vf, x, v, par, h, first, n, i, l, qddm):
    """Levant's differentiator of joint i's measured position ``x`` (``ltsmc.plant.sensors``):
    returns its velocity estimate ``z1`` for this sample and steps ``z0, z1, z2`` (rows
    ``n + i``, ``2 n + i``, ``3 n + i`` of ``vf``) with ``x``; ``v`` starts ``z1`` at the
    first sample.  The second order writes its acceleration estimate ``z2`` of this
    sample (the one that goes with ``z1``, 0 at the first) into ``qddm[i, l]``."""
    if first:
        vf[n + i, l] = x
        vf[2 * n + i, l] = v
        vf[3 * n + i, l] = 0.0 * x
    z0 = 1.0 * vf[n + i, l]            # copies (in numpy a row is a view), exact
    z1 = 1.0 * vf[2 * n + i, l]
    s = z0 - x
    sg = np.sign(s)
    a = np.abs(s)
    c0, c1 = par[n + i], par[2 * n + i]
    if mode & 16:
        z2 = 1.0 * vf[3 * n + i, l]
        qddm[i, l] = z2
        t = power(a, 1.0 / 3.0)
        vf[n + i, l] = z0 + h * (z1 - c0 * (t * t) * sg) + 0.5 * h * h * z2
        vf[2 * n + i, l] = z1 + h * (z2 - c1 * t * sg)
        vf[3 * n + i, l] = z2 - h * par[3 * n + i] * sg
    else:
        vf[n + i, l] = z0 + h * (z1 - c0 * np.sqrt(a) * sg)
        vf[2 * n + i, l] = z1 - h * c1 * sg
    return z1


@register_jitable(error_model="numpy")
def delay_command(DB, tau, out, k, d, n, l):
    """The command reaching the drive at sample ``k``: the law's ``tau`` of sample
    ``k - d`` (``d >= 1``; the first command until then), through the ring ``DB (d + 1,
    n, lanes)``, into ``out``."""
    nb = d + 1
    for i in range(n):
        if k == 0:
            for j in range(nb):
                DB[j, i, l] = tau[i, l]
        else:
            DB[k % nb, i, l] = tau[i, l]
        out[i, l] = DB[(k + 1) % nb, i, l]


@register_jitable(error_model="numpy")
def check_lanes(q, qd, n, qmax, qdmax, alive, fail, b0, k, nl):
    """After sample ``k``: mark every live lane of ``0..nl-1`` dead whose first of ``n``
    joints has a non-finite or out-of-bounds position or speed (``q[i, l]``, ``qd[i, l]``
    beyond ``qmax`` / ``qdmax``), with ``(k + 1, joint)`` in ``fail[b0 + l]`` (both
    kernels); return how many lanes died."""
    dead = 0
    for l in range(nl):
        if alive[l]:
            for i in range(n):
                if not (abs(q[i, l]) <= qmax and abs(qd[i, l]) <= qdmax):
                    fail[b0 + l, 0] = k + 1
                    fail[b0 + l, 1] = i
                    alive[l] = False
                    dead += 1
                    break
    return dead


@register_jitable(error_model="numpy")
def record_lane(Q, QD, TAU, D, TAUC, DG, b, row, kd, q, qd, u, cmd, dg, noise, n, rec_cmd,
                l):
    """Row ``row`` of run ``b``'s record from lane ``l`` (both kernels): state ``q, qd``,
    applied torque ``u``, the disturbance ``noise[b, kd]``, the command ``cmd`` (when
    ``rec_cmd``) and the diagnostics ``dg``."""
    for i in range(n):
        Q[b, row, i] = q[i, l]
        QD[b, row, i] = qd[i, l]
        TAU[b, row, i] = u[i, l]
        D[b, row, i] = noise[b, kd, i]
        if rec_cmd:
            TAUC[b, row, i] = cmd[i, l]
    for j in range(DG.shape[2]):
        DG[b, row, j] = dg[j, l]


# ------------------------------------------------------------------ numpy reference path
_accel = forward_dynamics


@register_jitable(error_model="numpy")
def friction_torque(fr, i, v):
    """Joint ``i``'s friction ``B v + Tc tanh(v / v_c)`` (``ltsmc.plant.friction``)."""
    return fr[1 + i] * v + fr[4 + i] * np.tanh(v / fr[7])


@register_jitable(error_model="numpy")
def stick_code(fr, n, elastic):
    """The friction model that sticks in the plant's vector ``fr`` (0: none, else
    ``ltsmc.plant.friction.STRIBECK`` or ``LUGRE``): its block, ``1 + 7 n`` entries, follows
    the motor envelope (``fr[ENV + 2 n]``) and precedes an elastic plant's transmission
    (``3 n``).  Read at run time by the plant unit, and by the numpy loop."""
    return int(fr[ENV + 2 * n]) if fr.shape[0] > ENV + (5 if elastic else 2) * n else 0


@register_jitable(error_model="numpy")
def stick_force(fr, n, i, code, v, z):
    """Joint ``i``'s friction that sticks at the speed ``v`` and bristle state ``z``:
    ``(F, dz/dt)`` (``ltsmc.plant.friction.StickFriction``), its parameters in ``fr``'s
    stick block (:func:`stick_code`).  Stribeck (``code`` 1): ``g(v) tanh(v / v_e) + B
    v``, ``dz/dt`` 0; LuGre (2): ``dz/dt = v - sigma0 |v| z / g(v)``, ``F = sigma0 z +
    sigma1 dz/dt + B v``; ``g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2)``."""
    o = ENV + 2 * n + 1
    r = v / fr[o + 2 * n + i]
    g = fr[o + i] + (fr[o + n + i] - fr[o + i]) * np.exp(-(r * r))
    b = fr[o + 3 * n + i] * v
    if code == 1:
        return g * np.tanh(v / fr[o + 6 * n + i]) + b, 0.0 * z
    zd = v - fr[o + 4 * n + i] * np.abs(v) * z / g
    return fr[o + 4 * n + i] * z + fr[o + 5 * n + i] * zd + b, zd
