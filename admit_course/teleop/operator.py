"""A synthetic operator: a human arm kinematic model that turns known angle trajectories into
Kinect v2 skeleton recordings, with optional Kinect-like noise, jitter and dropped / inferred
frames (seeded).

The arm model is the exact inverse of :mod:`admit_course.teleop.geometry`: given the seven angles
``q_d1 ... q_d7`` it places the elbow, wrist, thumb tip and hand tip so that the geometry-vector
approach recovers them (to rounding), which is what the round-trip tests check. The rest of the
body (trunk, head, legs, the other arm at rest) is a fixed symmetric skeleton.

Body frame (the operator's): ``x`` to the operator's right, ``y`` up, ``z`` backwards (so
``(x, y, z)`` is right-handed). The body stands ``distance`` metres in front of the sensor,
facing it, turned by ``body_yaw`` (rad, about the vertical). The Kinect camera frame has ``z``
away from the sensor and ``x`` to the sensor's left, so an operator facing the camera has his
right shoulder at positive camera ``x`` (as in the real recordings).

Construction (right arm; a left arm is built as a right arm and mirrored, see
:func:`admit_course.teleop.geometry.mirror`), with ``w = EO/|EO|`` (trunk down), ``l`` the lateral unit
vector (``-ED`` perpendicular to ``w``) and ``g = l x w`` (forward):

- upper arm ``u = cos q2 w + sin q2 (cos q1 l + sin q1 g)``, ``A = E + L_upper u``;
- with ``r`` the unit component of ``EO`` perpendicular to ``u``, the forearm is
  ``f = -cos q4 u + sin q4 (cos q3 r + sin q3 u x r)``, ``B = A + L_fore f``;
- the hand frame has palm normal ``Z7`` at ``pi/2 - q6`` from ``f``, hand direction ``X7`` at
  ``q7`` from the forearm's projection on the palm, thumb at ``thumb_angle`` from ``X7``
  (towards ``Y7``); the hand's rotation about ``f`` is solved in closed form so that plane
  ``ABI`` is at ``q5`` from plane ``EAB``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from admit_course.teleop.geometry import ANGLE_NAMES, ARM_POINTS, mirror
from admit_course.teleop.skeleton import (
    INFERRED, JOINT_INDEX, JOINTS, N_JOINTS, NOT_TRACKED, TRACKED, Recording, save_recording,
)

__all__ = ["ArmModel", "KinectNoise", "WORKSPACE", "arm_points", "synthesize", "static_pose",
           "elbow_reciprocation", "in_workspace", "PAPER_NOISE", "PAPER_RECORDINGS", "write_paper_recordings"]

#: the joint ranges the arm model allows (rad): every angle is well defined (no collinear
#: points) inside them, and they cover a human arm's range of motion.
WORKSPACE = {
    "shoulder_yaw": (-np.pi, np.pi),
    "shoulder_pitch": (0.15, np.pi - 0.15),
    "shoulder_roll": (-np.pi, np.pi),
    "elbow_pitch": (0.45, np.pi - 0.12),
    "elbow_roll": (-np.pi, np.pi),
    "wrist_yaw": (-1.2, 1.2),
    "wrist_pitch": (-0.5, 1.0),
}


@dataclass(frozen=True)
class ArmModel:
    """Segment lengths (m) and body placement of the synthetic operator.

    Defaults: an adult of about 1.75 m (segment proportions of Winter's anthropometric
    tables), 3 m in front of the sensor (§IV-A), shoulder height 1.45 m with the sensor at
    0.8 m.
    """

    upper_arm: float = 0.30  #: shoulder -> elbow
    forearm: float = 0.26  #: elbow -> wrist
    hand_tip: float = 0.18  #: wrist -> hand tip
    thumb: float = 0.09  #: wrist -> thumb tip
    thumb_angle: float = 0.7  #: rad, angle between BK and BI in the palm plane
    shoulder_half_width: float = 0.19
    hip_half_width: float = 0.10
    trunk: float = 0.52  #: shoulder line -> hip line (vertical)
    distance: float = 3.0  #: sensor -> body, m
    height: float = 0.65  #: shoulder height above the sensor, m
    body_yaw: float = 0.0  #: rad, operator turned about the vertical (0 = facing the sensor)
    lateral: float = 0.0  #: m, operator offset along camera x

    def __post_init__(self):
        for name in ("upper_arm", "forearm", "hand_tip", "thumb", "shoulder_half_width", "hip_half_width", "trunk", "distance"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"ArmModel.{name} must be a positive length, got {v}")
        if not 0.2 <= self.thumb_angle <= np.pi - 0.2:
            raise ValueError(f"ArmModel.thumb_angle must be in [0.2, pi - 0.2] rad, got {self.thumb_angle}")

    def body_to_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """``(R, p)``: camera coordinates of a body point ``x_b`` are ``R @ x_b + p``.

        Body origin: the middle of the shoulder line.
        """
        c, s = np.cos(self.body_yaw), np.sin(self.body_yaw)
        # facing the camera: body x (right) -> camera +x, body y (up) -> camera +y,
        # body z (backwards) -> camera +z (away from the sensor); then the body yaw about y
        R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        return R, np.array([self.lateral, self.height, self.distance])


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def in_workspace(q: np.ndarray) -> np.ndarray:
    """Whether each ``(..., 7)`` angle vector is inside :data:`WORKSPACE` (bool ``(...)``)."""
    q = np.asarray(q, float)
    lo = np.array([WORKSPACE[n][0] for n in ANGLE_NAMES])
    hi = np.array([WORKSPACE[n][1] for n in ANGLE_NAMES])
    return np.all((q >= lo) & (q <= hi), axis=-1)


def _body_points(model: ArmModel) -> np.ndarray:
    """The 25 joints in the body frame (m), arms at rest (hanging, slightly bent)."""
    P = np.zeros((N_JOINTS, 3))
    sw, hw, tr = model.shoulder_half_width, model.hip_half_width, model.trunk
    pts = {
        "SpineShoulder": (0, 0, 0), "Neck": (0, 0.08, 0), "Head": (0, 0.22, 0),
        "SpineMid": (0, -0.28, 0.01), "SpineBase": (0, -tr, 0.02),
        "ShoulderRight": (sw, -0.02, 0), "ShoulderLeft": (-sw, -0.02, 0),
        "HipRight": (hw, -tr, 0.02), "HipLeft": (-hw, -tr, 0.02),
        "KneeRight": (hw, -tr - 0.45, 0.0), "KneeLeft": (-hw, -tr - 0.45, 0.0),
        "AnkleRight": (hw, -tr - 0.88, 0.03), "AnkleLeft": (-hw, -tr - 0.88, 0.03),
        "FootRight": (hw, -tr - 0.93, -0.08), "FootLeft": (-hw, -tr - 0.93, -0.08),
    }
    for name, xyz in pts.items():
        P[JOINT_INDEX[name]] = xyz
    # both arms at rest, built with the arm model itself (right, then mirrored for the left)
    rest = np.array([0.0, 0.12, 0.0, np.pi - 0.25, 0.0, 0.0, 0.2])
    right = arm_points(rest, model, _base=P)
    for c in "ABIK":
        P[JOINT_INDEX[ARM_POINTS["right"][c]]] = right[c]
    P[JOINT_INDEX["HandRight"]] = right["B"] + 0.4 * (right["K"] - right["B"])
    for part in ("Elbow", "Wrist", "Hand", "HandTip", "Thumb"):
        P[JOINT_INDEX[part + "Left"]] = P[JOINT_INDEX[part + "Right"]] * np.array([-1.0, 1.0, 1.0])
    return P


def arm_points(q, model: ArmModel | None = None, _base: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Body-frame positions (m) of the right arm's points ``A, B, I, K`` (and ``O, E, D``) for the
    angles ``q`` ``(..., 7)`` (rad, :data:`ANGLE_NAMES`). The inverse of
    :func:`admit_course.teleop.geometry.arm_angles_points`.
    """
    model = model or ArmModel()
    q = np.asarray(q, float)
    if q.shape[-1] != 7:
        raise ValueError(f"q must have 7 angles in its last axis, got shape {q.shape}")
    base = _body_points(model) if _base is None else _base
    O, E, D = (base[JOINT_INDEX[ARM_POINTS["right"][c]]] for c in "OED")
    q1, q2, q3, q4, q5, q6, q7 = np.moveaxis(q, -1, 0)
    ex = lambda a: np.asarray(a)[..., None]  # noqa: E731
    w = _unit(O - E)
    m = (D - E) - np.dot(D - E, w) * w
    ell = -_unit(m)
    g = np.cross(ell, w)
    # upper arm
    u = ex(np.cos(q2)) * w + ex(np.sin(q2)) * (ex(np.cos(q1)) * ell + ex(np.sin(q1)) * g)
    A = E + model.upper_arm * u
    # forearm: angle q4 from AE = -u, rotated q3 from plane OEA about u
    r = _unit(w - ex(u @ w) * u)
    s = np.cross(u, r)
    f = -ex(np.cos(q4)) * u + ex(np.sin(q4)) * (ex(np.cos(q3)) * r + ex(np.sin(q3)) * s)
    B = A + model.forearm * f
    # hand: frame at hand rotation beta about f, then beta solved so plane ABI is at q5
    r2 = _unit(-u - ex(np.einsum("...i,...i->...", -u, f)) * f)
    s2 = np.cross(f, r2)

    def hand(beta):
        Z7 = ex(np.sin(q6)) * f + ex(np.cos(q6)) * (ex(np.cos(beta)) * r2 + ex(np.sin(beta)) * s2)
        fp = _unit(f - ex(np.einsum("...i,...i->...", f, Z7)) * Z7)
        X7 = ex(np.cos(q7)) * fp + ex(np.sin(q7)) * np.cross(Z7, fp)
        Y7 = np.cross(Z7, X7)
        th = model.thumb_angle
        BI = np.cos(th) * X7 + np.sin(th) * Y7
        return X7, BI

    _, BI0 = hand(np.zeros_like(q1))
    c0 = np.arctan2(np.einsum("...i,...i->...", BI0, s2), np.einsum("...i,...i->...", BI0, r2))
    X7, BI = hand(q5 - c0)
    K = B + model.hand_tip * X7
    I = B + model.thumb * BI
    shape = q1.shape
    bc = lambda p: np.broadcast_to(p, shape + (3,)).copy()  # noqa: E731
    return {"O": bc(O), "E": bc(E), "D": bc(D), "A": A, "B": B, "I": I, "K": K}


