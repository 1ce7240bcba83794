"""The car model's flat parameter vector: its table, and its set-up from a vehicle.

:data:`CAR_PARAMETERS` is the layout of the parameter vector the compiled core
reads, one row per slot: the slot's constant (``P_MASS``, ...), the vehicle
field it holds (dotted name) or how it is derived, its unit and a short label.
The ``P_*`` constants are the rows' indices and :data:`N_PAR` their count;
:func:`pack_parameters` fills the vector from a :class:`lvsim.Vehicle` by the
table, :func:`static_state` gives the static equilibrium the runs start from
and :func:`tolerance_scales` the typical size of each dynamic state.

A plain new parameter is a field of its section (``lvsim.model.vehicle.parts``,
with its plausible range), a row here, and the law that reads ``par[P_...]``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lvsim.model.car.layout import (
    IDAMP,
    IFRAME,
    IFRAME_RATE,
    IH01,
    IH2,
    IPSUB,
    ITWIST,
    ITWIST_RATE,
    N_DYN,
    N_STATE,
)
from lvsim.model.parameter_table import Derived, ParameterTable
from lvsim.model.physics.air_spring import no_load_height


# ------------------------------------------------------------ derived values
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


class CarRun(NamedTuple):
    """The run's own arguments of :func:`pack_parameters`, as the derived slots read them."""

    rods_m: np.ndarray  # e_1..e_4 at the lever tip [m]
    force_height: float  # height of the external lateral force above the CG [m]
    deflated: bool  # air springs deflated, the body on the emergency springs


def _any_option(vehicle, run: CarRun) -> float:
    """1 when any optional part is present or the springs are deflated, else 0."""
    present = (
        vehicle.differential_pressure_valve.flow_area > 0.0
        or vehicle.anti_roll_bar.roll_stiffness > 0.0
        or vehicle.lateral_damper.damping > 0.0
        or vehicle.body_torsion.torsional_stiffness > 0.0
        or vehicle.proportional_valve.full_opening_angle_deg > 0.0
        or run.deflated
    )
    return 1.0 if present else 0.0


def _torsion_inertia(vehicle) -> float:
    """I_t = Ixx/4: two rigid halves, each with half the roll inertia, twisting by +-tau/2."""
    return 0.25 * vehicle.car_body.roll_inertia


def _torsion_damping(vehicle) -> float:
    """c_t = 2 zeta sqrt(k_t I_t)."""
    tors = vehicle.body_torsion
    return (
        2.0 * tors.damping_ratio * math.sqrt(tors.torsional_stiffness * _torsion_inertia(vehicle))
    )


def _frame_inertia(vehicle) -> float:
    """Frame roll inertia about the axle-box axis, I_f + m_f (h_f - h_a)^2."""
    bg = vehicle.bogie
    return bg.frame_roll_inertia + bg.frame_mass * (bg.frame_cg_height - bg.axle_height) ** 2


def _body_cg_height(vehicle) -> float:
    """Car body CG above the rails at the reference pose, h_seat + H_ref + h_g."""
    return vehicle.bogie.spring_seat_height + reference_height(vehicle) + vehicle.car_body.cg_height


def _rod(i: int) -> Derived:
    return Derived(f"rod offset e_{i + 1} (run)", lambda vehicle, run: run.rods_m[i])


_ABSOLUTE_MAIN_TANK = Derived(
    "pneumatics.main_tank_pressure + pneumatics.atmospheric_pressure",
    lambda v, run: v.pneumatics.main_tank_pressure + v.pneumatics.atmospheric_pressure,
)
_STATIC_LOAD = Derived("m g / 4", lambda v, run: static_corner_load(v))

# ------------------------------------------------------------ the parameter table
#: The car's parameter vector, slot by slot (order = index; do not reorder).
CAR_PARAMETERS = ParameterTable("car")
_row = CAR_PARAMETERS.slot

