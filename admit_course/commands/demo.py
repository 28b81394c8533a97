"""``python -m admit_course demo --out DIR``: render Baxter, track a smooth reference, report metrics.

:func:`run_demo` is what ``python -m admit_course demo --out DIR`` and notebook 00 call. It
renders the right arm in the paper's horizontal posture, runs computed-torque control on the
nominal model tracking a sinusoid on e1 and w0 (a start off the reference, so the
transient shows), and writes ``baxter.png``, ``tracking.png``, ``run.npz``/``run.json`` and
``metrics.json``, as one set (all replaced when the run completes, or none).
"""
from __future__ import annotations

import io
import json
import time
from pathlib import Path

import matplotlib.image
import numpy as np

from admit_course import atomic, checks
from admit_course.drawing import LOCK
from admit_course.robot.baxter import Baxter
from admit_course.control.classic import ComputedTorque
from admit_course.loop.plots import tracking_figure
from admit_course.teleop.reference import SinusoidReference
from admit_course.loop.simulate import simulate
from admit_course.commands import folder

__all__ = ["DEMO_REFERENCE", "run_demo", "tracking_metrics"]

#: e1 swings 0.8 ± 0.3 rad with a 4 s period, w0 0.1 ± 0.3 rad with a 5 s period
DEMO_REFERENCE = SinusoidReference(offset=[0.8, 0.1], amplitude=[0.3, 0.3], period=[4.0, 5.0])


def tracking_metrics(res, settle: float = 1.0) -> dict:
    """RMS and max |q − q_r| per joint after ``settle`` seconds (rad), torque peaks (N m),
    clipped steps."""
    e = res["q"] - res["q_r"]
    m = res.t >= settle
    return {
        "joints": list(res.meta.get("active", [])),
        "rms_error_rad": np.sqrt(np.mean(e[m] ** 2, axis=0)).tolist(),
        "max_abs_error_rad": np.abs(e[m]).max(axis=0).tolist(),
        "max_abs_torque_nm": np.abs(res["tau_applied"]).max(axis=0).tolist(),
        "clip_steps": int(res.meta.get("clip_steps", 0)),
        "settle_s": settle,
    }


#: longest demo, s of simulated time (an hour: 3.6 million steps of 1 ms)
MAX_DURATION = 3600.0
#: the files the demo writes into its folder, replaced together (:class:`admit_course.atomic.OutputSet`)
OUTPUTS = ("baxter.png", "tracking.png", "run.npz", "run.json", "metrics.json")


def run_demo(out: str | Path, duration: float = 10.0, progress: bool = True) -> dict:
    """Run the demo and write its files into ``out``; returns the metrics.

    Everything is checked before any file is touched (``duration`` a number in (1, 3600] s whose
    run fits the machine's memory, the folder writable, every output a regular file or new), and
    the five files (:data:`OUTPUTS`) are written as one set when the run has completed: a failed
    or interrupted run leaves the previous run's files as they were, never a mix."""
    duration = checks.number(duration, "demo duration (--duration)", minimum=1.0, exclusive=True, error=ValueError)
    if duration > MAX_DURATION:
        raise ValueError(f"demo duration (--duration) must be at most {MAX_DURATION:g} s, got {duration:g}")
    checks.run_budget(duration, "demo duration (--duration)", experiment="demo", joints=2, error=ValueError)  # e1, w0
    out = Path(out)
    atomic.check_writable(out, "output folder (--out)")
    paths = {name: out / name for name in OUTPUTS}
    with atomic.OutputSet(paths.values(), what="demo output") as atomic_set:
        with Baxter() as plant:
            png = io.BytesIO()
            matplotlib.image.imsave(png, plant.render(640, 480), format="png")
            controller = ComputedTorque(plant.fast_model)
            t0 = time.perf_counter()
            res = simulate(plant, controller, DEMO_REFERENCE, duration, progress=progress,
                           meta={"reference": "DEMO_REFERENCE"})
            wall = time.perf_counter() - t0
        atomic_set.write_bytes(paths["baxter.png"], png.getvalue())
        npz, js = res.files()
        atomic_set.write_bytes(paths["run.npz"], npz)
        atomic_set.write_text(paths["run.json"], js)
        fig = tracking_figure(res, "Computed-torque control on the nominal model (demo)")
        with atomic_set.open(paths["tracking.png"], "wb") as fh, LOCK:
            fig.savefig(fh, format="png")
        metrics = tracking_metrics(res)
        metrics.update({"controller": "ComputedTorque", "duration_s": res.meta["duration"],
                        "real_time_factor": res.meta["duration"] / wall})
        atomic_set.write_text(paths["metrics.json"], json.dumps(metrics, indent=2))
    return metrics


# ----------------------------------------------------------------------------- command line
HELP = "render Baxter, run computed-torque tracking on e1 and w0, write baxter.png, tracking.png, metrics.json"


def add_arguments(parser):
    parser.add_argument("--out", type=folder, required=True, help="output directory")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    m = run_demo(args.out, duration=args.duration, progress=not args.quiet)
    print(f"demo: wrote {args.out}/baxter.png, tracking.png, metrics.json; "
          f"RMS error {['%.2e' % v for v in m['rms_error_rad']]} rad, real-time factor {m['real_time_factor']:.1f}")
    return 0
