"""Shared fixtures of the flexible-arm tests: the shipped arm and its identified model."""

from __future__ import annotations

import pytest

import wbc
from wbc.flexible import identify_substitute_model
from wbc.model.loading import build_robot


@pytest.fixture(scope="session")
def arm():
    urdf = wbc.resources.urdf_path("flexible_arm.urdf").read_text()
    return build_robot(urdf, name="flexible_arm", floating_base=False)


@pytest.fixture(scope="session")
def identification(arm):
    return identify_substitute_model(arm)
