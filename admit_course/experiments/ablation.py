"""Ablations of Experiment B's proposed controller, and the prescribed against the achieved performance.

``python -m admit_course experiment ablation --out DIR``

**Ablations** (:data:`VARIANTS`): the proposed controller of :mod:`admit_course.experiments.tracking`
with one thing changed, each in Experiment B's three scenarios (nominal plant, unknown payload,
the operator's push):

* ``proposed``: as configured (τ̂_ext = 0, σ-modification on, the funnel case of the configuration);
* ``learning_off``: network learning off, every Θ → ``learning_off.theta`` (Ŵ stays ≈ 0);
* ``no_transformation``: the error transformation off (:class:`~admit_course.control.adaptive.AdaptiveNN`,
  same networks and gains);
* ``tau_hat_on``: eq. (35)'s τ̂_ext from the Riccati momentum observer (``[observer]``) instead of 0 —
  the τ̂ term, which Experiment B runs without, switched on (read the other way: ``proposed`` is "τ̂ off");
* ``sigma_off``: σ-modification off, every γ → ``sigma_off.gamma``;
* ``near_initial``: the other case of eq. (28) (``near = "initial"``, eq. 29 as printed, if the
  configuration uses ``"opposite"``, and the other way round).

Per run: funnel violations, overshoot, steady max |e|, max |τ|, clipped steps, the weights' growth
(one table, ``ablation.csv``, and one figure, ``fig_ablation.png``).

**Prescribed against achieved** (``[sweep]``): nominal runs, one per ρ∞ of the sweep (at the
configuration's p) and one per p of the sweep (at its ρ∞); achieved steady
max |e| (after the funnel has settled) against the prescribed ρ∞, and the achieved settling time
(|e| within 1.05 ρ∞ from then on) against the prescribed one, ``T_s = ln((ρ0 − ρ∞)/(0.05 ρ∞))/p``
(the funnel within 5 % of ρ∞; :func:`~admit_course.control.performance.settling_time_bound`), with
the diagonal (``sweep.csv``, ``fig_prescribed_vs_achieved.png``).

The runs are spread over a dask.distributed ``LocalCluster`` (:func:`admit_course.loop.studies.map_runs`)
and saved, each as ``runs/<variant>_<scenario>.npz`` + ``.json`` (sweep: ``runs/sweep_<i>``).
"""
from __future__ import annotations

import copy
import csv
import json
from pathlib import Path

import numpy as np

from admit_course import atomic

NAME = "ablation"
CONFIG = "data/experiments/ablation.toml"

VARIANTS = ("proposed", "learning_off", "no_transformation", "tau_hat_on", "sigma_off", "near_initial")
#: what each variant changes (for tables and figures)
LABELS = {
    "proposed": "proposed (as configured)",
    "learning_off": "network learning off (Θ → tiny)",
    "no_transformation": "transformation off",
    "tau_hat_on": "τ̂_ext from the observer",
    "sigma_off": "σ-modification off (γ → tiny)",
    "near_initial": "other case of eq. (28)",
}
#: the table's columns: metric key → (title, unit factor)
COLUMNS = {
    "funnel_violations": ("violations", 1),
    "overshoot_pct": ("overshoot %", 1),
    "steady_max_abs_error_rad": ("steady max |e| mrad", 1e3),
    "max_abs_torque_nm": ("max |τ| N m", 1),
    "clip_steps": ("clipped steps", 1),
    "weight_growth_last_quarter": ("weight growth", 1),
}


def variant(name: str, base: dict, settings: dict) -> tuple[str, dict, dict | None]:
    """``(controller kind, configuration, observer or None)`` of variant ``name``."""
    cfg = copy.deepcopy(base)
    kind, observer = "proposed", None
    if name == "learning_off":
        for k in ("theta_M", "theta_C", "theta_G"):
            cfg["network"][k] = settings["learning_off"]["theta"]
    elif name == "no_transformation":
        kind = "no_transformation"
    elif name == "tau_hat_on":
        observer = dict(settings["observer"])
    elif name == "sigma_off":
        for k in ("gamma_M", "gamma_C", "gamma_G"):
            cfg["network"][k] = settings["sigma_off"]["gamma"]
    elif name == "near_initial":
        cfg["funnel"]["near"] = "initial" if base["funnel"].get("near", "initial") == "opposite" else "opposite"
    elif name != "proposed":
        raise ValueError(f"unknown variant {name!r}; expected one of {VARIANTS}")
    return kind, cfg, observer


