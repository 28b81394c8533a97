"""How many pytest-xdist workers ``-n auto`` starts (the hook in tests/conftest.py)."""
import os
from pathlib import Path

import pytest

CONFTEST = Path(__file__).with_name("conftest.py").resolve()


@pytest.fixture
def hook(request):
    """The hook as pytest registered it, from the suite's own conftest.py (other folders have theirs)."""
    for plugin in request.config.pluginmanager.get_plugins():
        if Path(getattr(plugin, "__file__", None) or "/").resolve() == CONFTEST:
            return plugin.pytest_xdist_auto_num_workers
    raise AssertionError(f"{CONFTEST} is not a registered plugin")


def test_auto_starts_one_worker_more_than_the_cores(hook, monkeypatch):
    monkeypatch.delenv("PYTEST_XDIST_AUTO_NUM_WORKERS", raising=False)
    assert hook(None) == len(os.sched_getaffinity(0)) + 1


def test_the_environment_variable_still_sets_the_number(hook, monkeypatch):
    monkeypatch.setenv("PYTEST_XDIST_AUTO_NUM_WORKERS", "1")
    assert hook(None) is None    # pytest-xdist reads it then
