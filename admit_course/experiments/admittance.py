"""Experiment C (§IV-C, Figs. 14–17 of [1]): the paper's whole scheme in one loop.

On the PyBullet Baxter (right arm, active ``e1``, ``w0``, horizontal posture) the desired
trajectory ``q_d`` is bent by the admittance around the external torque that the Riccati
momentum observer estimates without a force sensor, and the proposed controller
(:class:`~admit_course.control.adaptive.PrescribedPerformanceNN`, no model) tracks the
result ``q_r`` with the estimate ``τ̂_ext`` in eq. (35). A vertical force pushes on the
gripper from 6 s to 16 s of a 20 s run. The runs (each saved as ``<name>.npz`` + ``<name>.json``,
whose metadata say ``controller``, ``admittance`` and ``tau_hat_in_control``):

* ``printed``: the scheme as printed: static eq. (19), no limits on ``q_r``, ``τ̂`` unfiltered in
  eq. (35). It fails (funnel exits, saturation, ``e1`` in its stop); notebook 09 says why.
* ``static_guarded``: the static model as printed, with ``q_r`` kept inside the joint limits and
  rate bounded (:mod:`admit_course.admittance.guard`).
* ``clean_riccati`` / ``noisy_riccati``: **the proposed scheme** (mass–damper–spring eq. (19),
  the guard, ``τ̂`` low-passed into eq. (35)), without and with seeded measurement noise;
  ``clean_baseline`` / ``noisy_baseline``: the same with the classic first-order residual.
* ``computed_torque``: a labelled model-based comparison (exact nominal model).
* on an uncertain plant (the nominal model, the observer's, knows neither): ``payload_raw``,
  ``payload_tare``, ``payload_deadband`` (a 1 kg payload; the estimate raw, tared, tared and
  dead-banded); ``friction_identification`` (no push, the friction model's data),
  ``friction_tare`` and ``friction_model`` (joint friction; tared, tared + identified model).

``metrics.json`` holds per run the estimate and tracking metrics of :func:`run_metrics` and an
``acceptance`` block (:func:`experiment_lines`), each line a boolean with the value it tests.

References
----------
.. [1] C. Yang et al., "Force Sensorless Admittance Control for Teleoperation of Uncertain
   Robot Manipulator Using Neural Networks", IEEE Trans. SMC: Systems.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from admit_course import atomic
from admit_course.admittance.models import MassDamperSpringAdmittance, StaticAdmittance
from admit_course.robot.baxter import Baxter, ExternalForce, JointFriction, Payload
from admit_course.estimation.corrections import CorrectedObserver, LowPassEstimate, Tare, identify_friction
from admit_course.loop.metrics import funnel_violations
from admit_course.estimation.observer import MomentumObserver, MomentumResidualObserver
from admit_course.teleop.reference import SinusoidReference
from admit_course.admittance.guard import GuardedAdmittance, ReferenceGuard
from admit_course.loop.simulate import MeasurementNoise, simulate

NAME = "admittance"
CONFIG = "data/experiments/admittance.toml"

OBSERVERS = ("riccati", "baseline")


@dataclass(frozen=True)
class Case:
    """One run of the experiment: which pieces of the scheme, on which plant."""

    controller: str = "proposed"          # "proposed" | "computed_torque"
    observer: str = "riccati"             # "riccati" | "baseline"
    admittance: str = "mdk"               # "mdk" | "static"
    guard: str | None = "default"         # None | "default" | "static" (the static row's rate bound)
    tau_hat_in_control: bool = True
    control_filter: bool = True           # τ̂ low-passed into eq. (35) (else unfiltered)
    noise: bool = False
    push: bool = True
    payload: bool = False
    friction: bool = False
    tare: bool = False
    dead_band: bool = False
    friction_model: JointFriction | None = None


#: the runs of :func:`run`, by name
CASES = {
    "printed": Case(admittance="static", guard=None, control_filter=False),
    "static_guarded": Case(admittance="static", guard="static"),
    "clean_riccati": Case(),
    "clean_baseline": Case(observer="baseline"),
    "noisy_riccati": Case(noise=True),
    "noisy_baseline": Case(observer="baseline", noise=True),
    "computed_torque": Case(controller="computed_torque", tau_hat_in_control=False),
    "payload_raw": Case(payload=True),
    "payload_tare": Case(payload=True, tare=True),
    "payload_deadband": Case(payload=True, tare=True, dead_band=True),
    "friction_tare": Case(friction=True, tare=True),
}


# ---------------------------------------------------------------------------- builders
def make_payload(cfg: dict) -> Payload:
    u = cfg["uncertainty"]
    return Payload(u["payload_mass"], u["payload_link"], tuple(u["payload_offset"]), u["payload_inertia"])


def make_friction(cfg: dict) -> JointFriction:
    u = cfg["uncertainty"]
    return JointFriction(tuple(u["viscous"]), tuple(u["coulomb"]), u["v_s"])


def make_plant(cfg: dict, payload: bool = False, friction: bool = False, posture: dict | None = None) -> Baxter:
    return Baxter(arm=cfg.get("arm", "right"), active=tuple(cfg["active"]), posture=posture,
                  payload=make_payload(cfg) if payload else None, friction=make_friction(cfg) if friction else None)


def make_reference(cfg: dict) -> SinusoidReference:
    r = cfg["reference"]
    return SinusoidReference(offset=r["offset"], amplitude=r["amplitude"], period=r["period"], phase=r["phase"])


def make_force(cfg: dict) -> ExternalForce:
    f = cfg["force"]
    return ExternalForce(force=tuple(f["force"]), t_start=f["t_start"], t_end=f["t_end"], link=f["link"],
                         point=tuple(f.get("point", (0.0, 0.0, 0.0))))


def make_observer(kind: str, cfg: dict, model, dt: float):
    """``"riccati"`` (eqs. 13–18) or ``"baseline"`` (first-order momentum residual); ``cfg["backend"]``
    (default ``"numba"``) picks the observer's step: compiled, or the readable ``observer_step`` (``"numpy"``)."""
    backend = cfg.get("backend", "numba")
    if kind == "riccati":
        o = cfg["observer"]
        return MomentumObserver.from_bandwidth(model, dt, o["omega"], R=o.get("R", 1.0), A_tau=o.get("A_tau", 0.0),
                                               discretization=o.get("discretization", "foh"), backend=backend)
    if kind == "baseline":
        b = cfg["baseline"]
        return MomentumResidualObserver(model, dt, b["K_O"], discretization=b.get("discretization", "foh"),
                                        backend=backend)
    raise ValueError(f"unknown observer {kind!r}; expected one of {OBSERVERS}")


