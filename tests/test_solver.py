"""The integrator's linear algebra: the structured (Schur) stage solve equals the dense LU."""

import numpy as np
import pytest

import lvsim
from lvsim import integrator, solver


def _jacobian(vehicle, valve, y):
    par = solver.pack_parameters(vehicle, [0.0049, 0.0, 0.0, 0.0049])
    drive = np.zeros(solver.N_DRIVE)
    drive[solver.D_FORCE_Y] = 2e4
    work = np.empty(solver.N_WORK)
    f0 = np.empty(solver.N_STATE)
    fp = np.empty(solver.N_STATE)
    solver.rhs(0.0, y, par, valve, drive, f0, work)
    jac = np.zeros((solver.N_STATE, solver.N_DYN))
    for j in range(solver.N_DYN):
        yy = y.copy()
        d = 1.49e-8 * max(abs(y[j]), 1e-2)
        yy[j] += d
        solver.rhs(0.0, yy, par, valve, drive, fp, work)
        jac[:, j] = (fp - f0) / d
    return jac


@pytest.mark.parametrize("hg", [1e-4, 1e-2, 0.9])
def test_structured_solve_equals_dense_lu(vehicle, hg):
    y = solver.static_state(vehicle)
    y[solver.IY], y[solver.IROLL], y[solver.IZ] = 0.02, -0.01, 0.002  # a displaced body
    y[solver.IPSUB] += 300.0  # sub tank 1 out of balance
    valve = np.array([1, 0, -1, 0])
    jac = _jacobian(vehicle, valve, y)
    active = np.ones(solver.N_POS, dtype=np.bool_)
    assert solver._has_structure(jac, active)
    n, ns = solver.N_DYN, solver.N_STATE
    bmat = np.empty((2, solver.N_GROUP, solver.N_GROUP))
    bpiv = np.zeros((2, solver.N_GROUP), dtype=np.int64)
    wmat = np.empty((2, solver.N_GROUP, solver.N_POS))
    smat = np.empty((solver.N_POS, solver.N_POS))
    spiv = np.zeros(solver.N_POS, dtype=np.int64)
    idx = np.empty(solver.N_POS, dtype=np.int64)
    assert solver._factor_structured(jac, hg, active, idx, bmat, bpiv, wmat, smat, spiv)
    mat = np.eye(n) / hg - jac[:n, :n]
    piv = np.zeros(n, dtype=np.int64)
    assert solver._lu_factor(mat, piv, n)
    rng = np.random.default_rng(1)
    for _ in range(3):
        rhs_v = rng.normal(size=ns)
        u_s = np.empty(ns)
        u_d = np.empty(ns)
        solver._solve_structured(
            jac,
            hg,
            active,
            idx,
            bmat,
            bpiv,
            wmat,
            smat,
            spiv,
            rhs_v,
            u_s,
            np.empty((2, solver.N_GROUP)),
            np.empty(solver.N_POS),
            np.empty(ns),
        )
        integrator._solve_stage(mat, piv, jac, hg, rhs_v, u_d, n, ns)
        # both solve the same system; 1e-9: round-off of two factorisations
        assert np.allclose(u_s, u_d, rtol=1e-9, atol=1e-9 * np.max(np.abs(u_d)))
        # and it is the solution: (I/hg - J) u = r on the dynamic block
        residual = u_d[:n] / hg - jac[:n, :n] @ u_d[:n] - rhs_v[:n]
        # 1e-8: round-off of the LU times the stage matrix's condition (entries up to 1e6)
        assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(rhs_v))


def test_structure_check_rejects_a_velocity_coupling(vehicle):
    y = solver.static_state(vehicle)
    jac = _jacobian(vehicle, np.zeros(4, dtype=np.int64), y)
    jac[solver.IH2, solver.IVEL + 2] = 1.0  # a corner rate depending on a body velocity
    assert not solver._has_structure(jac, np.ones(solver.N_POS, dtype=np.bool_))


def test_dense_and_structured_runs_agree(vehicle):
    a = lvsim.simulate(vehicle, lvsim.LateralLoadTest(), (4.9, 0, 0, 4.9))
    b = lvsim.simulate(
        vehicle,
        lvsim.LateralLoadTest(),
        (4.9, 0, 0, 4.9),
        lvsim.SolverOptions(structured_solve=False),
    )
    # same method, different rounding: within the integration tolerance of the run
    assert np.allclose(a.variation(), b.variation(), rtol=1e-3)
