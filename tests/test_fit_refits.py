"""The records' inputs propagated by refits (lvsim.measured.fit.refits, issue 28).

Checked against what is known independently: the draws' sample covariance
against the input covariance they are drawn from, the Student t coverage of
an interval whose variance is estimated from K draws (exactly 90 % for a
normal error), and the acceptance rule on hand-made costs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import lvsim
from lvsim.errors import FitError
from lvsim.measured.fit import FitOptions
from lvsim.measured.fit.inputs import InputUncertainty
from lvsim.measured.fit.parameters import ParameterSpace
from lvsim.measured.fit.refits import (
    accepted_refits,
    chord_refit,
    drawn_records,
    drawn_target,
)
from lvsim.measured.fit.targets import FitTarget
from lvsim.measured.fit.uncertainty import (
    Z90,
    parameter_intervals,
    refit_covariance,
    satterthwaite_dof,
)
from lvsim.scenarios.lateral_test import ForcePattern

AREAS = ["leveling_valve.inlet_area", "leveling_valve.exhaust_area"]


def _target(n_bins: int = 40, inputs: InputUncertainty | None = None) -> FitTarget:
    pat = ForcePattern.from_points([(0, 0), (8, 0), (18, 20e3), (38, 20e3), (48, 0), (80, 0)])
    z = np.zeros((n_bins, 4))
    return FitTarget(
        name="rec",
        source="rec",
        duration_s=80.0,
        rods_mm=(1.0, -0.5, 0.25, 2.0),
        pattern=pat,
        grid_s=(np.arange(n_bins) + 0.5) * 80.0 / n_bins,
        pressure_change_pa=z,
        lever_mm=z,
        variation_pa=np.zeros(2),
        e_diag_deg=0.0,
        inputs=inputs,
    )


def _inputs(rho: float = 0.6, force_zero_sd_n: float = 0.0) -> InputUncertainty:
    # 4 inner knot times and 6 values; times 1 and 2 correlated by rho
    k = 10
    corr = np.eye(k)
    corr[0, 1] = corr[1, 0] = rho
    return InputUncertainty(
        knot_times_sd_s=np.array([0.002, 0.003, 0.001, 0.0]),
        knot_values_sd_n=np.array([3.0, 2.0, 1.0, 4.0, 2.5, 0.0]),
        knot_correlation=corr,
        rods_sd_mm=np.array([0.001, 0.002, 0.0, 0.004]),
        pressure_zero_sd_pa=np.zeros(4),
        force_zero_sd_n=force_zero_sd_n,
    )


def test_drawn_inputs_have_the_covariance_they_are_drawn_from():
    tgt = _target(inputs=_inputs(rho=0.6))
    n = 4000
    draws = drawn_records([tgt], n, seed=3)
    t0, f0 = np.array(tgt.pattern.times), np.array(tgt.pattern.forces)
    dt = np.array([np.array(d[0].pattern.times) - t0 for d in draws])
    df = np.array([np.array(d[0].pattern.forces) - f0 for d in draws])
    de = np.array([np.array(d[0].rods_mm) - np.array(tgt.rods_mm) for d in draws])
    inp = tgt.inputs
    # standard deviations: the sample sd of n normal draws is within 4 sd / sqrt(2 n)
    tol = 4.0 / math.sqrt(2 * n)
    for got, want in [
        (dt[:, 1:5].std(axis=0), inp.knot_times_sd_s),
        (df.std(axis=0), inp.knot_values_sd_n),
        (de.std(axis=0), inp.rods_sd_mm),
    ]:
        for g, w in zip(got, want, strict=True):
            if w == 0.0:
                assert g == 0.0  # an input without uncertainty is never moved
            else:
                assert g == pytest.approx(w, rel=tol)
    # the correlation of knot times 1 and 2 (a sample correlation of n normal pairs has
    # the sd (1 - rho^2) / sqrt(n) = 0.64 / sqrt(n): 4 / sqrt(n) is over 6 of them); the
    # end knots stay where the record is
    r = np.corrcoef(dt[:, 1], dt[:, 2])[0, 1]
    assert r == pytest.approx(0.6, abs=4.0 / math.sqrt(n))
    assert np.all(dt[:, 0] == 0.0) and np.all(dt[:, -1] == 0.0)
    # the measured channels are the record's
    assert draws[0][0].pressure_change_pa is tgt.pressure_change_pa
    # reproducible from the seed, different for another
    again = drawn_records([tgt], 3, seed=3)
    assert again[2][0].pattern == draws[2][0].pattern
    assert drawn_records([tgt], 3, seed=4)[2][0].pattern != draws[2][0].pattern


def test_the_load_cell_zero_shifts_every_knot_after_the_rest():
    tgt = _target(inputs=_only_the_load_cell_zero(_inputs(force_zero_sd_n=5.0)))
    d = drawn_target(tgt, np.random.default_rng(1))
    df = np.array(d.pattern.forces) - np.array(tgt.pattern.forces)
    assert df[0] == 0.0 and df[1] == 0.0  # the rest before loading stays at zero
    # one shift for every knot after the rest: values of 20 kN and 0 N plus the same shift
    # differ only by round-off (an ulp of 2e4 N is 3.6e-12 N; 1e-9 N leaves room)
    assert df[2:] == pytest.approx(np.full(4, df[2]), abs=1e-9) and df[2] != 0.0


def _only_the_load_cell_zero(inp: InputUncertainty) -> InputUncertainty:
    """``inp`` with the knot times and values held (only the load cell zero drawn)."""
    import dataclasses

    return dataclasses.replace(
        inp,
        knot_times_sd_s=np.zeros_like(inp.knot_times_sd_s),
        knot_values_sd_n=np.zeros_like(inp.knot_values_sd_n),
        rods_sd_mm=np.zeros(4),
    )


def test_a_target_without_input_uncertainty_is_not_drawn():
    tgt = _target()
    assert drawn_target(tgt, np.random.default_rng(0)) is tgt
    with pytest.raises(ValueError, match="draws = 1"):
        drawn_records([tgt], 1)


def test_accepted_refits_drop_the_ones_the_record_contradicts():
    du = np.array([[0.1, 0.0], [0.2, 0.1], [math.nan, 0.0], [0.0, 0.3]])
    costs = np.array([0.10, 0.25, 0.1, 0.19])
    assert accepted_refits(du, costs, 0.1, 2.0).tolist() == [True, False, False, True]
    assert accepted_refits(du, costs, 0.1, math.inf).tolist() == [True, True, False, True]
    assert accepted_refits(du, costs, 0.1, None).tolist() == [True, True, False, True]


def test_satterthwaite_degrees_of_freedom():
    k = 12
    # the whole variance from the refits: K degrees of freedom; half of it: 4 K
    assert satterthwaite_dof(np.array([2.0]), np.array([2.0]), k)[0] == pytest.approx(k)
    assert satterthwaite_dof(np.array([2.0]), np.array([1.0]), k)[0] == pytest.approx(4 * k)
    assert math.isinf(satterthwaite_dof(np.array([2.0]), np.array([0.0]), k)[0])
    du = np.array([[1.0, 0.0], [-1.0, 2.0]])
    assert refit_covariance(du) == pytest.approx(np.array([[1.0, -1.0], [-1.0, 2.0]]))


def test_refit_intervals_hold_90_percent_with_few_draws():
    # u_hat = u_true + d, d ~ N(0, s^2) an input error; the residual part is made
    # negligible, so the interval is u_hat +- q sqrt(mean(du_k^2)) from K refit draws
    # du_k ~ N(0, s^2). With Student's t quantile on K degrees of freedom it covers
    # exactly 90 %; the normal quantile would give P(|t_K| < 1.645) = 86.8 % at K = 6.
    rng = np.random.default_rng(5)
    k, reps, s = 6, 2000, 0.01
    n_bins = 40
    targets = [_target(n_bins)]
    veh = lvsim.Vehicle.default()
    space = ParameterSpace.build(AREAS, veh, 10.0)
    opts = FitOptions(loss="linear", lever_scale_mm=math.inf)
    jac = np.column_stack([np.ones(4 * n_bins), np.linspace(-1, 1, 4 * n_bins)])
    r = np.zeros(4 * n_bins)  # no residual part
    covers, covers_z = 0, 0
    for _ in range(reps):
        u_hat = s * rng.standard_normal(2)  # the truth is u = 0
        du = s * rng.standard_normal((k, 2))
        iv = parameter_intervals(space, u_hat, r, jac, targets, veh, opts, input_refits=du)
        assert iv.detail["degrees_of_freedom"][AREAS[0]] == pytest.approx(k)
        x0 = space.x0[0]
        covers += iv.low[AREAS[0]] <= x0 <= iv.high[AREAS[0]]
        sd = math.sqrt(iv.cov_u[0, 0])
        covers_z += abs(u_hat[0]) <= Z90 * sd
    # binomial sd at 2000 replications: 0.67 %; 0.025 is 3.7 of them
    assert covers / reps == pytest.approx(0.90, abs=0.025)
    # the normal quantile's 86.8 % plus 2.5 binomial sd: below what the t interval covers
    assert covers_z / reps < 0.885


def test_refit_options_refuse_bad_values():
    with pytest.raises(FitError, match=r"ci_refits \(--ci-refits\) = 1: must be 0"):
        FitOptions(ci_refits=1)
    with pytest.raises(FitError, match="ci_refits"):
        FitOptions(ci_refits=2.5)
    with pytest.raises(FitError, match="ci_refit_max_cost_ratio = 0.5: must be a number >= 1"):
        FitOptions(ci_refit_max_cost_ratio=0.5)
    assert FitOptions().ci_refit_max_cost_ratio is None  # every refit counts
    assert FitOptions(ci_refits=0).ci_refits == 0


def test_cli_refuses_a_single_refit(tmp_path):
    from typer.testing import CliRunner

    from lvsim.cli import app

    rec = tmp_path / "rec.csv"
    rec.write_text("")
    res = CliRunner().invoke(
        app,
        ["fit", str(rec), "--params", "alpha_in", "--ci-refits", "1", "--out", str(tmp_path / "f")],
    )
    assert res.exit_code == 2
    assert (
        "ci_refits (--ci-refits) = 1: must be 0 (linear propagation) or an int in 2 ... 1000"
        in (res.output)
    )
    assert not (tmp_path / "f").exists()


@pytest.mark.parametrize("loss", ["linear", "soft_l1"])
def test_chord_refit_solves_its_fixed_point_equation_near_the_optimum(loss):
    # r(u) = A u + 0.3 (A u)^2 - b, the Jacobian held at u = 0. The chord steps go to
    # the root of J0^T psi(r) r = 0, which differs from the optimum (scipy with the exact
    # Jacobian) by a second-order term: about 1 % of the optimum's move here, with a
    # nonlinearity far stronger than a drawn input's
    from scipy.optimize import least_squares

    from lvsim.measured.fit.uncertainty import loss_weights

    rng = np.random.default_rng(8)
    a = rng.standard_normal((60, 3))
    b = 0.05 * rng.standard_normal(60) + a @ np.array([0.02, -0.01, 0.03])
    calls = []

    def fun(u):
        calls.append(1)
        au = a @ u
        return au + 0.3 * au**2 - b

    bounds = (np.full(3, -1.0), np.full(3, 1.0))
    u, cost, n = chord_refit(
        fun, np.zeros(3), a, loss, 0.1, bounds, max_iterations=60, step_tol=1e-10
    )
    assert n == len(calls) < 60  # converged before the iteration limit
    r = fun(u)
    psi, _ = loss_weights(r, loss, 0.1)
    assert np.abs(a.T @ (psi * r)).max() < 1e-8 * np.abs(a.T @ fun(np.zeros(3))).max()
    ref = least_squares(fun, np.zeros(3), loss=loss, f_scale=0.1, xtol=1e-14, ftol=1e-14)
    # about 1 % of the move (measured 0.9-1.1 %), 3 % leaves room; the cost is above the
    # optimum's by a second-order amount (measured below 1e-4 relative)
    assert np.linalg.norm(u - ref.x) < 0.03 * np.linalg.norm(ref.x)
    assert ref.cost <= cost < 1.001 * ref.cost
    # the default tolerance stops within 1 % of a standard deviation of the fixed point
    u1, _, n1 = chord_refit(fun, np.zeros(3), a, loss, 0.1, bounds)
    sd = np.sqrt(np.diag(np.linalg.inv(a.T @ a)))
    assert np.all(np.abs(u1 - u) < 0.01 * sd) and n1 <= 9


def test_chord_refit_stops_when_the_steps_do_not_contract():
    # r(u) = u^3 - 1 with the slope held at 0.1 (far too small): the steps grow and
    # alternate, so the refit keeps the point before the first growing step
    seen = []

    def fun(u):
        seen.append(float(u[0]))
        return np.array([u[0] ** 3 - 1.0])

    u, _, n = chord_refit(
        fun,
        np.array([0.0]),
        np.array([[0.1]]),
        "linear",
        1.0,
        (np.array([-50.0]), np.array([50.0])),
    )
    assert n == len(seen) <= 3
    assert u[0] == seen[-1]
