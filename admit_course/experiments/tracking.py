"""Experiment B (§IV-B, Figs. 10–13 of [1]): tracking with the neural adaptive controllers.

Runs, on the PyBullet Baxter (right arm, active ``e1``, ``w0``), the same desired trajectory
with three controllers, none of which is given a model:

* ``proposed``: :class:`~admit_course.control.adaptive.PrescribedPerformanceNN`;
* ``no_transformation``: :class:`~admit_course.control.adaptive.AdaptiveNN` (same
  networks and gains, no funnel);
* ``pid``: :class:`~admit_course.control.pid.IndependentJointPID` (model-free; the paper's
  [48], [49] are not available);

each in three scenarios (:data:`SCENARIOS`): the ``nominal`` plant, the plant with an unknown
``payload`` at the gripper, and a ``stress`` scenario, an operator's push at the gripper while the
arm tracks (configuration section ``[stress]``), in which the funnel matters: the controller
without the transformation leaves it, the proposed one stays inside. Run ``"<controller>"``
is the nominal one, ``"<controller>_payload"`` and ``"<controller>_stress"`` the others.

Writes ``fig10_tracking.png`` … ``fig13_torques.png``, the payload's and the stress scenario's
error figures, every run as ``runs/<run>.npz`` + ``runs/<run>.json``
(:meth:`~admit_course.loop.simulate.SimResult.save`, with the configuration it ran with, so that
:func:`metrics_of` recomputes every metric from the file alone) and ``metrics.json``: per run the
metrics of :mod:`admit_course.loop.metrics` (funnel violations and the bound left by, the classic
overshoot, settling time, the steady ripple, RMS, max |τ|, clipped steps, the weights' norm, growth
and bound), the paper's reported values and the acceptance lines (:func:`acceptance`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from admit_course import atomic
from admit_course.robot.baxter import Baxter, ExternalForce, Payload
from admit_course.control import law
from admit_course.control.adaptive import AdaptiveNN, NNGains, PrescribedPerformanceNN, default_bases
from admit_course.control.pid import IndependentJointPID
from admit_course.experiments import REPO_ROOT
from admit_course.loop.metrics import overshoot_pct, tracking_metrics
from admit_course.control.performance import Funnel, funnel_from
from admit_course.teleop.reference import SinusoidReference
from admit_course.loop.simulate import MeasurementNoise, SimResult, simulate

NAME = "tracking"
CONFIG = "data/experiments/tracking.toml"

CONTROLLERS = ("proposed", "no_transformation", "pid")
#: the plant and what acts on it: as modelled, with the unknown payload, with the operator's push
SCENARIOS = ("nominal", "payload", "stress")

#: §IV-B of the paper, as reported (for the comparison table). [49]'s overshoot and settling time
#: are the comparison row of the acceptance line on the overshoot.
PAPER = {
    "proposed": {"overshoot": "none (Fig. 11)", "funnel_violations": "none"},
    "ref48": {"funnel_violations": "violates the bounds; larger steady errors"},
    "ref49": {"overshoot_pct": [8.7, 10.9], "settling_time_s": [2.2, 1.47]},
}

#: the acceptance lines of :func:`acceptance`, judged on every run
ACCEPTANCE_LINES = ("zero_funnel_violations", "overshoot_below_ref49", "steady_max_abs_error_within_rho_inf",
                    "weights_bounded", "torques_within_effort_limits")
#: the runs that must meet every line (the proposed controller in each scenario)
REQUIRED_RUNS = tuple("proposed" if s == "nominal" else f"proposed_{s}" for s in SCENARIOS)


def run_name(kind: str, scenario: str = "nominal") -> str:
    """``"proposed"``, ``"proposed_payload"``, ``"pid_stress"`` …"""
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; expected one of {SCENARIOS}")
    return kind if scenario == "nominal" else f"{kind}_{scenario}"


class ShiftedReference:
    """``q_d(t) + offset``: a reference moved by a constant (derivatives unchanged)."""

    def __init__(self, ref, offset):
        self.ref, self.offset = ref, np.asarray(offset, float)

    def __call__(self, t):
        q, qd, qdd = self.ref(t)
        return q + self.offset, qd, qdd

    def sample(self, t):
        """Whole grid ``t`` (N,) at once (the runner pre-samples references that offer this)."""
        if hasattr(self.ref, "sample"):
            q, qd, qdd = self.ref.sample(t)
        else:
            q, qd, qdd = (np.array(a) for a in zip(*(self.ref(tk) for tk in np.asarray(t, float))))
        return np.asarray(q) + self.offset, np.asarray(qd), np.asarray(qdd)


def make_reference(cfg: dict):
    """The desired trajectory and a dict saying which one it is.

    ``kind = "teleop"``: the teleoperation front end on a shipped recording
    (:func:`admit_course.teleop.pipeline.teleop_reference`), shifted by a constant so that it starts at
    ``start`` (the paper's q(0) = [0, 0.1] rad and ρ0 = 0.2 rad require |e(0)| < 0.2 rad; the
    recording starts elsewhere). A missing recording or a front-end error stops the run with its
    message: there is no fallback. ``kind = "sinusoid"``: ``offset + amplitude sin(2πt/period + phase)``.
    """
    from admit_course.teleop.pipeline import teleop_reference

    r = cfg["reference"]
    info = {"kind": r.get("kind", "sinusoid")}
    if info["kind"] == "teleop":
        path = REPO_ROOT / r["recording"]
        if not path.is_file():
            raise FileNotFoundError(f"reference.recording: no such file {path}")
        ref, report = teleop_reference(path, cfg.get("arm", "right"), tuple(cfg["active"]), r.get("rate", 1000.0))
        q0 = ref(0.0)[0]
        offset = np.asarray(r["start"], float) - q0
        info.update(recording=str(r["recording"]), recording_start_rad=q0.tolist(), shift_rad=offset.tolist(),
                    frames=report.get("frames"), recording_end_s=float(ref.t[-1]))
        return ShiftedReference(ref, offset), info
    ref = SinusoidReference(offset=r["offset"], amplitude=r["amplitude"], period=r["period"], phase=r["phase"])
    return ref, info


def make_controller(kind: str, cfg: dict, dt: float, tau_ext_hat=None):
    """One of :data:`CONTROLLERS` from the configuration.

    ``tau_ext_hat``: optional zero-argument callable giving the current external-torque estimate
    for eq. (35) (e.g. ``observer.tau_hat``); the NN controllers use 0 without it.
    ``cfg["backend"]`` (default ``"numba"``): the NN controllers' step, compiled or the readable
    :mod:`admit_course.control.law` (``"numpy"``).
    """
    n = len(cfg["active"])
    if kind == "pid":
        p = cfg["pid"]
        return IndependentJointPID(p["kp"], p["ki"], p["kd"], dt=dt, n=n, integral_limit=p["integral_limit"])
    nw, g = cfg["network"], cfg["gains"]
    bM, bC, bG = default_bases(nw["q_low"], nw["q_high"], nw["qd_max"], nw["nodes_q"], nw["nodes_qd"], nw["width_scale"])
    gains = NNGains(nw["theta_M"], nw["theta_C"], nw["theta_G"], nw["gamma_M"], nw["gamma_C"], nw["gamma_G"])
    backend = cfg.get("backend", "numba")
    if kind == "proposed":
        return PrescribedPerformanceNN(g["k1"], g["k2"], bM, bC, bG, funnel_from(cfg), gains, dt=dt, n=n,
                                       tau_ext_hat=tau_ext_hat, backend=backend)
    if kind == "no_transformation":
        return AdaptiveNN(g["k1"], g["k2"], bM, bC, bG, gains, dt=dt, n=n, tau_ext_hat=tau_ext_hat, backend=backend)
    raise ValueError(f"unknown controller {kind!r}; expected one of {CONTROLLERS}")


def make_plant(cfg: dict, payload: bool = False, payload_mass: float | None = None) -> Baxter:
    """Baxter with the configured arm and joints; ``payload``: with the unknown payload of
    ``[uncertainty]`` (``payload_mass`` replaces its mass, kg; 0 means none)."""
    pl = None
    if payload:
        u = cfg["uncertainty"]
        mass = u["payload_mass"] if payload_mass is None else float(payload_mass)
        if mass > 0:
            pl = Payload(mass, u["payload_link"], tuple(u["payload_offset"]), u.get("payload_inertia", 1e-4))
    return Baxter(arm=cfg.get("arm", "right"), active=tuple(cfg["active"]), payload=pl)


def check_stress(cfg: dict, duration: float | None = None) -> None:
    """The push of ``[stress]`` must start inside the run (after t = 0, before ``duration``) and
    end after it starts; with the configuration's own duration (``duration=None``) it must also end
    by the end of the run. A clear :class:`ValueError` naming the key otherwise. (A shorter run,
    ``duration``, may stop while the push still acts.)"""
    s = cfg["stress"]
    T = cfg["duration"] if duration is None else duration
    t0, t1 = float(s["t_start"]), float(s["t_end"])
    if not 0.0 < t0 < T:
        raise ValueError(f"stress.t_start = {t0:g} s lies outside the run (0, {T:g}) s: the push must start "
                         f"after t = 0 and before the run ends (duration = {T:g} s)")
    if not (t0 < t1 and (duration is not None or t1 <= T)):
        raise ValueError(f"stress.t_end = {t1:g} s must be after stress.t_start = {t0:g} s and at most the run's "
                         f"end (duration = {T:g} s)")


def make_stress(cfg: dict, duration: float | None = None) -> list:
    """The stress scenario's forces: the operator's push of ``[stress]`` (checked by :func:`check_stress`)."""
    check_stress(cfg, duration)
    s = cfg["stress"]
    return [ExternalForce(tuple(s["force"]), t_start=float(s["t_start"]), t_end=float(s["t_end"]), link=s["link"],
                          point=tuple(s.get("point", (0.0, 0.0, 0.0))))]


def run_duration(cfg: dict, info: dict, duration: float | None = None) -> float:
    """The run's length: ``duration`` or the configuration's, cut at a recording's last frame
    (after it a recording is held, with a velocity jump to 0)."""
    T = duration or cfg["duration"]
    if "recording_end_s" in info and cfg["reference"].get("stop_at_end", True):
        T = min(T, info["recording_end_s"])
    return T


def run_one(kind: str, cfg: dict, payload: bool = False, duration: float | None = None, progress: bool = False,
            scenario: str | None = None, payload_mass: float | None = None, observer: dict | None = None,
            noise: MeasurementNoise | None = None, q0=None):
    """Simulate one controller; returns ``(SimResult, controller, plant)`` (plant closed).

    ``scenario`` (:data:`SCENARIOS`, default ``"payload"`` if ``payload`` else ``"nominal"``);
    ``payload_mass`` (kg) replaces the configured payload's mass; ``observer``: a dict
    ``{"omega": rad/s, "discretization": ..., "cutoff": rad/s}`` to feed eq. (35)'s τ̂_ext from the
    Riccati momentum observer (on the nominal model) instead of 0, through a first-order low-pass of
    that cut-off (:class:`~admit_course.estimation.corrections.LowPassEstimate`; none without ``cutoff``); ``noise`` on the measurement; ``q0`` replaces
    the configuration's start. The result's ``meta["config"]`` is the configuration it ran with
    and ``meta["scenario"]`` the scenario, so that :func:`metrics_of` needs nothing else.
    """
    scenario = scenario or ("payload" if payload else "nominal")
    run_name(kind, scenario)                        # checks the scenario's name
    plant = make_plant(cfg, scenario == "payload", payload_mass)
    try:
        ref, info = make_reference(cfg)
        T = run_duration(cfg, info, duration)
        forces = make_stress(cfg, T) if scenario == "stress" else []
        obs, hat = None, None
        if observer is not None:
            from admit_course.estimation.observer import MomentumObserver

            obs = MomentumObserver.from_bandwidth(plant.fast_model, plant.dt, observer["omega"],
                                                  discretization=observer.get("discretization", "euler"),
                                                  backend=cfg.get("backend", "numba"))
            hat = obs.tau_hat
            if np.isfinite(observer.get("cutoff", np.inf)):
                from admit_course.estimation.corrections import LowPassEstimate

                hat = LowPassEstimate(obs.tau_hat, observer["cutoff"], plant.dt, plant.n,
                                      backend=cfg.get("backend", "numba"))
        ctrl = make_controller(kind, cfg, plant.dt, tau_ext_hat=hat)
        q_start = cfg["q0"] if q0 is None else list(np.asarray(q0, float))
        res = simulate(plant, ctrl, ref, T, q0=q_start, qd0=cfg["qd0"], forces=forces, observer=obs, noise=noise,
                       progress=progress,
                       meta={"reference": info, "controller_kind": kind, "payload": scenario == "payload",
                             "scenario": scenario, "config": cfg, "q0_run": list(map(float, q_start)),
                             "payload_kg": (cfg["uncertainty"]["payload_mass"] if payload_mass is None else
                                            float(payload_mass)) if scenario == "payload" else 0.0,
                             "tau_hat_from_observer": observer is not None})
        res.meta["effort"] = plant.effort.tolist()
        return res, ctrl, plant
    finally:
        plant.close()


def _norms(basis, Z, chunk: int = 2000) -> np.ndarray:
    """``‖s(z_k)‖`` for each row of ``Z`` (N, m), in chunks (the feature matrix of a long run is large)."""
    return np.concatenate([np.linalg.norm(basis(Z[i:i + chunk]), axis=1) for i in range(0, len(Z), chunk)])


def weight_bound(res, cfg: dict) -> list | None:
    """The σ-modification's bound on the weight norm of each joint, from the run's own signals.

    Each column j of each network X ∈ {M, C, G} follows the discretised eq. (40),
    ``Ŵ_j ← (1 − dtΘ_jγ_X) Ŵ_j − dtΘ_j z_X e_{v,j}``; with ``0 < dtΘγ ≤ 1`` the triangle
    inequality gives ``‖Ŵ_j‖ ≤ (1 − a)‖Ŵ_j‖ + a ‖z_X‖|e_{v,j}|/γ_X`` (a = dtΘγ), so from
    Ŵ(0) = 0 ``‖Ŵ_{X,j}(t)‖ ≤ sup_{s ≤ t} ‖z_X(s)‖ |e_{v,j}(s)| / γ_X`` — the leak γ bounds what the
    regressor ``z_X`` (``v̇^d ⊗ s_M``, ``v^d ⊗ s_C``, ``s_G``) times the velocity error can pile up.
    Returns ``B_j = (Σ_X B_{X,j}²)^{1/2}`` per joint (the bound of the logged ``weight_norm``), or
    ``None`` for a controller without weights. ``‖z_M‖ = ‖v̇^d‖ ‖s_M‖`` with v̇^d recomputed from the
    measured signals by :mod:`admit_course.control.law` (the controller does not log it).

    It holds for any run of the law as implemented (so a run above it would be a wrong law); it
    grows as 1/γ, so it says nothing once the leak is (nearly) off — which is why the acceptance
    line on the weights also asks that the norm has stopped growing (:func:`acceptance`).
    """
    if "e_v" not in res or "weight_norm" not in res:
        return None
    nw, g = cfg["network"], cfg["gains"]
    n = len(cfg["active"])
    bM, bC, bG = default_bases(nw["q_low"], nw["q_high"], nw["qd_max"], nw["nodes_q"], nw["nodes_qd"], nw["width_scale"])
    k1 = np.broadcast_to(np.asarray(g["k1"], float), (n,))
    q, qd = res["q_meas"], res["qd_meas"]
    e, edot, qdd_r = q - res["q_r"], qd - res["qd_r"], res["qdd_r"]
    if "rho" in res:                                                   # the proposed controller: eqs. (26)–(33)
        f = funnel_from(cfg)
        a = (f.rho0 - f.rho_inf) * np.exp(-f.p * res.t)[:, None]
        rho, rho_dot, rho_ddot = a + f.rho_inf, -f.p * a, f.p * f.p * a
        sign = f.signs(e[0])
        x, _ = law.normalised_error(e, rho, f.sigma, sign, 1e-3)
        eta, Pd = law.transformed_error(x, f.sigma, sign)
        vdot = law.desired_acceleration(e, edot, qdd_r, eta, Pd, rho, rho_dot, rho_ddot, k1)
    else:
        vdot = law.plain_desired_acceleration(edot, qdd_r, k1)
    ev = np.abs(res["e_v"])
    zM = np.linalg.norm(vdot, axis=1) * _norms(bM, q)
    zC = np.linalg.norm(res["v_d"], axis=1) * _norms(bC, np.c_[q, qd])
    zG = _norms(bG, q)
    B = [(z[:, None] * ev).max(axis=0) / nw[f"gamma_{k}"] for z, k in ((zM, "M"), (zC, "C"), (zG, "G"))]
    return np.sqrt(sum(b ** 2 for b in B)).tolist()


def metrics_of(res, cfg: dict | None = None) -> dict:
    """The metrics of one run (:func:`~admit_course.loop.metrics.tracking_metrics` and the
    run's clipped steps, effort limits, funnel exits and weight bound). ``cfg``: the configuration
    the run used; default the one stored with it (``res.meta["config"]``, e.g. a saved run)."""
    cfg = res.meta["config"] if cfg is None else cfg
    e = res["q"] - res["q_r"]
    wn = res["weight_norm"] if "weight_norm" in res else None
    m = tracking_metrics(res.t, e, funnel_from(cfg), tau=res["tau"], weight_norm=wn,
                         t_steady=min(cfg["t_steady"], res.t[-1]), band=cfg["settling_band"])
    m["clip_steps"] = int(res.meta["clip_steps"])
    m["effort_nm"] = res.meta["effort"]
    if "outside" in res:
        m["funnel_exit_steps"] = int(np.any(res["outside"] > 0, axis=1).sum())
    m["weight_bound"] = weight_bound(res, cfg)
    if res.meta.get("scenario") == "stress":
        # the tracking transient, before the push: what [49]'s overshoot is compared with (the push
        # itself deflects the error past zero by design; overshoot_pct counts that too)
        before = res.t < cfg["stress"]["t_start"]
        m["overshoot_before_stress_pct"] = [None if not np.isfinite(v) else float(v)
                                            for v in overshoot_pct(res.t[before], e[before])]
    return m


def _simulate_task(task: dict):
    """One run of :func:`simulate_all` as a dask task (a module-level function: picklable)."""
    return run_one(task["kind"], task["config"], scenario=task["scenario"], duration=task["duration"])[0]


def simulate_all(config: dict, progress: bool = False, duration: float | None = None,
                 scenarios=SCENARIOS, workers: int | None = None, scheduler: str | None = None) -> dict:
    """All runs of Experiment B: run name (:func:`run_name`) → SimResult, for every controller in
    every scenario of ``scenarios``; one after the other, or as tasks on the dask cluster of
    ``scheduler`` (an address), or on a new ``LocalCluster`` of ``workers`` processes
    (:func:`admit_course.loop.studies.map_runs`). Each gives the same runs, bit for bit."""
    pairs = [(kind, s) for s in scenarios for kind in CONTROLLERS]
    if workers is None and scheduler is None:
        return {run_name(k, s): run_one(k, config, scenario=s, duration=duration, progress=progress)[0]
                for k, s in pairs}
    from admit_course.loop.studies import map_runs

    res = map_runs(_simulate_task, [{"kind": k, "config": config, "scenario": s, "duration": duration}
                                    for k, s in pairs], scheduler=scheduler, workers=workers or 2, progress=progress,
                   desc="experiment B")
    return {run_name(k, s): r for (k, s), r in zip(pairs, res)}


def figures(results: dict, config: dict) -> dict:
    """Figs. 10–13, the payload's and the stress scenario's errors, by file name."""
    from admit_course.control import plots as tp

    funnel = funnel_from(config)
    main = {k: results[k] for k in CONTROLLERS}
    effort = results["proposed"].meta["effort"]
    figs = {
        "fig10_tracking.png": tp.fig_tracking(main),
        "fig11_errors.png": tp.fig_errors(main, funnel),
        "fig12_weights.png": tp.fig_weights({k: results[k] for k in ("proposed", "no_transformation")
                                             + (("proposed_payload",) if "proposed_payload" in results else ())}),
        "fig13_torques.png": tp.fig_torques(main, effort),
    }
    for s in SCENARIOS[1:]:
        runs = {k: results[run_name(k, s)] for k in CONTROLLERS if run_name(k, s) in results}
        if runs:
            figs[f"fig_{s}_errors.png"] = tp.fig_errors(runs, funnel, zoom=0.08)
    return figs


def acceptance(metrics: dict, config: dict) -> dict:
    """The acceptance lines (:data:`ACCEPTANCE_LINES`), evaluated on every run of ``metrics``
    (``True``/``False``; ``None`` where a line does not apply: the PID has no weights).

    * ``zero_funnel_violations``: no sample on or outside the prescribed bounds, on any joint.
    * ``overshoot_below_ref49``: the overshoot (:func:`~admit_course.loop.metrics.overshoot_pct`,
      the classic one, whole run) below the paper's [49] on each joint (8.7 % on ``e1``,
      10.9 % on ``w0``); an undefined one (e(0) = 0) is not a pass. In the stress scenario it is
      judged before the push (``overshoot_before_stress_pct``): [49]'s number is a tracking
      transient's, and the push deflects the error past zero by design (``overshoot_pct`` still
      reports that deflection).
    * ``steady_max_abs_error_within_rho_inf``: the steady ripple (``t >= t_steady``) within ρ∞.
    * ``weights_bounded``: the weight norm of each joint grows by at most
      ``acceptance.max_weight_growth`` (a fraction of its value) over the last quarter of the run
      — a law whose weights still drift fails — and stays below the σ-modification's bound
      (:func:`weight_bound`).
    * ``torques_within_effort_limits``: no step clipped by the plant and max |τ| within the effort.
    """
    rho_inf = config["funnel"]["rho_inf"]
    ref49 = PAPER["ref49"]["overshoot_pct"]
    growth = config["acceptance"]["max_weight_growth"]
    out = {}
    for run, m in metrics.items():
        if not isinstance(m, dict) or "funnel_violations" not in m:
            continue
        overshoot = "overshoot_before_stress_pct" if "overshoot_before_stress_pct" in m else "overshoot_pct"
        weights = None
        if m.get("max_weight_norm") is not None:
            weights = (all(gr is not None and gr <= growth for gr in m["weight_growth_last_quarter"])
                       and m["weight_bound"] is not None
                       and all(w <= b for w, b in zip(m["max_weight_norm"], m["weight_bound"])))
        out[run] = {
            "zero_funnel_violations": all(v == 0 for v in m["funnel_violations"]),
            "overshoot_below_ref49": all(o is not None and o < r for o, r in zip(m[overshoot], ref49)),
            "steady_max_abs_error_within_rho_inf": all(v <= rho_inf for v in m["steady_max_abs_error_rad"]),
            "weights_bounded": weights,
            "torques_within_effort_limits": m["clip_steps"] == 0
            and all(t <= e for t, e in zip(m["max_abs_torque_nm"], m["effort_nm"])),
        }
    return out


def all_metrics(results: dict, config: dict) -> dict:
    """``metrics.json`` content: per run, plus the reference used, the paper's values and the acceptance lines."""
    metrics = {kind: metrics_of(res, config) for kind, res in results.items()}
    first = next(iter(results.values()))
    metrics["reference"] = first.meta["reference"]
    metrics["duration_s"] = float(first.meta["duration"])
    metrics["funnel_near"] = funnel_from(config).near
    metrics["paper"] = PAPER
    metrics["acceptance"] = acceptance(metrics, config)
    metrics["required_runs"] = [r for r in REQUIRED_RUNS if r in results]
    return metrics


