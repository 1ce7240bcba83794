"""The car model: state layout, right-hand side, inputs and set-up (one source of truth).

State vector ``y`` (SI units), 44 entries:

====  =========================================  ======
idx   meaning                                    unit
====  =========================================  ======
0-5   body x, y, z, roll phi, pitch theta, yaw psi  m, rad
6-11  their rates                                m/s, rad/s
12-15 laminated rubber height h2 of springs 1-4  m
16-19 no-load air column height h01, springs 1-4 m (air mass)
20-23 sub tank absolute pressure, springs 1-4    Pa
24-25 car body twist tau (end 1 minus end 2), rate  rad, rad/s
26-27 lateral damper elongation, bogie 1, 2      m
28-31 bogie frame bounce z_f1, roll phi_f1,      m, rad
      bounce z_f2, roll phi_f2 (on the primary)
32-35 their rates                                m/s, rad/s
36-39 air drawn from the main tank, per LV       kg
40-43 air exhausted to atmosphere, per LV        kg
====  =========================================  ======

Entries 0-35 are the dynamic states; 36-43 are quadratures (they feed nothing
back). The twist and damper states belong to optional parts (MODEL.md section
11), the frame states to the car as built (MODEL.md section 12, vehicle
``default``); with those parts off they stay at zero. The leveling valves' discrete
states (lever region, request, valve state, pending opening time) live beside
``y`` in the integrator.

Integration is :func:`lvsim.model.integrator.integrate` (model ``CAR``), the one
integrator of lvsim (Rodas5P with event-exact valve logic). This module gives
it the car's right-hand side :func:`rhs`, the inputs (:func:`drive_at`), the
frozen states, and the car's structured linear algebra: the stage equations
are solved through the bogie blocks and a Schur complement on the body
positions (see ``_has_structure``), or by a dense LU where that structure
does not hold.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from lvsim.model.physics.air_spring import air_column_rates, air_spring_force, rubber_height_rate
from lvsim.model.physics.body import shear_spring_force, stopper_force_checked
from lvsim.model.physics.bogie_frame import (
    frame_point_lateral,
    frame_point_vertical,
    primary_bounce_force,
    primary_roll_moment,
)
from lvsim.model.physics.leveling_valve import lever_angle
from lvsim.model.physics.pneumatics import (
    leveling_valve_mass_flow,
    orifice_mass_flow,
    pipe_orifice_mass_flow,
)

# ---------------------------------------------------------------- state layout
N_DYN = 36
N_STATE = 44
IX, IY, IZ, IROLL, IPITCH, IYAW = 0, 1, 2, 3, 4, 5
IVEL = 6
IH2 = 12
IH01 = 16
IPSUB = 20
ITWIST = 24
ITWIST_RATE = 25
IDAMP = 26
IFRAME = 28  # 28 + 2 b: bounce of frame b (0, 1); 29 + 2 b: its roll
IFRAME_RATE = 32  # their rates, same order
IAIRIN = 36
IAIROUT = 40

# ------------------------------------------------------------ parameter layout
(
    P_MASS,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_A,
    P_B,
    P_HG,
    P_AREA,
    P_K,
    P_C,
    P_H02,
    P_VSUB,
    P_ASUB,
    P_PMT,
    P_P0,
    P_T0,
    P_R,
    P_KAPPA,
    P_LINBAND,
    P_LEVER,
    P_DZ,
    P_TD,
    P_AIN,
    P_AEX,
    P_K0,
    P_ASHEAR,
    P_A1,
    P_A2,
    P_GAP,
    P_HST,
    P_G,
    P_HREF,
    P_FORCE_HEIGHT,
    P_E1,
    P_E2,
    P_E3,
    P_E4,
    # optional parts (MODEL.md section 11); P_OPTIONS = 0 switches them all off
    P_OPTIONS,
    P_DPV_DP,
    P_DPV_AREA,
    P_ARB_K,
    P_LD_C,
    P_LD_K,
    P_LD_H,
    P_TORS_K,
    P_TORS_C,
    P_TORS_I,
    P_PROP_SPAN,
    P_DEFLATED,
    P_EMERG_K,
    P_DEFL_LOAD,
    P_DEFL_H1,
    # bogie frames on their primary suspension (MODEL.md section 12)
    P_FRAMES,  # 1: frames bounce and roll on the primary; 0: fixed to the track
    P_FRAME_MASS,
    P_FRAME_INERTIA,  # roll inertia about the axle-box axis, I_f + m_f (h_f - h_a)^2
    P_KP,  # axle-box spring stiffness, each [N/m]
    P_CP,  # axle-box damping, each [N s/m]
    P_BP,  # half the lateral axle-box spacing [m]
    P_HA,  # axle (frame roll axis) height above the rails [m]
    P_HF,  # frame CG height above the rails [m]
    P_HSEAT,  # air spring seat height above the rails [m]
    P_HC,  # car body CG height above the rails at the reference pose [m]
    P_RLAM,  # laminar resistance of the sub tank connection [Pa s/kg]
    P_STATIC_LOAD,  # static load of each air spring at the reference pose, W [N]
) = range(64)
N_PAR = 64

# ------------------------------------------------------------ drive (inputs) layout
# Time-dependent inputs, tabulated at breakpoints and linear in between:
D_FORCE_Y = 0  # external lateral force at the CG (raised by P_FORCE_HEIGHT) [N]
D_MOMENT_X = 1  # external roll moment on the body [N m]
D_SEAT_Z = 2  # 2..5: vertical displacement of the bogie seat of spring 1..4 [m]
D_SEAT_Y = 6  # 6..9: lateral displacement of the bogie seat of spring 1..4 [m]
D_STOPPER_Y = 10  # 10..11: lateral displacement of the stopper base of bogie 1, 2 [m]
D_SEAT_X = 12  # 12..15: longitudinal displacement of the bogie seat of spring 1..4 [m]
D_MOMENT_Z = 16  # external yaw moment on the body [N m]
D_FRAME_ACC_Y = 17  # 17..18: lateral field on the masses of bogie 1, 2 (curve) [m/s^2]
N_DRIVE = 19

# Scratch of rhs: body force and moment sums, then per bogie b the loads the
# body puts on its frame (see :func:`frame_loads`) at W_FRAME + 4 b.
W_FRAME = 6
N_WORK = 14

# Status codes of the integrator
OK = 0
FAIL_STOPPER = 1
FAIL_NONFINITE = 2
FAIL_STEP = 3
FAIL_MAXSTEPS = 4
FAIL_COLUMN = 5
FAIL_RUBBER = 6
STATUS_MESSAGES = {
    OK: "ok",
    FAIL_STOPPER: "the lateral stopper reached its tan singularity (q = a2*pi/2): the lateral "
    "force is more than the stoppers can hold",
    FAIL_NONFINITE: "a state became non-finite",
    FAIL_STEP: "the step size fell below the minimum step",
    FAIL_MAXSTEPS: "the maximum number of steps was reached",
    FAIL_COLUMN: "an air spring's air column height reached zero",
    FAIL_RUBBER: "a laminated rubber's height reached zero (the spring is pressed flat)",
}

# RHS flags
_RHS_OK = 0
_RHS_STOPPER = 1
_RHS_COLUMN = 2
_RHS_RUBBER = 3


@njit(cache=True)
def corner_x(par: np.ndarray, i: int) -> float:
    """Longitudinal position of air spring i (0-based) relative to the CG [m]."""
    return par[P_A] if i < 2 else -par[P_A]


@njit(cache=True)
def corner_y(par: np.ndarray, i: int) -> float:
    """Lateral position of air spring i (0-based) relative to the CG [m] (1, 3 left)."""
    return par[P_B] if i % 2 == 0 else -par[P_B]


@njit(cache=True)
def twist_weight(i: int) -> float:
    """Share of the body twist tau in the roll of the end holding spring i: +1/2, -1/2."""
    return 0.5 if i < 2 else -0.5


@njit(cache=True)
def corner_height_change(y: np.ndarray, par: np.ndarray, i: int) -> float:
    """Vertical displacement of the body at spring i: z + y_i (phi +- tau/2) - x_i theta [m]."""
    roll = y[IROLL] + twist_weight(i) * y[ITWIST]
    return y[IZ] + corner_y(par, i) * roll - corner_x(par, i) * y[IPITCH]


@njit(cache=True)
def frame_roll(y: np.ndarray, b: int) -> float:
    """Roll phi_f of bogie frame b (0, 1) on its primary, relative to the track [rad]."""
    return y[IFRAME + 2 * b + 1]


@njit(cache=True)
def seat_lateral(y: np.ndarray, par: np.ndarray, drive: np.ndarray, i: int) -> float:
    """Lateral displacement of the bogie seat of spring i [m] (track plus frame roll)."""
    return drive[D_SEAT_Y + i] + frame_point_lateral(
        frame_roll(y, i // 2), par[P_HSEAT] - par[P_HA]
    )


@njit(cache=True)
def stopper_base_lateral(y: np.ndarray, par: np.ndarray, drive: np.ndarray, b: int) -> float:
    """Lateral displacement of the stopper base on bogie b [m] (track plus frame roll)."""
    h_stop = par[P_HC] - par[P_HST]
    return drive[D_STOPPER_Y + b] + frame_point_lateral(frame_roll(y, b), h_stop - par[P_HA])


@njit(cache=True)
def bogie_roll(y: np.ndarray, par: np.ndarray, drive: np.ndarray, b: int) -> float:
    """Roll of bogie frame b [rad]: the track's (z_seat,L - z_seat,R)/(2 b) plus phi_f."""
    track = (drive[D_SEAT_Z + 2 * b] - drive[D_SEAT_Z + 2 * b + 1]) / (2.0 * par[P_B])
    return track + frame_roll(y, b)


