"""Many closed-loop runs at once: a parallel map of the runner over a study's tasks, on dask.distributed.

:func:`map_runs` computes ``[fn(task) for task in tasks]`` as `dask.distributed <https://distributed.dask.org>`_
tasks, on a ``LocalCluster`` of single-threaded processes or an existing scheduler (:func:`client`); the
robustness, ablation and tracking studies map :func:`admit_course.loop.simulate.simulate`-based runs with it.

The ``LocalCluster``'s worker processes run without what only dask's dashboard reads (none is served):
a worker's statistical profiler samples the running task's stack every 10 ms and the event loop's health
tick fires every 20 ms, each taking the interpreter's lock from the run it watches; and they start
without dask's ``MALLOC_TRIM_THRESHOLD_=65536``, under which glibc hands freed memory back to the
system at once and takes it back page by page (a 4 s robustness run: about 0.06 s more in the kernel,
out of 0.5 s) (:data:`QUIET_WORKERS`). A run computes the same numbers either way.

Each worker of that ``LocalCluster`` settles its heap after every task
(:class:`~admit_course.loop.heap.SettledHeapPlugin`): the 185 000 or so objects its first run loads
for good (the libraries' modules, numba's tables of the kernels) leave the garbage collector's full
collections, which would walk them again every few seconds of runs and once more at the worker's
exit, which the cluster's close waits for (after a robustness study, 0.6-0.9 s a close without it,
0.1 s with it). The workers of a scheduler given by address (``--scheduler``) are left as they are:
they are not this job's to settle.

While a ``LocalCluster`` runs, this process's BLAS uses one thread, as its workers' do (dask starts
them with ``OPENBLAS_NUM_THREADS=1``): the cluster's processes already take every core, and an
OpenBLAS worker thread of this process (the studies' fits, figures and files run here) spins for
about 0.1 s after each call it shares, on a core a run needs (about 20 s of CPU in the main job's
two minutes). The numbers are the same (``tests/test_reproduce.py`` compares the job with its
serial run bit for bit).
"""
from __future__ import annotations

import logging
from contextlib import contextmanager

__all__ = ["QUIET_WORKERS", "client", "map_runs", "run_all"]

#: dask settings of the ``LocalCluster`` that :func:`client` starts: the dashboard's instruments off or
#: slowed, the memory checks once a second (its workers also start with glibc's own trimming of freed memory)
QUIET_WORKERS = {
    "distributed.worker.profile.enabled": False,              # 10 ms stack samples of the running task
    "distributed.admin.tick.interval": "1s",                  # event-loop health tick (20 ms)
    "distributed.admin.system-monitor.interval": "2s",        # CPU and memory samples for the dashboard (500 ms)
    "distributed.worker.memory.monitor-interval": "1s",       # a worker's memory against its limit (100 ms)
}


@contextmanager
def client(scheduler: str | None = None, workers: int = 2, timeout: float = 5.0):
    """A ``distributed.Client``: of a new ``LocalCluster`` of ``workers`` single-threaded processes
    (``scheduler=None``), or connected to the scheduler at ``scheduler``.

    An unreachable scheduler is a :class:`RuntimeError` naming the address after ``timeout``
    seconds (never a hang).
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is None:
        if not (isinstance(workers, int) and workers >= 1):
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        # the settings are read when the scheduler and the workers start (each worker is handed the
        # configuration and environment it is spawned with)
        environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ"), MALLOC_TRIM_THRESHOLD_=None)
        with dask.config.set({**QUIET_WORKERS, "distributed.nanny.pre-spawn-environ": environ}):
            # no dashboard, and the scheduler's HTTP endpoint on a free port: LocalClusters started side
            # by side (several users of one machine) do not compete for dask's default port 8787
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR)
        from threadpoolctl import threadpool_limits

        from admit_course.loop.heap import SettledHeapPlugin

        with cluster, Client(cluster) as c, threadpool_limits(limits=1, user_api="blas"):
            # the workers exit with the cluster: each keeps the collector off what its tasks loaded
            c.register_plugin(SettledHeapPlugin())
            yield c
        return
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ValueError(f"--scheduler must be an address such as tcp://127.0.0.1:8786, got {scheduler!r}")
    shared = _open_client(scheduler)
    if shared is not None:
        # this process already has a client of that scheduler (the job's, while its parts run in
        # threads): one client for all of them, left open for its owner (several clients of one
        # process, each closed when its part ends, can leave another's results undelivered)
        yield shared
        return
    try:
        c = Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise RuntimeError(f"cannot reach the dask scheduler at {scheduler!r} within {timeout:g} s "
                           f"({type(exc).__name__}: {exc}); start one (`dask scheduler`) or leave out --scheduler "
                           f"to run on a LocalCluster") from None
    try:
        yield c
    finally:
        c.close()


def _open_client(address: str):
    """The running client of this process connected to the scheduler at ``address``, or ``None``."""
    from distributed import default_client

    try:
        c = default_client()
    except ValueError:
        return None
    try:
        same = c.status == "running" and c.scheduler is not None and c.scheduler.address == address
    except AttributeError:
        return None
    return c if same else None


def map_runs(fn, tasks: list, scheduler: str | None = None, workers: int = 2, progress: bool = True,
             desc: str = "runs", priority: int = 0) -> list:
    """``[fn(task) for task in tasks]``, computed as dask.distributed tasks (:func:`client`), in
    the order of ``tasks``, with a progress bar over the completed runs. ``fn`` must be importable
    (a module-level function) and ``tasks`` picklable. A task's exception is raised here.

    ``priority``: dask's priority of these tasks on a shared cluster (higher first; tasks of equal
    priority start in the order they were submitted): a run that others wait for goes first."""
    from distributed import as_completed

    tasks = list(tasks)
    if not tasks:
        return []
    with client(scheduler, workers) as c:
        futures = c.map(fn, tasks, pure=False, priority=priority)
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(tasks)
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(tasks), unit="run", desc=desc)
        try:
            # this client's own event loop: by default as_completed follows the process's default
            # client, which on a shared cluster may be another thread's, closed when its part ends
            for fut in as_completed(futures, loop=c.loop):
                out[index[fut.key]] = fut.result()
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    return out


def run_all(fn, tasks: list, scheduler: str | None = None, progress: bool = False, desc: str = "runs",
            priority: int = 0) -> list:
    """``[fn(task) for task in tasks]``: one after the other in this process (``scheduler=None``),
    or as tasks on the dask cluster of ``scheduler`` (:func:`map_runs`, with ``priority``). Both give the same list:
    each run computes the same thing from the same task wherever it runs."""
    tasks = list(tasks)
    if scheduler is None:
        if not progress:
            return [fn(task) for task in tasks]
        from tqdm.auto import tqdm

        return [fn(task) for task in tqdm(tasks, unit="run", desc=desc)]
    return map_runs(fn, tasks, scheduler=scheduler, progress=progress, desc=desc, priority=priority)