def repeated_run(task: dict, runs: dict):
    """The run of ``runs`` (run name → SimResult, e.g. Experiment B's from
    :func:`admit_course.experiments.tracking.simulate_all`) that ``task`` repeats, or None: the same
    controller in the same scenario with the same configuration, τ̂_ext = 0, no measurement noise,
    the configured payload, start and length (``proposed`` and ``no_transformation`` in each
    scenario, and the sweep's point at the configured ρ∞ and p). Such a run is the one the task
    would simulate, bit for bit."""
    from admit_course.experiments import tracking as T

    if task["observer"] is not None or task["kind"] not in T.CONTROLLERS:
        return None
    res = runs.get(T.run_name(task["kind"], task["scenario"]))
    if res is None:
        return None
    meta, cfg = res.meta, task["config"]
    payload = cfg["uncertainty"]["payload_mass"] if task["scenario"] == "payload" else 0.0
    same = (meta.get("controller_kind") == task["kind"] and meta.get("scenario") == task["scenario"]
            and not meta.get("tau_hat_from_observer") and meta.get("noise") is None
            and meta.get("payload_kg") == payload and meta.get("q0_run") == list(map(float, cfg["q0"]))
            and _same_config(meta.get("config"), cfg)
            and abs(meta["duration"] - T.run_duration(cfg, meta["reference"])) < 0.5 * meta["dt"])
    return res if same else None


def _same_config(a, b) -> bool:
    try:
        return bool(a == b)
    except ValueError:              # an array inside: compare as JSON text
        return json.dumps(a, sort_keys=True, default=repr) == json.dumps(b, sort_keys=True, default=repr)


def one_run(task: dict, runs: dict | None = None) -> dict:
    """One run (a dask task): ``task`` has ``kind``, ``config``, ``scenario``, ``observer`` and
    ``stem`` (where to save the run, or None); returns the run's metrics with ``task["tag"]``.
    ``runs``: runs already simulated (run name → SimResult, Experiment B's); a task that repeats
    one of them (:func:`repeated_run`) reads it instead of simulating it again."""
    from admit_course.experiments import tracking as T

    res = None if runs is None else repeated_run(task, runs)
    if res is None:
        res, _, _ = T.run_one(task["kind"], task["config"], scenario=task["scenario"], observer=task["observer"])
    m = T.metrics_of(res, task["config"])
    if task.get("stem"):
        res.save(task["stem"])
    if task.get("sweep"):
        m["sweep"] = achieved(res, task["config"])
    return dict(task["tag"], metrics=m)


def achieved(res, cfg: dict) -> dict:
    """The achieved against the prescribed performance of one run (per joint where a list).

    Prescribed: ρ∞, σρ∞ and ``T_s`` (the funnel within 5 % of ρ∞). Achieved: ``max |e|`` over
    ``t >= max(t_steady, T_s)`` (the funnel has settled; at most the last 2 s of the run) and the
    settling time to ``1.05 ρ∞`` (``|e| <= 1.05 ρ∞`` from then on; ``None`` if never)."""
    from admit_course.control.performance import settling_time_bound
    from admit_course.control.performance import funnel_from
    from admit_course.loop.metrics import settling_time

    f = funnel_from(cfg)
    Ts = settling_time_bound(f, 0.05)
    e = res["q"] - res["q_r"]
    t_from = min(max(cfg["t_steady"], Ts), res.t[-1] - 2.0)
    steady = np.abs(e[res.t >= t_from]).max(axis=0)
    settle = []
    for j in range(e.shape[1]):
        v = settling_time(res.t, e[:, j], band=1.05 * f.rho_inf / abs(e[0, j]))[0]
        settle.append(None if np.isnan(v) else float(v))
    return {"rho_inf": f.rho_inf, "p": f.p, "sigma_rho_inf": f.sigma * f.rho_inf, "T_s": Ts,
            "steady_from_s": float(t_from), "steady_max_abs_error_rad": steady.tolist(), "settling_time_s": settle}


def load_settings(config: dict) -> tuple[dict, dict]:
    from admit_course.experiments import load_config

    return config, load_config(config.get("base", "tracking"))


def run_base(settings: dict, base: dict) -> dict:
    """``base`` with the runs' length of ``settings["duration"]`` (absent: the base's own): each
    run ends there instead of at the base's end (its push and steady window must stay inside)."""
    T = settings.get("duration")
    if T is None:
        return base
    if T > base["duration"]:
        raise ValueError(f"duration = {T:g} s is longer than the base configuration's runs ({base['duration']:g} s)")
    if not base["t_steady"] < T:
        raise ValueError(f"duration = {T:g} s must leave a steady window after the base's t_steady = {base['t_steady']:g} s")
    return dict(base, duration=float(T))


