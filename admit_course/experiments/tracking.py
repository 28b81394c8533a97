"""Experiment B (§IV-B, Figs. 10–13 of [1]): tracking with the neural adaptive controllers.

Runs, on the PyBullet Baxter (right arm, active ``e1``, ``w0``), the same desired trajectory
with three controllers, none of which is given a model:

* ``proposed``: :class:`~admit_course.control.adaptive.PrescribedPerformanceNN`;
* ``no_transformation``: :class:`~admit_course.control.adaptive.AdaptiveNN` (same
  networks and gains, no funnel);
* ``pd``: :class:`~admit_course.control.pid.IndependentJointPID` (model-free; the paper's
  [48], [49] are not available);

and the proposed controller once more on a plant with an unknown payload
(``proposed_payload``). Writes ``fig10_tracking.png`` … ``fig13_torques.png`` and
``metrics.json`` (per controller: funnel violations, overshoot — transient and strict, see
:mod:`admit_course.loop.metrics` — settling time, steady max |e|, RMS, max |τ|, final weight norm,
each per joint, plus the paper's reported values and the acceptance lines of issue 5).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from admit_course.robot.baxter import Baxter, Payload
from admit_course.control.adaptive import AdaptiveNN, NNGains, PrescribedPerformanceNN, default_bases
from admit_course.control.pid import IndependentJointPID
from admit_course.experiments import REPO_ROOT
from admit_course.loop.metrics import tracking_metrics
from admit_course.control.performance import Funnel
from admit_course.teleop.reference import SinusoidReference
from admit_course.loop.simulate import simulate

NAME = "tracking"
CONFIG = "data/experiments/tracking.toml"

CONTROLLERS = ("proposed", "no_transformation", "pd")

#: §IV-B of the paper, as reported (for the comparison table). The paper's "no overshoot" for the
#: proposed controller is read from its Fig. 11: the transient overshoot (our ``overshoot_pct``).
PAPER = {
    "proposed": {"overshoot_pct": [0.0, 0.0], "overshoot": "none (transient, Fig. 11)", "funnel_violations": "none"},
    "ref48": {"funnel_violations": "violates the bounds; larger steady errors"},
    "ref49": {"overshoot_pct": [8.7, 10.9], "settling_time_s": [2.2, 1.47]},
}


def funnel_from(cfg: dict) -> Funnel:
    f = cfg["funnel"]
    return Funnel(f["rho0"], f["rho_inf"], f["p"], f["sigma"], f.get("near", "initial"))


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
    """The desired trajectory and a dict saying which one it is (honest about fallbacks).

    ``kind = "teleop"``: the teleoperation front end on a shipped recording
    (:func:`admit_course.teleop.pipeline.teleop_reference`), shifted by a constant so that it starts at
    ``start`` (the paper's q(0) = [0, 0.1] rad and ρ0 = 0.2 rad require |e(0)| < 0.2 rad; the
    recording starts elsewhere). If the front end or the recording is missing, the sinusoid is
    used and ``info["fallback_from"]`` says so.
    """
    r = cfg["reference"]
    info = {"kind": r.get("kind", "sinusoid")}
    if info["kind"] == "teleop":
        try:
            from admit_course.teleop.pipeline import teleop_reference  # issue 3's front end

            path = REPO_ROOT / r["recording"]
            if not path.is_file():
                raise FileNotFoundError(f"recording not found: {path}")
            ref, report = teleop_reference(path, cfg.get("arm", "right"), tuple(cfg["active"]), r.get("rate", 1000.0))
            q0 = ref(0.0)[0]
            offset = np.asarray(r["start"], float) - q0
            info.update(recording=str(r["recording"]), recording_start_rad=q0.tolist(), shift_rad=offset.tolist(),
                        frames=report.get("frames"), recording_end_s=float(ref.t[-1]))
            return ShiftedReference(ref, offset), info
        except Exception as exc:  # noqa: BLE001 - documented fallback
            info = {"kind": "sinusoid", "fallback_from": "teleop", "reason": f"{type(exc).__name__}: {exc}"}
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
    if kind == "pd":
        p = cfg["pd"]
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


def make_plant(cfg: dict, payload: bool = False) -> Baxter:
    pl = None
    if payload:
        u = cfg["uncertainty"]
        pl = Payload(u["payload_mass"], u["payload_link"], tuple(u["payload_offset"]), u.get("payload_inertia", 1e-4))
    return Baxter(arm=cfg.get("arm", "right"), active=tuple(cfg["active"]), payload=pl)


def run_one(kind: str, cfg: dict, payload: bool = False, duration: float | None = None, progress: bool = False):
    """Simulate one controller; returns ``(SimResult, controller, plant)`` (plant closed)."""
    plant = make_plant(cfg, payload)
    try:
        ref, info = make_reference(cfg)
        ctrl = make_controller(kind, cfg, plant.dt)
        T = duration or cfg["duration"]
        if "recording_end_s" in info and cfg["reference"].get("stop_at_end", True):
            # after its last frame a recording is held with a velocity jump to 0: stop there
            T = min(T, info["recording_end_s"])
        res = simulate(plant, ctrl, ref, T, q0=cfg["q0"], qd0=cfg["qd0"],
                       progress=progress, meta={"reference": info, "controller_kind": kind, "payload": payload})
        res.meta["effort"] = plant.effort.tolist()
        return res, ctrl, plant
    finally:
        plant.close()


def metrics_of(res, cfg: dict) -> dict:
    e = res["q"] - res["q_r"]
    wn = res["weight_norm"] if "weight_norm" in res else None
    m = tracking_metrics(res.t, e, funnel_from(cfg), tau=res["tau"], weight_norm=wn,
                         t_steady=min(cfg["t_steady"], res.t[-1]), band=cfg["settling_band"])
    m["clip_steps"] = int(res.meta["clip_steps"])
    m["effort_nm"] = res.meta["effort"]
    if "outside" in res:
        m["funnel_exit_steps"] = int(np.any(res["outside"] > 0, axis=1).sum())
    return m


def simulate_all(config: dict, progress: bool = False, duration: float | None = None) -> dict:
    """All runs of Experiment B: ``{"proposed", "no_transformation", "pd", "proposed_payload"}``
    → SimResult."""
    results = {kind: run_one(kind, config, duration=duration, progress=progress)[0] for kind in CONTROLLERS}
    results["proposed_payload"] = run_one("proposed", config, payload=True, duration=duration, progress=progress)[0]
    return results


def figures(results: dict, config: dict) -> dict:
    """Figs. 10–13 (and the payload run's errors) by file name."""
    from admit_course.control import plots as tp

    funnel = funnel_from(config)
    main = {k: results[k] for k in CONTROLLERS}
    effort = results["proposed"].meta["effort"]
    return {
        "fig10_tracking.png": tp.fig_tracking(main),
        "fig11_errors.png": tp.fig_errors(main, funnel),
        "fig12_weights.png": tp.fig_weights({"proposed": results["proposed"],
                                             "no_transformation": results["no_transformation"],
                                             "proposed + payload": results["proposed_payload"]}),
        "fig13_torques.png": tp.fig_torques(main, effort),
        "fig_payload_errors.png": tp.fig_errors({"proposed + payload": results["proposed_payload"]}, funnel),
    }


#: the acceptance lines of issue 5 evaluated by :func:`acceptance` (per run)
ISSUE_LINES = ("zero_funnel_violations", "steady_max_abs_error_within_rho_inf", "no_overshoot",
               "torques_within_effort_limits", "weights_bounded")
#: reported next to them, not an acceptance line
EXTRA_FLAGS = ("no_overshoot_strict",)


def acceptance(metrics: dict, config: dict) -> dict:
    """The issue's acceptance lines (:data:`ISSUE_LINES`) and :data:`EXTRA_FLAGS`, evaluated, per run.

    ``no_overshoot`` is the issue's line "no overshoot": the *transient* overshoot
    (``overshoot_pct``, up to the ±5 % settling time) exactly 0 % on every joint. An undefined
    overshoot (``None``: e(0) = 0) is not a pass.

    ``no_overshoot_strict`` (the whole-run overshoot exactly 0 %) is reported as well and is
    expected to be **false**: once settled, an error tracking a moving reference keeps a
    zero-mean ripple that crosses zero again and again (``e1``, with no gravity to bias it, does so
    dozens of times in every run, even with ideal frozen weights), so with σ = 5 and ρ∞ = 0.03 a
    strict 0 % over 20 s is not attainable; it is ripple inside the band, not an overshoot of the
    transient (see :mod:`admit_course.loop.metrics`).
    """
    rho_inf = config["funnel"]["rho_inf"]

    def zero(values):
        return all(v is not None and v == 0.0 for v in values)

    out = {}
    for run in ("proposed", "proposed_payload"):
        m = metrics[run]
        out[run] = {
            "zero_funnel_violations": all(v == 0 for v in m["funnel_violations"]),
            "steady_max_abs_error_within_rho_inf": all(v <= rho_inf for v in m["steady_max_abs_error_rad"]),
            "no_overshoot": zero(m["overshoot_pct"]),
            "torques_within_effort_limits": m["clip_steps"] == 0
            and all(t <= e for t, e in zip(m["max_abs_torque_nm"], m["effort_nm"])),
            "weights_bounded": m["final_weight_norm"] is not None and all(np.isfinite(m["final_weight_norm"])),
            "no_overshoot_strict": zero(m["overshoot_strict_pct"]),
        }
    return out


def all_metrics(results: dict, config: dict) -> dict:
    """``metrics.json`` content: per run, plus the reference used and the paper's values."""
    metrics = {kind: metrics_of(res, config) for kind, res in results.items()}
    metrics["reference"] = results["proposed"].meta["reference"]
    metrics["duration_s"] = float(results["proposed"].meta["duration"])
    metrics["funnel_near"] = funnel_from(config).near
    metrics["paper"] = PAPER
    metrics["acceptance"] = acceptance(metrics, config)
    return metrics


def run(config: dict, out: Path, progress: bool = True, duration: float | None = None,
        backend: str | None = None) -> dict:
    """Run Experiment B; write the figures and ``out/metrics.json``; return the metrics.

    ``duration`` (s) replaces the configuration's; ``backend`` (``"numba"`` or ``"numpy"``)
    replaces ``config["backend"]`` (:func:`make_controller`).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if backend is not None:
        config = dict(config, backend=backend)
    results = simulate_all(config, progress=progress, duration=duration)
    metrics = all_metrics(results, config)
    for name, fig in figures(results, config).items():
        fig.savefig(out / name)
    with open(out / "metrics.json", "w") as fh:
        json.dump(metrics, fh, indent=2)
    return metrics
