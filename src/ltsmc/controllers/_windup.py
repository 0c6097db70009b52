"""The anti-windup rule every integrating law shares (a law's ``anti_windup`` option),
called through the law interface as ``interface.kept`` and ``interface.unwound``.

It reads the law's context ``c`` (:class:`ltsmc.controllers.interface.Context`): ``c.sat``,
the side on which the drive cut the previous sample's command.
"""

from __future__ import annotations

from numba.extending import register_jitable

JIT = dict(error_model="numpy")

#: the anti-windup rules by name (a law's ``anti_windup`` option, :func:`unwound`)
ANTI_WINDUP = {"none": 0, "conditional": 1}


@register_jitable(**JIT)
def kept(code, c, i, l, direction):
    """The anti-windup rule ``code`` for an integrator of joint i whose step pushes the
    torque in the sign of ``direction``: 1.0 to integrate, 0.0 to hold.
    ``ANTI_WINDUP["none"]`` always integrates; ``"conditional"`` (conditional
    integration) holds when the drive cut the previous sample's command on the side the
    step pushes toward (``c.sat``: its torque limit, its torque-speed line or its rate
    limit).  Multiplying a step by 1.0 leaves its bits, so a law whose drive never cuts
    computes exactly what it did without the rule."""
    if code == 0:
        return 1.0 + 0.0 * direction
    return 1.0 - (direction * c.sat[i, l] > 0.0)


@register_jitable(**JIT)
def unwound(code, c, i, l, delta):
    """An integrator's step ``delta`` that pushes the torque in its own sign, under the
    anti-windup rule ``code`` (:func:`kept`): ``delta`` or 0."""
    return delta * kept(code, c, i, l, delta)
