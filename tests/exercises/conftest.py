"""Public exercise tests.

In the instructor tree they test the reference solutions and must pass. In a student release
they test the stubs: ``ADMIT_EXPECT_STUBS=1 pytest tests/exercises`` marks every test
``xfail(raises=NotImplementedError, strict=True)``, so a stub that raises anything else, or
passes, fails the run (this is what ``.ci/release_check`` runs).
"""
import os

import pytest


def pytest_collection_modifyitems(config, items):
    if os.environ.get("ADMIT_EXPECT_STUBS") != "1":
        return
    here = os.path.dirname(os.path.abspath(__file__))
    mark = pytest.mark.xfail(raises=NotImplementedError, strict=True,
                             reason="student release: the exercise is a stub")
    for item in items:
        if str(item.fspath).startswith(here):
            item.add_marker(mark)
