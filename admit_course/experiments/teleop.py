"""The capstone: Baxter's whole arm follows the operator's waving arm, yields to a push it cannot
sense, on a robot whose model is not the simulator's.

``python -m admit_course experiment teleop --out DIR [--recording NAME] [--scheduler ADDRESS] [--check]``

A real Kinect v2 recording (``data/kinect/``) → the seven geometry-vector angles of the operator's
arm (eqs. 1–3) → Baxter targets ``q_d`` for all seven joints ``s0 … w2`` → a push on the forearm →
the Riccati momentum observer (eqs. 13–18) on the **catalogue model** → the mass–damper–spring
admittance (eq. 19) with the guard → the proposed controller
(:class:`~admit_course.control.adaptive.PrescribedPerformanceNN`, no model, ``τ̂`` low-passed in
eq. 35) → Baxter carrying an unknown payload, with joint friction.

**The mapping.** The operator's *right* arm (the one that waves in ``Ges01_wavehand``) drives
Baxter's *right* arm, not mirrored: the operator is the robot's avatar, the same side moves
(:mod:`admit_course.teleop.arm_mapping` maps anatomical angles, which are the same for either
side). A person's arm moves faster and farther than Baxter's joints may (its shoulder and elbow
joints are limited to 1.5 rad/s, the raised and waving arm turns the shoulder at 5 rad/s), so
each recording has a stated per-joint scale and offset in ``[mapping.<recording>]``:
``q_d = scale · q_mapped + offset`` (the mapped angle, its rate and acceleration scaled alike). A
target that still leaves the joint limits (less the guard's margin) is an error naming the
joint and the time, never a clip. A recording whose operator's hand moves less than
``recording.min_hand_travel`` is run, with a warning giving its travel.

**The robot the model does not know.** The plant is the URDF plus a payload at the gripper and
viscous + Coulomb joint friction (``[uncertainty]``, read by the plant only). The observer's
nominal model is the catalogue model (:mod:`admit_course.robot.catalogue`, ``[catalogue]``):
every link's mass, centre and inertia perturbed, seeded.

**The remedy, out of sample.** The *excitation* runs (``[remedies.excitation]``: a designed
sum of sinusoids and the other recordings; the evaluated recording is refused) on the same plant, without
contact, give the measured ``q, q̇`` and the applied torque; the least-squares regressor of the
dynamics (:func:`admit_course.estimation.identification.identify_dynamics`) fits every body's
inertial parameters (which absorbs the payload and the catalogue's error) and the friction,
with its own smooth-sign scale ``remedies.v_s``. The observer of the evaluated run uses the
identified model with the identified friction in its momentum balance
(:class:`~admit_course.estimation.friction_in_model.ObserverWithFriction`) and tares what is left.

Runs (each ``<name>.npz`` + ``.json``): ``excitation_<name>``; ``nominal`` / ``nominal_noisy`` (the plant
is the URDF the model is built from: no payload, no friction, no mismatch); ``no_remedy`` (the
uncertain plant, the catalogue model and a tare); ``payload`` / ``payload_noisy`` (the uncertain
plant with the remedy); the ablation rows ``ablation_<row>``; the ρ∞ sweep ``sweep_<ctl>_<rho>``;
the contact study ``contact_<condition>_<with|without>_tau_hat_<contact|free>``; the sensitivity table
``sensitivity_<pct>_<with|without>``; the observer's bandwidth against noise
``bandwidth_<omega>_<nominal|nominal_noisy>``. Every run goes through one function,
:func:`run_and_save` (simulate, save, measure), one after the other in this process or, with
``--scheduler`` (or from ``reproduce``), as tasks of the study runner
:func:`admit_course.loop.studies.map_runs` on a dask cluster: the same files and numbers either way.
Writes ``teleop.png``, the animation (MP4 and GIF), an interactive 3-D replay (``teleop_replay.html``,
meshcat, offline) and ``metrics.json`` with ``acceptance``:
each line a boolean with its value; ``--check`` makes the command exit 1 when one is false.
"""
from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from admit_course import atomic
from admit_course.experiments import REPO_ROOT
from admit_course.robot.urdf import ARM_JOINTS

NAME = "teleop"
CONFIG = "data/experiments/teleop.toml"
#: the recordings of the course (``--recording NAME``: ``data/kinect/NAME.csv``)
RECORDINGS = "data/kinect"
#: runs kept in memory at once by :func:`run` (each run is saved as it ends and read back where it is
#: needed): the excitation runs, the evaluated run without contact and the payload run
RUNS_HELD = 4


def recording_names(cfg: dict) -> list[str]:
    """The recordings this configuration has a mapping for."""
    return sorted(cfg["mapping"])


def with_recording(cfg: dict, name: str | None) -> dict:
    """``cfg`` running recording ``name`` (``None``: its own), or a ``ValueError`` listing the valid names."""
    if name is None:
        name = cfg["recording"]["name"]
    if name not in cfg["mapping"]:
        raise ValueError(f"unknown recording {name!r}; valid recordings: {', '.join(recording_names(cfg))} "
                         f"(each needs a [mapping.NAME] section: its per-joint scale and offset)")
    out = copy.deepcopy(cfg)
    out["recording"]["name"] = name
    return out


# ----------------------------------------------------------------------------- the operator
@dataclass(frozen=True)
class Operator:
    """The recording and what the loop follows: ``ref`` (a SampledReference of the seven
    targets), ``traj`` (the front end's TeleopTrajectory) and ``info`` (JSON-serialisable)."""

    recording: object
    traj: object
    ref: object
    info: dict


def scaled_targets(traj, arm: str, scale, offset):
    """``q_d = scale · q_mapped + offset`` (and its rates scaled alike) from the front end's
    trajectory, before any clipping: the front end's whole turns kept, a clipped joint's
    acceleration the derivative of its velocity (the front end zeroes a clipped joint's)."""
    from admit_course.teleop.arm_mapping import to_baxter, to_baxter_rates

    scale, offset = np.asarray(scale, float), np.asarray(offset, float)
    turns = np.array([traj.report["turns"][j] for j in ARM_JOINTS], float)
    q = to_baxter(traj.human, arm) + 2 * np.pi * turns
    qd = to_baxter_rates(traj.human_d, arm)
    clipped = traj.clipped.any(axis=0)
    qdd = traj.qdd.copy()
    qdd[:, clipped] = np.gradient(qd, traj.t, axis=0)[:, clipped]
    return scale * q + offset, scale * qd, scale * qdd


def check_targets(t, q, lo, hi, where: str) -> None:
    """A ``ValueError`` naming the first joint and time at which ``q`` (N, 7) leaves ``[lo, hi]``."""
    out = (q < lo) | (q > hi)
    if not out.any():
        return
    k = int(np.argmax(out.any(axis=1)))
    bad = [ARM_JOINTS[i] for i in np.flatnonzero(out[k])]
    i = ARM_JOINTS.index(bad[0])
    raise ValueError(f"{where}: target {bad[0]} = {q[k, i]:.3f} rad at t = {t[k]:.3f} s lies outside its limits less "
                     f"the guard's margin [{lo[i]:.3f}, {hi[i]:.3f}] rad (joints out at that time: {', '.join(bad)}; "
                     f"over the recording {bad[0]} spans [{q[:, i].min():.3f}, {q[:, i].max():.3f}] rad); "
                     f"change mapping.<recording>.scale or offset")