# car body, air springs, sub tanks, pneumatics, LVs, shear springs and stoppers
# (docs/model.md sections 2-5)
P_MASS = _row("P_MASS", "car_body.mass", "kg", "car body mass m")
P_IXX = _row("P_IXX", "car_body.roll_inertia", "kg m^2", "car body roll inertia Ixx")
P_IYY = _row("P_IYY", "car_body.pitch_inertia", "kg m^2", "car body pitch inertia Iyy")
P_IZZ = _row("P_IZZ", "car_body.yaw_inertia", "kg m^2", "car body yaw inertia Izz")
P_A = _row("P_A", "car_body.bogie_half_spacing", "m", "half the bogie centre distance a")
P_B = _row("P_B", "car_body.spring_half_spacing", "m", "half the air spring spacing b")
P_HG = _row("P_HG", "car_body.cg_height", "m", "car body CG above the spring tops h_g")
P_AREA = _row("P_AREA", "air_spring.effective_area", "m^2", "air spring effective area A0")
P_K = _row("P_K", "air_spring.rubber_stiffness", "N/m", "laminated rubber stiffness k")
P_C = _row("P_C", "air_spring.rubber_damping", "N s/m", "laminated rubber damping c")
P_H02 = _row("P_H02", "air_spring.rubber_free_height", "m", "laminated rubber free height h02")
P_VSUB = _row("P_VSUB", "sub_tank.volume", "m^3", "sub tank volume V_sub")
P_ASUB = _row("P_ASUB", "sub_tank.orifice_area", "m^2", "sub tank orifice area alpha_sub")
P_PMT = _row("P_PMT", _ABSOLUTE_MAIN_TANK, "Pa", "main tank pressure, absolute")
P_P0 = _row("P_P0", "pneumatics.atmospheric_pressure", "Pa", "atmospheric pressure P0")
P_T0 = _row("P_T0", "pneumatics.temperature", "K", "air temperature T0")
P_R = _row("P_R", "pneumatics.gas_constant", "J/(kg K)", "gas constant R")
P_KAPPA = _row("P_KAPPA", "pneumatics.kappa", "-", "ratio of specific heats kappa")
P_LINBAND = _row("P_LINBAND", "pneumatics.linear_band", "-", "nozzle linearisation band")
P_LEVER = _row("P_LEVER", "leveling_valve.lever_length", "m", "LV lever length")
P_DZ = _row("P_DZ", "leveling_valve.dead_zone", "rad", "LV dead zone half width")
P_TD = _row("P_TD", "leveling_valve.dead_time", "s", "LV dead time T_d")
P_AIN = _row("P_AIN", "leveling_valve.inlet_area", "m^2", "LV inlet area alpha_in")
P_AEX = _row("P_AEX", "leveling_valve.exhaust_area", "m^2", "LV exhaust area alpha_ex")
P_K0 = _row("P_K0", "shear_spring.stiffness", "N/m", "shear spring stiffness k0")
P_ASHEAR = _row("P_ASHEAR", "shear_spring.nonlinearity", "1/m^2", "shear spring softening a")
P_A1 = _row("P_A1", "lateral_stopper.force_scale", "N", "stopper force scale a1")
P_A2 = _row("P_A2", "lateral_stopper.displacement_scale", "m", "stopper displacement scale a2")
P_GAP = _row("P_GAP", "lateral_stopper.gap", "m", "stopper gap")
P_HST = _row("P_HST", "lateral_stopper.depth_below_cg", "m", "stopper contact below the CG h_st")
P_G = _row("P_G", "gravity", "m/s^2", "gravity g")
P_HREF = _row(
    "P_HREF",
    Derived("h1_ref + h02 - W/k", lambda v, run: reference_height(v)),
    "m",
    "air spring total height at the reference pose H_ref",
)
P_FORCE_HEIGHT = _row(
    "P_FORCE_HEIGHT",
    Derived("force height (run)", lambda v, run: run.force_height),
    "m",
    "external lateral force above the CG",
)
P_E1 = _row("P_E1", _rod(0), "m", "rod offset e_1")
P_E2 = _row("P_E2", _rod(1), "m", "rod offset e_2")
P_E3 = _row("P_E3", _rod(2), "m", "rod offset e_3")
P_E4 = _row("P_E4", _rod(3), "m", "rod offset e_4")
# optional parts (docs/model.md section 11); P_OPTIONS = 0 switches them all off
P_OPTIONS = _row(
    "P_OPTIONS", Derived("any optional part or deflated", _any_option), "-", "optional parts on"
)
P_DPV_DP = _row(
    "P_DPV_DP", "differential_pressure_valve.opening_pressure", "Pa", "DPV opening pressure"
)
P_DPV_AREA = _row("P_DPV_AREA", "differential_pressure_valve.flow_area", "m^2", "DPV flow area")
P_ARB_K = _row("P_ARB_K", "anti_roll_bar.roll_stiffness", "N m/rad", "anti-roll bar stiffness")
P_LD_C = _row("P_LD_C", "lateral_damper.damping", "N s/m", "lateral damper damping")
P_LD_K = _row("P_LD_K", "lateral_damper.series_stiffness", "N/m", "lateral damper series stiffness")
P_LD_H = _row("P_LD_H", "lateral_damper.depth_below_cg", "m", "lateral damper below the CG")
P_TORS_K = _row(
    "P_TORS_K", "body_torsion.torsional_stiffness", "N m/rad", "body torsional stiffness k_t"
)
P_TORS_C = _row(
    "P_TORS_C",
    Derived("2 zeta sqrt(k_t Ixx/4)", lambda v, run: _torsion_damping(v)),
    "N m s/rad",
    "body torsion damping c_t",
)
P_TORS_I = _row(
    "P_TORS_I",
    Derived("Ixx/4", lambda v, run: _torsion_inertia(v)),
    "kg m^2",
    "body torsion inertia I_t",
)
P_PROP_SPAN = _row(
    "P_PROP_SPAN",
    Derived(
        "radians(proportional_valve.full_opening_angle_deg)",
        lambda v, run: math.radians(v.proportional_valve.full_opening_angle_deg),
    ),
    "rad",
    "proportional LV full opening angle",
)
P_DEFLATED = _row(
    "P_DEFLATED",
    Derived("deflated (run)", lambda v, run: 1.0 if run.deflated else 0.0),
    "-",
    "air springs deflated",
)
P_EMERG_K = _row("P_EMERG_K", "emergency_spring.stiffness", "N/m", "emergency spring stiffness")
P_DEFL_LOAD = _row("P_DEFL_LOAD", _STATIC_LOAD, "N", "deflated spring static load")
P_DEFL_H1 = _row(
    "P_DEFL_H1", "air_spring.air_column_height", "m", "deflated spring reference air column"
)
# bogie frames on their primary suspension (docs/model.md section 13.1)
P_FRAMES = _row("P_FRAMES", "bogie.frames_on_primary", "-", "bogie frames on the primary")
P_FRAME_MASS = _row("P_FRAME_MASS", "bogie.frame_mass", "kg", "bogie frame mass")
P_FRAME_INERTIA = _row(
    "P_FRAME_INERTIA",
    Derived("I_f + m_f (h_f - h_a)^2", lambda v, run: _frame_inertia(v)),
    "kg m^2",
    "frame roll inertia about the axle-box axis",
)
P_KP = _row("P_KP", "bogie.primary_stiffness", "N/m", "axle-box spring stiffness, each")
P_CP = _row("P_CP", "bogie.primary_damping", "N s/m", "axle-box damping, each")
P_BP = _row("P_BP", "bogie.primary_half_spacing", "m", "half the axle-box spacing b_p")
P_HA = _row("P_HA", "bogie.axle_height", "m", "axle height above the rails h_a")
P_HF = _row("P_HF", "bogie.frame_cg_height", "m", "frame CG above the rails h_f")
P_HSEAT = _row("P_HSEAT", "bogie.spring_seat_height", "m", "air spring seat above the rails")
P_HC = _row(
    "P_HC",
    Derived("h_seat + H_ref + h_g", lambda v, run: _body_cg_height(v)),
    "m",
    "car body CG above the rails at the reference pose",
)
P_RLAM = _row("P_RLAM", "sub_tank.laminar_resistance", "Pa s/kg", "sub tank laminar resistance")
P_STATIC_LOAD = _row("P_STATIC_LOAD", _STATIC_LOAD, "N", "air spring static load W")
# traction links (docs/model.md section 13.6); both 0 = no link
P_TL_K = _row("P_TL_K", "traction_link.stiffness", "N/m", "traction link stiffness per bogie")
P_TL_C = _row("P_TL_C", "traction_link.damping", "N s/m", "traction link damping per bogie")
P_TL_H = _row("P_TL_H", "traction_link.depth_below_cg", "m", "traction link below the CG")
del _row

