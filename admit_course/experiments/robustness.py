"""Robustness of Experiment B's controller: N short runs on randomly perturbed plants, in parallel.

``python -m admit_course experiment robustness --runs N --out DIR [--scheduler ADDRESS]``

Each run is Experiment B's closed loop (:mod:`admit_course.experiments.tracking`, its configuration
``base``) for ``duration`` seconds with, drawn independently per run from a seeded generator
(``seed`` + the run's index, so a run is reproducible on its own):

* an unknown payload at the gripper of mass ``payload_mass`` (kg, uniform in the range);
* an initial error ``e(0)`` per joint of magnitude uniform in ``e0_abs`` (rad) and random sign,
  inside the funnel (checked against ρ0 or σρ0, by the funnel's case);
* measurement noise (``q_std``, ``qd_std``) with its own seed;
* the gains k1, k2 of each joint scaled by a factor uniform in ``gain_scale`` (±30 %).

The runs are `dask.distributed <https://distributed.dask.org>`_ tasks: on a ``LocalCluster`` of
``workers`` processes by default, or on an existing cluster (``--scheduler ADDRESS``, e.g.
``tcp://127.0.0.1:8786``). Writes ``runs.csv`` (one row per run: its draws and metrics),
``fig_robustness.png`` (histograms) and ``metrics.json``: the summary — the fraction of runs with a
funnel violation, with a clipped torque, and with an overshoot above [49]'s on a joint.

:func:`~admit_course.loop.studies.map_runs` (beside the runner) maps the runs on the cluster.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from admit_course import atomic
from admit_course.loop.studies import client, map_runs

__all__ = ["NAME", "CONFIG", "RANGES", "client", "map_runs", "check_config", "draws", "one_run", "summary",
           "write_csv", "load_settings", "simulate_runs", "run"]

NAME = "robustness"
CONFIG = "data/experiments/robustness.toml"

#: ranges of the configuration: [low, high], low < high
RANGES = ("payload_mass", "e0_abs", "gain_scale")


# ------------------------------------------------------------------ configuration and draws
def check_config(cfg: dict) -> None:
    """Clear :class:`ValueError` naming the key: ``runs`` < 1, a range that is not ``[low, high]``
    with low < high (empty: low = high; inverted: low > high), e(0) outside the funnel, gains
    that would break k2 > 1/2, a steady window outside the run."""
    runs = cfg.get("runs")
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ValueError(f"runs must be an integer >= 1 (the number of runs, --runs N), got {runs!r}")
    for key in RANGES:
        r = cfg.get(key)
        if not (isinstance(r, (list, tuple)) and len(r) == 2 and all(isinstance(v, (int, float)) and
                                                                     not isinstance(v, bool) and math.isfinite(v)
                                                                     for v in r)):
            raise ValueError(f"{key} must be a range [low, high] of two finite numbers, got {r!r}")
        lo, hi = r
        if lo == hi:
            raise ValueError(f"{key} = [{lo:g}, {hi:g}] is an empty range (low = high): give low < high")
        if lo > hi:
            raise ValueError(f"{key} = [{lo:g}, {hi:g}] is an inverted range (low > high): give [{hi:g}, {lo:g}]")
    if cfg["payload_mass"][0] < 0:
        raise ValueError(f"payload_mass {cfg['payload_mass']} must not go below 0 kg")
    if cfg["e0_abs"][0] <= 0:
        raise ValueError(f"e0_abs {cfg['e0_abs']} must be above 0 rad (the overshoot is relative to |e(0)|)")
    if cfg["gain_scale"][0] <= 0:
        raise ValueError(f"gain_scale {cfg['gain_scale']} must be above 0")
    if not 0 <= cfg["t_steady"] < cfg["duration"]:
        raise ValueError(f"t_steady = {cfg['t_steady']:g} s must lie inside the run (duration = {cfg['duration']:g} s)")
    for key in ("q_std", "qd_std"):
        if not cfg[key] >= 0:
            raise ValueError(f"{key} must be >= 0, got {cfg[key]}")
    if cfg.get("controller", "proposed") not in ("proposed", "no_transformation", "pid"):
        raise ValueError(f"controller must be 'proposed', 'no_transformation' or 'pid', got {cfg['controller']!r}")


def _funnel_limit(base: dict) -> float:
    f = base["funnel"]
    return f["rho0"] if f.get("near", "initial") == "initial" else f["sigma"] * f["rho0"]


def draws(cfg: dict, base: dict) -> list[dict]:
    """The random draws of each run (reproducible: run i uses ``default_rng([seed, i])``)."""
    check_config(cfg)
    n = len(base["active"])
    limit = _funnel_limit(base)
    if cfg["e0_abs"][1] >= limit:
        raise ValueError(f"e0_abs {cfg['e0_abs']} reaches outside the funnel: with funnel.near = "
                         f"{base['funnel'].get('near', 'initial')!r} |e(0)| must be < {limit:g} rad")
    k2_min = min(np.broadcast_to(np.asarray(base["gains"]["k2"], float), (n,))) * cfg["gain_scale"][0]
    if cfg.get("controller", "proposed") != "pid" and k2_min <= 0.5:
        raise ValueError(f"gain_scale {cfg['gain_scale']} takes k2 down to {k2_min:g}: k2 must stay > 1/2 (eq. 44)")
    out = []
    for i in range(cfg["runs"]):
        rng = np.random.default_rng([cfg["seed"], i])
        out.append({
            "run": i,
            "payload_kg": float(rng.uniform(*cfg["payload_mass"])),
            "e0_rad": (rng.uniform(*cfg["e0_abs"], n) * rng.choice([-1.0, 1.0], n)).tolist(),
            "k1_scale": rng.uniform(*cfg["gain_scale"], n).tolist(),
            "k2_scale": rng.uniform(*cfg["gain_scale"], n).tolist(),
            "noise_seed": int(rng.integers(0, 2**31 - 1)),
        })
    return out


def one_run(task: dict) -> dict:
    """One perturbed run (a dask task): ``task`` = a draw of :func:`draws` + ``config`` (the base
    configuration), ``settings`` (the robustness configuration) and ``q_d0``; returns a flat row."""
    from admit_course.experiments import tracking as T
    from admit_course.loop.simulate import MeasurementNoise

    base, s, d = task["config"], task["settings"], task["draw"]
    cfg = json.loads(json.dumps(base))                         # a deep copy of plain data
    n = len(cfg["active"])
    for key, scale in (("k1", d["k1_scale"]), ("k2", d["k2_scale"])):
        cfg["gains"][key] = (np.broadcast_to(np.asarray(cfg["gains"][key], float), (n,)) * scale).tolist()
    cfg["t_steady"] = s["t_steady"]
    q0 = np.asarray(task["q_d0"]) + np.asarray(d["e0_rad"])
    res, _, _ = T.run_one(s.get("controller", "proposed"), cfg, scenario="payload", duration=s["duration"],
                          payload_mass=d["payload_kg"], noise=MeasurementNoise(s["q_std"], s["qd_std"], d["noise_seed"]),
                          q0=q0)
    m = T.metrics_of(res, cfg)
    row = {"run": d["run"], "payload_kg": d["payload_kg"]}
    joints = cfg["active"]
    for j, name in enumerate(joints):
        row[f"e0_{name}_rad"] = d["e0_rad"][j]
        row[f"k1_scale_{name}"] = d["k1_scale"][j]
        row[f"k2_scale_{name}"] = d["k2_scale"][j]
    row["noise_seed"] = d["noise_seed"]
    for key in ("funnel_violations", "violated_bound", "overshoot_pct", "settling_time_s", "steady_max_abs_error_rad",
                "max_abs_torque_nm"):
        for j, name in enumerate(joints):
            row[f"{key}_{name}"] = m[key][j]
    row["clip_steps"] = m["clip_steps"]
    return row


# ------------------------------------------------------------------ summary, outputs
def summary(rows: list[dict], joints, effort=None) -> dict:
    """Fractions of runs with a funnel violation, with a clipped torque, with an overshoot at or
    above [49]'s on some joint (an undefined overshoot counts as above), and the largest values."""
    from admit_course.experiments.tracking import PAPER

    ref49 = PAPER["ref49"]["overshoot_pct"]
    N = len(rows)
    viol = [any(r[f"funnel_violations_{j}"] > 0 for j in joints) for r in rows]
    clip = [r["clip_steps"] > 0 for r in rows]
    over = [any(r[f"overshoot_pct_{j}"] is None or r[f"overshoot_pct_{j}"] >= ref49[k] for k, j in enumerate(joints))
            for r in rows]

    def worst(key):
        vals = [r[f"{key}_{j}"] for r in rows for j in joints if r[f"{key}_{j}"] is not None]
        return max(vals) if vals else None

    return {
        "runs": N,
        "fraction_with_violations": sum(viol) / N,
        "fraction_with_clipping": sum(clip) / N,
        "fraction_overshoot_above_ref49": sum(over) / N,
        "runs_with_violations": [r["run"] for r, v in zip(rows, viol) if v],
        "ref49_overshoot_pct": ref49,
        "max_overshoot_pct": {j: max((r[f"overshoot_pct_{j}"] or 0.0) for r in rows) for j in joints},
        "max_steady_abs_error_rad": worst("steady_max_abs_error_rad"),
        "max_abs_torque_nm": {j: max(r[f"max_abs_torque_nm_{j}"] for r in rows) for j in joints},
        "effort_nm": effort,
    }


