"""The compiled observer step on a compiled rigid-body model, in one call, private.

:class:`~admit_course.estimation.observer.MomentumObserver` on a
:class:`~admit_course.robot._fast_rigid_body.FastRigidBodyModel` (the whole arm's nominal model)
calls, at every step, the model's ``terms_into(q, q̇)`` and then the compiled step of
:mod:`._fast_observer`; :func:`_observer_step_rigid` makes the same two calls from compiled code
(the same arithmetic, so the same values bit for bit). It is imported when such an observer is
reset, so that importing the observer compiles and loads nothing of the robot's kernels.
"""
from __future__ import annotations

from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernel below is decorated)
from admit_course.estimation._fast_observer import _observer_step_packed
from admit_course.robot._fast_rigid_body import terms_into


@njit(cache=True)
def _observer_step_rigid(fw, iw, x, tau, q, qd, P):  # pragma: no cover (compiled)
    """``terms_into(q, q̇)`` of the model with packed numbers ``P`` written into the observer's
    ``[M, C, G]`` (the view ``fw[o[3]:o[4]]``), then :func:`_observer_step_packed`."""
    o = iw[5:14]
    terms_into(q, qd, fw[o[3]:o[4]], P, iw[0])
    return _observer_step_packed(fw, iw, x, tau, qd)