@njit(cache=True)
def lever_stroke_of(v: np.ndarray, par: np.ndarray, i: int) -> float:
    """The state-linear part of the height change of spring i, for a state or its rate.

    z + y_i (phi +- tau/2) - x_i theta - (z_f + y_i phi_f); the track's seat
    input is subtracted by the caller. Applied to dy/dt it gives the rate.
    """
    wy = corner_y(par, i)
    out = v[IZ] + wy * (v[IROLL] + twist_weight(i) * v[ITWIST]) - corner_x(par, i) * v[IPITCH]
    if par[P_FRAMES] != 0.0:
        b = i // 2
        out -= frame_point_vertical(v[IFRAME + 2 * b], v[IFRAME + 2 * b + 1], wy)
    return out


@njit(cache=True)
def spring_height(y: np.ndarray, par: np.ndarray, drive: np.ndarray, i: int) -> float:
    """Total height of air spring i (spring + rubber), body corner minus seat [m].

    H_i = H_ref + z + y_i (phi +- tau/2) - x_i theta - z_seat,i, the seat the
    track's input plus, with frames on their primary, the frame's
    z_f + y_i phi_f (:func:`lever_stroke_of`).
    """
    return par[P_HREF] + lever_stroke_of(y, par, i) - drive[D_SEAT_Z + i]


@njit(cache=True)
def spring_force(y: np.ndarray, par: np.ndarray, i: int, h1: float, deflated: bool) -> float:
    """Vertical force of spring i on the body [N] at air column height h1 [m].

    The air's A0 P0 (h01/h1 - 1) (seed Eq. 1), or, deflated, the emergency
    spring's W + k_e (h1_defl - h1).
    """
    if deflated:
        return par[P_DEFL_LOAD] + par[P_EMERG_K] * (par[P_DEFL_H1] - h1)
    return air_spring_force(y[IH01 + i], h1, par[P_AREA], par[P_P0])


@njit(cache=True)
def lever_angles(y: np.ndarray, par: np.ndarray, drive: np.ndarray, out: np.ndarray) -> None:
    """Lever angle of each LV [rad] into ``out``; the lever senses body minus seat, H - H_ref."""
    for i in range(4):
        dz = spring_height(y, par, drive, i) - par[P_HREF]
        out[i] = lever_angle(dz, par[P_E1 + i], par[P_LEVER])


@njit(cache=True)
def _add_force_moment(rx, ry, rz, fx, fy, fz, phi, theta, psi, acc):
    """Add force (fx, fy, fz) at body point r0 (displaced to first order) to acc[0:6]."""
    # displaced lever arm r = r0 + w x r0 (first order)
    dx = theta * rz - psi * ry
    dy = psi * rx - phi * rz
    dz = phi * ry - theta * rx
    rx += dx
    ry += dy
    rz += dz
    acc[0] += fx
    acc[1] += fy
    acc[2] += fz
    acc[3] += ry * fz - rz * fy
    acc[4] += rz * fx - rx * fz
    acc[5] += rx * fy - ry * fx


