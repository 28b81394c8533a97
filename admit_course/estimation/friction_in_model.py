"""A momentum observer whose model includes joint friction.

With viscous and Coulomb friction ``F(q̇)`` the plant is ``M q̈ + C q̇ + G + F(q̇) + τ_ext = τ``
(the package's sign of ``τ_ext``, :func:`admit_course.control.law.control_torque`), so the
generalized momentum ``p = M q̇`` obeys eq. (5) with the friction beside the applied torque::

    ṗ = (τ − F(q̇)) + Cᵀ q̇ − G − τ_ext

An observer built on a model that knows ``F`` (an identified one,
:func:`admit_course.estimation.identification.identify_dynamics`) is therefore the observer of
eqs. (13)–(18) fed ``τ − F(q̇)`` as the applied torque: the friction torque passes through the
observer's dynamics like every other term of the momentum balance. Subtracting ``F(q̇)`` from
the estimate *after* the observer (``CorrectedObserver(friction=...)``) removes the friction
the observer has not yet seen: where ``F`` changes faster than the observer's bandwidth (the
Coulomb term at each reversal of a joint, within ``v_s``), the two differ by the observer's lag
of ``F``, and that difference is read as an external torque.
"""
from __future__ import annotations

import numpy as np

from admit_course.checks import FLOAT64
from admit_course.estimation import _fast_friction as _fast

__all__ = ["ObserverWithFriction"]

_F64 = FLOAT64


class ObserverWithFriction:
    """``observer`` (a momentum observer: ``reset(q, qd)``, ``update(q, qd, tau) -> τ̂_ext``) on a
    model that includes ``friction`` (a :class:`~admit_course.robot.baxter.JointFriction`):
    each update feeds it ``τ − F(q̇)`` at the measured ``q̇`` (module docstring).

    Parameters
    ----------
    observer
        The observer on the rigid-body model (its ``dt`` is this one's).
    friction : JointFriction
        Its ``torque(qd)`` (N m) is the model's friction at the measured velocity.
    backend : {"numba", "numpy"}
        ``"numba"``: ``τ − F(q̇)`` in one compiled call (:mod:`._fast_friction`, equal bit for
        bit); ``"numpy"``: ``τ − friction.torque(q̇)`` as written.

    Examples
    --------
    >>> import numpy as np
    >>> from admit_course.robot.baxter import JointFriction
    >>> class Echo:                      # an "observer" that returns the torque it is fed
    ...     dt = 1e-3
    ...     def reset(self, q, qd): return np.zeros(1)
    ...     def update(self, q, qd, tau): return np.asarray(tau, float)
    >>> obs = ObserverWithFriction(Echo(), JointFriction((0.5,), (0.0,), 0.01))
    >>> obs.update(np.zeros(1), np.array([2.0]), np.array([3.0]))      # 3 - 0.5 * 2
    array([2.])
    """

    def __init__(self, observer, friction, backend: str = "numba"):
        from admit_course.robot.baxter import JointFriction

        for method in ("reset", "update"):
            if not callable(getattr(observer, method, None)):
                raise TypeError(f"observer must be an observer (reset, update), got {type(observer).__name__} "
                                f"without {method}()")
        if not isinstance(friction, JointFriction):
            raise TypeError(f"friction must be a JointFriction, got {type(friction).__name__}")
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        self.observer, self.friction, self.backend = observer, friction, backend
        if hasattr(observer, "dt"):
            self.dt = observer.dt
        # the friction model's constants as float arrays, read by the compiled step
        self._viscous = np.array(friction.viscous, float)
        self._coulomb = np.array(friction.coulomb, float)
        self._compiled, self._v_s, self._shape = backend == "numba", friction.v_s, self._viscous.shape
        self._signals = getattr(observer, "signals", None)

    def reset(self, q, qd):
        n = np.shape(q)[0]
        if len(self.friction.viscous) != n:
            raise ValueError(f"friction model has {len(self.friction.viscous)} joints, the observer {n}")
        return self.observer.reset(q, qd)

    def update(self, q, qd, tau) -> np.ndarray:
        if (self._compiled and type(tau) is np.ndarray and type(qd) is np.ndarray
                and tau.dtype == _F64 and qd.dtype == _F64 and tau.shape == qd.shape == self._shape):
            # the same τ − F(q̇), compiled (None: a value is not finite, the readable line below says which)
            applied = _fast._torque_less_friction(tau, qd, np.tanh(qd / self._v_s), self._viscous, self._coulomb)
            if applied is not None:
                return self.observer.update(q, qd, applied)
        # eq. (5) with the model's friction beside the applied torque: the observer is fed tau - F(q-dot)
        return self.observer.update(q, qd, np.asarray(tau, float) - self.friction.torque(qd))

    def signals(self) -> dict:
        return dict(self._signals()) if self._signals is not None else {}
