"""Markers of the tests that need an optional extra (imported by the test modules)."""

from importlib.metadata import PackageNotFoundError, distribution

import pytest


def _installed(dist: str) -> bool:
    try:
        distribution(dist)
    except PackageNotFoundError:
        return False
    return True


#: The Panda and Allegro URDFs come with the 'robots' extra (example-robot-data).
needs_robots = pytest.mark.skipif(
    not _installed("example-robot-data"), reason="the 'robots' extra (example-robot-data)"
)
