"""The paper's scheduler (Ostertag, Atanasov, Rosing 2019): Greedy Knockdown dwell counts and the robust LP.

The algorithm, as the paper writes it: :mod:`.gap` (the gap conventions of the bound), :mod:`.bound`
(Lemma 3 / Eq. 17 worst-case peaks, on :mod:`sensorsched.mobius`), :mod:`.cycle` (Eq. 18 cycle time),
:mod:`.greedy` (Algorithm 1, one loop over a peak oracle), :mod:`.end` (its end conditions), and
:mod:`.scheduler` (the ``knockdown`` scheduler). :mod:`.accel` gives the same results, bit for bit,
faster, and is used by default (``accelerate: false`` selects the readable path). The robust LP
(Eq. 19) lives in the core, :mod:`sensorsched.lp`, shared with other LP-based schedulers. See
docs/knockdown.md.
"""

from sensorsched import hookimpl

from .scheduler import Knockdown

__all__ = ["Knockdown"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(Knockdown)
