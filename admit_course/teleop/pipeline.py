"""The teleoperation front end, glued: a skeleton recording -> a Baxter reference ``q_d(t)``.

``recording -> jumps removed (a joint faster than a human's) -> geometry (7 human angles,
§II-B) -> conditioning (gaps, Kalman, C² at the control rate) -> mapping (Baxter s0..w2, clipped
to the joint limits) -> SampledReference`` for the active joints, as the closed loop
(:func:`admit_course.loop.simulate.simulate`) expects.

What the front end refuses or repairs, and says so in the report: a joint sample that would
have moved faster than :data:`admit_course.teleop.skeleton.MAX_JOINT_SPEED` (10 m/s) is removed
and bridged (``report["jumps"]``); a gap longer than ``max_gap`` (0.2 s) is never interpolated
across: refused (:class:`~admit_course.teleop.conditioning.GapError`, the default) or, with
``gaps="hold"``, the target held across it (``report["gaps"]``, ``report["continuous"]``); a
file whose timestamps are in the wrong unit is refused by the loader. Every error about the
recording's content (too few frames, an angle never valid, a gap, a rate too low for the
recording's length) starts with the file it came from (``Recording.meta["source"]``).

>>> from admit_course.teleop.pipeline import teleop_reference
>>> ref, report = teleop_reference("data/recordings/fig9_elbow.csv")   # doctest: +SKIP
>>> q_d, qd_d, qdd_d = ref(1.0)                                       # (2,) each: e1, w0
"""
from __future__ import annotations

import copy
import os
from collections import Counter
from pathlib import Path
from dataclasses import dataclass, field

import numpy as np

from admit_course import checks
from admit_course.teleop.arm_mapping import _default_robot, clip_to_limits, to_baxter, to_baxter_rates
from admit_course.teleop.conditioning import (GAP_POLICIES, MAX_GAP, MISSING_POLICIES, ConditioningError,
                                              KalmanTuning, condition)
from admit_course.teleop.geometry import ANGLE_NAMES, ANGLE_POINTS, ARM_POINTS, MIN_SIN, arm_angles
from admit_course.teleop.reference import SampledReference
from admit_course.teleop.skeleton import (JOINT_INDEX, MAX_JOINT_SPEED, NOT_TRACKED, Recording, load_recording,
                                         reject_jumps)
from admit_course.robot.urdf import ARM_JOINTS, check_active_joints, joint_limits

__all__ = ["TeleopTrajectory", "teleop_trajectory", "teleop_reference", "DEFAULT_MARGIN", "DEFAULT_TUNING",
           "ANGLE_MEAS_STD", "rest_fluctuation", "oscillation"]

#: targets are kept this far inside the URDF joint limits (rad)
DEFAULT_MARGIN = 0.02
#: measurement noise (rad) of each angle under Kinect-like jitter (σ = 4 mm per joint): the RMS
#: error of the raw angles in the static pose of Fig. 8 (notebook 01, section 6); short vectors
#: (thumb, hand tip) give the noisiest angles
ANGLE_MEAS_STD = (0.027, 0.021, 0.097, 0.035, 0.17, 0.047, 0.054)
#: default filter: per-angle ``meas_std``, white-jerk density ``q_c = 50 rad²/s⁵``, tuned in
#: notebook 01 between a slow (8 s period) and a brisk (1 s period) elbow motion
DEFAULT_TUNING = KalmanTuning(meas_std=ANGLE_MEAS_STD, q_c=50.0)


