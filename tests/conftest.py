"""Shared fixtures: one Baxter plant per test module (loading it takes about a second)."""
import os

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="module")
def baxter():
    from admit_course.robot.baxter import Baxter

    b = Baxter()
    yield b
    b.close()
