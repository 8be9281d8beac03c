"""The baselines a planning scheduler compares its own plan with: constant speed and knockdown, built from
the registry by their registered names (a scheduler that is not registered is left out)."""

from __future__ import annotations

from sensorsched import PluginError, Scheduler, get_registry

__all__ = ["BASELINES", "baseline_schedulers"]

#: The baselines, by registered scheduler name, in the order they are tried.
BASELINES = ("constant", "knockdown")


def baseline_schedulers(segments: int, *, lp: str = "auto", solver: str = "highs") -> dict[str, Scheduler]:
    """Constant speed and knockdown (with ``lp`` and ``solver``) on J = ``segments``, by name."""
    reg = get_registry()
    out: dict[str, Scheduler] = {}
    for name in BASELINES:
        try:
            cls = reg.get("scheduler", name)
        except PluginError:
            continue
        params: dict[str, object] = {"segments": segments}
        if name == "knockdown":
            params.update(lp=lp, solver=solver)
        out[name] = cls(**params)
    return out