def path_travel(points) -> float:
    """Peak-to-peak travel of a path: the largest distance between two of its points (m)."""
    from scipy.spatial.distance import pdist

    points = np.asarray(points, float)
    return float(pdist(points).max()) if len(points) > 1 else 0.0


def gripper_path(model, q, link: str, every: int = 10) -> np.ndarray:
    """World positions (k, 3) of ``link``'s origin along ``q`` (every ``every``-th sample)."""
    return np.array([model.link_pose(x, link)[:3, 3] for x in q[::every]])


def load_operator(cfg: dict) -> Operator:
    """The recording → seven targets inside the joint limits (module docstring)."""
    from admit_course.robot.urdf import joint_limits, parse_urdf
    from admit_course.teleop.pipeline import teleop_trajectory
    from admit_course.teleop.reference import SampledReference
    from admit_course.teleop.skeleton import JOINT_INDEX, load_recording
    from admit_course.teleop.geometry import ARM_POINTS

    if list(cfg["active"]) != list(ARM_JOINTS):
        raise ValueError(f"active must be all seven joints {list(ARM_JOINTS)}, got {cfg['active']}")
    name = cfg["recording"]["name"]
    if name not in cfg["mapping"]:
        raise ValueError(f"unknown recording {name!r}; valid recordings: {', '.join(recording_names(cfg))}")
    path = REPO_ROOT / RECORDINGS / f"{name}.csv"
    if not path.is_file():
        raise FileNotFoundError(f"recording {name!r}: no such file {path}")
    rec = load_recording(path)
    arm, side = cfg["arm"], cfg["operator_arm"]
    traj = teleop_trajectory(rec, arm, cfg["recording"]["rate"], human_arm=side)
    end = float(traj.t[-1])
    if cfg["duration"] > end:
        raise ValueError(f"duration = {cfg['duration']} s is longer than the recording {path.name} ({end:.3f} s)")
    f = cfg["force"]
    if not (0.0 < f["t_start"] < f["t_end"] <= cfg["duration"]):
        raise ValueError(f"force window [{f['t_start']}, {f['t_end']}) s must lie inside the run (0, {cfg['duration']}] s")
    mp = cfg["mapping"][name]
    q, qd, qdd = scaled_targets(traj, arm, mp["scale"], mp["offset"])
    lim = joint_limits(arm, parse_urdf())
    margin = cfg["guard"]["margin"]
    lo = np.array([lim[j][0] for j in ARM_JOINTS]) + margin
    hi = np.array([lim[j][1] for j in ARM_JOINTS]) - margin
    hand = rec.positions[:, JOINT_INDEX[ARM_POINTS[side]["B"]]]
    hand = hand[np.all(np.isfinite(hand), axis=1)]
    hand_travel = path_travel(hand[:: max(1, len(hand) // 400)])
    warned = None
    if hand_travel < cfg["recording"]["min_hand_travel"]:
        warned = (f"recording {name}: the operator's {side} wrist travels {hand_travel:.3f} m peak to peak, less than "
                  f"recording.min_hand_travel = {cfg['recording']['min_hand_travel']:g} m: the mapped arm barely moves "
                  f"(is operator_arm the arm that moves?)")
        warnings.warn(warned, UserWarning, stacklevel=2)
    check_targets(traj.t, q, lo, hi, f"recording {name}")
    ptp = np.ptp(q, axis=0)
    info = {
        "name": name, "path": str(path.relative_to(REPO_ROOT)), "frames": len(rec), "duration_s": end,
        "arm": arm, "operator_arm": side, "mirrored": arm != side,
        "operator_wrist_travel_m": hand_travel, "warning": warned,
        "scale": dict(zip(ARM_JOINTS, map(float, mp["scale"]))), "offset_rad": dict(zip(ARM_JOINTS, map(float, mp["offset"]))),
        "front_end_clipped_samples": {j: int(traj.clipped[:, i].sum()) for i, j in enumerate(ARM_JOINTS)},
        "q_d_range_rad": {"min": q.min(axis=0).tolist(), "max": q.max(axis=0).tolist()},
        "q_d_peak_to_peak_rad": dict(zip(ARM_JOINTS, ptp.tolist())),
        "q_d_max_abs_speed_rad_s": dict(zip(ARM_JOINTS, np.abs(qd).max(axis=0).tolist())),
        "clearance_to_limits_rad": dict(zip(ARM_JOINTS, np.minimum(q.min(0) - lo + margin, hi + margin - q.max(0)).tolist())),
    }
    return Operator(rec, traj, SampledReference(traj.t, q, qd, qdd), info)


# ----------------------------------------------------------------------------- the runs
@dataclass(frozen=True)
class Run:
    """One run of the capstone: which plant, which observer model, which pieces of the scheme."""

    plant: str = "uncertain"           # "nominal": the URDF itself; "uncertain": + payload + friction
    model: str = "identified"          # the observer's: "urdf" | "catalogue" | "identified"
    noise: bool = False
    push: bool = True
    controller: str = "proposed"       # "proposed" | "no_transformation"
    tau_hat_in_control: bool = True
    learning: bool = True
    admittance: str = "mdk"            # "mdk" | "static" (the printed eq. (19), no guard)


#: the runs the acceptance lines are read on
RUNS = {
    "nominal": Run(plant="nominal", model="urdf"),
    "nominal_noisy": Run(plant="nominal", model="urdf", noise=True),
    "no_remedy": Run(model="catalogue"),
    "payload": Run(),
    "payload_noisy": Run(noise=True),
}
#: what each piece adds, on the capstone's scenario (the uncertain plant, the remedy, clean)
ABLATION = {
    "proposed": Run(),
    "no_transformation": Run(controller="no_transformation"),
    "no_tau_hat_in_eq35": Run(tau_hat_in_control=False),
    "no_learning": Run(learning=False),
    "printed_static_eq19": Run(admittance="static"),
}


def make_bases(cfg: dict, ref):
    """``(s_M, s_C, s_G)`` along the targets (:func:`~admit_course.control.scattered_rbf.trajectory_bases`)."""
    from admit_course.control.scattered_rbf import trajectory_bases

    nw = cfg["controller"]["network"]
    return trajectory_bases(ref.q, ref.qd, nw["nodes_q"], nw["nodes_C"], nw["width_q"], nw["width_C"], nw.get("seed", 0))


def funnel(cfg: dict):
    from admit_course.control.performance import Funnel

    f = cfg["controller"]["funnel"]
    return Funnel(f["rho0"], f["rho_inf"], f["p"], f["sigma"], f.get("near", "initial"))


def make_controller(cfg: dict, run: Run, plant, observer, bases, cutoff=None):
    """The tracking controller of ``q_r`` on the seven joints (``run`` picks the variant)."""
    from admit_course.control.adaptive import AdaptiveNN, NNGains, PrescribedPerformanceNN
    from admit_course.estimation.corrections import LowPassEstimate

    c = cfg["controller"]
    nw, g = c["network"], c["gains"]
    hat = None
    if run.tau_hat_in_control and observer is not None:
        hat = LowPassEstimate(observer.tau_hat, float(cfg["control_estimate"]["cutoff"] if cutoff is None else cutoff),
                              plant.dt, plant.n, backend=cfg.get("backend", "numba"))
    th = (nw["theta_M"], nw["theta_C"], nw["theta_G"]) if run.learning else (cfg["ablation"]["theta_off"],) * 3
    gains = NNGains(*th, nw["gamma_M"], nw["gamma_C"], nw["gamma_G"])
    bM, bC, bG = bases
    backend = cfg.get("backend", "numba")
    if run.controller == "no_transformation":
        return AdaptiveNN(g["k1"], g["k2"], bM, bC, bG, gains, dt=plant.dt, n=plant.n, tau_ext_hat=hat, backend=backend)
    return PrescribedPerformanceNN(g["k1"], g["k2"], bM, bC, bG, funnel(cfg), gains, dt=plant.dt, n=plant.n,
                                   tau_ext_hat=hat, backend=backend)


def make_plant(cfg: dict, kind: str):
    from admit_course.robot.baxter import Baxter, JointFriction, Payload

    if kind not in ("nominal", "uncertain"):
        raise ValueError(f"plant must be 'nominal' or 'uncertain', got {kind!r}")
    u = cfg["uncertainty"]
    payload = friction = None
    if kind == "uncertain":
        payload = Payload(u["payload_mass"], u["payload_link"], tuple(u["payload_offset"]), u["payload_inertia"])
        friction = JointFriction(tuple(u["viscous"]), tuple(u["coulomb"]), u["v_s"])
    return Baxter(arm=cfg["arm"], active=tuple(cfg["active"]), payload=payload, friction=friction)


def catalogue(cfg: dict, plant, mismatch: float | None = None):
    """The catalogue model of ``plant``'s joints (``[catalogue]``; ``mismatch`` replaces the mass and
    inertia bounds, and the centre's by ``0.1 m × mismatch``: 10 % ↔ 1 cm)."""
    from admit_course.robot.catalogue import Perturbation, catalogue_model_for

    c = cfg["catalogue"]
    p = Perturbation(c["mass"], c["com"], c["inertia"], c["seed"]) if mismatch is None else \
        Perturbation(mismatch, 0.1 * mismatch, mismatch, c["seed"])
    return catalogue_model_for(plant, p)


def make_force(cfg: dict, force=None, window=None):
    from admit_course.robot.baxter import ExternalForce

    f = cfg["force"]
    t0, t1 = window or (f["t_start"], f["t_end"])
    return ExternalForce(force=tuple(f["force"] if force is None else force), t_start=t0, t_end=t1, link=f["link"],
                         point=tuple(f["point"]))


def loop_parts(cfg: dict, run: Run, plant, model=None, friction=None, bases=None, force=None, cutoff=None):
    """Observer, admittance, controller, measurement noise and forces of one run on ``plant``:
    ``model`` is the observer's rigid-body model (``None``: no observer, the admittance passes
    ``q_d``), ``friction`` a friction model that is part of the observer's model
    (:class:`~admit_course.estimation.friction_in_model.ObserverWithFriction`)."""
    from admit_course.admittance.guard import GuardedAdmittance, ReferenceGuard
    from admit_course.admittance.models import MassDamperSpringAdmittance, StaticAdmittance
    from admit_course.estimation.corrections import CorrectedObserver, Tare
    from admit_course.estimation.friction_in_model import ObserverWithFriction
    from admit_course.estimation.observer import MomentumObserver
    from admit_course.loop.simulate import MeasurementNoise
    from admit_course.robot._fast_rigid_body import FastRigidBodyModel

    obs = adm = None
    if model is not None:
        o = cfg["observer"]
        backend = cfg.get("backend", "numba")
        raw = MomentumObserver.from_bandwidth(FastRigidBodyModel(model), plant.dt, o["omega"], R=o["R"],
                                              A_tau=o["A_tau"], discretization=o["discretization"], backend=backend)
        # an identified friction is part of the observer's model: it enters the momentum balance
        obs = CorrectedObserver(raw if friction is None else ObserverWithFriction(raw, friction, backend), plant.dt,
                                tare=Tare(*cfg["remedies"]["tare"]))
        a = cfg["admittance"]
        if run.admittance == "static":
            adm = StaticAdmittance(a["K_d"], plant.dt, n=plant.n, differentiate=False)
        else:
            g = cfg["guard"]
            adm = GuardedAdmittance(MassDamperSpringAdmittance(a["M_d"], a["D_d"], a["K_d"], plant.dt, n=plant.n,
                                                               backend=backend),
                                    ReferenceGuard(tuple(plant.lower), tuple(plant.upper), g["margin"],
                                                   g["max_speed"]), plant.dt)
    ctl = make_controller(cfg, run, plant, obs, bases, cutoff)
    nz = None
    if run.noise:
        c = cfg["noise"]
        nz = MeasurementNoise(c["q_std"], c["qd_std"], c["seed"])
    forces = [force if force is not None else make_force(cfg)] if run.push else []
    return obs, adm, ctl, nz, forces


def run_case(cfg: dict, run: Run, ref, bases, duration: float, model=None, friction=None,
             force=None, cutoff=None, progress: bool = False):
    """One closed-loop run on a new plant (:func:`loop_parts`); returns the SimResult (plant closed)."""
    from admit_course.loop.simulate import simulate

    plant = make_plant(cfg, run.plant)
    try:
        obs, adm, ctl, nz, forces = loop_parts(cfg, run, plant, model, friction, bases, force, cutoff)
        meta = {"run": dict(run.__dict__), "controller_kind": "proposed" if run.controller == "proposed" else run.controller,
                "tau_hat_in_control": run.tau_hat_in_control and obs is not None,
                "tau_hat_control_cutoff": cfg["control_estimate"]["cutoff"] if cutoff is None else cutoff}
        res = simulate(plant, ctl, ref, duration, observer=obs, admittance=adm, forces=forces, noise=nz,
                       q0=ref(0.0)[0], qd0=np.zeros(plant.n), progress=progress, meta=meta)
        res.meta["funnel_sign"] = np.asarray(ctl.sign).tolist() if getattr(ctl, "sign", None) is not None else None
        return res
    finally:
        plant.close()


# ----------------------------------------------------------------------------- run and save: one path
@dataclass(frozen=True)
class Task:
    """One run of the capstone as data (a dask task: picklable): what :func:`run_and_save`
    simulates (:func:`run_case`'s arguments), where it saves it (``out/name``) and whether it
    returns the run's metrics (:func:`run_metrics` on ``cfg``)."""

    name: str
    cfg: dict
    run: Run
    ref: object
    bases: tuple
    duration: float
    out: str
    recording: str
    model: object = None
    friction: object = None
    force: object = None
    cutoff: float | None = None
    metrics: bool = True


def run_and_save(task: Task) -> dict | None:
    """Simulate ``task``, save the run as ``out/name.npz`` + ``.json``, return its metrics (or ``None``).

    Every run of the capstone goes through here, in this process or as a dask task on a
    cluster (:func:`simulate_runs`): the same function on the same data, so the saved runs
    and the metrics are the same wherever it runs."""
    res = run_case(task.cfg, task.run, task.ref, task.bases, task.duration, model=task.model, friction=task.friction,
                   force=task.force, cutoff=task.cutoff)
    res.meta["recording"] = task.recording
    res.save(Path(task.out) / task.name)
    return run_metrics(res, task.cfg, task.bases) if task.metrics else None


def simulate_runs(tasks: list, scheduler: str | None = None, workers: int | None = None, progress: bool = False,
                  desc: str = "capstone", priority: int = 0) -> list:
    """``[run_and_save(t) for t in tasks]``: one after the other in this process (``scheduler`` and
    ``workers`` both ``None``), else as tasks of the study runner
    (:func:`admit_course.loop.studies.map_runs`, at dask's ``priority``) on the dask scheduler at
    ``scheduler`` or a ``LocalCluster`` of ``workers`` processes."""
    if scheduler is None and workers is None:
        if progress:
            from tqdm.auto import tqdm

            tasks = tqdm(tasks, unit="run", desc=desc)
        return [run_and_save(t) for t in tasks]
    from admit_course.loop.studies import map_runs

    return map_runs(run_and_save, tasks, scheduler=scheduler, workers=workers or 2, progress=progress, desc=desc,
                    priority=priority)


# ----------------------------------------------------------------------------- the remedy
def excitation_names(cfg: dict, op: Operator) -> list[str]:
    """The excitation runs of the remedy: ``"sinusoid"`` (the designed one, if ``sinusoid = true``) and
    the recordings of ``recordings`` (``"others"``: every recording with a mapping but the evaluated one).
    A recording named explicitly that is the evaluated one is refused: the fit would not be out of sample."""
    ex = cfg["remedies"]["excitation"]
    names = ["sinusoid"] if ex["sinusoid"] else []
    for name in ex["recordings"]:
        if name == "others":
            names += [r for r in recording_names(cfg) if r != op.info["name"] and r not in names]
            continue
        if name == op.info["name"]:
            raise ValueError(f"remedies.excitation.recordings names {name!r}, the evaluated recording: an "
                             f"identification on it is not out of sample; name another recording, or 'others'")
        if name not in cfg["mapping"]:
            raise ValueError(f"remedies.excitation.recordings: unknown recording {name!r}; valid recordings: "
                             f"{', '.join(recording_names(cfg))}")
        if name not in names:
            names.append(name)
    if not names:
        raise ValueError("remedies.excitation: no excitation run (sinusoid = false and no other recording)")
    return names


def excitation_reference(cfg: dict, op: Operator, name: str):
    """The reference and duration of excitation ``name``: the designed sinusoids
    ``q_d = offset − amplitude cos(2π t / period)`` (at rest at ``t = 0``), or another recording's targets."""
    from admit_course.teleop.reference import SinusoidReference

    ex = cfg["remedies"]["excitation"]
    if name == "sinusoid":
        ref = SinusoidReference(ex["offset"], ex["amplitude"], ex["period"], np.full(7, -np.pi / 2))
        return ref, ex["duration"]
    if name == op.info["name"]:
        raise ValueError(f"excitation {name!r} is the evaluated recording: an identification on it is not out of sample")
    other = load_operator(with_recording(cfg, name))
    return other.ref, cfg["duration"]


def excitation_tasks(cfg: dict, op: Operator, out) -> list[Task]:
    """The no-contact excitation runs on the uncertain plant, with the seeded measurement noise
    (saved as ``excitation_<name>``), each with networks centred along its own motion."""
    tasks = []
    for name in excitation_names(cfg, op):
        ref, T = excitation_reference(cfg, op, name)
        tasks.append(Task(f"excitation_{name}", cfg, Run(push=False, noise=True), ref, make_bases(cfg, _sampled(ref, T)),
                          T, str(out), op.info["name"], metrics=False))
    return tasks


def excitation_runs(cfg: dict, op: Operator, progress: bool = False) -> dict:
    """The excitation runs of :func:`excitation_tasks` kept in memory (not saved), by name."""
    return {t.name.removeprefix("excitation_"): run_case(t.cfg, t.run, t.ref, t.bases, t.duration, progress=progress)
            for t in excitation_tasks(cfg, op, "")}


def identify(cfg: dict, runs, prior):
    """The remedy's fit on the excitation runs (measured ``q, q̇``, applied ``τ``; a SimResult or a list), from ``prior``."""
    from admit_course.estimation.identification import identify_dynamics

    runs = list(runs) if isinstance(runs, (list, tuple)) else [runs]
    r = cfg["remedies"]
    return identify_dynamics(prior, [x.t for x in runs], [x["q_meas"] for x in runs], [x["qd_meas"] for x in runs],
                             [x["tau_applied"] for x in runs], v_s=r["v_s"], cutoff_hz=r["cutoff_hz"], stride=r["stride"],
                             regularization=r["regularization"])


def torque_error(model, friction, res, every: int = 10) -> dict:
    """How well ``model`` (+ ``friction``) explains a no-contact run's applied torque: RMS per joint
    of ``τ_applied − (M q̈ + C q̇ + G + friction)`` on the plant's ``q, q̇`` with ``q̈_k = (q̇_{k+1} − q̇_k) / dt``,
    the acceleration the torque of step ``k`` gave (the plant's semi-implicit Euler step)."""
    from admit_course.robot._fast_rigid_body import FastRigidBodyModel

    m = FastRigidBodyModel(model)
    k = slice(0, len(res.t) - 1, every)
    qdd = (np.diff(res["qd"], axis=0) / np.diff(res.t)[:, None])[k]
    q, qd, tau = res["q"][k], res["qd"][k], res["tau_applied"][k]
    pred = np.array([m.inverse_dynamics(a, b, c) for a, b, c in zip(q, qd, qdd)])
    if friction is not None:
        pred = pred + friction.torque(qd)
    err = np.sqrt(np.mean((tau - pred) ** 2, axis=0))
    return {"rms_nm": err.tolist(), "rms_total_nm": float(np.sqrt(np.mean(err**2))),
            "rms_applied_nm": np.sqrt(np.mean(tau**2, axis=0)).tolist()}


# ----------------------------------------------------------------------------- metrics
def push_torques(model, res, cfg: dict, every: int = 10) -> dict:
    """``Jᵀ F`` of the push over its window (a model's Jacobian at the logged ``q``: kinematics only),
    which joints it loads, and the agreement with the logged ``τ_ext`` (PyBullet's Jacobian)."""
    f = cfg["force"]
    w = np.flatnonzero(res.window(f["t_start"], f["t_end"]))[::every]
    F = np.asarray(res.meta["forces"][0]["force"], float) if res.meta.get("forces") else np.asarray(f["force"], float)
    JtF = np.array([model.jacobian(res["q"][k], f["link"], f["point"]).T @ F for k in w])
    names = list(ARM_JOINTS)
    peak = np.abs(JtF).max(axis=0)
    pushed = peak >= cfg["metrics"]["min_torque"]
    b = model.link_body[f["link"]][0]
    return {"link": f["link"], "link_moved_by": names[: b + 1],
            "structurally_zero": names[b + 1:],     # the joints after the pushed link: their columns of J are 0
            "JtF_max_abs_nm": dict(zip(names, peak.tolist())),
            "pushed": [j for j, p in zip(names, pushed) if p], "not_pushed": [j for j, p in zip(names, pushed) if not p],
            "pybullet_jacobian_agreement_max_abs_nm": float(np.abs(-JtF - res["tau_ext"][w]).max())}


def weight_metrics(res, bases, cfg: dict) -> dict:
    """The weights' boundedness: growth of ``‖Ŵ‖`` (all weights, Frobenius) over the last quarter
    of the run, and per joint the largest ``‖Ŵ_{·,j}‖`` against the bound that the σ-modification
    law (eq. 40) implies by comparison: ``d‖w‖/dt ≤ Θ (‖z‖ |e_v| − γ ‖w‖)`` for each network's
    column ``w`` and regressor ``z`` (``v̇^d ⊗ s_M``, ``v^d ⊗ s_C``, ``s_G``), so
    ``‖w(t)‖ ≤ max(‖w(0)‖, sup ‖z‖ |e_v| / γ)`` (Ŵ(0) = 0); ``v̇^d`` is the derivative of the
    logged ``v^d``, ``s`` the features at the logged state."""
    nw = cfg["controller"]["network"]
    bM, bC, bG = bases
    wn = res["weight_norm"]
    total = np.sqrt((wn**2).sum(axis=1))
    k3 = 3 * len(total) // 4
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
    return {"norm_max": float(total.max()), "norm_end": float(total[-1]), "growth_last_quarter": growth,
            "per_joint_max": wn.max(axis=0).tolist(), "per_joint_bound": bound.tolist(),
            "max_over_bound": float((wn.max(axis=0) / bound).max())}


def feature_metrics(res, bases) -> dict:
    """How deep inside the networks' tube the run stayed: min over the run of ``max_i s_i``."""
    from admit_course.control.scattered_rbf import activation

    bM, bC, _ = bases
    return {"l_M": bM.size, "l_C": bC.size, "activation_min_M": float(activation(bM, res["q"]).min()),
            "activation_min_C": float(activation(bC, np.hstack([res["q"], res["qd"]])).min())}


def run_metrics(res, cfg: dict, bases=None) -> dict:
    """Tracking, modification, safety and estimate metrics of one run (per-joint lists); with the
    controller's ``bases``, its weights' and features' (:func:`weight_metrics`, :func:`feature_metrics`)."""
    from admit_course.experiments.admittance import estimate_metrics
    from admit_course.loop.metrics import funnel_violations

    t = res.t
    mod = np.abs(res["q_r"] - res["q_d"])
    e = res["q"] - res["q_r"]
    fn = funnel(cfg)
    sign = res.meta.get("funnel_sign")
    fv = funnel_violations(t, e, fn, sign)       # the prescribed funnel, for every controller
    out = {"modification_max_rad": mod.max(axis=0).tolist(), "tracking_rms_rad": np.sqrt(np.mean(e**2, axis=0)).tolist(),
           "tracking_max_abs_rad": np.abs(e).max(axis=0).tolist(),
           "funnel_use_max": float(np.max(np.abs(e) / fn.rho(t)[:, None])),
           "clip_steps": int(res.meta["clip_steps"]), "joint_stop_contacts": res.meta["joint_stop_contacts"],
           "funnel_violations": fv.tolist()}
    if res.meta["forces"]:
        f = res.meta["forces"][0]
        t_on, t_off = f["t_start"], f["t_end"]
        push, back = res.window(t_on, t_off), t >= t_off + cfg["metrics"]["return_delay"]
        out["modification_push_max_rad"] = mod[push].max(axis=0).tolist()
        out["return_max_rad"] = mod[back].max(axis=0).tolist() if back.any() else None
        out["push_tracking_max_abs_rad"] = np.abs(e[push]).max(axis=0).tolist()
        out["push_tracking_rms_rad"] = np.sqrt(np.mean(e[push] ** 2, axis=0)).tolist()
        ecfg = dict(cfg, force=dict(cfg["force"], t_start=t_on, t_end=t_off))
        out.update(estimate_metrics(res, ecfg))
    if bases is not None and "weight_norm" in res:
        out["weights"] = weight_metrics(res, bases, cfg)
        out["features"] = feature_metrics(res, bases)
    return out


def _line(value, ok: bool) -> dict:
    return {"value": value, "ok": bool(ok)}


def run_lines(m: dict, cfg: dict, push: dict, noisy: bool) -> dict:
    """The acceptance lines of one pushed run (each a boolean with its value): no stop, no clip, no funnel
    violation, the pushed joints bent, their steady estimate error, the unpushed joints still, all back after
    the push, and the networks' weights bounded (:func:`weight_metrics`: where ``m`` has them, i.e.
    :func:`run_metrics` was given the controller's bases, as every run of :func:`run` is)."""
    M = cfg["metrics"]
    ix = {j: i for i, j in enumerate(ARM_JOINTS)}
    pushed, rest = push["pushed"], push["not_pushed"]
    steady = {j: m["steady_error_pct"][ix[j]] for j in pushed}
    bend = {j: m["modification_push_max_rad"][ix[j]] for j in pushed}
    still = {j: m["modification_max_rad"][ix[j]] for j in rest}
    back = dict(zip(ARM_JOINTS, m["return_max_rad"] or [math.inf] * 7))
    ub = M["unpushed_bend_max_noisy"] if noisy else M["unpushed_bend_max"]
    rb = M["return_max_noisy"] if noisy else M["return_max"]
    fv, stops, lim = m["funnel_violations"], m["joint_stop_contacts"]["steps"], M["steady_error_max_pct"]
    lines = {
        "joint_stop_contacts_0": _line(stops, stops == 0),
        "clip_steps_0": _line(m["clip_steps"], m["clip_steps"] == 0),
        "funnel_violations_0": _line(dict(zip(ARM_JOINTS, fv)), sum(fv) == 0),
        f"pushed_joints_bent_ge_{M['bend_min']:g}rad": _line(bend, bool(bend) and all(v >= M["bend_min"] for v in bend.values())),
        f"pushed_joints_estimate_steady_le_{lim:g}pct": _line(steady, bool(steady) and all(
            v is not None and v <= lim for v in steady.values())),
        f"unpushed_joints_bent_le_{ub:g}rad": _line(still, all(v <= ub for v in still.values())),
        f"every_joint_back_within_{rb:g}rad": _line(back, all(v <= rb for v in back.values())),
    }
    if "weights" in m:
        w = m["weights"]
        lines[f"weights_growth_last_quarter_lt_{M['weight_growth_max']:g}"] = _line(
            w["growth_last_quarter"], w["growth_last_quarter"] < M["weight_growth_max"])
        lines["weights_below_sigma_modification_bound"] = _line(w["max_over_bound"], w["max_over_bound"] <= 1.0)
    return lines


def travel(op: Operator, model, cfg: dict) -> dict:
    """The mapping's lines: the gripper's peak-to-peak travel along ``q_d`` and the joints moving far."""
    M = cfg["metrics"]
    g = path_travel(gripper_path(model, op.ref.q, f"{cfg['arm']}_gripper"))
    ptp = np.ptp(op.ref.q, axis=0)
    moving = [j for j, p in zip(ARM_JOINTS, ptp) if p >= M["joint_travel_min"]]
    return {f"gripper_travel_ge_{M['gripper_travel_min']:g}m": _line(g, g >= M["gripper_travel_min"]),
            f"joints_moving_ge_{M['joint_travel_min']:g}rad_at_least_{M['joints_moving_min']}":
                _line({"count": len(moving), "joints": moving, "peak_to_peak_rad": dict(zip(ARM_JOINTS, ptp.tolist()))},
                      len(moving) >= M["joints_moving_min"])}


# ----------------------------------------------------------------------------- the experiment
def _short(cfg: dict, duration: float) -> dict:
    """``cfg`` for a run of ``duration`` s (the push and windows kept; the run must contain them)."""
    return dict(cfg, duration=duration)


def run(config: dict, out: Path, progress: bool = True, duration: float | None = None,
        recording: str | None = None, scheduler: str | None = None, workers: int | None = None) -> dict:
    """Run the capstone; write the runs, ``teleop.png``, the animation and ``out/metrics.json``.

    The runs go through :func:`run_and_save` (:func:`simulate_runs`): in this process, or with
    ``scheduler`` (a dask scheduler's address) or ``workers`` (a ``LocalCluster``'s processes) as
    tasks of the study runner, in two rounds: the excitation runs, then (after the fit) every other
    run at once. The saved runs and ``metrics.json`` are the same either way."""
    from admit_course.loop.simulate import SimResult
    from admit_course.robot.baxter import Baxter
    from admit_course.robot.catalogue import model_mismatch

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = with_recording(dict(config), recording)
    if duration is not None:
        cfg["duration"] = duration
    op = load_operator(cfg)
    bases = make_bases(cfg, op.ref)
    T = cfg["duration"]
    metrics: dict = {"recording": op.info, "joints": list(ARM_JOINTS), "funnel": dict(cfg["controller"]["funnel"])}

    def task(name, run, duration=T, c=cfg, ref=op.ref, **kw):
        return Task(name, c, run, ref, bases, duration, str(out), op.info["name"], **kw)

    with Baxter(arm=cfg["arm"], active=tuple(cfg["active"])) as viewer:
        urdf_model = viewer.model
        prior = catalogue(cfg, viewer)
        priors = {float(m): catalogue(cfg, viewer, mismatch=float(m)) for m in cfg["sensitivity"]["mismatch"]}
    metrics["catalogue"] = {"perturbation": dict(cfg["catalogue"]),
                            "mismatch_vs_urdf": model_mismatch(prior, urdf_model, op.ref.q[:: max(1, len(op.ref.q) // 8)])}
    # 1. the excitation runs, the fit (out of sample: other trajectories)
    exc_tasks = excitation_tasks(cfg, op, out)
    # on a shared cluster (the main job) the capstone's runs go ahead of the runs other parts queued: the
    # fit waits for the excitation, and the figures and the film (in this process) for the rest
    simulate_runs(exc_tasks, scheduler, workers, progress, "capstone excitation", priority=2)
    exc = {t.name.removeprefix("excitation_"): SimResult.load(out / t.name) for t in exc_tasks}
    ex = list(exc.values())
    fit = identify(cfg, ex, prior)
    fits = {m: identify(cfg, ex, p) for m, p in priors.items()}
    metrics["identification"] = {"excitation": list(exc), **fit.summary(),
                                 "true_payload_kg": cfg["uncertainty"]["payload_mass"]}
    models = {"urdf": urdf_model, "catalogue": prior, "identified": fit.model}
    frictions = {"urdf": None, "catalogue": None, "identified": fit.friction}
    # 2. every other run, at once: the acceptance runs, a no-contact copy of the evaluated run, what
    # each piece adds, the rho_inf sweep, the contact study, the sensitivity table
    tasks = [task(name, r, model=models[r.model], friction=frictions[r.model]) for name, r in RUNS.items()]
    tasks.append(task("evaluation_no_contact", Run(push=False), metrics=False))
    tasks += ablation_tasks(cfg, op, task, fit.model, fit.friction)
    tasks += sensitivity_tasks(cfg, task, priors, fits)
    tasks += bandwidth_tasks(cfg, task, urdf_model)
    ran = dict(zip((t.name for t in tasks), simulate_runs(tasks, scheduler, workers, progress, "capstone", priority=1)))
    metrics["runs"] = {name: ran[name] for name in RUNS}
    payload = SimResult.load(out / "payload")
    push = push_torques(urdf_model, payload, cfg)
    metrics["push"] = push
    # in- and out-of-sample: how well each model explains the torque of the excitation runs and of
    # the no-contact copy of the evaluated run
    free = SimResult.load(out / "evaluation_no_contact")
    metrics["identification"]["torque_error"] = {
        kind: {"in_sample_excitation": {name: torque_error(models[kind], frictions[kind], res)
                                        for name, res in exc.items()},
               "out_of_sample_evaluated": torque_error(models[kind], frictions[kind], free)}
        for kind in ("catalogue", "identified")}
    del exc, ex, free
    metrics["ablation"] = ablation_tables(cfg, ran, metrics, out)
    metrics["sensitivity"] = sensitivity_table(cfg, ran, push)
    metrics["bandwidth"] = bandwidth_table(cfg, ran, push)
    metrics["acceptance"] = all_lines(metrics, cfg, op, urdf_model, push)
    metrics["acceptance_all_ok"] = all(v["ok"] for v in metrics["acceptance"].values())
    metrics["acceptance_failed"] = [k for k, v in metrics["acceptance"].items() if not v["ok"]]
    metrics.update(outputs(OutputsTask(cfg, op, str(out), urdf_model), scheduler, workers))
    atomic.write_json(out / "metrics.json", metrics, default=str)
    return metrics


def all_lines(metrics: dict, cfg: dict, op: Operator, model, push: dict) -> dict:
    """Every line: per acceptance run (``nominal``, ``nominal_noisy``, ``payload``, ``payload_noisy``)
    the lines of :func:`run_lines`, the no-remedy run's estimate line reported false, and the mapping's two."""
    acc = {}
    for name, r in RUNS.items():
        lines = run_lines(metrics["runs"][name], cfg, push, r.noise)
        if name == "no_remedy":
            est = next(k for k in lines if "estimate" in k)
            acc[f"no_remedy.{est}_reported_false"] = _line(lines[est]["value"], not lines[est]["ok"])
            continue
        acc.update({f"{name}.{k}": v for k, v in lines.items()})
    acc.update(travel(op, model, cfg))
    return acc


def _row(m: dict, push: dict) -> dict:
    ix = {j: i for i, j in enumerate(ARM_JOINTS)}
    steady = [m["steady_error_pct"][ix[j]] for j in push["pushed"]]
    return {"funnel_violations": int(sum(m["funnel_violations"])), "funnel_use_max": m["funnel_use_max"],
            "tracking_max_abs_rad": max(m["tracking_max_abs_rad"]),
            "push_tracking_max_abs_rad": max(m.get("push_tracking_max_abs_rad") or [math.nan]),
            "steady_error_max_pct": max((v for v in steady if v is not None), default=None),
            "bend_max_rad": max(m["modification_push_max_rad"]) if "modification_push_max_rad" in m else None,
            "clip_steps": m["clip_steps"], "joint_stop_contacts": m["joint_stop_contacts"]["steps"]}


def held_reference(ref, t_hold: float):
    """An operator holding still: ``q_d`` = ``ref``'s pose at ``t_hold`` throughout, ``q̇_d = q̈_d = 0``."""
    from admit_course.teleop.reference import SampledReference

    q = np.asarray(ref(t_hold)[0], float)
    t = np.asarray(ref.t, float)
    zero = np.zeros((len(t), len(q)))
    return SampledReference(t, zero + q, zero, zero.copy())


def contact_names(cfg: dict) -> list[str]:
    """The contact study's conditions (:func:`contact_conditions`), by name."""
    A = cfg["ablation"]
    return [f"moving_k1x{s:g}" for s in A["contact_k1_scale"]] + (["still"] if A["contact_still"] else [])


def contact_conditions(cfg: dict, op: Operator) -> dict:
    """The contact study's conditions, by name: ``(configuration, reference)`` — the operator's motion
    with ``k1`` scaled by each of ``ablation.contact_k1_scale``, and (``contact_still``) the operator
    holding still at the pose where the contact starts."""
    A = cfg["ablation"]
    out = {}
    for name, s in zip(contact_names(cfg), A["contact_k1_scale"]):
        c = copy.deepcopy(cfg)
        c["controller"]["gains"]["k1"] = (np.asarray(c["controller"]["gains"]["k1"], float) * float(s)).tolist()
        out[name] = (c, op.ref)
    if A["contact_still"]:
        out["still"] = (cfg, held_reference(op.ref, cfg["force"]["t_start"]))
    return out


def contact_window(cfg: dict) -> tuple[float, float]:
    """The sustained contact's ``[start, end)``: from the push's start until the return window's start
    (less 0.1 s) of an ablation run."""
    return cfg["force"]["t_start"], cfg["ablation"]["duration"] - cfg["metrics"]["return_delay"] - 0.1


def ablation_tasks(cfg: dict, op: Operator, task, model, friction) -> list[Task]:
    """The rows (each piece removed in turn), the ρ∞ sweep, and the contact study: each condition of
    :func:`contact_conditions` with and without ``τ̂`` in eq. (35), with the contact and without it."""
    A = cfg["ablation"]
    T = A["duration"]
    out = [task(f"ablation_{name}", r, T, model=model, friction=friction) for name, r in ABLATION.items()
           if not (name == "proposed" and T == cfg["duration"])]
    for ctl in ("proposed", "no_transformation"):
        for rho in A["rho_inf"]:
            c = copy.deepcopy(cfg)
            c["controller"]["funnel"]["rho_inf"] = float(rho)
            out.append(task(f"sweep_{ctl}_{rho:g}", Run(controller=ctl), T, c, model=model, friction=friction))
    window = contact_window(cfg)
    for cond, (c, ref) in contact_conditions(cfg, op).items():
        for label, r in (("with", Run()), ("without", Run(tau_hat_in_control=False))):
            for touch, F in (("contact", A["contact_force"]), ("free", [0.0, 0.0, 0.0])):
                out.append(task(f"contact_{cond}_{label}_tau_hat_{touch}", r, T, c, ref, model=model, friction=friction,
                                force=make_force(cfg, F, window), cutoff=A["contact_cutoff"]))
    return out


def ablation_tables(cfg: dict, ran: dict, metrics: dict, out: Path) -> dict:
    """The rows, the smallest ρ∞ each controller holds with 0 violations, and the contact study
    (:func:`contact_study`)."""
    A = cfg["ablation"]
    push = metrics["push"]
    rows = {name: _row(metrics["runs"]["payload"] if name == "proposed" and A["duration"] == cfg["duration"]
                       else ran[f"ablation_{name}"], push) for name in ABLATION}
    sweep = {}
    for ctl in ("proposed", "no_transformation"):
        held = []
        for rho in A["rho_inf"]:
            v = int(sum(ran[f"sweep_{ctl}_{rho:g}"]["funnel_violations"]))
            sweep.setdefault(ctl, {})[f"{rho:g}"] = v
            if v == 0:
                held.append(float(rho))
        sweep[f"{ctl}_smallest_rho_inf_held"] = min(held) if held else None
    return {"rows": rows, "rho_inf_sweep": sweep, "sustained_contact": contact_study(cfg, ran, push, out)}


def contact_study(cfg: dict, ran: dict, push: dict, out: Path) -> dict:
    """Does ``τ̂`` in eq. (35) change the tracking error ``e = q − q_r`` during a sustained contact?

    Per condition and pushed joint, over the contact window: ``max |e|`` and the RMS of ``e`` with
    and without ``τ̂`` in eq. (35) and their ratios (without / with), and the part of ``e`` the
    contact causes, ``max |e − e_free|`` (``e_free``: the same run without the contact), its ratio and
    its share of ``max |e|`` without ``τ̂``. τ̂ changes
    the tracking error measurably where a pushed joint's ``max |e|`` changes by at least
    ``ablation.contact_measurable`` (a fraction)."""
    from admit_course.loop.simulate import SimResult

    A = cfg["ablation"]
    window = contact_window(cfg)
    ix = [ARM_JOINTS.index(j) for j in push["pushed"]]
    table = {}
    for cond in contact_names(cfg):
        row = {}
        for label in ("with", "without"):
            stem = f"contact_{cond}_{label}_tau_hat"
            m = ran[f"{stem}_contact"]
            res, free = SimResult.load(out / f"{stem}_contact"), SimResult.load(out / f"{stem}_free")
            w = res.window(*window)
            e, e_free = (res["q"] - res["q_r"])[w], (free["q"] - free["q_r"])[w]
            row[label] = {"max_abs_e_rad": [m["push_tracking_max_abs_rad"][i] for i in ix],
                          "rms_e_rad": [m["push_tracking_rms_rad"][i] for i in ix],
                          "contact_caused_max_abs_rad": np.abs(e - e_free).max(axis=0)[ix].tolist(),
                          "free_max_abs_e_rad": np.abs(e_free).max(axis=0)[ix].tolist(),
                          "funnel_violations": int(sum(m["funnel_violations"])), "clip_steps": m["clip_steps"]}
        w, wo = row["with"], row["without"]
        ratio = (np.asarray(wo["max_abs_e_rad"]) / np.maximum(w["max_abs_e_rad"], 1e-12)).tolist()
        row["ratio_max_abs_e_without_over_with"] = ratio
        row["ratio_rms_e_without_over_with"] = (np.asarray(wo["rms_e_rad"]) / np.maximum(w["rms_e_rad"], 1e-12)).tolist()
        row["ratio_contact_caused_without_over_with"] = (np.asarray(wo["contact_caused_max_abs_rad"]) / np.maximum(
            w["contact_caused_max_abs_rad"], 1e-12)).tolist()
        row["contact_caused_share_of_max_abs_e_without"] = (
            np.asarray(wo["contact_caused_max_abs_rad"]) / np.maximum(wo["max_abs_e_rad"], 1e-12)).tolist()
        row["tau_hat_changes_e_measurably"] = bool(max(abs(r - 1.0) for r in ratio) >= A["contact_measurable"])
        table[cond] = row
    return {"force_n": list(A["contact_force"]), "window_s": list(window), "cutoff_rad_s": A["contact_cutoff"],
            "pushed": push["pushed"], "measurable_change": A["contact_measurable"], "conditions": table,
            "measurable_on": [c for c, r in table.items() if r["tau_hat_changes_e_measurably"]]}


def sensitivity_tasks(cfg: dict, task, priors: dict, fits: dict) -> list[Task]:
    """Per catalogue mismatch the pushed run with the catalogue model alone and with the identification
    (the same excitation runs; each prior is the catalogue at that mismatch)."""
    S = cfg["sensitivity"]
    c = _short(cfg, S["duration"])
    return [task(f"sensitivity_{round(100 * mis)}pct_{label}", Run(), S["duration"], c, model=model, friction=fr)
            for mis in priors for label, model, fr in (("without", priors[mis], None),
                                                       ("with", fits[mis].model, fits[mis].friction))]


def _pushed_errors(metrics: dict, ix: list[int], pushed: list[str], prefix: str) -> dict:
    """A run's steady push-estimate error on the pushed joints (``<prefix>_steady_error_pct``, per
    joint) and the largest of them (``<prefix>_max_pct``; None where no joint has one)."""
    st = [metrics["steady_error_pct"][i] for i in ix]
    return {f"{prefix}_steady_error_pct": dict(zip(pushed, st)),
            f"{prefix}_max_pct": max((v for v in st if v is not None), default=None)}


def sensitivity_table(cfg: dict, ran: dict, push: dict) -> dict:
    """Steady push-estimate error on the pushed joints against the catalogue mismatch, with and
    without the identification."""
    S = cfg["sensitivity"]
    ix = [ARM_JOINTS.index(j) for j in push["pushed"]]
    table = []
    for mis in S["mismatch"]:
        row = {"mismatch": float(mis)}
        for label in ("without", "with"):
            row.update(_pushed_errors(ran[f"sensitivity_{round(100 * mis)}pct_{label}"], ix, push["pushed"],
                                      f"{label}_identification"))
        table.append(row)
    return {"duration_s": S["duration"], "pushed": push["pushed"], "table": table}


def bandwidth_tasks(cfg: dict, task, model) -> list[Task]:
    """The observer's bandwidth against measurement noise: the nominal runs (the plant is the model's
    URDF, so nothing but the observer's lag and the noise is left), clean and noisy, at each
    ``bandwidth.omega``."""
    B = cfg["bandwidth"]
    out = []
    for om in B["omega"]:
        c = copy.deepcopy(_short(cfg, B["duration"]))
        c["observer"]["omega"] = float(om)
        for name in ("nominal", "nominal_noisy"):
            out.append(task(f"bandwidth_{om:g}_{name}", RUNS[name], B["duration"], c, model=model))
    return out


def bandwidth_table(cfg: dict, ran: dict, push: dict) -> dict:
    """Steady push-estimate error (and 90 % rise time) on the pushed joints against the observer's
    bandwidth, clean and noisy: the lag of a contact torque that changes as the arm moves shrinks as
    ``1/ω``, the measurement noise in ``τ̂`` grows with ``ω``; ``best`` is the bandwidth whose worse
    of the two runs' largest error is smallest."""
    B = cfg["bandwidth"]
    ix = [ARM_JOINTS.index(j) for j in push["pushed"]]
    table = []
    for om in B["omega"]:
        row = {"omega_rad_s": float(om)}
        for name in ("nominal", "nominal_noisy"):
            m = ran[f"bandwidth_{om:g}_{name}"]
            row.update(_pushed_errors(m, ix, push["pushed"], name))
            row[f"{name}_rise_time_90_s"] = dict(zip(push["pushed"], (m["rise_time_90_s"][i] for i in ix)))
        table.append(row)
    worst = [max(r["nominal_max_pct"], r["nominal_noisy_max_pct"]) for r in table]
    k = int(np.argmin(worst))
    return {"duration_s": B["duration"], "pushed": push["pushed"], "table": table,
            "best": {"omega_rad_s": table[k]["omega_rad_s"], "worse_of_clean_and_noisy_max_pct": worst[k]}}


def _sampled(ref, duration: float, dt: float = 0.01):
    """``ref`` sampled on ``[0, duration]`` (for the excitation's network centres)."""
    from admit_course.teleop.reference import SampledReference

    t = np.arange(0.0, duration + 1e-9, dt)
    q, qd, qdd = (np.array(x) for x in zip(*(ref(s) for s in t)))
    return SampledReference(t, q, qd, qdd)


@dataclass(frozen=True)
class OutputsTask:
    """What :func:`write_outputs` draws: the configuration, the operator, the run folder (the
    ``payload`` run is read from it) and the rigid-body model of the plant's joints (kinematics)."""

    cfg: dict
    op: Operator
    out: str
    model: object


def outputs(task: OutputsTask, scheduler: str | None = None, workers: int | None = None) -> dict:
    """:func:`write_outputs` in this process, or with ``scheduler`` / ``workers`` as one task on
    that cluster ahead of the runs queued there (the film is the capstone's longest drawing: on a
    worker it leaves this process to the other parts' figures). The same files and dict either way."""
    if scheduler is None and workers is None:
        return write_outputs(task)
    from admit_course.loop.studies import map_runs

    return map_runs(write_outputs, [task], scheduler=scheduler, workers=workers or 2, progress=False,
                    desc="capstone film", priority=3)[0]


def write_outputs(task: OutputsTask) -> dict:
    """``teleop.png``, the animation (MP4 and GIF) and the interactive 3-D replay (``teleop_replay.html``,
    self-contained, offline) of the ``payload`` run; returns the ``animation`` and ``replay`` records."""
    from admit_course.loop.simulate import SimResult
    from admit_course.robot.baxter import Baxter
    from admit_course.teleop.animation import write_capstone_animation
    from admit_course.teleop.plots import plot_capstone
    from admit_course.teleop.replay import write_replay_html

    cfg, op, out, model = task.cfg, task.op, Path(task.out), task.model
    res = SimResult.load(out / "payload")
    fig = plot_capstone(res, op.traj, cfg["active"], funnel(cfg), dpi=60)
    atomic.save_figure(fig, out / "teleop.png")
    a = cfg["animation"]
    joint = int(np.argmax(np.abs(res["tau_ext"]).max(axis=0)))
    with Baxter(arm=cfg["arm"], active=tuple(cfg["active"])) as viewer:
        info = write_capstone_animation(out / "teleop.mp4", viewer, res, model, op.recording,
                                        gripper=f"{cfg['arm']}_gripper", push_link=cfg["force"]["link"],
                                        push_point=cfg["force"]["point"], joint=joint, operator_arm=cfg["operator_arm"],
                                        fps=a["fps"], size=(a["width"], a["height"]),
                                        gif=(out / "teleop.gif", a["gif_width"], a["gif_fps"], 5_000_000))
    return {"animation": info,
            "replay": write_replay_html(out / "teleop_replay.html", model, res, f"{cfg['arm']}_gripper", fps=a["fps"])}