def write_csv(rows: list[dict], path: Path) -> None:
    path = Path(path)
    with atomic.atomic_open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})


def load_settings(config: dict) -> tuple[dict, dict]:
    """``(settings, base)``: the robustness configuration and the tracking configuration it perturbs."""
    from admit_course.experiments import load_config

    base = load_config(config.get("base", "tracking"))
    return config, base


def simulate_runs(config: dict, runs: int | None = None, scheduler: str | None = None, workers: int | None = None,
                  progress: bool = True, base: dict | None = None, serial: bool = False) -> tuple[list[dict], dict, dict]:
    """The runs of the experiment: ``(rows, settings, base)`` — one row per run (:func:`one_run`),
    the robustness settings used and the tracking configuration they perturb. ``runs``,
    ``scheduler``, ``workers`` and ``base`` replace the configuration's (:func:`run`); ``serial``
    runs them one after the other in this process (the same rows)."""
    from admit_course.experiments import tracking as T

    settings = dict(config)
    if runs is not None:
        settings["runs"] = runs
    if workers is not None:
        settings["workers"] = workers
    if base is None:
        settings, base = load_settings(settings)
    the_draws = draws(settings, base)                   # checks everything before a cluster starts
    ref, _ = T.make_reference(base)
    q_d0 = np.asarray(ref(0.0)[0], float).tolist()
    tasks = [{"config": base, "settings": settings, "draw": d, "q_d0": q_d0} for d in the_draws]
    if serial:
        from admit_course.loop.studies import run_all

        rows = run_all(one_run, tasks, progress=progress, desc="robustness")
    else:
        rows = map_runs(one_run, tasks, scheduler=scheduler if scheduler is not None else settings.get("scheduler"),
                        workers=settings.get("workers", 2), progress=progress, desc="robustness")
    return rows, settings, base