@dataclass(frozen=True)
class KinectNoise:
    """Kinect-like corruption of a synthetic recording (all seeded by ``seed``).

    pos_std : m, isotropic Gaussian jitter of every tracked joint, per frame (default 4 mm,
        the order of Kinect v2 skeleton jitter at 2–3 m)
    inferred_std : m, extra jitter of a joint marked inferred
    p_inferred : per frame, probability that each hand joint (wrist, hand, hand tip, thumb) of
        the working arm is reported *inferred*
    p_untracked : per frame, probability that each of those joints is *not tracked* (NaN)
    p_drop : per frame, probability that the frame is missing (a gap in the timestamps)
    t_std : s, Gaussian jitter of the timestamps (clipped so that times increase)
    """

    pos_std: float = 0.004
    inferred_std: float = 0.015
    p_inferred: float = 0.0
    p_untracked: float = 0.0
    p_drop: float = 0.0
    t_std: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in ("pos_std", "inferred_std", "t_std"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"KinectNoise.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("p_inferred", "p_untracked", "p_drop"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"KinectNoise.{name} must be in [0, 1), got {getattr(self, name)}")
        if self.p_inferred + self.p_untracked >= 1:
            raise ValueError(f"KinectNoise.p_inferred + p_untracked must be < 1, got {self.p_inferred + self.p_untracked}")


def synthesize(t, q, model: ArmModel | None = None, noise: KinectNoise | None = None,
               arm: str = "right", sway_std: float = 0.0) -> Recording:
    """A :class:`Recording` of the operator performing the angle trajectory ``q``.

    Parameters
    ----------
    t : (T,) s, frame times (e.g. ``np.arange(T) / 30``)
    q : (T, 7) rad, the working arm's angles (:data:`ANGLE_NAMES`), anatomical convention
    model : ArmModel
    noise : KinectNoise, optional (None: noise-free, every joint tracked)
    arm : "right" | "left", the working arm (the other stays at rest)
    sway_std : m, slow random sway of the whole body (the operator "cannot ensure that the arm
        is completely stationary", §IV-A), a smoothed random walk, seeded with ``noise.seed``

    Returns
    -------
    Recording
        ``meta`` holds the generator parameters.
    """
    model = model or ArmModel()
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    if arm not in ("right", "left"):
        raise ValueError(f"arm must be 'right' or 'left', got {arm!r}")
    if q.shape != (t.size, 7):
        raise ValueError(f"q must have shape ({t.size}, 7), got {q.shape}")
    if not (np.isfinite(sway_std) and sway_std >= 0):
        raise ValueError(f"sway_std must be a finite length >= 0 m, got {sway_std}")
    if not np.all(in_workspace(q)):
        k = int(np.argmin(in_workspace(q)))
        raise ValueError(f"frame {k}: angles {np.round(q[k], 3).tolist()} outside the arm model's WORKSPACE")
    base = _body_points(model)
    Pb = np.repeat(base[None], t.size, axis=0)
    pts = arm_points(q, model, _base=base)
    names = ARM_POINTS["right"]
    for c in "ABIK":
        Pb[:, JOINT_INDEX[names[c]]] = pts[c]
    Pb[:, JOINT_INDEX["HandRight"]] = pts["B"] + 0.4 * (pts["K"] - pts["B"])
    if arm == "left":  # mirror the body and swap the labels
        swap = [JOINT_INDEX[n.replace("Right", "#").replace("Left", "Right").replace("#", "Left")] for n in JOINTS]
        Pb = mirror(Pb)[:, swap]
    rng = np.random.default_rng(noise.seed if noise else 0)
    if sway_std > 0:
        walk = np.cumsum(rng.normal(0, 1, (t.size, 3)), axis=0)
        kern = np.ones(15) / 15
        walk = np.stack([np.convolve(walk[:, i], kern, mode="same") for i in range(3)], axis=1)
        walk -= walk.mean(axis=0)
        walk *= sway_std / max(walk.std(), 1e-12)
        Pb = Pb + walk[:, None, :]
    R, p = model.body_to_camera()
    P = Pb @ R.T + p
    states = np.full((t.size, N_JOINTS), TRACKED, np.int8)
    tt = t.copy()
    meta = {"generator": "admit_course.teleop.operator.synthesize", "arm": arm, "model": repr(model), "sway_std": sway_std}
    if noise is not None:
        meta["noise"] = repr(noise)
        P = P + rng.normal(0, noise.pos_std, P.shape)
        hand = [JOINT_INDEX[n.replace("Right", arm.capitalize())] for n in ("WristRight", "HandRight", "HandTipRight", "ThumbRight")]
        u = rng.random((t.size, len(hand)))
        inf = u < noise.p_inferred
        unt = (u >= noise.p_inferred) & (u < noise.p_inferred + noise.p_untracked)
        for col, j in enumerate(hand):
            states[inf[:, col], j] = INFERRED
            P[inf[:, col], j] += rng.normal(0, noise.inferred_std, (int(inf[:, col].sum()), 3))
            states[unt[:, col], j] = NOT_TRACKED
            P[unt[:, col], j] = np.nan
        if noise.t_std > 0:
            dt = np.diff(t).min() if t.size > 1 else 1.0
            tt = t + np.clip(rng.normal(0, noise.t_std, t.size), -0.4 * dt, 0.4 * dt)
        keep = rng.random(t.size) >= noise.p_drop
        keep[0] = keep[-1] = True
        tt, P, states = tt[keep], P[keep], states[keep]
        meta["kept_frames"] = np.flatnonzero(keep).tolist() if not keep.all() else "all"
    return Recording(tt, P, states, meta)


def static_pose(duration: float = 10.0, rate: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 8 of [1]: the operator static, right arm horizontal. Returns ``(t, q)`` (T,), (T, 7).

    The arm points forward-sideways, 45 degrees from the frontal plane (Baxter's arm mount),
    horizontal (shoulder pitch pi/2), elbow relaxed at 160 degrees, palm down.
    """
    t = np.arange(int(round(duration * rate))) / rate
    q0 = np.array([np.pi / 4, np.pi / 2, np.pi / 2, np.pi - 0.35, 0.3, -0.1, 0.15])
    return t, np.repeat(q0[None], t.size, axis=0)


def elbow_reciprocation(duration: float = 20.0, rate: float = 30.0, period: float = 8.0,
                        low: float = 0.4, high: float = 1.5, roll_amplitude: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 9 of [1]: a slow reciprocating elbow rotation between two postures.

    The elbow flexion ``pi - q4`` goes from ``low`` to ``high`` and back (rad) with ``period``
    (s), a raised cosine (zero velocity at both ends); the forearm roll (elbow roll) follows
    with ``roll_amplitude`` (rad), a human's natural coupling, which gives the second active
    Baxter joint (``w0``) a trajectory too. The upper arm stays horizontal.
    """
    t = np.arange(int(round(duration * rate))) / rate
    flex = low + (high - low) * 0.5 * (1 - np.cos(2 * np.pi * t / period))
    q = np.empty((t.size, 7))
    q[:] = [np.pi / 4, np.pi / 2, np.pi / 2, 0, 0.3, -0.1, 0.15]
    q[:, 3] = np.pi - flex
    q[:, 4] = 0.3 + roll_amplitude * np.sin(2 * np.pi * t / period)
    return t, q


#: the Kinect-like noise of the shipped recordings (§IV-A): 4 mm jitter, 2 % inferred hand
#: joints, 0.5 % untracked, 2 % dropped frames, 2 ms timestamp jitter
PAPER_NOISE = KinectNoise(pos_std=0.004, inferred_std=0.015, p_inferred=0.02, p_untracked=0.005,
                          p_drop=0.02, t_std=0.002, seed=0)

#: the two recordings of §IV-A: name -> (trajectory function, seed, sway_std m, description)
PAPER_RECORDINGS = {
    "fig8_static": (static_pose, 8, 0.002, "Fig. 8: operator static, right arm horizontal, 10 s"),
    "fig9_elbow": (elbow_reciprocation, 9, 0.0, "Fig. 9: slow reciprocating elbow rotation, period 8 s, 20 s"),
}


def write_paper_recordings(folder, rate: float = 30.0) -> dict[str, tuple]:
    """Regenerate ``data/recordings/``: for each of :data:`PAPER_RECORDINGS`, ``<name>.csv`` (the
    noisy recording, project format) and ``<name>_truth.csv`` (``t`` and the seven true angles
    at the recorded frames). Deterministic (seeded). Returns ``{name: (rec_path, truth_path)}``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, (fn, seed, sway, desc) in PAPER_RECORDINGS.items():
        t, q = fn(rate=rate)
        noise = replace(PAPER_NOISE, seed=seed)
        rec = synthesize(t, q, noise=noise, sway_std=sway)
        kept = rec.meta.pop("kept_frames")
        idx = np.arange(t.size) if kept == "all" else np.asarray(kept)
        rec.meta.pop("model", None)
        meta = {"description": desc, "arm": "right", "noise": repr(noise), "sway_std_m": sway,
                "model": repr(ArmModel()), "truth": f"{name}_truth.csv",
                "regenerate": "python -c \"from admit_course.teleop.operator import write_paper_recordings; write_paper_recordings('data/recordings')\""}
        rec_path = save_recording(rec, folder / f"{name}.csv", meta=meta, decimals=4)
        truth_path = folder / f"{name}_truth.csv"
        # ground truth: true angles at the kept frames (their nominal, un-jittered times)
        header = "t," + ",".join(ANGLE_NAMES)
        np.savetxt(truth_path, np.column_stack([t[idx], q[idx]]), delimiter=",", header=header, comments="", fmt="%.9f")
        out[name] = (rec_path, truth_path)
    return out
