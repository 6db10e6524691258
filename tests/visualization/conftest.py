"""Shared fixtures of the visualization tests: robots loaded once, scene readers."""

from __future__ import annotations

import pytest

import wbc


@pytest.fixture(scope="session")
def icub():
    return wbc.load_robot("icub")


@pytest.fixture(scope="session")
def talos():
    return wbc.load_robot("talos")


@pytest.fixture(scope="session")
def g1():
    return wbc.load_robot("g1")
