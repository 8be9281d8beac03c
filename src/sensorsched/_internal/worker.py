"""What a worker process needs, imported once: the trial runner and the registered plugins.

The forkserver preloads this module (:func:`sensorsched.experiment.start_method`), so the workers it
forks start with numpy, scipy, the spec models and every plugin already imported.
"""

from __future__ import annotations

from .registry import get_registry
from .trial import run_chunk

__all__ = ["run_chunk"]

get_registry()
