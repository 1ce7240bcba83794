"""Wheel loads: weight balance in every state, moment balance, symmetry, the diagonal
two-point support of the paper, the bogie's own twist stiffness."""

import numpy as np
import pytest

import lvsim
from lvsim import LateralLoadTest, solver
from lvsim import wheel_loads as wl
from lvsim.track import CurvePassage, Track, TwistTest


@pytest.fixture(scope="module")
def diagonal_run(vehicle):
    """The stationary test with rods 1 and 4 longer (MODEL.md section 9, case 8)."""
    return lvsim.simulate(vehicle, LateralLoadTest(), (4.9, 0.0, 0.0, 4.9))


def _vertical_inertia(res):
    """m z'' of the car body at every sample, from the model's own right-hand side [N]."""
    out = np.empty(res.time.size)
    dydt = np.empty(solver.N_STATE)
    work = np.empty(6)
    for k in range(res.time.size):
        solver.rhs(
            res.time[k],
            np.ascontiguousarray(res.states[k]),
            res.parameters,
            res.valve_states[k].astype(np.int64),
            np.ascontiguousarray(res.drive[k]),
            dydt,
            work,
        )
        out[k] = dydt[solver.IVEL + 2]
    return res.vehicle.car_body.mass * out


def test_wheel_loads_sum_to_the_total_weight_in_every_state(vehicle, diagonal_run):
    weight = wl.total_weight(vehicle)
    track = Track(radius=400.0, cant=0.105, transition=60.0, curve_length=60.0, straight=20.0)
    runs = [
        diagonal_run,
        lvsim.simulate(vehicle, CurvePassage(track, 90 / 3.6, settle=10.0), (4.9, 0, 0, 4.9)),
        lvsim.simulate(vehicle, TwistTest(hold=20.0), (0, 0, 0, 0)),
    ]
    for res in runs:
        total = res.wheel_loads.sum(axis=1)
        # The wheels carry the weight plus the car body's vertical inertia force m z''
        # (the quasi-static bogie passes on whatever the air springs push). 1e-9: the
        # issue's bound; both sides are sums of a few 1e5 N terms, exact to ~1e-15.
        residual = total - _vertical_inertia(res) - weight
        assert np.max(np.abs(residual)) < 1e-9 * weight
        # and the inertia term is real but small: the car is nearly quasi-static
        assert np.max(np.abs(total - weight)) < 5e-3 * weight
    # at rest the sum is the weight itself (the start is the exact static equilibrium)
    assert diagonal_run.wheel_loads[0].sum() == pytest.approx(weight, rel=1e-12)


def test_static_wheel_loads_are_equal_shares(vehicle):
    q = wl.static_wheel_loads(vehicle)
    # a centred CG on a symmetric car: each wheel carries one eighth (round-off only)
    assert np.allclose(q, wl.total_weight(vehicle) / 8, rtol=1e-12)


def _random_forces(rng, n):
    f = np.empty((n, 2, 6))
    f[..., 0:2] = 5.3e4 + 1e4 * rng.standard_normal((n, 2, 2))  # seat loads [N]
    f[..., 2] = 2e4 * rng.standard_normal((n, 2))  # lateral [N]
    f[..., 3] = 2e4 * rng.standard_normal((n, 2))  # depth x lateral [N m]
    f[..., 4] = 1e4 * rng.standard_normal((n, 2))  # anti-roll bar [N m]
    f[..., 5] = 3e3 * rng.standard_normal((n, 2))  # longitudinal [N]
    return f


def test_each_bogie_balances_its_loads(vehicle):
    """Vertical force and roll moment about the rail level of every bogie balance."""
    rng = np.random.default_rng(5)
    f = _random_forces(rng, 50)
    acc = rng.standard_normal((50, 2))
    roll = 1e-2 * rng.standard_normal((50, 4))
    q = wl.wheel_loads(vehicle, f, lateral_acceleration=acc, wheelset_roll=roll)
    bg, cb = vehicle.bogie, vehicle.car_body
    g = vehicle.gravity
    h_c = wl.body_cg_height_above_rail(vehicle)
    s = bg.wheel_contact_spacing
    for k in range(2):
        qk = q[:, 4 * k : 4 * k + 4]
        fk = f[:, k]
        vertical = fk[:, 0] + fk[:, 1] + (bg.frame_mass + 2 * bg.wheelset_mass) * g
        # roll moment of the wheel loads about the bogie's rail-level centre line ...
        m_wheels = 0.5 * s * (qk[:, 0] - qk[:, 1] + qk[:, 2] - qk[:, 3])
        # ... balances the seat loads, the lateral loads at their heights, the bar, and
        # the lateral field on the frame and wheelset masses
        m_loads = (
            cb.spring_half_spacing * (fk[:, 0] - fk[:, 1])
            + h_c * fk[:, 2]
            - fk[:, 3]
            - fk[:, 4]
            + (bg.frame_mass * bg.frame_cg_height + 2 * bg.wheelset_mass * bg.axle_height)
            * acc[:, k]
        )
        # 1e-9 of the loads: plain algebra, round-off only
        assert np.allclose(qk.sum(axis=1), vertical, rtol=1e-12)
        assert np.max(np.abs(m_wheels - m_loads)) < 1e-9 * np.max(np.abs(vertical))


