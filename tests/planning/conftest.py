"""The heuristic's and the lower bound's tests both check against exhaustive searches of
the same tiny scenes (tests/planning/helpers.py: ``optimal_costs``, memoised per process):
under pytest-xdist they go to one worker (``--dist loadgroup``) so each search runs once."""

from __future__ import annotations

import pytest

EXHAUSTIVE = ("test_heuristic.py", "test_bound.py")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in EXHAUSTIVE:
            item.add_marker(pytest.mark.xdist_group("exhaustive"))
