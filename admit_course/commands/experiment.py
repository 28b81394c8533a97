"""``python -m admit_course experiment NAME --out DIR``: one experiment of the paper's §IV."""
import json
from pathlib import Path

HELP = "run one experiment (figures + metrics.json); see `experiment --list`"


def add_arguments(parser):
    parser.add_argument("name", nargs="?", help="experiment name")
    parser.add_argument("--out", type=Path, help="output directory")
    parser.add_argument("--config", type=Path, help="TOML configuration (default: data/experiments/NAME.toml)")
    parser.add_argument("--list", action="store_true", help="list the experiments and exit")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--backend", choices=("numba", "numpy"), default="numba",
                        help="the neural controllers' step: compiled (numba, default) or the readable "
                             "admit_course.control.law (numpy)")


def run(args) -> int:
    from admit_course import experiments

    if not args.list and not args.name:
        raise ValueError("name an experiment (or --list); available: " + ", ".join(experiments.available()))
    if args.list:
        for name, mod in experiments.available().items():
            doc = (mod.__doc__ or "").strip().splitlines()
            print(f"{name:16s} {doc[0] if doc else ''}")
        return 0
    if args.out is None:
        raise ValueError("--out DIR is required")
    mod = experiments.get(args.name)
    config = experiments.load_config(args.config if args.config else args.name)
    config["backend"] = args.backend
    args.out.mkdir(parents=True, exist_ok=True)
    metrics = mod.run(config, args.out, progress=not args.quiet)
    print(json.dumps(metrics, indent=1)[:2000])
    print(f"experiment {args.name}: wrote {args.out}/metrics.json")
    return 0
