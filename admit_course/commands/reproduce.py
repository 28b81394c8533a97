"""``python -m admit_course reproduce --out DIR``: the demo and every experiment."""
import json
import time
from pathlib import Path

HELP = "run the demo and every experiment of the paper that exists, each into DIR/<name>/"


def add_arguments(parser):
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args) -> int:
    from admit_course import experiments
    from admit_course.commands.demo import run_demo

    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    summary = {}
    t0 = time.perf_counter()
    print("reproduce: demo")
    summary["demo"] = run_demo(out / "demo", progress=not args.quiet)
    for name, mod in experiments.available().items():
        print(f"reproduce: experiment {name}")
        config = experiments.load_config(name)
        (out / name).mkdir(parents=True, exist_ok=True)
        summary[name] = mod.run(config, out / name, progress=not args.quiet)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"reproduce: {len(summary)} runs in {time.perf_counter() - t0:.0f} s; summary in {out}/summary.json")
    return 0
