"""The car's right-hand side :func:`rhs` and the loads it puts on the bogie frames.

Integration is :func:`lvsim.model.integrator.solve.integrate` (model ``CAR``), the one
integrator of lvsim (Rodas5P with event-exact valve logic). This module gives
it the car's right-hand side :func:`rhs`; the state layout is
:mod:`lvsim.model.car.layout`, the parameters :mod:`lvsim.model.car.parameters`, the
inputs :mod:`lvsim.model.car.drive_table` and the structured linear algebra of the stage
equations :mod:`lvsim.model.integrator.linalg`. :func:`frame_loads` and the series
functions evaluate the same forces at the output rows.
"""

from __future__ import annotations

import numpy as np

from lvsim.model.car.geometry import (
    add_force_moment,
    bogie_roll,
    corner_height_change,
    corner_x,
    corner_y,
    frame_roll,
    roll_axis_lateral,
    roll_moment,
    seat_lateral,
    spring_height,
    stopper_base_lateral,
    twist_weight,
)
from lvsim.model.car.layout import (
    D_FORCE_Y,
    D_FRAME_ACC_Y,
    D_MOMENT_X,
    D_MOMENT_Z,
    D_SEAT_X,
    IAIRIN,
    IAIROUT,
    IDAMP,
    IFRAME,
    IFRAME_RATE,
    IH01,
    IH2,
    IPITCH,
    IPSUB,
    IROLL,
    ITWIST,
    ITWIST_RATE,
    IVEL,
    IX,
    IY,
    IYAW,
    IZ,
    N_DYN,
    N_STATE,
    N_WORK,
    W_FRAME,
    W_PITCH,
)
from lvsim.model.car.parameters import (
    P_A,
    P_A1,
    P_A2,
    P_AEX,
    P_AIN,
    P_ARB_K,
    P_AREA,
    P_ASHEAR,
    P_ASUB,
    P_BP,
    P_C,
    P_CP,
    P_DEFL_H1,
    P_DEFL_LOAD,
    P_DEFLATED,
    P_DPV_AREA,
    P_DPV_DP,
    P_DZ,
    P_E1,
    P_EMERG_K,
    P_FORCE_HEIGHT,
    P_FRAME_INERTIA,
    P_FRAME_MASS,
    P_FRAMES,
    P_G,
    P_GAP,
    P_H02,
    P_HA,
    P_HC,
    P_HF,
    P_HG,
    P_HREF,
    P_HST,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_K,
    P_K0,
    P_KAPPA,
    P_KP,
    P_LD_C,
    P_LD_H,
    P_LD_K,
    P_LEVER,
    P_LINBAND,
    P_MASS,
    P_OPTIONS,
    P_P0,
    P_PMT,
    P_PROP_SPAN,
    P_R,
    P_RLAM,
    P_STATIC_LOAD,
    P_T0,
    P_TL_C,
    P_TL_H,
    P_TL_K,
    P_TORS_C,
    P_TORS_I,
    P_TORS_K,
    P_VSUB,
)
from lvsim.model.jit import borrowed, keep_alive, njit
from lvsim.model.physics.air_spring import (
    air_column_rate,
    air_column_rates,
    air_spring_force,
    air_spring_pressure,
    rubber_height_rate,
)
from lvsim.model.physics.bogie_frame import primary_bounce_force, primary_roll_moment
from lvsim.model.physics.emergency_spring import emergency_spring_force
from lvsim.model.physics.lateral_stopper import lateral_stopper_force
from lvsim.model.physics.leveling_valve import lever_angle, proportional_opening
from lvsim.model.physics.pneumatics import (
    differential_pressure_valve_mass_flow,
    leveling_valve_mass_flow,
    leveling_valve_mass_flow_slopes,
    pipe_orifice_mass_flow,
    pipe_orifice_mass_flow_slopes,
)
from lvsim.model.physics.shear_spring import shear_spring_force, shear_spring_slopes_x
from lvsim.model.physics.traction_link import traction_link_force
from lvsim.model.status import RHS_COLUMN, RHS_OK, RHS_RUBBER, RHS_STOPPER


