"""An open benchmark of sensorless external-torque observers on Baxter: shared scenarios, shared metrics.

``python -m admit_course experiment observers --out DIR [--scheduler ADDRESS]``

The observers (:data:`OBSERVERS`), each behind the runner's observer protocol (``reset(q, q̇)``,
``update(q, q̇, τ) -> τ̂``) and each built on the *nominal* model the URDF gives
(``Baxter.fast_model``; the catalogue model where the scenario says so), never on the plant:

* ``riccati`` — the paper's state observer with the Riccati gain, eqs. (13)–(18)
  (:class:`~admit_course.estimation.observer.MomentumObserver`);
* ``residual`` — De Luca and Mattone's first-order momentum residual (the classic baseline);
* ``second_order`` — the second-order momentum residual (:mod:`admit_course.estimation.second_order`);
* ``kalman`` — Wahrburg et al.'s Kalman filter with the torque a random-walk state
  (:mod:`admit_course.estimation.kalman`);
* ``dob`` — Ohnishi's disturbance observer (:mod:`admit_course.estimation.disturbance`);
* ``super_twisting`` — a generalized super-twisting sliding-mode observer
  (:mod:`admit_course.estimation.sliding_mode`).

Tuning, the same rule for all: one bandwidth ``ω`` (``tuning.omega``, rad/s). The residual's gain
and the DOB's Q-filter cut-off are ``ω``; the second-order observer has a double pole at ``−ω``;
the Riccati observer, the Kalman filter's steady state and the super-twisting observer's linear
part are the Butterworth filter of natural frequency ``ω`` (``Q_τ / R = ω⁴``). The Kalman
filter's initial torque variance and the sliding terms' rate bound ``L`` are stated beside it.

Scenarios (:data:`SCENARIOS`): each is one closed-loop run of the plant held (or moved) by
PD + gravity on the nominal model, with the push of ``[push]`` on the gripper; the run is
simulated once, without an observer in the loop, and every observer is run over the same
logged measurements and torques exactly as the runner would run it. The true external torque
is read only to score. Runs are dask.distributed tasks (a ``LocalCluster`` of ``workers``
processes, or ``--scheduler``), saved as ``runs/<scenario>.npz`` + ``.json`` with every
observer's estimate (``tau_hat__<observer>``).

Metrics (:mod:`admit_course.estimation.scores`): RMS error over the run, 90 % rise time and
steady error of a step push, the smallest push detected at a 1 % per-sample false-alarm rate
(threshold from one no-contact run, the false-alarm rate measured on another), and the cost of
one step (µs, compiled and readable). Writes ``leaderboard.md``, ``leaderboard.csv``,
``observers.csv``, one ``fig_<scenario>.png`` per scenario and ``metrics.json``.
"""
from __future__ import annotations

import csv
import io
import math
import time
from pathlib import Path

import numpy as np

from admit_course import atomic

NAME = "observers"
CONFIG = "data/experiments/observers.toml"

#: the observers, by name: their label in the tables
OBSERVERS = {
    "riccati": "Riccati momentum observer, eqs. (13)-(18)",
    "residual": "momentum residual (De Luca & Mattone 2005)",
    "second_order": "second-order momentum residual (Haddadin et al. 2017)",
    "kalman": "Kalman filter, torque as random walk (Wahrburg et al. 2018)",
    "dob": "disturbance observer (Ohnishi 1996)",
    "super_twisting": "generalized super-twisting observer (Moreno & Osorio 2012)",
}
#: observers with a compiled step (``backend="numba"``) beside their readable one
COMPILED = ("riccati", "residual", "second_order")

#: the scenarios, by name: what each changes from the held arm and the step push at 1 kHz
SCENARIOS = {
    "step": "a step push, arm held, exact model",
    "ramp": "the push ramps up, then holds",
    "sinusoid": "a contact pressing and releasing, F (1 - cos 2 pi f t) / 2 (f: contact.frequency)",
    "moving_1khz": "a step push while the arm moves (sinusoidal reference), 1 kHz loop",
    "moving_200hz": "the same at a 200 Hz loop",
    "payload": "an unknown payload at the gripper (plant only), step push",
    "friction": "joint friction (plant only), arm moving, step push",
    "mismatch": "the catalogue model (perturbed masses, COMs, inertias) as the observers' model, arm moving, step push",
    "noise_low": "step push, measurement noise (low level)",
    "noise_high": "step push, measurement noise (high level)",
}
#: scenarios whose push is a step (rise time and steady error apply)
STEP_SCENARIOS = ("step", "moving_1khz", "moving_200hz", "payload", "friction", "mismatch", "noise_low", "noise_high")


