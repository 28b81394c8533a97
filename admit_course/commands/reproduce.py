"""``python -m admit_course reproduce --out DIR``: the demo and every experiment, on every core.

The job's parts (the demo and each experiment of :func:`admit_course.experiments.available`) are
`dask.distributed <https://distributed.dask.org>`_ tasks on one cluster: a ``LocalCluster`` of
``--workers`` single-threaded processes (default: one per core), or an existing cluster
(``--scheduler ADDRESS``). A part whose ``run`` takes a ``scheduler`` (an experiment of several
runs: Experiments B and C, the observer benchmark, the ablation, the robustness study) spreads its
runs over the same cluster as tasks of their own, so that both cores stay busy to the end; a part
of one run is one task. ``--serial`` runs the parts one after the other in this process
(:func:`serial_arguments`): the reference the parallel job equals bit for bit (every saved signal,
every number of every ``metrics.json``), since each part computes the same thing from the same
configuration wherever it runs. One progress bar counts the finished parts.

The main job runs the paper's experiments (the demo, tracking, admittance and the teleop
capstone's runs) at their configurations' size, and the studies that are not the paper's figures
(the ablation, the observer benchmark, the robustness study, and the capstone's sensitivity and
bandwidth tables, its rho_inf sweep and contact study) at the size of their configuration's
``[main_job]`` table (fewer runs, draws or points; :func:`admit_course.experiments.job_size`),
sized for the main job's target of two minutes on two idle cores
(``benchmarks/reproduce_speed.py`` measures it); ``--full`` runs every configuration as written.
Each experiment's ``metrics.json`` (and its entry of ``summary.json``) holds ``size``: ``"full"``,
or ``"main job"`` with every changed key's main-job and full values; ``summary.json``'s ``job``
says which parts were sized.

``--only NAME ...`` runs those parts alone; the other parts' folders are left as they are and
their entries of a previous ``summary.json`` kept.

Before anything runs, every experiment's configuration is validated
(:func:`admit_course.experiments.load_config`) and every output folder is checked for writing.
When the run starts, the previous ``DIR/summary.json`` and each part's ``DIR/<name>/metrics.json``
are removed; each is written when its part completes (``summary.json`` last, atomically), so an
interrupted or failed rerun never leaves an old summary beside new run files: a folder without
its ``metrics.json`` did not finish.
"""
from __future__ import annotations

import argparse
import copy
import inspect
import json
import os
import time
from pathlib import Path

from admit_course.commands import folder

HELP = "run the demo and every experiment of the paper that exists, each into DIR/<name>/, on every core"

#: Rough cost of each part on one core in the main job, s (an ordering, not a measurement to rely
#: on): the longest parts go to the cluster first; a part not listed comes after these, in name order.
EXPECTED_S = {"teleop": 90.0, "tracking": 50.0, "admittance": 48.0, "ablation": 29.0, "observers": 20.0,
              "robustness": 8.0, "demo": 4.0}


def add_arguments(parser):
    parser.add_argument("--out", type=folder, required=True, help="output directory")
    parser.add_argument("--only", nargs="+", metavar="NAME",
                        help="run only these parts (demo or experiment names); the others' folders are left alone")
    parser.add_argument("--full", action="store_true",
                        help="run the studies (ablation, observers, robustness, the capstone's tables) at their "
                             "configurations' full size (the main job runs them at their [main_job] size: fewer "
                             "runs, draws or points)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on the dask cluster of this scheduler (e.g. tcp://127.0.0.1:8786) instead of a "
                             "LocalCluster")
    parser.add_argument("--workers", type=_positive_int, default=None,
                        help="processes of the LocalCluster (default: one per core)")
    parser.add_argument("--serial", action="store_true", help="run the parts one after the other in this process")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _positive_int(value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value!r}")
    return n