@njit(cache=True)
def spring_force(y: np.ndarray, par: np.ndarray, i: int, h1: float, deflated: bool) -> float:
    """Vertical force of spring i on the body [N] at air column height h1 [m].

    The air's A0 P0 (h01/h1 - 1) (seed Eq. 1, :func:`air_spring_force`), or,
    deflated, the emergency spring's W + k_e (h1_defl - h1)
    (:func:`emergency_spring_force`).
    """
    if deflated:
        return emergency_spring_force(h1, par[P_DEFL_LOAD], par[P_EMERG_K], par[P_DEFL_H1])
    return air_spring_force(y[IH01 + i], h1, par[P_AREA], par[P_P0])


@njit(cache=True)
def _spring_pressure(y, par, drive, i):
    """Absolute pressure of air spring i, P0 h01 / h1 [Pa] (h1 from the current pose)."""
    return air_spring_pressure(y[IH01 + i], spring_height(y, par, drive, i) - y[IH2 + i], par[P_P0])


# rhs is long on purpose (about 130 lines): one pass over the four springs and
# the two stoppers sums the body's forces and moments, the frame loads and the
# twist moment in the order the equations are written (docs/model.md sections 1-5),
# which is what keeps results bit-identical; the self-contained parts are helpers
# already (_optional_parts, _frame_rates, the physics laws, the geometry). A
# helper for one spring would take a dozen of its locals and return two values.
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
    """Right-hand side dy/dt of the full model (docs/model.md sections 1-5, 9-11 and 13).

    The equations are :func:`_rhs_parts` with the air flows; see there.
    """
    return _rhs_parts(t, y, par, valve, drive, dydt, work, True)


