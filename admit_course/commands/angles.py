"""``python -m admit_course angles INPUT --out OUT.csv [--arm right|left] [--rate HZ]``.

Runs the teleoperation front end (:func:`admit_course.teleop.pipeline.teleop_trajectory`) on a skeleton
recording (any format of :mod:`admit_course.teleop.skeleton`) and writes a CSV with a header line:
``t`` (s), the seven human angles by name (rad), the seven Baxter targets ``s0 ... w2`` (rad),
then their velocities (``<name>_vel``, rad/s), at ``--rate`` Hz. ``--missing`` and ``--causal``
choose the conditioning (:mod:`admit_course.teleop.conditioning`), ``--report`` writes the front end's
report (gaps bridged, clipping, bounds) as JSON. A file that cannot be read exits with status 2
and one line naming the file, the line/frame and the joint.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

HELP = "Kinect skeleton recording -> human arm angles and Baxter joint targets (CSV)"
#: largest output the command writes (rows): 10 million rows of 29 columns is about 2 GB in memory
MAX_ROWS = 10_000_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", type=Path, help="skeleton recording (Kinect CSV, NTU .skeleton, or data/recordings format)")
    parser.add_argument("--out", type=Path, required=True, help="output CSV path")
    parser.add_argument("--arm", choices=("right", "left"), default="right", help="Baxter arm (and operator arm); default right")
    parser.add_argument("--rate", type=float, default=100.0, help="output rate in Hz (default 100)")
    parser.add_argument("--format", dest="fmt", choices=("kinect_csv", "ntu", "admit"), default=None,
                        help="input format (default: detected)")
    parser.add_argument("--missing", choices=("interpolate", "hold", "drop"), default="interpolate",
                        help="how invalid angles (untracked joints, degenerate geometry) are bridged")
    parser.add_argument("--causal", action="store_true", help="causal Kalman filter instead of the RTS smoother")
    parser.add_argument("--report", type=Path, default=None, help="also write the front end's report (JSON)")


def columns() -> list[str]:
    from admit_course.teleop.geometry import ANGLE_NAMES
    from admit_course.robot.urdf import ARM_JOINTS

    names = list(ANGLE_NAMES) + list(ARM_JOINTS)
    return ["t"] + names + [f"{n}_vel" for n in names]


def run(args) -> int:
    from admit_course.teleop.skeleton import load_recording
    from admit_course.teleop.pipeline import teleop_trajectory

    if not (np.isfinite(args.rate) and args.rate > 0):
        raise ValueError(f"--rate must be a positive number of Hz, got {args.rate}")
    if args.out.resolve() == args.input.resolve():
        raise ValueError(f"--out {args.out} is the input file; choose another path")
    rec = load_recording(args.input, args.fmt)
    rows = (rec.t[-1] - rec.t[0]) * args.rate + 1
    if rows > MAX_ROWS:
        raise ValueError(f"--rate {args.rate:g} Hz gives {rows:.3g} rows for {rec.t[-1] - rec.t[0]:.1f} s; "
                         f"at most {MAX_ROWS:,} (lower the rate)")
    traj = teleop_trajectory(rec, arm=args.arm, rate=args.rate, missing=args.missing, smoother=not args.causal)
    data = np.column_stack([traj.t, traj.human, traj.q, traj.human_d, traj.qd])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(args.out, data, delimiter=",", header=",".join(columns()), comments="", fmt="%.6f")
    r = traj.report
    if args.report is not None:
        import json

        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(json.dumps(r, indent=1))
    print(f"{args.input}: {r['frames']} frames, {r['duration']:.2f} s -> {args.out} "
          f"({len(traj.t)} rows at {args.rate:g} Hz); {r['clip_summary']}; "
          f"{r['n_issues']} invalid angle samples bridged")
    return 0