@njit(cache=True)
def _roll_moment(ry, rz, fy, fz, phi):
    """Moment of force (0, fy, fz) at body point (., ry, rz) about the body's own longitudinal
    axis [N m], the generalised force of the body twist.

    The axis turns with the body's yaw and pitch, so only the roll displaces the
    lever arm: M = (r_y - phi r_z) f_z - (r_z + phi r_y) f_y. (Taken about the
    fixed x axis instead, the yaw would add psi r_x f_z, a spurious twist moment of
    the end's vertical load, which does not cancel within one end.)
    """
    ry2 = ry - phi * rz
    rz2 = rz + phi * ry
    return ry2 * fz - rz2 * fy


@njit(cache=True)
def _proportional_opening(angle: float, state: int, dead_zone: float, span: float) -> float:
    """Opening fraction of a proportional LV, 0..1 [-].

    The valve opens linearly with the lever angle beyond the dead-zone edge on its
    side (inlet below, exhaust above) and is fully open ``span`` beyond it:
    f = clip((|lambda| - lambda_dz) / span, 0, 1).
    """
    excess = (-angle if state > 0 else angle) - dead_zone
    if excess <= 0.0:
        return 0.0
    if excess >= span:
        return 1.0
    return excess / span


@njit(cache=True)
def _spring_pressure(y, par, drive, i):
    """Absolute pressure of air spring i, P0 h01 / h1 [Pa] (h1 from the current pose)."""
    return par[P_P0] * y[IH01 + i] / (spring_height(y, par, drive, i) - y[IH2 + i])


