"""Optional parts of real suspensions: each does its own physics.

They are checked on the seed's model (``Vehicle.seed()``: frames fixed, no lateral
dampers), where every part is off and their analytic limits are exact; the car as
built (``default``) has the lateral dampers on.
"""

import math

import numpy as np
import pytest

import lvsim
from lvsim import ForcePattern, LateralLoadTest, SolverOptions
from lvsim.analysis import window_mean
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car
from lvsim.scenarios.twist_test import TwistTest

STRONG_DIAGONAL = (4.9, -4.9, -4.9, 4.9)  # docs/model.md section 8.2, case 11


@pytest.fixture(scope="module")
def vehicle():
    """The seed's car, on which every optional part is off."""
    return lvsim.Vehicle.seed()


def test_the_car_as_built_has_its_lateral_dampers_on():
    veh = lvsim.Vehicle.default()
    assert veh.lateral_damper.damping == 3e4  # docs/model.md section 13.3: 20-40 kN s/m
    assert car_parameters.pack_parameters(veh)[car_parameters.P_OPTIONS] == 1.0


def test_every_option_is_off_by_default(vehicle, seed_case8):
    par = car_parameters.pack_parameters(vehicle)
    assert par[car_parameters.P_OPTIONS] == 0.0
    res = seed_case8  # this module's vehicle is the seed
    # twist and damper states never move, exactly
    assert np.all(res.states[:, layout.ITWIST : layout.IDAMP + 2] == 0.0)
    for name, value in (
        ("differential_pressure_valve.flow_area", 1e-4),
        ("anti_roll_bar.roll_stiffness", 1e5),
        ("lateral_damper.damping", 1e4),
        ("body_torsion.torsional_stiffness", 1e7),
        ("proportional_valve.full_opening_angle_deg", 1.0),
    ):
        on = car_parameters.pack_parameters(vehicle.with_values({name: value}))
        assert on[car_parameters.P_OPTIONS] == 1.0, name


# ------------------------------------------------------------------ DPV
def _dpv(vehicle, setting, area=5e-4):
    return vehicle.with_values(
        {
            "differential_pressure_valve.opening_pressure": setting,
            "differential_pressure_valve.flow_area": area,
        }
    )


@pytest.fixture(scope="module")
def strong_diagonal(vehicle):
    return lvsim.simulate(vehicle, LateralLoadTest(), STRONG_DIAGONAL)


def test_dpv_caps_the_pressure_difference_at_its_setting(vehicle, strong_diagonal):
    setting = 60e3
    res = lvsim.simulate(_dpv(vehicle, setting), LateralLoadTest(), STRONG_DIAGONAL)
    assert np.max(np.abs(strong_diagonal.pressure_differences)) > 80e3  # without: 82 kPa
    # 0.5 kPa: while the load ramps the valve needs a small excess over its setting to
    # pass the flow that holds dP; with 5e-4 m^2 that excess stays below 0.1 kPa
    assert np.max(np.abs(res.pressure_differences)) < setting + 0.5e3
    assert np.max(np.abs(res.variation())) <= setting + 0.5e3
    assert np.min(np.abs(strong_diagonal.variation())) > 70e3  # it did cut the variation


def test_dpv_moves_air_between_the_springs_only(vehicle):
    res = lvsim.simulate(_dpv(vehicle, 60e3), LateralLoadTest(), STRONG_DIAGONAL)
    s = res.states
    valve_air = s[:, layout.IAIRIN : layout.IAIRIN + 4] - s[:, layout.IAIROUT : layout.IAIROUT + 4]
    m = res.air_masses
    # per bogie, the air in both corners changes only by what the LVs moved; 1e-9 as the
    # core's bookkeeping test (linear invariant, kept to round-off)
    for pair in ((0, 1), (2, 3)):
        cols = list(pair)
        balance = (m[:, cols] - m[0, cols]).sum(axis=1) - valve_air[:, cols].sum(axis=1)
        assert np.max(np.abs(balance)) < 1e-9 * m[0].sum()
    # and it did move air across on a bogie whose dP reaches the setting (else the
    # per-corner books would balance too)
    corner = (m - m[0]) - valve_air
    reached = [b for b in range(2) if np.max(np.abs(res.pressure_differences[:, b])) > 59e3]
    assert reached
    for b in reached:
        assert np.max(np.abs(corner[:, 2 * b])) > 1e-3  # kg


