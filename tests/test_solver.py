"""The integrator's linear algebra: the structured (Schur) stage solve equals the dense LU."""

import numpy as np
import pytest

import lvsim
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car
from lvsim.model.integrator import linalg, rodas5p

from .car_support import rhs_central_column


def _jacobian(vehicle, valve, y):
    par = car_parameters.pack_parameters(vehicle, [0.0049, 0.0, 0.0, 0.0049])
    drive = np.zeros(layout.N_DRIVE)
    drive[layout.D_FORCE_Y] = 2e4
    work = np.empty(layout.N_WORK)
    f0 = np.empty(layout.N_STATE)
    fp = np.empty(layout.N_STATE)
    car.rhs(0.0, y, par, valve, drive, f0, work)
    jac = np.zeros((layout.N_STATE, layout.N_DYN))
    for j in range(layout.N_DYN):
        yy = y.copy()
        d = 1.49e-8 * max(abs(y[j]), 1e-2)
        yy[j] += d
        car.rhs(0.0, yy, par, valve, drive, fp, work)
        jac[:, j] = (fp - f0) / d
    return jac


@pytest.mark.parametrize("name", ["default", "seed"])
@pytest.mark.parametrize("hg", [1e-4, 1e-2, 0.9])
@pytest.mark.parametrize("dense", [False, True])
def test_reduced_solve_equals_dense_lu(name, hg, dense):
    """Both forms of the reduced solve (Schur complement on the corner blocks, and the
    dense inverse it falls back to when corners couple) equal the dense LU."""
    vehicle = lvsim.Vehicle.builtin(name)
    if dense:  # a differential pressure valve couples the two corners of a bogie
        vehicle = vehicle.with_values(
            {
                "differential_pressure_valve.flow_area": 2e-5,
                "differential_pressure_valve.opening_pressure": 1e3,
            }
        )
    y = car_parameters.static_state(vehicle)
    y[layout.IY], y[layout.IROLL], y[layout.IZ] = 0.02, -0.01, 0.002  # a displaced body
    y[layout.IPSUB] += 300.0  # sub tank 1 out of balance
    y[layout.IH01 + 1] *= 1.01  # spring 2 stiffer than spring 1 (the valve above flows)
    valve = np.array([1, 0, -1, 0])
    jac = _jacobian(vehicle, valve, y)
    par = car_parameters.pack_parameters(vehicle, [0.0049, 0.0, 0.0, 0.0049])
    frozen = linalg.frozen_states(par)
    jac[:, frozen] = 0.0  # the integrator never fills a frozen state's column
    n, ns = layout.N_DYN, layout.N_STATE
    red = np.zeros(n, dtype=np.int64)
    vpos = np.zeros(n, dtype=np.int64)
    pos = np.zeros(linalg.N_POS, dtype=np.int64)
    m, n_p = linalg.reduced_layout(frozen, red, vpos, pos)
    # positions eliminated: 24 unknowns for the car as built, 18 for the seed's
    assert (m, n_p) == ((24, 10) if name == "default" else (18, 6))
    assert linalg.has_structure(jac, pos, n_p)
    cblk = np.zeros(5, dtype=np.int64)
    m_a = linalg.corner_blocks(red, m, cblk)
    # the mechanics: 6 body and 4 frame velocities, 2 dampers (default); 6 body velocities (seed)
    assert m_a == (12 if name == "default" else 6)
    assert np.all(np.diff(cblk) == 3)  # h2, h01, P_sub of each corner
    mat = np.empty((n, n))
    piv = np.zeros(n, dtype=np.int64)
    jrp = np.empty((n, linalg.N_POS))
    tmp = np.empty((n, n))
    mode = linalg.factor_reduced(jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, m_a, cblk, tmp)
    assert mode == (linalg.INVERSE_DENSE if dense else linalg.INVERSE_BLOCKS)
    dense = np.eye(n) / hg - jac[:n, :n]
    dpiv = np.zeros(n, dtype=np.int64)
    assert linalg.lu_factor(dense, dpiv, n)
    rng = np.random.default_rng(1)
    for _ in range(3):
        rhs_v = rng.normal(size=ns)
        rhs_v[:n][frozen] = 0.0  # a frozen state's rate is zero
        u_r = np.empty(ns)
        u_d = np.empty(ns)
        qrows = np.zeros(ns, dtype=np.int64)
        n_q = linalg.quadrature_rows(jac, n, ns, qrows)
        # only the exhaust tally of valve 3 depends on the state: the inlet of valve 1 is
        # choked (main tank to spring below the critical ratio), the other valves closed
        assert qrows[:n_q].tolist() == [layout.IAIROUT + 2]
        linalg.solve_reduced(
            jac,
            hg,
            red,
            vpos,
            m,
            pos,
            n_p,
            mat,
            piv,
            jrp,
            rhs_v,
            u_r,
            np.empty(2 * n),
            n,
            ns,
            qrows,
            n_q,
            mode,
            m_a,
            cblk,
        )
        all_rows = np.arange(n, ns)  # every quadrature row substituted: the skipped ones are zero
        rodas5p.solve_stage(dense, dpiv, jac, hg, rhs_v, u_d, n, ns, all_rows, ns - n)
        # both solve the same system; 1e-9: round-off of two factorisations
        assert np.allclose(u_r, u_d, rtol=1e-9, atol=1e-9 * np.max(np.abs(u_d)))
        # and it is the solution: (I/hg - J) u = r on the dynamic block
        residual = u_d[:n] / hg - jac[:n, :n] @ u_d[:n] - rhs_v[:n]
        # 1e-8: round-off of the LU times the stage matrix's condition (entries up to 1e6)
        assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(rhs_v))
        residual = u_r[:n] / hg - jac[:n, :n] @ u_r[:n] - rhs_v[:n]
        # 1e-6: the reduced solve multiplies by an explicit inverse, as accurate in u as the
        # LU (above) but not backward stable: its residual is u's round-off times the
        # entries of J (up to 1e6); measured 5e-8 of the right side at hg = 0.9
        assert np.max(np.abs(residual)) < 1e-6 * np.max(np.abs(rhs_v))