@njit(cache=True)
def rhs(
    t: float,
    y: np.ndarray,
    par: np.ndarray,
    valve: np.ndarray,
    drive: np.ndarray,
    dydt: np.ndarray,
    work: np.ndarray,
) -> int:
    """Right-hand side dy/dt of the full model (MODEL.md sections 1-5, 11 and 12).

    Parameters
    ----------
    t : float
        Time [s] (the model depends on time only through ``drive``).
    y : ndarray (N_STATE,)
        State, layout in this module's docstring.
    par : ndarray (N_PAR,)
        Flat parameters (see :func:`lvsim.model.solver.pack_parameters`).
    valve : ndarray (4,) of int
        Valve states s_i: +1 inlet, 0 closed, -1 exhaust.
    drive : ndarray (N_DRIVE,)
        Inputs at time t (layout: the ``D_*`` constants): external lateral
        force (+y, to the left) [N], roll and yaw moments [N m], seat
        displacements of the bogies [m], lateral field on the bogies [m/s^2].
    dydt : ndarray (N_STATE,)
        Output.
    work : ndarray (N_WORK,)
        Scratch: the body force and moment sums, and per bogie the loads the
        body puts on its frame (read by :func:`frame_loads`).

    Returns
    -------
    int
        0 if the state is admissible, 1 if a stopper reached its tan singularity,
        2 if an air column height is not positive, 3 if a laminated rubber
        height is not positive.

    Notes
    -----
    The optional parts (MODEL.md section 11) are all behind one flag,
    ``par[P_OPTIONS]``; with it 0 the model is the seed's and the extra states
    (twist, damper elongations) stay at rest.

    - Car body torsion: the body ends at bogie 1 and 2 roll by phi + tau/2 and
      phi - tau/2; every force acting at an end enters the twist equation
      I_t tau'' = (M_x,1 - M_x,2)/2 - k_t tau - c_t tau' with I_t = Ixx/4 (two
      rigid halves).
    - Anti-roll bar: M_x = -k_arb (phi_end - phi_bogie) on the body, with the
      bogie roll phi_bogie = (z_seat,L - z_seat,R)/(2 b) + phi_f.
    - Lateral damper (Maxwell): F = k_s (d - u) with d the body-bogie lateral
      displacement at the damper line and c u' = k_s (d - u).
    - Differential pressure valve: for |p_L - p_R| > dP_set nozzle flow (Eq. 2)
      from the higher spring p_hi to an effective downstream p_lo + dP_set.
    - Proportional LV: the LV flow times :func:`_proportional_opening`.
    - Deflated air springs: F = W + k_e (h1_ref - h1) (emergency spring in
      series with the laminated rubber); no air flows.

    Bogie frames (MODEL.md section 12, ``par[P_FRAMES]``): each frame b bounces
    and rolls on its primary about the axle-box axis (height h_a),

        m_f z_f'' = -(F_L + F_R - 2 W) - 4 (k_p z_f + c_p z_f'),
        I_fa phi_f'' = M_b + m_f g (h_f - h_a) phi_f - m_f a_y (h_f - h_a)
                       - 4 b_p^2 (k_p phi_f + c_p phi_f'),

    M_b the roll moment about that axis of the forces the body puts on the
    frame, each at its point: the air spring loads where the spring tops
    stand (the P-delta of the displaced load paths), the shear forces at the
    spring tops, the stopper and damper forces at their heights, the anti-roll
    bar. The frame carries the seats, the stopper and damper bases and the LV
    rods, so its z_f + y_i phi_f enters every spring height and lever angle.
    """
    if work.shape[0] < N_WORK or dydt.shape[0] < N_STATE or y.shape[0] < N_STATE:
        raise ValueError("rhs: y and dydt need N_STATE entries, work N_WORK")
    phi = y[IROLL]
    theta = y[IPITCH]
    psi = y[IYAW]
    tau = y[ITWIST]  # stays 0 for a rigid car body
    mass = par[P_MASS]
    area = par[P_AREA]
    p0 = par[P_P0]
    temp = par[P_T0]
    gas = par[P_R]
    kappa = par[P_KAPPA]
    band = par[P_LINBAND]
    hg = par[P_HG]
    h_top = par[P_HC] - hg - par[P_HA]  # spring tops above the frame roll axis
    options = par[P_OPTIONS] != 0.0
    deflated = options and par[P_DEFLATED] != 0.0
    torsion = options and par[P_TORS_K] > 0.0
    proportional = options and par[P_PROP_SPAN] > 0.0
    m_twist = 0.0
    for k in range(N_WORK):
        work[k] = 0.0
    axis_1 = _axis_lateral(par, drive, 0)
    axis_2 = _axis_lateral(par, drive, 1)
    for i in range(4):
        b = i // 2
        wf = W_FRAME + 4 * b
        axis_y = axis_1 if b == 0 else axis_2
        xi = corner_x(par, i)
        yi = corner_y(par, i)
        phi_i = phi + twist_weight(i) * tau  # roll of the body end holding spring i
        height = spring_height(y, par, drive, i)
        h2 = y[IH2 + i]
        if h2 <= 0.0:
            return _RHS_RUBBER
        h1 = height - h2
        if h1 <= 0.0:
            return _RHS_COLUMN
        h01 = y[IH01 + i]
        dydt[IAIRIN + i] = 0.0
        dydt[IAIROUT + i] = 0.0
        f_vert = spring_force(y, par, i, h1, deflated)
        dydt[IH2 + i] = rubber_height_rate(h2, f_vert, par[P_K], par[P_C], par[P_H02])
        if deflated:
            dydt[IH01 + i] = 0.0
            dydt[IPSUB + i] = 0.0
        else:
            p_spring = p0 * h01 / h1
            m_sub = pipe_orifice_mass_flow(
                y[IPSUB + i], p_spring, par[P_ASUB], par[P_RLAM], temp, gas, kappa, band
            )
            m_lv = leveling_valve_mass_flow(
                valve[i], p_spring, par[P_PMT], p0, par[P_AIN], par[P_AEX], temp, gas, kappa, band
            )
            if proportional and valve[i] != 0:
                angle = lever_angle(height - par[P_HREF], par[P_E1 + i], par[P_LEVER])
                m_lv *= _proportional_opening(angle, valve[i], par[P_DZ], par[P_PROP_SPAN])
            if m_lv > 0.0:
                dydt[IAIRIN + i] = m_lv
            elif m_lv < 0.0:
                dydt[IAIROUT + i] = -m_lv
            dydt[IH01 + i], dydt[IPSUB + i] = air_column_rates(
                m_lv, m_sub, area, p0, temp, gas, par[P_VSUB]
            )
        # shear deformation of the spring top relative to its bogie seat
        top_y = y[IY] + psi * xi + phi_i * hg  # lateral displacement of the spring top
        qx = y[IX] - theta * hg - psi * yi - drive[D_SEAT_X + i]
        qy = top_y - seat_lateral(y, par, drive, i)
        fx, fy = shear_spring_force(qx, qy, par[P_K0], par[P_ASHEAR])
        _add_force_moment(xi, yi, -hg, fx, fy, f_vert, phi_i, theta, psi, work)
        if torsion:
            m_twist += twist_weight(i) * _roll_moment(yi, -hg, fy, f_vert, phi_i)
        # reactions on the frame: the load where the spring top stands (P-delta)
        work[wf] += f_vert
        work[wf + 1] += -(yi + top_y - axis_y) * f_vert + h_top * fy
        work[wf + 2] -= fy
        work[wf + 3] -= fx
    # lateral stoppers at the bogie centres
    hst = par[P_HST]
    for b in range(2):
        xb = par[P_A] if b == 0 else -par[P_A]
        phi_b = phi + twist_weight(2 * b) * tau
        d = y[IY] + psi * xb + phi_b * hst - stopper_base_lateral(y, par, drive, b)
        fst, ok = stopper_force_checked(d, par[P_A1], par[P_A2], par[P_GAP])
        if not ok:
            return _RHS_STOPPER
        if fst != 0.0:
            _add_force_moment(xb, 0.0, -hst, 0.0, fst, 0.0, phi_b, theta, psi, work)
            if torsion:
                m_twist += twist_weight(2 * b) * _roll_moment(0.0, -hst, fst, 0.0, phi_b)
            wf = W_FRAME + 4 * b
            work[wf + 1] += (par[P_HC] - hst - par[P_HA]) * fst
            work[wf + 2] -= fst
    if options:
        m_twist = _optional_parts(y, par, drive, dydt, work, m_twist, deflated)
        if torsion:
            dydt[ITWIST] = y[ITWIST_RATE]
            dydt[ITWIST_RATE] = (
                m_twist - par[P_TORS_K] * tau - par[P_TORS_C] * y[ITWIST_RATE]
            ) / par[P_TORS_I]
        else:
            dydt[ITWIST] = 0.0
            dydt[ITWIST_RATE] = 0.0
    else:
        dydt[ITWIST] = 0.0
        dydt[ITWIST_RATE] = 0.0
        dydt[IDAMP] = 0.0
        dydt[IDAMP + 1] = 0.0
    # the frames' own weight and lateral field, about their roll axes
    arm_f = par[P_HF] - par[P_HA]
    for b in range(2):
        wf = W_FRAME + 4 * b
        work[wf + 1] += (
            par[P_FRAME_MASS] * arm_f * (par[P_G] * frame_roll(y, b) - drive[D_FRAME_ACC_Y + b])
        )
    _frame_rates(y, par, dydt, work)
    # external lateral force (at the CG, optionally raised), roll and yaw moments, gravity
    _add_force_moment(
        0.0, 0.0, par[P_FORCE_HEIGHT], 0.0, drive[D_FORCE_Y], 0.0, phi, theta, psi, work
    )
    work[3] += drive[D_MOMENT_X]
    work[5] += drive[D_MOMENT_Z]
    work[2] -= mass * par[P_G]
    for k in range(6):
        dydt[k] = y[IVEL + k]
    dydt[IVEL + 0] = work[0] / mass
    dydt[IVEL + 1] = work[1] / mass
    dydt[IVEL + 2] = work[2] / mass
    dydt[IVEL + 3] = work[3] / par[P_IXX]
    dydt[IVEL + 4] = work[4] / par[P_IYY]
    dydt[IVEL + 5] = work[5] / par[P_IZZ]
    return _RHS_OK


@njit(cache=True)
def _axis_lateral(par, drive, b):
    """Lateral position of the roll axis of frame b (axle-box height) from the track input [m].

    The track turns the frame about the rail level, so the axis moves by the
    seat's lateral input plus (h_seat - h_a) times the track roll.
    """
    track_roll = (drive[D_SEAT_Z + 2 * b] - drive[D_SEAT_Z + 2 * b + 1]) / (2.0 * par[P_B])
    return drive[D_SEAT_Y + 2 * b] + (par[P_HSEAT] - par[P_HA]) * track_roll


