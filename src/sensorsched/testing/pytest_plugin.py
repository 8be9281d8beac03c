"""pytest plugin for sensorsched extension authors: fixtures for the conformance suite.

Installed sensorsched registers this module under the ``pytest11`` entry point ``sensorsched``, so
pytest loads it automatically (``-p no:sensorsched`` turns it off; with
``PYTEST_DISABLE_PLUGIN_AUTOLOAD=1`` ask for it with ``-p sensorsched``). Fixtures:

``tiny_problem``
    The default :func:`sensorsched.testing.tiny_problem` (4 points on a 500 m circle), new per test.
``tiny_problem_factory``
    :func:`sensorsched.testing.tiny_problem` itself, to build variants: ``tiny_problem_factory(W=...)``.
``seeded_rng``
    A fresh ``numpy.random.Generator`` from :func:`sensorsched.testing.seeded_rng` (seed 12345) per test.
``sensorsched_checks``
    ``sensorsched_checks(component, **options)`` runs every check of the component
    (:func:`sensorsched.testing.check_component`) and fails the test with a report naming each failing
    check id and what is wrong.

Loading the plugin imports the sensorsched package (numpy, scipy) but neither the registry nor any
component plugin: those load on first use, after ``conftest.py`` has set ``SENSORSCHED_PLUGINS`` or the
like.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    import numpy as np

    from sensorsched.problem import Problem

__all__ = ["tiny_problem_fixture", "tiny_problem_factory_fixture", "seeded_rng_fixture",
           "sensorsched_checks_fixture"]


@pytest.fixture(name="tiny_problem")
def tiny_problem_fixture() -> Problem:
    """The default tiny problem: 4 points on a 500 m circle, diagonal W, sensing intervals in closed form."""
    from sensorsched.testing import tiny_problem

    return tiny_problem()


@pytest.fixture(name="tiny_problem_factory")
def tiny_problem_factory_fixture() -> Callable[..., Problem]:
    """:func:`sensorsched.testing.tiny_problem`, to build variants of the tiny problem."""
    from sensorsched.testing import tiny_problem

    return tiny_problem


@pytest.fixture(name="seeded_rng")
def seeded_rng_fixture() -> np.random.Generator:
    """A fresh generator seeded with 12345 (:func:`sensorsched.testing.seeded_rng`)."""
    from sensorsched.testing import seeded_rng

    return seeded_rng()


@pytest.fixture(name="sensorsched_checks")
def sensorsched_checks_fixture() -> Callable[..., None]:
    """:func:`sensorsched.testing.check_component`: run every conformance check of a component."""
    from sensorsched.testing import ConformanceError, check_component

    def run(component: Any, **options: Any) -> None:
        __tracebackhide__ = True
        try:
            check_component(component, **options)
        except ConformanceError as e:
            report = str(e)
        else:
            return
        pytest.fail(report, pytrace=False)

    return run
