"""The conformance suite that built-in and third-party components run in their own tests.

Every rule of the interfaces is one check with a stable id (``scheduler:bound-holds``, ``path:closed``,
...). Run them all on a component, one test per check with pytest, or one at a time::

    from sensorsched.testing import check_component, checks_for, parametrize_with_checks

    check_component(MyScheduler())          # raises ConformanceError naming every failing id

    @parametrize_with_checks([MyScheduler(), MyPath()])
    def test_contracts(component, check):   # one test per (component, check), ids like
        check()                             # "my-scheduler-scheduler:deterministic"

    for check_id, run in checks_for(MyPath()):
        run()                               # raises CheckFailed (an AssertionError)

A failure says which rule failed and, where there is a number, by how much against which tolerance.
Nothing here needs a registered plugin: :func:`tiny_problem` builds its sensing intervals in closed
form, and the scheduler checks plan for every registered objective only by default (pass
``objectives=[...]`` to choose; with none registered they use reference spectral-radius and trace
objectives). The pytest plugin :mod:`sensorsched.testing.pytest_plugin` (loaded automatically where
sensorsched is installed) provides the fixtures ``tiny_problem``, ``tiny_problem_factory``, ``seeded_rng``
and ``sensorsched_checks``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from ..interfaces import Footprint, Objective, Path, ProcessModel, Scheduler
from ..problem import Problem
from . import _footprint, _objective, _path, _process, _scheduler  # noqa: F401  (they register the checks)
from ._core import (
    KINDS,
    Check,
    CheckFailed,
    ConformanceError,
    all_check_ids,
    check_component,
    checks_for,
    describe,
    kind_of,
    option_names,
)
from ._fixtures import seeded_rng, tiny_problem, tiny_scenario
from ._scheduler import DEFAULT_INITIAL_POSITIONS

__all__ = ["tiny_problem", "tiny_scenario", "seeded_rng", "checks_for", "check_component",
           "parametrize_with_checks", "check_scheduler", "check_path", "check_footprint", "check_objective",
           "check_process", "Check", "CheckFailed", "ConformanceError"]


def _require(component: object, kind: str) -> None:
    from ._core import INTERFACES

    if not isinstance(component, INTERFACES[kind]):
        raise ConformanceError(component, {f"{kind}:is-component": f"{type(component).__name__} does not "
                                           f"subclass sensorsched.{INTERFACES[kind].__name__}"}, 1)


def check_scheduler(scheduler: Scheduler, problems: Sequence[Problem] | None = None, *,
                    initial_positions: Sequence[float] = DEFAULT_INITIAL_POSITIONS,
                    objectives: Sequence[Objective] | None = None,
                    expected_failed_checks: Mapping[str, str] | None = None) -> None:
    """Run every ``scheduler:`` check (:func:`check_component` for a scheduler).

    Parameters
    ----------
    scheduler : Scheduler
    problems : sequence of Problem, optional
        Problems to plan on; default two tiny problems (4 and 2 points, diagonal W).
    initial_positions : sequence of float
        Initial arc positions (m) from which the bound check simulates.
    objectives : sequence of Objective, optional
        Objectives to plan for and to check bounds under; default every registered objective (reference
        spectral-radius and trace objectives when none is registered).
    expected_failed_checks : mapping of check id to reason, optional
        Checks known to fail; their failures are not raised.

    Raises
    ------
    ConformanceError
        Naming every failing check id.
    """
    _require(scheduler, "scheduler")
    check_component(scheduler, problems=problems, initial_positions=initial_positions, objectives=objectives,
                    expected_failed_checks=expected_failed_checks)


def check_path(path: Path, *, samples: int = 4000, expected_failed_checks: Mapping[str, str] | None = None) -> None:
    """Run every ``path:`` check; ``samples`` + 1 arc lengths over [0, L] at least (more when the path's
    ``resolution`` asks for a finer step). Raises :class:`ConformanceError`."""
    _require(path, "path")
    check_component(path, samples=samples, expected_failed_checks=expected_failed_checks)


def check_footprint(footprint: Footprint, *, samples: int = 2000,
                    expected_failed_checks: Mapping[str, str] | None = None) -> None:
    """Run every ``footprint:`` check, on ``samples`` random offsets where a check samples. Raises
    :class:`ConformanceError`."""
    _require(footprint, "footprint")
    check_component(footprint, samples=samples, expected_failed_checks=expected_failed_checks)


def check_objective(objective: Objective, *, expected_failed_checks: Mapping[str, str] | None = None) -> None:
    """Run every ``objective:`` check. Raises :class:`ConformanceError`."""
    _require(objective, "objective")
    check_component(objective, expected_failed_checks=expected_failed_checks)


def check_process(process: ProcessModel, n: int = 5, *,
                  expected_failed_checks: Mapping[str, str] | None = None) -> None:
    """Run every ``process:`` check, on ``n`` points. Raises :class:`ConformanceError`."""
    _require(process, "process")
    check_component(process, n=n, expected_failed_checks=expected_failed_checks)


def parametrize_with_checks(
    components: Iterable[Any],
    *,
    expected_failed_checks: Callable[[Any], Mapping[str, str]] | None = None,
    **options: Any,
) -> Any:
    """A pytest decorator giving one test case per (component, check).

    The decorated test takes the arguments ``component`` and ``check`` and runs the check with
    ``check()``. Test ids read ``<component>-<check id>``, the component as its registered name with the
    parameters that differ from their defaults, e.g. ``knockdown(lp='pulp')-scheduler:bound-holds``.

    Parameters
    ----------
    components : iterable of Component
        Component instances of any kinds.
    expected_failed_checks : callable, optional
        ``expected_failed_checks(component)`` returns a mapping of check id to reason; those cases are
        marked ``xfail`` with that reason (not strict: a pass shows as XPASS).
    **options
        Options of the checks (see :func:`checks_for`); each goes to the components whose kind takes
        it, and an option that no given kind takes is a TypeError.

    Returns
    -------
    pytest.MarkDecorator
    """
    import pytest

    components = list(components)
    kinds = {kind_of(c) for c in components}
    taken = {name for k in kinds for name in option_names(k)}
    unknown = sorted(set(options) - taken)
    if unknown:
        raise TypeError(f"unknown option(s) {', '.join(unknown)} for the checks of "
                        f"{', '.join(k for k in KINDS if k in kinds) or 'no components'}")
    params = []
    for c in components:
        kind = kind_of(c)
        expected = dict(expected_failed_checks(c)) if expected_failed_checks is not None else {}
        unknown = sorted(set(expected) - set(all_check_ids(kind)))
        if unknown:
            raise ValueError(f"expected_failed_checks({describe(c)}) names unknown check(s) {', '.join(unknown)}")
        label = describe(c)
        opts = {k: v for k, v in options.items() if k in option_names(kind)}
        for check in checks_for(c, **opts):
            marks = ([pytest.mark.xfail(reason=expected[check.id], raises=CheckFailed, strict=False)]
                     if check.id in expected else [])
            params.append(pytest.param(c, check, id=f"{label}-{check.id}", marks=marks))
    return pytest.mark.parametrize("component, check", params)
