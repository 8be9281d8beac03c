"""Smith et al. first-order LP scheduler (work in progress)."""

from sensorsched import hookimpl


@hookimpl
def sensorsched_register(registry):
    pass
