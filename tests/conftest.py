"""Shared fixtures: one Baxter plant per test module (loading it takes about a second); the order in
which pytest-xdist hands the test files to its workers."""
import os

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# Wall time of the longest files (a test module, or a notebook run whole under nbval), in seconds, on
# 2 cores with the suite's two workers beside each other. ``--dist loadfile`` runs each file whole on
# one worker, in the order the workers collected them (``--no-loadscope-reorder``); the longest go
# first (longest-processing-time order), so the suite does not end waiting on a long file started
# last while the other worker is idle. Files not listed take their collection order after these.
# Only the order depends on this table: every test runs, whatever its entry says.
EXPECTED_SECONDS = {
    "tests/test_grading.py": 242, "tests/test_book.py": 241,
    "notebooks/08_tracking_experiment.ipynb": 130, "tests/test_dynamics_symbolic.py": 126,
    "notebooks/09_admittance_experiment.ipynb": 103, "tests/test_experiment_teleop.py": 70,
    "tests/test_reproduce.py": 64, "notebooks/02_dynamics_momentum.ipynb": 45,
    "tests/test_experiment_tracking.py": 44, "tests/test_experiment_robustness.py": 43,
    "tests/test_properties_readers.py": 40, "tests/test_cli.py": 39,
    "tests/test_properties_config_and_runs.py": 37, "notebooks/10_full_arm.ipynb": 34,
    "notebooks/05_rbfnn.ipynb": 29, "tests/test_observer.py": 26,
    "notebooks/03b_observer_benchmark.ipynb": 26, "notebooks/01_geometry_vector.ipynb": 24,
    "tests/test_release.py": 22, "tests/test_teleop.py": 22, "notebooks/00_overview.ipynb": 22,
    "notebooks/03_observer_riccati.ipynb": 19, "notebooks/07_controller_lyapunov.ipynb": 18,
    "tests/test_animation.py": 18, "tests/test_angles_cli.py": 17,
    "tests/test_observers_benchmark.py": 13, "tests/test_control_law.py": 12,
    "notebooks/04_admittance.ipynb": 9, "notebooks/06_error_transformation.ipynb": 9,
}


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