@dataclass(frozen=True)
class TeleopTrajectory:
    """The whole front end's output at the control rate.

    t : (N,) s on the recording's clock (0 = its first frame); human, human_d : (N, 7) rad, rad/s (:data:`ANGLE_NAMES`);
    q, qd, qdd : (N, 7) Baxter targets ``s0 ... w2`` (rad, rad/s, rad/s²), clipped;
    clipped : (N, 7) bool; report : dict (JSON-serialisable)
    """

    t: np.ndarray
    human: np.ndarray
    human_d: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    clipped: np.ndarray
    report: dict = field(default_factory=dict)

    def columns(self, joints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` of the named Baxter joints, ``(N, len(joints))`` each."""
        idx = []
        for j in joints:
            if j not in ARM_JOINTS:
                raise ValueError(f"unknown Baxter joint {j!r}; expected a subset of {ARM_JOINTS}")
            idx.append(ARM_JOINTS.index(j))
        return self.q[:, idx], self.qd[:, idx], self.qdd[:, idx]


def _best_turns(qb: np.ndarray, arm: str, margin: float) -> tuple[np.ndarray, list[int]]:
    """Shift each (unwrapped, continuous) joint series by a whole number of turns ``2 pi k``,
    ``k in {-1, 0, 1}``, to put the most samples inside the joint limits (the same physical
    angle; continuity kept). Returns the shifted targets and the ``k`` of each joint."""
    lim = joint_limits(arm, _default_robot())
    out = qb.copy()
    turns = []
    for j, name in enumerate(ARM_JOINTS):
        lo, hi = lim[name][0] + margin, lim[name][1] - margin

        def n_out(k, x=qb[:, j]):
            y = x + 2 * np.pi * k
            return int(np.sum((y < lo) | (y > hi)))

        best = min((-1, 0, 1), key=lambda k: (n_out(k), abs(k)))
        out[:, j] += 2 * np.pi * best
        turns.append(int(best))
    return out, turns


def _check_arguments(arm, human_arm, rate, missing, inferred, tuning, smoother, margin, min_sin, max_gap, gaps,
                     max_joint_speed):
    """The arguments of :func:`teleop_trajectory`, checked by name (before any file is read)."""
    for name, value in (("arm", arm), ("human_arm", human_arm)):
        if not (value is None and name == "human_arm") and value not in ARM_POINTS:
            raise ValueError(f"{name} must be 'right' or 'left', got {value!r}")
    rate = checks.number(rate, "rate (Hz)", minimum=0.0, exclusive=True)
    margin = checks.number(margin, "margin (rad)", minimum=0.0)
    min_sin = checks.number(min_sin, "min_sin", minimum=0.0)
    if min_sin >= 1.0:
        raise ValueError(f"min_sin must be below 1 (the sine of the smallest angle between two vectors), got {min_sin}")
    max_gap = checks.number(max_gap, "max_gap (s)", minimum=0.0, exclusive=True)
    if max_joint_speed is not None:
        checks.number(max_joint_speed, "max_joint_speed (m/s)", minimum=0.0, exclusive=True)
    if missing not in MISSING_POLICIES:
        raise ValueError(f"missing must be one of {MISSING_POLICIES}, got {missing!r}")
    if inferred not in ("use", "missing"):
        raise ValueError(f"inferred must be 'use' or 'missing', got {inferred!r}")
    if gaps not in GAP_POLICIES:
        raise ValueError(f"gaps must be one of {GAP_POLICIES}, got {gaps!r}")
    if tuning is not None and not isinstance(tuning, KalmanTuning):
        raise ValueError(f"tuning must be a KalmanTuning(meas_std=..., q_c=...) or None (DEFAULT_TUNING), got "
                         f"{type(tuning).__name__} {tuning!r}"
                         + (" (KalmanTuning(**tuning) makes one from a dict)" if isinstance(tuning, dict) else ""))
    if not isinstance(smoother, (bool, np.bool_)):
        raise ValueError(f"smoother must be True (RTS smoother) or False (causal filter), got {smoother!r}")
    return rate, margin, min_sin, max_gap


def _never_valid(rec: Recording, ang, valid: np.ndarray, side: str, inferred: str) -> str | None:
    """What is wrong when an angle has no valid sample in the whole recording (``None``: each has one)."""
    bad = [i for i in range(len(ANGLE_NAMES)) if not valid[:, i].any()]
    if not bad:
        return None
    names = [ANGLE_NAMES[i] for i in bad]
    head = f"{', '.join(names)}: no valid sample in the whole recording ({len(rec)} frames)"
    first = names[0]
    if inferred == "missing" and ang.valid[:, bad[0]].any():
        return (f"{head}: every valid sample of {first} depends on an inferred joint, and inferred='missing' "
                f"treats those as gaps (inferred='use' keeps them)")
    joints = list(dict.fromkeys(ARM_POINTS[side][c] for i in bad for c in ANGLE_POINTS[ANGLE_NAMES[i]]))
    idx = [JOINT_INDEX[j] for j in joints]
    tracked = (rec.states[:, idx] != NOT_TRACKED) & np.all(np.isfinite(rec.positions[:, idx]), axis=-1)
    origin = tracked & np.all(rec.positions[:, idx] == 0.0, axis=-1)
    never = [j for k, j in enumerate(joints) if not tracked[:, k].any()]
    zero = [j for k, j in enumerate(joints) if tracked[:, k].any() and np.array_equal(origin[:, k], tracked[:, k])]
    causes = []
    if zero:
        causes.append(f"{', '.join(zero)} marked tracked but at (0, 0, 0) in every frame: the sensor's own "
                      f"position, where no body point can be (a Kinect writes zeros for a joint it does not see); "
                      f"the file holds no coordinates for them")
    if never:
        causes.append(f"{', '.join(never)} never tracked (the {side} arm is not in the recording?)")
    if not causes:
        reasons = Counter(why for _, a, why in ang.issues if a == first).most_common(2)
        causes.append(f"{first}: " + "; ".join(f"{why} in {n} of {len(rec)} frames" for why, n in reasons))
    return f"{head}: {'; '.join(causes)}"


def teleop_trajectory(path_or_recording, arm: str = "right", rate: float = 1000.0, *,
                      missing: str = "interpolate", inferred: str = "use",
                      tuning: KalmanTuning | None = None, smoother: bool = True,
                      margin: float = DEFAULT_MARGIN, min_sin: float = MIN_SIN,
                      human_arm: str | None = None, max_gap: float = MAX_GAP, gaps: str = "refuse",
                      max_joint_speed: float | None = MAX_JOINT_SPEED, ends: str = "refuse") -> TeleopTrajectory:
    """Recording (path or :class:`Recording`) -> :class:`TeleopTrajectory` for Baxter's ``arm``.

    Parameters
    ----------
    arm : Baxter arm "right" | "left"; the operator's arm is the same side unless ``human_arm``
        is given (e.g. ``human_arm="left"`` drives the right arm like a mirror).
    rate : Hz, control rate of the output. The output grid is uniform, ``t_k = k / rate``, and ends
        at the last grid point at or before the recording's last frame (the tail after it, less
        than one step, is not sampled: ``report["conditioning"]["tail_s"]``); a rate giving fewer
        than two samples over the recording is refused, naming the file, the rate, the duration
        and the lowest rate.
    missing : gap policy of :func:`admit_course.teleop.conditioning.fill_gaps`
    inferred : "use" (inferred joints count as measurements) or "missing" (treated as gaps)
    tuning, smoother : the Kalman filter (:mod:`admit_course.teleop.conditioning`); default
        :data:`DEFAULT_TUNING`, RTS smoothing on
    margin : rad, targets kept this far inside the joint limits. Each joint's continuous series
        is first shifted by the whole turn (``2 pi k``) that keeps most samples inside; then
        where a target is still outside it is clipped, its velocity and acceleration set to 0,
        and every clipping counted in the report (``clipped``, ``clip_summary``).
    max_gap, gaps : s, and "refuse" | "hold": a gap longer than ``max_gap`` is refused or the
        target held across it (:func:`admit_course.teleop.conditioning.condition`).
    ends : "refuse" | "trim": an arm untracked over the recording's first or last ``max_gap``
        seconds or more is refused, or the recording cut to where it is tracked (the kept range in
        ``report["conditioning"]["trimmed"]``; :func:`admit_course.teleop.conditioning.condition`).
    max_joint_speed : m/s, a sample of one of the arm's Kinect joints farther from its last
        plausible one than this speed allows is removed and bridged, and counted in
        ``report["jumps"]`` (:func:`admit_course.teleop.skeleton.reject_jumps`); ``None``: kept.

    Raises
    ------
    ValueError
        An argument of the wrong type or value (naming it), before the recording is read; an
        error of the recording (the loader's, or
        :class:`~admit_course.teleop.conditioning.ConditioningError` and its ``GapError``) names
        the file.
    """
    rate, margin, min_sin, max_gap = _check_arguments(arm, human_arm, rate, missing, inferred, tuning, smoother,
                                                      margin, min_sin, max_gap, gaps, max_joint_speed)
    rec = path_or_recording if isinstance(path_or_recording, Recording) else load_recording(path_or_recording)
    side = human_arm or arm
    jumps = {"max_speed_m_s": None, "n_rejected": 0, "rejected": {}, "samples": []}
    if max_joint_speed is not None:
        rec, jumps = reject_jumps(rec, ARM_POINTS[side].values(), max_joint_speed, max_gap)
    ang = arm_angles(rec, side, min_sin=min_sin)
    valid = ang.valid & ~ang.inferred if inferred == "missing" else ang.valid
    where = f"{rec.meta['source']}: " if "source" in rec.meta else ""
    never = _never_valid(rec, ang, valid, side, inferred)
    if never:
        raise ConditioningError(where + never)
    try:
        cond = condition(rec.t - rec.t[0], ang.q, valid, rate=rate, missing=missing,
                         tuning=tuning or DEFAULT_TUNING, smoother=smoother, names=ANGLE_NAMES, max_gap=max_gap,
                         gaps=gaps, ends=ends)
    except ConditioningError as exc:     # the recording's content: name the file
        if not where:
            raise
        raise type(exc)(where + str(exc)) from None
    qb = to_baxter(cond.q, arm)
    qdb = to_baxter_rates(cond.qd, arm)
    qddb = to_baxter_rates(cond.qdd, arm)
    qb, turns = _best_turns(qb, arm, margin)
    qc, mask, crep = clip_to_limits(qb, arm, margin)
    qdb = np.where(mask, 0.0, qdb)
    qddb = np.where(mask, 0.0, qddb)
    for name, a in (("q", qc), ("qd", qdb), ("qdd", qddb)):
        if not np.all(np.isfinite(a)):
            raise RuntimeError(f"teleop: non-finite Baxter {name} (bug: conditioning should have removed every gap)")
    steps = np.max(np.abs(np.diff(qc, axis=0)), axis=0) if len(qc) > 1 else np.zeros(7)
    report = {
        "source": str(rec.meta.get("source", "<Recording>")), "frames": len(rec), "duration": float(cond.t[-1]),
        "kinect_rate": rec.rate, "rate": float(rate), "arm": arm, "human_arm": side,
        "invalid": {n: int((~ang.valid[:, i]).sum()) for i, n in enumerate(ANGLE_NAMES)},
        "inferred": {n: int(ang.inferred[:, i].sum()) for i, n in enumerate(ANGLE_NAMES)},
        "inferred_policy": inferred, "conditioning": cond.info,
        "turns": dict(zip(ARM_JOINTS, turns)), "clipped": crep.clipped, "clip_summary": crep.summary(), "margin": margin,
        "max_step": dict(zip(ARM_JOINTS, steps.tolist())),
        "max_abs_qd": dict(zip(ARM_JOINTS, np.max(np.abs(qdb), axis=0).tolist())),
        "max_abs_qdd": dict(zip(ARM_JOINTS, np.max(np.abs(qddb), axis=0).tolist())),
        "issues": [list(i) for i in ang.issues[:20]], "n_issues": len(ang.issues),
        "jumps": jumps, "gaps": cond.info["gaps"], "n_gaps_held": cond.info["n_gaps_held"],
        "continuous": cond.info["continuous"],
    }
    return TeleopTrajectory(cond.t, cond.q, cond.qd, qc, qdb, qddb, mask, report)


def teleop_reference(path_or_recording, arm: str = "right", active=("e1", "w0"), rate: float = 1000.0,
                     **kwargs) -> tuple[SampledReference, dict]:
    """A :class:`~admit_course.teleop.reference.SampledReference` for Baxter's ``active`` joints from a
    skeleton recording (a path in any format of :mod:`admit_course.teleop.skeleton`, or a
    :class:`Recording`), and the report (dict, JSON-serialisable).

    The reference runs on the recording's clock (``t = 0`` at its first frame; with
    ``missing="drop"`` the first *kept* frame may come later, and the reference holds its first
    value until then) and holds its last value after the end. ``active`` names distinct Baxter
    joints, base to tip (the order of ``Baxter.active``, which the reference's columns follow).
    ``kwargs`` go to :func:`teleop_trajectory` (``missing``, ``inferred``, ``tuning``,
    ``smoother``, ``margin``, ``human_arm``, ``max_gap``, ``gaps``, ``max_joint_speed``).
    """
    active = check_active_joints(active)
    key = _reference_key(path_or_recording, arm, active, rate, kwargs)
    hit = _REFERENCES.get(key) if key is not None else None
    if hit is None:
        traj = teleop_trajectory(path_or_recording, arm, rate, **kwargs)
        q, qd, qdd = traj.columns(active)
        report = dict(traj.report)
        report["active"] = list(active)
        hit = (traj.t, q, qd, qdd, report)
        if key is not None:
            if len(_REFERENCES) >= _REFERENCES_KEPT:
                _REFERENCES.pop(next(iter(_REFERENCES)))
            _REFERENCES[key] = hit
    t, q, qd, qdd, report = hit
    return SampledReference(t.copy(), q.copy(), qd.copy(), qdd.copy()), copy.deepcopy(report)


#: the references of recording files made in this process, by :func:`_reference_key`: a run that
#: asks again for the same file (unchanged) with the same arguments gets a copy of the same numbers
#: instead of conditioning the recording again (a Kalman smoother per angle, about a second)
_REFERENCES: dict = {}
_REFERENCES_KEPT = 8


def _reference_key(source, arm, active, rate, kwargs):
    """The memo's key of a reference of a recording *file*: its path, size and modification time
    and the arguments; ``None`` (made afresh) for a :class:`Recording` or an argument that is not
    plain data."""
    if not isinstance(source, (str, os.PathLike)):
        return None
    plain = (str, int, float, bool, type(None))
    if not isinstance(rate, plain) or not all(isinstance(v, plain) for v in kwargs.values()):
        return None
    try:
        path = Path(source).resolve()
        st = path.stat()
    except OSError:
        return None
    return (str(path), st.st_size, st.st_mtime_ns, arm, tuple(active), rate, tuple(sorted(kwargs.items())))


# ----------------------------------------------------------------------------- §IV-A metrics
def rest_fluctuation(q) -> dict[str, np.ndarray]:
    """Fluctuation of each angle of a static recording (Fig. 8 of [1]): ``std`` and ``ptp``
    (peak to peak, both rad, ``(n,)``) over the frames, ignoring NaN (invalid entries; each
    column unwrapped over its finite samples). ``q`` : (T, n) rad.

    Raises
    ------
    ValueError
        For a wrong shape, or a column with fewer than 2 finite samples.
    """
    q = np.asarray(q, float)
    if q.ndim != 2 or q.shape[0] < 2:
        raise ValueError(f"q must have shape (T >= 2, n), got {q.shape}")
    cols = []
    for i in range(q.shape[1]):
        x = q[np.isfinite(q[:, i]), i]
        if x.size < 2:
            raise ValueError(f"rest_fluctuation: column {i} has {x.size} finite sample(s), need 2")
        cols.append(np.unwrap(x))
    return {"std": np.array([x.std() for x in cols]), "ptp": np.array([np.ptp(x) for x in cols])}


def oscillation(t, x) -> tuple[float, float]:
    """Period (s) and amplitude (rad) of a periodic signal (Fig. 9 of [1]'s elbow pitch).

    Least-squares fit of ``x ≈ c + a cos(w t) + b sin(w t)``: for each ``w`` the fit is linear;
    ``w`` minimises the residual (``scipy.optimize.minimize_scalar``, bracketed around the
    largest FFT peak). Returns ``(2 pi / w, sqrt(a² + b²))``; NaN samples are ignored. Needs
    at least about two periods in the record.
    """
    from scipy.optimize import minimize_scalar

    t, x = np.asarray(t, float), np.asarray(x, float)
    ok = np.isfinite(x) & np.isfinite(t)
    if ok.sum() < 8:
        raise ValueError("oscillation needs at least 8 finite samples")
    t, x = t[ok], x[ok]
    span = t[-1] - t[0]
    dt = np.median(np.diff(t))
    tu = np.arange(t[0], t[-1], dt)
    xu = np.interp(tu, t, x) - x.mean()
    spec = np.abs(np.fft.rfft(xu * np.hanning(xu.size)))
    freqs = np.fft.rfftfreq(xu.size, dt)
    k = 1 + int(np.argmax(spec[1:]))
    if spec[k] <= 1e-12 * max(1.0, np.abs(xu).max()):
        raise ValueError("signal is not oscillating (flat spectrum)")

    def fit(w):
        A = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
        coef, *_ = np.linalg.lstsq(A, x, rcond=None)
        return coef, float(np.sum((A @ coef - x) ** 2))

    df = 1.0 / span
    lo, hi = 2 * np.pi * max(freqs[k] - df, 0.25 * df), 2 * np.pi * (freqs[k] + df)
    res = minimize_scalar(lambda w: fit(w)[1], bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    coef, _ = fit(res.x)
    return float(2 * np.pi / res.x), float(np.hypot(coef[1], coef[2]))