def save_runs(results: dict, out: Path) -> dict:
    """Every run as ``out/runs/<run>.npz`` + ``.json``; returns run → stem (relative to ``out``)."""
    stems = {}
    for name, res in results.items():
        res.save(Path(out) / "runs" / name)
        stems[name] = f"runs/{name}"
    return stems


def load_runs(out: Path) -> dict:
    """The runs :func:`save_runs` wrote in ``out`` (run → SimResult)."""
    folder = Path(out) / "runs"
    if not folder.is_dir():
        raise FileNotFoundError(f"no saved runs in {folder}")
    return {p.stem: SimResult.load(p.with_suffix("")) for p in sorted(folder.glob("*.npz"))}


def run(config: dict, out: Path, progress: bool = True, duration: float | None = None,
        backend: str | None = None, scheduler: str | None = None) -> dict:
    """Run Experiment B; write the figures, the runs and ``out/metrics.json``; return the metrics.

    ``duration`` (s) replaces the configuration's — a short run for a check: the stress scenario
    is run only if its push lies inside it (``metrics["left_out"]`` says otherwise; with the
    configuration's own duration a push outside the run is an error, :func:`check_stress`).
    ``backend`` (``"numba"`` or ``"numpy"``) replaces ``config["backend"]`` (:func:`make_controller`).
    ``scheduler`` (a dask scheduler's address): the runs are tasks on its cluster
    (:func:`simulate_all`), the same runs as one after the other in this process.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if backend is not None:
        config = dict(config, backend=backend)
    scenarios, left_out = list(SCENARIOS), {}
    if duration is None:
        check_stress(config)
    else:
        try:
            check_stress(config, duration)
        except ValueError as exc:
            scenarios.remove("stress")
            left_out["stress"] = f"a short run ({duration:g} s) does not reach the push: {exc}"
    results = simulate_all(config, progress=progress, duration=duration, scenarios=scenarios, scheduler=scheduler)
    metrics = all_metrics(results, config)
    if left_out:
        metrics["left_out"] = left_out
    metrics["runs"] = save_runs(results, out)
    for name, fig in figures(results, config).items():
        atomic.save_figure(fig, out / name)
    atomic.write_json(out / "metrics.json", metrics)
    return metrics