def default_workers() -> int:
    """One process per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:   # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


# ------------------------------------------------------------------ the parts
def _is_study(mod) -> bool:
    """A part that spreads its own runs over a dask cluster: its ``run`` takes ``scheduler``
    (the experiments with several runs; a part with one run is one task)."""
    return "scheduler" in inspect.signature(mod.run).parameters


def _run_task(fn, args: tuple, kwargs: dict, size: dict | None = None):
    """One part (a module-level function, so that a dask task can carry it; ``fn`` travels with it).
    An experiment's part (``size``: its :func:`~admit_course.experiments.job_size` record) returns its
    metrics with ``size`` added and writes them as ``DIR/<name>/metrics.json``, as the ``experiment``
    command writes them: the file says which size ran."""
    metrics = fn(*args, **kwargs)
    if size is None:
        return metrics
    from admit_course.atomic import write_json

    metrics = {**metrics, "size": size}
    write_json(Path(args[1]) / "metrics.json", metrics, indent=2, default=str)
    return metrics


class _Part:
    """One part of the job: what it calls, whether it is a study (its runs as tasks), and the
    record of its size (an experiment's; ``None`` for the demo)."""

    def __init__(self, name: str, fn, args: tuple, kwargs: dict, study: bool, size: dict | None):
        self.name, self.fn, self.args, self.kwargs, self.study, self.size = name, fn, args, kwargs, study, size

    @property
    def sized(self) -> dict:
        """What the main job changed of this part's configuration (``{}``: it runs as configured)."""
        return (self.size or {}).get("changed", {})


def parts(out: Path, configs: dict, names: list[str], full: bool, extra: dict | None = None) -> list[_Part]:
    """The job's parts in ``names``' order (the functions looked up now: what is called is what
    the modules hold when the job starts). ``extra``: part name -> keyword arguments added to its
    call (a reduced job: ``{"tracking": {"duration": 1.0}}``)."""
    extra = extra or {}
    from admit_course import experiments
    from admit_course.commands import demo

    found = experiments.available()
    out_parts = []
    for name in names:
        if name == "demo":
            out_parts.append(_Part("demo", demo.run_demo, (out / "demo",), {"progress": False, **extra.get("demo", {})},
                                   False, None))
            continue
        mod = found[name]
        config, size = experiments.job_size(configs[name], full, name)
        kwargs = {"progress": False, **extra.get(name, {})}
        out_parts.append(_Part(name, mod.run, (config, out / name), kwargs, _is_study(mod), size))
    return out_parts


# ------------------------------------------------------------------ running them
def serial_arguments(fn) -> dict:
    """What makes a part run its runs in this process: ``serial=True`` where its ``run`` takes it
    (the studies, which start a cluster of their own without a scheduler); nothing for a part whose
    runs go one after the other here when it is given no scheduler (Experiments B and C, teleop)."""
    return {"serial": True} if "serial" in inspect.signature(fn).parameters else {}


def run_serial(job: list[_Part], done) -> dict:
    """Every part in this process, one after the other (:func:`serial_arguments`)."""
    results = {}
    for part in job:
        kwargs = dict(part.kwargs, **serial_arguments(part.fn)) if part.study else part.kwargs
        results[part.name] = _run_task(part.fn, part.args, kwargs, part.size)
        done(part)
    return results


def run_parallel(job: list[_Part], done, scheduler: str | None, workers: int) -> dict:
    """Every part on one dask cluster: a part of several runs in a thread of this process, its
    runs as tasks on the cluster; every other part one task; the longest parts (:data:`EXPECTED_S`)
    handed out first. A part that fails does
    not stop the others (their results stay, each with its ``metrics.json``); the first failure is
    raised once every part has ended. An interrupt (Ctrl-C) cancels everything at once."""
    from concurrent.futures import ThreadPoolExecutor, as_completed

    from admit_course.experiments.robustness import client

    with client(scheduler, workers) as c:
        address = c.scheduler.address
        tasks = sorted((p for p in job if not p.study), key=lambda p: (-EXPECTED_S.get(p.name, 0.0), p.name))
        futures = []
        pool = ThreadPoolExecutor(max_workers=max(1, len(job)))
        try:
            waiting = {}
            for part in tasks:   # submitted first, longest first: the studies' many short runs fill in around them
                fut = c.submit(_run_task, part.fn, part.args, part.kwargs, part.size, pure=False)
                futures.append(fut)
                waiting[pool.submit(fut.result)] = part
            for part in sorted((p for p in job if p.study), key=lambda p: (-EXPECTED_S.get(p.name, 0.0), p.name)):
                # the longest first: their runs are queued first (dask starts equal priorities in order)
                waiting[pool.submit(_run_task, part.fn, part.args, dict(part.kwargs, scheduler=address), part.size)] = part
            results, failed = {}, []
            for fut in as_completed(waiting):
                part = waiting[fut]
                try:
                    results[part.name] = fut.result()
                except Exception as exc:   # noqa: BLE001 - raised below, once the other parts have ended
                    failed.append((part, exc))
                    continue
                done(part)
            if failed:
                raise PartsFailed(failed)
            return {p.name: results[p.name] for p in job}
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
        finally:
            pool.shutdown(wait=False, cancel_futures=True)


class PartsFailed(Exception):
    """Parts of a parallel job that raised: ``failed`` = [(part, exception)], in the order they ended."""

    def __init__(self, failed):
        self.failed = failed
        super().__init__("; ".join(f"{p.name}: {e}" for p, e in failed))


def _previous_summary(path: Path) -> dict:
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return old if isinstance(old, dict) else {}


def run(args) -> int:
    from admit_course import experiments
    from admit_course.atomic import check_writable, remove, write_json

    out = args.out
    every = ["demo", *experiments.available()]
    names = every
    if args.only:
        unknown = [n for n in args.only if n not in every]
        if unknown:
            raise ValueError(f"--only: unknown part(s) {', '.join(map(repr, unknown))}; the parts are {', '.join(every)}")
        names = [n for n in every if n in set(args.only)]
    if args.serial and (args.scheduler or args.workers):
        raise ValueError("--serial runs in this process: it takes neither --scheduler nor --workers")
    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers sizes the LocalCluster: with --scheduler the cluster has its own workers")
    configs = {name: experiments.load_config(name) for name in names if name != "demo"}   # all checked first
    check_writable(out, "output folder (--out)")
    for name in names:
        check_writable(out / name, "output folder")
    kept = {k: v for k, v in _previous_summary(out / "summary.json").items() if k not in names and k in every} \
        if args.only else {}
    remove(out / "summary.json", *(out / name / "metrics.json" for name in names))
    job = parts(out, configs, names, args.full)
    workers = args.workers or default_workers()
    where = "in this process" if args.serial else (f"on the dask cluster at {args.scheduler}" if args.scheduler
                                                   else f"on a LocalCluster of {workers} processes")
    sized = {p.name: p.sized for p in job if p.sized}
    print(f"reproduce: {', '.join(names)} {where}"
          + (f"; the main job's size (data/experiments/<name>.toml [main_job]; --full: as configured) of "
             f"{', '.join(sized)}" if sized else ""))
    t0 = time.perf_counter()
    bar = None
    if not args.quiet:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(job), unit="part", desc="reproduce")

    finished = {}   # part -> seconds from the job's start to its end (in a serial job their differences are each part's time)

    def done(part):
        finished[part.name] = round(time.perf_counter() - t0, 1)
        if bar is not None:
            bar.set_postfix_str(part.name, refresh=False)
            bar.update(1)

    try:
        if args.serial:
            summary = run_serial(job, done)
        else:
            summary = run_parallel(job, done, args.scheduler, workers)
    except BaseException as exc:
        # a part that did not finish may have half-written its metrics.json: every unfinished part's goes
        remove(*(out / name / "metrics.json" for name in names if name not in finished))
        if isinstance(exc, PartsFailed):
            if len(exc.failed) > 1:
                print("reproduce: failed: " + "; ".join(f"{p.name} ({type(e).__name__}: {e})" for p, e in exc.failed))
            raise exc.failed[0][1] from None   # the first failure, as a serial run raises it
        raise
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t0
    summary = {**kept, **summary}
    summary = {k: summary[k] for k in every if k in summary}
    summary["job"] = {"parts": names, "full": bool(args.full), "sized": sized, "elapsed_s": round(elapsed, 1),
                      "finished_s": {k: finished[k] for k in names if k in finished}, "where": where}
    write_json(out / "summary.json", summary, indent=2, default=str)
    print(f"reproduce: {len(names)} parts in {elapsed:.0f} s; summary in {out}/summary.json")
    return 0