def test_structure_check_rejects_a_position_row_that_is_not_kinematics(vehicle):
    y = car_parameters.static_state(vehicle)
    jac = _jacobian(vehicle, np.zeros(4, dtype=np.int64), y)
    par = car_parameters.pack_parameters(vehicle, [0.0049, 0.0, 0.0, 0.0049])
    frozen = linalg.frozen_states(par)
    pos = np.zeros(linalg.N_POS, dtype=np.int64)
    _, n_p = linalg.reduced_layout(
        frozen, np.zeros(layout.N_DYN, dtype=np.int64), np.zeros(layout.N_DYN, dtype=np.int64), pos
    )
    assert linalg.has_structure(jac, pos, n_p)
    jac[layout.IZ, layout.IH2] = 1.0  # a body position rate depending on a rubber height
    assert not linalg.has_structure(jac, pos, n_p)


def test_dense_and_structured_runs_agree(vehicle, default_case8):
    a = default_case8
    b = lvsim.simulate(
        vehicle,
        lvsim.LateralLoadTest(),
        (4.9, 0, 0, 4.9),
        lvsim.SolverOptions(structured_solve=False),
    )
    # same method, different rounding: within the integration tolerance of the run
    assert np.allclose(a.variation(), b.variation(), rtol=1e-3)


