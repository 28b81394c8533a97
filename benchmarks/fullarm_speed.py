"""Speed of the seven-joint loop of ``experiment fullarm`` against bare stepping of the same plant.

The loop is the experiment's pushed run (:func:`admit_course.experiments.fullarm.run_case`): the
Riccati momentum observer on seven joints (the compiled nominal model with the identified payload,
:class:`~admit_course.robot._fast_rigid_body.FastRigidBodyModel`), tared; the guarded
mass–damper–spring admittance; the proposed controller on seven joints with its networks centred
along the operator's motion and ``τ̂`` low-passed in eq. (35); Baxter's left arm, all seven joints
active, with the unknown payload; everything logged. The recording lasts 5.1 s; for a 20 s run
the reference plays it forwards, backwards, forwards, … (``q`` continuous, ``q̇`` reversed at each
turn), turning at the instant of the second half of the run where the operator is slowest (4.58 s:
every ``|q̇_d| < 0.05`` rad/s, so the reversal is no jolt), with the push repeated in every pass
at the configuration's times. The payload is
identified once, on the experiment's no-push run, before the clock starts; plant construction
and the compiled kernels' loading (warmed up once) are not timed. The warm-up checks that the
benchmark's loop is the experiment's (``run_case``): the same signals, bit for bit.

Prints, per round (``bare`` and ``loop`` back to back, alternating which goes first):

1. ``bare``: ``Baxter.step(G(q0))`` (constant torque: the payload plant's gravity at the first
   pose, so the arm stays near it) on the same plant, seven active joints, the same number of steps;
2. ``loop``: the ``simulate()`` call of the loop alone;

with wall time (``time.perf_counter``) and this process's CPU time (``time.process_time``: less
sensitive to other processes on a shared machine), the ratio ``loop / bare`` (how many bare
steps one loop step costs) and the real-time factor of the loop (simulated s per wall s; target
≥ 5), as min / median / max over the rounds, with PASS/UNMET on the median. Nothing is asserted.

    python benchmarks/fullarm_speed.py [--seconds 20] [--repeat 3]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from admit_course.experiments import admittance as expC
from admit_course.experiments import fullarm as FA
from admit_course.experiments import load_config
from admit_course.loop.simulate import simulate
from admit_course.robot.baxter import ExternalForce
from admit_course.teleop.reference import SampledReference

RTF_TARGET = 5.0   # simulated s per wall s, 20 s at 1 kHz


def looped_reference(ref: SampledReference, period_steps: int, steps: int, dt: float) -> SampledReference:
    """``ref`` played forwards then backwards over ``[0, period_steps·dt]``, for ``steps`` steps:
    the same samples as ``ref`` in the first pass (``q̇`` negated, ``q̈`` kept in a backward one)."""
    k = np.arange(steps + 1)
    m = k % (2 * period_steps)
    back = m > period_steps
    idx = np.where(back, 2 * period_steps - m, m)
    t = k * dt
    src = ref.sample(idx * dt)
    sign = np.where(back, -1.0, 1.0)[:, None]
    return SampledReference(t, src[0], sign * src[1], src[2])


def turning_step(ref: SampledReference, duration: float, dt: float) -> int:
    """The step in the second half of ``[0, duration]`` where the largest ``|q̇_d|`` is smallest."""
    k = np.arange(int(round(0.5 * duration / dt)), int(round(duration / dt)) + 1)
    qd = ref.sample(k * dt)[1]
    return int(k[np.argmin(np.abs(qd).max(axis=1))])


def pushes(cfg: dict, period: float, seconds: float) -> list:
    """The configuration's push, repeated in every pass of ``period`` s that it fits in."""
    f = cfg["force"]
    out, p = [], 0
    while f["t_end"] + p * period <= seconds + 1e-9:
        out.append(ExternalForce(tuple(f["force"]), f["t_start"] + p * period, f["t_end"] + p * period, f["link"],
                                 tuple(f["point"])))
        p += 1
    return out


def run_loop(cfg, op, bases, fit, plant, ref, forces, seconds):
    """One loop on ``plant``; returns (wall s, cpu s, result)."""
    model = FA.observer_model(plant, fit)
    obs, adm, ctl, _ = FA.loop_parts(cfg, plant, model, bases, push=False)
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(plant, ctl, ref, seconds, observer=obs, admittance=adm, forces=forces, q0=ref(0.0)[0],
                   qd0=np.zeros(plant.n))
    return time.perf_counter() - t0, time.process_time() - c0, res