@njit(cache=True, inline="always")
def _rhs_parts(t, y, par, valve, drive, dydt, work, flows):
    """Right-hand side dy/dt of the full model (docs/model.md sections 1-5, 9-11 and 13).

    With ``flows`` False the air flows are left out (the air states' rates are
    zero): the forces, the frame loads in ``work`` and the mechanical rates
    are those of :func:`rhs`, at a fraction of its cost (:func:`frame_loads`).

    Parameters
    ----------
    t : float
        Time [s] (the model depends on time only through ``drive``).
    y : ndarray (N_STATE,)
        State, layout :mod:`lvsim.model.car.layout` (named by its ``STATE_LABELS``).
    par : ndarray (N_PAR,)
        Flat parameters (see :func:`lvsim.model.car.parameters.pack_parameters`).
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
    The optional parts (docs/model.md section 11) are all behind one flag,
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
    - Proportional LV: the LV flow times
      :func:`lvsim.model.physics.leveling_valve.proportional_opening`.
    - Deflated air springs: F = W + k_e (h1_ref - h1) (emergency spring in
      series with the laminated rubber); no air flows.

    Traction links (docs/model.md section 13.6, on where ``par[P_TL_K]`` or
    ``par[P_TL_C]`` is positive): per bogie F = -k_t (x - h_t theta) - c_t (x' -
    h_t theta') on the body at (+-a, 0, -h_t), so M_y = -h_t F (:func:`_traction_links`).

    Bogie frames (docs/model.md section 13.1, ``par[P_FRAMES]``): each frame b bounces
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
    axis_1 = roll_axis_lateral(par, drive, 0)
    axis_2 = roll_axis_lateral(par, drive, 1)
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
            return RHS_RUBBER
        h1 = height - h2
        if h1 <= 0.0:
            return RHS_COLUMN
        h01 = y[IH01 + i]
        dydt[IAIRIN + i] = 0.0
        dydt[IAIROUT + i] = 0.0
        f_vert = spring_force(y, par, i, h1, deflated)
        dydt[IH2 + i] = rubber_height_rate(h2, f_vert, par[P_K], par[P_C], par[P_H02])
        if deflated or not flows:
            dydt[IH01 + i] = 0.0
            dydt[IPSUB + i] = 0.0
        else:
            p_spring = air_spring_pressure(h01, h1, p0)
            m_sub = pipe_orifice_mass_flow(
                y[IPSUB + i], p_spring, par[P_ASUB], par[P_RLAM], temp, gas, kappa, band
            )
            m_lv = leveling_valve_mass_flow(
                valve[i], p_spring, par[P_PMT], p0, par[P_AIN], par[P_AEX], temp, gas, kappa, band
            )
            if proportional and valve[i] != 0:
                angle = lever_angle(height - par[P_HREF], par[P_E1 + i], par[P_LEVER])
                m_lv *= proportional_opening(angle, valve[i], par[P_DZ], par[P_PROP_SPAN])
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
        add_force_moment(xi, yi, -hg, fx, fy, f_vert, phi_i, theta, psi, work)
        if torsion:
            m_twist += twist_weight(i) * roll_moment(yi, -hg, fy, f_vert, phi_i)
        # reactions on the frame: the load where the spring top stands (P-delta)
        work[wf] += f_vert
        work[wf + 1] += -(yi + top_y - axis_y) * f_vert + h_top * fy
        work[wf + 2] -= fy
        work[wf + 3] -= fx
        # pitch about the axles: the shear at the spring top (h_top above the axles), the
        # load where the top stands (qx ahead of its seat: the P-delta in pitch)
        work[W_PITCH + b] += qx * f_vert - h_top * fx
    if par[P_TL_K] > 0.0 or par[P_TL_C] > 0.0:
        _traction_links(y, par, work)
    # lateral stoppers at the bogie centres
    hst = par[P_HST]
    for b in range(2):
        xb = par[P_A] if b == 0 else -par[P_A]
        phi_b = phi + twist_weight(2 * b) * tau
        d = y[IY] + psi * xb + phi_b * hst - stopper_base_lateral(y, par, drive, b)
        fst, ok = lateral_stopper_force(d, par[P_A1], par[P_A2], par[P_GAP])
        if not ok:
            return RHS_STOPPER
        if fst != 0.0:
            add_force_moment(xb, 0.0, -hst, 0.0, fst, 0.0, phi_b, theta, psi, work)
            if torsion:
                m_twist += twist_weight(2 * b) * roll_moment(0.0, -hst, fst, 0.0, phi_b)
            wf = W_FRAME + 4 * b
            work[wf + 1] += (par[P_HC] - hst - par[P_HA]) * fst
            work[wf + 2] -= fst
    if options:
        m_twist = _optional_parts(y, par, drive, dydt, work, m_twist, deflated or not flows)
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
    add_force_moment(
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
    return RHS_OK


@njit(cache=True)
def _traction_links(y, par, work):
    """The two traction links (docs/model.md section 13.6) into ``work``.

    Each puts F (:func:`lvsim.model.physics.traction_link.traction_link_force`) on the
    body at (+-a, 0, -h_t), so M_y = -h_t F and no roll or yaw moment, and -F
    on its frame at the link's height h_c - h_t above the rails: the frame's
    longitudinal load X and its pitch moment about the axles, (h_c - h_t - h_a) (-F).
    """
    depth = par[P_TL_H]
    f = traction_link_force(y[IX], y[IPITCH], y[IVEL], y[IVEL + 4], depth, par[P_TL_K], par[P_TL_C])
    arm = par[P_HC] - depth - par[P_HA]
    for b in range(2):
        work[0] += f
        work[4] -= depth * f
        work[W_FRAME + 4 * b + 3] -= f
        work[W_PITCH + b] -= arm * f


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
def _optional_parts(y, par, drive, dydt, work, m_twist, no_flows):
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
            add_force_moment(xb, 0.0, -hd, 0.0, -f_bush, 0.0, phi_b, theta, psi, work)
            m_twist += w_b * roll_moment(0.0, -hd, -f_bush, 0.0, phi_b)
            work[wf + 1] -= (par[P_HC] - hd - par[P_HA]) * f_bush
            work[wf + 2] += f_bush
        else:
            dydt[IDAMP + b] = 0.0
    if par[P_DPV_AREA] > 0.0 and not no_flows:  # deflated springs, or forces only
        for b in range(2):
            left = 2 * b
            right = left + 1
            flow = differential_pressure_valve_mass_flow(  # left -> right [kg/s]
                _spring_pressure(y, par, drive, left),
                _spring_pressure(y, par, drive, right),
                par[P_DPV_DP],
                par[P_DPV_AREA],
                par[P_T0],
                par[P_R],
                par[P_KAPPA],
                par[P_LINBAND],
            )
            dh01 = air_column_rate(flow, par[P_AREA], par[P_P0], par[P_T0], par[P_R])
            dydt[IH01 + left] -= dh01
            dydt[IH01 + right] += dh01
    return m_twist


@njit(cache=True)
def is_rate_state(j: int) -> bool:
    """True for the velocity states whose Jacobian column :func:`rate_columns` fills."""
    return (IVEL <= j < IVEL + 6) or j == ITWIST_RATE or (IFRAME_RATE <= j < IFRAME_RATE + 4)


@njit(cache=True)
def rate_columns(par: np.ndarray, jac: np.ndarray, frozen: np.ndarray) -> None:
    """The Jacobian columns of the velocity states, exactly, into ``jac`` (N_STATE, N_DYN).

    A velocity enters :func:`rhs` only linearly: as the rate of its position
    (entry 1), through the traction links' dampers (the body's x and pitch
    rates, F = -c_t (x' - h_t theta') per link), the axle-box dampers (each
    frame's own bounce and roll rates) and the body's torsion damper (the twist
    rate). So each column is known without evaluating the right-hand side:

        d x''/d x' = -2 c_t / m,          d x''/d theta' = 2 c_t h_t / m,
        d theta''/d x' = 2 c_t h_t / Iyy, d theta''/d theta' = -2 c_t h_t^2 / Iyy,
        d z_f''/d z_f' = -4 c_p / m_f,    d phi_f''/d phi_f' = -4 b_p^2 c_p / I_fa,
        d tau''/d tau' = -c_tau / I_tau.

    Frozen states (:func:`lvsim.model.integrator.linalg.frozen_states`) keep a zero column.
    """
    link_c = par[P_TL_C] if (par[P_TL_K] > 0.0 or par[P_TL_C] > 0.0) else 0.0
    depth = par[P_TL_H]
    for j in range(N_DYN):
        if not is_rate_state(j):
            continue
        for r in range(jac.shape[0]):
            jac[r, j] = 0.0
        if frozen[j]:
            continue
        if j < IVEL + 6:
            jac[j - IVEL, j] = 1.0
        elif j == ITWIST_RATE:
            jac[ITWIST, j] = 1.0
            jac[ITWIST_RATE, j] = -par[P_TORS_C] / par[P_TORS_I]
        else:
            jac[IFRAME + (j - IFRAME_RATE), j] = 1.0
            if (j - IFRAME_RATE) % 2 == 0:
                jac[j, j] = -4.0 * par[P_CP] / par[P_FRAME_MASS]
            else:
                jac[j, j] = -4.0 * par[P_BP] ** 2 * par[P_CP] / par[P_FRAME_INERTIA]
    ax, ap = IVEL, IVEL + 4
    if not frozen[ax]:
        jac[ax, ax] = -2.0 * link_c / par[P_MASS]
        jac[ap, ax] = 2.0 * link_c * depth / par[P_IYY]
    if not frozen[ap]:
        jac[ax, ap] = 2.0 * link_c * depth / par[P_MASS]
        jac[ap, ap] = -2.0 * link_c * depth * depth / par[P_IYY]


@njit(cache=True)
def air_columns(
    y: np.ndarray,
    par: np.ndarray,
    valve: np.ndarray,
    drive: np.ndarray,
    jac: np.ndarray,
    frozen: np.ndarray,
    work: np.ndarray,
    masses: bool,
) -> None:
    """The Jacobian columns of the sub tank pressures and (``masses``) the air masses, exactly.

    A sub tank pressure P_sub,i enters :func:`rhs` only through the sub tank flow
    of its corner, m_sub,i (:func:`pipe_orifice_mass_flow_slopes` gives its slopes),
    so its column holds d(dh01_i/dt) = c_h dm_sub/dP_sub and d(dP_sub,i/dt) =
    -(R T0 / V_sub) dm_sub/dP_sub, with c_h = R T0 / (A0 P0).

    An air mass h01_i enters only through q_i = h01_i / h1_i: the spring force
    A0 P0 (q_i - 1) (dF_i/dh01_i = A0 P0 / h1_i), which acts on the body at the
    spring top (:func:`add_force_moment`, :func:`roll_moment` for the twist), on the
    rubber (-dF_i / c) and on the frame (its load and its P-delta roll arm, as in
    :func:`rhs`), and the spring pressure P0 q_i (dp_i/dh01_i = P0 / h1_i) in the
    valve flow (:func:`leveling_valve_mass_flow_slopes`, times the proportional
    opening, which depends on the height alone), the sub tank flow and the air
    tallies. With ``masses`` False (a differential pressure valve couples the
    springs of a bogie through their pressures) only the sub tank columns are
    filled. ``work`` is scratch (its first 6 entries). Frozen states keep their column.
    """
    ns = jac.shape[0]
    area = par[P_AREA]
    p0 = par[P_P0]
    temp = par[P_T0]
    gas = par[P_R]
    kappa = par[P_KAPPA]
    band = par[P_LINBAND]
    c_h = gas * temp / (area * p0)
    c_sub = -(gas * temp) / par[P_VSUB]
    hg = par[P_HG]
    phi = y[IROLL]
    theta = y[IPITCH]
    psi = y[IYAW]
    tau = y[ITWIST]
    options = par[P_OPTIONS] != 0.0
    torsion = options and par[P_TORS_K] > 0.0
    proportional = options and par[P_PROP_SPAN] > 0.0
    frames = par[P_FRAMES] != 0.0
    inertia = (par[P_MASS], par[P_MASS], par[P_MASS], par[P_IXX], par[P_IYY], par[P_IZZ])
    for i in range(4):
        height = spring_height(y, par, drive, i)
        h1 = height - y[IH2 + i]
        h01 = y[IH01 + i]
        p_spring = air_spring_pressure(h01, h1, p0)
        m_sub, d_sub_tank, d_sub_spring = pipe_orifice_mass_flow_slopes(
            y[IPSUB + i], p_spring, par[P_ASUB], par[P_RLAM], temp, gas, kappa, band
        )
        js = IPSUB + i
        if not frozen[js]:
            for r in range(ns):
                jac[r, js] = 0.0
            jac[IH01 + i, js] = c_h * d_sub_tank
            jac[js, js] = c_sub * d_sub_tank
        jm = IH01 + i
        if not masses or frozen[jm]:
            continue
        for r in range(ns):
            jac[r, jm] = 0.0
        m_lv, d_lv = leveling_valve_mass_flow_slopes(
            valve[i], p_spring, par[P_PMT], p0, par[P_AIN], par[P_AEX], temp, gas, kappa, band
        )
        if proportional and valve[i] != 0:
            angle = lever_angle(height - par[P_HREF], par[P_E1 + i], par[P_LEVER])
            opening = proportional_opening(angle, valve[i], par[P_DZ], par[P_PROP_SPAN])
            m_lv *= opening
            d_lv *= opening
        dp = p0 / h1  # d p_spring / d h01
        jac[jm, jm] = c_h * (d_lv + d_sub_spring) * dp
        jac[js, jm] = c_sub * d_sub_spring * dp
        if m_lv > 0.0:
            jac[IAIRIN + i, jm] = d_lv * dp
        elif m_lv < 0.0:
            jac[IAIROUT + i, jm] = -d_lv * dp
        # the spring force
        d_force = area * p0 / h1
        jac[IH2 + i, jm] = -d_force / par[P_C]
        xi = corner_x(par, i)
        yi = corner_y(par, i)
        phi_i = phi + twist_weight(i) * tau
        for k in range(6):
            work[k] = 0.0
        add_force_moment(xi, yi, -hg, 0.0, 0.0, d_force, phi_i, theta, psi, work)
        for k in range(6):
            jac[IVEL + k, jm] = work[k] / inertia[k]
        if torsion:
            jac[ITWIST_RATE, jm] = (
                twist_weight(i) * roll_moment(yi, -hg, 0.0, d_force, phi_i) / par[P_TORS_I]
            )
        if frames:
            b = i // 2
            top_y = y[IY] + psi * xi + phi_i * hg
            axis_y = roll_axis_lateral(par, drive, b)
            jac[IFRAME_RATE + 2 * b, jm] = -d_force / par[P_FRAME_MASS]
            jac[IFRAME_RATE + 2 * b + 1, jm] = (
                -(yi + top_y - axis_y) * d_force / par[P_FRAME_INERTIA]
            )


@njit(cache=True)
def jacobian(
    t: float,
    y: np.ndarray,
    par: np.ndarray,
    valve: np.ndarray,
    drive: np.ndarray,
    f0: np.ndarray,
    fst: np.ndarray,
    work: np.ndarray,
    jac: np.ndarray,
    atol: np.ndarray,
    rtol: float,
    frozen: np.ndarray,
):
    """Jacobian of :func:`rhs` in the dynamic columns into ``jac`` (N_STATE, N_DYN).

    ``f0`` is rhs(t, y); ``fst`` and ``work`` are scratch. The columns:

    - the velocities exactly (:func:`rate_columns`);
    - the sub tank pressures and the air masses h01_i exactly (:func:`air_columns`;
      the air masses by differences where a differential pressure valve couples
      the springs of a bogie);
    - the body's and the frames' bounce from the rubber heights' columns
      (:func:`height_columns`, where :func:`height_columns_apply` holds and the
      air masses' columns are exact);
    - the body's longitudinal displacement exactly (:func:`longitudinal_column`);
    - the other positions and the damper elongations by forward differences of
      :func:`rhs`, step 1.49e-8 max(|y_j|, atol_j / rtol);
    - the rubber heights h2_i without the rhs: h01_i and h2_i enter every rate
      but the rubber's own only through q_i = h01_i / h1_i with h1_i = H_i - h2_i
      (the air spring force A0 P0 (q_i - 1), the spring pressure P0 q_i, in the
      valve, sub tank and differential pressure valve flows), and the rubber rate
      (k (h02 - h2_i) - F_i)/c holds h2_i once more, so
      d f / d h2_i = (h01_i / h1_i) d f / d h01_i - (k / c) e_(h2_i).
      Where h01_i is frozen (deflated springs) the h2_i column is differenced.

    Frozen states (:func:`lvsim.model.integrator.linalg.frozen_states`) keep a zero column.

    Returns
    -------
    (flag, n_rhs) : (int, int)
        The rhs code (0: admissible; else the first non-zero code of a
        perturbed state) and the number of rhs evaluations spent.
    """
    n_rhs = 0
    ns = jac.shape[0]
    rate_columns(par, jac, frozen)  # the velocities' columns, exact
    exact_masses = not (par[P_OPTIONS] != 0.0 and par[P_DPV_AREA] > 0.0)
    exact_heights = exact_masses and height_columns_apply(par, frozen)
    frames = par[P_FRAMES] != 0.0
    for j in range(N_DYN):
        if frozen[j] or is_rate_state(j):
            continue
        if j == IX:
            continue  # exact, below
        if exact_heights and (j == IZ or (frames and (j == IFRAME or j == IFRAME + 2))):
            continue  # from the rubber heights' columns, below
        if IPSUB <= j < IPSUB + 4:
            continue  # exact, below
        if exact_masses and IH01 <= j < IH01 + 4:
            continue  # exact, below
        if IH2 <= j < IH2 + 4 and not frozen[IH01 + j - IH2]:
            continue  # from the h01 column, below
        yj = y[j]
        delta = 1.4901161193847656e-08 * max(abs(yj), atol[j] / rtol)
        y[j] = yj + delta
        flag = rhs(t, y, par, valve, drive, fst, work)
        n_rhs += 1
        y[j] = yj
        if flag != 0:
            return flag, n_rhs
        inv = 1.0 / delta
        for r in range(ns):
            jac[r, j] = (fst[r] - f0[r]) * inv
    air_columns(y, par, valve, drive, jac, frozen, work, exact_masses)
    # the rubber heights from the air masses' columns
    ratio_k = par[P_K] / par[P_C]
    for i in range(4):
        j = IH2 + i
        if frozen[j] or frozen[IH01 + i]:
            continue
        h1 = spring_height(y, par, drive, i) - y[j]
        ratio = y[IH01 + i] / h1
        for r in range(ns):
            jac[r, j] = ratio * jac[r, IH01 + i]
        jac[j, j] -= ratio_k
    if exact_heights:
        height_columns(par, jac, frozen)
    longitudinal_column(y, par, drive, jac, frozen, work)
    return 0, n_rhs


@njit(cache=True)
def longitudinal_column(
    y: np.ndarray,
    par: np.ndarray,
    drive: np.ndarray,
    jac: np.ndarray,
    frozen: np.ndarray,
    work: np.ndarray,
) -> None:
    """The Jacobian column of the body's longitudinal displacement x, exactly.

    x enters :func:`rhs` only through the shear deformations q_x,i of the four
    air springs and the traction links' stretch. A spring's shear force
    (dF_x, dF_y)/dq_x (:func:`shear_spring_slopes_x`) acts on the body at the
    spring top (:func:`add_force_moment`, :func:`roll_moment` for the twist)
    and its lateral part on the frame's roll (arm h_top above the axle-box
    axis); each link adds dF/dx = -k_t at depth h_t (M_y = -h_t F). ``work`` is
    scratch (its first 8 entries). A frozen x keeps its column.
    """
    if frozen[IX]:
        return
    ns = jac.shape[0]
    for r in range(ns):
        jac[r, IX] = 0.0
    phi = y[IROLL]
    theta = y[IPITCH]
    psi = y[IYAW]
    tau = y[ITWIST]
    hg = par[P_HG]
    h_top = par[P_HC] - hg - par[P_HA]
    torsion = par[P_OPTIONS] != 0.0 and par[P_TORS_K] > 0.0
    for k in range(8):
        work[k] = 0.0
    m_twist = 0.0
    for i in range(4):
        xi = corner_x(par, i)
        yi = corner_y(par, i)
        phi_i = phi + twist_weight(i) * tau
        top_y = y[IY] + psi * xi + phi_i * hg
        qx = y[IX] - theta * hg - psi * yi - drive[D_SEAT_X + i]
        qy = top_y - seat_lateral(y, par, drive, i)
        dfx, dfy = shear_spring_slopes_x(qx, qy, par[P_K0], par[P_ASHEAR])
        add_force_moment(xi, yi, -hg, dfx, dfy, 0.0, phi_i, theta, psi, work)
        if torsion:
            m_twist += twist_weight(i) * roll_moment(yi, -hg, dfy, 0.0, phi_i)
        work[6 + i // 2] += h_top * dfy
    if par[P_TL_K] > 0.0 or par[P_TL_C] > 0.0:
        work[0] -= 2.0 * par[P_TL_K]
        work[4] += 2.0 * par[P_TL_H] * par[P_TL_K]
    jac[IVEL + 0, IX] = work[0] / par[P_MASS]
    jac[IVEL + 1, IX] = work[1] / par[P_MASS]
    jac[IVEL + 2, IX] = work[2] / par[P_MASS]
    jac[IVEL + 3, IX] = work[3] / par[P_IXX]
    jac[IVEL + 4, IX] = work[4] / par[P_IYY]
    jac[IVEL + 5, IX] = work[5] / par[P_IZZ]
    if torsion:
        jac[ITWIST_RATE, IX] = m_twist / par[P_TORS_I]
    if par[P_FRAMES] != 0.0:
        for b in range(2):
            jac[IFRAME_RATE + 2 * b + 1, IX] = work[6 + b] / par[P_FRAME_INERTIA]


@njit(cache=True)
def height_columns_apply(par: np.ndarray, frozen: np.ndarray) -> bool:
    """True where :func:`height_columns` gives the bounce columns exactly.

    That needs the rubber heights' columns from the air masses' (no spring
    deflated, no rubber height frozen) and the lever angle out of the rhs (no
    proportional LV: its opening depends on the spring height itself);
    :func:`jacobian` also asks for exact air masses' columns (no differential
    pressure valve).
    """
    if par[P_OPTIONS] != 0.0 and (par[P_DEFLATED] != 0.0 or par[P_PROP_SPAN] > 0.0):
        return False
    for i in range(4):
        if frozen[IH2 + i] or frozen[IH01 + i]:
            return False
    return True


@njit(cache=True)
def height_columns(par: np.ndarray, jac: np.ndarray, frozen: np.ndarray) -> None:
    """The columns of the body's and the frames' bounce from the rubber heights' columns.

    The body bounce z and a frame's bounce z_f enter :func:`rhs` only through
    the spring heights H_i (:func:`spring_height`: +z at every spring, -z_f at
    the springs of its bogie), and there only through the air column heights
    h1_i = H_i - h2_i (no proportional LV, whose opening reads H_i itself), and
    z_f once more in its primary, -4 k_p z_f. The rubber height h2_i enters
    through h1_i and its own rubber rate (k (h02 - h2_i) - F_i)/c, so

        d f / d h1_i = -(d f / d h2_i + (k / c) e_(h2_i)),
        d f / d z = sum_i d f / d h1_i,
        d f / d z_f,b = -sum_(i on b) d f / d h1_i - (4 k_p / m_f) e_(z_f,b rate).

    ``jac`` must hold the rubber heights' columns (:func:`jacobian` fills them
    first). Frozen states keep their column.
    """
    ns = jac.shape[0]
    ratio_k = par[P_K] / par[P_C]
    frames = par[P_FRAMES] != 0.0
    for j in (IZ, IFRAME, IFRAME + 2):
        if frozen[j] or (j != IZ and not frames):
            continue
        for r in range(ns):
            jac[r, j] = 0.0
    for i in range(4):
        jh = IH2 + i
        jf = IFRAME + 2 * (i // 2)
        for r in range(ns):
            d_h1 = -jac[r, jh]
            if r == jh:
                d_h1 -= ratio_k
            if not frozen[IZ]:
                jac[r, IZ] += d_h1
            if frames and not frozen[jf]:
                jac[r, jf] -= d_h1
    if frames:
        for b in range(2):
            jf = IFRAME + 2 * b
            if not frozen[jf]:
                jac[IFRAME_RATE + 2 * b, jf] -= 4.0 * par[P_KP] / par[P_FRAME_MASS]


@njit(cache=True)
def frame_loads(y: np.ndarray, par: np.ndarray, drive: np.ndarray, out: np.ndarray) -> None:
    """Loads on each bogie frame, from the same forces as :func:`rhs`, into ``out`` (2, 7).

    One row per bogie, in the track-plane frame of the body (y left, z up):

    0  V, vertical load of the body on the frame, F_L + F_R (downward) [N]
    1  M, roll moment about the frame's axle-box axis of everything but the
       primary: the body's loads at their points (air spring loads where the
       spring tops stand, shear at the tops, stopper, damper, anti-roll bar)
       and the frame's own weight and lateral field [N m]
    2  Y, lateral force the frame passes to its wheelsets, less the field on its
       own mass: the body's (shear, stopper, damper) plus, with the frames on
       their primary, the frame's lateral inertia m_f (h_f - h_a) phi_f'' [N]
    3  X, longitudinal force of the body on the frame: the shear springs' at
       the spring tops and the traction link's at its height [N]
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


