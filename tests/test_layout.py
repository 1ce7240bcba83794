"""The state and input layouts by name, on the model and on Result; the valve-event buffer."""

import numpy as np
import pytest

import lvsim
from lvsim.model import status
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.integrator import solve as integrator
from lvsim.model.integrator import valve_logic
from lvsim.scenarios.simulation import car_kernel_options

CASE8 = (4.9, 0.0, 0.0, 4.9)


@pytest.fixture
def case8(default_case8):
    return default_case8


def test_state_labels_unique_one_per_state():
    assert len(layout.STATE_LABELS) == layout.N_STATE
    assert len(set(layout.STATE_LABELS)) == layout.N_STATE
    assert len(layout.DRIVE_LABELS) == layout.N_DRIVE
    assert len(set(layout.DRIVE_LABELS)) == layout.N_DRIVE


def test_labels_name_their_index():
    s, d = layout.STATE_LABELS, layout.DRIVE_LABELS
    assert s[layout.IX : layout.IYAW + 1] == (
        "x_m",
        "y_m",
        "z_m",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
    )
    assert s[layout.IVEL + 3] == "roll_rate_rad_s"
    assert s[layout.IH2] == "rubber_height1_m"
    assert s[layout.IPSUB + 3] == "sub_tank_abs_pressure4_pa"
    assert s[layout.ITWIST] == "twist_rad"
    assert s[layout.IDAMP + 1] == "damper_elongation2_m"
    assert s[layout.IFRAME + 2] == "frame2_bounce_m"
    assert s[layout.IFRAME_RATE + 1] == "frame1_roll_rate_rad_s"
    assert s[layout.IAIRIN] == "air_in1_kg"
    assert s[layout.IAIROUT + 3] == "air_out4_kg"
    assert d[layout.D_FORCE_Y] == "lateral_force_n"
    assert d[layout.D_MOMENT_X] == "roll_moment_nm"
    assert d[layout.D_SEAT_Z + 3] == "seat_vertical4_m"
    assert d[layout.D_SEAT_Y] == "seat_lateral1_m"
    assert d[layout.D_STOPPER_Y + 1] == "stopper_base_lateral2_m"
    assert d[layout.D_SEAT_X + 2] == "seat_longitudinal3_m"
    assert d[layout.D_MOMENT_Z] == "yaw_moment_nm"
    assert d[layout.D_FRAME_ACC_Y + 1] == "bogie_lateral_field2_m_s2"


def test_result_state_by_name_is_the_indexed_column(case8):
    assert case8.state_labels == layout.STATE_LABELS
    assert np.array_equal(case8.state("roll_rad"), case8.states[:, layout.IROLL])
    for k, name in enumerate(case8.state_labels):
        assert np.array_equal(case8.state(name), case8.states[:, k]), name
    with pytest.raises(KeyError, match="roll_deg"):
        case8.state("roll_deg")


def test_result_input_by_name_is_the_indexed_column(case8):
    assert case8.drive_labels == layout.DRIVE_LABELS
    assert np.array_equal(case8.drive_input("lateral_force_n"), case8.lateral_force)
    for k, name in enumerate(case8.drive_labels):
        assert np.array_equal(case8.drive_input(name), case8.drive[:, k]), name
    with pytest.raises(KeyError):
        case8.drive_input("force")


def test_channel_labels_are_the_timeseries_columns(case8):
    pytest.importorskip("pandas")
    labels = case8.channel_labels
    assert labels == tuple(case8.timeseries().columns)
    assert len(set(labels)) == len(labels)
    assert {"time_s", "lateral_force_n", "roll_deg", "dp1_pa"} <= set(labels)


def test_event_log_grows_without_dropping():
    events = np.zeros((4, 3))
    n = 0
    for k in range(10000):  # beyond 8192
        events, n = valve_logic._log_event(events, n, 0.5 * k, k % 4, (k % 3) - 1)
    assert n == 10000
    assert events.shape[0] >= n
    assert np.array_equal(events[:n, 0], 0.5 * np.arange(n))
    assert np.array_equal(events[:n, 1], np.arange(n) % 4)
    assert np.array_equal(events[:n, 2], (np.arange(n) % 3) - 1)


def _run_car(vehicle, rods_mm, events):
    """:func:`lvsim.simulate`'s call of the integrator, with the event buffer given."""
    scenario = lvsim.LateralLoadTest()
    options = lvsim.SolverOptions()
    par = car_parameters.pack_parameters(vehicle, np.asarray(rods_mm) * 1e-3)
    y = car_parameters.static_state(vehicle)
    pt, pd = scenario.drive_table(vehicle)
    out_times = np.array([0.0, scenario.duration])
    kernel_options = car_kernel_options(options, vehicle, record=True)
    return integrator.integrate_car(
        y,
        par,
        pt,
        pd,
        0.0,
        float(scenario.duration),
        out_times,
        np.full((2, layout.N_STATE), np.nan),
        np.zeros((2, 4), dtype=np.int8),
        np.array([float(options.first_step)]),
        np.zeros((4, 3), dtype=np.int64),
        np.full(4, np.inf),
        events,
        np.zeros(status.N_STATS, dtype=np.int64),
        np.empty((4096, 1 + layout.N_STATE + 4)),
        kernel_options,
    )


def test_integrator_event_buffer_grows(case8):
    """A run whose valve events overflow a one-row buffer keeps every one of them."""
    status, _, _, events, n_events, _, _ = _run_car(case8.vehicle, CASE8, np.zeros((1, 3)))
    assert status == 0
    assert n_events == case8.events.shape[0] > 1
    assert np.array_equal(events[:n_events], case8.events)
    openings = np.bincount(case8.events[case8.events[:, 2] != 0, 1].astype(int), minlength=4)
    assert np.array_equal(case8.valve_openings(), openings)


def test_spring_height_rates_are_the_derivative_of_the_heights():
    """dH_i/dt from the velocity states equals the central difference of H_i(t) (both vehicles)."""
    from lvsim.model.car.geometry import spring_height_rates

    for veh in (lvsim.Vehicle.default(), lvsim.Vehicle.seed()):
        res = lvsim.simulate(
            veh,
            lvsim.LateralLoadTest(duration=40.0),
            (4.9, 0, 0, 4.9),
            lvsim.SolverOptions(output_step=0.005),
        )
        h, t = res.spring_heights, res.time
        rates = spring_height_rates(res.states, res.parameters)
        fd = (h[2:] - h[:-2]) / (t[2:, None] - t[:-2, None])
        scale = np.max(np.abs(rates))
        assert scale > 1e-4  # the body moves: at least 0.1 mm/s
        assert np.max(np.abs(fd - rates[1:-1])) < 0.005 * scale  # observed 0.11 %, 0.012 %
