"""Shared fixtures: small scenes that every test module can build on."""

import pytest

from granpipe.scene import Scene


@pytest.fixture
def paper_scene():
    """The paper's point N=5, phi=0.5, f=50 Hz, Gamma=20, over a few periods."""
    return Scene.from_dict({"integration": {"periods": 4}})
