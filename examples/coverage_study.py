"""Coverage study of the fit's 90 % intervals on synthetic records with known truth.

For each case a car is drawn around a built-in vehicle (the fitted parameters
times U(0.9, 1.1)), one short synthetic record of it is written (80 s: 8 s
rest, 10 s ramp to 20 kN, 20 s hold, 10 s ramp down, 32 s rest; random rods
U(-2.5, 2.5) mm; the default sensor model: 100 Pa, 50 N and 0.02 mm of noise,
zero offsets, 100 Hz with jitter), and the parameters are fitted from the
built-in vehicle's values. The truth is known, so each interval either
contains it or not:

- ``default``: LV inlet and exhaust areas and the sub tank connection's
  laminar resistance;
- ``seed`` (the seed's pure orifice): the two areas and the orifice area.

Both intervals are measured: the fit's (``ci90_low``, ``ci90_high``) and the
Jacobian one, ``u +- 1.645 se_u`` from the standard error the fit reports.
Every finished case is appended to ``cases.jsonl`` at once, and a rerun skips
the cases already there, so an interruption loses nothing finished. At the
end (and with ``--table`` alone) ``coverage.md`` gets the table.

Run (about 10-25 s per case on 2 cores)::

    python examples/coverage_study.py --out coverage/ --fits 50

A script that fits needs the ``if __name__ == "__main__":`` guard (the fit's
worker processes are spawned).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

import lvsim
from lvsim.measured.fit import FitOptions, fit_records
from lvsim.measured.fit.residuals import residual_block, robust_cost
from lvsim.measured.synth import SensorModel, synthesize_record, write_record
from lvsim.scenarios.lateral_test import ForcePattern

#: The record's force shape, scaled to the 20 kN peak [-]: short, so each fit is cheap.
SHAPE = ForcePattern.from_points([(0, 0), (8, 0), (18, 1), (38, 1), (48, 0), (80, 0)])
DURATION_S = 80.0
PEAK_N = 20e3
CARS: dict[str, tuple[str, ...]] = {
    "default": (
        "leveling_valve.inlet_area",
        "leveling_valve.exhaust_area",
        "sub_tank.laminar_resistance",
    ),
    "seed": ("leveling_valve.inlet_area", "leveling_valve.exhaust_area", "sub_tank.orifice_area"),
}
Z90 = 1.6448536269514722


def draw_case(car: str, index: int) -> dict[str, Any]:
    """The truth and the rods of a case, from its own seed (reproducible)."""
    rng = np.random.default_rng([2028, index, 0 if car == "default" else 1])
    base = lvsim.Vehicle.builtin(car)
    names = CARS[car]
    truth = {n: base.value(n) * float(rng.uniform(0.9, 1.1)) for n in names}
    rods = tuple(float(x) for x in np.round(rng.uniform(-2.5, 2.5, 4), 2))
    noise_seed = 100 + index + (0 if car == "default" else 50_000)
    return {"car": car, "index": index, "truth": truth, "rods_mm": rods, "noise_seed": noise_seed}


def run_case(case: dict[str, Any], folder: Path, workers: int | None) -> dict[str, Any]:
    """Write the case's record, fit it and say which intervals hold the truth."""
    car, names = case["car"], CARS[case["car"]]
    base = lvsim.Vehicle.builtin(car)
    rec = synthesize_record(
        base.with_values(case["truth"]),
        case["rods_mm"],
        PEAK_N,
        SHAPE,
        DURATION_S,
        SensorModel(),
        seed=case["noise_seed"],
    )
    path = write_record(rec, folder / f"{car}_{case['index']}.csv")
    t0 = time.perf_counter()
    res = fit_records([path], names, base, FitOptions(workers=workers))
    wall = time.perf_counter() - t0
    s = res.summary()
    # the robust cost at the truth: a fit that ends above it stopped short of the optimum
    o = res.options
    r_true, _ = residual_block(base.with_values(case["truth"]), res.targets[0], o)
    cost_truth = robust_cost(r_true, o.loss, o.f_scale)
    rows = {}
    for p in s["parameters"]:
        n = p["name"]
        x, true, se = p["fitted"], case["truth"][n], p["std_error"]
        se_u = se / x if (se is not None and p["log_scaled"]) else math.nan
        jac = (x * math.exp(-Z90 * se_u), x * math.exp(Z90 * se_u)) if math.isfinite(se_u) else None
        lo, hi = p["ci90_low"], p["ci90_high"]
        rows[n] = {
            "true": true,
            "fitted": x,
            "error_pct": 100.0 * (x / true - 1.0),
            "ci90": [lo, hi],
            "ci_covers": lo is not None and lo <= true <= hi,
            "ci_half_width_pct": None if lo is None else 50.0 * (hi - lo) / x,
            "jacobian_ci90": jac,
            "jacobian_covers": jac is not None and jac[0] <= true <= jac[1],
            "jacobian_half_width_pct": None if jac is None else 50.0 * (jac[1] - jac[0]) / x,
        }
    path.unlink()  # the records are cheap to write again; keep the folder small
    return {
        **case,
        "parameters": rows,
        "evaluations": res.evaluations,
        "cost": res.cost,
        "cost_truth": cost_truth,
        "fit_wall_s": wall,
        "input_share": s["intervals"].get("input_share"),
        # what recomputes the interval for another refit cost ratio (refit_ratio_table)
        "log_scaled": [bool(res.space.log_scaled[n]) for n in names],
        "u_fitted": [float(x) for x in res.u],
        "variance_u_without_refits": s["intervals"].get("variance_u_without_refits"),
        "refit_deviations_u": s["intervals"].get("input_refit_deviations_u"),
        "refit_costs": [c[1] for c in s["intervals"].get("input_refit_costs", [])],
        "refits_accepted": s["intervals"].get("input_refits_accepted"),
        "hac_bandwidth_bins": s["intervals"].get("hac_bandwidth_bins"),
        "lvsim_version": s["lvsim_version"],
    }


