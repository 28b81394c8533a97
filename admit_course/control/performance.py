"""Prescribed performance: the funnel ρ(t), the error transformation P / R, η and v^d.

Implements §III-A of [1]: the performance function (eq. 26), the transformation pair
(eqs. 27b, 28), the transformed error η (eq. 30) and the desired joint velocity v^d (eq. 31),
with the derivatives the controller needs (``Ṗ`` of eq. 33a and ``v̇^d``).

Sign cases. Each joint uses the case of eq. (27b)/(28) chosen by the sign of its initial
error. As printed (``Funnel(near="initial")``, the default): ``sign = +1`` if ``e(0) >= 0``
(error kept in ``(-σρ, ρ)``), ``sign = -1`` if ``e(0) < 0`` (error kept in ``(-ρ, σρ)``) —
the near bound ρ on the side of e(0), the far bound σρ on the side an overshoot goes to
(eq. 29). The paper leaves ``e(0) = 0`` undefined; we use ``+1`` there. Both cases are one
function: ``P(x; s) = s P₊(s x)``, ``R(η; s) = s R₊(s η)``.

``Funnel(near="opposite")`` takes the other case of eq. (28) for each joint (``sign =
−sign(e(0))``): the near bound ρ on the overshoot side, the far bound σρ on the side of e(0).
The paper does not say which case it ran with σ = 5 > 1; this is the classic prescribed
performance layout (an overshoot bounded by ρ(t), not σρ(t)), it admits |e(0)| < σρ0, and it
starts the barrier far from its wall (η(0) smaller, so a smaller initial torque). Every
equation and the proof are the same — only the case chosen per joint differs
(:meth:`Funnel.signs`).

Correction (errata E5.1). Printed, ``P₊(x) = ln((x + σ)/(1 − x))`` has ``P₊(0) = ln σ``: driving
η to 0 (what the controller does) would drive the error to ``ρ R(0) = ρ (1 − σ)/2`` (−2ρ for
σ = 5), not to 0. We use ``P₊(x) = ln((x + σ)/(σ (1 − x)))`` — the printed one minus ``ln σ``
— so ``P(0) = 0``; its derivative, and so every step of the stability proof, is unchanged.
The printed forms are kept as :func:`paper_transform` / :func:`paper_inverse`.

References
----------
[1] C. Yang, G. Peng, L. Cheng, J. Na, Z. Li, "Force Sensorless Admittance Control for
    Teleoperation of Uncertain Robot Manipulator Using Neural Networks", IEEE Trans. SMC:
    Systems.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "funnel_from",
    "FunnelError", "FunnelExit", "Funnel", "transform", "inverse_transform", "transform_derivative",
    "paper_transform", "paper_inverse", "error_signs", "funnel_bounds", "desired_velocity",
    "settling_time_bound", "paper_settling_time_bound",
]


class FunnelError(ValueError):
    """Invalid prescribed-performance parameters or an initial error outside the funnel."""


class FunnelExit(FunnelError):
    """The tracking error left the funnel during a run (raised only with ``on_exit="raise"``)."""


@dataclass(frozen=True)
class Funnel:
    """Performance function ``ρ(t) = (ρ0 − ρ∞) e^{−pt} + ρ∞`` (eq. 26) and the bound ratio σ.

    Parameters
    ----------
    rho0 : float
        ρ(0), rad; must satisfy ``rho0 > rho_inf``.
    rho_inf : float
        ρ(∞), rad, ``> 0``.
    p : float
        Convergence rate, 1/s, ``> 0`` (the paper does not give it).
    sigma : float
        Ratio of the far bound to the near bound (eqs. 27b, 28), ``> 0``.
    near : {"initial", "opposite"}
        Which side of zero, relative to e(0), gets the near bound ρ (module docstring):
        ``"initial"`` as printed in eq. (29), ``"opposite"`` the overshoot side.
    """

    rho0: float
    rho_inf: float
    p: float
    sigma: float
    near: str = "initial"

    def __post_init__(self):
        if not isinstance(self.near, str) or self.near not in ("initial", "opposite"):
            raise FunnelError(f"near must be 'initial' or 'opposite', got {self.near!r}")
        for name in ("rho0", "rho_inf", "p", "sigma"):
            v = _number(getattr(self, name), name)
            if not np.isfinite(v):
                raise FunnelError(f"{name} must be finite, got {v}")
            object.__setattr__(self, name, v)
        if self.rho_inf <= 0:
            raise FunnelError(f"rho_inf must be > 0, got {self.rho_inf}")
        if self.rho_inf >= self.rho0:
            raise FunnelError(f"rho_inf must be < rho0, got rho_inf={self.rho_inf} >= rho0={self.rho0}")
        if self.p <= 0:
            raise FunnelError(f"p must be > 0, got {self.p}")
        if self.sigma <= 0:
            raise FunnelError(f"sigma must be > 0, got {self.sigma}")

    def rho(self, t):
        """ρ(t), rad (eq. 26); ``t`` scalar or array of finite times >= 0, s (the funnel starts at
        t = 0; :class:`FunnelError` otherwise)."""
        t = _times(t)
        # eq. (26)
        return (self.rho0 - self.rho_inf) * np.exp(-self.p * t) + self.rho_inf

    def signs(self, e0) -> np.ndarray:
        """Case ``s`` (±1) of eqs. (27b)/(28) per joint for the initial error ``e0`` (n,).

        ``near="initial"``: :func:`error_signs` (+1 if ``e0 >= 0``); ``near="opposite"``: its
        negative. The error is then kept in ``(−σρ, ρ)`` for s = +1, ``(−ρ, σρ)`` for s = −1.
        """
        s = error_signs(e0)
        return s if self.near == "initial" else -s

    def derivatives(self, t: float) -> tuple[float, float, float]:
        """``(ρ, ρ̇, ρ̈)`` at a finite scalar ``t >= 0`` (rad, rad/s, rad/s²)."""
        if type(t) is not float or not 0.0 <= t < math.inf:
            t = float(_times(t))
        a = (self.rho0 - self.rho_inf) * math.exp(-self.p * t)
        return a + self.rho_inf, -self.p * a, self.p * self.p * a


def _times(t) -> np.ndarray:
    """``t`` as float time(s), finite and >= 0, or :class:`FunnelError` naming it."""
    if isinstance(t, (str, bytes, bool)) or t is None:
        raise FunnelError(f"t must be a time in s (a number), got {t!r}")
    try:
        a = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise FunnelError(f"t must be times in s (numbers), got {t!r}") from None
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise FunnelError(f"t must be finite times >= 0 s (the funnel starts at t = 0), got {t!r}")
    return a


def _number(v, name: str) -> float:
    """``v`` as a float, or :class:`FunnelError` naming ``name`` (a string, a bool, ``None``, a
    list are not numbers: ``"0.2"`` from a configuration is an error, not a TypeError)."""
    if isinstance(v, (str, bytes, bool)) or v is None:
        raise FunnelError(f"{name} must be a number, got {v!r}")
    try:
        return float(v)
    except (TypeError, ValueError):
        raise FunnelError(f"{name} must be a number, got {v!r}") from None


def _check_sigma(sigma) -> None:
    """``sigma`` must be a finite number > 0 (FunnelError naming it otherwise)."""
    try:
        ok = np.isfinite(sigma) and sigma > 0
    except TypeError:  # a string or None: not a number
        ok = False
    if not ok:
        raise FunnelError(f"sigma must be finite and > 0, got {sigma!r}")


def _check_sign(sign) -> np.ndarray:
    s = np.asarray(sign, float)
    if not np.all(np.isin(s, (-1.0, 1.0))):
        raise FunnelError(f"sign must contain only +1 or -1, got {sign}")
    return s


def _inside(x, sigma: float, sign, what: str = "normalised error x"):
    """``(s, y = s x)`` with ``y`` checked inside the open domain ``(−σ, 1)`` of P₊ (else FunnelError)."""
    _check_sigma(sigma)
    s = _check_sign(sign)
    y = s * np.asarray(x, float)
    if np.any(~np.isfinite(y)) or np.any(y <= -sigma) or np.any(y >= 1.0):
        raise FunnelError(f"{what}={x} outside the funnel domain for sigma={sigma}, sign={sign}")
    return s, y


def error_signs(e0) -> np.ndarray:
    """Case of eqs. (27b)/(28) per joint: +1 if ``e(0) >= 0`` else −1."""
    return np.where(np.asarray(e0, float) >= 0, 1.0, -1.0)


def _open_interval(s: np.ndarray, sigma: float):
    """Normalised-error domain ``(lo, hi)`` of P: ``(−σ, 1)`` for s=+1, ``(−1, σ)`` for s=−1."""
    return np.where(s > 0, -sigma, -1.0), np.where(s > 0, 1.0, sigma)


def transform(x, sigma: float, sign=1.0) -> np.ndarray:
    """η = P(x) (eqs. 28, 30, corrected so that P(0) = 0; errata E5.1).

    ``P₊(x) = ln((x + σ) / (σ (1 − x)))`` on ``(−σ, 1)`` and ``P(x; s) = s P₊(s x)``.

    Parameters
    ----------
    x : (n,) array_like
        Normalised error ``e / ρ``, dimensionless, inside the open domain.
    sigma : float
    sign : (n,) array_like of ±1

    Raises
    ------
    FunnelError
        If any ``x`` is outside the open domain (the log would be of a non-positive number).
    """
    s, y = _inside(x, sigma, sign)
    # eq. (28), corrected: ln((y + σ)/(σ(1 − y)))
    return s * np.log((y + sigma) / (sigma * (1.0 - y)))


def inverse_transform(eta, sigma: float, sign=1.0) -> np.ndarray:
    """x = R(η) (eq. 27b, corrected): ``R₊(η) = σ (e^η − 1) / (1 + σ e^η)``, ``R(η; s) = s R₊(s η)``.

    Maps all of ℝ onto the open domain of :func:`transform`; computed without overflow.
    A NaN η or a σ <= 0 is a :class:`FunnelError`.
    """
    _check_sigma(sigma)
    s = _check_sign(sign)
    y = s * np.asarray(eta, float)
    if np.any(np.isnan(y)):
        raise FunnelError(f"eta must not be NaN, got {eta}")
    # eq. (27b), corrected
    # σ(e^y − 1)/(1 + σ e^y) written with e^{−|y|} only
    ez = np.exp(-np.abs(y))
    pos = sigma * (1.0 - ez) / (ez + sigma)
    neg = sigma * (ez - 1.0) / (1.0 + sigma * ez)
    return s * np.where(y >= 0, pos, neg)


def transform_derivative(x, sigma: float, sign=1.0) -> np.ndarray:
    """dP/dx, the diagonal of Ṗ in eq. (33a): ``1/(s x + σ) + 1/(1 − s x)`` (> 0).

    Raises :class:`FunnelError` outside the open domain (as :func:`transform`).
    """
    s, y = _inside(x, sigma, sign)
    # eq. (33a)
    return 1.0 / (y + sigma) + 1.0 / (1.0 - y)


def paper_transform(x, sigma: float, sign=1.0) -> np.ndarray:
    """P exactly as printed in eq. (28) (``P(0) = ±ln σ``); for the errata, not for control.

    Same open domain as :func:`transform` (a :class:`FunnelError` outside it, not a NaN).
    """
    s, _ = _inside(x, sigma, sign)
    x = np.asarray(x, float)
    with np.errstate(invalid="ignore", divide="ignore"):  # np.where evaluates both cases
        # eq. (28) as printed
        return np.where(s > 0, np.log((x + sigma) / (1.0 - x)), np.log((x + 1.0) / (sigma - x)))


def paper_inverse(eta, sigma: float, sign=1.0) -> np.ndarray:
    """R exactly as printed in eq. (27b); the inverse of :func:`paper_transform`."""
    s = _check_sign(sign)
    if np.any(np.isnan(np.asarray(eta, float))):
        raise FunnelError(f"eta must not be NaN, got {eta}")
    with np.errstate(over="ignore"):          # e^η = inf for large η: the forms below give the limit
        E = np.exp(np.asarray(eta, float))
    # eq. (27b) as printed, (e^η − σ)/(1 + e^η) = 1 − (1+σ)/(1+e^η), (σe^η − 1)/(1 + e^η) = σ − (1+σ)/(1+e^η)
    tail = (1.0 + sigma) / (1.0 + E)
    return np.where(s > 0, 1.0 - tail, sigma - tail)


def funnel_from(cfg: dict) -> Funnel:
    """The :class:`Funnel` of a configuration's ``funnel`` section (``rho0``, ``rho_inf``, ``p``,
    ``sigma`` and optionally ``near``, default ``"initial"``), e.g. ``funnel_from(cfg["controller"])``."""
    f = cfg["funnel"]
    return Funnel(f["rho0"], f["rho_inf"], f["p"], f["sigma"], f.get("near", "initial"))


def funnel_bounds(funnel: Funnel, t, sign) -> tuple[np.ndarray, np.ndarray]:
    """Prescribed bounds (lower, upper) on e(t), rad: ``(−σρ, ρ)`` if s=+1, ``(−ρ, σρ)`` if s=−1.

    ``t`` (N,) gives arrays (N, n) for ``sign`` (n,).
    """
    s = _check_sign(sign)
    rho = np.asarray(funnel.rho(t))[..., None] if np.ndim(t) else funnel.rho(t)
    lo, hi = _open_interval(s, funnel.sigma)
    return lo * rho, hi * rho


def desired_velocity(e, qd_d, rho: float, rho_dot: float, eta, k1) -> np.ndarray:
    """v^d (eq. 31): ``v^d = −k1 ρ η + q̇_d + (ρ̇/ρ) e`` (rad/s), all joint-wise.

    ``rho`` must be finite and > 0 (a :class:`FunnelError` otherwise: ρ̇/ρ would be inf or NaN).
    """
    if not (np.isfinite(rho) and rho > 0):
        raise FunnelError(f"rho must be finite and > 0, got {rho}")
    # eq. (31)
    return -np.asarray(k1) * rho * eta + qd_d + (rho_dot / rho) * e


def settling_time_bound(funnel: Funnel, band: float = 0.05) -> float:
    """Time after which the funnel stays within ``band`` of its final width, s.

    ``ρ(t) <= (1 + band) ρ∞``  ⇔  ``t >= ln((ρ0 − ρ∞)/(band ρ∞)) / p``. Since the error is kept
    inside ``max(1, σ) ρ(t)``, this is when the guaranteed envelope has settled to within
    ``band`` of ``max(1, σ) ρ∞``; it does not depend on σ (errata E5.3).
    """
    band = _number(band, "band")
    if not band > 0:
        raise FunnelError(f"band must be > 0, got {band}")
    return max(0.0, float(np.log((funnel.rho0 - funnel.rho_inf) / (band * funnel.rho_inf)) / funnel.p))


def paper_settling_time_bound(funnel: Funnel) -> float:
    """The printed bound ``(max(1, σ)/p) ln((ρ0 − ρ∞)/(1.05 ρ∞))`` of §III-A, for comparison."""
    return float(max(1.0, funnel.sigma) / funnel.p * np.log((funnel.rho0 - funnel.rho_inf) / (1.05 * funnel.rho_inf)))
