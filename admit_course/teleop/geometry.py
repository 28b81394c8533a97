"""The human arm geometry-vector approach: seven arm angles from Kinect points (§II-B of [1]).

Implements eqs. (1), (2) and (3a)–(3d) of [1]. The paper's Fig. 3 (which Kinect joints are
the points O, E, A, B, D, I, K) is not in its text; this module fixes it as
(:data:`ARM_POINTS`, justified in ``notebooks/01_geometry_vector.ipynb``), for the right arm:

====  ===============  =====================================================================
O     HipRight         below the shoulder: ``EO`` is the trunk's downward axis
E     ShoulderRight    the shoulder (vertex of the shoulder angles)
A     ElbowRight       the elbow
B     WristRight       the wrist (origin of the hand vectors)
D     ShoulderLeft     across the chest: plane ``OED`` is the frontal (coronal) plane; the
                       other shoulder gives the longest baseline (less noise than SpineShoulder)
I     ThumbRight       the thumb tip: with ``K`` spans the hand plane; off the forearm axis, so
                       plane ``ABI`` carries the forearm roll
K     HandTipRight     the hand tip: ``BK`` is the hand's direction ``X7`` of eq. (3a)
====  ===============  =====================================================================

(HandTip and Thumb are the only Kinect points that can carry the wrist: ``Hand`` lies almost
on the wrist–forearm line.) The left arm uses the mirrored joints and is computed on the
mirror image of the skeleton (x -> -x), so that a mirrored pose gives *the same* seven angles
(anatomical convention: both arms' angles mean the same motion).

The seven angles, ``q_d1 ... q_d7`` (rad), all computed from difference vectors (eq. (1)) with
the vector angle (eq. (2)) or the signed angle between two planes through a common axis
(computed from the planes' normals, signed by the axis, :func:`plane_angle`):

1. shoulder yaw ``= plane_angle(OE; DE, EA)``: the plane ``OEA`` from the lateral half of the
   frontal plane ``OED``, about the trunk axis; 0 = arm sideways, +pi/2 = arm forward; (-pi, pi].
2. shoulder pitch ``= angle(EO, EA)`` (``∠OEA``): 0 arm down, pi/2 horizontal; [0, pi].
3. shoulder roll ``= plane_angle(EA; EO, AB)``: plane ``EAB`` from plane ``OEA`` about the upper
   arm; 0 = forearm bent towards the hip side; (-pi, pi].
4. elbow pitch ``= angle(AE, AB)`` (``∠EAB``): pi = straight arm; [0, pi].
5. elbow roll ``= plane_angle(AB; AE, BI)``: plane ``ABI`` from plane ``EAB`` about the
   forearm; 0 = thumb on the shoulder side of the elbow plane; (-pi, pi].
6. wrist yaw: the signed angle between the forearm ``AB`` and the hand plane,
   ``pi/2 - angle(Z7, AB)``; [-pi/2, pi/2].
7. wrist pitch: the signed angle from ``X5`` to ``Y7`` about ``Z7`` (eqs. (3a)–(3d)); (-pi, pi].

Where a plane is undefined (collinear points: a straight arm, an arm along the trunk axis,
a forearm perpendicular to the hand plane) or a vector has zero length, the angle is *invalid*:
:func:`arm_angles_frame` raises :class:`DegenerateGeometry` naming the joints, and
:func:`arm_angles` (a whole recording) marks it in ``valid`` and keeps the reason (or raises
with ``strict=True``), never a silent NaN.

References
----------
[1] C. Yang, G. Peng, L. Cheng, J. Na, Z. Li, "Force Sensorless Admittance Control for
    Teleoperation of Uncertain Robot Manipulator Using Neural Networks", IEEE T-SMC: Systems.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from admit_course.teleop.skeleton import INFERRED, JOINT_INDEX, NOT_TRACKED, Recording

__all__ = [
    "ANGLE_NAMES", "ARM_POINTS", "ANGLE_POINTS", "DegenerateGeometry", "vector", "vector_angle",
    "plane_angle", "wrist_k", "wrist_frame", "arm_angles_points", "arm_angles_frame",
    "ArmAngles", "arm_angles", "MIN_SIN", "MIN_LENGTH", "mirror",
]

#: the seven human arm angles q_d1 ... q_d7 of [1], in order
ANGLE_NAMES = ("shoulder_yaw", "shoulder_pitch", "shoulder_roll", "elbow_pitch", "elbow_roll",
               "wrist_yaw", "wrist_pitch")

#: Fig. 3 of [1] (not in the text), fixed here: point letter -> Kinect v2 joint, per arm
ARM_POINTS = {
    "right": {"O": "HipRight", "E": "ShoulderRight", "A": "ElbowRight", "B": "WristRight",
              "D": "ShoulderLeft", "I": "ThumbRight", "K": "HandTipRight"},
    "left": {"O": "HipLeft", "E": "ShoulderLeft", "A": "ElbowLeft", "B": "WristLeft",
             "D": "ShoulderRight", "I": "ThumbLeft", "K": "HandTipLeft"},
}
#: which points each angle depends on
ANGLE_POINTS = {
    "shoulder_yaw": "OEDA", "shoulder_pitch": "OEA", "shoulder_roll": "OEAB", "elbow_pitch": "EAB",
    "elbow_roll": "EABI", "wrist_yaw": "ABIK", "wrist_pitch": "ABIK",
}
#: default degeneracy threshold: a plane through vectors u, v is undefined if sin(u, v) < MIN_SIN
MIN_SIN = 0.05
#: vectors shorter than this (m) have no direction
MIN_LENGTH = 1e-4


class DegenerateGeometry(ValueError):
    """An angle is undefined: a zero-length vector or collinear points (the message names them)."""


def _norm(v: np.ndarray) -> np.ndarray:
    return np.linalg.norm(v, axis=-1)


def _dot(a, b) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _finite(where: str, **arrays) -> list[np.ndarray]:
    """The arrays as floats; ``ValueError`` naming the first with a non-finite entry."""
    out = []
    for name, x in arrays.items():
        x = np.asarray(x, float)
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{where}: {name} has non-finite entries")
        out.append(x)
    return out


def vector(P, Q) -> np.ndarray:
    """Eq. (1): the vector from point ``P`` to point ``Q``, ``PQ = Q - P``; ``(..., 3)``, m."""
    return np.asarray(Q, float) - np.asarray(P, float)  # eq. (1)


def _angle(v1, v2) -> np.ndarray:
    """Eq. (2) in its atan2 form, no length check (NaN-free; 0 for a zero vector)."""
    return np.arctan2(_norm(np.cross(v1, v2)), _dot(v1, v2))  # eq. (2)


def vector_angle(v1, v2) -> np.ndarray:
    """Eq. (2): the angle (rad, in [0, pi]) between ``v1`` and ``v2`` (``(..., 3)`` arrays).

    Eq. (2) gives ``cos(v1, v2) = v1·v2 / (|v1||v2|)``; the same angle is computed as
    ``atan2(|v1 x v2|, v1·v2)``, which keeps full precision near 0 and pi where ``arccos`` loses
    half the digits (the notebook checks both agree).

    Raises
    ------
    DegenerateGeometry
        If a vector is shorter than :data:`MIN_LENGTH`.
    ValueError
        If an entry is not finite (the message names the vector).
    """
    v1, v2 = _finite("vector_angle", v1=v1, v2=v2)
    if np.any(_norm(v1) < MIN_LENGTH) or np.any(_norm(v2) < MIN_LENGTH):
        raise DegenerateGeometry("vector_angle: zero-length vector")
    return _angle(v1, v2)


def plane_angle(axis, a, b) -> np.ndarray:
    """Signed angle (rad, (-pi, pi]) from the half-plane ``(axis, a)`` to the half-plane ``(axis, b)``.

    The two planes share the line ``axis``; their normals are ``n_a = axis x a`` and
    ``n_b = axis x b`` and the angle between the planes is the angle between the normals
    (eq. (2) applied to ``n_a, n_b``), signed positive when the rotation from ``n_a`` to ``n_b``
    is counter-clockwise about ``axis``::

        angle = atan2(axis_hat · (n_a x n_b), n_a · n_b)

    which equals ``atan2(axis_hat · (a x b), a_perp · b_perp)`` with the components of ``a, b``
    perpendicular to the axis (the notebook proves it with sympy).

    Raises
    ------
    DegenerateGeometry
        If ``a`` or ``b`` is (nearly) parallel to ``axis`` (``sin < MIN_SIN``), so a plane is
        undefined, or a vector has zero length.
    ValueError
        If an entry is not finite (the message names the vector).
    """
    axis, a, b = _finite("plane_angle", axis=axis, a=a, b=b)
    val, ok = _plane_angle(axis, a, b, MIN_SIN)
    if not np.all(ok):
        raise DegenerateGeometry("plane_angle: a vector is parallel to the axis, the plane is undefined")
    return val


def _sin(u, v) -> np.ndarray:
    """|sin| of the angle between u and v (0 where a vector has zero length)."""
    nu, nv = _norm(u), _norm(v)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = _norm(np.cross(u, v)) / (nu * nv)
    return np.where((nu < MIN_LENGTH) | (nv < MIN_LENGTH), 0.0, s)


def _plane_angle(axis, a, b, min_sin):
    n_a = np.cross(axis, a)
    n_b = np.cross(axis, b)
    na = _norm(axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        ax_hat = axis / na[..., None]
    val = np.arctan2(_dot(ax_hat, np.cross(n_a, n_b)), _dot(n_a, n_b))  # eq. (2) on the normals, signed
    ok = (_sin(axis, a) >= min_sin) & (_sin(axis, b) >= min_sin)
    return val, ok


def wrist_k(BI, BK, AB) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form solution ``(k1, k2)`` of eqs. (3b)–(3d): ``X5 = k1 BI + k2 BK`` is the unit
    vector of the hand plane perpendicular to the forearm.

    Eq. (3c), ``X5 · AB = 0``, gives ``(k1, k2) ∝ (BK·AB, -BI·AB)``; eq. (3d), ``|X5| = 1``,
    the scale::

        k1 = (BK·AB) / N,   k2 = -(BI·AB) / N,   N = |(BK·AB) BI - (BI·AB) BK|

    Of the two roots (``±``) this is the one with ``X5 = Z7 x AB_p / |AB_p|`` (``AB_p`` the
    projection of the forearm on the hand plane), since ``(BK·AB) BI - (BI·AB) BK =
    AB x (BI x BK)``: it fixes the sign of the wrist pitch.

    Raises
    ------
    DegenerateGeometry
        If ``N`` vanishes (hand plane undefined, or perpendicular to the forearm).
    ValueError
        If an entry is not finite (the message names the vector).
    """
    BI, BK, AB = _finite("wrist_k", BI=BI, BK=BK, AB=AB)
    k1, k2, N = _wrist_k(BI, BK, AB)
    if np.any(N <= 1e-15):
        raise DegenerateGeometry("wrist_k: eqs. (3c)-(3d) have no unique solution (hand plane undefined or perpendicular to the forearm)")
    return k1, k2