def test_dpv_below_its_setting_changes_nothing(vehicle, seed_case8):
    """A closed DPV adds no flow: the runs with and without it differ only by the
    integrator's error, which shrinks with the tolerance (with a DPV the car's
    Jacobian differences the air columns it could couple, so the step sequences
    differ at the tolerance's level)."""
    rods = (4.9, 0.0, 0.0, 4.9)  # largest |dP| 67 kPa
    tight = lvsim.SolverOptions(rtol=1e-8)

    def difference(plain, with_dpv):
        return np.max(np.abs(with_dpv.spring_pressures / plain.spring_pressures - 1.0))

    with_dpv = lvsim.simulate(_dpv(vehicle, 100e3), LateralLoadTest(), rods)
    at_default = difference(seed_case8, with_dpv)
    at_tight = difference(
        lvsim.simulate(vehicle, LateralLoadTest(), rods, options=tight),
        lvsim.simulate(_dpv(vehicle, 100e3), LateralLoadTest(), rods, options=tight),
    )
    # rtol 3e-6 with its absolute tolerances: 1.8e-3 measured (3.5e-5 before the rates'
    # tolerance scales were made consistent with their positions and the Jacobian
    # kept for 16 steps, issue 23); the seed's valve decisions are knife-edge events,
    # and a step sequence changed at the tolerance's level moves a crossing
    assert at_default < 5e-3
    assert at_tight < 1e-6 and at_tight < at_default / 20  # 1.7e-7 measured


# ------------------------------------------------------------------ anti-roll bar
def _quasi_static_roll(vehicle, force=2000.0):
    res = lvsim.simulate(
        vehicle,
        LateralLoadTest(peak_force=force, duration=100.0),
        (0, 0, 0, 0),
        SolverOptions(valves_enabled=False),
    )
    return window_mean(res.time, res.states[:, layout.IROLL], 40.0, 100.0)


def _air_spring_roll_stiffness(vehicle):
    """4 k_v b^2 - m g h_g, the closed-valve roll stiffness (as in tests/test_model.py)."""
    sp, pn, cb = vehicle.air_spring, vehicle.pneumatics, vehicle.car_body
    load = cb.mass * vehicle.gravity / 4
    p_abs = pn.atmospheric_pressure + load / sp.effective_area
    volume = sp.effective_area * sp.air_column_height + vehicle.sub_tank.volume
    k_air = sp.effective_area**2 * p_abs / volume
    k_vertical = 1.0 / (1.0 / k_air + 1.0 / sp.rubber_stiffness)
    return 4 * k_vertical * cb.spring_half_spacing**2 - cb.mass * vehicle.gravity * cb.cg_height


@pytest.mark.parametrize("bar", [2e5, 1e6])
def test_anti_roll_bar_cuts_roll_by_the_analytic_ratio(vehicle, bar):
    k_roll = _air_spring_roll_stiffness(vehicle)
    plain = _quasi_static_roll(vehicle)
    with_bar = _quasi_static_roll(vehicle.with_values({"anti_roll_bar.roll_stiffness": bar}))
    # one bar per bogie adds 2 k_arb to the roll stiffness. 0.5 %: the shear-spring
    # softening and the residual ringing in the averaging window cancel in the ratio
    assert with_bar / plain == pytest.approx(k_roll / (k_roll + 2 * bar), rel=5e-3)


# ------------------------------------------------------------------ lateral damper
def test_lateral_damper_carries_no_static_load(vehicle):
    damped = vehicle.with_values({"lateral_damper.damping": 3e4})
    # the Maxwell element relaxes under a held force; 0.5 %: ringing left in the window
    assert _quasi_static_roll(damped) == pytest.approx(_quasi_static_roll(vehicle), rel=5e-3)


