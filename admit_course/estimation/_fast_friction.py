"""The compiled torque less friction of :class:`~admit_course.estimation.friction_in_model.
ObserverWithFriction`, private.

The same arithmetic as ``τ − JointFriction.torque(q̇)`` (read
:meth:`admit_course.robot.baxter.JointFriction.torque`), ``τ − (F_v q̇ + F_c tanh(q̇ / v_s))``,
joint by joint in the same order of operations, so that a step costs one call into compiled
code; the tests hold the two equal bit for bit. The smooth sign ``tanh(q̇ / v_s)`` comes in
computed by NumPy (``np.tanh``, whose last bit can differ from the C library's ``tanh`` that
compiled code calls).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernel below is decorated)


@njit(cache=True)
def _torque_less_friction_into(out, tau, qd, smooth_sign, viscous, coulomb):  # pragma: no cover (compiled)
    """``out = τ − (F_v q̇ + F_c s)`` with ``s = tanh(q̇ / v_s)``, all (n,) float arrays; ``False``
    when one of its values is not finite (``out`` then holds the values up to it)."""
    for i in range(tau.shape[0]):
        out[i] = tau[i] - (viscous[i] * qd[i] + coulomb[i] * smooth_sign[i])
        if not math.isfinite(out[i]):
            return False
    return True


@njit(cache=True)
def _torque_less_friction(tau, qd, smooth_sign, viscous, coulomb):  # pragma: no cover (compiled)
    """:func:`_torque_less_friction_into` as a new array; ``None`` when one of its values is not
    finite."""
    out = np.empty(tau.shape[0])
    if not _torque_less_friction_into(out, tau, qd, smooth_sign, viscous, coulomb):
        return None
    return out
