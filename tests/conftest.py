"""Shared fixtures and hypothesis settings."""

import os

# files only under test; no display (set before any test imports pyplot)
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
settings.register_profile("dev", max_examples=1000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def plant():
    from diagrams.arm.model import make_plant

    return make_plant()
