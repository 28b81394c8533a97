"""Cost of the proposed controller (issue #5), measured against bare stepping in the same run.

Prints

1. ``bare``: PyBullet stepping this project's plant (``Baxter()``), steps/s — the baseline;
2. ``loop``: the closed loop of Experiment B with the proposed controller *and* the momentum
   observer (``simulate(..., observer=...)``, teleoperation reference, everything logged),
   steps/s and the ratio ``loop/bare`` (target >= 0.5), and the same loop with a zero-cost
   controller, with and without the observer, which separates the controller's share from the
   observer's and the runner's (``simulate`` + ``Baxter.step``);
3. the controller's own cost per step (µs, ``PrescribedPerformanceNN.__call__`` alone) against
   the number of nodes of its networks, and as a fraction of one bare PyBullet step.

Plain ``time.perf_counter``; each figure is the best of ``--repeat`` interleaved rounds (the
ratio is also given per round: min, median, max). The observer's and the controller's steps,
and the model they use, are compiled (numba); a short warm-up run before the rounds loads
them (or compiles them, in a fresh environment), so no round includes that.

    python benchmarks/controller_cost.py [--steps 5000] [--repeat 3]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet as p

from admit_course.baxter import Baxter
from admit_course.controllers.adaptive import PrescribedPerformanceNN, default_bases
from admit_course.experiments import load_config
from admit_course.experiments import tracking as T
from admit_course.observer import MomentumObserver
from admit_course.simulate import simulate


def bare(plant: Baxter, steps: int) -> float:
    plant.reset()
    cid = plant._client
    p.setJointMotorControlArray(plant.body, plant.joint_indices, p.TORQUE_CONTROL, forces=[0.0] * plant.n,
                                physicsClientId=cid)
    t0 = time.perf_counter()
    for _ in range(steps):
        p.stepSimulation(physicsClientId=cid)
    return steps / (time.perf_counter() - t0)


def loop(plant: Baxter, cfg: dict, ref, steps: int) -> float:
    model = getattr(plant, "fast_model", plant.model)
    obs = MomentumObserver.from_bandwidth(model, plant.dt, omega=100.0)
    ctrl = T.make_controller("proposed", cfg, plant.dt, tau_ext_hat=obs.tau_hat)   # eq. (35) uses τ̂_ext
    t0 = time.perf_counter()
    simulate(plant, ctrl, ref, steps * plant.dt, observer=obs, q0=cfg["q0"], qd0=cfg["qd0"])
    return steps / (time.perf_counter() - t0)


class _Zero:
    """A controller that costs nothing: isolates the runner's and the observer's share."""

    def __call__(self, t, q, qd, q_r, qd_r, qdd_r):
        return np.zeros(2)


def loop_observer_only(plant: Baxter, cfg: dict, ref, steps: int, observer: bool = True) -> float:
    model = getattr(plant, "fast_model", plant.model)
    obs = MomentumObserver.from_bandwidth(model, plant.dt, omega=100.0) if observer else None
    t0 = time.perf_counter()
    simulate(plant, _Zero(), ref, steps * plant.dt, observer=obs, q0=cfg["q0"], qd0=cfg["qd0"])
    return steps / (time.perf_counter() - t0)


def controller_us(cfg: dict, nodes_q: int, nodes_qd: int, steps: int) -> tuple[int, int, float]:
    nw, g = cfg["network"], cfg["gains"]
    bM, bC, bG = default_bases(nw["q_low"], nw["q_high"], nw["qd_max"], nodes_q, nodes_qd, nw["width_scale"])
    c = PrescribedPerformanceNN(g["k1"], g["k2"], bM, bC, bG, T.funnel_from(cfg), dt=1e-3, n=2)
    rng = np.random.default_rng(0)
    q = np.array([0.0, 0.1]) + 1e-3 * rng.normal(size=(steps, 2))
    qd = 0.1 * rng.normal(size=(steps, 2))
    qr, z = np.array([0.05, 0.05]), np.zeros(2)
    c(0.0, q[0], qd[0], qr, z, z)
    t0 = time.perf_counter()
    for k in range(steps):
        c(1e-3 * k, q[k], qd[k], qr, z, z)
    return bM.size, bC.size, (time.perf_counter() - t0) / steps * 1e6


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    cfg = load_config("tracking")
    plant = Baxter()
    ref, info = T.make_reference(cfg)
    grids = [(3, 2), (5, 3), (7, 3), (7, 5)]
    best = {"bare": 0.0, "loop": 0.0, "obs": 0.0, "runner": 0.0}
    cost = {g: np.inf for g in grids}
    sizes = {}
    loop(plant, cfg, ref, 200)            # warm-up: the compiled kernels are loaded (or compiled) here
    loop_observer_only(plant, cfg, ref, 200)
    rounds = []
    for _ in range(args.repeat):
        b, l_ = bare(plant, args.steps), loop(plant, cfg, ref, args.steps)
        rounds.append(l_ / b)
        best["bare"] = max(best["bare"], b)
        best["loop"] = max(best["loop"], l_)
        best["obs"] = max(best["obs"], loop_observer_only(plant, cfg, ref, args.steps))
        best["runner"] = max(best["runner"], loop_observer_only(plant, cfg, ref, args.steps, observer=False))
        for g in grids:
            lm, lc, us = controller_us(cfg, *g, steps=min(args.steps, 3000))
            sizes[g] = (lm, lc)
            cost[g] = min(cost[g], us)
    plant.close()
    step_us = 1e6 / best["bare"]
    print(f"reference: {info['kind']}; {args.steps} steps per measurement, best of {args.repeat}")
    print(f"bare PyBullet stepping      : {best['bare']:9.0f} steps/s ({step_us:.1f} µs/step)")
    print(f"closed loop (proposed + obs): {best['loop']:9.0f} steps/s")
    print(f"ratio loop/bare             : {best['loop'] / best['bare']:.2f}  (target >= 0.5); per round:"
          f" min {min(rounds):.2f}, median {float(np.median(rounds)):.2f}, max {max(rounds):.2f}")
    print(f"runner + observer, zero ctrl: {best['obs']:9.0f} steps/s (ratio {best['obs'] / best['bare']:.2f}):"
          f" the controller adds {1e6 / best['loop'] - 1e6 / best['obs']:.1f} µs/step")
    print(f"runner alone, zero ctrl     : {best['runner']:9.0f} steps/s (ratio {best['runner'] / best['bare']:.2f}):"
          f" the observer adds {1e6 / best['obs'] - 1e6 / best['runner']:.1f} µs/step, the runner"
          f" {1e6 / best['runner'] - step_us:.1f} µs/step over bare stepping")
    print("controller cost per step vs nodes (l_M = l_G, l_C):")
    for g in grids:
        lm, lc = sizes[g]
        print(f"  grid {g[0]}x{g[0]} / {g[0]}^2x{g[1]}^2: l_M = {lm:3d}, l_C = {lc:5d}: {cost[g]:7.1f} µs/step"
              f" = {cost[g] / step_us:5.2f} bare steps")


if __name__ == "__main__":
    main()
