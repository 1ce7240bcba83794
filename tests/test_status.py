"""One set of status codes and named counters; the kernel's settings as one record.

- every status code is unique and has a message for the car and for the corners;
  the right-hand sides' flags are codes of that set;
- the counters' names are the keys of ``Result.stats`` and ``CornerResult.stats``;
- one run through each entry point of the integrator (car and corners) with a
  :class:`KernelOptions` built in Python gives what ``simulate`` and
  ``CornerModel.advance`` (which builds its record in compiled code) give.
"""

import numpy as np
import pytest

import lvsim
from lvsim.model import status
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.corners.corner_model import CornerModel, simulate_corners
from lvsim.model.corners.rhs import N_CSTATE, N_DYN4, N_STATE4, Q_H1REF, Q_P0
from lvsim.model.integrator import solve as integrator
from lvsim.scenarios.simulation import car_kernel_options

CASE8 = (4.9, 0.0, 0.0, 4.9)


def test_status_codes_unique_each_with_a_message():
    codes = {n: v for n, v in vars(status).items() if n == "OK" or n.startswith("FAIL_")}
    assert len(codes) >= 7
    assert len(set(codes.values())) == len(codes)  # unique
    assert set(status.STATUS_MESSAGES) == set(codes.values())
    assert set(status.CORNER_STATUS_MESSAGES) == set(codes.values())
    for messages in (status.STATUS_MESSAGES, status.CORNER_STATUS_MESSAGES):
        assert all(isinstance(m, str) and m for m in messages.values())
    # the corners tell a collapsed column as the height input's doing
    assert "height input is too small" in status.CORNER_STATUS_MESSAGES[status.FAIL_COLUMN]


def test_rhs_flags_are_status_codes():
    flags = {name: value for name, value in vars(status).items() if name.startswith("RHS_")}
    assert flags["RHS_OK"] == status.OK
    assert len(set(flags.values())) == len(flags)
    assert all(value in status.STATUS_MESSAGES for value in flags.values())


def test_counters_named_once():
    counters = {n: v for n, v in vars(status).items() if n.startswith("STAT_")}
    del counters["STAT_NAMES"]
    assert sorted(counters.values()) == list(range(status.N_STATS))
    assert len(status.STAT_NAMES) == len(set(status.STAT_NAMES)) == status.N_STATS


@pytest.fixture(scope="module")
def short_run():
    """Default vehicle, Table 3 case 8, a 20 s lateral load test: scenario and Result."""
    scenario = lvsim.LateralLoadTest(duration=20.0)
    return scenario, lvsim.simulate(lvsim.Vehicle.default(), scenario, rods_mm=CASE8)


def test_car_entry_point_counters_are_result_stats(short_run):
    scenario, result = short_run
    vehicle = result.vehicle
    options = lvsim.SolverOptions()
    par = car_parameters.pack_parameters(vehicle, np.asarray(CASE8) * 1e-3)
    y = car_parameters.static_state(vehicle)
    pt, pd = scenario.drive_table(vehicle)
    stats = np.zeros(status.N_STATS, dtype=np.int64)
    kernel_options = car_kernel_options(options, vehicle, record=False)
    code, t_reached, n_out, _, n_events, _, n_sol = integrator.integrate(
        integrator.CAR,
        y,
        par,
        pt,
        pd,
        0.0,
        scenario.duration,
        np.array([scenario.duration]),
        np.zeros((1, layout.N_STATE)),
        np.zeros((1, 4), dtype=np.int8),
        np.array([float(options.first_step)]),
        np.zeros((4, 3), dtype=np.int64),
        np.full(4, np.inf),
        np.zeros((16, 3)),
        stats,
        np.empty((0, 1 + layout.N_STATE + 4)),
        kernel_options,
    )
    assert code == status.OK and t_reached == scenario.duration and n_out == 1
    assert n_sol == 0  # record off
    assert n_events == result.events.shape[0]
    assert list(result.stats) == [status.STAT_NAMES[i] for i in status.CAR_STATS]
    assert result.stats == {status.STAT_NAMES[i]: int(stats[i]) for i in status.CAR_STATS}
    assert stats[status.STAT_SWITCHES] == n_events
    assert np.array_equal(y, result.states[-1])


def test_corner_entry_point_matches_an_advance():
    model = CornerModel(rods_mm=CASE8)
    heights = model.reference_heights_m + np.array([0.02, -0.02, 0.0, 0.01])
    model.start(0.0, heights)
    y = np.empty(N_STATE4)
    for i in range(4):
        for r in range(N_CSTATE):
            y[4 * r + i] = model._y[i, r]
    logic = model._disc.copy()
    pending = model._pending.copy()
    dt = 3.0
    model.advance(dt, heights, np.zeros(4))
    atol = np.empty(N_DYN4)
    atol[0:4] = model.rtol * 1e-2
    atol[4:8] = model.rtol * model.par[:, Q_H1REF]
    atol[8:12] = model.rtol * model.par[:, Q_P0]
    kernel_options = integrator.KernelOptions(
        rtol=model.rtol,
        atol=atol,
        h_max=model.max_step,
        event_tol=model.event_tol,
        max_steps=model.max_steps,
        valves_enabled=True,
        jac_every=1,
        use_structure=False,
        record=False,
    )
    stats = np.zeros(status.N_STATS, dtype=np.int64)
    code, t_reached, _, _, _, _, _ = integrator.integrate(
        integrator.CORNERS,
        y,
        model.par.reshape(-1),
        np.array([0.0, dt]),
        np.concatenate([heights, np.zeros(4), heights, np.zeros(4)]).reshape(2, 8),
        0.0,
        dt,
        np.empty(0),
        np.empty((0, N_STATE4)),
        np.empty((0, 4), dtype=np.int8),
        np.array([1e-3]),
        logic,
        pending,
        np.zeros((0, 3)),
        stats,
        np.empty((0, 1 + N_STATE4 + 4)),
        kernel_options,
    )
    assert code == status.OK and t_reached == dt
    assert np.array_equal(y.reshape(N_CSTATE, 4).T, model._y)
    assert np.array_equal(logic, model._disc)
    assert list(model.stats) == [stats[i] for i in status.CORNER_STATS]
    assert stats[status.STAT_SWITCHES] > 0  # the levers started outside their dead zone


def test_corner_result_stats_keys():
    t = np.linspace(0.0, 1.0, 3)
    heights = np.tile(CornerModel().reference_heights_m, (3, 1))
    out = simulate_corners(t, heights)
    assert list(out.stats) == [status.STAT_NAMES[i] for i in status.CORNER_STATS]


def test_unknown_model_kind():
    with pytest.raises(ValueError, match="model kind"):
        integrator.integrate(2)
