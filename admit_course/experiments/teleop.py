"""The capstone: teleoperation from a real Kinect v2 recording, end to end, on an uncertain Baxter.

A real recording (``data/kinect/``) → the geometry-vector angles of the operator's arm (eqs. 1–3)
→ Baxter targets ``q_d`` for ``e1`` and ``w0`` (the paper's two joints; the others held at the
paper's posture) → a push on the gripper during the recording → the Riccati momentum observer on
the URDF's nominal model (eqs. 13–18) → the admittance (eq. 19) → the proposed controller
(:class:`~admit_course.control.adaptive.PrescribedPerformanceNN`, no model) with the
estimate in eq. (35) → a Baxter carrying an unknown payload. The pieces and their settings are
Experiment C's (:mod:`admit_course.experiments.admittance`); the robot starts on the operator's
first pose (``e(0) = 0``).

Runs (``<name>.npz`` + ``.json``): ``payload`` and ``payload_noisy`` (the capstone: the unknown
payload, its weight tared over a no-contact window before the push; without and with seeded
measurement noise), and ``nominal`` / ``nominal_noisy`` (the same loop on the plant the model
describes). Writes ``teleop.png`` (the operator's angles, ``q_d``, ``q_r``, ``q`` with the funnel,
``τ̂`` against the truth), the animation ``teleop.gif`` (Baxter beside the operator's skeleton)
and ``metrics.json`` with Experiment C's acceptance lines of the proposed scheme for each run.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from admit_course import atomic
from admit_course.experiments import REPO_ROOT
from admit_course.experiments import admittance as expC

NAME = "teleop"
CONFIG = "data/experiments/teleop.toml"

#: the runs, by name: (case of Experiment C, the acceptance lines' noise tolerances)
RUNS = {
    "payload": replace(expC.CASES["payload_tare"]),
    "payload_noisy": replace(expC.CASES["payload_tare"], noise=True),
    "nominal": replace(expC.CASES["clean_riccati"]),
    "nominal_noisy": replace(expC.CASES["noisy_riccati"]),
}


def load_operator(cfg: dict):
    """The recording, the front end's trajectory and the reference of the active joints.

    Raises ``ValueError`` if the recording ends before ``duration`` or the push lies outside it."""
    from admit_course.teleop.reference import SampledReference
    from admit_course.teleop.skeleton import load_recording
    from admit_course.teleop.pipeline import teleop_trajectory

    r = cfg["recording"]
    path = Path(r["path"])
    path = path if path.is_absolute() else REPO_ROOT / path
    if not path.is_file():
        raise FileNotFoundError(f"recording.path: no such file {path}")
    rec = load_recording(path)
    traj = teleop_trajectory(rec, cfg["arm"], r["rate"])
    end = float(traj.t[-1])
    if cfg["duration"] > end:
        raise ValueError(f"duration = {cfg['duration']} s is longer than the recording {path.name} ({end:.3f} s)")
    f = cfg["force"]
    if not (0.0 < f["t_start"] < f["t_end"] <= cfg["duration"]):
        raise ValueError(f"force window [{f['t_start']}, {f['t_end']}) s must lie inside the run (0, {cfg['duration']}] s")
    q, qd, qdd = traj.columns(cfg["active"])
    return rec, traj, SampledReference(traj.t, q, qd, qdd)


def run(config: dict, out: Path, progress: bool = True, duration: float | None = None) -> dict:
    """Run the capstone; write the runs, ``teleop.png``, the animation and ``out/metrics.json``."""
    from admit_course.teleop.animation import write_teleop_animation
    from admit_course.robot.baxter import Baxter
    from admit_course.teleop.plots import plot_capstone

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = dict(config)
    if duration is not None:
        cfg["duration"] = duration
    rec, traj, ref = load_operator(cfg)
    q0 = ref(0.0)[0]
    results = {name: expC.run_case(cfg, case, reference=ref, q0=q0, progress=progress) for name, case in RUNS.items()}
    metrics = {}
    for name, res in results.items():
        res.meta["recording"] = str(cfg["recording"]["path"])
        res.save(out / name)
        m = expC.labelled_metrics(res, cfg)
        m["acceptance"] = expC.scheme_acceptance(m, cfg["active"], noisy=RUNS[name].noise)
        m["acceptance_all_ok"] = all(line["ok"] for line in m["acceptance"].values())
        metrics[name] = m
    metrics["recording"] = {"path": str(cfg["recording"]["path"]), "frames": len(rec), "duration_s": float(traj.t[-1]),
                            "arm": cfg["arm"], "q_d_range_rad": {"min": ref.q.min(axis=0).tolist(), "max": ref.q.max(axis=0).tolist()}}
    metrics["joints"] = list(cfg["active"])
    fig = plot_capstone(results["payload"], traj, cfg["active"], expC.controller_funnel(cfg))
    atomic.save_figure(fig, out / "teleop.png")
    a = cfg["animation"]
    with Baxter(arm=cfg["arm"], active=tuple(cfg["active"])) as viewer:
        res = results["payload"]
        metrics["animation"] = write_teleop_animation(out / a["file"], viewer, res.t, res["q"], skeleton=rec,
                                                      fps=a["fps"], size=(a["width"], a["height"]), arm=cfg["arm"])
    metrics["animation"]["path"] = str(metrics["animation"]["path"])
    atomic.write_json(out / "metrics.json", metrics, default=str)
    return metrics