#: Length of the parameter vector.
N_PAR = len(CAR_PARAMETERS)


# ------------------------------------------------------------ Python-side set-up
def pack_parameters(
    vehicle, rods_m=(0.0, 0.0, 0.0, 0.0), force_height: float = 0.0, deflated: bool = False
) -> np.ndarray:
    """Flat parameter vector of the compiled core (layout: :data:`CAR_PARAMETERS`).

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
    LV) or the springs are deflated; 0 keeps :func:`lvsim.model.car.rhs.rhs` on the seed's model.
    The body torsion mode takes I_t = Ixx/4 (two rigid halves, each with half the
    roll inertia, twisting by +-tau/2) and c_t = 2 zeta sqrt(k_t I_t).
    """
    run = CarRun(np.asarray(rods_m, dtype=float), force_height, deflated)
    return CAR_PARAMETERS.fill(np.zeros(N_PAR), vehicle, run)


def static_state(vehicle) -> np.ndarray:
    """Static equilibrium at the reference pose (docs/model.md section 6).

    Each spring carries W = m g / 4: h2 = h02 - W/k, p = P0 + W/A0, h1 = h1_ref,
    h01 = p h1 / P0, Psub = p; body at rest; no air exchanged yet.
    """
    sp = vehicle.air_spring
    p0 = vehicle.pneumatics.atmospheric_pressure
    load = static_corner_load(vehicle)
    y = np.zeros(N_STATE)
    p_abs = p0 + load / sp.effective_area
    y[IH2 : IH2 + 4] = sp.rubber_free_height - load / sp.rubber_stiffness
    y[IH01 : IH01 + 4] = no_load_height(p_abs, sp.air_column_height, p0)
    y[IPSUB : IPSUB + 4] = p_abs
    return y


