"""``python -m admit_course demo --out DIR``."""
from pathlib import Path

HELP = "render Baxter, run computed-torque tracking on e1 and w0, write baxter.png, tracking.png, metrics.json"


def add_arguments(parser):
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from admit_course.demo import run_demo

    m = run_demo(args.out, duration=args.duration, progress=not args.quiet)
    print(f"demo: wrote {args.out}/baxter.png, tracking.png, metrics.json; "
          f"RMS error {['%.2e' % v for v in m['rms_error_rad']]} rad, real-time factor {m['real_time_factor']:.1f}")
    return 0
