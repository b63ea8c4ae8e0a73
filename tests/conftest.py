"""Shared test fixtures."""

import pytest


@pytest.fixture
def strict_rerun():
    """Rerun strict mode (as ``rr.script_setup`` sets it): a malformed log call raises."""
    import rerun as rr

    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)