def test_lateral_damper_damps_the_lateral_motion(vehicle):
    pulse = ForcePattern.from_points([(0, 0), (1.0, 0), (1.2, 5e3), (1.4, 0), (40, 0)])
    scenario = LateralLoadTest(pattern=pulse, duration=40.0, end_window=5.0)
    opts = SolverOptions(valves_enabled=False, output_step=0.01)

    def sway(veh):
        res = lvsim.simulate(veh, scenario, (0, 0, 0, 0), opts)
        window = (res.time >= 20.0) & (res.time < 25.0)
        return np.ptp(res.states[window, layout.IY])

    free = sway(vehicle)
    # a damper on the CG's line: the body's lateral sway, 4 mm peak to peak 20 s after the
    # pulse without it, must be gone (below 5 % of that) with 30 kN s/m
    damped = sway(
        vehicle.with_values({"lateral_damper.damping": 3e4, "lateral_damper.depth_below_cg": 0.0})
    )
    assert free > 2e-3
    assert damped < 0.05 * free


# ------------------------------------------------------------------ body torsion
def test_body_torsion_relieves_the_twist_load_by_the_analytic_ratio(vehicle):
    scenario = TwistTest(car_twist=1e-3, wheelbase_twist=0.0, deflated=True, hold=30.0)

    def diagonal_load(veh):
        res = lvsim.simulate(veh, scenario)
        f = res.spring_forces
        return f[-1, 0] - f[0, 0], res

    rigid, _ = diagonal_load(vehicle)
    k_t = 2e6
    flexible, res = diagonal_load(vehicle.with_values({"body_torsion.torsional_stiffness": k_t}))
    # end roll stiffness of the deflated springs, K = 2 k b^2, against the body twist
    # (stiffness k_t, softened by the springs' load at the twisted arms, m g h_g / 4):
    # the end moment falls to k_eff / (k_eff + K/2) of the rigid body's
    cb = vehicle.car_body
    k = 1 / (1 / vehicle.emergency_spring.stiffness + 1 / vehicle.air_spring.rubber_stiffness)
    k_end = 2 * k * cb.spring_half_spacing**2
    k_eff = k_t - cb.mass * vehicle.gravity * cb.cg_height / 4
    # 0.5 %: settled statics; what is left is the shear springs' small share
    assert flexible / rigid == pytest.approx(k_eff / (k_eff + k_end / 2), rel=5e-3)
    assert res.states[-1, layout.ITWIST] > 0.0  # the body twisted with the track


# ------------------------------------------------------------------ proportional LV
@pytest.mark.parametrize("beyond,fraction", [(0.0, 0.0), (0.5, 0.5), (0.25, 0.25), (2.0, 1.0)])
def test_proportional_valve_opens_with_the_lever_beyond_the_dead_zone(vehicle, beyond, fraction):
    span = 1.0  # [deg] full opening this far beyond the dead zone
    lever = vehicle.leveling_valve.lever_length
    angle = -(vehicle.leveling_valve.dead_zone_deg + beyond * span)  # corner 1 low: inlet
    rods = (-lever * math.radians(angle), 0.0, 0.0, 0.0)  # angle = (0 - e)/L at rest
    y = car_parameters.static_state(vehicle)
    drive = np.zeros(layout.N_DRIVE)
    valve = np.array([1, 0, 0, 0], dtype=np.int64)
    flows = []
    for veh in (vehicle, vehicle.with_values({"proportional_valve.full_opening_angle_deg": span})):
        dydt = np.empty(layout.N_STATE)
        car.rhs(
            0.0,
            y,
            car_parameters.pack_parameters(veh, rods),
            valve,
            drive,
            dydt,
            np.empty(layout.N_WORK),
        )
        flows.append(dydt[layout.IAIRIN])
    assert flows[0] > 0.0
    # linear in the lever angle beyond the dead zone, up to full opening (round-off)
    assert flows[1] == pytest.approx(fraction * flows[0], rel=1e-12, abs=1e-18)


def test_proportional_valve_levels_the_car_under_the_held_force(vehicle):
    veh = vehicle.with_values({"proportional_valve.full_opening_angle_deg": 1.0})
    res = lvsim.simulate(veh, LateralLoadTest(), (4.9, 0.0, 0.0, 4.9))
    assert np.all(res.valve_openings() > 0)
    # at the end of the 20 kN hold the levers sit at the dead-zone edge (the flow fades
    # there); without air flow they would stand at 10-15 deg. 0.5 deg (1.3 mm at the tip)
    # covers the fading last opening and the body's ringing in the 5 s window
    levers = window_mean(res.time, res.lever_angles_deg, 95.0, 100.0)
    assert np.max(np.abs(levers)) < vehicle.leveling_valve.dead_zone_deg + 0.5
