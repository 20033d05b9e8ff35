"""Fixtures for the report tests (the fabricated results live in ``report_data``)."""

import pytest
from report_data import fabricate


@pytest.fixture(params=["scenario1", "scenario2", "sensitivity"])
def any_result(request) -> dict:
    """Each fabricated kind in turn."""
    return fabricate(request.param)


@pytest.fixture
def make_result():
    """``make_result(kind)`` → a fresh fabricated result."""
    return fabricate
