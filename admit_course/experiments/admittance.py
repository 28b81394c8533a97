"""Experiment C (§IV-C, Figs. 14–17 of [1]): sensorless admittance control on Baxter.

On the PyBullet Baxter (right arm, active ``e1``, ``w0``, horizontal posture) a desired
trajectory is tracked while a vertical force pushes on the end-effector from 6 s to 16 s of
a 20 s run. The external torque is estimated without a force sensor, from ``q``, ``q̇`` and the
applied torque only, and bends the desired trajectory through the admittance model of
eq. (19); the controller tracks the modified trajectory ``q_r``.

Each run is done twice, with the paper's Riccati-gain momentum observer (``riccati``,
:class:`~admit_course.observer.MomentumObserver`) and with the classic first-order momentum
residual (``baseline``, :class:`~admit_course.observer.MomentumResidualObserver`) closing the
loop; and the pair once more with seeded measurement noise. Writes ``fig14_modified.png`` …
``fig17_estimate.png``, ``fig17_zoom.png``, ``fig17_noisy.png``, the runs
(``<case>_<observer>.npz/.json``) and ``metrics.json``:

* ``riccati`` / ``baseline`` (noise-free) and ``noisy.riccati`` / ``noisy.baseline``, each with
  per-joint lists ``tau_ext_rms_error`` (N m), ``rise_time_90_s``, ``steady_error_pct``,
  ``modification_max_rad``, ``tracking_rms_rad``, ``no_force_max_abs_nm`` (before the force),
  and ``clip_steps``; percent and rise metrics are ``null`` for a joint whose true torque stays
  below ``metrics.min_torque`` (e1 here: a vertical force gives it no torque);
* ``acceptance``: the issue's checks, each a boolean with the value it tests.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from admit_course.admittance import MassDamperSpringAdmittance, StaticAdmittance
from admit_course.baxter import Baxter, ExternalForce
from admit_course.experiments import REPO_ROOT
from admit_course.observer import MomentumObserver, MomentumResidualObserver
from admit_course.reference import SinusoidReference
from admit_course.simulate import MeasurementNoise, simulate

NAME = "admittance"
CONFIG = "data/experiments/admittance.toml"

OBSERVERS = ("riccati", "baseline")
CONTROLLERS = ("computed_torque", "pd_gravity", "proposed")


def make_plant(cfg: dict) -> Baxter:
    return Baxter(arm=cfg.get("arm", "right"), active=tuple(cfg["active"]))


def make_reference(cfg: dict) -> SinusoidReference:
    r = cfg["reference"]
    return SinusoidReference(offset=r["offset"], amplitude=r["amplitude"], period=r["period"], phase=r["phase"])


def make_force(cfg: dict) -> ExternalForce:
    f = cfg["force"]
    return ExternalForce(force=tuple(f["force"]), t_start=f["t_start"], t_end=f["t_end"], link=f["link"],
                         point=tuple(f.get("point", (0.0, 0.0, 0.0))))


def make_observer(kind: str, cfg: dict, model, dt: float):
    """``"riccati"`` (eqs. 13–18) or ``"baseline"`` (first-order momentum residual)."""
    if kind == "riccati":
        o = cfg["observer"]
        return MomentumObserver.from_bandwidth(model, dt, o["omega"], R=o.get("R", 1.0), A_tau=o.get("A_tau", 0.0),
                                               discretization=o.get("discretization", "foh"))
    if kind == "baseline":
        b = cfg["baseline"]
        return MomentumResidualObserver(model, dt, b["K_O"], discretization=b.get("discretization", "foh"))
    raise ValueError(f"unknown observer {kind!r}; expected one of {OBSERVERS}")


def make_admittance(cfg: dict, n: int, dt: float):
    a = cfg["admittance"]
    model = a.get("model", "static")
    if model == "static":
        return StaticAdmittance(a["K_d"], dt, n=n, differentiate=a.get("differentiate", False))
    if model == "mdk":
        return MassDamperSpringAdmittance(a["M_d"], a["D_d"], a["K_d"], dt, n=n)
    raise ValueError(f"unknown admittance model {model!r}; expected 'static' or 'mdk'")


def make_controller(cfg: dict, plant: Baxter):
    """The tracking controller of ``q_r`` named by ``cfg["controller"]``."""
    kind = cfg.get("controller", "computed_torque")
    g = cfg.get("gains", {})
    if kind in ("computed_torque", "pd_gravity"):
        from admit_course.controllers.classic import ComputedTorque, PDGravity

        cls = ComputedTorque if kind == "computed_torque" else PDGravity
        return cls(plant.fast_model, kp=np.asarray(g.get("kp", 400.0)), kd=np.asarray(g.get("kd", 40.0)))
    if kind == "proposed":  # issue 5's neural controller, configured by its own experiment's TOML
        from admit_course.experiments import load_config
        from admit_course.experiments.tracking import make_controller as make_nn

        tcfg = load_config(REPO_ROOT / cfg.get("tracking_config", "data/experiments/tracking.toml"))
        return make_nn("proposed", tcfg, plant.dt)
    raise ValueError(f"unknown controller {kind!r}; expected one of {CONTROLLERS}")


def run_case(cfg: dict, observer: str, noise: bool, plant: Baxter | None = None, progress: bool = False,
             duration: float | None = None):
    """One closed-loop run; returns the :class:`~admit_course.simulate.SimResult`."""
    own = plant is None
    plant = make_plant(cfg) if own else plant
    try:
        nz = None
        if noise:
            c = cfg["noise"]
            nz = MeasurementNoise(c["q_std"], c["qd_std"], c["seed"])
        obs = make_observer(observer, cfg, plant.fast_model, plant.dt)
        adm = make_admittance(cfg, plant.n, plant.dt)
        ctl = make_controller(cfg, plant)
        duration = cfg["duration"] if duration is None else duration
        return simulate(plant, ctl, make_reference(cfg), duration, observer=obs, admittance=adm,
                        forces=[make_force(cfg)], noise=nz, q0=cfg.get("q0"), qd0=cfg.get("qd0"), progress=progress,
                        meta={"observer_kind": observer, "noisy": noise, "controller_kind": cfg.get("controller")})
    finally:
        if own:
            plant.close()


def _none_if(cond, x):
    return None if cond else float(x)


def estimate_metrics(res, cfg: dict) -> dict:
    """Metrics of one run (see the module docstring); per-joint lists, ``None`` = not defined."""
    m = cfg["metrics"]
    t, tau, hat = res.t, res["tau_ext"], res["tau_ext_hat"]
    t_on, t_off = cfg["force"]["t_start"], cfg["force"]["t_end"]
    n = tau.shape[1]
    err = hat - tau
    k_on = int(np.searchsorted(t, t_on - 1e-12))
    if k_on == 0:  # the rise is measured from the sample before the force steps on
        raise ValueError(f"force.t_start = {t_on} s must be after the first sample (t = {t[0]} s)")
    s0, s1 = m["steady_window"]
    w = res.window(s0, min(s1, t_off))
    before = res.window(0.0, t_on)
    rise, steady = [], []
    for j in range(n):
        on = slice(k_on, int(np.searchsorted(t, min(t_on + m["rise_window"], t_off) - 1e-12)))
        tj = tau[on, j]
        small = tj.size == 0 or np.abs(tj).min() < m["min_torque"]
        if small:
            rise.append(None)
        else:
            reached = (hat[on, j] - hat[k_on - 1, j]) / (tj - tau[k_on - 1, j]) >= 0.9
            rise.append(float(t[on][np.argmax(reached)] - t_on) if reached.any() else None)
        ref = np.abs(tau[w, j]).mean() if w.any() else 0.0
        steady.append(_none_if(ref < m["min_torque"], 100.0 * np.abs(err[w, j]).mean() / max(ref, 1e-300)))
    return {
        "tau_ext_rms_error": np.sqrt(np.mean(err**2, axis=0)).tolist(),
        "rise_time_90_s": rise,
        "steady_error_pct": steady,
        "modification_max_rad": np.abs(res["q_r"] - res["q_d"]).max(axis=0).tolist(),
        "tracking_rms_rad": np.sqrt(np.mean((res["q"] - res["q_r"]) ** 2, axis=0)).tolist(),
        "no_force_max_abs_nm": np.abs(hat[before]).max(axis=0).tolist(),
        "true_torque_mean_nm": tau[w].mean(axis=0).tolist() if w.any() else [None] * n,
        "clip_steps": int(res.meta["clip_steps"]),
    }


def acceptance(metrics: dict, joints) -> dict:
    """The issue's acceptance lines evaluated on the noise-free Riccati run; ``joints`` are the
    active joint names (``cfg["active"]``), which must include ``e1`` and ``w0``."""
    joints = list(joints)
    if not {"e1", "w0"} <= set(joints):
        raise ValueError(f"the acceptance lines need joints e1 and w0 among the active joints, got {joints}")
    r = metrics["riccati"]
    e1, j = joints.index("e1"), joints.index("w0")
    return {
        "rise_time_90_le_50ms": {"value": r["rise_time_90_s"][j], "ok": r["rise_time_90_s"][j] is not None and r["rise_time_90_s"][j] <= 0.05},
        "steady_error_le_2pct": {"value": r["steady_error_pct"][j], "ok": r["steady_error_pct"][j] is not None and r["steady_error_pct"][j] <= 2.0},
        "e1_modification_le_1e-3": {"value": r["modification_max_rad"][e1], "ok": r["modification_max_rad"][e1] <= 1e-3},
        "w0_modification_nonzero": {"value": r["modification_max_rad"][j], "ok": r["modification_max_rad"][j] >= 1e-2},
        "no_force_estimate_near_zero": {"value": max(r["no_force_max_abs_nm"]), "ok": max(r["no_force_max_abs_nm"]) <= 1e-2},
    }


def run(config: dict, out: Path, progress: bool = True, duration: float | None = None) -> dict:
    """Run Experiment C; write the figures, runs and ``out/metrics.json``; return the metrics."""
    from admit_course import observer_plots as op

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = dict(config)
    if duration is not None:
        cfg["duration"] = duration
    plant = make_plant(cfg)
    results: dict[str, dict] = {"clean": {}, "noisy": {}}
    try:
        for case in ("clean", "noisy"):
            for kind in OBSERVERS:
                res = run_case(cfg, kind, case == "noisy", plant=plant, progress=progress)
                res.save(out / f"{case}_{kind}")
                results[case][kind] = res
    finally:
        plant.close()
    metrics = {kind: estimate_metrics(results["clean"][kind], cfg) for kind in OBSERVERS}
    metrics["noisy"] = {kind: estimate_metrics(results["noisy"][kind], cfg) for kind in OBSERVERS}
    metrics["noise"] = dict(cfg["noise"])
    metrics["acceptance"] = acceptance(metrics, cfg["active"])
    metrics["controller"] = cfg.get("controller", "computed_torque")
    metrics["joints"] = list(cfg["active"])
    clean = results["clean"]
    figs = {
        "fig14_modified.png": op.fig_modified_trajectory(clean),
        "fig15_tracking.png": op.fig_tracking(clean),
        "fig16_tracking_error.png": op.fig_tracking_error(clean),
        "fig17_estimate.png": op.fig_torque_estimate(clean),
        "fig17_zoom.png": op.fig_estimate_zoom(clean, cfg["force"]["t_start"]),
        "fig17_noisy.png": op.fig_torque_estimate(results["noisy"], title="Estimation of the external torque, with measurement noise"),
    }
    for name, fig in figs.items():
        fig.savefig(out / name)
    with open(out / "metrics.json", "w") as fh:
        json.dump(metrics, fh, indent=2)
    return metrics
