"""Numerical accuracy: convergence in tolerance, valve timing resolution, Jacobian age,
and an independent scipy integration of the same right-hand side."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import lvsim
from lvsim import LateralLoadTest, SolverOptions, solver

from .conftest import TABLE3

ROOT = Path(__file__).resolve().parents[1]


def _table(vehicle, **options):
    opts = SolverOptions(**options)
    return np.array(
        [lvsim.simulate(vehicle, LateralLoadTest(), r, opts).variation() for r in TABLE3]
    )


@pytest.fixture(scope="module")
def default_table(vehicle):
    return _table(vehicle)


@pytest.mark.parametrize(
    "options",
    [
        {"rtol": 5e-7},  # halve the tolerance (and so the steps)
        {"event_tol": 5e-7},  # halve the valve timing resolution
        {"max_step": 1.0},  # halve the largest step
        {"jacobian_age": 1},  # a fresh Jacobian at every step
        {"structured_solve": False},  # dense LU instead of the Schur complement
    ],
)
def test_table3_is_converged(vehicle, default_table, options):
    changed = _table(vehicle, **options)
    largest = np.max(np.abs(default_table))
    # the bound: each variation moves by < 0.5 % of the largest one in the table
    assert np.max(np.abs(changed - default_table)) < 0.005 * largest


def test_table3_reproduces_the_papers_findings(default_table):
    from lvsim.analysis import correlation_summary, rod_angles_deg, rod_indicators

    e_lr, e_diag = rod_indicators(np.array([rod_angles_deg(r, 0.15) for r in TABLE3]))
    corr = correlation_summary(e_lr, e_diag, default_table[:, 0], default_table[:, 1])
    # MODEL.md section 10: strong correlation with e_diag (negative on bogie 1), weak with e_LR
    assert corr["bogie_1"]["r_e_diag"] < -0.95
    assert corr["bogie_2"]["r_e_diag"] > 0.95
    # 0.5: 'weak' in the paper's sense, well apart from the 0.95 above
    assert abs(corr["bogie_1"]["r_e_lr"]) < 0.5 and abs(corr["bogie_2"]["r_e_lr"]) < 0.5
    # diagonal cases 8 and 11 give a large variation of opposite sign on the two bogies
    for k in (7, 10):
        assert default_table[k, 0] * default_table[k, 1] < 0
        assert min(abs(default_table[k])) > 10 * max(abs(default_table[0]))


def _load_reference():
    spec = importlib.util.spec_from_file_location(
        "scipy_reference", ROOT / "benchmarks" / "scipy_reference.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_scipy_radau_on_lvsims_own_rhs_agrees(vehicle, monkeypatch):
    """solve_ivp (Radau) with its own event handling, driving lvsim's compiled rhs."""
    ref = _load_reference()
    rods = (4.9, 0.0, 0.0, 4.9)
    par = solver.pack_parameters(vehicle, np.asarray(rods) * 1e-3)
    drive = np.zeros(solver.N_DRIVE)
    work = np.empty(6)

    def compiled_rhs(self, t, y):
        drive[solver.D_FORCE_Y] = self.lateral_force(t)
        state = np.zeros(solver.N_STATE)
        state[: y.size] = y
        out = np.empty(solver.N_STATE)
        solver.rhs(t, state, par, self.valve[:, 0].astype(np.int64), drive, out, work)
        return out[: y.size]

    monkeypatch.setattr(ref.ReferenceModel, "rhs", compiled_rhs)
    radau = ref.run_reference(rods, rtol=1e-7, vectorized=False)
    ours = lvsim.simulate(vehicle, LateralLoadTest(), rods).variation()
    # the bound: within 1 % on a case where the valves act
    assert np.allclose(ours, radau["variation_pa"], rtol=0.01)
    assert min(abs(ours)) > 1e4


def test_independent_reference_model_agrees(vehicle):
    """The benchmark's own numpy model and solve_ivp (no lvsim code)."""
    ref = _load_reference()
    rods = (4.9, 0.0, 0.0, 4.9)
    theirs = np.array(ref.run_reference(rods, rtol=1e-6)["variation_pa"])
    ours = lvsim.simulate(vehicle, LateralLoadTest(), rods).variation()
    # 1 % of the larger of the two values (issue 6's agreement bound)
    assert np.max(np.abs(ours - theirs)) < 0.01 * np.max(np.abs(theirs))
