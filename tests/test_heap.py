"""The workers of a job's own cluster keep the collector off what they have loaded (:mod:`admit_course.loop.heap`).

:func:`settle_heap` is checked in a child process (freezing this test process's heap would change
how every later test's garbage is collected); the plugin on the workers of ``client()``'s
``LocalCluster``, and its absence on the workers of a scheduler given by its address. That the runs
compute the same numbers with it is ``tests/test_reproduce.py``'s bit-for-bit comparison of a job on
a ``LocalCluster`` with its serial run.
"""
import gc
import subprocess
import sys
import textwrap

import pytest

from admit_course.loop import studies

SETTLE = textwrap.dedent("""
    import gc, weakref
    from admit_course.loop.heap import settle_heap

    class Node:
        pass

    def cycle():
        a, b = Node(), Node()
        a.other, b.other = b, a
        return a

    gc.collect()
    garbage = cycle(); dead = weakref.ref(garbage); del garbage      # garbage already: collected by the settle
    kept = cycle(); frozen = weakref.ref(kept)                         # alive: frozen
    assert gc.get_freeze_count() == 0
    settle_heap()
    print(dead() is None, gc.get_freeze_count() > 0)
    del kept
    gc.collect()
    print(frozen() is not None)                                        # a frozen cycle stays to the process's end
    later = cycle(); young = weakref.ref(later); del later
    gc.collect()
    print(young() is None)                                             # what is made afterwards is collected as before
""")


def test_settle_heap_collects_the_garbage_then_freezes_what_is_left():
    out = subprocess.run([sys.executable, "-c", SETTLE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True", "True", "True"]


def _freeze_count() -> int:
    return gc.get_freeze_count()


def test_the_local_clusters_workers_settle_their_heap_after_each_task():
    with studies.client(workers=1) as c:
        assert list(c.run(_freeze_count).values()) == [0]       # nothing settled before a task
        assert c.submit(sum, [1, 2], pure=False).result() == 3
        (after,) = c.run(_freeze_count).values()
        assert after > 0


def test_the_workers_of_a_scheduler_given_by_address_are_left_as_they_are():
    """Workers the job does not own (a user's cluster, ``--scheduler``) may outlive it: no plugin."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                      scheduler_kwargs={"dashboard": False}) as cluster:
        with studies.client(cluster.scheduler_address) as c:
            assert c.submit(sum, [1, 2], pure=False).result() == 3
            assert list(c.run(_freeze_count).values()) == [0]


@pytest.mark.parametrize("finish", ["executing", "error", "released"])
def test_the_plugin_settles_on_a_stored_result_only(finish, monkeypatch):
    from admit_course.loop import heap

    calls = []
    monkeypatch.setattr(heap, "settle_heap", lambda: calls.append(1))
    plugin = heap.SettledHeapPlugin()
    plugin.transition("k", "ready", finish)
    assert calls == []
    plugin.transition("k", "executing", "memory")
    assert calls == [1]
