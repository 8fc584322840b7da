"""Fixtures of the panel-solver tests."""

from __future__ import annotations

import pytest

from orchestrator.physics.aero import PanelModel

from .wings import PAPER_WING


@pytest.fixture(scope="session")
def paper_model() -> PanelModel:
    """The paper's wing at the default mesh and default options."""
    return PanelModel(PAPER_WING)