@njit(cache=True)
def _frame_rates(y, par, dydt, work):
    """Rates of the frame states from the loads in ``work`` (zero with the frames fixed)."""
    if par[P_FRAMES] == 0.0:
        for k in range(4):
            dydt[IFRAME + k] = 0.0
            dydt[IFRAME_RATE + k] = 0.0
        return
    for b in range(2):
        wf = W_FRAME + 4 * b
        zb = IFRAME + 2 * b
        vb = IFRAME_RATE + 2 * b
        dydt[zb] = y[vb]
        dydt[zb + 1] = y[vb + 1]
        bounce = primary_bounce_force(y[zb], y[vb], par[P_KP], par[P_CP])
        roll = primary_roll_moment(y[zb + 1], y[vb + 1], par[P_KP], par[P_CP], par[P_BP])
        dydt[vb] = (bounce - (work[wf] - 2.0 * par[P_STATIC_LOAD])) / par[P_FRAME_MASS]
        dydt[vb + 1] = (roll + work[wf + 1]) / par[P_FRAME_INERTIA]


@njit(cache=True)
def _optional_parts(y, par, drive, dydt, work, m_twist, deflated):
    """Anti-roll bars, lateral dampers and differential pressure valves (see :func:`rhs`).

    Adds their forces to ``work`` (the body's sums and the frame loads) and
    their air flows to ``dydt``, sets the damper rates, and returns the twist
    moment ``m_twist`` with their share added.
    """
    phi = y[IROLL]
    theta = y[IPITCH]
    psi = y[IYAW]
    tau = y[ITWIST]
    hst = par[P_HST]
    for b in range(2):
        xb = par[P_A] if b == 0 else -par[P_A]
        wf = W_FRAME + 4 * b
        w_b = twist_weight(2 * b)
        phi_b = phi + w_b * tau
        seat_roll = bogie_roll(y, par, drive, b)
        if par[P_ARB_K] > 0.0:
            m_arb = -par[P_ARB_K] * (phi_b - seat_roll)
            work[3] += m_arb
            work[wf + 1] -= m_arb
            m_twist += w_b * m_arb
        if par[P_LD_C] > 0.0:
            hd = par[P_LD_H]
            # the bogie end of the damper: stopper base moved along the bogie's roll
            base = stopper_base_lateral(y, par, drive, b) + (hd - hst) * seat_roll
            stretch = y[IY] + psi * xb + phi_b * hd - base - y[IDAMP + b]
            f_bush = par[P_LD_K] * stretch
            dydt[IDAMP + b] = f_bush / par[P_LD_C]
            _add_force_moment(xb, 0.0, -hd, 0.0, -f_bush, 0.0, phi_b, theta, psi, work)
            m_twist += w_b * _roll_moment(0.0, -hd, -f_bush, 0.0, phi_b)
            work[wf + 1] -= (par[P_HC] - hd - par[P_HA]) * f_bush
            work[wf + 2] += f_bush
        else:
            dydt[IDAMP + b] = 0.0
    if par[P_DPV_AREA] > 0.0 and not deflated:
        rt_over_a0p0 = par[P_R] * par[P_T0] / (par[P_AREA] * par[P_P0])
        setting = par[P_DPV_DP]
        for b in range(2):
            left = 2 * b
            right = left + 1
            p_left = _spring_pressure(y, par, drive, left)
            p_right = _spring_pressure(y, par, drive, right)
            flow = 0.0  # left -> right [kg/s]
            if p_left - p_right > setting:
                flow = orifice_mass_flow(
                    p_left,
                    p_right + setting,
                    par[P_DPV_AREA],
                    par[P_T0],
                    par[P_R],
                    par[P_KAPPA],
                    par[P_LINBAND],
                )
            elif p_right - p_left > setting:
                flow = -orifice_mass_flow(
                    p_right,
                    p_left + setting,
                    par[P_DPV_AREA],
                    par[P_T0],
                    par[P_R],
                    par[P_KAPPA],
                    par[P_LINBAND],
                )
            dydt[IH01 + left] -= rt_over_a0p0 * flow
            dydt[IH01 + right] += rt_over_a0p0 * flow
    return m_twist


@njit(cache=True)
def frame_loads(y: np.ndarray, par: np.ndarray, drive: np.ndarray, out: np.ndarray) -> None:
    """Loads on each bogie frame, from the same forces as :func:`rhs`, into ``out`` (2, 6).

    One row per bogie, in the track-plane frame of the body (y left, z up):

    0  V, vertical load of the body on the frame, F_L + F_R (downward) [N]
    1  M, roll moment about the frame's axle-box axis of everything but the
       primary: the body's loads at their points (air spring loads where the
       spring tops stand, shear at the tops, stopper, damper, anti-roll bar)
       and the frame's own weight and lateral field [N m]
    2  Y, lateral force the frame passes to its wheelsets, less the field on its
       own mass: the body's (shear, stopper, damper) plus, with the frames on
       their primary, the frame's lateral inertia m_f (h_f - h_a) phi_f'' [N]
    3  X, longitudinal force of the body on the frame at the spring tops [N]
    4  P, vertical force of the four axle-box springs on the frame, preload
       included: 2 W + m_f g - 4 (k_p z_f + c_p z_f') with the frames on their
       primary, V + m_f g (quasi-static) with the frames fixed [N]
    5  M_p, roll moment of the axle-box springs on the frame:
       -4 b_p^2 (k_p phi_f + c_p phi_f') on the primary, -M (quasi-static)
       with the frames fixed [N m]
    """
    _frame_loads_into(
        y, par, drive, out, np.empty(N_STATE), np.empty(N_WORK), np.zeros(4, dtype=np.int64)
    )


@njit(cache=True)
def _frame_loads_into(y, par, drive, out, dydt, work, valve) -> None:
    """:func:`frame_loads` with caller-supplied scratch (no allocation per sample)."""
    rhs(0.0, y, par, valve, drive, dydt, work)  # the forces do not depend on the valves
    frame_weight = par[P_FRAME_MASS] * par[P_G]
    for b in range(2):
        wf = W_FRAME + 4 * b
        out[b, 0] = work[wf]
        out[b, 1] = work[wf + 1]
        out[b, 2] = work[wf + 2]
        out[b, 3] = work[wf + 3]
        if par[P_FRAMES] != 0.0:
            zb = IFRAME + 2 * b
            vb = IFRAME_RATE + 2 * b
            # the frame's CG (h_f - h_a above its roll axis) accelerates sideways by
            # -(h_f - h_a) phi_f'': the wheelsets push it with that inertia force too
            out[b, 2] += par[P_FRAME_MASS] * (par[P_HF] - par[P_HA]) * dydt[vb + 1]
            out[b, 4] = (
                2.0 * par[P_STATIC_LOAD]
                + frame_weight
                + primary_bounce_force(y[zb], y[vb], par[P_KP], par[P_CP])
            )
            out[b, 5] = primary_roll_moment(y[zb + 1], y[vb + 1], par[P_KP], par[P_CP], par[P_BP])
        else:
            out[b, 4] = work[wf] + frame_weight
            out[b, 5] = -work[wf + 1]


