"""Shared fixtures. Tests load only the built-in plugins, never stray installed ones."""

from __future__ import annotations

import os

import numpy as np
import pytest

BUILTIN_PLUGINS = "builtin"
os.environ.setdefault("SENSORSCHED_PLUGINS", BUILTIN_PLUGINS)


@pytest.fixture
def rng() -> np.random.Generator:
    from sensorsched.testing import seeded_rng

    return seeded_rng()


@pytest.fixture
def tiny():
    from sensorsched.testing import tiny_scenario

    return tiny_scenario()


@pytest.fixture
def registry():
    from sensorsched._internal.registry import get_registry

    return get_registry()
