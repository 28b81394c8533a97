"""The whole arm: the capstone's loop on all seven joints of Baxter's arm, from a real recording.

A real Kinect v2 recording (``data/kinect/``) → the seven geometry-vector angles (eqs. 1–3) →
Baxter targets ``q_d`` for ``s0 s1 e0 e1 w0 w1 w2`` inside the joint limits → a push on the
forearm during the recording → the Riccati momentum observer on seven joints (eqs. 13–18, on the
compiled nominal model :class:`~admit_course.robot._fast_rigid_body.FastRigidBodyModel`) → the
mass–damper–spring admittance (eq. 19) with the guard → the proposed controller
(:class:`~admit_course.control.adaptive.PrescribedPerformanceNN`, no model, ``τ̂`` low-passed in
eq. 35) on seven joints, its networks centred along the operator's motion
(:mod:`admit_course.control.scattered_rbf`) → Baxter carrying an unknown payload.

**The targets.** No recording maps to seven targets inside the limits as it stands: every
recording and arm has ``s1`` clipped (Baxter cannot lower its upper arm more than 60° below
the horizontal, ``s1 ≤ 1.047 rad``; a relaxed human arm hangs lower), and all but one have more
(``e0``, ``e1``, ``w0`` on the right arm or in ``Ges06``). The left arm of ``Ges01_wavehand`` has only
``s1`` out, over the whole recording, by up to 0.149 rad. ``recording.offset`` adds a constant to
each target (here ``s1`` raised by 0.3 rad): the operator's motion is kept (``s1`` moves
0.125 rad peak to peak) and every target lies inside the limits; a target still outside them is
an error, never clipped. The front end zeroes the velocity of a clipped target, so ``q̇_d`` is the
mapped ``q̇`` of the conditioned angles and ``q̈_d`` the front end's where it never clipped, its
numerical derivative where it did (``metrics.json`` ``recording`` gives the largest difference of
the two on the other joints).

**The payload.** The plant carries 1 kg the models do not know. The capstone's remedy, a tare
over a no-contact window, removes a constant; on seven moving joints the payload's torque is not
constant (its weight's lever arms change with the pose, its inertia acts when the arm
accelerates), and the tared estimate misses a 4 N m push by 5–65 % (run ``payload_tare``). The
experiment therefore first runs the recording without a push (``identification``), fits a payload
at the gripper to what the nominal observer reads there (:func:`identify_payload`: its mass,
centre and inertia, 5 numbers, by least squares on a rigid payload's exact dynamics), and the observer of
the pushed run (``payload``) uses the nominal model with that payload
(:func:`with_payload`), then the tare. The controller knows neither.

**Which joints the push moves.** ``τ_ext = −Jᵀ F`` with ``J`` the Jacobian of the push point:
a force on ``left_upper_forearm`` (the link ``w0`` turns) can only load the joints before it in
the chain; ``w1``, ``w2`` do not move it (their columns of ``J`` are zero), whatever the force. The
joints with ``max |Jᵀ F| ≥ metrics.min_torque`` over the push are *pushed* and must be bent
(``|q_r − q_d| ≥ metrics.bend_min``), the others must not (``≤ metrics.unpushed_bend_max`` over
the whole run); ``metrics.json`` ``push`` says which, from the model's Jacobian, checked
against PyBullet's.

Runs (``<name>.npz`` + ``.json``): ``identification``, ``payload_tare``, ``payload``. Writes
``fullarm.png`` (the capstone figure for seven joints) and ``metrics.json``: per run the
capstone's metrics (:func:`admit_course.experiments.admittance.run_metrics`), the weight and
feature metrics, and ``acceptance`` (each line a boolean with its value) for ``payload`` (the
experiment's) and ``payload_tare`` (the capstone's remedy, for comparison).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from admit_course import atomic
from admit_course.experiments import REPO_ROOT
from admit_course.experiments import admittance as expC
from admit_course.robot.dynamics import RigidBodyModel
from admit_course.robot.urdf import ARM_JOINTS

NAME = "fullarm"
CONFIG = "data/experiments/fullarm.toml"

#: the runs: (name, push, observer's model: "nominal" or "identified")
RUNS = (("identification", False, "nominal"), ("payload_tare", True, "nominal"), ("payload", True, "identified"))


# ----------------------------------------------------------------------------- configuration schema
def _schema():
    """The configuration schema (:mod:`admit_course.experiments.schema`'s layout), or ``None``
    where that module is not there."""
    try:
        from admit_course.experiments.schema import Key
    except ImportError:   # pragma: no cover (a tree without the schema module)
        return None

    def f(doc="", **kw):
        return Key("float", doc=doc, **kw)

    def vec(doc="", length="joints", **kw):
        return Key("floats", doc=doc, length=length, **kw)

    gains = {"k1": vec("1/s, gain of v^d (eq. 31)", gt=0, scalar=True),
             "k2": vec("N m s/rad, velocity-error gain; > 1/2 (eq. 44)", gt=0.5, scalar=True)}
    funnel = {"rho0": f("rad, rho(0) of eq. (26); > rho_inf", gt=0), "rho_inf": f("rad, rho(inf)", gt=0),
              "sigma": f("far bound / near bound (eqs. 27b, 28)", gt=0), "p": f("1/s, convergence rate", gt=0),
              "near": Key("str", default="initial", choices=("initial", "opposite"), doc="case of eq. (28)")}
    network = {
        "nodes_q": Key("int", ge=1, le=500, doc="centres of s_M = s_G on q (k-means of q_d)"),
        "nodes_C": Key("int", ge=1, le=500, doc="centres of s_C on (q, q-dot) (k-means of (q_d, q-dot_d))"),
        "width_q": f("rad, width b of every node of s_M, s_G", gt=0),
        "width_C": f("width of every node of s_C (rad and rad/s)", gt=0),
        "seed": Key("int", default=0, ge=0, doc="k-means seed"),
        "theta_M": vec("adaptation gain of W_M", gt=0, scalar=True),
        "theta_C": vec("adaptation gain of W_C", gt=0, scalar=True),
        "theta_G": vec("adaptation gain of W_G", gt=0, scalar=True),
        "gamma_M": f("sigma-modification of W_M", gt=0), "gamma_C": f("sigma-modification of W_C", gt=0),
        "gamma_G": f("sigma-modification of W_G", gt=0),
    }
    return {
        "arm": Key("str", choices=("right", "left"), doc="Baxter's arm (and the operator's)"),
        "active": Key("strs", doc="all seven joints, base to tip"),
        "duration": f("s, simulated time (at most the recording's length)", gt=0),
        "backend": Key("str", default="numba", choices=("numba", "numpy"), doc="the controller's and observer's step"),
        "recording": {
            "path": Key("str", doc="skeleton recording (absolute, or relative to the repository)"),
            "rate": f("Hz, resampled to this rate", default=1000.0, gt=0, le=100_000),
            "offset": vec("rad added to each target (a constant: the motion kept)", length=7,
                          default=[0.0] * 7),
        },
        "force": {"force": vec("N, world frame", length=3), "t_start": f("s", gt=0), "t_end": f("s", gt=0),
                  "link": Key("str", doc="URDF link pushed"),
                  "point": vec("m, in the link frame", length=3, default=[0.0, 0.0, 0.0])},
        "observer": {"omega": f("rad/s, Butterworth bandwidth", gt=0), "R": f("", default=1.0, gt=0),
                     "A_tau": f("random walk (eq. 10)", default=0.0),
                     "discretization": Key("str", default="foh", choices=("foh", "zoh", "euler"))},
        "admittance": {"K_d": vec("N m/rad", gt=0), "M_d": vec("kg m^2", gt=0), "D_d": vec("N m s/rad", ge=0)},
        "guard": {"margin": f("rad inside the URDF limits", ge=0, lt=0.5),
                  "max_speed": vec("rad/s, rate bound of q_r", gt=0, scalar=True, inf=True)},
        "control_estimate": {"cutoff": f("rad/s, low-pass of tau_hat into eq. (35)", gt=0, inf=True, text=("inf",))},
        "controller": {"gains": gains, "funnel": funnel, "network": network},
        "uncertainty": {"payload_mass": f("kg", gt=0), "payload_link": Key("str"),
                        "payload_offset": vec("m, COM in the link frame", length=3),
                        "payload_inertia": f("kg m^2 about each axis", gt=0)},
        "remedies": {"tare": vec("s, [start, end) of the no-contact window", length=2, ge=0),
                     "identification_start": f("s, the payload fit uses the identification run from here", ge=0)},
        "metrics": {
            "steady_window": vec("s, window of the steady estimate error", length=2, ge=0),
            "rise_window": f("s after the push starts, to find the 90 % rise", gt=0),
            "min_torque": f("N m: a joint with max |J^T F| below this is not pushed", ge=0),
            "return_delay": f("s after the push, from which q_r must be back", ge=0),
            "bend_min": f("rad, a pushed joint's q_r must move at least this", gt=0),
            "unpushed_bend_max": f("rad, an unpushed joint's q_r must stay this close to q_d", gt=0),
            "steady_error_max_pct": f("%, the pushed joints' steady estimate error", gt=0),
            "weight_growth_max": f("fraction, growth of ||W|| over the last quarter", gt=0),
        },
    }


#: this experiment's configuration schema (found by :func:`admit_course.experiments.schema.schema_of`)
SCHEMA = _schema()


# ----------------------------------------------------------------------------- the operator
@dataclass(frozen=True)
class Operator:
    """The recording and what the loop follows: ``ref`` (a SampledReference of the seven
    targets), ``traj`` (the front end's TeleopTrajectory) and ``info`` (JSON-serialisable)."""

    recording: object
    traj: object
    ref: object
    info: dict


def load_operator(cfg: dict) -> Operator:
    """The recording → seven targets inside the joint limits (module docstring).

    Raises ``ValueError`` if the run is longer than the recording, the push lies outside the run,
    or a target (after ``recording.offset``) is not inside the limits by the guard's margin."""
    from admit_course.teleop.arm_mapping import to_baxter, to_baxter_rates
    from admit_course.teleop.pipeline import teleop_trajectory
    from admit_course.teleop.reference import SampledReference
    from admit_course.teleop.skeleton import load_recording
    from admit_course.robot.urdf import joint_limits, parse_urdf

    if list(cfg["active"]) != list(ARM_JOINTS):
        raise ValueError(f"active must be all seven joints {list(ARM_JOINTS)}, got {cfg['active']}")
    r = cfg["recording"]
    path = Path(r["path"])
    path = path if path.is_absolute() else REPO_ROOT / path
    if not path.is_file():
        raise FileNotFoundError(f"recording.path: no such file {path}")
    rec = load_recording(path)
    arm = cfg["arm"]
    traj = teleop_trajectory(rec, arm, r["rate"])
    end = float(traj.t[-1])
    if cfg["duration"] > end:
        raise ValueError(f"duration = {cfg['duration']} s is longer than the recording {path.name} ({end:.3f} s)")
    f = cfg["force"]
    if not (0.0 < f["t_start"] < f["t_end"] <= cfg["duration"]):
        raise ValueError(f"force window [{f['t_start']}, {f['t_end']}) s must lie inside the run (0, {cfg['duration']}] s")
    # the mapped targets before any clipping: the front end's whole turns, then the configured offset
    turns = np.array([traj.report["turns"][j] for j in ARM_JOINTS], float)
    offset = np.asarray(r["offset"], float)
    q = to_baxter(traj.human, arm) + 2 * np.pi * turns + offset
    qd = to_baxter_rates(traj.human_d, arm)
    clipped = traj.clipped.any(axis=0)
    qdd = traj.qdd.copy()
    grad = np.gradient(qd, traj.t, axis=0)
    qdd[:, clipped] = grad[:, clipped]     # the front end zeroed a clipped joint's derivatives
    lim = joint_limits(arm, parse_urdf())
    margin = cfg["guard"]["margin"]
    lo = np.array([lim[j][0] for j in ARM_JOINTS]) + margin
    hi = np.array([lim[j][1] for j in ARM_JOINTS]) - margin
    bad = [(j, float(q[:, i].min()), float(q[:, i].max())) for i, j in enumerate(ARM_JOINTS)
           if q[:, i].min() < lo[i] or q[:, i].max() > hi[i]]
    if bad:
        raise ValueError("targets outside the joint limits (less the guard's margin, rad): " + "; ".join(
            f"{j} in [{a:.3f}, {b:.3f}], limits [{lo[i]:.3f}, {hi[i]:.3f}]"
            for j, a, b in bad for i in [ARM_JOINTS.index(j)]) + " (recording.offset shifts a joint)")
    info = {
        "path": str(r["path"]), "frames": len(rec), "duration_s": end, "arm": arm,
        "front_end_clipped_samples": {j: int(traj.clipped[:, i].sum()) for i, j in enumerate(ARM_JOINTS)},
        "offset_rad": dict(zip(ARM_JOINTS, offset.tolist())),
        "q_d_range_rad": {"min": q.min(axis=0).tolist(), "max": q.max(axis=0).tolist()},
        "q_d_peak_to_peak_rad": dict(zip(ARM_JOINTS, np.ptp(q, axis=0).tolist())),
        "clearance_to_limits_rad": dict(zip(ARM_JOINTS, np.minimum(q.min(0) - lo + margin, hi + margin - q.max(0)).tolist())),
        "all_targets_within_limits": True,
        "qdd_from_derivative": [j for j, c in zip(ARM_JOINTS, clipped) if c],
        "qdd_derivative_vs_front_end_max_abs": float(np.abs(grad[:, ~clipped] - traj.qdd[:, ~clipped]).max())
        if (~clipped).any() else None,
    }
    return Operator(rec, traj, SampledReference(traj.t, q, qd, qdd), info)


# ----------------------------------------------------------------------------- the payload remedy
def with_payload(model: RigidBodyModel, link: str, mass: float, offset, inertia: float = 0.0) -> RigidBodyModel:
    """``model`` with a rigid payload on ``link``: ``mass`` (kg) at ``offset`` (m, link frame),
    rotational inertia ``inertia`` (kg m², about each axis at its centre), merged into the
    composite body that carries ``link`` (parallel-axis theorem; the same merge as
    :func:`admit_course.robot.dynamics.build_model`, so it equals a model built from a URDF with the
    payload link)."""
    if link not in model.link_body:
        raise ValueError(f"unknown link {link!r}")
    b, T = model.link_body[link]
    if b < 0:
        raise ValueError(f"link {link!r} is not moved by any active joint")
    if not (math.isfinite(mass) and mass >= 0):
        raise ValueError(f"payload mass must be >= 0, got {mass}")
    if mass == 0:
        return model
    R = T[:3, :3]
    p = R @ np.asarray(offset, float) + T[:3, 3]            # payload centre in body b's frame
    m0, c0, I0 = model.mass[b], model.com[b], model.inertia[b]
    m = m0 + mass
    c = (m0 * c0 + mass * p) / m
    d0, dp = c0 - c, p - c
    I = (I0 + m0 * (d0 @ d0 * np.eye(3) - np.outer(d0, d0))
         + R @ (inertia * np.eye(3)) @ R.T + mass * (dp @ dp * np.eye(3) - np.outer(dp, dp)))
    mass_, com, inert = model.mass.copy(), model.com.copy(), model.inertia.copy()
    mass_[b], com[b], inert[b] = m, c, I
    return RigidBodyModel(model.joint_names, model.fixed, model.axes, mass_, com, inert, model.link_body,
                          np.asarray(model.gravity, float))


@dataclass(frozen=True)
class PayloadFit:
    """A rigid payload at a link fitted to an observer's residual on a no-contact run.

    link; mass (kg), offset (3,) m in the link frame, inertia (kg m², about each axis at its
    centre); rms_raw / rms_residual (n,): RMS of the residual before and after subtracting the
    fitted payload's torque; samples used."""

    link: str
    mass: float
    offset: tuple
    inertia: float
    rms_raw: tuple
    rms_residual: tuple
    samples: int


def _link_motion(model: RigidBodyModel, link: str, t, q, qd):
    """Per sample: the link's rotation R (N,3,3), the Jacobians of its origin Jo and its angular
    velocity Jw (N,3,n), and by finite differences along the samples its origin's acceleration
    a_o and angular acceleration alpha, with omega (N,3)."""
    b, _ = model.link_body[link]
    n, N = model.n, len(t)
    R = np.empty((N, 3, 3))
    Jo = np.empty((N, 3, n))
    Jw = np.zeros((N, 3, n))
    for k in range(N):
        T = model.link_pose(q[k], link)
        R[k] = T[:3, :3]
        Jo[k] = model.jacobian(q[k], link)
        F = model.frames(q[k])
        for i in range(b + 1):
            Jw[k, :, i] = F[i, :3, :3] @ model.axes[i]
    v = np.einsum("kij,kj->ki", Jo, qd)
    w = np.einsum("kij,kj->ki", Jw, qd)
    return R, Jo, Jw, np.gradient(v, t, axis=0), w, np.gradient(w, t, axis=0)


def payload_torque(params, R, Jo, Jw, a_o, w, alpha, gravity) -> np.ndarray:
    """Joint torque (N, n) that a rigid payload ``params = (m, c_x, c_y, c_z, I)`` (``c`` in the
    link frame, an isotropic inertia ``I`` about its centre) needs, what the nominal observer reads
    of it (eq. (4)'s sign): ``τ = J_oᵀ f + J_ωᵀ (r × f + I α)`` with ``f = m (a_p − g)``,
    ``r = R c``, ``a_p = a_o + α × r + ω × (ω × r)`` (``ω × (I ω) = 0`` for an isotropic ``I``)."""
    m, c, inertia = params[0], np.asarray(params[1:4], float), params[4]
    r = R @ c
    a_p = a_o + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
    f = m * (a_p - gravity)
    return np.einsum("kin,ki->kn", Jo, f) + np.einsum("kin,ki->kn", Jw, np.cross(r, f) + inertia * alpha)


def identify_payload(model: RigidBodyModel, link: str, t, q, qd, residual, stride: int = 2) -> PayloadFit:
    """Fit a rigid payload at ``link`` to ``residual`` (N, n), what an observer on ``model`` read
    on a run without contact (its raw ``τ̂_ext``): a linear least squares on the weight alone
    (linear in ``m`` and ``m c``) gives the start, :func:`scipy.optimize.least_squares` then fits
    the payload's whole dynamics (:func:`payload_torque`; ``m, I ≥ 0``). ``stride`` thins the
    samples (the accelerations are finite differences along the kept ones)."""
    from scipy.optimize import least_squares

    t, q, qd, res = (np.asarray(a, float)[::stride] for a in (t, q, qd, residual))
    if len(t) < 8:
        raise ValueError(f"identify_payload needs at least 8 samples, got {len(t)}")
    if res.shape != q.shape:
        raise ValueError(f"residual must have the shape of q {q.shape}, got {res.shape}")
    R, Jo, Jw, a_o, w, alpha = _link_motion(model, link, t, q, qd)
    g = np.asarray(model.gravity, float)
    # the weight alone: τ = −m J_oᵀ g + J_ωᵀ ((R h) × (−g)), linear in (m, h = m c)
    A = np.empty((len(t), model.n, 4))
    A[:, :, 0] = -np.einsum("kin,i->kn", Jo, g)
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1.0
        A[:, :, 1 + i] = np.einsum("kin,ki->kn", Jw, np.cross(R @ e, -g))
    x, *_ = np.linalg.lstsq(A.reshape(-1, 4), res.reshape(-1), rcond=None)
    m0 = max(float(x[0]), 1e-3)
    x0 = np.r_[m0, x[1:] / m0 if x[0] > 1e-3 else np.zeros(3), 1e-4]
    fit = least_squares(lambda p: (payload_torque(p, R, Jo, Jw, a_o, w, alpha, g) - res).ravel(), x0,
                        bounds=([0.0, -np.inf, -np.inf, -np.inf, 0.0], [np.inf] * 5))
    left = res - payload_torque(fit.x, R, Jo, Jw, a_o, w, alpha, g)
    return PayloadFit(link, float(fit.x[0]), tuple(map(float, fit.x[1:4])), float(fit.x[4]),
                      tuple(np.sqrt(np.mean(res**2, 0)).tolist()), tuple(np.sqrt(np.mean(left**2, 0)).tolist()),
                      int(len(t)))


# ----------------------------------------------------------------------------- the loop's pieces
def make_bases(cfg: dict, ref):
    """``(s_M, s_C, s_G)`` along the operator's targets (:func:`~admit_course.control.scattered_rbf.trajectory_bases`)."""
    from admit_course.control.scattered_rbf import trajectory_bases

    nw = cfg["controller"]["network"]
    return trajectory_bases(ref.q, ref.qd, nw["nodes_q"], nw["nodes_C"], nw["width_q"], nw["width_C"], nw.get("seed", 0))


def make_controller(cfg: dict, plant, observer, bases):
    """The proposed controller on the seven joints, ``τ̂`` through the capstone's low-pass in eq. (35)."""
    from admit_course.control.adaptive import NNGains, PrescribedPerformanceNN
    from admit_course.estimation.corrections import LowPassEstimate
    from admit_course.control.performance import funnel_from

    c = cfg["controller"]
    nw, g = c["network"], c["gains"]
    hat = LowPassEstimate(observer.tau_hat, float(cfg["control_estimate"]["cutoff"]), plant.dt, plant.n)
    gains = NNGains(nw["theta_M"], nw["theta_C"], nw["theta_G"], nw["gamma_M"], nw["gamma_C"], nw["gamma_G"])
    bM, bC, bG = bases
    return PrescribedPerformanceNN(g["k1"], g["k2"], bM, bC, bG, funnel_from(c), gains, dt=plant.dt, n=plant.n,
                                   tau_ext_hat=hat, backend=cfg.get("backend", "numba"))


def observer_model(plant, fit: PayloadFit | None = None):
    """The observer's model, compiled: the URDF's nominal model, with the fitted payload if given."""
    from admit_course.robot._fast_rigid_body import FastRigidBodyModel

    model = plant.model
    if fit is not None:
        model = with_payload(model, fit.link, fit.mass, fit.offset, fit.inertia)
    return FastRigidBodyModel(model)


def loop_parts(cfg: dict, plant, model, bases, push: bool = True):
    """Observer (tared), admittance (guarded), controller and forces of one run on ``plant``."""
    from admit_course.estimation.corrections import CorrectedObserver, Tare

    obs = CorrectedObserver(expC.make_observer("riccati", cfg, model, plant.dt), plant.dt,
                            tare=Tare(*cfg["remedies"]["tare"]))
    adm = expC.make_admittance("mdk", cfg, plant, "default")
    ctl = make_controller(cfg, plant, obs, bases)
    return obs, adm, ctl, [expC.make_force(cfg)] if push else []


def run_case(cfg: dict, op: Operator, bases, push: bool, fit: PayloadFit | None = None, duration=None,
             reference=None, progress: bool = False):
    """One closed-loop run on the payload plant; returns the SimResult (plant closed)."""
    from admit_course.loop.simulate import simulate

    plant = expC.make_plant(cfg, payload=True)
    try:
        model = observer_model(plant, fit)
        obs, adm, ctl, forces = loop_parts(cfg, plant, model, bases, push)
        ref = op.ref if reference is None else reference
        meta = {"controller_kind": "proposed", "tau_hat_in_control": True,
                "tau_hat_control_cutoff": cfg["control_estimate"]["cutoff"], "guard": "default",
                "payload_kg": cfg["uncertainty"]["payload_mass"],
                "observer_model": "nominal + identified payload" if fit is not None else "nominal",
                "identified_payload": None if fit is None else {"mass": fit.mass, "offset": list(fit.offset),
                                                                "inertia": fit.inertia}}
        res = simulate(plant, ctl, ref, cfg["duration"] if duration is None else duration, observer=obs,
                       admittance=adm, forces=forces, q0=ref(0.0)[0], qd0=np.zeros(plant.n), progress=progress,
                       meta=meta)
        res.meta["funnel_sign"] = np.asarray(ctl.sign).tolist()
        res.meta["exit_count"] = int(ctl.exit_count)
        return res
    finally:
        plant.close()


# ----------------------------------------------------------------------------- metrics
def push_torques(model: RigidBodyModel, res, cfg: dict, every: int = 10) -> dict:
    """``Jᵀ F`` of the push over its window (model's Jacobian at the logged ``q``), which joints
    it loads, and the agreement with the logged ``τ_ext`` (PyBullet's Jacobian)."""
    f = cfg["force"]
    w = np.flatnonzero(res.window(f["t_start"], f["t_end"]))[::every]
    F = np.asarray(f["force"], float)
    JtF = np.array([model.jacobian(res["q"][k], f["link"], f["point"]).T @ F for k in w])
    b = model.link_body[f["link"]][0]
    names = [str(j) for j in res.meta["active"]]
    peak = np.abs(JtF).max(axis=0)
    pushed = peak >= cfg["metrics"]["min_torque"]
    return {
        "link": f["link"], "point_m": list(f["point"]), "force_n": F.tolist(),
        "link_moved_by": names[: b + 1],
        "structurally_zero": [j for i, j in enumerate(names) if i > b],   # columns of J identically 0
        "JtF_max_abs_nm": dict(zip(names, peak.tolist())),
        "JtF_mean_nm": dict(zip(names, JtF.mean(axis=0).tolist())),
        "pushed": [j for j, p in zip(names, pushed) if p],
        "not_pushed": [j for j, p in zip(names, pushed) if not p],
        "pybullet_jacobian_agreement_max_abs_nm": float(np.abs(-JtF - res["tau_ext"][w]).max()),
    }


def weight_metrics(res, ctl_bases, cfg: dict) -> dict:
    """The weights' boundedness: growth of ``‖Ŵ‖`` (all weights, Frobenius) over the last quarter
    of the run, and per joint the largest ``‖Ŵ_{·,j}‖`` against the bound that the σ-modification
    law (eq. 40) implies by comparison: ``d‖w‖/dt ≤ Θ (‖z‖ |e_v| − γ ‖w‖)`` for each network's
    column ``w`` and regressor ``z`` (``v̇^d ⊗ s_M``, ``v^d ⊗ s_C``, ``s_G``), so
    ``‖w(t)‖ ≤ max(‖w(0)‖, sup ‖z‖ |e_v| / γ)`` (Ŵ(0) = 0); ``v̇^d`` is the derivative of the
    logged ``v^d``, ``s`` the features at the logged state."""
    nw = cfg["controller"]["network"]
    bM, bC, bG = ctl_bases
    wn = res["weight_norm"]
    total = np.sqrt((wn**2).sum(axis=1))
    N = len(total)
    k3 = 3 * N // 4
    start = total[k3]
    growth = float((total[k3:].max() - start) / start) if start > 0 else math.inf
    q, qd, e_v, v_d = res["q"], res["qd"], res["e_v"], res["v_d"]
    vdot = np.gradient(v_d, res.t, axis=0)
    sM = np.sqrt((bM(q) ** 2).sum(1))
    sC = np.sqrt((bC(np.hstack([q, qd])) ** 2).sum(1))
    sG = sM if bG is bM else np.sqrt((bG(q) ** 2).sum(1))
    ev = np.abs(e_v)
    BM = (ev * (np.linalg.norm(vdot, axis=1) * sM)[:, None]).max(0) / nw["gamma_M"]
    BC = (ev * (np.linalg.norm(v_d, axis=1) * sC)[:, None]).max(0) / nw["gamma_C"]
    BG = (ev * sG[:, None]).max(0) / nw["gamma_G"]
    bound = np.sqrt(BM**2 + BC**2 + BG**2)
    names = list(res.meta["active"])
    return {"norm_start": float(total[0]), "norm_at_three_quarters": float(start), "norm_end": float(total[-1]),
            "norm_max": float(total.max()), "growth_last_quarter": growth,
            "per_joint_max": dict(zip(names, wn.max(axis=0).tolist())),
            "per_joint_bound": dict(zip(names, bound.tolist())),
            "max_over_bound": float((wn.max(axis=0) / bound).max())}


def feature_metrics(res, bases) -> dict:
    """How deep inside the networks' tube the run stayed: min over the run of ``max_i s_i``."""
    from admit_course.control.scattered_rbf import activation, weight_dimensions

    bM, bC, _ = bases
    n = res["q"].shape[1]
    dims = weight_dimensions(n, bM.size, bC.size)
    return {"l_M": bM.size, "l_C": bC.size, "l_G": bM.size, "width_q": float(bM.widths[0]), "width_C": float(bC.widths[0]),
            "W_M": list(dims["W_M"]), "W_C": list(dims["W_C"]), "W_G": list(dims["W_G"]), "weights": dims["weights"],
            "activation_min_M": float(activation(bM, res["q"]).min()),
            "activation_min_C": float(activation(bC, np.hstack([res["q"], res["qd"]])).min())}


def _line(value, ok: bool) -> dict:
    return {"value": value, "ok": bool(ok)}


def acceptance(m: dict, cfg: dict, push: dict) -> dict:
    """The experiment's acceptance lines on one pushed run's metrics ``m`` (each a boolean with its value)."""
    M = cfg["metrics"]
    names = list(cfg["active"])
    fv = m["funnel_violations"]
    ix = {j: names.index(j) for j in names}
    pushed, rest = push["pushed"], push["not_pushed"]
    steady = {j: m["steady_error_pct"][ix[j]] for j in pushed}
    bend = {j: m["modification_push_max_rad"][ix[j]] for j in pushed}
    still = {j: m["modification_max_rad"][ix[j]] for j in rest}
    w = m["weights"]
    stops = m["joint_stop_contacts"]["steps"]
    lim = M["steady_error_max_pct"]
    return {
        "funnel_violations_0_all_joints": _line(dict(zip(names, fv)), fv is not None and sum(fv) == 0),
        "clip_steps_0": _line(m["clip_steps"], m["clip_steps"] == 0),
        "joint_stop_contacts_0": _line(stops, stops == 0),
        f"weights_growth_last_quarter_lt_{M['weight_growth_max']:g}": _line(w["growth_last_quarter"],
                                                                            w["growth_last_quarter"] < M["weight_growth_max"]),
        "weights_below_sigma_modification_bound": _line(w["max_over_bound"], w["max_over_bound"] <= 1.0),
        f"pushed_joints_estimate_steady_le_{lim:g}pct": _line(steady, bool(steady) and all(
            v is not None and v <= lim for v in steady.values())),
        f"pushed_joints_bent_ge_{M['bend_min']:g}rad": _line(bend, bool(bend) and all(v >= M["bend_min"] for v in bend.values())),
        f"unpushed_joints_not_bent_le_{M['unpushed_bend_max']:g}rad": _line(still, all(
            v <= M["unpushed_bend_max"] for v in still.values())),
    }


def run_summary(res, cfg: dict, bases, push: dict | None) -> dict:
    """The capstone's run metrics, the weights', the features' and (a pushed run) the acceptance."""
    m = expC.run_metrics(res, cfg)
    m["weights"] = weight_metrics(res, bases, cfg)
    m["features"] = feature_metrics(res, bases)
    m["exit_count"] = res.meta["exit_count"]
    m["max_abs_torque_nm"] = np.abs(res["tau"]).max(axis=0).tolist()
    m["observer_model"] = res.meta["observer_model"]
    if push is not None and res.meta["forces"]:
        m["acceptance"] = acceptance(m, cfg, push)
        m["acceptance_all_ok"] = all(line["ok"] for line in m["acceptance"].values())
    return m


# ----------------------------------------------------------------------------- the experiment
def run(config: dict, out: Path, progress: bool = True, duration: float | None = None) -> dict:
    """Run the experiment; write the runs, ``fullarm.png`` and ``out/metrics.json``; return the metrics."""
    from admit_course.robot.baxter import Baxter
    from admit_course.teleop.plots import plot_capstone
    from admit_course.control.performance import funnel_from

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = dict(config)
    if duration is not None:
        cfg["duration"] = duration
    op = load_operator(cfg)
    bases = make_bases(cfg, op.ref)
    results, fit = {}, None
    for name, push, model in RUNS:
        if model == "identified":
            ident = results["identification"]
            keep = ident.t >= cfg["remedies"]["identification_start"]
            with Baxter(arm=cfg["arm"], active=tuple(cfg["active"])) as nominal:
                fit = identify_payload(nominal.model, cfg["uncertainty"]["payload_link"], ident.t[keep],
                                       ident["q"][keep], ident["qd"][keep], ident["tau_ext_hat_raw"][keep])
        results[name] = run_case(cfg, op, bases, push, fit if model == "identified" else None, progress=progress)
    with Baxter(arm=cfg["arm"], active=tuple(cfg["active"])) as plant:
        nominal_model, effort = plant.model, plant.effort.tolist()
        push_info = push_torques(nominal_model, results["payload"], cfg)
    metrics = {}
    for name, res in results.items():
        res.meta["recording"] = str(cfg["recording"]["path"])
        res.save(out / name)
        metrics[name] = run_summary(res, cfg, bases, push_info if res.meta["forces"] else None)
        metrics[name]["effort_limit_nm"] = effort
    u = cfg["uncertainty"]
    metrics["payload_identification"] = {
        "true": {"mass": u["payload_mass"], "offset": list(u["payload_offset"]), "inertia": u["payload_inertia"]},
        "identified": {"mass": fit.mass, "offset": list(fit.offset), "inertia": fit.inertia},
        "rms_raw_nm": list(fit.rms_raw), "rms_after_fit_nm": list(fit.rms_residual), "samples": fit.samples,
        "window_s": [cfg["remedies"]["identification_start"], float(results["identification"].t[-1])]}
    metrics["push"] = push_info
    metrics["recording"] = op.info
    metrics["joints"] = list(cfg["active"])
    metrics["funnel"] = dict(cfg["controller"]["funnel"])
    metrics["acceptance"] = metrics["payload"]["acceptance"]
    metrics["acceptance_all_ok"] = metrics["payload"]["acceptance_all_ok"]
    fig = plot_capstone(results["payload"], op.traj, cfg["active"], funnel_from(cfg["controller"]), dpi=60)
    atomic.save_figure(fig, out / "fullarm.png")
    atomic.write_json(out / "metrics.json", metrics, default=str)
    return metrics