@njit(cache=True)
def corner_series(states: np.ndarray, par: np.ndarray, drives: np.ndarray) -> np.ndarray:
    """Per-spring channels exactly as :func:`rhs` computes them, at every row.

    Returns (n, 4, 4): body displacement at the spring (incl. the body twist)
    [m], total spring height H [m], air column height h1 [m] and vertical
    spring force [N] (the emergency spring's when deflated).
    """
    n = states.shape[0]
    out = np.empty((n, 4, 4))
    deflated = par[P_OPTIONS] != 0.0 and par[P_DEFLATED] != 0.0
    for k in range(n):
        y = states[k]
        for i in range(4):
            height = spring_height(y, par, drives[k], i)
            h1 = height - y[IH2 + i]
            out[k, i, 0] = corner_height_change(y, par, i)
            out[k, i, 1] = height
            out[k, i, 2] = h1
            out[k, i, 3] = spring_force(y, par, i, h1, deflated)
    return out


@njit(cache=True)
def frame_loads_series(states: np.ndarray, par: np.ndarray, drives: np.ndarray) -> np.ndarray:
    """:func:`frame_loads` at every row of ``states`` (n, N_STATE) and ``drives``
    (n, N_DRIVE); returns (n, 2, 6)."""
    n = states.shape[0]
    out = np.empty((n, 2, 6))
    row = np.empty((2, 6))
    dydt = np.empty(N_STATE)
    work = np.empty(N_WORK)
    valve = np.zeros(4, dtype=np.int64)
    for k in range(n):
        _frame_loads_into(states[k], par, drives[k], row, dydt, work, valve)
        for b in range(2):
            for c in range(6):
                out[k, b, c] = row[b, c]
    return out


# ------------------------------------------------------------------ linear algebra
# The linear algebra may reorder sums (vectorised reductions): LINALG_MATH
# allows reassociation and fused multiply-adds only, never assumptions about
# NaN or infinity, so a non-finite stage still reaches the integrator's check.
LINALG_MATH = {"reassoc", "contract"}


