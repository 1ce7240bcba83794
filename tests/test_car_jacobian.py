"""The car's Jacobian (car.jacobian): its shortcut columns equal plain differences of the rhs."""

import numpy as np
import pytest

import lvsim
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car
from lvsim.model.integrator import linalg

from .car_support import rhs_central_column

RTOL = 3e-6

# the optional parts that change which states enter where: the differential pressure
# valve couples the two springs of a bogie through their pressures, the proportional
# valve scales the valve flow by the lever angle, torsion adds the twist
OPTIONS = {
    "default": {},
    "seed": {},
    "all_parts": {
        "differential_pressure_valve.flow_area": 2e-5,
        "differential_pressure_valve.opening_pressure": 1e3,
        "proportional_valve.full_opening_angle_deg": 2.0,
        "body_torsion.torsional_stiffness": 2e7,
        "anti_roll_bar.roll_stiffness": 1e5,
    },
}
# every optional part but the differential pressure valve: the air masses' columns exact
OPTIONS["no_dpv"] = {
    k: v for k, v in OPTIONS["all_parts"].items() if not k.startswith("differential_pressure")
}
# every optional part but the two valves: the bounce columns exact too
OPTIONS["no_valves"] = {
    k: v
    for k, v in OPTIONS["all_parts"].items()
    if not k.startswith(("differential_pressure", "proportional"))
}


def _case(label, deflated=False):
    base = "seed" if label == "seed" else "default"
    vehicle = lvsim.Vehicle.builtin(base)
    if OPTIONS[label]:
        vehicle = vehicle.with_values(OPTIONS[label])
    par = car_parameters.pack_parameters(vehicle, [0.0049, 0.0, 0.0, 0.0049], deflated=deflated)
    y = car_parameters.static_state(vehicle)
    y[layout.IY], y[layout.IROLL], y[layout.IZ] = 0.02, -0.01, 0.002  # a displaced body
    y[layout.IPSUB] += 300.0  # sub tanks out of balance, one each way
    y[layout.IPSUB + 2] -= 200.0
    y[layout.IH01 + 1] *= 1.01  # spring 2 stiffer than spring 1: the DPV flows
    drive = np.zeros(layout.N_DRIVE)
    drive[layout.D_FORCE_Y] = 2e4
    atol = RTOL * car_parameters.tolerance_scales(vehicle)
    return vehicle, par, y, drive, atol


def _heights_exact(label, deflated=False):
    """Whether car.jacobian takes the bounce columns from the rubber heights' columns."""
    parts = OPTIONS[label]
    return not (
        deflated
        or "differential_pressure_valve.flow_area" in parts
        or "proportional_valve.full_opening_angle_deg" in parts
    )


def _forward_differences(par, y, valve, drive, atol, frozen):
    """Every dynamic column by its own forward difference (the step car.jacobian uses)."""
    work = np.empty(layout.N_WORK)
    f0 = np.empty(layout.N_STATE)
    fp = np.empty(layout.N_STATE)
    car.rhs(0.0, y, par, valve, drive, f0, work)
    jac = np.zeros((layout.N_STATE, layout.N_DYN))
    for j in range(layout.N_DYN):
        if frozen[j]:
            continue
        yp = y.copy()
        d = 1.4901161193847656e-08 * max(abs(y[j]), atol[j] / RTOL)
        yp[j] += d
        car.rhs(0.0, yp, par, valve, drive, fp, work)
        jac[:, j] = (fp - f0) / d
    return jac, f0