def run_bare(plant, q0, tau, steps):
    plant.reset(q0)
    plant.clear_forces()
    step = plant.step
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step(tau)
    return time.perf_counter() - t0, time.process_time() - c0


def verdict(ok: bool) -> str:
    return "PASS" if ok else "UNMET"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per measurement (default 20)")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds (default 3)")
    ap.add_argument("--warmup", type=float, default=2.0, help="s of the warm-up run, checked against run_case")
    args = ap.parse_args(argv)
    cfg = load_config(FA.NAME)
    op = FA.load_operator(cfg)
    bases = FA.make_bases(cfg, op.ref)
    ident = FA.run_case(cfg, op, bases, push=False)
    keep = ident.t >= cfg["remedies"]["identification_start"]
    plant = expC.make_plant(cfg, payload=True)
    try:
        dt = plant.dt
        fit = FA.identify_payload(plant.model, cfg["uncertainty"]["payload_link"], ident.t[keep], ident["q"][keep],
                                  ident["qd"][keep], ident["tau_ext_hat_raw"][keep])
        steps = int(round(args.seconds / dt))
        period = turning_step(op.ref, cfg["duration"], dt)
        ref = looped_reference(op.ref, period, steps, dt)
        forces = pushes(cfg, period * dt, args.seconds)
        # warm-up, and the benchmark's loop is the experiment's
        _, _, res = run_loop(cfg, op, bases, fit, plant, ref, forces, args.warmup)
        exp = FA.run_case(cfg, op, bases, True, fit, duration=args.warmup)
        for key in ("q", "qd", "tau", "tau_ext_hat", "q_r"):
            if not np.array_equal(exp[key], res[key]):
                raise RuntimeError(f"the benchmark's loop differs from run_case in {key!r}: "
                                   f"max |diff| {np.max(np.abs(exp[key] - res[key])):.3g}")
        q0 = op.ref(0.0)[0]
        tau0 = plant.true_model.G(q0)
        run_bare(plant, q0, tau0, 2000)
        rows, last = [], None
        for r in range(args.repeat):
            if r % 2 == 0:
                b = run_bare(plant, q0, tau0, steps)
                *lp, last = run_loop(cfg, op, bases, fit, plant, ref, forces, args.seconds)
            else:
                *lp, last = run_loop(cfg, op, bases, fit, plant, ref, forces, args.seconds)
                b = run_bare(plant, q0, tau0, steps)
            rows.append((b, tuple(lp)))
    finally:
        plant.close()

    e = last["q"] - last["q_r"]
    print(f"fullarm loop: 7 active joints (Baxter left arm, payload), {steps} steps of dt = {dt * 1e3:g} ms "
          f"({args.seconds:g} s: the recording's first {period * dt:g} s played back and forth, {len(forces)} pushes), "
          f"{args.repeat} interleaved rounds")
    print(f"{'round':>5s} {'bare us/step':>13s} {'loop us/step':>13s} {'loop/bare':>10s} {'RTF':>6s}"
          f" | cpu: {'bare':>6s} {'loop':>6s} {'loop/bare':>9s} {'RTF':>6s}")
    ratios, rtfs, cratios, crtfs = [], [], [], []
    for r, ((tb, cb), (tl, cl)) in enumerate(rows):
        ratios.append(tl / tb)
        rtfs.append(args.seconds / tl)
        cratios.append(cl / cb)
        crtfs.append(args.seconds / cl)
        print(f"{r:5d} {1e6 * tb / steps:13.1f} {1e6 * tl / steps:13.1f} {ratios[-1]:10.2f} {rtfs[-1]:6.2f}"
              f" |      {1e6 * cb / steps:6.1f} {1e6 * cl / steps:6.1f} {cratios[-1]:9.2f} {crtfs[-1]:6.2f}")
    med = statistics.median
    print(f"ratio loop/bare (wall): min {min(ratios):.2f} median {med(ratios):.2f} max {max(ratios):.2f}; "
          f"(cpu): median {med(cratios):.2f}")
    print(f"real-time factor of the {args.seconds:g} s run (wall): min {min(rtfs):.2f} median {med(rtfs):.2f} "
          f"max {max(rtfs):.2f} (target >= {RTF_TARGET:g}x): {verdict(med(rtfs) >= RTF_TARGET)}; "
          f"(cpu time): median {med(crtfs):.2f}: {verdict(med(crtfs) >= RTF_TARGET)}")
    print(f"the timed run: clip steps {last.meta['clip_steps']}, joint-stop steps {last.meta['joint_stop_contacts']['steps']}, "
          f"max |e| {np.abs(e).max():.4f} rad")


if __name__ == "__main__":
    main()
