"""The workers of a job's own cluster keep Python's garbage collector off what they have loaded for good.

A worker process of the main job's ``LocalCluster`` holds about 185 000 objects that live as long
as it does once its first run is over: the modules of NumPy, SciPy, PyBullet and the package, and
numba's typing and dispatch tables of every compiled kernel it has loaded. CPython's cyclic
collector walks all of them at every full (generation-2) collection, which the runs' own
allocations set off every few seconds, and once more when the interpreter exits: on a 2-core
machine 0.15-0.3 s a walk, one to two seconds of CPU in each worker over the main job, and 0.6-0.9 s
at every close of the cluster, which waits for its workers to exit.

:func:`settle_heap` collects what is garbage now and moves every object left into the collector's
permanent generation (:func:`gc.freeze`), which it never walks again; objects made afterwards are
collected as before. What is frozen is what the process keeps anyway: an object of it that later
becomes cyclic garbage stays until the process ends (one freed by its reference count is freed at
once, as always). So it is done only in processes that end with the job: the workers of the
``LocalCluster`` that :func:`admit_course.loop.studies.client` starts, after each task
(:class:`SettledHeapPlugin`); never the workers of a scheduler given by address (``--scheduler``),
the process that runs the job, nor a notebook's kernel. Nothing a run computes depends on when the
collector runs (``tests/test_reproduce.py`` compares a job on such a cluster with its serial run bit
for bit).
"""
from __future__ import annotations

import gc

from distributed import WorkerPlugin

__all__ = ["settle_heap", "SettledHeapPlugin"]


def settle_heap() -> None:
    """Collect this process's cyclic garbage, then freeze every object that is left
    (:func:`gc.freeze`): the collector's later collections, and the one at exit, skip them."""
    gc.collect()
    gc.freeze()


class SettledHeapPlugin(WorkerPlugin):
    """A worker plugin that settles the worker's heap (:func:`settle_heap`) each time a task's
    result is stored: what the task imported and loaded is frozen; the task's own garbage is
    collected first. Registered on the ``LocalCluster``'s workers only (they exit with the job)."""

    name = "admit-course-settled-heap"

    def transition(self, key, start, finish, **kwargs):
        if finish == "memory":
            settle_heap()
