"""``python -m admit_course reproduce --out DIR``: the demo and every experiment.

Before anything runs, every experiment's configuration is validated
(:func:`admit_course.experiments.load_config`) and every output folder is checked for writing.
When the run starts, the previous ``DIR/summary.json`` and each ``DIR/<name>/metrics.json`` are
removed; each is written when its run completes (``summary.json`` last, atomically), so an
interrupted or failed rerun never leaves an old summary beside new run files: a folder without
its ``metrics.json`` did not finish.
"""
import time

from admit_course.commands import folder

HELP = "run the demo and every experiment of the paper that exists, each into DIR/<name>/"


def add_arguments(parser):
    parser.add_argument("--out", type=folder, required=True, help="output directory")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args) -> int:
    from admit_course import experiments
    from admit_course.atomic import check_writable, remove, write_json
    from admit_course.commands.demo import run_demo

    out = args.out
    configs = {name: experiments.load_config(name) for name in experiments.available()}   # all checked first
    check_writable(out, "output folder (--out)")
    for name in ["demo", *configs]:
        check_writable(out / name, "output folder")
    remove(out / "summary.json", *(out / name / "metrics.json" for name in ["demo", *configs]))
    summary = {}
    t0 = time.perf_counter()

    def one(name, fn):
        try:
            return fn()
        except BaseException:
            remove(out / name / "metrics.json")   # possibly half-written by the interrupted run
            raise

    print("reproduce: demo")
    summary["demo"] = one("demo", lambda: run_demo(out / "demo", progress=not args.quiet))
    for name, mod in experiments.available().items():
        print(f"reproduce: experiment {name}")
        summary[name] = one(name, lambda: mod.run(configs[name], out / name, progress=not args.quiet))
    write_json(out / "summary.json", summary, indent=2, default=str)
    print(f"reproduce: {len(summary)} runs in {time.perf_counter() - t0:.0f} s; summary in {out}/summary.json")
    return 0
