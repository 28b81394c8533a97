"""Hypothesis settings for the property suites (imported by ``tests/test_properties_*.py``).

Profiles (``HYPOTHESIS_PROFILE``, default ``ci``):

- ``ci``: the budget the suite runs with in CI: deterministic (``derandomize``: the same cases on
  every run, so a failure reproduces), no example database, no deadline (a shared machine's load
  must not fail a case); :func:`examples` gives each property its number of cases, at least 1000
  per reader in all;
- ``quick``: a tenth of that, for a fast local check;
- ``thorough``: ten times as many cases, randomized, for a search before a release.
"""
from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

_COMMON = dict(deadline=None, database=None, print_blob=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                      HealthCheck.data_too_large, HealthCheck.filter_too_much])
settings.register_profile("ci", derandomize=True, **_COMMON)
settings.register_profile("quick", derandomize=True, **_COMMON)
settings.register_profile("thorough", derandomize=False, **_COMMON)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
settings.load_profile(PROFILE)
_SCALE = {"ci": 1.0, "quick": 0.1, "thorough": 10.0}.get(PROFILE, 1.0)


def examples(n: int) -> settings:
    """Settings for a property of ``n`` cases at the ``ci`` budget (scaled by the profile)."""
    return settings(max_examples=max(1, int(n * _SCALE)))
