"""What a worker process needs, imported once: the trial runner and the registered plugins.

The forkserver preloads this module (:func:`sensorsched._internal.experiment.start_method`), so the
workers it forks start with numpy, scipy, the spec models and every plugin already imported.
"""

from __future__ import annotations

from .executors import worker_main
from .registry import get_registry
from .trial import run_chunk

__all__ = ["run_chunk", "worker_main"]

get_registry()
