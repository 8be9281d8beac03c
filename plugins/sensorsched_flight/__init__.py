"""The ``rotorpy`` evaluator: each vehicle's schedule flown in the RotorPy multirotor simulator (its
quadrotor dynamics and SE(3) controller), the covariance evaluated where the vehicle really was.

RotorPy is an optional extra: ``pip install "sensorsched[flight]"``; without it the evaluator is
registered and refuses to evaluate with the reason.
"""

from sensorsched import hookimpl

from .evaluator import Flight, RotorPyFlight, rotorpy_missing

__all__ = ["RotorPyFlight", "Flight", "rotorpy_missing"]


@hookimpl
def sensorsched_register(registry):
    registry.add_evaluator(RotorPyFlight)
