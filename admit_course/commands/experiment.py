"""``python -m admit_course experiment NAME --out DIR``: one experiment of the paper's §IV.

The configuration (``--config FILE.toml``, default ``data/experiments/NAME.toml``) is validated
against NAME's schema (:mod:`admit_course.experiments.schema`), the memory its runs will log
estimated against the machine (naming ``duration``; :func:`admit_course.checks.run_budget`) and
``--out`` checked for writing before anything runs or is removed. A previous ``DIR/metrics.json`` is removed when the run starts and written
(atomically) when it has completed: an interrupted or failed run leaves none.
"""
import json
from pathlib import Path

from admit_course.commands import folder

HELP = "run one experiment (figures + metrics.json); see `experiment --list`"
#: most runs --runs may ask for (a robustness study of 100,000 short runs is hours on a cluster)
MAX_RUNS = 100_000


def add_arguments(parser):
    parser.add_argument("name", nargs="?", help="experiment name")
    parser.add_argument("--out", type=folder, help="output directory")
    parser.add_argument("--config", type=Path, help="TOML configuration (default: data/experiments/NAME.toml)")
    parser.add_argument("--list", action="store_true", help="list the experiments and exit")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--backend", choices=("numba", "numpy"), default=None,
                        help="the neural controllers' step (and, where an experiment has them, the observer's, the "
                             "admittance's and the estimate low-pass's): compiled (numba, default) or the readable "
                             "forms, e.g. admit_course.control.law (numpy); overrides the configuration's backend")
    parser.add_argument("--runs", type=int, default=None, metavar="N",
                        help="robustness: number of runs (replaces the configuration's)")
    parser.add_argument("--recording", default=None, metavar="NAME",
                        help="teleop: the recording to run (one with a [mapping.NAME] section; default the "
                             "configuration's)")
    parser.add_argument("--check", action="store_true",
                        help="exit with status 1 when a line of metrics.json's acceptance is false")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="a running dask scheduler that takes the experiment's runs as tasks, e.g. "
                             "tcp://127.0.0.1:8786 (without it: ablation, observers and robustness start a "
                             "LocalCluster; tracking, admittance and teleop run in this process)")


def runs_held(mod, config: dict) -> int:
    """How many runs of ``config["duration"]`` an experiment keeps in memory at once, from what it
    declares: its ``RUNS_HELD``, else its controllers x scenarios (Experiment B), its cases and an
    identification run (Experiment C), else one per worker process (``workers``), else one."""
    held = getattr(mod, "RUNS_HELD", None)
    if isinstance(held, int) and held >= 1:
        return held
    controllers, scenarios, cases = (getattr(mod, a, None) for a in ("CONTROLLERS", "SCENARIOS", "CASES"))
    if controllers and scenarios:
        return len(controllers) * len(scenarios)
    if cases:
        return len(cases) + 1
    workers = config.get("workers")
    return workers if isinstance(workers, int) and workers >= 1 else 1


#: runs one command of each experiment makes with its shipped configuration (counted from the
#: saved runs of a full ``reproduce``); robustness makes its configuration's ``runs`` (``--runs``)
RUNS_MADE = {"tracking": 9, "admittance": 13, "ablation": 26, "observers": 18, "teleop": 50}


def runs_made(name: str, mod, config: dict) -> int:
    """How many runs of ``config["duration"]`` the command makes in all (for its time estimate):
    the configuration's ``runs`` if it has one, else :data:`RUNS_MADE`, else :func:`runs_held`."""
    runs = config.get("runs")
    if isinstance(runs, int) and not isinstance(runs, bool) and runs >= 1:
        return runs
    return max(RUNS_MADE.get(name, 1), runs_held(mod, config))


def network_centres(config: dict) -> int:
    """The RBF centres of the controller's networks a configuration lays (``s_M`` and ``s_C``:
    ``nodes_q^n + nodes_q^n nodes_qd^n`` for n active joints), the largest of its network sections;
    0 without one."""
    active = config.get("active")
    n = len(active) if isinstance(active, list) else 0
    best = 0
    controller = config.get("controller")
    for net in (config.get("network"), controller.get("network") if isinstance(controller, dict) else None):
        if n and isinstance(net, dict) and isinstance(net.get("nodes_q"), int) and isinstance(net.get("nodes_qd"), int):
            best = max(best, net["nodes_q"] ** n * (1 + net["nodes_qd"] ** n))
    return best


