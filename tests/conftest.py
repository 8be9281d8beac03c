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


# Property tests draw the same examples on every run (hypothesis's derandomize): a failure found once is
# found again, and CI's verdict does not depend on the draw. HYPOTHESIS_PROFILE=explore draws anew.
try:
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("ci", derandomize=True)
    _hypothesis_settings.register_profile("explore", derandomize=False)
    _hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
except ImportError:  # pragma: no cover - hypothesis comes with the test extra
    pass