@pytest.mark.parametrize(
    "label,deflated",
    [
        ("default", False),
        ("seed", False),
        ("all_parts", False),
        ("no_dpv", False),
        ("no_valves", False),
        ("default", True),
    ],
)
def test_jacobian_equals_forward_differences(label, deflated):
    _, par, y, drive, atol = _case(label, deflated)
    valve = np.array([1, 0, -1, 0])
    frozen = linalg.frozen_states(par)
    ref, f0 = _forward_differences(par, y, valve, drive, atol, frozen)
    jac = np.full((layout.N_STATE, layout.N_DYN), np.nan)
    jac[:, frozen] = 0.0
    y_before = y.copy()
    flag, n_rhs = car.jacobian(
        0.0, y, par, valve, drive, f0, np.empty(layout.N_STATE), np.empty(layout.N_WORK),
        jac, atol, RTOL, frozen,
    )  # fmt: skip
    assert flag == 0
    assert np.array_equal(y, y_before)  # every perturbed state put back
    active = int(np.sum(~frozen))
    # velocities and sub tank pressures without the rhs, the air masses too unless a
    # differential pressure valve couples them, the rubber heights from the air masses
    # (not when deflated: their air is frozen)
    n_vel = sum(1 for j in range(layout.N_DYN) if car.is_rate_state(j) and not frozen[j])
    n_sub = int(np.sum(~frozen[layout.IPSUB : layout.IPSUB + 4]))
    n_h2 = 0 if deflated else 4
    n_h01 = 0 if deflated or "differential_pressure_valve.flow_area" in OPTIONS[label] else 4
    # the body's and the frames' bounce from the rubber heights (car.height_columns),
    # where those come from exact air masses and no proportional valve reads the height
    bounce = [layout.IZ, layout.IFRAME, layout.IFRAME + 2]
    n_bounce = int(np.sum(~frozen[bounce])) if _heights_exact(label, deflated) else 0
    n_x = 0 if frozen[layout.IX] else 1  # the longitudinal column, exact (car.longitudinal_column)
    assert n_rhs == active - n_vel - n_sub - n_h2 - n_h01 - n_bounce - n_x
    for j in range(layout.N_DYN):
        scale = max(np.abs(ref[:, j]).max(), 1e-300)
        # 2e-6 of the column's largest entry: two forward differences with steps of
        # 1.5e-8 relative differ by their truncation and cancellation errors, each about
        # 1e-7 of the entries here (measured up to 2.6e-7 against central differences);
        # a wrong structure (a missing coupling) would be an error of order 1
        assert np.allclose(jac[:, j], ref[:, j], rtol=0, atol=2e-6 * scale), (label, j)


def test_rubber_column_identity_is_exact_for_an_exact_derivative():
    """d f/d h2_i = (h01_i/h1_i) d f/d h01_i - (k/c) e_h2i, checked by central differences."""
    _, par, y, drive, atol = _case("all_parts")
    valve = np.array([1, 0, -1, 0])
    for i in range(4):
        h1 = car.spring_height(y, par, drive, i) - y[layout.IH2 + i]
        d_h01 = rhs_central_column(y, layout.IH01 + i, 1e-7, par, valve, drive)
        d_h2 = rhs_central_column(y, layout.IH2 + i, 1e-7, par, valve, drive)
        k_over_c = par[car_parameters.P_K] / par[car_parameters.P_C]
        predicted = y[layout.IH01 + i] / h1 * d_h01
        predicted[layout.IH2 + i] -= k_over_c
        # 1e-6 of the largest entry: central differences with a 1e-7 m step are exact
        # to about (1e-7 / h1)^2 ~ 1e-12 in truncation; round-off of rates up to 1e6
        # over 2e-7 dominates (~1e-9 relative)
        assert np.allclose(d_h2, predicted, rtol=0, atol=1e-6 * np.abs(d_h2).max()), i


