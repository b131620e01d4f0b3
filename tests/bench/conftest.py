"""The quick onboard rows, measured once for the bench tests that read them."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def quick_onboard_rows() -> list[dict]:
    """``onboard.onboard_rows(quick=True)``: the numpy runner of both models, really measured."""
    from i2sl.bench import onboard

    return onboard.onboard_rows(quick=True)
