"""The paper's scheduler (Ostertag, Atanasov, Rosing 2019): Greedy Knockdown dwell counts and the robust LP.

Modules: :mod:`.bound` (Lemma 3 / Eq. 17 worst-case peaks), :mod:`.cycle` (Eq. 18 cycle time),
:mod:`.greedy` (Algorithm 1 with a safe end condition), :mod:`.scheduler` (the ``knockdown``
scheduler). The robust LP (Eq. 19) lives in the core, :mod:`sensorsched.lp`, shared with other
LP-based schedulers. See docs/knockdown.md.
"""

from sensorsched import hookimpl

from .scheduler import Knockdown

__all__ = ["Knockdown"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(Knockdown)
