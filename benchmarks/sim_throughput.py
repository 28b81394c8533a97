"""Simulation throughput of the Baxter plant and of the closed loop, measured in one run.

Prints steps/s of

1. ``full``: PyBullet stepping the *unmodified* two-armed Baxter URDF (collision meshes, every
   joint movable, default velocity motors holding the joints): what a naive load costs;
2. ``bare``: PyBullet stepping this project's plant (``Baxter()``: joints other than e1, w0
   frozen into the URDF, no collision shapes, no motors) — the baseline;
3. ``loop``: the closed loop (``simulate`` with PD + gravity compensation on the compiled
   nominal model, tracking the demo reference, everything logged);
4. ``loop_ct``: the same with computed-torque control (M, C, G every step);

and the ratios against ``bare`` plus the real-time factor of a 20 s run at 1 kHz. Each
figure is the best of ``--repeat`` interleaved rounds. Targets (issue #2): loop/bare ≥ 0.5,
real-time factor ≥ 20.

    python benchmarks/sim_throughput.py [--steps 20000] [--repeat 3]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet as p

from admit_course.robot.baxter import Baxter
from admit_course.control.classic import ComputedTorque, PDGravity
from admit_course.commands.demo import DEMO_REFERENCE
from admit_course.loop.simulate import simulate
from admit_course.robot.urdf import baxter_urdf_path, specialise_urdf


def steps_per_s_full(steps: int) -> float:
    import tempfile
    from pathlib import Path

    cid = p.connect(p.DIRECT)
    try:
        with tempfile.TemporaryDirectory() as tmp:  # only the package:// mesh paths rewritten
            path = Path(tmp) / "baxter.urdf"
            specialise_urdf(baxter_urdf_path(), path, {}, strip_collisions=False, zero_damping=False)
            body = p.loadURDF(str(path), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(1e-3, physicsClientId=cid)
        n = min(steps, 2000)
        t0 = time.perf_counter()
        for _ in range(n):
            p.stepSimulation(physicsClientId=cid)
        return n / (time.perf_counter() - t0)
    finally:
        p.disconnect(cid)


def steps_per_s_bare(plant: Baxter, steps: int) -> float:
    plant.reset()
    p.setJointMotorControlArray(plant.body, plant.joint_indices, p.TORQUE_CONTROL, forces=[0.0] * plant.n,
                                physicsClientId=plant._client)
    cid = plant._client
    t0 = time.perf_counter()
    for _ in range(steps):
        p.stepSimulation(physicsClientId=cid)
    return steps / (time.perf_counter() - t0)


def steps_per_s_loop(plant: Baxter, controller, steps: int) -> float:
    t0 = time.perf_counter()
    simulate(plant, controller, DEMO_REFERENCE, steps * plant.dt)
    return steps / (time.perf_counter() - t0)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="steps per measurement (default 20000 = 20 s)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    plant = Baxter()
    pd = PDGravity(plant.fast_model, kp=[400, 100], kd=[40, 5])
    ct = ComputedTorque(plant.fast_model)
    best = {"full": 0.0, "bare": 0.0, "loop": 0.0, "loop_ct": 0.0}
    for _ in range(args.repeat):
        best["full"] = max(best["full"], steps_per_s_full(args.steps))
        best["bare"] = max(best["bare"], steps_per_s_bare(plant, args.steps))
        best["loop"] = max(best["loop"], steps_per_s_loop(plant, pd, args.steps))
        best["loop_ct"] = max(best["loop_ct"], steps_per_s_loop(plant, ct, args.steps))
    plant.close()
    rtf = lambda sps: sps * 1e-3  # simulated seconds per wall second at dt = 1 ms  # noqa: E731
    print(f"{'case':10s} {'steps/s':>10s} {'us/step':>9s} {'vs bare':>8s} {'RTF (20 s run)':>15s}")
    for k, v in best.items():
        print(f"{k:10s} {v:10.0f} {1e6 / v:9.1f} {v / best['bare']:8.2f} {rtf(v):15.1f}")
    print(f"ratio loop/bare = {best['loop'] / best['bare']:.2f} (target >= 0.5); "
          f"real-time factor of the closed loop = {rtf(best['loop']):.1f} (target >= 20)")


if __name__ == "__main__":
    main()