class ObserverOutputError(ValueError):
    """An observer returned something that is not a finite (n,) estimate; names observer, scenario, step."""


def select(names, valid, what: str) -> list[str]:
    """``names`` checked against ``valid`` (a list, in the given order), or a ``ValueError`` naming
    the unknown ones and the valid names."""
    names = list(names)
    bad = [x for x in names if x not in valid]
    if bad:
        raise ValueError(f"unknown {what} {', '.join(repr(b) for b in bad)}; valid {what}s: {', '.join(valid)}")
    if len(set(names)) != len(names):
        raise ValueError(f"{what}s listed twice: {names}")
    if not names:
        raise ValueError(f"no {what} selected; valid {what}s: {', '.join(valid)}")
    return names


# ------------------------------------------------------------------------------ observers
def make_observer(name: str, model, dt: float, tuning: dict, backend: str = "numba"):
    """The observer ``name`` on ``model`` at step ``dt`` with the common tuning (module docstring).
    ``backend`` picks the compiled or readable step of the observers that have both."""
    from admit_course.estimation.disturbance import DisturbanceObserver
    from admit_course.estimation.kalman import MomentumKalmanFilter
    from admit_course.estimation.observer import MomentumObserver, MomentumResidualObserver
    from admit_course.estimation.second_order import SecondOrderMomentumObserver
    from admit_course.estimation.sliding_mode import SuperTwistingObserver

    select([name], OBSERVERS, "observer")
    w = tuning["omega"]
    if name == "riccati":        # Q_τ = ω⁴ R: Butterworth at ω
        return MomentumObserver.from_bandwidth(model, dt, w, discretization="euler", backend=backend)
    if name == "residual":       # K_O = ω
        return MomentumResidualObserver(model, dt, w, discretization="euler", backend=backend)
    if name == "second_order":   # double pole at −ω
        return SecondOrderMomentumObserver(model, dt, w, zeta=1.0, discretization="euler", backend=backend)
    if name == "kalman":         # q_τ = ω⁴ r_c: steady state = the sampled Riccati observer
        return MomentumKalmanFilter(model, dt, w, P0_tau=tuning["kalman_P0_tau"])
    if name == "dob":            # Q-filter g / (s + g), g = ω
        return DisturbanceObserver(model, dt, w)
    return SuperTwistingObserver(model, dt, w, L=tuning["super_twisting_L"])   # linear part Butterworth at ω


def estimate(observer, q, qd, tau_applied, *, name: str, scenario: str, dt: float) -> np.ndarray:
    """Run ``observer`` over logged samples as the runner does (row 0 the reset, row k from
    ``tau_applied[k − 1]``); every estimate must be a finite (n,) vector, else
    :class:`ObserverOutputError` naming the observer, the scenario and the step."""
    N, n = q.shape
    out = np.zeros((N, n))
    observer.reset(q[0], qd[0])
    for k in range(1, N):
        tau_hat = observer.update(q[k], qd[k], tau_applied[k - 1])
        shape = np.shape(tau_hat)
        if shape != (n,):
            raise ObserverOutputError(f"observer {name!r} returned an estimate of shape {shape}, expected ({n},), "
                                      f"on scenario {scenario!r} at step {k} (t = {k * dt:.3f} s)")
        tau_hat = np.asarray(tau_hat, dtype=float)
        if not np.all(np.isfinite(tau_hat)):
            raise ObserverOutputError(f"observer {name!r} returned a non-finite estimate {tau_hat} on scenario "
                                      f"{scenario!r} at step {k} (t = {k * dt:.3f} s)")
        out[k] = tau_hat
    return out