def tasks(settings: dict, base: dict, out: Path | None = None) -> list[dict]:
    """The ablation runs (every variant in every scenario), then the sweep's runs (each of the
    length :func:`run_base` gives)."""
    from admit_course.experiments import tracking as T

    base = run_base(settings, base)
    T.check_stress(base)
    folder = None if out is None else Path(out) / "runs"
    out_tasks = []
    for name in VARIANTS:
        kind, cfg, obs = variant(name, base, settings)
        for s in T.SCENARIOS:
            stem = None if folder is None else str(folder / f"{name}_{s}")
            out_tasks.append({"kind": kind, "config": cfg, "scenario": s, "observer": obs, "stem": stem,
                              "tag": {"variant": name, "scenario": s}})
    sw, f0 = settings["sweep"], base["funnel"]
    pairs = [(r, f0["p"]) for r in sw["rho_inf"]] + [(f0["rho_inf"], p) for p in sw["p"] if p != f0["p"]]
    for i, (rho_inf, p) in enumerate(pairs):
            cfg = copy.deepcopy(base)
            cfg["funnel"]["rho_inf"], cfg["funnel"]["p"] = float(rho_inf), float(p)
            if not rho_inf < cfg["funnel"]["rho0"]:
                raise ValueError(f"sweep.rho_inf = {rho_inf:g} must be below funnel.rho0 = {cfg['funnel']['rho0']:g}")
            stem = None if folder is None else str(folder / f"sweep_{i}")
            out_tasks.append({"kind": "proposed", "config": cfg, "scenario": "nominal", "observer": None, "stem": stem,
                              "sweep": True, "tag": {"sweep": i, "rho_inf": float(rho_inf), "p": float(p)}})
    return out_tasks


def table_rows(results: list[dict]) -> list[list]:
    """The ablation table: one row per variant and scenario, the :data:`COLUMNS` (per joint)."""
    rows = []
    for r in results:
        if "variant" not in r:
            continue
        m = r["metrics"]
        row = [r["variant"], r["scenario"]]
        for key, (_, f) in COLUMNS.items():
            v = m.get(key)
            row.append(None if v is None else v * f if not isinstance(v, list)
                       else [None if x is None else x * f for x in v])
        rows.append(row)
    return rows


def sweep_points(results: list[dict]) -> list[dict]:
    """The sweep's runs: prescribed and achieved (:func:`achieved`) with violations and clipped steps."""
    return [dict(r["metrics"]["sweep"], funnel_violations=r["metrics"]["funnel_violations"],
                 clip_steps=r["metrics"]["clip_steps"]) for r in results if "sweep" in r]


def _write_csv(path: Path, header, rows) -> None:
    with atomic.atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow([json.dumps(v) if isinstance(v, list) else ("" if v is None else v) for v in row])


def simulate_all(settings: dict, base: dict, out: Path | None = None, scheduler: str | None = None,
                 workers: int | None = None, progress: bool = True, serial: bool = False) -> list[dict]:
    """Every ablation and sweep run (as dask tasks, :func:`~admit_course.loop.studies.map_runs`;
    with ``serial``, one after the other in this process: the same runs)."""
    from admit_course.loop.studies import map_runs, run_all

    if serial:
        return run_all(one_run, tasks(settings, base, out), progress=progress, desc="ablation")
    return map_runs(one_run, tasks(settings, base, out), scheduler=scheduler,
                    workers=settings.get("workers", 2) if workers is None else workers, progress=progress,
                    desc="ablation")


def run(config: dict, out: Path, progress: bool = True, scheduler: str | None = None,
        workers: int | None = None, base: dict | None = None, serial: bool = False) -> dict:
    """Run every variant and the sweep; write ``ablation.csv``, ``sweep.csv``, the two figures,
    the runs and ``metrics.json``; return the metrics. ``base`` replaces the tracking
    configuration named by ``config["base"]``; ``serial`` runs the runs in this process, without a
    cluster."""
    from admit_course.control import plots

    settings, base = (config, base) if base is not None else load_settings(config)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = simulate_all(settings, base, out, scheduler, workers, progress, serial)
    header = ["variant", "scenario"] + [t for t, _ in COLUMNS.values()]
    rows = table_rows(results)
    _write_csv(out / "ablation.csv", header, rows)
    points = sweep_points(results)
    _write_csv(out / "sweep.csv", list(points[0]), [list(p.values()) for p in points])
    atomic.save_figure(plots.fig_ablation(rows, [t for t, _ in COLUMNS.values()], LABELS), out / "fig_ablation.png")
    atomic.save_figure(plots.fig_prescribed_vs_achieved(points, base["active"]), out / "fig_prescribed_vs_achieved.png")
    metrics = {"ablation": [dict(zip(header, r)) for r in rows], "sweep": points,
               "labels": LABELS, "runs": {f"{r['variant']}_{r['scenario']}" if "variant" in r else f"sweep_{r['sweep']}":
                                          (f"runs/{r['variant']}_{r['scenario']}" if "variant" in r else
                                           f"runs/sweep_{r['sweep']}") for r in results}}
    atomic.write_json(out / "metrics.json", metrics)
    return metrics