@pytest.mark.parametrize("name", ["default", "seed"])
def test_exact_rate_columns_equal_finite_differences(name):
    """The velocity columns the integrator fills without the rhs equal central differences."""
    vehicle = lvsim.Vehicle.builtin(name)
    vehicle = vehicle.with_values({"body_torsion.torsional_stiffness": 2e7})  # twist on too
    par = car_parameters.pack_parameters(vehicle, [0.0049, 0.0, 0.0, 0.0049])
    y = car_parameters.static_state(vehicle)
    y[layout.IY], y[layout.IROLL], y[layout.IX] = 0.02, -0.01, 1e-3  # a displaced body
    y[layout.IVEL : layout.IVEL + 6] = [0.01, -0.02, 0.003, 0.01, -0.002, 0.004]
    drive = np.zeros(layout.N_DRIVE)
    valve = np.array([1, 0, 0, -1])
    frozen = linalg.frozen_states(par)
    jac = np.full((layout.N_STATE, layout.N_DYN), np.nan)
    car.rate_columns(par, jac, frozen)
    checked = 0
    for j in range(layout.N_DYN):
        if not car.is_rate_state(j):
            continue
        if frozen[j]:
            assert np.all(jac[:, j] == 0.0)
            continue
        column = rhs_central_column(y, j, 1e-6, par, valve, drive)
        # 1e-7 of the largest entry: the rhs is linear in the velocities, so central
        # differences are exact up to round-off of rates of ~1e2 over d = 1e-6
        assert np.allclose(jac[:, j], column, rtol=0, atol=1e-7 * max(1.0, np.abs(column).max()))
        checked += 1
    assert checked == (11 if name == "default" else 7)  # 6 body, twist, 4 frame rates


def test_rodas5p_is_stiffly_accurate_as_the_kernel_assumes():
    """The kernel takes the solution as the last stage's point plus its increment and the
    error as that increment alone: the tableau's solution weights must be the last row of
    A with 1 for the last stage, the error weights the last stage's unit vector, and the
    last stage's point must sit at the end of the step (c_8 = 1)."""
    last = rodas5p.N_STAGES - 1
    assert np.array_equal(rodas5p.SOLUTION_M[:last], rodas5p.STAGE_A[last, :last])
    assert rodas5p.SOLUTION_M[last] == 1.0
    unit = np.zeros(rodas5p.N_STAGES)
    unit[last] = 1.0
    assert np.array_equal(rodas5p.ERROR_E, unit)
    assert rodas5p.STAGE_TIME[last] == 1.0


def test_lever_angle_bounds_hold_every_angle_along_a_step():
    """The kernel skips the crossing search of a lever whose bounds lie on one side of
    the dead zone: the angle at 2001 points of a step (the dense polynomial the search
    evaluates) must lie within them, for random coefficients of every size, and the
    bounds must be tight enough to skip a quiet step."""
    from lvsim.model.integrator.models import CAR, lever_angle_at, lever_angle_bounds

    vehicle = lvsim.Vehicle.builtin("default")
    par = car_parameters.pack_parameters(vehicle, [0.0049, 0.0, 0.0, 0.0049])
    rng = np.random.default_rng(7)
    thetas = np.linspace(0.0, 1.0, 2001)
    pt = np.array([0.0, 1.0])  # inputs of the right types (the car's branch reads none)
    pd = np.zeros((2, layout.N_DRIVE))
    drv = np.zeros(layout.N_DRIVE)
    for trial in range(300):
        lc = np.zeros((4, 7))
        lc[:, :2] = rng.normal(0.0, 1e-3, (4, 2))
        lc[:, 2:5] = rng.normal(0.0, 10.0 ** rng.uniform(-9, -2), (4, 3))
        lc[:, 5:7] = rng.normal(0.0, 1e-4, (4, 2)) * (trial % 2)
        for i in range(4):
            low, high = lever_angle_bounds(CAR, i, lc, par)
            angles = [lever_angle_at(CAR, i, s, 0.0, 0.1, lc, par, pt, pd, drv) for s in thetas]
            assert low <= min(angles) and max(angles) <= high
    # a quiet step (the stroke moves by 1 um, no bubble): bounds 1 um / L apart, the 1 %
    # leaving room for the relative 1e-12 rounding margin and nothing of a bubble term
    lc = np.zeros((4, 7))
    lc[:, 1] = 1e-6
    low, high = lever_angle_bounds(CAR, 0, lc, par)
    assert high - low < 1.01e-6 / vehicle.leveling_valve.lever_length