# ------------------------------------------------------------------------------ scenarios
def scenario_spec(name: str, cfg: dict) -> dict:
    """Plain data describing one run: its step, forces, plant uncertainty, noise, reference, model."""
    select([name], SCENARIOS, "scenario")
    push, c = cfg["push"], cfg["contact"]
    spec = {"scenario": name, "dt": 1e-3, "duration": cfg["duration"], "profile": "step", "moving": False,
            "payload": False, "friction": False, "noise": None, "model": "nominal", "magnitude": 1.0}
    if name == "ramp":
        spec["profile"] = "ramp"
    elif name == "sinusoid":
        spec["profile"] = "sinusoid"
    elif name in ("moving_1khz", "moving_200hz", "friction", "mismatch"):
        spec["moving"] = True
    if name == "moving_200hz":
        spec["dt"] = 5e-3
    if name == "payload":
        spec["payload"] = True
    if name == "friction":
        spec["friction"] = True
    if name == "mismatch":
        spec["model"] = "catalogue"
        spec["perturbation"] = dict(cfg["mismatch"])
    if name in ("noise_low", "noise_high"):
        level = name.split("_")[1]
        n = cfg["noise"]
        spec["noise"] = {"q_std": n[f"{level}_q_std"], "qd_std": n[f"{level}_qd_std"], "seed": n["seed"]}
    spec["push"] = {"force": list(push["force"]), "t_start": push["t_start"], "link": push["link"],
                    "ramp_time": c["ramp_time"], "frequency": c["frequency"], "piece": c["piece"]}
    return spec


def detection_specs(cfg: dict) -> list[dict]:
    """The detection runs: two no-contact runs (threshold, false-alarm check) and the push sweep,
    all with the arm held and the measurement noise of ``detection.noise``."""
    d, n = cfg["detection"], cfg["noise"]
    level = d["noise"]
    base = scenario_spec("step", cfg)
    out = []
    for role, seed, mag in ([("calibration", d["seeds"][0], 0.0), ("validation", d["seeds"][1], 0.0)]
                            + [(f"push_{m:g}N", d["seeds"][2] + i, m) for i, m in enumerate(d["magnitudes"])]):
        s = dict(base, scenario=f"detect_{role}", magnitude=mag, duration=d["duration"],
                 noise={"q_std": n[f"{level}_q_std"], "qd_std": n[f"{level}_qd_std"], "seed": int(seed)})
        out.append(s)
    return out


def _unit_direction(force) -> np.ndarray:
    f = np.asarray(force, float)
    return f / np.linalg.norm(f)


def forces_of(spec: dict) -> list:
    """The push of ``spec`` as :class:`~admit_course.robot.baxter.ExternalForce` pieces: a step, or a
    ramp / oscillating contact held constant over pieces of ``piece`` seconds (the true torque is
    the plant's, piece by piece)."""
    from admit_course.robot.baxter import ExternalForce

    p = spec["push"]
    F = np.asarray(p["force"], float)
    if spec["scenario"].startswith("detect_"):                    # the sweep's magnitudes are in N
        F = _unit_direction(p["force"]) * spec["magnitude"]
    if not np.any(F):
        return []
    t0, T = p["t_start"], spec["duration"]
    if spec["profile"] == "step":
        return [ExternalForce(tuple(F), t0, math.inf, p["link"])]
    piece = max(p["piece"], spec["dt"])
    edges = np.arange(t0, T + 1e-12, piece)
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        mid = 0.5 * (a + b) - t0
        if spec["profile"] == "ramp":
            scale = min(mid / p["ramp_time"], 1.0)
        else:   # pressing contact: 0 → F → 0 at the contact's frequency
            scale = 0.5 * (1.0 - math.cos(2.0 * math.pi * p["frequency"] * mid))
        out.append(ExternalForce(tuple(F * scale), float(a), float(b), p["link"]))
    return out


