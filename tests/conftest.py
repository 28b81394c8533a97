"""Shared fixtures: one Baxter plant per test module (loading it takes about a second); the order in
which pytest-xdist hands the test files to its workers."""
import os

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# Wall time of the longest files (a test module, or a notebook run whole under nbval), in seconds, on
# 2 cores with the suite's three workers beside each other. ``--dist loadfile`` runs each file whole on
# one worker, in the order the workers collected them (``--no-loadscope-reorder``); the longest go
# first (longest-processing-time order), so the suite does not end waiting on a long file started
# last while the other workers are idle. Files not listed take their collection order after these.
# Only the order depends on this table: every test runs, whatever its entry says.
EXPECTED_SECONDS = {
    "tests/test_grading.py": 168, "tests/test_book.py": 116,
    "notebooks/09_admittance_experiment.ipynb": 67, "notebooks/08_tracking_experiment.ipynb": 60,
    "tests/test_experiment_teleop.py": 56, "tests/test_dynamics_symbolic.py": 51,
    "tests/test_reproduce.py": 41, "tests/test_experiment_robustness.py": 35,
    "tests/test_experiment_tracking.py": 29, "tests/test_cli.py": 29,
    "notebooks/02_dynamics_momentum.ipynb": 23, "notebooks/01_geometry_vector.ipynb": 21,
    "notebooks/05_rbfnn.ipynb": 21, "tests/test_teleop.py": 20, "tests/test_release.py": 20,
    "tests/test_properties_config_and_runs.py": 15, "tests/test_observer.py": 14,
    "tests/test_angles_cli.py": 14, "notebooks/07_controller_lyapunov.ipynb": 12,
    "tests/test_properties_readers.py": 12, "notebooks/10_full_arm.ipynb": 11,
    "notebooks/03b_observer_benchmark.ipynb": 11, "notebooks/03_observer_riccati.ipynb": 11,
    "notebooks/00_overview.ipynb": 10, "tests/test_animation.py": 9,
}


@pytest.hookimpl(tryfirst=True)
def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker more than the cores this process may run on. Part of the suite
    waits rather than computes (the grader's sandboxes starting, a headless browser loading the
    book, a scheduler that is not there timing out), and a worker that waits leaves its core
    idle; a third worker on two cores keeps both busy. ``PYTEST_XDIST_AUTO_NUM_WORKERS`` still
    sets the number."""
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None                       # pytest-xdist's own reading of it
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):     # no affinity on this platform
        cores = os.cpu_count() or 1
    return cores + 1


def pytest_collection_modifyitems(session, config, items):
    """On a pytest-xdist worker, the files longest first; each file's items stay together and in
    their order (module fixtures, a notebook's cells). The order is a function of the node ids only,
    so every worker collects the same list, as pytest-xdist requires."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    first: dict[str, int] = {}
    for i, item in enumerate(items):
        first.setdefault(item.nodeid.split("::")[0], i)
    position = {id(item): i for i, item in enumerate(items)}

    def key(item):
        f = item.nodeid.split("::")[0]
        return (-EXPECTED_SECONDS.get(f, 0), first[f], position[id(item)])

    items.sort(key=key)


@pytest.fixture(scope="module")
def baxter():
    from admit_course.robot.baxter import Baxter

    b = Baxter()
    yield b
    b.close()
