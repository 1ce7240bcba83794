"""A helper of the car's Jacobian tests: central differences of the compiled rhs."""

from __future__ import annotations

import numpy as np

from lvsim.model.car import layout
from lvsim.model.car import rhs as car


def rhs_central_column(y, j, step, par, valve, drive) -> np.ndarray:
    """(f(y + step e_j) - f(y - step e_j)) / (2 step): column j of the car's Jacobian
    by central differences of :func:`lvsim.model.car.rhs.rhs` at t = 0."""
    work = np.empty(layout.N_WORK)
    fp, fm = np.empty(layout.N_STATE), np.empty(layout.N_STATE)
    yp, ym = y.copy(), y.copy()
    yp[j] += step
    ym[j] -= step
    car.rhs(0.0, yp, par, valve, drive, fp, work)
    car.rhs(0.0, ym, par, valve, drive, fm, work)
    return (fp - fm) / (2 * step)