def make_admittance(kind: str, cfg: dict, plant: Baxter, guard: str | None):
    """Eq. (19): ``"static"`` (the printed spring) or ``"mdk"``, optionally guarded."""
    a, n, dt = cfg["admittance"], plant.n, plant.dt
    if kind == "static":
        adm = StaticAdmittance(a["K_d"], dt, n=n, differentiate=False)
    elif kind == "mdk":
        adm = MassDamperSpringAdmittance(a["M_d"], a["D_d"], a["K_d"], dt, n=n)
    else:
        raise ValueError(f"unknown admittance model {kind!r}; expected 'static' or 'mdk'")
    if guard is None:
        return adm
    g = cfg["guard"]
    speed = g["max_speed"] if guard == "default" else g["static_max_speed"]
    return GuardedAdmittance(adm, ReferenceGuard(tuple(plant.lower), tuple(plant.upper), g["margin"], speed), dt)


def make_controller(case: Case, cfg: dict, plant: Baxter, observer):
    """The tracking controller of ``q_r``; the proposed one reads ``τ̂`` through :class:`LowPassEstimate`."""
    if case.controller == "computed_torque":
        from admit_course.control.classic import ComputedTorque

        g = cfg["computed_torque"]
        return ComputedTorque(plant.fast_model, kp=np.asarray(g["kp"]), kd=np.asarray(g["kd"]))
    if case.controller != "proposed":
        raise ValueError(f"unknown controller {case.controller!r}; expected 'proposed' or 'computed_torque'")
    from admit_course.experiments.tracking import make_controller as make_nn

    hat = None
    if case.tau_hat_in_control:
        cutoff = float(cfg["control_estimate"]["cutoff"]) if case.control_filter else math.inf
        hat = LowPassEstimate(observer.tau_hat, cutoff, plant.dt, plant.n)
    ccfg = dict(cfg["controller"], active=cfg["active"])
    if "backend" in cfg:                 # the controller's step: compiled ("numba") or readable ("numpy")
        ccfg["backend"] = cfg["backend"]
    return make_nn("proposed", ccfg, plant.dt, tau_ext_hat=hat)