def _check_budget(name: str, mod, config: dict, source, scheduler=None, runs=None) -> None:
    """The runs' memory and time estimates against the machine (:func:`admit_course.checks.run_budget`),
    naming the configuration's ``duration`` key, before any output is touched: the logs of the
    runs held at once must fit in half of the memory available, and the runs, spread over the
    configuration's ``workers``, must be estimated at most 24 h (not checked with a cluster's
    ``--scheduler``, whose size is not known here)."""
    import math

    from admit_course.checks import MAX_WALL_S, run_budget

    duration = config.get("duration")
    if isinstance(duration, (int, float)) and not isinstance(duration, bool):
        active = config.get("active")
        workers = config.get("workers")
        run_budget(duration, f"{source}: duration", runs=runs_held(mod, config),
                   joints=len(active) if isinstance(active, list) and active else 2, experiment=name,
                   total_runs=runs if runs is not None else runs_made(name, mod, config),
                   parallel=workers if isinstance(workers, int) and workers >= 1 else 1,
                   centres=network_centres(config),
                   runs_key="runs (--runs)" if "runs" in config or runs is not None else None,
                   max_wall_s=math.inf if scheduler else MAX_WALL_S,
                   error=ValueError)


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
    from admit_course.atomic import check_writable, remove, write_json

    mod = experiments.get(args.name)
    if args.runs is not None and not 1 <= args.runs <= MAX_RUNS:
        raise ValueError(f"--runs must be a whole number from 1 to {MAX_RUNS:,}, got {args.runs}")
    if args.scheduler is not None and not args.scheduler.strip():
        raise ValueError("--scheduler must name a dask scheduler's address (e.g. tcp://127.0.0.1:8786), got ''")
    extra = {k: v for k, v in (("runs", args.runs), ("scheduler", args.scheduler),
                               ("recording", getattr(args, "recording", None))) if v is not None}
    import inspect
    unknown = sorted(set(extra) - set(inspect.signature(mod.run).parameters))
    if unknown:
        raise ValueError(f"--{unknown[0]} does not apply to experiment {args.name!r}")
    if args.config:   # checked against NAME's schema, whatever the file is called
        config = experiments.load_config(args.config, experiment=args.name)
    else:
        config = experiments.load_config(args.name)
    config, size = experiments.job_size(config, full=True, name=args.name)   # as written, not the main job's size
    config["backend"] = args.backend or config.get("backend", "numba")   # --backend over the configuration's
    source = args.config or getattr(mod, "CONFIG", None) or f"the configuration of {args.name}"
    _check_budget(args.name, mod, config, source, scheduler=args.scheduler, runs=args.runs)
    check_writable(args.out, "output folder (--out)")
    metrics_path = args.out / "metrics.json"
    remove(metrics_path)
    try:
        metrics = {**mod.run(config, args.out, progress=not args.quiet, **extra), "size": size}
        write_json(metrics_path, metrics, indent=2, default=str)   # complete, and the last file written
    except BaseException as exc:
        remove(metrics_path)   # possibly half-written by the interrupted run
        if isinstance(exc, (ValueError, RuntimeError)) and not isinstance(exc.__cause__ or exc.__context__, KeyboardInterrupt):
            # a value of the configuration that fails only once the experiment runs: say which file
            kind = ValueError if isinstance(exc, ValueError) else RuntimeError
            raise kind(f"{source}: experiment {args.name!r} stopped: {exc}") from exc
        raise
    print(json.dumps(metrics, indent=1, default=str)[:2000])
    print(f"experiment {args.name}: wrote {args.out}/metrics.json")
    if getattr(args, "check", False):
        failed = [k for k, v in (metrics.get("acceptance") or {}).items() if isinstance(v, dict) and not v.get("ok")]
        if failed:
            print(f"experiment {args.name}: {len(failed)} acceptance line(s) false: {', '.join(failed)}")
            return 1
        print(f"experiment {args.name}: every acceptance line holds")
    return 0