def run(config: dict, out: Path, progress: bool = True, runs: int | None = None, scheduler: str | None = None,
        workers: int | None = None, base: dict | None = None, serial: bool = False) -> dict:
    """Run the experiment; write ``runs.csv``, ``fig_robustness.png``, ``metrics.json``; return the metrics.

    ``runs``, ``scheduler`` and ``workers`` replace the configuration's (the command's ``--runs``,
    ``--scheduler``); ``base`` replaces the tracking configuration named by ``config["base"]``;
    ``serial`` runs the runs in this process, without a cluster.
    """
    from admit_course.control import plots
    from admit_course.experiments import tracking as T

    out = Path(out)
    if runs is not None:
        check_config(dict(config, runs=runs))           # a bad --runs before the output folder is made
    rows, settings, base = simulate_runs(config, runs, scheduler, workers, progress, base, serial)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "runs.csv")
    plant = T.make_plant(base)
    effort = plant.effort.tolist()
    plant.close()
    joints = base["active"]
    metrics = {"summary": summary(rows, joints, effort), "settings": settings,
               "controller": settings.get("controller", "proposed"), "csv": "runs.csv"}
    atomic.save_figure(plots.fig_robustness(rows, joints, T.PAPER["ref49"]["overshoot_pct"], effort), out / "fig_robustness.png")
    atomic.write_json(out / "metrics.json", metrics)
    return metrics