def controller_funnel(cfg: dict):
    from admit_course.control.performance import funnel_from

    return funnel_from(cfg["controller"])


def run_case(cfg: dict, case: Case, duration: float | None = None, reference=None, forces=None,
             q0=None, posture: dict | None = None, progress: bool = False):
    """One closed-loop run of ``case``; returns the :class:`~admit_course.loop.simulate.SimResult`.

    ``reference``, ``forces``, ``q0`` and ``posture`` replace the configuration's (the
    teleoperation experiment passes its recording's)."""
    plant = make_plant(cfg, case.payload, case.friction, posture)
    try:
        obs = make_observer(case.observer, cfg, plant.fast_model, plant.dt)
        rem = cfg["remedies"]
        if case.tare or case.dead_band or case.friction_model is not None:
            obs = CorrectedObserver(obs, plant.dt, tare=Tare(*rem["tare"]) if case.tare else None,
                                    dead_band=rem["dead_band"] if case.dead_band else None,
                                    friction=case.friction_model)
        adm = make_admittance(case.admittance, cfg, plant, case.guard)
        ctl = make_controller(case, cfg, plant, obs)
        nz = None
        if case.noise:
            c = cfg["noise"]
            nz = MeasurementNoise(c["q_std"], c["qd_std"], c["seed"])
        if forces is None:
            forces = [make_force(cfg)] if case.push else []
        duration = cfg["duration"] if duration is None else duration
        meta = {"case": {k: (v if not isinstance(v, JointFriction) else {"viscous": v.viscous, "coulomb": v.coulomb, "v_s": v.v_s})
                         for k, v in case.__dict__.items()},
                "controller_kind": case.controller, "admittance_model": case.admittance,
                "tau_hat_in_control": case.tau_hat_in_control,
                "tau_hat_control_cutoff": (cfg["control_estimate"]["cutoff"] if case.control_filter else "inf")
                if case.tau_hat_in_control else None,
                "guard": case.guard, "payload_kg": cfg["uncertainty"]["payload_mass"] if case.payload else 0.0}
        res = simulate(plant, ctl, make_reference(cfg) if reference is None else reference, duration,
                       observer=obs, admittance=adm, forces=forces, noise=nz,
                       q0=cfg.get("q0") if q0 is None else q0, qd0=cfg.get("qd0"), progress=progress, meta=meta)
        res.meta["funnel_sign"] = None if getattr(ctl, "sign", None) is None else np.asarray(ctl.sign).tolist()
        if case.payload:   # what the observer reads of the payload at rest: the weight's torque, −Jᵀ m g
            G_true = np.array([plant.true_model.G(q) for q in res["q"][:: max(1, len(res.t) // 400)]])
            G_nom = np.array([plant.model.G(q) for q in res["q"][:: max(1, len(res.t) // 400)]])
            res.meta["payload_weight_torque_nm"] = {"min": (G_true - G_nom).min(axis=0).tolist(),
                                                   "max": (G_true - G_nom).max(axis=0).tolist()}
        return res
    finally:
        plant.close()


# ---------------------------------------------------------------------------- metrics
def estimate_metrics(res, cfg: dict) -> dict:
    """Observer metrics of one run with a push: per-joint lists, ``None`` = not defined.

    ``rise_time_90_s`` (from the sample before the push steps on), ``steady_error_pct`` (mean
    |τ̂ − τ| over the steady window, in % of the mean |τ|), ``tau_ext_rms_error``,
    ``no_force_max_abs_nm`` (max |τ̂| before the push), ``true_torque_mean_nm``. ``τ̂`` is what
    the admittance received (the corrected estimate, where a remedy acts)."""
    m = cfg["metrics"]
    t, tau, hat = res.t, res["tau_ext"], res["tau_ext_hat"]
    t_on, t_off = cfg["force"]["t_start"], cfg["force"]["t_end"]
    n = tau.shape[1]
    err = hat - tau
    k_on = int(np.searchsorted(t, t_on - 1e-12))
    if k_on == 0:  # the rise is measured from the sample before the force steps on
        raise ValueError(f"force.t_start = {t_on} s must be after the first sample (t = {t[0]} s)")
    if t_on >= t[-1]:
        raise ValueError(f"force.t_start = {t_on} s is after the end of the run ({t[-1]:.3f} s)")
    s0, s1 = m["steady_window"]
    w = res.window(s0, min(s1, t_off))
    before = res.window(0.0, t_on)
    rise, steady = [], []
    for j in range(n):
        on = slice(k_on, int(np.searchsorted(t, min(t_on + m["rise_window"], t_off) - 1e-12)))
        tj = tau[on, j]
        if tj.size == 0 or np.abs(tj).min() < m["min_torque"]:
            rise.append(None)
        else:
            reached = (hat[on, j] - hat[k_on - 1, j]) / (tj - tau[k_on - 1, j]) >= 0.9
            rise.append(float(t[on][np.argmax(reached)] - t_on) if reached.any() else None)
        ref = np.abs(tau[w, j]).mean() if w.any() else 0.0
        steady.append(None if ref < m["min_torque"] else float(100.0 * np.abs(err[w, j]).mean() / ref))
    return {
        "tau_ext_rms_error": np.sqrt(np.mean(err**2, axis=0)).tolist(),
        "rise_time_90_s": rise,
        "steady_error_pct": steady,
        "no_force_max_abs_nm": np.abs(hat[before]).max(axis=0).tolist(),
        "true_torque_mean_nm": tau[w].mean(axis=0).tolist() if w.any() else [None] * n,
    }


def labelled_metrics(res, cfg: dict) -> dict:
    """:func:`run_metrics` with the labels a reader of ``metrics.json`` needs to tell the runs
    apart: the controller's and the admittance's classes, whether τ̂ enters the control law, and
    (with a payload) the payload's weight torque the observer reads."""
    m = run_metrics(res, cfg)
    m["controller_class"], m["admittance_class"] = res.meta["controller"], res.meta["admittance"]
    m["tau_hat_in_control"] = res.meta["tau_hat_in_control"]
    if "payload_weight_torque_nm" in res.meta:
        m["payload_weight_torque_nm"] = res.meta["payload_weight_torque_nm"]
    return m


def run_metrics(res, cfg: dict, t_push=None) -> dict:
    """Tracking, modification and safety metrics of one run (per-joint lists), plus the
    observer's (:func:`estimate_metrics`) when it has a push.

    ``modification_max_rad`` max |q_r − q_d| over the run; ``modification_push_max_rad`` over the
    push; ``return_max_rad`` max |q_r − q_d| from ``return_delay`` s after the push ends to the
    end of the run; ``funnel_violations`` of ``e = q − q_r`` (proposed controller: its funnel and
    latched case; ``None`` for a controller without one); ``clip_steps``; ``joint_stop_contacts``."""
    t = res.t
    mod = np.abs(res["q_r"] - res["q_d"])
    e = res["q"] - res["q_r"]
    out = {
        "modification_max_rad": mod.max(axis=0).tolist(),
        "tracking_rms_rad": np.sqrt(np.mean(e**2, axis=0)).tolist(),
        "tracking_max_abs_rad": np.abs(e).max(axis=0).tolist(),
        "clip_steps": int(res.meta["clip_steps"]),
        "joint_stop_contacts": res.meta["joint_stop_contacts"],
    }
    sign = res.meta.get("funnel_sign")
    out["funnel_violations"] = (funnel_violations(t, e, controller_funnel(cfg), sign).tolist()
                                if res.meta.get("controller_kind") == "proposed" and sign is not None else None)
    t_on, t_off = (cfg["force"]["t_start"], cfg["force"]["t_end"]) if t_push is None else t_push
    if res.meta["forces"]:
        push = res.window(t_on, t_off)
        back = t >= t_off + cfg["metrics"]["return_delay"]
        if not back.any():
            raise ValueError(f"the run ends at {t[-1]:.3f} s, before the return check starts "
                             f"({t_off} s + return_delay {cfg['metrics']['return_delay']} s)")
        out["modification_push_max_rad"] = mod[push].max(axis=0).tolist()
        out["return_max_rad"] = mod[back].max(axis=0).tolist()
        out.update(estimate_metrics(res, cfg))
    return out


def _line(value, ok: bool) -> dict:
    return {"value": value, "ok": bool(ok)}


def scheme_lines(m: dict, joints, noisy: bool) -> dict:
    """The acceptance lines of the proposed scheme on one run's metrics ``m``."""
    joints = list(joints)
    if not {"e1", "w0"} <= set(joints):
        raise ValueError(f"the acceptance lines need joints e1 and w0 among the active joints, got {joints}")
    e1, w0 = joints.index("e1"), joints.index("w0")
    tol_e1, tol_back = (5e-3, 5e-3) if noisy else (1e-3, 1e-3)
    fv = m["funnel_violations"]
    rise, steady = m["rise_time_90_s"][w0], m["steady_error_pct"][w0]
    return {
        "joint_stop_contacts_0": _line(m["joint_stop_contacts"]["steps"], m["joint_stop_contacts"]["steps"] == 0),
        "clip_steps_0": _line(m["clip_steps"], m["clip_steps"] == 0),
        "funnel_violations_0": _line(fv, fv is not None and sum(fv) == 0),
        "w0_modification_ge_0.01": _line(m["modification_push_max_rad"][w0], m["modification_push_max_rad"][w0] >= 1e-2),
        "rise_time_90_le_50ms": _line(rise, rise is not None and rise <= 0.05),
        "steady_error_le_2pct": _line(steady, steady is not None and steady <= 2.0),
        f"e1_modification_le_{tol_e1:g}": _line(m["modification_max_rad"][e1], m["modification_max_rad"][e1] <= tol_e1),
        f"w0_back_within_{tol_back:g}": _line(m["return_max_rad"][w0], m["return_max_rad"][w0] <= tol_back),
    }


def experiment_lines(metrics: dict, joints) -> dict:
    """Every acceptance line of the experiment, from the runs' metrics (see the module docstring)."""
    joints = list(joints)
    e1, w0 = joints.index("e1"), joints.index("w0")
    out = {"proposed_clean": scheme_lines(metrics["clean_riccati"], joints, noisy=False),
           "proposed_noisy": scheme_lines(metrics["noisy_riccati"], joints, noisy=True)}
    st = metrics["static_guarded"]["joint_stop_contacts"]["steps"]
    out["static_guarded"] = {"joint_stop_contacts_0": _line(st, st == 0)}
    p = metrics["payload_tare"]
    out["payload_tare"] = {
        "w0_push_estimate_steady_le_5pct": _line(p["steady_error_pct"][w0], p["steady_error_pct"][w0] is not None
                                                 and p["steady_error_pct"][w0] <= 5.0),
        "e1_modification_le_1e-3": _line(p["modification_max_rad"][e1], p["modification_max_rad"][e1] <= 1e-3),
    }
    without, with_ = metrics["friction_tare"]["modification_max_rad"][e1], metrics["friction_model"]["modification_max_rad"][e1]
    ratio = without / with_ if with_ > 0 else math.inf
    out["friction"] = {"e1_modification_ratio_ge_5": _line({"without_model": without, "with_model": with_, "ratio": ratio},
                                                           ratio >= 5.0)}
    out["all_ok"] = all(line["ok"] for block in out.values() for line in block.values())
    return out


# ---------------------------------------------------------------------------- the experiment
def identify_plant_friction(cfg: dict, progress: bool = False):
    """Fit the friction model on a no-contact run of the friction plant (tared estimate, the
    admittance's output logged but the fit on the raw estimate minus the tare's bias), with the
    smooth-sign scale of ``[remedies]``: the plant's own friction (``[uncertainty]``) is read by
    nothing but the plant."""
    rem = cfg["remedies"]
    res = run_case(cfg, Case(friction=True, push=False, tare=True, tau_hat_in_control=False),
                   duration=rem["identification_duration"], progress=progress)
    keep = res.t >= rem["tare"][1]
    fit = identify_friction(res["qd_meas"][keep], res["tau_ext_hat_raw"][keep], rem["v_s"],
                            min_speed=rem["min_speed"])
    return res, fit


def _run_task(task: dict):
    """One run of :func:`run` (a module-level function, so a dask task can carry it): the case
    ``task["case"]`` of ``task["config"]``, or with ``case = None`` the friction identification
    (:func:`identify_plant_friction`, its run and fit)."""
    if task["case"] is None:
        return identify_plant_friction(task["config"], progress=task["progress"])
    return run_case(task["config"], task["case"], progress=task["progress"])


def run(config: dict, out: Path, progress: bool = True, duration: float | None = None,
        scheduler: str | None = None) -> dict:
    """Run Experiment C; write the figures, runs and ``out/metrics.json``; return the metrics.

    The runs go one after the other in this process, or with ``scheduler`` (a dask scheduler's
    address) as tasks on its cluster (:func:`admit_course.loop.studies.run_all`): the friction
    identification and every case of :data:`CASES` at once, then the run with the identified
    friction model (ahead of other runs waiting on a shared cluster: the experiment waits for it).
    Both give the same runs, bit for bit."""
    from admit_course.estimation import plots as op
    from admit_course.loop.studies import run_all

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = dict(config)
    if duration is not None:
        cfg["duration"] = duration
    each = progress and scheduler is None          # a progress bar per run only when they run here
    first = [{"config": cfg, "case": None, "progress": each}]     # the identification first: a run waits for it
    first += [{"config": cfg, "case": case, "progress": each} for case in CASES.values()]
    done = run_all(_run_task, first, scheduler=scheduler, progress=progress and not each, desc="experiment C")
    (ident, fit), results = done[0], dict(zip(CASES, done[1:]))
    results["friction_identification"] = ident
    results["friction_model"] = run_all(_run_task, [{"config": cfg, "progress": each,
                                                      "case": replace(CASES["friction_tare"], friction_model=fit.friction)}],
                                        scheduler=scheduler, priority=1)[0]   # ahead of runs queued meanwhile
    metrics = {}
    for name, res in results.items():
        res.save(out / name)
        metrics[name] = labelled_metrics(res, cfg)
    metrics["friction_fit"] = {"true": {"viscous": list(cfg["uncertainty"]["viscous"]), "coulomb": list(cfg["uncertainty"]["coulomb"])},
                               "identified": {"viscous": list(fit.friction.viscous), "coulomb": list(fit.friction.coulomb),
                                              "bias": list(fit.bias), "rms_residual": list(fit.rms_residual),
                                              "samples": fit.samples}}
    metrics["noise"] = dict(cfg["noise"])
    metrics["joints"] = list(cfg["active"])
    metrics["acceptance"] = experiment_lines(metrics, cfg["active"])
    clean = {"riccati": results["clean_riccati"], "baseline": results["clean_baseline"]}
    figs = {
        "fig14_modified.png": op.fig_modified_trajectory(clean),
        "fig15_tracking.png": op.fig_tracking(clean),
        "fig16_tracking_error.png": op.fig_tracking_error(clean),
        "fig17_estimate.png": op.fig_torque_estimate(clean),
        "fig17_zoom.png": op.fig_estimate_zoom(clean, cfg["force"]["t_start"]),
        "fig17_noisy.png": op.fig_torque_estimate({"riccati": results["noisy_riccati"], "baseline": results["noisy_baseline"]},
                                                  title="Estimation of the external torque, with measurement noise"),
        "printed_scheme.png": op.fig_modified_trajectory({"riccati": results["printed"]}),
    }
    for name, fig in figs.items():
        atomic.save_figure(fig, out / name)
    atomic.write_json(out / "metrics.json", metrics)
    return metrics