def test_wheelbase_twist_loads_the_raised_diagonal(vehicle):
    """A rigid bogie frame on four equal springs: the twist alone sets the diagonal."""
    bg = vehicle.bogie
    twist = 3e-3  # wheelset roll difference [rad]
    roll = np.array([twist, 0.0, 0.0, 0.0])  # front wheelset of bogie 1 rolled (left up)
    q = wl.wheel_loads(vehicle, np.zeros((2, 6)), wheelset_roll=roll)
    q_flat = wl.wheel_loads(vehicle, np.zeros((2, 6)))
    dq = q - q_flat
    # P changes by +-k_p d, d = b_p twist / 2; the wheelset turns it into
    # Q_L - Q_R = 2 b_p (P_L - P_R) / s, split evenly on the two wheels
    d = bg.primary_half_spacing * twist / 2
    expected = 2 * bg.primary_half_spacing * bg.primary_stiffness * d / bg.wheel_contact_spacing
    assert dq[:4] == pytest.approx([expected, -expected, -expected, expected], rel=1e-12)
    assert np.all(dq[4:] == 0.0)


def test_mirror_symmetry_of_the_bogie_model(vehicle):
    rng = np.random.default_rng(11)
    f = _random_forces(rng, 20)
    acc = rng.standard_normal((20, 2))
    roll = 1e-2 * rng.standard_normal((20, 4))
    bogie_roll = 1e-2 * rng.standard_normal((20, 2))
    mirrored = f.copy()
    mirrored[..., 0], mirrored[..., 1] = f[..., 1], f[..., 0]
    mirrored[..., 2:5] *= -1.0  # lateral forces and roll moments change sign
    q = wl.wheel_loads(vehicle, f, acc, bogie_roll, roll)
    qm = wl.wheel_loads(vehicle, mirrored, -acc, -bogie_roll, -roll)
    swap = [1, 0, 3, 2, 5, 4, 7, 6]
    # exact up to round-off
    assert np.allclose(qm[:, swap], q, rtol=1e-12, atol=1e-9)


def test_mirror_symmetry_of_simulated_wheel_loads(vehicle):
    rods = (4.9, 0.0, 1.0, 3.0)
    mirrored = (rods[1], rods[0], rods[3], rods[2])
    a = lvsim.simulate(vehicle, LateralLoadTest(peak_force=20e3), rods)
    b = lvsim.simulate(vehicle, LateralLoadTest(peak_force=-20e3), mirrored)
    swap = [1, 0, 3, 2, 5, 4, 7, 6]
    # 20 N: the mirrored runs agree to ~50 Pa in pressure (tests/test_model.py), i.e. ~10 N
    # of spring force, which reaches a wheel about 1:1
    assert np.max(np.abs(a.wheel_loads - b.wheel_loads[:, swap])) < 20.0
    assert np.allclose(a.wheel_imbalance, -b.wheel_imbalance, atol=5e-4)


def test_diagonal_rods_give_opposite_imbalance_on_the_two_bogies(vehicle, diagonal_run):
    """The paper's diagonal two-point support, seen at the wheels (seed section 4)."""
    res = diagonal_run
    summary = res.summary()
    start = np.array(summary["wheel_imbalance_start"])
    end = np.array(summary["wheel_imbalance_end"])
    assert np.all(start == 0.0)  # all springs carry m g / 4 before the force
    # bogie 1 unloads its left wheels, bogie 2 its right wheels
    assert np.all(end[:2] < -0.05) and np.all(end[2:] > 0.05)
    # the same size on both bogies: an internal, self-balanced roll moment (within 10 %:
    # the two bogies' variations differ by 5 % in the seed-like case 8)
    assert abs(end[:2].mean() + end[2:].mean()) < 0.1 * abs(end[:2].mean())
    # quantitatively: with the lateral forces gone, each axle takes half the bogie's roll
    # moment b A0 dP, so (Q_L - Q_R) changes by b A0 var / s
    b = vehicle.car_body.spring_half_spacing
    area = vehicle.air_spring.effective_area
    s = vehicle.bogie.wheel_contact_spacing
    q0 = res.wheel_loads[0]
    q1 = res.wheel_loads_end()
    var = res.variation()
    for axle in range(4):
        change = (q1[2 * axle] - q1[2 * axle + 1]) - (q0[2 * axle] - q0[2 * axle + 1])
        # 0.1 %: the small shear and stopper forces left at the end (a few N)
        assert change == pytest.approx(b * area * var[axle // 2] / s, rel=1e-3)


def test_summary_and_time_series_carry_the_wheel_loads(diagonal_run):
    s = diagonal_run.summary()
    assert len(s["wheel_load_n"]["start"]) == 8 and len(s["wheel_load_n"]["end"]) == 8
    assert len(s["wheel_imbalance_end"]) == 4
    assert len(s["max_unloading"]) == 2
    checks = s["wheel_load_checks"]
    assert checks["imbalance_limit"] == 0.10 and checks["unloading_limit"] == 0.6
    table = diagonal_run.timeseries()
    for label in wl.WHEEL_LABELS:
        assert f"wheel_load_{label}_n" in table
    assert "wheel_imbalance_axle4" in table and "unloading_bogie2" in table
    # limits are checked against the vehicle's configurable values
    assert checks["imbalance_end_ok"] == bool(
        np.all(np.abs(s["wheel_imbalance_end"]) <= checks["imbalance_limit"])
    )
