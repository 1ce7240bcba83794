"""The summary's fast paths against the straightforward formulas, on real results.

``window_mean`` slices its window instead of masking every sample, the summary's dP
comes from the rows of its windows only (``window_rows``), the valve events are
looped over as Python floats, the series functions take borrowed row views: each is
compared here with the plain formula it replaced or an independent account of it.
"""

import dataclasses

import numpy as np
import pytest

import lvsim
from lvsim.analysis import _interp_rows, window_mean, window_rows
from lvsim.model.car import geometry
from lvsim.model.car import rhs as car
from lvsim.model.car import wheel_loads as wl
from lvsim.model.car.layout import IH2
from lvsim.model.car.parameters import P_DEFLATED, P_OPTIONS
from lvsim.scenarios.lateral_test import ForcePattern
from lvsim.scenarios.twist_test import TwistTest


def _interp_reference(tq, t, v):
    """The edge interpolation (unchanged by the fast path: the module's own)."""
    return _interp_rows(tq, t, v, int(np.searchsorted(t, tq, side="right")))


def _window_mean_reference(t, v, t_start, t_stop):
    """The trapezoid rule on the samples inside the window and its interpolated edges."""
    a = max(float(t_start), float(t[0]))
    b = min(float(t_stop), float(t[-1]))
    if b - a <= 1e-12:
        return _interp_reference(a, t, v)
    inside = (t > a) & (t < b)
    tw = np.concatenate([[a], t[inside], [b]])
    vw = np.concatenate(
        [_interp_reference(a, t, v)[None], v[inside], _interp_reference(b, t, v)[None]]
    )
    return np.trapezoid(vw, tw, axis=0) / (b - a)


def _open_time_of_the_samples(result):
    """Time each valve was open [s] (4,) from the recorded valve states, not the events:
    a sample holds the state over the interval that ends at it (the integrator ends a step
    at every switch), so the open time is the sum of those intervals."""
    dt = np.diff(result.time)
    return np.array([np.sum(dt * (result.valve_states[1:, i] != 0)) for i in range(4)])


def _fresh(res):
    """A copy of a result with nothing computed yet (no cached channel)."""
    return dataclasses.replace(res)


@pytest.fixture(scope="module")
def runs():
    """Runs whose summaries take every path: frames on their primary and fixed, a
    deflated twist test, a force pattern with a single peak point."""
    triangle = ForcePattern((0.0, 10.0, 20.0, 30.0), (0.0, 0.0, 20e3, 0.0))
    return [
        lvsim.simulate(lvsim.Vehicle.builtin("default"), lvsim.LateralLoadTest(), (4.9, 0, 0, 4.9)),
        lvsim.simulate(
            lvsim.Vehicle.builtin("seed"), lvsim.LateralLoadTest(duration=60.0), (0, 3, -2, 1)
        ),
        lvsim.simulate(
            lvsim.Vehicle.builtin("default"),
            lvsim.LateralLoadTest(pattern=triangle, duration=50.0),
            (0, 3, -2, 1),
        ),
        lvsim.simulate(
            lvsim.Vehicle.builtin("default"), TwistTest(deflated=True, hold=20.0), (4.9, 0, 0, 4.9)
        ),
    ]


def _windows(t):
    """Windows of every kind: inside, at sample times, beyond the ends, of zero length."""
    rng = np.random.default_rng(11)
    t0, t1 = float(t[0]), float(t[-1])
    k = t.size // 3
    out = [
        (t1 - 10.0, t1),
        (t0, t1),
        (t0 - 5.0, t0 + 3.0),
        (t1 - 2.0, t1 + 4.0),
        (float(t[k]), float(t[k + 7])),  # edges on samples
        (float(t[k]), float(t[k])),  # zero length on a sample
        (0.5 * float(t[k] + t[k + 1]),) * 2,  # zero length between samples
        (float(t[k]) + 1e-13, float(t[k])),  # inverted within the zero-length tolerance
    ]
    for _ in range(20):
        a, b = np.sort(rng.uniform(t0, t1, 2))
        out.append((float(a), float(b)))
    return out


def test_window_mean_is_the_trapezoid_rule_on_the_window(runs):
    for res in runs:
        s = res.on_solution
        t = s.time
        for values in (s.pressure_differences, s.wheel_loads, s.states[:, 3]):
            for a, b in _windows(t):
                got = window_mean(t, values, a, b)
                assert np.array_equal(got, _window_mean_reference(t, values, a, b)), (a, b)


def test_window_mean_with_repeated_sample_times():
    t = np.array([0.0, 1.0, 1.0, 2.0, 3.0, 3.0, 3.0, 4.0, 4.0])
    v = np.column_stack([np.arange(t.size) ** 1.5, np.cos(np.arange(t.size))])
    for a, b in ((0.0, 4.0), (1.0, 3.0), (1.0, 1.0), (3.0, 3.0), (0.5, 3.5), (3.0, 5.0)):
        assert np.array_equal(window_mean(t, v, a, b), _window_mean_reference(t, v, a, b))
        rows = window_rows(t, a, b)
        assert np.array_equal(window_mean(t[rows], v[rows], a, b), window_mean(t, v, a, b))


def test_the_window_rows_hold_all_that_window_mean_and_interp_read(runs):
    for res in runs:
        s = res.on_solution
        t, values = s.time, s.wheel_loads
        for a, b in _windows(t):
            rows = window_rows(t, a, b)
            assert 0 <= rows.start < rows.stop <= t.size
            whole = window_mean(t, values, a, b)
            assert np.array_equal(window_mean(t[rows], values[rows], a, b), whole), (a, b)
            at = window_rows(t, a, a)
            for c in range(values.shape[1]):
                assert np.interp(a, t[at], values[at, c]) == np.interp(a, t, values[:, c])
    with pytest.raises(ValueError, match="no samples"):
        t = runs[0].on_solution.time
        rows = window_rows(t, t[-1] + 5.0, t[-1] + 6.0)
        window_mean(t[rows], runs[0].on_solution.wheel_loads[rows], t[-1] + 5.0, t[-1] + 6.0)