def _wrist_k(BI, BK, AB):
    """``(k1, k2, N)`` of :func:`wrist_k`, no check (``k`` is inf/NaN where ``N = 0``)."""
    a, b = _dot(BI, AB), _dot(BK, AB)
    N = _norm(b[..., None] * BI - a[..., None] * BK)
    with np.errstate(invalid="ignore", divide="ignore"):
        return b / N, -a / N, N  # eqs. (3c)-(3d)


def wrist_frame(BI, BK) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (3a), corrected: the hand frame ``(X7, Y7, Z7)`` from the wrist vectors.

    ``X7 = BK/|BK|``, ``Z7 = (BK x BI)/|BK x BI|`` and ``Y7 = Z7 x X7`` (a right-handed frame).
    The paper prints ``Z7 = Y7 x X7`` (a left-handed frame) and normalises by ``|BK||BI|``
    (not a unit vector unless ``BK ⟂ BI``): errata E3.1 and E3.2.

    Raises
    ------
    DegenerateGeometry
        If ``BI`` and ``BK`` are parallel or one has zero length (hand plane undefined).
    ValueError
        If an entry is not finite (the message names the vector).
    """
    BI, BK = _finite("wrist_frame", BI=BI, BK=BK)
    if np.any(_sin(BI, BK) <= 1e-12):
        raise DegenerateGeometry("wrist_frame: BI and BK are parallel or zero (hand plane undefined)")
    return _wrist_frame(BI, BK)


def _wrist_frame(BI, BK):
    """:func:`wrist_frame` without the check (NaN where the hand plane is undefined)."""
    X7 = BK / _norm(BK)[..., None]  # eq. (3a)
    c = np.cross(BK, BI)
    Z7 = c / _norm(c)[..., None]  # eq. (3a), unit (erratum E3.1)
    Y7 = np.cross(Z7, X7)  # eq. (3a), right-handed (erratum E3.2)
    return X7, Y7, Z7


def mirror(points: np.ndarray) -> np.ndarray:
    """Mirror image ``x -> -x`` of points ``(..., 3)`` (turns a left arm into a right arm)."""
    out = np.array(points, float, copy=True)
    out[..., 0] *= -1
    return out


def arm_angles_points(P: dict[str, np.ndarray], min_sin: float = MIN_SIN) -> tuple[np.ndarray, np.ndarray, list]:
    """The seven angles from the points ``P["O"] ... P["K"]`` (each ``(..., 3)``, m), *right-arm*
    convention (mirror a left arm first).

    Returns
    -------
    angles : (..., 7) ndarray, rad
        ``q_d1 ... q_d7`` (:data:`ANGLE_NAMES`); invalid entries are NaN.
    valid : (..., 7) ndarray of bool
    why : list of 7 (..., ) arrays of str
        For each angle, the reason of invalidity ('' where valid).
    """
    O, E, A, B, D, I, K = (np.asarray(P[c], float) for c in "OEABDIK")
    # eq. (1)
    EO, ED, EA, AB, AE = vector(E, O), vector(E, D), vector(E, A), vector(A, B), vector(A, E)
    BI, BK, OE, DE = vector(B, I), vector(B, K), vector(O, E), vector(D, E)
    shape = EO.shape[:-1]
    reasons = [np.full(shape, "", dtype=object) for _ in range(7)]
    valid = np.ones(shape + (7,), bool)

    def need_len(idx, vec, name):
        bad = _norm(vec) < MIN_LENGTH
        for i in idx:
            reasons[i] = np.where(bad & (reasons[i] == ""), f"zero-length vector {name}", reasons[i])
            valid[..., i] &= ~bad

    def need_sin(idx, u, v, what):
        bad = _sin(u, v) < min_sin
        for i in idx:
            reasons[i] = np.where(bad & (reasons[i] == ""), what, reasons[i])
            valid[..., i] &= ~bad

    need_len((0, 1, 2), EO, "E->O")
    need_len((0,), ED, "E->D")
    need_len((0, 1, 2, 3), EA, "E->A")
    need_len((2, 3, 4, 5, 6), AB, "A->B")
    need_len((4, 5, 6), BI, "B->I")
    need_len((5, 6), BK, "B->K")
    need_sin((0,), EO, ED, "O, E, D collinear (frontal plane OED undefined)")
    need_sin((0, 2), EO, EA, "O, E, A collinear (arm along the trunk axis: plane OEA undefined)")
    need_sin((2, 4), EA, AB, "E, A, B collinear (straight arm: plane EAB undefined)")
    need_sin((4,), AB, BI, "A, B, I collinear (thumb on the forearm axis: plane ABI undefined)")
    need_sin((5, 6), BI, BK, "B, I, K collinear (hand plane BIK undefined)")

    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.empty(shape + (7,))
        q[..., 0] = _plane_angle(OE, DE, EA, 0.0)[0]
        q[..., 1] = _angle(EO, EA)  # eq. (2)
        q[..., 2] = _plane_angle(EA, EO, AB, 0.0)[0]
        q[..., 3] = _angle(AE, AB)  # eq. (2)
        q[..., 4] = _plane_angle(AB, AE, BI, 0.0)[0]
        X7, Y7, Z7 = _wrist_frame(BI, BK)  # eq. (3a), corrected
        # wrist yaw: angle between the forearm and the hand plane = pi/2 - angle(Z7, AB), eq. (2)
        q[..., 5] = np.pi / 2 - _angle(Z7, AB)
        # eqs. (3c)-(3d) solved for k1, k2 in closed form (wrist_k), then eq. (3b)
        k1, k2, N = _wrist_k(BI, BK, AB)
        X5 = k1[..., None] * BI + k2[..., None] * BK  # eq. (3b)
        # forearm perpendicular to the hand plane: X5 undefined
        AB_p = AB - _dot(AB, Z7)[..., None] * Z7
        bad = (_norm(AB_p) < min_sin * _norm(AB)) | ~np.isfinite(N)
        reasons[6] = np.where(bad & (reasons[6] == ""), "forearm AB perpendicular to the hand plane (X5 undefined)", reasons[6])
        valid[..., 6] &= ~bad
        # wrist pitch: signed angle from X5 to Y7 about Z7
        q[..., 6] = np.arctan2(_dot(Z7, np.cross(X5, Y7)), _dot(X5, Y7))
    valid &= np.isfinite(q)
    q = np.where(valid, q, np.nan)
    return q, valid, reasons


def _points(positions: np.ndarray, side: str) -> dict[str, np.ndarray]:
    if side not in ARM_POINTS:
        raise ValueError(f"arm must be 'right' or 'left', got {side!r}")
    pos = np.asarray(positions, float)
    if side == "left":
        pos = mirror(pos)
    return {c: pos[..., JOINT_INDEX[j], :] for c, j in ARM_POINTS[side].items()}


def arm_angles_frame(positions, side: str = "right", min_sin: float = MIN_SIN) -> np.ndarray:
    """The seven angles (rad, :data:`ANGLE_NAMES`) of one frame of 25 Kinect joints ``(25, 3)``.

    Raises
    ------
    DegenerateGeometry
        Naming the angle, the points and the Kinect joints, if any angle is undefined
        (zero-length vector, collinear points) or a coordinate is not finite.
    """
    pos = np.asarray(positions, float)
    if pos.shape != (25, 3):
        raise ValueError(f"positions must have shape (25, 3), got {pos.shape}")
    P = _points(pos, side)
    for c, p in P.items():
        if not np.all(np.isfinite(p)):
            raise DegenerateGeometry(f"point {c} ({ARM_POINTS[side][c]}) has non-finite coordinates {p.tolist()}")
    q, valid, why = arm_angles_points(P, min_sin)
    for i, name in enumerate(ANGLE_NAMES):
        if not valid[i]:
            joints = ", ".join(ARM_POINTS[side][c] for c in ANGLE_POINTS[name])
            raise DegenerateGeometry(f"{name} undefined: {why[i]} (points {ANGLE_POINTS[name]} = {joints})")
    return q


@dataclass(frozen=True)
class ArmAngles:
    """The seven angles over a recording.

    Attributes
    ----------
    t : (T,) s
    q : (T, 7) rad, :data:`ANGLE_NAMES` order; NaN exactly where ``valid`` is False
    valid : (T, 7) bool, the angle could be computed from tracked (or inferred) points
    inferred : (T, 7) bool, the angle depends on at least one *inferred* joint
    side : "right" | "left"
    issues : list of (frame, angle name, reason) for every invalid entry
    """

    t: np.ndarray
    q: np.ndarray
    valid: np.ndarray
    inferred: np.ndarray
    side: str
    issues: list = field(default_factory=list)


def arm_angles(rec: Recording, side: str = "right", *, min_sin: float = MIN_SIN, strict: bool = False) -> ArmAngles:
    """The seven angles of every frame of ``rec`` (vectorised).

    An angle is invalid in a frame where one of its points is not tracked (state 0), not
    finite, or exactly at ``(0, 0, 0)`` (the sensor's own position, where no body point can be:
    what a Kinect writes for a joint it does not see, whatever its state), or its geometry is
    degenerate (see :func:`arm_angles_points`). A missing point is the reason given, before any
    degenerate geometry it causes. With ``strict`` the
    first invalid entry raises :class:`DegenerateGeometry` naming the frame, the angle and the
    joints; otherwise it is NaN in ``q``, False in ``valid`` and listed in ``issues`` (the
    documented safe behaviour: :mod:`admit_course.teleop.conditioning` bridges such gaps).
    """
    if side not in ARM_POINTS:
        raise ValueError(f"arm must be 'right' or 'left', got {side!r}")
    P = _points(rec.positions, side)
    q, valid, why = arm_angles_points(P, min_sin)
    names = ARM_POINTS[side]
    inferred = np.zeros_like(valid)
    issues = []
    for i, aname in enumerate(ANGLE_NAMES):
        missing = np.zeros(len(rec), bool)
        for c in ANGLE_POINTS[aname]:
            j = JOINT_INDEX[names[c]]
            st = rec.states[:, j]
            untracked = (st == NOT_TRACKED) | ~np.all(np.isfinite(rec.positions[:, j]), axis=-1)
            at_origin = ~untracked & np.all(rec.positions[:, j] == 0.0, axis=-1)
            why[i] = np.where(untracked & ~missing, f"joint {names[c]} not tracked", why[i])
            missing |= untracked
            why[i] = np.where(at_origin & ~missing, f"joint {names[c]} at (0, 0, 0) (no coordinates)", why[i])
            missing |= at_origin
            inferred[:, i] |= st == INFERRED
        valid[:, i] &= ~missing
    q = np.where(valid, q, np.nan)
    for k, i in np.argwhere(~valid):
        msg = why[i][k] or "undefined"
        if strict:
            joints = ", ".join(names[c] for c in ANGLE_POINTS[ANGLE_NAMES[i]])
            raise DegenerateGeometry(f"frame {k} (t = {rec.t[k]:.3f} s): {ANGLE_NAMES[i]} undefined: {msg} (joints {joints})")
        issues.append((int(k), ANGLE_NAMES[i], msg))
    return ArmAngles(rec.t.copy(), q, valid, inferred & valid, side, issues)