def load_cases(path: Path) -> list[dict[str, Any]]:
    """The finished cases in ``cases.jsonl`` (a torn last line is ignored)."""
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def coverage_table(cases: list[dict[str, Any]]) -> str:
    """Markdown table: per car and parameter, fits, coverage of both intervals,
    median half-widths and median |error|."""
    lines = [
        "| car | parameter | fits | 90 % interval covers | median half-width | "
        "Jacobian interval covers | its median half-width | median abs. error | "
        "fits above the truth's cost |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for car, names in CARS.items():
        mine = [c for c in cases if c["car"] == car]
        if not mine:
            continue
        for n in names:
            ps = [c["parameters"][n] for c in mine]
            k = len(ps)
            cov = sum(p["ci_covers"] for p in ps)
            jcov = sum(p["jacobian_covers"] for p in ps)
            hw = np.median([p["ci_half_width_pct"] or math.inf for p in ps])
            jhw = np.median([p["jacobian_half_width_pct"] or math.inf for p in ps])
            err = np.median([abs(p["error_pct"]) for p in ps])
            above = sum(c.get("cost", 0.0) > c.get("cost_truth", math.inf) for c in mine)
            lines.append(
                f"| {car} | {n} | {k} | {cov}/{k} = {100 * cov / k:.0f} % | {hw:.3g} % | "
                f"{jcov}/{k} = {100 * jcov / k:.0f} % | {jhw:.2g} % | {err:.2g} % | {above} |"
            )
    return "\n".join(lines) + "\n"


def refit_interval_covers(case: dict[str, Any], ratio: float) -> dict[str, bool] | None:
    """Whether each parameter's 90 % interval would hold the truth had the refits been
    accepted up to ``ratio`` times the fit's cost (the fit's rule, recomputed from the
    stored deviations; None for a case without refits or with a linearly scaled
    parameter)."""
    from lvsim.measured.fit.refits import accepted_refits
    from lvsim.measured.fit.uncertainty import (
        interval_quantile,
        refit_covariance,
        satterthwaite_dof,
    )

    du = case.get("refit_deviations_u")
    lin = case.get("variance_u_without_refits")
    if not du or not lin or not all(case.get("log_scaled", [False])):
        return None
    du = np.asarray(du, dtype=float)
    ok = accepted_refits(du, np.asarray(case["refit_costs"]), case["cost"], ratio)
    names = list(case["parameters"])
    var_lin = np.array([lin[n] for n in names])
    if ok.sum() < 2:
        return None
    var_refit = np.diag(refit_covariance(du[ok]))
    total = var_lin + var_refit
    nu = satterthwaite_dof(total, var_refit, int(ok.sum()))
    out = {}
    for j, n in enumerate(names):
        p = case["parameters"][n]
        half = interval_quantile(float(nu[j])) * math.sqrt(total[j])
        out[n] = abs(math.log(p["true"] / p["fitted"])) <= half
    return out


def refit_ratio_table(
    cases: list[dict[str, Any]], ratios: tuple[float, ...] = (1.5, 2.0, 3.0, 5.0, math.inf)
) -> str:
    """Markdown table: coverage per car and parameter for several refit cost ratios
    (how much the refit acceptance rule matters)."""
    head = " | ".join(f"ratio {r:g}" for r in ratios)
    lines = [f"| car | parameter | {head} |", "|---|---|" + "---|" * len(ratios)]
    for car, names in CARS.items():
        mine = [c for c in cases if c["car"] == car and c.get("refit_deviations_u")]
        if not mine:
            continue
        for n in names:
            cells = []
            for r in ratios:
                cov = [refit_interval_covers(c, r) for c in mine]
                got = [x[n] for x in cov if x is not None]
                cells.append(f"{sum(got)}/{len(got)}" if got else "-")
            lines.append(f"| {car} | {n} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("coverage"), help="results folder")
    ap.add_argument("--fits", type=int, default=50, help="cases per car")
    ap.add_argument(
        "--first", type=int, default=0, help="index of the first case (fresh cases: >= 45)"
    )
    ap.add_argument("--cars", default="default,seed", help="comma-separated: default, seed")
    ap.add_argument("--workers", type=int, default=None, help="fit worker processes")
    ap.add_argument("--table", action="store_true", help="only write the table")
    args = ap.parse_args()
    cars = [c.strip() for c in args.cars.split(",") if c.strip()]
    for c in cars:
        if c not in CARS:
            raise SystemExit(f"--cars: unknown car {c!r}; allowed {', '.join(CARS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    log = args.out / "cases.jsonl"
    done = {(c["car"], c["index"]) for c in load_cases(log)}
    if not args.table:
        for i in range(args.first, args.first + args.fits):
            for car in cars:  # interleaved: a partial study covers every car
                if (car, i) in done:
                    continue
                row = run_case(draw_case(car, i), args.out, args.workers)
                with log.open("a", encoding="utf-8") as fh:
                    fh.write(json.dumps(row) + "\n")
                cov = " ".join(
                    f"{'y' if p['ci_covers'] else 'n'}{'y' if p['jacobian_covers'] else 'n'}"
                    for p in row["parameters"].values()
                )
                print(
                    f"{car} {i}: {row['fit_wall_s']:.1f} s, covers (ours, Jacobian) {cov}",
                    flush=True,
                )
    mine = [c for c in load_cases(log) if c["car"] in cars]
    table = coverage_table(mine)
    if any(c.get("refit_deviations_u") for c in mine):
        table += "\nCoverage by the refit cost ratio (fit option ci_refit_max_cost_ratio):\n\n"
        table += refit_ratio_table(mine)
    (args.out / "coverage.md").write_text(table, encoding="utf-8")
    print(table)


if __name__ == "__main__":
    main()