#: Angular frequency [rad/s] that turns a position's tolerance scale into its rate's:
#: 2 pi x 1 Hz, the middle of the body's modes (0.5-1.5 Hz).
RATE_SCALE_OMEGA = 2.0 * math.pi * 1.0


def tolerance_scales(vehicle) -> np.ndarray:
    """Typical magnitude of each dynamic state, atol_i = rtol * scale_i (SI units).

    Positions: 10 mm, 10 mrad (body, frames, damper elongations), 1 mrad for
    the body twist. Rates: the position scale times ``RATE_SCALE_OMEGA``
    (2 pi x 1 Hz), so that a rate error of atol_v moves its position by about
    atol_x over the body's motion, whose modes lie at 0.5-1.5 Hz (docs/model.md
    section 12): v_scale = omega x_scale, 63 mm/s and 63 mrad/s (6.3 mrad/s
    for the twist). The frames' rates take their own modes' frequencies
    instead (:func:`frame_mode_omegas`, the frame alone on its primary): a
    frame rate error is forgotten within a period of those well damped 6-8 Hz
    modes, so it moves the frame by about atol_v / omega_f; never below the
    body's ``RATE_SCALE_OMEGA``. Rubber heights 10 mm, no-load heights h1_ref,
    sub tank pressures P0.
    """
    scale = np.empty(N_DYN)
    scale[0:6] = 1e-2  # 10 mm, 10 mrad
    scale[6:12] = RATE_SCALE_OMEGA * 1e-2  # 63 mm/s, 63 mrad/s
    scale[IH2 : IH2 + 4] = 1e-2
    scale[IH01 : IH01 + 4] = vehicle.air_spring.air_column_height
    scale[IPSUB : IPSUB + 4] = vehicle.pneumatics.atmospheric_pressure
    scale[ITWIST] = 1e-3  # 1 mrad
    scale[ITWIST_RATE] = RATE_SCALE_OMEGA * 1e-3  # 6.3 mrad/s
    scale[IDAMP : IDAMP + 2] = 1e-2  # 10 mm
    scale[IFRAME : IFRAME + 4] = 1e-2  # 10 mm, 10 mrad
    omega_bounce, omega_roll = frame_mode_omegas(vehicle)
    for b in range(2):
        scale[IFRAME_RATE + 2 * b] = max(RATE_SCALE_OMEGA, omega_bounce) * 1e-2
        scale[IFRAME_RATE + 2 * b + 1] = max(RATE_SCALE_OMEGA, omega_roll) * 1e-2
    return scale


def frame_mode_omegas(vehicle) -> tuple[float, float]:
    """Undamped angular frequencies [rad/s] of a bogie frame alone on its primary.

    Bounce omega_z = sqrt(4 k_p / m_f), roll omega_phi = sqrt(4 k_p b_p^2 / I_f)
    (four axle-box springs k_p at +-b_p; docs/model.md section 13.1); 0 where a
    mass or stiffness is not positive. 39 and 49 rad/s (6.2 and 7.8 Hz) for the
    built-in ``default``.
    """
    bogie = vehicle.bogie
    k4 = 4.0 * bogie.primary_stiffness
    omega_bounce = math.sqrt(k4 / bogie.frame_mass) if k4 > 0.0 and bogie.frame_mass > 0.0 else 0.0
    inertia = bogie.frame_roll_inertia
    omega_roll = (
        math.sqrt(k4 * bogie.primary_half_spacing**2 / inertia)
        if k4 > 0.0 and inertia > 0.0
        else 0.0
    )
    return omega_bounce, omega_roll
