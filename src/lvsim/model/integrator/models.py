"""The two models of the integrator, ``CAR`` and ``CORNERS``, behind one interface.

The integrator's kernel asks a model only for its sizes, its right-hand side,
its Jacobian, the time derivative of its inputs, its inputs at a time, its
lever angles (now and along an accepted step) and its valves' dead zone and
dead time; the functions here dispatch each on the model kind (inlined, so a
compiled entry point keeps only its own model's branch).
"""

from __future__ import annotations

import numpy as np

from lvsim.model.car import drive_table, geometry, layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car
from lvsim.model.corners import rhs as cr
from lvsim.model.jit import njit
from lvsim.model.physics.leveling_valve import lever_angle
from lvsim.model.status import RHS_OK, STAT_RHS

CAR = 0
CORNERS = 1


@njit(cache=True, inline="always")
def model_sizes(kind: int):
    """(dynamic states, all states) of model ``kind``."""
    if kind == CAR:
        return layout.N_DYN, layout.N_STATE
    return cr.N_DYN4, cr.N_STATE4


@njit(cache=True, inline="always")
def model_rhs(kind, t, y, par, valve, drv, f, work):
    if kind == CAR:
        return car.rhs(t, y, par, valve, drv, f, work)
    return cr.corners_rhs(y, par, valve, drv, f, work)


@njit(cache=True, inline="always")
def model_drive(kind, pt, pd, t, drv):
    if kind == CAR:
        drive_table.drive_at(pt, pd, t, drv)
    else:
        cr.path_at(pt, pd, t, drv)


@njit(cache=True, inline="always")
def lever_coefficients(kind, t, h, y0, y1, kd, par, pt, pd, drv, lc):
    """Per lever, what its angle along an accepted step needs, into ``lc`` (4, 7).

    Car: the lever stroke is linear in the state, so along the dense output it
    is the same polynomial in theta of the strokes of y0, y1 and of the dense
    output's coefficients ``kd`` (3, ns); the track seat moves linearly within
    a step (steps end on breakpoints):
    lc[i] = (q(y0), q(y1), q(K1), q(K2), q(K3), seat(t), seat(t + h)).
    Corners: the height curve is known, nothing to prepare.
    """
    if kind != CAR:
        return
    drive_table.drive_at(pt, pd, t, drv)
    for i in range(4):
        lc[i, 5] = drv[layout.D_SEAT_Z + i]
    drive_table.drive_at(pt, pd, t + h, drv)
    for i in range(4):
        lc[i, 6] = drv[layout.D_SEAT_Z + i]
        lc[i, 0] = geometry.lever_stroke_of(y0, par, i)
        lc[i, 1] = geometry.lever_stroke_of(y1, par, i)
        for q in range(3):
            lc[i, 2 + q] = geometry.lever_stroke_of(kd[q], par, i)


@njit(cache=True, inline="always")
def lever_angle_at(kind, i, theta, t, h, lc, par, pt, pd, drv):
    """Lever angle of corner i [rad] at t + theta h inside an accepted step."""
    if kind == CAR:
        t1 = 1.0 - theta
        stroke = t1 * lc[i, 0] + theta * (
            lc[i, 1] + t1 * (lc[i, 2] + theta * (lc[i, 3] + theta * lc[i, 4]))
        )
        seat = t1 * lc[i, 5] + theta * lc[i, 6]
        return lever_angle(stroke - seat, par[car_parameters.P_E1 + i], par[car_parameters.P_LEVER])
    cr.path_at(pt, pd, t + theta * h, drv)
    return cr.corner_lever_angle(drv[i], par, i)


