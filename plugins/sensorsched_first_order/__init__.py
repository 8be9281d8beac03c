"""The ``first-order`` scheduler: Smith, Schwager and Rus (2012) linear accumulation LP (paper's Eq. 20).

See :mod:`sensorsched_first_order.scheduler` for the exact formulation and ``docs/baselines.md``.
"""

from sensorsched import hookimpl

from .scheduler import FirstOrder

__all__ = ["FirstOrder"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(FirstOrder)