def observer_model(spec: dict, plant):
    """The model the observers are given: the URDF's nominal one (compiled), or, in the mismatch
    scenario, the catalogue model (:mod:`admit_course.robot.catalogue`: the URDF's link masses,
    centres and inertias perturbed, seeded; built from the URDF and the plant's joint names and
    posture only). Never the plant's own ``true_model``."""
    if spec["model"] == "nominal":
        return plant.fast_model
    from admit_course.robot.catalogue import Perturbation, catalogue_model_for
    from admit_course.robot.dynamics_symbolic import compile_dynamics

    model = catalogue_model_for(plant, Perturbation.from_config(spec["perturbation"]))
    return compile_dynamics(model) if model.n <= 3 else model    # as Baxter.fast_model


def run_scenario(task: dict):
    """One scenario (a dask task): simulate the closed loop once, then every observer over its
    log; returns the :class:`~admit_course.loop.simulate.SimResult` with ``tau_hat__<observer>``."""
    from admit_course.control.classic import PDGravity
    from admit_course.loop.simulate import MeasurementNoise, simulate
    from admit_course.robot.baxter import Baxter, JointFriction, Payload
    from admit_course.teleop.reference import SinusoidReference

    cfg, spec = task["config"], task["spec"]
    u, ctl, mv = cfg["uncertainty"], cfg["controller"], cfg["motion"]
    plant = Baxter(arm=cfg["arm"], active=tuple(cfg["active"]), dt=spec["dt"],
                   payload=Payload(u["payload_mass"], u["payload_link"], tuple(u["payload_offset"])) if spec["payload"] else None,
                   friction=JointFriction(tuple(u["viscous"]), tuple(u["coulomb"]), u["v_s"]) if spec["friction"] else None)
    try:
        n = plant.n
        q0 = plant.q.copy()
        # q_d = q0 + a (1 − cos(2π t / T)) / 2: from rest at q0, towards larger angles (e1's stop is below)
        amp = np.broadcast_to(np.asarray(mv["amplitude"], float), (n,)) if spec["moving"] else np.zeros(n)
        period = np.broadcast_to(np.asarray(mv["period"], float), (n,))
        ref = SinusoidReference(offset=q0 + amp / 2, amplitude=amp / 2, period=period, phase=np.full(n, -np.pi / 2))
        controller = PDGravity(plant.fast_model, kp=np.asarray(ctl["kp"]), kd=np.asarray(ctl["kd"]))
        noise = None if spec["noise"] is None else MeasurementNoise(**spec["noise"])
        res = simulate(plant, controller, ref, spec["duration"], forces=forces_of(spec), noise=noise,
                       q0=q0, qd0=np.zeros(n), meta={"scenario": spec["scenario"], "spec": spec})
        model = observer_model(spec, plant)
        for name in task["observers"]:
            obs = make_observer(name, model, spec["dt"], cfg["tuning"], backend="numba")
            res.signals[f"tau_hat__{name}"] = estimate(obs, res["q_meas"], res["qd_meas"], res["tau_applied"],
                                                       name=name, scenario=spec["scenario"], dt=spec["dt"])
        res.meta.update({"observers": list(task["observers"]), "tuning": cfg["tuning"],
                         "metrics_settings": cfg["metrics"], "detection_settings": cfg["detection"],
                         "observer_model": "URDF nominal (Baxter.fast_model)" if spec["model"] == "nominal"
                         else f"catalogue model (robot.catalogue, {spec['perturbation']})"})
        if spec["model"] != "nominal":          # how far the observers' model lies from the plant's, over the run
            from admit_course.robot.catalogue import Perturbation, catalogue_model_for, model_mismatch

            readable = catalogue_model_for(plant, Perturbation.from_config(spec["perturbation"]))
            res.meta["model_mismatch"] = model_mismatch(readable, plant.true_model, res["q"][:: max(1, len(res.t) // 20)])
        return res
    finally:
        plant.close()


# ------------------------------------------------------------------------------ metrics
def scenario_rows(res, cfg: dict | None = None) -> list[dict]:
    """The leaderboard rows of one saved scenario run: one per observer (its metrics per joint).
    The metrics' settings are ``cfg["metrics"]``, or, without ``cfg``, the ones the run was saved with."""
    m = cfg["metrics"] if cfg is not None else res.meta["metrics_settings"]
    spec = res.meta["spec"]
    t, tau = res.t, res["tau_ext"]
    T = spec["duration"]
    steady = (T - m["steady_time"], T)
    joints = res.meta["active"]
    from admit_course.estimation.scores import rise_time, rms_error, steady_error

    rows = []
    for name in res.meta["observers"]:
        th = res[f"tau_hat__{name}"]
        row = {"scenario": spec["scenario"], "observer": name}
        rms = rms_error(t, th, tau)
        row["rms_nm"] = float(np.sqrt(np.mean(np.square(rms))))
        for j, jn in enumerate(joints):
            row[f"rms_{jn}_nm"] = rms[j]
        step = spec["scenario"] in STEP_SCENARIOS
        rise = rise_time(t, th, tau, spec["push"]["t_start"], m["min_torque"]) if step else [None] * len(joints)
        st = steady_error(t, th, tau, steady, m["min_torque"]) if step else [None] * len(joints)
        for j, jn in enumerate(joints):
            row[f"rise_{jn}_ms"] = None if rise[j] is None else 1e3 * rise[j]
            row[f"steady_{jn}_pct"] = st[j]
        rows.append(row)
    ric = next((r for r in rows if r["observer"] == "riccati"), None)
    for r in rows:
        r["rms_vs_riccati_pct"] = None if ric is None or ric["rms_nm"] == 0 else 100.0 * (r["rms_nm"] / ric["rms_nm"] - 1.0)
        worst = [r[f"steady_{jn}_pct"] for jn in joints if r[f"steady_{jn}_pct"] is not None]
        r["steady_max_pct"] = max(worst) if worst else None
        if ric is not None and r["steady_max_pct"] is not None and ric["steady_max_pct"] is not None:
            r["steady_vs_riccati_points"] = r["steady_max_pct"] - ric["steady_max_pct"]
        else:
            r["steady_vs_riccati_points"] = None
    return rows


def detection_rows(runs: dict, cfg: dict | None = None) -> dict:
    """Per observer: the threshold (calibration run), the false-alarm rate on the validation run,
    the detection probability of each push of the sweep and the smallest push detected. The
    settings are ``cfg["detection"]``, or, without ``cfg``, the ones the runs were saved with."""
    from admit_course.estimation.scores import alarm_rate, detection_threshold, smallest_detected

    cal, val = runs["detect_calibration"], runs["detect_validation"]
    d = cfg["detection"] if cfg is not None else cal.meta["detection_settings"]
    pushes = [(s, runs[s]) for s in runs if s.startswith("detect_push_")]
    out = {}
    for name in cal.meta["observers"]:
        key = f"tau_hat__{name}"
        h = detection_threshold(cal.t, cal[key], d["false_alarm"], d["settle"])
        far = alarm_rate(val.t, val[key], h, d["settle"])
        mags, probs = [], []
        for _, r in pushes:
            t0 = r.meta["spec"]["push"]["t_start"] + d["window_delay"]
            mags.append(r.meta["spec"]["magnitude"])
            probs.append(alarm_rate(r.t, r[key], h, t0))
        out[name] = {"threshold_nm": h, "false_alarm_validation": far, "magnitudes_n": mags,
                     "detection_probability": probs,
                     "smallest_detected_n": smallest_detected(mags, probs, d["required_probability"])}
    return out


def cost_per_step(name: str, model, dt: float, tuning: dict, res, backend: str, repeats: int = 3) -> float:
    """µs per ``update`` of observer ``name`` over the logged run ``res`` (best of ``repeats``)."""
    q, qd, tau = res["q_meas"], res["qd_meas"], res["tau_applied"]
    rows = [(q[k].copy(), qd[k].copy(), tau[k - 1].copy()) for k in range(1, q.shape[0])]
    best = math.inf
    for i in range(repeats + 1):          # the first pass loads the compiled code: not timed
        obs = make_observer(name, model, dt, tuning, backend=backend)
        obs.reset(q[0], qd[0])
        if i == 0:
            for a, b, c in rows[:50]:
                obs.update(a, b, c)
            continue
        t0 = time.perf_counter()
        for a, b, c in rows:
            obs.update(a, b, c)
        best = min(best, (time.perf_counter() - t0) / len(rows))
    return 1e6 * best


# ------------------------------------------------------------------------------ outputs
def _fmt(v, spec: str = ".3g") -> str:
    return "—" if v is None else format(v, spec)


def leaderboard_markdown(rows: list[dict], per_observer: dict, joints, acceptance: dict, tuning: dict | None = None) -> str:
    """The leaderboard as Markdown: per scenario, each observer's metrics, and against Riccati."""
    out = io.StringIO()
    out.write("# Observer benchmark on Baxter\n\n")
    if tuning is not None:
        out.write(f"Observers (each on the URDF's nominal model; the catalogue model in 'mismatch'), one bandwidth "
                  f"ω = {tuning['omega']:g} rad/s for all: " + "; ".join(f"{k}: {v}" for k, v in OBSERVERS.items())
                  + f". Kalman filter's initial torque variance {tuning['kalman_P0_tau']:g} (N m)², super-twisting "
                  f"rate bound L = {tuning['super_twisting_L']:g} N m/s.\n\n")
    out.write("Per scenario: RMS error over the run (both joints, N m), 90 % rise time (ms) and steady error (%) "
              "of each joint, and how the RMS error compares with the Riccati observer's (+ worse, − better; "
              "steady error: difference in percentage points).\n\n")
    for sc in dict.fromkeys(r["scenario"] for r in rows):
        out.write(f"## {sc}: {SCENARIOS.get(sc, '')}\n\n")
        head = (["observer", "RMS (N m)", "vs Riccati"] + [f"rise {j} (ms)" for j in joints]
                + [f"steady {j} (%)" for j in joints] + ["steady vs Riccati (points)"])
        out.write("| " + " | ".join(head) + " |\n|" + "---|" * len(head) + "\n")
        for r in (r for r in rows if r["scenario"] == sc):
            vs = r["rms_vs_riccati_pct"]
            cells = ([r["observer"], _fmt(r["rms_nm"], ".4f"),
                      "—" if r["observer"] == "riccati" or vs is None else f"{vs:+.1f} %"]
                     + [_fmt(r[f"rise_{j}_ms"], ".1f") for j in joints]
                     + [_fmt(r[f"steady_{j}_pct"], ".2f") for j in joints]
                     + ["—" if r["observer"] == "riccati" else _fmt(r["steady_vs_riccati_points"], "+.2f")])
            out.write("| " + " | ".join(cells) + " |\n")
        out.write("\n")
    out.write("## Detection and cost\n\n")
    out.write("Threshold on max_j |τ̂_j| at a 1 % per-sample false-alarm rate (no-contact calibration run), the "
              "false-alarm rate it gives on a second no-contact run, the smallest push of the sweep detected "
              "(per-sample detection probability at least the required one), and the cost of one step.\n\n")
    out.write("| observer | threshold (N m) | false alarms (validation) | smallest push detected (N) | "
              "compiled (µs/step) | readable (µs/step) |\n|---|---|---|---|---|---|\n")
    for name, d in per_observer.items():
        out.write(f"| {name} | {d['threshold_nm']:.4f} | {100 * d['false_alarm_validation']:.2f} % | "
                  f"{_fmt(d['smallest_detected_n'], 'g')} | {_fmt(d['cost_compiled_us'], '.1f')} | "
                  f"{_fmt(d['cost_readable_us'], '.1f')} |\n")
    out.write("\n## Acceptance\n\n")
    for key, line in acceptance.items():
        out.write(f"- {key}: {'met' if line['ok'] else 'UNMET'} — {line['text']}\n")
    return out.getvalue()


def write_csv(rows: list[dict], path: Path) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    atomic.write_text(path, buf.getvalue())


def acceptance_lines(rows: list[dict], joints, limit: float) -> dict:
    """Every observer's steady error on the exact-model step push at most ``limit`` %, and the same
    line judged on the unknown-payload run (which reads the payload's weight as force, so it
    should fail: the check can fail)."""
    out = {}
    for sc, key in (("step", "steady_error_step"), ("payload", "same_check_on_payload")):
        sel = [r for r in rows if r["scenario"] == sc]
        if not sel:
            continue
        worst = {r["observer"]: r["steady_max_pct"] for r in sel}
        ok = all(v is not None and v <= limit for v in worst.values())
        text = (f"largest steady error per observer on '{sc}' (limit {limit:g} %): "
                + ", ".join(f"{k} {_fmt(v, '.2f')} %" for k, v in worst.items()))
        out[key] = {"ok": bool(ok), "limit_pct": limit, "values_pct": worst, "text": text}
    return out


def simulate_all(config: dict, scheduler: str | None = None, progress: bool = True, serial: bool = False) -> dict:
    """Every scenario and detection run of the configuration: ``{name: SimResult}``. The runs are
    dask tasks (:func:`admit_course.experiments.robustness.map_runs`), or, with ``serial``, run one
    after the other in this process (the same results: each run is deterministic)."""
    from admit_course.experiments.robustness import map_runs

    observers = select(config["observers"], OBSERVERS, "observer")
    scenarios = select(config["scenarios"], SCENARIOS, "scenario")
    specs = [scenario_spec(s, config) for s in scenarios] + detection_specs(config)
    # the longest runs first, so that the last task to finish is a short one (the results keep their names)
    specs.sort(key=lambda s: -s["duration"] / s["dt"])
    tasks = [{"config": config, "spec": s, "observers": observers} for s in specs]
    if serial:
        results = [run_scenario(task) for task in tasks]
    else:
        results = map_runs(run_scenario, tasks, scheduler=scheduler, workers=config["workers"], progress=progress,
                           desc="observer benchmark")
    return {s["scenario"]: r for s, r in zip(specs, results)}


def run(config: dict, out: Path, progress: bool = True, scheduler: str | None = None, serial: bool = False) -> dict:
    """Run the benchmark; write the runs, the leaderboard, the figures and ``metrics.json``
    (``scheduler``: a dask scheduler's address, else a LocalCluster; ``serial``: no cluster)."""
    from admit_course.estimation import benchmark_plots
    from admit_course.robot.baxter import Baxter

    out = Path(out)
    select(config["observers"], OBSERVERS, "observer")       # names checked before a cluster starts
    select(config["scenarios"], SCENARIOS, "scenario")
    t0 = time.perf_counter()
    runs = simulate_all(config, scheduler=scheduler, progress=progress, serial=serial)
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    for name, res in runs.items():
        res.save(out / "runs" / name)
    joints = list(config["active"])
    rows = [r for s in config["scenarios"] for r in scenario_rows(runs[s], config)]
    per_observer = detection_rows(runs, config)
    # the cost of one step, measured here (one process, after the cluster): on the step run's log
    plant = Baxter(arm=config["arm"], active=tuple(config["active"]))
    try:
        model, base = plant.fast_model, runs.get("step") or runs["detect_calibration"]
        for name in per_observer:
            d = per_observer[name]
            d["cost_readable_us"] = cost_per_step(name, model, plant.dt, config["tuning"], base, "numpy")
            d["cost_compiled_us"] = (cost_per_step(name, model, plant.dt, config["tuning"], base, "numba")
                                     if name in COMPILED else None)
    finally:
        plant.close()
    acceptance = acceptance_lines(rows, joints, config["metrics"]["steady_limit_pct"])
    write_csv(rows, out / "leaderboard.csv")
    write_csv([{"observer": k, **{kk: vv for kk, vv in v.items() if not isinstance(vv, list)}}
               for k, v in per_observer.items()], out / "observers.csv")
    atomic.write_text(out / "leaderboard.md", leaderboard_markdown(rows, per_observer, joints, acceptance, config["tuning"]))
    for s in config["scenarios"]:
        atomic.save_figure(benchmark_plots.fig_scenario(runs[s], SCENARIOS[s]), out / f"fig_{s}.png")
    return {
        "observers": {k: OBSERVERS[k] for k in config["observers"]},
        "scenarios": {k: SCENARIOS[k] for k in config["scenarios"]},
        "tuning": config["tuning"],
        "leaderboard": rows,
        "detection_and_cost": per_observer,
        "acceptance": acceptance,
        "simulation_wall_s": wall,
        "runs": sorted(f"runs/{k}" for k in runs),
        "files": ["leaderboard.md", "leaderboard.csv", "observers.csv"] + [f"fig_{s}.png" for s in config["scenarios"]],
    }
