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

Plain ``time.perf_counter``. A round runs the four loops back to back; each figure is the
median over ``--repeat`` rounds, each ratio is taken within a round (this machine's speed drifts
by tens of per cent within seconds, so only measurements made together are compared). The observer's and the controller's steps,
and the model they use, are compiled (numba); a short warm-up run before the rounds loads
them (or compiles them, in a fresh environment), so no round includes that.

    python benchmarks/controller_cost.py [--steps 2000] [--repeat 15]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet as p

from admit_course.robot.baxter import Baxter
from admit_course.control.adaptive import PrescribedPerformanceNN, default_bases
from admit_course.experiments import load_config
from admit_course.experiments import tracking as T
from admit_course.estimation.observer import MomentumObserver
from admit_course.loop.simulate import simulate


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
    ap.add_argument("--steps", type=int, default=2000, help="steps per measurement")
    ap.add_argument("--repeat", type=int, default=15, help="interleaved rounds")
    args = ap.parse_args(argv)
    cfg = load_config("tracking")
    plant = Baxter()
    ref, info = T.make_reference(cfg)
    grids = [(3, 2), (5, 3), (7, 3), (7, 5)]
    cost = {g: [] for g in grids}
    sizes = {}
    loop(plant, cfg, ref, 200)            # warm-up: the compiled kernels are loaded (or compiled) here
    loop_observer_only(plant, cfg, ref, 200)
    us = {"bare": [], "loop": [], "obs": [], "runner": []}   # µs/step, one entry per round
    for _ in range(args.repeat):
        # one round = the four measurements back to back, so that a ratio compares runs made under
        # the same machine conditions (a shared machine drifts by tens of per cent within seconds)
        us["bare"].append(1e6 / bare(plant, args.steps))
        us["loop"].append(1e6 / loop(plant, cfg, ref, args.steps))
        us["obs"].append(1e6 / loop_observer_only(plant, cfg, ref, args.steps))
        us["runner"].append(1e6 / loop_observer_only(plant, cfg, ref, args.steps, observer=False))
        for g in grids:
            lm, lc, c = controller_us(cfg, *g, steps=min(args.steps, 3000))
            sizes[g] = (lm, lc)
            cost[g].append(c / us["bare"][-1])
    plant.close()
    u = {k: np.asarray(v) for k, v in us.items()}
    ratio = u["bare"] / u["loop"]                 # steps/s of the loop over steps/s of bare stepping
    med = lambda x: float(np.median(x))          # noqa: E731
    print(f"reference: {info['kind']}; {args.steps} steps per measurement, {args.repeat} interleaved rounds;"
          f" medians over the rounds (min-max)")
    print(f"bare PyBullet stepping      : {med(u['bare']):6.1f} µs/step ({1e6 / med(u['bare']):6.0f} steps/s;"
          f" {u['bare'].min():.1f}-{u['bare'].max():.1f} µs)")
    print(f"closed loop (proposed + obs): {med(u['loop']):6.1f} µs/step ({1e6 / med(u['loop']):6.0f} steps/s)")
    print(f"ratio loop/bare (per round) : {med(ratio):.2f}  (target >= 0.5; {ratio.min():.2f}-{ratio.max():.2f},"
          f" >= 0.5 in {int((ratio >= 0.5).sum())} of {ratio.size} rounds)")
    print(f"shares of the loop's cost over bare stepping (µs/step): controller {med(u['loop'] - u['obs']):.1f},"
          f" observer {med(u['obs'] - u['runner']):.1f}, runner + plant I/O {med(u['runner'] - u['bare']):.1f}")
    print("controller cost per step vs nodes (l_M = l_G, l_C), in bare steps of the same round:")
    for g in grids:
        lm, lc = sizes[g]
        print(f"  grid {g[0]}x{g[0]} / {g[0]}^2x{g[1]}^2: l_M = {lm:3d}, l_C = {lc:5d}: {med(cost[g]):5.2f} bare steps"
              f" ({med(cost[g]) * med(u['bare']):5.1f} µs)")


if __name__ == "__main__":
    main()