@njit(cache=True, inline="always")
def _frame_loads_into(y, par, drive, out, dydt, work, valve) -> None:
    """:func:`frame_loads` with caller-supplied scratch (no allocation per sample)."""
    _rhs_parts(0.0, y, par, valve, drive, dydt, work, False)  # the forces, not the air flows
    frame_weight = par[P_FRAME_MASS] * par[P_G]
    for b in range(2):
        wf = W_FRAME + 4 * b
        out[b, 0] = work[wf]
        out[b, 1] = work[wf + 1]
        out[b, 2] = work[wf + 2]
        out[b, 3] = work[wf + 3]
        out[b, 6] = work[W_PITCH + b]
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

    Parameters
    ----------
    states : ndarray (n, N_STATE)
        States, layout :mod:`lvsim.model.car.layout`.
    par : ndarray (N_PAR,)
        Flat parameters (:func:`lvsim.model.car.parameters.pack_parameters`).
    drives : ndarray (n, N_DRIVE)
        Inputs at the rows (the ``D_*`` constants).

    Returns
    -------
    ndarray (n, 4, 4)
        Per spring: body displacement at the spring (incl. the body twist) [m],
        total spring height H [m], air column height h1 [m] and vertical spring
        force [N] (the emergency spring's when deflated).
    """
    n = states.shape[0]
    out = np.empty((n, 4, 4))
    deflated = par[P_OPTIONS] != 0.0 and par[P_DEFLATED] != 0.0
    # borrowed views (lvsim.model.jit.borrowed): no reference counts per row and law;
    # the arguments are held by the caller
    rows = borrowed(states)
    drive_rows = borrowed(drives)
    par = borrowed(par)
    for k in range(n):
        y = rows[k]
        drive = drive_rows[k]
        for i in range(4):
            height = spring_height(y, par, drive, i)
            h1 = height - y[IH2 + i]
            out[k, i, 0] = corner_height_change(y, par, i)
            out[k, i, 1] = height
            out[k, i, 2] = h1
            out[k, i, 3] = spring_force(y, par, i, h1, deflated)
    return out


@njit(cache=True)
def frame_loads_series(states: np.ndarray, par: np.ndarray, drives: np.ndarray) -> np.ndarray:
    """:func:`frame_loads` at every row of ``states`` (n, N_STATE) and ``drives``
    (n, N_DRIVE); returns (n, 2, 7) (units: :func:`frame_loads`)."""
    n = states.shape[0]
    out = np.empty((n, 2, 7))
    # borrowed views (lvsim.model.jit.borrowed): no reference counts per row and law;
    # the arguments are held by the caller, the scratch by ``owners``
    owners = (np.empty((2, 7)), np.empty(N_STATE), np.empty(N_WORK), np.zeros(4, dtype=np.int64))
    row = borrowed(owners[0])
    dydt = borrowed(owners[1])
    work = borrowed(owners[2])
    valve = borrowed(owners[3])
    rows = borrowed(states)
    drive_rows = borrowed(drives)
    par = borrowed(par)
    for k in range(n):
        _frame_loads_into(rows[k], par, drive_rows[k], row, dydt, work, valve)
        for b in range(2):
            for c in range(7):
                out[k, b, c] = row[b, c]
    keep_alive(owners)
    return out