@njit(cache=True, inline="always")
def lever_angle_bounds(kind, i, lc, par):
    """Bounds (low, high) of lever i's angle [rad] over an accepted step (``lc`` of
    :func:`lever_coefficients`); the corners' (-inf, inf): always probe.

    The stroke less the seat along the step is the line between its end values
    plus theta (1 - theta) (K1 + theta K2 + theta^2 K3), and theta (1 - theta) <= 1/4
    on [0, 1], so it lies within the end values widened by
    (|K1| + |K2| + |K3|) / 4 (and a relative 1e-12 for rounding); the lever
    angle is increasing in it (:func:`lever_angle`, L > 0).
    """
    if kind != CAR:
        return -np.inf, np.inf
    x0 = lc[i, 0] - lc[i, 5]
    x1 = lc[i, 1] - lc[i, 6]
    bubble = 0.25 * (abs(lc[i, 2]) + abs(lc[i, 3]) + abs(lc[i, 4]))
    bubble += 1e-12 * (abs(lc[i, 0]) + abs(lc[i, 1]) + abs(lc[i, 5]) + abs(lc[i, 6]))
    e = par[car_parameters.P_E1 + i]
    length = par[car_parameters.P_LEVER]
    return (
        lever_angle(min(x0, x1) - bubble, e, length),
        lever_angle(max(x0, x1) + bubble, e, length),
    )


@njit(cache=True, inline="always")
def lever_angles_now(kind, y, par, drv, out):
    if kind == CAR:
        geometry.lever_angles(y, par, drv, out)
    else:
        for i in range(4):
            out[i] = cr.corner_lever_angle(drv[i], par, i)


@njit(cache=True, inline="always")
def model_dead_zone(kind, par, i):
    if kind == CAR:
        return par[car_parameters.P_DZ]
    return par[i * cr.N_CPAR + cr.Q_DZ]


@njit(cache=True, inline="always")
def model_dead_time(kind, par, i):
    if kind == CAR:
        return par[car_parameters.P_TD]
    return par[i * cr.N_CPAR + cr.Q_TD]


@njit(cache=True, inline="always")
def model_jacobian(kind, t, y, par, valve, drv, f0, fst, ft, work, jac, atol, rtol, frozen, stats):
    """Jacobian of the dynamic columns into ``jac`` (all rows); returns the rhs flag.

    Car: :func:`lvsim.model.car.rhs.jacobian` (the velocity and rubber columns
    without the rhs, the sub tank pressures and the air masses exact, the
    body's and the frames' bounce from the rubber columns, the body's
    longitudinal displacement exact, the others by forward differences: 8 rhs
    for the car as built's 34 active states, 4 for the seed's 24).
    """
    if kind == CORNERS:
        cr.corners_jacobian(y, par, valve, drv, jac, ft, work)  # ft as well
        return RHS_OK
    flag, n_rhs = car.jacobian(t, y, par, valve, drv, f0, fst, work, jac, atol, rtol, frozen)
    stats[STAT_RHS] += n_rhs
    return flag


@njit(cache=True, inline="always")
def model_time_derivative(
    kind, t, h, y, par, valve, pt, pd, f0, ft, drv, drv_slope, drv_probe, work, stats
):
    """Partial derivative of f with respect to time through the inputs, into ``ft``."""
    ns = model_sizes(kind)[1]
    if kind == CORNERS:
        return  # analytic, filled with the Jacobian taken at this step's start
    seats_move = drive_table.drive_slope(pt, pd, t + 0.5 * h, drv_slope)
    if seats_move:
        delta_t = 1e-6
        drive_table.drive_at(pt, pd, t, drv)
        for j in range(layout.N_DRIVE):
            drv_probe[j] = drv[j] + delta_t * drv_slope[j]
        car.rhs(t, y, par, valve, drv_probe, ft, work)
        stats[STAT_RHS] += 1
        for r in range(ns):
            ft[r] = (ft[r] - f0[r]) / delta_t
    else:
        for r in range(ns):
            ft[r] = 0.0
        ft[layout.IVEL + 1] = drv_slope[layout.D_FORCE_Y] / par[car_parameters.P_MASS]
        ft[layout.IVEL + 3] = (
            drv_slope[layout.D_MOMENT_X]
            - par[car_parameters.P_FORCE_HEIGHT] * drv_slope[layout.D_FORCE_Y]
        ) / par[car_parameters.P_IXX]
