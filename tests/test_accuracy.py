"""Numerical accuracy: convergence in tolerance, valve timing resolution, Jacobian age,
a scipy integration of lvsim's own right-hand side, and the independent SciPy
reference model (``benchmarks/scipy_reference.py``) for both built-in vehicles.

The full 11-case Table 3 comparison of lvsim and the reference, for both
vehicles, is too slow for the suite (SciPy Radau takes 10-40 s per 200 s case):
``python benchmarks/scipy_reference.py --table3 --vehicle both`` runs it and
writes ``benchmarks/scipy_reference_table3.json``. The suite checks a subset.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import lvsim
from lvsim import LateralLoadTest, SolverOptions
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car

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
    # docs/model.md section 8.3: strong correlation with e_diag, weak with e_LR; with the
    # corrected rod sign (docs/model.md sections 4 and 7) a positive e_diag gives var_1 > 0
    # and var_2 < 0, so the correlation is positive on bogie 1 and negative on bogie 2.
    # 0.95: 'strong' in the paper's sense (its experiment: |r| = 0.997-0.998)
    assert corr["bogie_1"]["r_e_diag"] > 0.95
    assert corr["bogie_2"]["r_e_diag"] < -0.95
    # 0.5: 'weak' in the paper's sense, well apart from the 0.95 above
    assert abs(corr["bogie_1"]["r_e_lr"]) < 0.5 and abs(corr["bogie_2"]["r_e_lr"]) < 0.5
    # diagonal cases 8 and 11 give a large variation of opposite sign on the two bogies
    for k in (7, 10):
        assert default_table[k, 0] * default_table[k, 1] < 0
        # 10: 'large' against the nominal case's residual roll variation
        assert min(abs(default_table[k])) > 10 * max(abs(default_table[0]))


def _load_reference():
    spec = importlib.util.spec_from_file_location(
        "scipy_reference", ROOT / "benchmarks" / "scipy_reference.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _reference_to_lvsim_indices(ref):
    """lvsim state index of each of the reference's dynamic states (the layouts differ)."""
    index = np.empty(ref.N_DYN, dtype=np.int64)
    index[:24] = np.arange(24)  # body pose and rates, h2, h01, Psub: same order
    index[ref.IDAMP : ref.IDAMP + 2] = [layout.IDAMP, layout.IDAMP + 1]
    index[ref.IFRAME : ref.IFRAME + 4] = layout.IFRAME + np.arange(4)
    index[ref.IFRAME_RATE : ref.IFRAME_RATE + 4] = layout.IFRAME_RATE + np.arange(4)
    return index


BUILTIN = ("seed", "default")


@pytest.mark.parametrize("name", BUILTIN)
def test_scipy_radau_on_lvsims_own_rhs_agrees(name, monkeypatch, request):
    """solve_ivp (Radau) with its own event handling, driving lvsim's compiled rhs.

    This checks lvsim's integrator and valve timing (not its equations), on the
    paper's model and on the car as built (frames and lateral dampers included).
    """
    ref = _load_reference()
    vehicle = lvsim.Vehicle.builtin(name)
    rods = (4.9, 0.0, 0.0, 4.9)
    par = car_parameters.pack_parameters(vehicle, np.asarray(rods) * 1e-3)
    drive = np.zeros(layout.N_DRIVE)
    work = np.empty(layout.N_WORK)
    index = _reference_to_lvsim_indices(ref)

    def compiled_rhs(self, t, y):
        drive[layout.D_FORCE_Y] = self.lateral_force(t)
        state = np.zeros(layout.N_STATE)
        state[index] = y
        out = np.empty(layout.N_STATE)
        car.rhs(t, state, par, self.valve[:, 0].astype(np.int64), drive, out, work)
        return out[index]

    monkeypatch.setattr(ref.ReferenceModel, "rhs", compiled_rhs)
    radau = ref.run_reference(
        rods, vehicle=vehicle.model_dump(), base=name, rtol=1e-7, vectorized=False
    )
    ours = request.getfixturevalue(f"{name}_case8").variation()  # lvsim's run of `rods`
    # the bound: within 1 % on a case where the valves act
    assert np.allclose(ours, radau["variation_pa"], rtol=0.01)
    # 1e4 Pa: the valves did act (the case is not trivially zero on either bogie)
    assert min(abs(ours)) > 1e4


@pytest.mark.parametrize("name", BUILTIN)
def test_reference_vehicles_match_lvsims_builtins(name):
    """The reference's own copy of the built-in data (used by its command line and by
    benchmarks/run.py) is lvsim's, field for field where the reference uses it."""
    ref = _load_reference()
    ours = lvsim.Vehicle.builtin(name).model_dump()
    theirs = ref.SEED_VEHICLE if name == "seed" else ref.DEFAULT_VEHICLE
    for section, fields in theirs.items():
        if isinstance(fields, dict):
            for field, value in fields.items():
                assert ours[section][field] == value, f"{section}.{field}"
        else:
            assert ours[section] == fields, section
    # and lvsim's data give the same merged parameters as the reference's own copy
    assert ref._merge_vehicle(ours, name) == ref._merge_vehicle(None, name)


