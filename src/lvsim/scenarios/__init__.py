"""Scenarios: what is done to the car (force patterns, the stationary lateral
load test, the track with curve passage and twist test) and the driver that
simulates a vehicle in one (:func:`lvsim.scenarios.simulation.simulate`)."""

from lvsim.scenarios.lateral_test import (
    DEFAULT_RATE,
    ForcePattern,
    LateralLoadTest,
    ScenarioError,
    constant_rate_pattern,
    default_pattern,
    load_at_end,
)

__all__ = [
    "DEFAULT_RATE",
    "ForcePattern",
    "LateralLoadTest",
    "ScenarioError",
    "constant_rate_pattern",
    "default_pattern",
    "load_at_end",
]
