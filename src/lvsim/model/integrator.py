"""The one integrator of lvsim: Rodas5P with event-exact valve logic, for the car and the corners.

Both models of lvsim run through :func:`integrate`:

- ``CAR`` (:mod:`lvsim.model.car`): the car body, its bogie frames and the four
  corners' air, driven by the tabulated inputs of a scenario (lateral force,
  track); 36 dynamic states and 8 air tallies.
- ``CORNERS`` (:mod:`lvsim.model.corner`, the FMU's engine): the four corners' air
  alone, driven by prescribed total air spring heights H_i(t) (a cubic
  Hermite curve per advance); 12 dynamic states and 8 tallies.

One step loop, one error norm, one step-size controller, one dense output,
one lever-crossing search and one valve logic serve both; a model supplies
only its right-hand side, its Jacobian, the time derivative of its inputs,
its inputs at a time and its lever angles (the ``_model_*`` functions, which
dispatch on the model kind). The air laws are the shared functions of
:mod:`lvsim.model.physics.pneumatics` in both right-hand sides.

Method
------
Rodas5P (Steinebach 2023, BIT Numer. Math. 63:27), a stiffly accurate,
L-stable Rosenbrock method of order 5 with an embedded order-4 solution and a
dense output of order 4, in the transformed form of Hairer and Wanner (1996,
IV.7), with u_i the stage increments:

    (I/(h gamma) - J) u_i = f(t + c_i h, y + sum_j a_ij u_j) + sum_j (c_ij/h) u_j + d_i h f_t,
    y_1 = y + sum_j m_j u_j,      error estimate u_8,
    y(t + theta h) = (1 - theta) y + theta (y_1 + (1 - theta) (K_1 + theta (K_2 + theta K_3))),
    K_r = sum_j H_rj u_j.

Compared with the order-3 Rosenbrock-W method ROS34PW2 used before, it takes
about a quarter of the steps at rtol 1e-6 on the lateral load test (the body
modes ring for the whole test, and the step count of a method of order p
falls as tol^(-1/(p+1))). A Rosenbrock method wants the exact Jacobian; the
car's (finite differences) is renewed after every rejected step and every
valve switch and kept for at most ``jac_every`` accepted steps, the corners'
is analytic and renewed at every step.

Step-size control: the weighted RMS norm of u_8 with weights atol_i + rtol
max(|y_i|, |y1_i|) over the dynamic states; h_new = h min(5, max(0.2, 0.9
err^(-1/5))), kept (with its factorised stage matrix) when the factor lies in
[1, 1.2).

Valve logic (MODEL.md section 4)
--------------------------------
After every accepted step the lever angles along the step (dense output for
the car, the prescribed height curve for the corners) are probed on 8
sub-intervals; the first change of a lever's region is bisected to
``event_tol`` and the step is cut there (the state from the dense output).
At that instant the request changes; an open valve closes at once when its
request changes; a valve opens when its request has stood for the dead time.
Steps end exactly on pending openings, on the breakpoints of the inputs and
on the end time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from lvsim.model import car, car_parameters, drive, geometry, layout, linalg, status_codes
from lvsim.model import corner_model as cr
from lvsim.model.physics.leveling_valve import lever_angle

__all__ = [
    "CAR",
    "CORNERS",
    "METHOD_ORDER",
    "N_STAGES",
    "integrate",
    "integrate_car",
    "integrate_corners",
]

CAR = 0
CORNERS = 1

# ------------------------------------------------------------------ Rodas5P tableau
# Steinebach, G. (2023). Construction of Rosenbrock-Wanner method Rodas5P and
# numerical benchmarks within the Julia Differential Equations package. BIT
# Numerical Mathematics 63, 27. Coefficients as published there (transformed
# form: a_ij, c_ij, c_i, d_i = gamma_i, and the dense-output matrix H).
N_STAGES = 8
METHOD_ORDER = 5  # of the solution; the embedded one has order 4
GAMMA = 0.21193756319429014
STAGE_A = np.zeros((N_STAGES, N_STAGES))
STAGE_A[1, :1] = [3.0]
STAGE_A[2, :2] = [2.849394379747939, 0.45842242204463923]
STAGE_A[3, :3] = [-6.954028509809101, 2.489845061869568, -10.358996098473584]
STAGE_A[4, :4] = [2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641]
STAGE_A[5, :5] = [
    -7.502846399306121,
    2.561846144803919,
    -11.627539656261098,
    -0.18268767659942256,
    0.030198172008377946,
]
STAGE_A[6, :6] = STAGE_A[5, :6]
STAGE_A[6, 5] = 1.0
STAGE_A[7, :7] = STAGE_A[6, :7]
STAGE_A[7, 6] = 1.0
STAGE_C = np.zeros((N_STAGES, N_STAGES))
STAGE_C[1, :1] = [-14.155112264123755]
STAGE_C[2, :2] = [-17.97296035885952, -2.859693295451294]
STAGE_C[3, :3] = [147.12150275711716, -1.41221402718213, 71.68940251302358]
STAGE_C[4, :4] = [165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306]
STAGE_C[5, :5] = [
    24.854864614690072,
    -3.0009227002832186,
    47.4931110020768,
    5.5814197821558125,
    -0.6610691825249471,
]
STAGE_C[6, :6] = [
    30.91273214028599,
    -3.1208243349937974,
    77.79954646070892,
    34.28646028294783,
    -19.097331116725623,
    -28.087943162872662,
]
STAGE_C[7, :7] = [
    37.80277123390563,
    -3.2571969029072276,
    112.26918849496327,
    66.9347231244047,
    -40.06618937091002,
    -54.66780262877968,
    -9.48861652309627,
]
STAGE_TIME = np.array(
    [
        0.0,
        0.6358126895828704,
        0.4095798393397535,
        0.9769306725060716,
        0.4288403609558664,
        1.0,
        1.0,
        1.0,
    ]
)
STAGE_GSUM = np.array(
    [
        0.21193756319429014,
        -0.42387512638858027,
        -0.3384627126235924,
        1.8046452872882734,
        2.325825639765069,
        0.0,
        0.0,
        0.0,
    ]
)
SOLUTION_M = np.zeros(N_STAGES)
SOLUTION_M[:7] = STAGE_A[7, :7]
SOLUTION_M[7] = 1.0
ERROR_E = np.zeros(N_STAGES)
ERROR_E[7] = 1.0
DENSE_H = np.array(
    [
        [
            25.948786856663858,
            -2.5579724845846235,
            10.433815404888879,
            -2.3679251022685204,
            0.524948541321073,
            1.1241088310450404,
            0.4272876194431874,
            -0.17202221070155493,
        ],
        [
            -9.91568850695171,
            -0.9689944594115154,
            3.0438037242978453,
            -24.495224566215796,
            20.176138334709044,
            15.98066361424651,
            -6.789040303419874,
            -6.710236069923372,
        ],
        [
            11.419903575922262,
            2.8879645146136994,
            72.92137995996029,
            80.12511834622643,
            -52.072871366152654,
            -59.78993625266729,
            -0.15582684282751913,
            4.883087185713722,
        ],
    ]
)

N_PROBE = 8  # sub-intervals of a step probed for a lever crossing
MAX_DYN = layout.N_DYN  # the largest model (scratch sizes)
MAX_DRIVE = layout.N_DRIVE
N_STATS = 7  # accepted, rejected, rhs evaluations, Jacobians, lever crossings, LU, valve switches


# ------------------------------------------------------------------ model dispatch
@njit(cache=True, inline="always")
def model_sizes(kind: int):
    """(dynamic states, all states) of model ``kind``."""
    if kind == CAR:
        return layout.N_DYN, layout.N_STATE
    return cr.N_DYN4, cr.N_STATE4


@njit(cache=True, inline="always")
def _model_rhs(kind, t, y, par, valve, drv, f, work):
    if kind == CAR:
        return car.rhs(t, y, par, valve, drv, f, work)
    return cr.corners_rhs(y, par, valve, drv, f, work)


@njit(cache=True, inline="always")
def _model_drive(kind, pt, pd, t, drv):
    if kind == CAR:
        drive.drive_at(pt, pd, t, drv)
    else:
        cr.path_at(pt, pd, t, drv)


@njit(cache=True)
def _dense(y0, y1, kd, theta, r):
    """Rodas5P dense output of component r at fraction theta of the step."""
    t1 = 1.0 - theta
    return t1 * y0[r] + theta * (y1[r] + t1 * (kd[0, r] + theta * (kd[1, r] + theta * kd[2, r])))


@njit(cache=True, inline="always")
def _lever_coefficients(kind, t, h, y0, y1, u, par, pt, pd, drv, lc):
    """Per lever, what its angle along an accepted step needs, into ``lc`` (4, 7).

    Car: the lever stroke is linear in the state, so along the dense output it
    is the same polynomial in theta of the strokes of y0, y1 and the dense
    coefficients K_r (the strokes of the stage increments combined with H);
    the track seat moves linearly within a step (steps end on breakpoints):
    lc[i] = (q(y0), q(y1), q(K1), q(K2), q(K3), seat(t), seat(t + h)).
    Corners: the height curve is known, nothing to prepare.
    """
    if kind != CAR:
        return
    drive.drive_at(pt, pd, t, drv)
    for i in range(4):
        lc[i, 5] = drv[layout.D_SEAT_Z + i]
    drive.drive_at(pt, pd, t + h, drv)
    for i in range(4):
        lc[i, 6] = drv[layout.D_SEAT_Z + i]
        lc[i, 0] = geometry.lever_stroke_of(y0, par, i)
        lc[i, 1] = geometry.lever_stroke_of(y1, par, i)
        for q in range(3):
            acc = 0.0
            for j in range(N_STAGES):
                acc += DENSE_H[q, j] * geometry.lever_stroke_of(u[j], par, i)
            lc[i, 2 + q] = acc


@njit(cache=True, inline="always")
def _lever_angle_at(kind, i, theta, t, h, lc, par, pt, pd, drv):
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
def _lever_angles_now(kind, y, par, drv, out):
    if kind == CAR:
        geometry.lever_angles(y, par, drv, out)
    else:
        for i in range(4):
            out[i] = cr.corner_lever_angle(drv[i], par, i)


@njit(cache=True, inline="always")
def _dead_zone(kind, par, i):
    if kind == CAR:
        return par[car_parameters.P_DZ]
    return par[i * cr.N_CPAR + cr.Q_DZ]


@njit(cache=True, inline="always")
def _dead_time(kind, par, i):
    if kind == CAR:
        return par[car_parameters.P_TD]
    return par[i * cr.N_CPAR + cr.Q_TD]


@njit(cache=True, inline="always")
def _model_jacobian(kind, t, y, par, valve, drv, f0, fst, ft, work, jac, atol, rtol, frozen, stats):
    """Jacobian of the dynamic columns into ``jac`` (all rows); returns the rhs code."""
    if kind == CORNERS:
        cr.corners_jacobian(y, par, valve, drv, jac, ft, work)  # ft as well
        return 0
    n = layout.N_DYN
    ns = layout.N_STATE
    for j in range(n):
        if frozen[j]:  # never moves: its column stays zero (linalg._frozen_states)
            continue
        yj = y[j]
        delta = 1.4901161193847656e-08 * max(abs(yj), atol[j] / rtol)
        y[j] = yj + delta
        flag = car.rhs(t, y, par, valve, drv, fst, work)
        stats[2] += 1
        y[j] = yj
        if flag != 0:
            return flag
        inv = 1.0 / delta
        for r in range(ns):
            jac[r, j] = (fst[r] - f0[r]) * inv
    return 0


@njit(cache=True, inline="always")
def _model_time_derivative(
    kind, t, h, y, par, valve, pt, pd, f0, ft, drv, drv_slope, drv_probe, work, stats
):
    """Partial derivative of f with respect to time through the inputs, into ``ft``."""
    ns = model_sizes(kind)[1]
    if kind == CORNERS:
        return  # analytic, filled with the Jacobian taken at this step's start
    seats_move = drive._drive_slope(pt, pd, t + 0.5 * h, drv_slope)
    if seats_move:
        delta_t = 1e-6
        drive.drive_at(pt, pd, t, drv)
        for j in range(layout.N_DRIVE):
            drv_probe[j] = drv[j] + delta_t * drv_slope[j]
        car.rhs(t, y, par, valve, drv_probe, ft, work)
        stats[2] += 1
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


@njit(cache=True, fastmath=linalg.LINALG_MATH)
def _stage_state(y, u, st, out, ns):
    """Stage point y + sum_j a_ij u_j (j < st) into ``out``."""
    for r in range(ns):
        out[r] = y[r]
    for j in range(st):
        a = STAGE_A[st, j]
        for r in range(ns):
            out[r] += a * u[j, r]


@njit(cache=True, fastmath=linalg.LINALG_MATH)
def _stage_rhs(fst, ft, u, st, h, out, ns):
    """Stage right side f(Y_i) + d_i h f_t + sum_j (c_ij/h) u_j into ``out``."""
    gs = STAGE_GSUM[st] * h
    for r in range(ns):
        out[r] = fst[r] + gs * ft[r]
    for j in range(st):
        c = STAGE_C[st, j] / h
        for r in range(ns):
            out[r] += c * u[j, r]


@njit(cache=True, fastmath=linalg.LINALG_MATH)
def _solve_stage(mat, piv, jac, hg, rhs_v, u, n, ns):
    """u = (I/hg - J)^-1 rhs for the n dynamic rows (LU), the quadratures by substitution."""
    for r in range(ns):
        u[r] = rhs_v[r]
    linalg._lu_solve(mat, piv, u, n)
    for r in range(n, ns):
        acc = rhs_v[r]
        for c in range(n):
            acc += jac[r, c] * u[c]
        u[r] = hg * acc


@njit(cache=True)
def _region(angle: float, dead_zone: float) -> int:
    """-1 below the dead zone (corner low), 0 inside, +1 above (corner high)."""
    if angle < -dead_zone:
        return -1
    if angle > dead_zone:
        return 1
    return 0


@njit(cache=True)
def _log_event(events, n_events, t, i, state):
    """Append (t, spring, new valve state); the buffer doubles when full."""
    if n_events >= events.shape[0]:
        grown = np.zeros((2 * events.shape[0] + 16, 3))
        grown[: events.shape[0]] = events
        events = grown
    events[n_events, 0] = t
    events[n_events, 1] = i
    events[n_events, 2] = state
    return events, n_events + 1


@njit(cache=True)
def _record(sol, n_sol, t, y, valve, ns):
    """Append (t, y, valve states) to the solution record; the buffer doubles when full."""
    if n_sol >= sol.shape[0]:
        grown = np.empty((2 * sol.shape[0] + 64, sol.shape[1]))
        grown[: sol.shape[0]] = sol
        sol = grown
    sol[n_sol, 0] = t
    for r in range(ns):
        sol[n_sol, 1 + r] = y[r]
    for i in range(4):
        sol[n_sol, 1 + ns + i] = valve[i]
    return sol, n_sol + 1


@njit(cache=True, inline="always")
def _update_valves(kind, t, angles, par, logic, pending, stats, events, n_events, log):
    """Lever regions, requests and valves at time t (MODEL.md section 4); True if a valve moved.

    ``logic`` (4, 3): region, request, valve per corner. An open valve closes
    at once when its request changes; a request opens its valve after it has
    stood for the dead time (``pending`` holds that time, inf if none).
    """
    changed = False
    for i in range(4):
        new_region = _region(angles[i], _dead_zone(kind, par, i))
        if new_region == logic[i, 0]:
            continue
        stats[4] += 1
        logic[i, 0] = new_region
        new_request = -new_region
        if new_request == logic[i, 1]:
            continue
        logic[i, 1] = new_request
        if logic[i, 2] != 0:
            logic[i, 2] = 0
            changed = True
            stats[6] += 1
            if log:
                events, n_events = _log_event(events, n_events, t, i, 0)
        pending[i] = t + _dead_time(kind, par, i) if new_request != 0 else np.inf
    for i in range(4):  # openings due now
        if logic[i, 1] != 0 and logic[i, 2] == 0 and pending[i] <= t + 1e-9:
            logic[i, 2] = logic[i, 1]
            pending[i] = np.inf
            changed = True
            stats[6] += 1
            if log:
                events, n_events = _log_event(events, n_events, t, i, logic[i, 2])
    return changed, events, n_events


@njit(cache=True)
def _fail_code(flag):
    if flag == status_codes._RHS_STOPPER:
        return status_codes.FAIL_STOPPER
    if flag == status_codes._RHS_RUBBER:
        return status_codes.FAIL_RUBBER
    return status_codes.FAIL_COLUMN


# ------------------------------------------------------------------ the kernel
@njit(cache=True, inline="always")
def _integrate(
    kind: int,
    y: np.ndarray,
    par: np.ndarray,
    pt: np.ndarray,
    pd: np.ndarray,
    t0: float,
    t_end: float,
    out_times: np.ndarray,
    y_out: np.ndarray,
    valve_out: np.ndarray,
    rtol: float,
    atol: np.ndarray,
    h_prop_io: np.ndarray,
    h_max: float,
    event_tol: float,
    max_steps: int,
    valves_enabled: bool,
    jac_every: int,
    use_structure: bool,
    logic: np.ndarray,
    pending: np.ndarray,
    events: np.ndarray,
    stats: np.ndarray,
    record: bool,
    sol: np.ndarray,
):
    """Integrate model ``kind`` from t0 to ``t_end`` with event-exact valve logic.

    Parameters
    ----------
    kind : int
        ``CAR`` or ``CORNERS``.
    y : ndarray
        State at t0 (model layout), overwritten with the state at the end.
    par : ndarray
        Flat parameters of the model (:func:`lvsim.model.car_parameters.pack_parameters`, or
        the corners' (4, N_CPAR) table flattened).
    pt, pd : ndarray
        Inputs: breakpoints [s] and values (piecewise linear, car) or the
        advance's [t0, t1] and height curve (corners, :func:`lvsim.model.corner_model.path_at`).
    t0, t_end : float
        Start and end time [s].
    out_times, y_out, valve_out : ndarray
        Sorted sample times [s] and the arrays their states and valve states
        are written to (dense output); may be empty.
    rtol, atol : float, ndarray
        Relative and absolute (per dynamic state) tolerances.
    h_prop_io : ndarray (1,)
        Proposed first step [s], overwritten with the proposal for the next call.
    h_max, event_tol : float
        Largest step and resolution of the lever crossings [s].
    max_steps : int
        Limit on accepted plus rejected steps in this call.
    valves_enabled : bool
        False keeps every valve closed.
    jac_every : int
        The car's finite-difference Jacobian is kept for up to this many
        accepted steps (renewed after a rejected step or a valve switch).
    use_structure : bool
        Car: solve the stages through the bogie blocks and the Schur
        complement of the positions where the Jacobian has that structure.
    logic, pending : ndarray
        (4, 3) int64 lever region, request and valve per corner, and (4,) time
        of each pending opening [s]; updated in place (a call continues the
        previous one's valve logic).
    events : ndarray (m, 3)
        Buffer for the valve events (t, spring, new state); grown when full.
    stats : ndarray (N_STATS,) of int64
        Counters, incremented.
    record : bool
        Record the solution on the solver's own steps into ``sol``: the start
        and, for every accepted step, the dense output at a quarter, half,
        three quarters and the end of it (a summary taken from these points
        does not depend on the sampling ``out_times``).
    sol : ndarray (m, 1 + ns + 4)
        Buffer for the recorded points (time, state, valve states); grown when full.

    Returns
    -------
    status, t_reached, n_out, events, n_events, sol, n_sol
    """
    n, ns = model_sizes(kind)
    n_out_total = out_times.shape[0]
    n_events = 0
    y1 = np.empty(ns)
    ytmp = np.empty(ns)
    ycut = np.empty(ns)
    f0 = np.empty(ns)
    f1 = np.empty(ns)
    fst = np.empty(ns)
    rv = np.empty(ns)
    u = np.zeros((N_STAGES, ns))
    kd = np.zeros((3, ns))
    lc = np.zeros((4, 7))
    work = np.empty(layout.N_WORK)
    ft = np.zeros(ns)
    angles = np.empty(4)
    jac = np.zeros((ns, n))
    mat = np.empty((n, n))
    piv = np.zeros(n, dtype=np.int64)
    red = np.zeros(MAX_DYN, dtype=np.int64)
    vpos = np.zeros(MAX_DYN, dtype=np.int64)
    pos = np.zeros(linalg.N_POS, dtype=np.int64)
    jrp = np.empty((MAX_DYN, linalg.N_POS))
    wred = np.empty(MAX_DYN)
    structured = False
    m_red = 0
    n_pos = 0
    if kind == CAR:
        frozen = linalg._frozen_states(par)
        analytic_jacobian = False
        m_red, n_pos = linalg.reduced_layout(frozen, red, vpos, pos)
    else:
        frozen = np.zeros(n, dtype=np.bool_)
        analytic_jacobian = True
    expo = 1.0 / METHOD_ORDER
    jac_age = -1
    h_lu = -1.0
    valve = logic[:, 2].copy()

    t = t0
    drv = np.empty(MAX_DRIVE)
    drv_slope = np.empty(MAX_DRIVE)
    drv_probe = np.empty(MAX_DRIVE)
    i_out = 0
    while i_out < n_out_total and out_times[i_out] <= t0:
        for j in range(ns):
            y_out[i_out, j] = y[j]
        for i in range(4):
            valve_out[i_out, i] = valve[i]
        i_out += 1
    _model_drive(kind, pt, pd, t, drv)
    if valves_enabled:
        _lever_angles_now(kind, y, par, drv, angles)
        _, events, n_events = _update_valves(
            kind, t, angles, par, logic, pending, stats, events, n_events, kind == CAR
        )
        for i in range(4):
            valve[i] = logic[i, 2]

    n_sol = 0
    if record:
        sol, n_sol = _record(sol, n_sol, t, y, valve, ns)
    flag = _model_rhs(kind, t, y, par, valve, drv, f0, work)
    stats[2] += 1
    if flag != 0:
        return _fail_code(flag), t, i_out, events, n_events, sol, n_sol
    h_prop = h_prop_io[0]
    h_min = 1e-12 * max(1.0, abs(t_end))
    last_fail = status_codes.OK
    n_attempts = 0
    while t < t_end - 1e-12 * max(1.0, abs(t_end)):
        if n_attempts >= max_steps:
            h_prop_io[0] = h_prop
            return status_codes.FAIL_MAXSTEPS, t, i_out, events, n_events, sol, n_sol
        # the step ends on the next input breakpoint, pending opening or t_end
        t_target = t_end
        tb = drive._next_breakpoint(pt, t, 1e-12)
        if tb < t_target:
            t_target = tb
        for i in range(4):
            if t + 1e-12 < pending[i] < t_target:
                t_target = pending[i]
        h_prop = min(h_prop, h_max)
        h = h_prop
        if t + h >= t_target - 1e-12:
            h = t_target - t
        if h < h_min:
            h_prop_io[0] = h_prop
            if last_fail != status_codes.OK:
                return last_fail, t, i_out, events, n_events, sol, n_sol
            return status_codes.FAIL_STEP, t, i_out, events, n_events, sol, n_sol
        n_attempts += 1
        hg = GAMMA * h

        # ---- Jacobian and the stage matrix
        ok = True
        if analytic_jacobian or jac_age >= jac_every or jac_age < 0:
            _model_drive(kind, pt, pd, t, drv)
            flag = _model_jacobian(
                kind, t, y, par, valve, drv, f0, fst, ft, work, jac, atol, rtol, frozen, stats
            )
            if flag != 0:
                ok = False
                last_fail = _fail_code(flag)
            stats[3] += 1
            jac_age = 0
            h_lu = -1.0
            structured = (
                ok and kind == CAR and use_structure and linalg._has_structure(jac, pos, n_pos)
            )
        if ok and h != h_lu:
            if structured:
                ok = linalg._factor_reduced(jac, hg, red, vpos, m_red, pos, n_pos, mat, piv, jrp)
            else:
                for r in range(n):
                    for c in range(n):
                        mat[r, c] = -jac[r, c]
                    mat[r, r] += 1.0 / hg
                ok = linalg._lu_factor(mat, piv, n)
            stats[5] += 1
            h_lu = h
        if not ok:
            h_prop = 0.25 * h
            stats[1] += 1
            if jac_age > 0:  # one taken at this very point would come out the same
                jac_age = -1
            continue
        _model_time_derivative(
            kind, t, h, y, par, valve, pt, pd, f0, ft, drv, drv_slope, drv_probe, work, stats
        )

        # ---- stages
        for st in range(N_STAGES):
            if st == 0:
                for r in range(ns):
                    fst[r] = f0[r]
            else:
                _stage_state(y, u, st, ytmp, ns)
                ts = t + STAGE_TIME[st] * h
                _model_drive(kind, pt, pd, ts, drv)
                flag = _model_rhs(kind, ts, ytmp, par, valve, drv, fst, work)
                stats[2] += 1
                if flag != 0:
                    ok = False
                    last_fail = _fail_code(flag)
                    break
            _stage_rhs(fst, ft, u, st, h, rv, ns)
            if structured:
                linalg._solve_reduced(
                    jac, hg, red, vpos, m_red, pos, n_pos, mat, piv, jrp, rv, u[st], wred, n, ns
                )
            else:
                _solve_stage(mat, piv, jac, hg, rv, u[st], n, ns)
        if not ok:
            h_prop = 0.25 * h
            stats[1] += 1
            continue
        # ---- solution and error estimate
        finite = True
        for r in range(ns):
            acc = y[r]
            for j in range(N_STAGES):
                acc += SOLUTION_M[j] * u[j, r]
            y1[r] = acc
            if not math.isfinite(acc):
                finite = False
        if not finite:
            last_fail = status_codes.FAIL_NONFINITE
            h_prop = 0.25 * h
            stats[1] += 1
            if jac_age > 0:  # one taken at this very point would come out the same
                jac_age = -1
            continue
        err = 0.0
        for r in range(n):
            e = 0.0
            for j in range(N_STAGES):
                e += ERROR_E[j] * u[j, r]
            e /= atol[r] + rtol * max(abs(y[r]), abs(y1[r]))
            err += e * e
        err = math.sqrt(err / n)
        if err > 1.0:
            h_prop = h * max(0.2, 0.9 * err ** (-expo))
            stats[1] += 1
            if jac_age > 0:  # one taken at this very point would come out the same
                jac_age = -1
            continue
        _model_drive(kind, pt, pd, t + h, drv)
        flag = _model_rhs(kind, t + h, y1, par, valve, drv, f1, work)
        stats[2] += 1
        if flag != 0:
            last_fail = _fail_code(flag)
            h_prop = 0.25 * h
            stats[1] += 1
            continue
        last_fail = status_codes.OK
        stats[0] += 1
        jac_age += 1
        # ---- lever crossings inside the accepted step
        s_cut = 2.0
        if valves_enabled:
            _lever_coefficients(kind, t, h, y, y1, u, par, pt, pd, drv_probe, lc)
            for i in range(4):
                region = logic[i, 0]
                dz = _dead_zone(kind, par, i)
                s_lo = 0.0
                s_hi = -1.0
                for m in range(1, N_PROBE + 1):
                    s = m / N_PROBE
                    a = _lever_angle_at(kind, i, s, t, h, lc, par, pt, pd, drv_probe)
                    if _region(a, dz) != region:
                        s_hi = s
                        break
                    s_lo = s
                if s_hi < 0.0 or s_lo >= s_cut:
                    continue
                # bisection: s_lo keeps the old region, s_hi is past the boundary
                while (s_hi - s_lo) * h > event_tol:
                    s_mid = 0.5 * (s_lo + s_hi)
                    a = _lever_angle_at(kind, i, s_mid, t, h, lc, par, pt, pd, drv_probe)
                    if _region(a, dz) == region:
                        s_lo = s_mid
                    else:
                        s_hi = s_mid
                if s_hi < s_cut:
                    s_cut = s_hi
        cut = s_cut < 1.0
        t_new = t + s_cut * h if cut else t + h
        if record or cut or (i_out < n_out_total and out_times[i_out] <= t_new + 1e-12):
            # dense output coefficients K_r = sum_j H_rj u_j
            for q in range(3):
                for r in range(ns):
                    acc = 0.0
                    for j in range(N_STAGES):
                        acc += DENSE_H[q, j] * u[j, r]
                    kd[q, r] = acc
        if cut:
            for r in range(ns):
                ycut[r] = _dense(y, y1, kd, s_cut, r)
            t_new = t + s_cut * h
        else:
            for r in range(ns):
                ycut[r] = y1[r]
            t_new = t + h
        while i_out < n_out_total and out_times[i_out] <= t_new + 1e-12:
            s = (out_times[i_out] - t) / h
            if s > 1.0:
                s = 1.0
            for r in range(ns):
                y_out[i_out, r] = _dense(y, y1, kd, s, r)
            for i in range(4):
                valve_out[i_out, i] = valve[i]
            i_out += 1
        if record:
            s_end = s_cut if cut else 1.0
            for q in range(1, 4):
                for r in range(ns):
                    ytmp[r] = _dense(y, y1, kd, 0.25 * q * s_end, r)
                sol, n_sol = _record(sol, n_sol, t + 0.25 * q * s_end * h, ytmp, valve, ns)
            sol, n_sol = _record(sol, n_sol, t_new, ycut, valve, ns)
        t = t_new
        for r in range(ns):
            y[r] = ycut[r]
        changed = False
        if valves_enabled:
            _model_drive(kind, pt, pd, t, drv)
            _lever_angles_now(kind, y, par, drv, angles)
            changed, events, n_events = _update_valves(
                kind, t, angles, par, logic, pending, stats, events, n_events, kind == CAR
            )
            for i in range(4):
                valve[i] = logic[i, 2]
        if changed:
            jac_age = -1
        if changed or cut:
            _model_drive(kind, pt, pd, t, drv)
            flag = _model_rhs(kind, t, y, par, valve, drv, f0, work)
            stats[2] += 1
            if flag != 0:
                h_prop_io[0] = h_prop
                return _fail_code(flag), t, i_out, events, n_events, sol, n_sol
        else:
            for r in range(ns):
                f0[r] = f1[r]
        fac = 5.0 if err < 1e-12 else min(5.0, max(0.2, 0.9 * err ** (-expo)))
        if 1.0 <= fac < 1.2:
            fac = 1.0  # keep the step (and the factorised stage matrix)
        # a step shortened by a breakpoint or an event does not shrink the next one
        h_prop = max(h_prop, h * fac) if fac >= 1.0 else h * fac
    h_prop_io[0] = h_prop
    return last_fail, t, i_out, events, n_events, sol, n_sol


# ------------------------------------------------------------------ entry points
# The kernel above is one source, inlined into one compiled entry point per
# model with the model kind a constant: numba prunes the other model's branches
# before compiling, so `lvsim run` never compiles the corners' code and the FMU
# never the car's. The two argument lists are spelled out: numba cannot forward
# *args into an inlined function.
@njit(cache=True)
def integrate_car(
    y,
    par,
    pt,
    pd,
    t0,
    t_end,
    out_times,
    y_out,
    valve_out,
    rtol,
    atol,
    h_prop_io,
    h_max,
    event_tol,
    max_steps,
    valves_enabled,
    jac_every,
    use_structure,
    logic,
    pending,
    events,
    stats,
    record,
    sol,
):
    """:func:`integrate` for the car model (``CAR``); same arguments after ``kind``."""
    return _integrate(
        CAR,
        y,
        par,
        pt,
        pd,
        t0,
        t_end,
        out_times,
        y_out,
        valve_out,
        rtol,
        atol,
        h_prop_io,
        h_max,
        event_tol,
        max_steps,
        valves_enabled,
        jac_every,
        use_structure,
        logic,
        pending,
        events,
        stats,
        record,
        sol,
    )


@njit(cache=True)
def integrate_corners(
    y,
    par,
    pt,
    pd,
    t0,
    t_end,
    out_times,
    y_out,
    valve_out,
    rtol,
    atol,
    h_prop_io,
    h_max,
    event_tol,
    max_steps,
    valves_enabled,
    jac_every,
    use_structure,
    logic,
    pending,
    events,
    stats,
    record,
    sol,
):
    """:func:`integrate` for the four corners (``CORNERS``); same arguments after ``kind``."""
    return _integrate(
        CORNERS,
        y,
        par,
        pt,
        pd,
        t0,
        t_end,
        out_times,
        y_out,
        valve_out,
        rtol,
        atol,
        h_prop_io,
        h_max,
        event_tol,
        max_steps,
        valves_enabled,
        jac_every,
        use_structure,
        logic,
        pending,
        events,
        stats,
        record,
        sol,
    )


def integrate(kind: int, *args):
    """Integrate model ``kind`` (``CAR`` or ``CORNERS``): the kernel :func:`_integrate`.

    Parameters and returns as documented there.
    """
    if kind == CAR:
        return integrate_car(*args)
    if kind == CORNERS:
        return integrate_corners(*args)
    raise ValueError(f"model kind {kind!r}: CAR (0) or CORNERS (1)")