@pytest.mark.parametrize("label", ["default", "seed", "all_parts", "no_dpv"])
@pytest.mark.parametrize("valve", [(1, 0, -1, 0), (-1, 1, 0, 1), (0, 0, 0, 0)])
def test_air_columns_equal_central_differences(label, valve):
    """The exact columns of the sub tank pressures and the air masses (car.air_columns)
    against central differences of the rhs, on a perturbed state."""
    vehicle, par, y, drive, atol = _case(label)
    rng = np.random.default_rng(7)
    y = y.copy()
    y[layout.IH01 : layout.IH01 + 4] *= 1.0 + 0.01 * rng.uniform(-1, 1, 4)
    y[layout.IPSUB : layout.IPSUB + 4] += rng.uniform(-2e3, 2e3, 4)
    y[layout.IPITCH], y[layout.IYAW] = 1e-3, -2e-3
    if par[car_parameters.P_FRAMES] != 0.0:
        y[layout.IFRAME : layout.IFRAME + 4] = [1e-3, 2e-3, -1e-3, -1.5e-3]
    if par[car_parameters.P_TORS_K] > 0.0:
        y[layout.ITWIST] = 1e-3
    valve = np.array(valve)
    frozen = linalg.frozen_states(par)
    jac = np.zeros((layout.N_STATE, layout.N_DYN))
    masses = "differential_pressure_valve.flow_area" not in OPTIONS[label]
    car.air_columns(y, par, valve, drive, jac, frozen, np.empty(layout.N_WORK), masses)
    columns = [layout.IPSUB + i for i in range(4)]
    if masses:
        columns += [layout.IH01 + i for i in range(4)]
    for j in columns:
        ref = rhs_central_column(y, j, 1e-6 * abs(y[j]), par, valve, drive)
        # 1e-6 of the column's largest entry: central differences with a 1e-6 relative
        # step are exact to about 1e-12 in truncation, round-off about 1e-9 relative
        scale = np.abs(ref).max()
        assert scale > 0.0, (label, j)
        assert np.allclose(jac[:, j], ref, rtol=0, atol=1e-6 * scale), (label, j)


@pytest.mark.parametrize("label", ["default", "seed", "no_valves", "all_parts"])
@pytest.mark.parametrize("valve", [(1, 0, -1, 0), (-1, 1, 0, 1), (0, 0, 0, 0)])
def test_position_columns_equal_central_differences(label, valve):
    """The exact position columns of car.jacobian against central differences of the rhs,
    on a perturbed state: the body's longitudinal displacement (car.longitudinal_column)
    always, the body's and the frames' bounce (car.height_columns) where no valve option
    reads the spring heights."""
    vehicle, par, y, drive, atol = _case(label)
    rng = np.random.default_rng(11)
    y = y.copy()
    y[layout.IH01 : layout.IH01 + 4] *= 1.0 + 0.01 * rng.uniform(-1, 1, 4)
    y[layout.IH2 : layout.IH2 + 4] *= 1.0 + 0.01 * rng.uniform(-1, 1, 4)
    y[layout.IPSUB : layout.IPSUB + 4] += rng.uniform(-2e3, 2e3, 4)
    y[layout.IPITCH], y[layout.IYAW], y[layout.IX] = 1e-3, -2e-3, 3e-3
    if par[car_parameters.P_FRAMES] != 0.0:
        y[layout.IFRAME : layout.IFRAME + 4] = [1e-3, 2e-3, -1e-3, -1.5e-3]
    if par[car_parameters.P_TORS_K] > 0.0:
        y[layout.ITWIST] = 1e-3
    valve = np.array(valve)
    frozen = linalg.frozen_states(par)
    work = np.empty(layout.N_WORK)
    f0 = np.empty(layout.N_STATE)
    car.rhs(0.0, y, par, valve, drive, f0, work)
    jac = np.zeros((layout.N_STATE, layout.N_DYN))
    flag, _ = car.jacobian(
        0.0, y, par, valve, drive, f0, np.empty(layout.N_STATE), work, jac, atol, RTOL, frozen
    )
    assert flag == 0
    columns = [layout.IX]
    if _heights_exact(label):
        bounce = [j for j in (layout.IZ, layout.IFRAME, layout.IFRAME + 2) if not frozen[j]]
        assert len(bounce) == (3 if par[car_parameters.P_FRAMES] != 0.0 else 1)
        columns += bounce
    for j in columns:
        ref = rhs_central_column(y, j, 1e-7, par, valve, drive)  # a 1e-7 m step
        # 1e-8 of the column's largest entry: a 1e-7 m step against heights of 0.1-0.3 m
        # leaves a truncation of about 1e-12 relative, round-off about 1e-10 (measured
        # 2e-10 to 6e-10); a missing term would be an error of order 1
        scale = np.abs(ref).max()
        assert scale > 0.0, (label, j)
        assert np.allclose(jac[:, j], ref, rtol=0, atol=1e-8 * scale), (label, j)