def test_reference_pipe_flow_is_the_series_law():
    """R_lam mdot + K mdot |mdot| = dp, K from the nozzle at the whole dp.

    docs/model.md section 13.2.
    """
    ref = _load_reference()
    kw = dict(kappa=1.4, gas_constant=287.05, temperature=293.15, linear_band=1e-5)
    p_tank = 400e3
    p_spring = p_tank + np.array([-50e3, -2e3, -10.0, -1e-3, 0.0, 1e-3, 10.0, 2e3, 50e3])
    r_lam = 6.7e5
    noz = ref.nozzle_mass_flow(p_tank, p_spring, 1e-4, **kw)
    m = ref.pipe_mass_flow(p_tank, p_spring, 1e-4, r_lam, **kw)
    dp = p_tank - p_spring
    k_noz = np.divide(np.abs(dp), noz**2, out=np.zeros_like(dp), where=noz != 0.0)
    # 1e-9 relative: the closed form is exact, this is round-off only
    assert np.allclose(r_lam * m + k_noz * m * np.abs(m), dp, rtol=1e-9, atol=1e-9)
    assert m[4] == 0.0
    # R_lam = 0 is the bare nozzle (the seed); small dp: the laminar limit dp / R_lam
    assert np.array_equal(ref.pipe_mass_flow(p_tank, p_spring, 1e-4, 0.0, **kw), noz)
    # 1e-3: at |dp| = 1 mPa the nozzle is in its linear band, its conductance capped
    # near 100 / R_lam, so its share of the drop is ~(1/100)^2 = 1e-4 of the total
    assert np.allclose(m[3:6], dp[3:6] / r_lam, rtol=1e-3, atol=0.0)


# Cases of the Table 3 subset in the suite (0-based): no. 3 (one rod shorter, an
# asymmetric case, roll and warp together) and no. 11 (strong diagonal, the largest
# variation of the table on both vehicles). The full table: --table3 (module doc).
SUBSET = (2, 10)


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN)
def test_independent_reference_model_agrees(name):
    """The benchmark's own numpy model and solve_ivp (no lvsim equations) against lvsim,
    for the paper's model (seed) and the car as built (default: frames on the primary,
    laminar sub-tank pipe, lateral dampers)."""
    ref = _load_reference()
    vehicle = lvsim.Vehicle.builtin(name)
    rods = [TABLE3[k] for k in SUBSET]
    theirs = np.array(
        [
            ref.run_reference(r, vehicle=vehicle.model_dump(), base=name)["variation_pa"]
            for r in rods
        ]
    )
    ours = np.array([lvsim.simulate(vehicle, LateralLoadTest(), r).variation() for r in rods])
    # The bound: 1 % of the largest |variation| of the case set (here case 11,
    # the table's largest), not per case: the valve timing decides the small values
    # (a crossing shifted by the integrators' tolerances moves them by a fixed amount
    # in Pa), so a per-case bound would be meaningless for them. Observed over the
    # whole table (scipy_reference_table3.json): 0.03 % (seed) and 0.09 % (default)
    # of the largest, at most 0.15 % per case where the case is large.
    largest = np.max(np.abs(theirs))
    assert np.max(np.abs(ours - theirs)) < 0.01 * largest
    # 1e4 Pa: the valves acted on both bogies in the diagonal case
    assert np.min(np.abs(theirs[1])) > 1e4


def test_dense_output_between_steps_is_accurate():
    """Samples come from the dense output (order 4) between steps of ~0.1 s: against an
    rtol 1e-10 run they agree to a small fraction of the motion, valves included."""
    vehicle = lvsim.Vehicle.builtin("default")
    scenario = LateralLoadTest(duration=24.0, end_window=2.0)  # the first valve events
    ours = lvsim.simulate(vehicle, scenario, (4.9, 0, 0, 4.9), SolverOptions(output_step=0.01))
    ref = lvsim.simulate(
        vehicle, scenario, (4.9, 0, 0, 4.9), SolverOptions(rtol=1e-10, output_step=0.01)
    )
    assert ours.stats["steps"] * 5 < ref.stats["steps"]  # far fewer steps than samples
    for k, bound in (
        (layout.IY, 1e-4),
        (layout.IZ, 1e-4),
        (layout.IROLL, 1e-4),
        (layout.IVEL + 3, 1e-3),
    ):
        motion = np.ptp(ref.states[:, k])
        # positions to 1e-4 of the motion (observed 4-6e-6), the roll rate to 1e-3
        # (observed 1.7e-4: a rate's tolerance scale is its position's x 2 pi x 1 Hz,
        # tolerance_scales), both far below what a wrong interpolant (error of
        # order h, ~10 % here) would give
        assert np.max(np.abs(ours.states[:, k] - ref.states[:, k])) < bound * motion
    # the same valve events (observed within 5 us) and pressures (observed 0.06 Pa)
    assert ours.events.shape == ref.events.shape and ours.events.shape[0] >= 5
    assert np.allclose(ours.events[:, 1:], ref.events[:, 1:])
    assert np.max(np.abs(ours.events[:, 0] - ref.events[:, 0])) < 1e-4
    assert np.max(np.abs(ours.spring_pressures - ref.spring_pressures)) < 1.0
