"""The paper's scheduler: Greedy Knockdown dwell counts and the robust LP (work in progress)."""

from sensorsched import hookimpl


@hookimpl
def sensorsched_register(registry):
    pass