def test_dp_from_the_window_rows_is_the_series_dp(runs):
    for res in runs:
        lazy, full = _fresh(res), _fresh(res)
        full.on_solution.pressure_differences  # noqa: B018 (the whole series first)
        for w in (None, 0.5, 3.0):
            assert np.array_equal(lazy.dp_start(), full.dp_start())
            assert np.array_equal(lazy.dp_end(w), full.dp_end(w))
            assert np.array_equal(lazy.dp_peak(w), full.dp_peak(w))
        s = _fresh(res).on_solution
        series = s.pressure_differences
        for rows in (slice(0, 1), slice(5, 40), slice(s.time.size - 3, s.time.size)):
            assert np.array_equal(
                _fresh(res).on_solution._pressure_differences_at(rows), series[rows]
            )
            assert np.array_equal(s._pressure_differences_at(rows), series[rows])
        # with the corners at hand but not the pressures
        s = _fresh(res).on_solution
        s.air_column_heights  # noqa: B018
        assert np.array_equal(s._pressure_differences_at(slice(3, 9)), series[3:9])


def test_dp_at_a_single_peak_point_is_the_interpolated_series(runs):
    s = runs[2].on_solution  # the triangle: a hold of zero length at 20 s
    start, stop = s.scenario.force_pattern.peak_hold(end=float(s.time[-1]))
    assert stop - start < 1e-9
    want = [np.interp(stop, s.time, s.pressure_differences[:, b]) for b in range(2)]
    assert np.array_equal(_fresh(runs[2]).dp_peak(), want)


def test_valve_open_time_on_hand_made_events(runs):
    events = np.array(
        [
            [1.0, 0, 1],
            [2.0, 0, 0],  # valve 1 open 1 s
            [3.0, 1, -1],
            [3.5, 1, 1],  # exhaust -> inlet: still open, not a new opening time
            [4.0, 1, 0],  # valve 2 open 1 s, two openings
            [5.0, 2, 0],  # closing a closed valve: nothing
            [6.0, 3, 1],  # valve 4 open to the end
            [7.5, 0, -1],
            [9.25, 0, 0],  # valve 1 again, 1.75 s
        ]
    )
    res = dataclasses.replace(runs[0].on_solution, events=events)
    t_end = float(res.time[-1])
    assert res.valve_open_time().tolist() == [2.75, 1.0, 0.0, t_end - 6.0]
    assert res.valve_openings().tolist() == [2, 2, 0, 1]
    empty = dataclasses.replace(res, events=np.empty((0, 3)))
    assert empty.valve_open_time().tolist() == [0.0] * 4
    assert empty.valve_openings().tolist() == [0] * 4
    for run in runs:
        s = run.on_solution
        # a sum of step lengths against differences of event times: rounding only
        # (about 1e-13 s over a few thousand steps of a 200 s run)
        np.testing.assert_allclose(
            s.valve_open_time(), _open_time_of_the_samples(s), rtol=0, atol=1e-9
        )
        counts = [int(np.sum((s.events[:, 1] == i) & (s.events[:, 2] != 0))) for i in range(4)]
        assert s.valve_openings().tolist() == counts


def test_max_unloading_is_the_largest_of_each_bogies_wheels(runs):
    for res in runs:
        s = res.on_solution
        q = s.wheel_loads
        du = wl.unloading(q, q[0])
        assert np.array_equal(wl.max_unloading(q, q[0]), du.reshape(-1, 2, 4).max(axis=-1))
        assert np.array_equal(wl.max_unloading(q[7], q[0]), du[7].reshape(2, 4).max(axis=-1))
        assert res.summary()["max_unloading"] == s.wheel_unloading.max(axis=0).tolist()
        # the compiled series path and the broadcast one agree, NaN propagated as np.maximum
        q_nan = q.copy()
        q_nan[3, 1] = np.nan  # bogie 1
        q_nan[5, 6] = np.nan  # bogie 2
        series = wl.max_unloading(q_nan, q[0])
        broadcast = wl.max_unloading(q_nan[:, None, :], q[0])[:, 0, :]
        assert np.array_equal(series, broadcast, equal_nan=True)
        assert np.isnan(series[3, 0]) and np.isnan(series[5, 1])
        assert np.isfinite(series[3, 1]) and np.isfinite(series[5, 0])


def test_the_series_functions_are_the_laws_row_by_row(runs):
    for res in runs:
        s = res.on_solution
        par = s.parameters
        deflated = par[P_OPTIONS] != 0.0 and par[P_DEFLATED] != 0.0
        loads = car.frame_loads_series(s.states, par, s.drive)
        corners = car.corner_series(s.states, par, s.drive)
        row = np.empty((2, 7))
        for k in range(0, s.time.size, 37):
            y, d = s.states[k].copy(), s.drive[k].copy()
            car.frame_loads(y, par, d, row)
            assert np.array_equal(loads[k], row), k
            for i in range(4):
                height = geometry.spring_height(y, par, d, i)
                h1 = height - y[IH2 + i]
                want = [
                    geometry.corner_height_change(y, par, i),
                    height,
                    h1,
                    car.spring_force(y, par, i, h1, deflated),
                ]
                assert corners[k, i].tolist() == want, (k, i)
