"""How many pytest-xdist workers ``-n auto`` starts (tests/conftest.py)."""
import os

import conftest


def test_auto_starts_one_worker_more_than_the_cores(monkeypatch):
    monkeypatch.delenv("PYTEST_XDIST_AUTO_NUM_WORKERS", raising=False)
    assert conftest.pytest_xdist_auto_num_workers(None) == len(os.sched_getaffinity(0)) + 1


def test_the_environment_variable_still_sets_the_number(monkeypatch):
    monkeypatch.setenv("PYTEST_XDIST_AUTO_NUM_WORKERS", "1")
    assert conftest.pytest_xdist_auto_num_workers(None) is None    # pytest-xdist reads it then
