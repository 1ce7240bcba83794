"""Shared fixtures: the default vehicle and the reconstructed Table 3 rod cases."""

import pytest

import lvsim

# MODEL.md section 9: offsets e1..e4 [mm] at the lever tip.
TABLE3 = [
    (0.0, 0.0, 0.0, 0.0),
    (4.9, 0.0, 0.0, 0.0),
    (-4.9, 0.0, 0.0, 0.0),
    (0.0, 4.9, 0.0, 0.0),
    (4.9, 4.9, 0.0, 0.0),
    (4.9, 4.9, 4.9, 4.9),
    (-4.9, -4.9, -4.9, -4.9),
    (4.9, 0.0, 0.0, 4.9),
    (0.0, 4.9, 4.9, 0.0),
    (4.9, 0.0, 4.9, 0.0),
    (4.9, -4.9, -4.9, 4.9),
]


@pytest.fixture(scope="session")
def vehicle():
    return lvsim.Vehicle.default()