@njit(cache=True, fastmath=LINALG_MATH)
def _lu_factor(a: np.ndarray, piv: np.ndarray, n: int) -> bool:
    """In-place LU with partial pivoting of a[:n, :n]; False if singular."""
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > big:
                big = v
                p = i
        if big == 0.0:
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            lik = a[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    return True


@njit(cache=True, fastmath=LINALG_MATH)
def _lu_solve(a: np.ndarray, piv: np.ndarray, b: np.ndarray, n: int) -> None:
    """Solve in place with the factors of :func:`_lu_factor`."""
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


# ------------------------------------------------------------------ force pattern
@njit(cache=True)
def _segment(pt: np.ndarray, t: float) -> int:
    """Index k of the pattern segment [pt[k], pt[k+1]) containing t (-1 before, n-1 after)."""
    n = pt.shape[0]
    if t < pt[0]:
        return -1
    lo = 0
    hi = n - 1
    if t >= pt[hi]:
        return hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if pt[mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def drive_at(pt: np.ndarray, pd: np.ndarray, t: float, out: np.ndarray) -> None:
    """Inputs at time t into ``out`` (N_DRIVE,): linear between breakpoints, constant outside."""
    k = _segment(pt, t)
    n = pt.shape[0]
    if k < 0:
        for j in range(N_DRIVE):
            out[j] = pd[0, j]
        return
    if k >= n - 1:
        for j in range(N_DRIVE):
            out[j] = pd[n - 1, j]
        return
    w = (t - pt[k]) / (pt[k + 1] - pt[k])
    for j in range(N_DRIVE):
        out[j] = pd[k, j] + w * (pd[k + 1, j] - pd[k, j])


@njit(cache=True)
def _drive_slope(pt: np.ndarray, pd: np.ndarray, t: float, out: np.ndarray) -> bool:
    """Rates of the inputs in the segment holding t; True if any seat moves."""
    k = _segment(pt, t)
    moving = False
    if k < 0 or k >= pt.shape[0] - 1:
        for j in range(N_DRIVE):
            out[j] = 0.0
        return False
    inv = 1.0 / (pt[k + 1] - pt[k])
    for j in range(N_DRIVE):
        out[j] = (pd[k + 1, j] - pd[k, j]) * inv
        if j >= D_SEAT_Z and out[j] != 0.0:
            moving = True
    return moving


@njit(cache=True)
def _next_breakpoint(pt: np.ndarray, t: float, tol: float) -> float:
    for k in range(pt.shape[0]):
        if pt[k] > t + tol:
            return pt[k]
    return np.inf


# ------------------------------------------------------------ structured stage matrix
# M = I/(h gamma) - J has, for this model, position rows that are exact
# kinematics: dp/dt = v for the six body coordinates, the body twist and the
# frames' bounce and roll (J_pp = 0, J_pv = I, nothing else). The stage
# equation of a position, u_p/hg - u_v = r_p, gives u_p = hg (r_p + u_v), and
# putting that into the other rows leaves a system on the velocities and the
# remaining states R (pneumatics, dampers) alone:
#   (I/hg - J_RR - hg J_RP E_PR) u_R = r_R + hg J_RP r_P,
# E_PR picking each position's velocity: the reduced matrix has m = 24 rows
# for the car as built (34 active states) and 18 for the seed's (24). It is
# factorised densely; a frozen state (solver._frozen_states) has a zero row
# and column, u = hg r. The structure is checked on every new Jacobian; where
# it does not hold the full dense LU is used.
POS_STATES = np.array(
    [IX, IY, IZ, IROLL, IPITCH, IYAW, ITWIST, IFRAME, IFRAME + 1, IFRAME + 2, IFRAME + 3]
)
VEL_STATES = np.array(
    [
        IVEL,
        IVEL + 1,
        IVEL + 2,
        IVEL + 3,
        IVEL + 4,
        IVEL + 5,
        ITWIST_RATE,
        IFRAME_RATE,
        IFRAME_RATE + 1,
        IFRAME_RATE + 2,
        IFRAME_RATE + 3,
    ]
)
N_POS = 11


@njit(cache=True)
def reduced_layout(frozen: np.ndarray, red: np.ndarray, vpos: np.ndarray, pos: np.ndarray):
    """Index lists of the reduced stage system for the states not ``frozen``.

    Parameters
    ----------
    frozen : ndarray (N_DYN,) of bool
    red : ndarray (N_DYN,) of int
        Out: the reduced states R (velocities and the others), first m entries.
    vpos : ndarray (N_DYN,) of int
        Out: for reduced entry a, the position whose rate it is (-1 if none).
    pos : ndarray (N_POS,) of int
        Out: the eliminated positions, first n_p entries.

    Returns
    -------
    (m, n_p) : (int, int)
    """
    is_pos = np.zeros(N_DYN, dtype=np.bool_)
    n_p = 0
    for k in range(N_POS):
        if not frozen[POS_STATES[k]]:
            is_pos[POS_STATES[k]] = True
            pos[n_p] = POS_STATES[k]
            n_p += 1
    m = 0
    for r in range(N_DYN):
        if frozen[r] or is_pos[r]:
            continue
        red[m] = r
        vpos[m] = -1
        for k in range(N_POS):
            if VEL_STATES[k] == r and is_pos[POS_STATES[k]]:
                vpos[m] = POS_STATES[k]
        m += 1
    return m, n_p


@njit(cache=True)
def _has_structure(jac: np.ndarray, pos: np.ndarray, n_p: int) -> bool:
    """True if every eliminated position row of J is dp/dt = v (the reduced solve's premise)."""
    for q in range(n_p):
        p = pos[q]
        for k in range(N_POS):
            if POS_STATES[k] == p:
                v = VEL_STATES[k]
        for c in range(N_DYN):
            val = jac[p, c]
            if c == v:
                if abs(val - 1.0) > 1e-6:
                    return False
            elif val != 0.0:
                return False
    return True


@njit(cache=True, fastmath=LINALG_MATH)
def _factor_reduced(jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp) -> bool:
    """Factorise the reduced stage matrix (see above) into ``mat``/``piv``; J_RP hg into ``jrp``."""
    inv = 1.0 / hg
    for a in range(m):
        ra = red[a]
        for q in range(n_p):
            jrp[a, q] = hg * jac[ra, pos[q]]
        for b in range(m):
            val = -jac[ra, red[b]]
            pb = vpos[b]
            if pb >= 0:
                val -= hg * jac[ra, pb]
            mat[a, b] = val
        mat[a, a] += inv
    return _lu_factor(mat, piv, m)


@njit(cache=True, fastmath=LINALG_MATH)
def _solve_reduced(jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, rhs_in, u, w, n, ns) -> None:
    """u = (I/hg - J)^-1 rhs with the factors of :func:`_factor_reduced`."""
    for r in range(n):
        u[r] = hg * rhs_in[r]  # frozen states (zero rows and columns); the rest is overwritten
    for a in range(m):
        acc = rhs_in[red[a]]
        for q in range(n_p):
            acc += jrp[a, q] * rhs_in[pos[q]]
        w[a] = acc
    _lu_solve(mat, piv, w, m)
    for a in range(m):
        u[red[a]] = w[a]
        if vpos[a] >= 0:
            u[vpos[a]] = hg * (rhs_in[vpos[a]] + w[a])
    for r in range(n, ns):
        acc = rhs_in[r]
        for c in range(n):
            acc += jac[r, c] * u[c]
        u[r] = hg * acc


@njit(cache=True)
def _frozen_states(par: np.ndarray) -> np.ndarray:
    """Dynamic states whose rate is identically zero for these parameters (N_DYN,) bool.

    The frames when fixed, the body twist of a rigid body, the damper
    elongations without dampers, the air of deflated springs. Such a state
    keeps its initial value, so its Jacobian column only ever multiplies a
    zero stage increment: the integrator leaves it zero instead of spending a
    right-hand side on it.
    """
    frozen = np.zeros(N_DYN, dtype=np.bool_)
    options = par[P_OPTIONS] != 0.0
    if par[P_FRAMES] == 0.0:
        for k in range(4):
            frozen[IFRAME + k] = True
            frozen[IFRAME_RATE + k] = True
    if not (options and par[P_TORS_K] > 0.0):
        frozen[ITWIST] = True
        frozen[ITWIST_RATE] = True
    if not (options and par[P_LD_C] > 0.0):
        frozen[IDAMP] = True
        frozen[IDAMP + 1] = True
    if options and par[P_DEFLATED] != 0.0:
        for i in range(4):
            frozen[IH01 + i] = True
            frozen[IPSUB + i] = True
    return frozen


# ------------------------------------------------------------ Python-side set-up
def static_corner_load(vehicle) -> float:
    """Static gauge force of each air spring, W = m g / 4 (centred CG) [N]."""
    return vehicle.car_body.mass * vehicle.gravity / 4.0


def reference_height(vehicle) -> float:
    """Total air spring height at the reference pose, H_ref = h1_ref + h02 - W/k [m]."""
    spring = vehicle.air_spring
    return (
        spring.air_column_height
        + spring.rubber_free_height
        - (static_corner_load(vehicle) / spring.rubber_stiffness)
    )


def pack_parameters(
    vehicle, rods_m=(0.0, 0.0, 0.0, 0.0), force_height: float = 0.0, deflated: bool = False
) -> np.ndarray:
    """Flat parameter vector of the compiled core (layout: the ``P_*`` constants).

    Parameters
    ----------
    vehicle : lvsim.Vehicle
    rods_m : sequence of 4 float
        Rod offsets e_1..e_4 as lever-tip displacement [m].
    force_height : float
        Height of the external lateral force above the CG [m].
    deflated : bool
        Air springs deflated: each carries the body on its emergency spring
        (``vehicle.emergency_spring``) in series with the laminated rubber, and no
        air flows.

    Notes
    -----
    ``P_OPTIONS`` is 1 when any optional part is present (a DPV flow area, an
    anti-roll bar, a lateral damper, a torsionally flexible body, a proportional
    LV) or the springs are deflated; 0 keeps :func:`rhs` on the seed's model.
    The body torsion mode takes I_t = Ixx/4 (two rigid halves, each with half the
    roll inertia, twisting by +-tau/2) and c_t = 2 zeta sqrt(k_t I_t).
    """
    cb, sp, st = vehicle.car_body, vehicle.air_spring, vehicle.sub_tank
    pn, lv, sh, ls = (
        vehicle.pneumatics,
        vehicle.leveling_valve,
        vehicle.shear_spring,
        vehicle.lateral_stopper,
    )
    par = np.zeros(N_PAR)
    par[P_MASS] = cb.mass
    par[P_IXX] = cb.roll_inertia
    par[P_IYY] = cb.pitch_inertia
    par[P_IZZ] = cb.yaw_inertia
    par[P_A] = cb.bogie_half_spacing
    par[P_B] = cb.spring_half_spacing
    par[P_HG] = cb.cg_height
    par[P_AREA] = sp.effective_area
    par[P_K] = sp.rubber_stiffness
    par[P_C] = sp.rubber_damping
    par[P_H02] = sp.rubber_free_height
    par[P_VSUB] = st.volume
    par[P_ASUB] = st.orifice_area
    par[P_PMT] = pn.main_tank_pressure + pn.atmospheric_pressure
    par[P_P0] = pn.atmospheric_pressure
    par[P_T0] = pn.temperature
    par[P_R] = pn.gas_constant
    par[P_KAPPA] = pn.kappa
    par[P_LINBAND] = pn.linear_band
    par[P_LEVER] = lv.lever_length
    par[P_DZ] = lv.dead_zone
    par[P_TD] = lv.dead_time
    par[P_AIN] = lv.inlet_area
    par[P_AEX] = lv.exhaust_area
    par[P_K0] = sh.stiffness
    par[P_ASHEAR] = sh.nonlinearity
    par[P_A1] = ls.force_scale
    par[P_A2] = ls.displacement_scale
    par[P_GAP] = ls.gap
    par[P_HST] = ls.depth_below_cg
    par[P_G] = vehicle.gravity
    par[P_HREF] = reference_height(vehicle)
    par[P_FORCE_HEIGHT] = force_height
    par[P_E1 : P_E4 + 1] = np.asarray(rods_m, dtype=float)
    dpv, arb, ld = (
        vehicle.differential_pressure_valve,
        vehicle.anti_roll_bar,
        vehicle.lateral_damper,
    )
    tors, prop = vehicle.body_torsion, vehicle.proportional_valve
    par[P_DPV_DP] = dpv.opening_pressure
    par[P_DPV_AREA] = dpv.flow_area
    par[P_ARB_K] = arb.roll_stiffness
    par[P_LD_C] = ld.damping
    par[P_LD_K] = ld.series_stiffness
    par[P_LD_H] = ld.depth_below_cg
    par[P_TORS_K] = tors.torsional_stiffness
    par[P_TORS_I] = 0.25 * cb.roll_inertia
    par[P_TORS_C] = 2.0 * tors.damping_ratio * math.sqrt(par[P_TORS_K] * par[P_TORS_I])
    par[P_PROP_SPAN] = math.radians(prop.full_opening_angle_deg)
    par[P_DEFLATED] = 1.0 if deflated else 0.0
    par[P_EMERG_K] = vehicle.emergency_spring.stiffness
    par[P_DEFL_LOAD] = static_corner_load(vehicle)
    par[P_DEFL_H1] = sp.air_column_height
    bg = vehicle.bogie
    par[P_FRAMES] = 1.0 if bg.frames_on_primary else 0.0
    par[P_FRAME_MASS] = bg.frame_mass
    par[P_FRAME_INERTIA] = (
        bg.frame_roll_inertia + bg.frame_mass * (bg.frame_cg_height - bg.axle_height) ** 2
    )
    par[P_KP] = bg.primary_stiffness
    par[P_CP] = bg.primary_damping
    par[P_BP] = bg.primary_half_spacing
    par[P_HA] = bg.axle_height
    par[P_HF] = bg.frame_cg_height
    par[P_HSEAT] = bg.spring_seat_height
    par[P_HC] = bg.spring_seat_height + par[P_HREF] + cb.cg_height
    par[P_RLAM] = st.laminar_resistance
    par[P_STATIC_LOAD] = static_corner_load(vehicle)
    any_option = (
        dpv.flow_area > 0.0
        or arb.roll_stiffness > 0.0
        or ld.damping > 0.0
        or tors.torsional_stiffness > 0.0
        or prop.full_opening_angle_deg > 0.0
        or deflated
    )
    par[P_OPTIONS] = 1.0 if any_option else 0.0
    return par


def static_state(vehicle) -> np.ndarray:
    """Static equilibrium at the reference pose (MODEL.md section 6).

    Each spring carries W = m g / 4: h2 = h02 - W/k, p = P0 + W/A0, h1 = h1_ref,
    h01 = p h1 / P0, Psub = p; body at rest; no air exchanged yet.
    """
    sp = vehicle.air_spring
    p0 = vehicle.pneumatics.atmospheric_pressure
    load = static_corner_load(vehicle)
    y = np.zeros(N_STATE)
    p_abs = p0 + load / sp.effective_area
    y[IH2 : IH2 + 4] = sp.rubber_free_height - load / sp.rubber_stiffness
    y[IH01 : IH01 + 4] = p_abs * sp.air_column_height / p0
    y[IPSUB : IPSUB + 4] = p_abs
    return y


def tolerance_scales(vehicle) -> np.ndarray:
    """Typical magnitude of each dynamic state, atol_i = rtol * scale_i (SI units)."""
    scale = np.empty(N_DYN)
    scale[0:6] = 1e-2  # 10 mm, 10 mrad
    scale[6:12] = 1e-2  # 10 mm/s, 10 mrad/s
    scale[IH2 : IH2 + 4] = 1e-2
    scale[IH01 : IH01 + 4] = vehicle.air_spring.air_column_height
    scale[IPSUB : IPSUB + 4] = vehicle.pneumatics.atmospheric_pressure
    scale[ITWIST] = 1e-3  # 1 mrad
    scale[ITWIST_RATE] = 1e-2  # 10 mrad/s
    scale[IDAMP : IDAMP + 2] = 1e-2  # 10 mm
    scale[IFRAME : IFRAME + 4] = 1e-2  # 10 mm, 10 mrad
    scale[IFRAME_RATE : IFRAME_RATE + 4] = 1e-2  # 10 mm/s, 10 mrad/s
    return scale
