"""The seed paper's study in one call: Table 3 loops, correlations, Monte Carlo, peak force.

:func:`run_paper_study` runs

1. the 11 rod conditions of seed Table 3 (MODEL.md section 9) with their
   dP-against-lateral-force loops (the paper's Fig. 4);
2. the variation against e_LR and e_diag with their correlations (Fig. 5);
3. a Monte Carlo of random rod settings, uniform within +-4.9 mm (1000 cases
   by default), the counterpart of the experiment's Fig. 7;
4. the peak-force study: variation and variation / e_diag against the peak
   lateral force from 2.5 to 30 kN with rods 2 and 3 longer (Fig. 8), loaded
   at a constant rate as the experiment's hand winches did: 0.5 kN/s (the
   main series) and 1.33 kN/s (the 20 kN pattern's ramp) beside it;

The simulation figures (1, 2) run on the paper's own model, the built-in
vehicle ``seed``; the experiment-like ones (3, 4) on the car as built,
``default`` (MODEL.md section 12). One ``vehicle`` given runs everything on it.

and writes PNG figures, CSV tables and one self-contained ``report.html``
that states the vehicle used and compares the findings with the paper's
(MODEL.md section 10). Every statement of that comparison is computed from
the numbers of this run by :func:`compare_with_paper`; none is written in
advance.
"""

from __future__ import annotations

import html
import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lvsim.analysis import pearson_r
from lvsim.limits import MIN_CORRELATION_CASES
from lvsim.model.params import Vehicle
from lvsim.output import plots, report
from lvsim.scenarios.lateral_test import DEFAULT_RATE, LateralLoadTest
from lvsim.scenarios.simulation import simulate
from lvsim.studies.sweep import (
    ROD_COLUMNS,
    SweepSettings,
    random_cases,
    run_sweep,
    table3_cases,
    validate_cases,
)

__all__ = [
    "PAPER",
    "Finding",
    "PaperPlan",
    "PaperStudy",
    "compare_with_paper",
    "hysteresis_index",
    "peak_force_cases",
    "run_paper_study",
    "saturation_force",
]

PAPER = {
    "experiment_r_e_diag": (-0.998, 0.997),
    "experiment_cases": 44,
    "saturation_force_n": 20e3,
    "hysteretic_cases": (2, 8),
    "linear_cases": (1, 6, 7, 10),
}
"""What the seed paper reports (MODEL.md section 10), the reference of the comparison."""

# Thresholds of the comparison, stated once and quoted in the report.
STRONG_R = 0.9  # |r| at or above: "strong" correlation
WEAK_R = 0.5  # |r| below: "weak" correlation
HYSTERESIS_FACTOR = 3.0  # hysteretic cases' index at least this times the linear ones'
OPPOSITE_SIGN_SHARE = 0.95  # share of diagonal cases with opposite signs on the bogies
DIAGONAL_MIN_DEG = 0.1  # |e_diag| from which a case counts as diagonal [deg]
SATURATION_FRACTION = 0.9  # saturation force: |variation| first reaches this share of its max
SATURATION_SLOPE_RATIO = 0.25  # ... and grows at most this times as fast above it as below
LINEAR_R = 0.97  # r of |variation| with the force below saturation for "almost linear"
PLATEAU_SHARE = 0.8  # |variation| at the largest force at least this share of the max: plateau
SATURATION_BAND_N = (15e3, 25e3)  # saturation forces that agree with the paper's ~20 kN [N]
# A correlation from fewer cases than lvsim.limits.MIN_CORRELATION_CASES (10) gets this
# verdict instead of "reproduced" or "not reproduced": r from two points is always +-1.
NOT_ENOUGH_CASES = "not checked (not enough cases)"


@dataclass(frozen=True)
class PaperPlan:
    """Sizes of the study.

    Parameters
    ----------
    montecarlo_cases : int, default 1000
        Random rod settings of the Monte Carlo.
    seed : int, default 0
        Seed of the Monte Carlo draws.
    peak_forces_n : tuple of float
        Peak lateral forces of the peak-force study [N]: 2.5 to 30 kN in 2.5 kN steps.
    peak_force_rods_mm : tuple of float
        How much longer rods 2 and 3 are in the peak-force study [mm]; the
        largest is the main series, several let the report check whether
        dividing by e_diag reduces the scatter.
    peak_force_rates_n_per_s : tuple of float
        Loading rates of the peak-force study [N/s]; the first is the main
        series (0.5 kN/s: 20 kN in 40 s, a hand winch, MODEL.md section 12),
        the others are shown beside it (1333 N/s: the 20 kN pattern's ramp).
    """

    montecarlo_cases: int = 1000
    seed: int = 0
    peak_forces_n: tuple[float, ...] = tuple(2500.0 * k for k in range(1, 13))
    peak_force_rods_mm: tuple[float, ...] = (2.5, 3.7, 4.9)
    peak_force_rates_n_per_s: tuple[float, ...] = (500.0, DEFAULT_RATE)

    @classmethod
    def quick(cls, seed: int = 0) -> PaperPlan:
        """A reduced plan for smoke tests (well under a minute on two cores)."""
        return cls(
            montecarlo_cases=40,
            seed=seed,
            peak_forces_n=(5e3, 10e3, 20e3, 30e3),
            peak_force_rods_mm=(4.9,),
        )


@dataclass(frozen=True)
class Finding:
    """One statement of the paper checked against this run.

    Attributes
    ----------
    key : str
        Short identifier.
    paper : str
        What the paper found.
    lvsim : str
        What this run found, with its numbers.
    verdict : str
        ``"reproduced"``, ``"partly reproduced"``, ``"not reproduced"`` or
        ``"not checked"``.
    values : dict
        The numbers behind the verdict.
    """

    key: str
    paper: str
    lvsim: str
    verdict: str
    values: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PaperStudy:
    """Results of :func:`run_paper_study` (SI units; pressures [Pa], angles [deg]).

    ``vehicle`` ran the experiment-like parts (Monte Carlo, peak force),
    ``simulation_vehicle`` the simulation figures (Table 3, Fig. 4, 5).
    """

    vehicle: Vehicle
    plan: PaperPlan
    quick: bool
    table3: pd.DataFrame
    table3_correlation: dict
    loops: dict[int, dict[str, Any]]
    montecarlo: pd.DataFrame
    montecarlo_correlation: dict
    peak_force: pd.DataFrame
    findings: list[Finding]
    timings_s: dict[str, float]
    out_dir: Path | None = None
    files: tuple[str, ...] = ()
    simulation_vehicle: Vehicle | None = None

    @property
    def table3_vehicle(self) -> Vehicle:
        """The vehicle of Table 3 and Fig. 4, 5."""
        return self.simulation_vehicle if self.simulation_vehicle is not None else self.vehicle


# ----------------------------------------------------------------------------- analysis
def hysteresis_index(table: pd.DataFrame) -> np.ndarray:
    """How far each case's dP-force loop stays open: max |variation| / max |dP(peak) - dP(start)|.

    0 for a loop that returns to its start (an almost linear relation), up to
    about 1 when the pressure difference built up under load stays after
    unloading. Per row of a sweep table [-].
    """
    var = np.abs(table[["variation_pa_1", "variation_pa_2"]].to_numpy(float)).max(axis=1)
    swing = np.abs(
        table[["dp_peak_pa_1", "dp_peak_pa_2"]].to_numpy(float)
        - table[["dp_start_pa_1", "dp_start_pa_2"]].to_numpy(float)
    ).max(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(swing > 0.0, var / swing, np.nan)


def saturation_force(
    forces_n: Sequence[float],
    variation_pa: Sequence[float],
    fraction: float = SATURATION_FRACTION,
    slope_ratio: float = SATURATION_SLOPE_RATIO,
) -> float:
    """Peak force above which the variation stops growing (seed Fig. 8) [N].

    The candidate is the smallest force at which |variation| reaches
    ``fraction`` of its largest value. It counts as saturation only if the
    variation grows markedly slower above it than below it: the mean slope
    from the candidate to the largest force must be at most ``slope_ratio``
    times the mean slope from zero force to the candidate (a plateau has
    slope 0, a decline a negative one).

    Parameters
    ----------
    forces_n : sequence of float
        Peak lateral forces [N] (any order, > 0).
    variation_pa : sequence of float
        Variation amount at each force [Pa] (its magnitude is used).
    fraction : float, default 0.9
    slope_ratio : float, default 0.25

    Returns
    -------
    float
        The saturation force [N]; NaN when the variation is still growing at
        the largest force (no saturation in the range) or nothing is finite.
    """
    f = np.asarray(forces_n, dtype=float)
    v = np.abs(np.asarray(variation_pa, dtype=float))
    ok = np.isfinite(f) & np.isfinite(v)
    if not ok.any():
        return math.nan
    f, v = f[ok], v[ok]
    order = np.argsort(f, kind="stable")
    f, v = f[order], v[order]
    k = int(np.flatnonzero(v >= fraction * v.max())[0])
    if k == f.size - 1 or f[k] <= 0.0:
        return math.nan
    slope_below = v[k] / f[k]
    slope_above = (v[-1] - v[k]) / (f[-1] - f[k])
    return float(f[k]) if slope_above <= slope_ratio * slope_below else math.nan


def peak_force_cases(plan: PaperPlan) -> pd.DataFrame:
    """Case table of the peak-force study: rods 2 and 3 longer, each force of the plan."""
    rows = []
    n = 0
    for offset in plan.peak_force_rods_mm:
        for force in plan.peak_forces_n:
            n += 1
            rows.append(
                {
                    "case": n,
                    "label": f"rods 2, 3 +{offset:g} mm, {force / 1e3:g} kN",
                    "e1_mm": 0.0,
                    "e2_mm": float(offset),
                    "e3_mm": float(offset),
                    "e4_mm": 0.0,
                    "peak_force_n": float(force),
                }
            )
    return validate_cases(pd.DataFrame(rows))


def _add_peak_force_columns(table: pd.DataFrame, rate: float) -> pd.DataFrame:
    table = table.copy()
    table["rate_n_per_s"] = float(rate)
    table["rod_offset_mm"] = table["e2_mm"]
    table["peak_force_abs_n"] = table["peak_force_n"].abs()
    for b in (1, 2):
        with np.errstate(invalid="ignore", divide="ignore"):
            table[f"variation_per_e_diag_pa_per_deg_{b}"] = (
                table[f"variation_pa_{b}"] / table["e_diag_deg"]
            )
    return table


def _r(corr: Mapping, b: int, key: str) -> float:
    v = corr[f"bogie_{b}"][key]
    return math.nan if v is None else float(v)


def _fmt(x: float, spec: str = "+.3f") -> str:
    return "n/a" if x is None or not math.isfinite(x) else format(x, spec)


def _ok(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["status"] == "ok"]


def compare_with_paper(
    table3: pd.DataFrame,
    table3_correlation: Mapping,
    montecarlo: pd.DataFrame,
    montecarlo_correlation: Mapping,
    peak_force: pd.DataFrame,
) -> list[Finding]:
    """Check this run against each finding of the paper (MODEL.md section 10).

    Every verdict comes from the tables given here, with the thresholds
    named in this module (``STRONG_R``, ``WEAK_R``, ...).
    """
    findings = [
        _finding_correlation("table3", "the 11 conditions of Table 3", table3_correlation),
        _finding_correlation(
            "montecarlo",
            f"{int(_ok(montecarlo).shape[0])} random rod settings",
            montecarlo_correlation,
        ),
        _finding_hysteresis(table3),
        _finding_signs(table3, montecarlo, montecarlo_correlation),
        _finding_experiment(montecarlo_correlation),
        _finding_peak_force(peak_force),
        _finding_scatter(peak_force),
    ]
    return findings


def _n_cases(corr: Mapping) -> int:
    """The fewest cases behind the two bogies' correlations."""
    return min(int(corr[f"bogie_{b}"].get("n_cases") or 0) for b in (1, 2))


def _too_few(corr: Mapping) -> str | None:
    """Why a correlation gets no verdict (fewer than MIN_CORRELATION_CASES cases), or None."""
    n = _n_cases(corr)
    if n >= MIN_CORRELATION_CASES:
        return None
    return (
        f"Only {n} successful case(s): a correlation verdict needs at least "
        f"{MIN_CORRELATION_CASES} (r from two points is always +-1)."
    )


def _finding_correlation(key: str, what: str, corr: Mapping) -> Finding:
    rd = [_r(corr, b, "r_e_diag") for b in (1, 2)]
    rl = [_r(corr, b, "r_e_lr") for b in (1, 2)]
    few = _too_few(corr)
    if few is not None:
        return Finding(
            key=f"correlation_{key}",
            paper="The variation correlates strongly with the diagonal difference e_diag and "
            "weakly with the left/right difference e_LR (simulation, Fig. 5).",
            lvsim=f"Over {what}: {few}",
            verdict=NOT_ENOUGH_CASES,
            values={"r_e_diag": rd, "r_e_lr": rl, "n_cases": _n_cases(corr)},
        )
    strong = all(abs(x) >= STRONG_R for x in rd)
    weak = all(abs(x) < WEAK_R for x in rl)
    larger = all(abs(d) > abs(lr) for d, lr in zip(rd, rl, strict=True))
    if strong and weak:
        verdict = "reproduced"
    elif larger:
        verdict = "partly reproduced"
    else:
        verdict = "not reproduced"
    text = (
        f"Over {what}, the variation correlates with e_diag with r = {_fmt(rd[0])} (bogie 1) "
        f"and {_fmt(rd[1])} (bogie 2), and with e_LR with r = {_fmt(rl[0])} and {_fmt(rl[1])}. "
        f"The e_diag correlation is {'strong' if strong else 'not strong'} "
        f"(|r| {'>=' if strong else 'below'} {STRONG_R} on both bogies) and the e_LR one "
        f"{'weak' if weak else 'not weak'} (|r| {'<' if weak else '>='} {WEAK_R})."
    )
    return Finding(
        key=f"correlation_{key}",
        paper="The variation correlates strongly with the diagonal difference e_diag and "
        "weakly with the left/right difference e_LR (simulation, Fig. 5).",
        lvsim=text,
        verdict=verdict,
        values={"r_e_diag": rd, "r_e_lr": rl},
    )


def _finding_hysteresis(table3: pd.DataFrame) -> Finding:
    idx = dict(zip(table3["case"], hysteresis_index(table3), strict=True))
    var = {
        c: float(np.nanmax(np.abs([v1, v2])))
        for c, v1, v2 in zip(
            table3["case"], table3["variation_pa_1"], table3["variation_pa_2"], strict=True
        )
    }
    hyst = [idx.get(c, math.nan) for c in PAPER["hysteretic_cases"]]
    lin = [idx.get(c, math.nan) for c in PAPER["linear_cases"]]
    if not (np.all(np.isfinite(hyst)) and np.all(np.isfinite(lin))):
        return Finding("hysteresis", _HYST_PAPER, "Some Table 3 cases failed.", "not checked")
    ratio = min(hyst) / max(max(lin), 1e-12)
    verdict = "reproduced" if ratio >= HYSTERESIS_FACTOR else "not reproduced"
    text = (
        "Loop opening (max |variation| / max |dP change at peak|): "
        + ", ".join(f"no. {c}: {idx[c]:.2f}" for c in PAPER["hysteretic_cases"])
        + " against "
        + ", ".join(f"no. {c}: {idx[c]:.2f}" for c in PAPER["linear_cases"])
        + f" (largest variation {max(var[c] for c in PAPER['hysteretic_cases']) / 1e3:.1f} kPa "
        f"against at most {max(var[c] for c in PAPER['linear_cases']) / 1e3:.1f} kPa). "
        f"The cases the paper calls hysteretic stay open {ratio:.1f} times as wide as the "
        f"widest of the almost linear ones (criterion: {HYSTERESIS_FACTOR:g} times)."
    )
    return Finding(
        "hysteresis",
        _HYST_PAPER,
        text,
        verdict,
        {"index": {int(k): float(v) for k, v in idx.items()}, "ratio": ratio},
    )


_HYST_PAPER = (
    "One rod longer (no. 2) and rods 1 and 4 longer (no. 8) give a large hysteresis of dP "
    "against the lateral force; nominal, all rods equal and left/right differences "
    "(no. 1, 6, 7, 10) an almost linear relation (Fig. 4)."
)


def _finding_signs(table3: pd.DataFrame, mc: pd.DataFrame, mc_corr: Mapping) -> Finding:
    both = pd.concat([_ok(table3), _ok(mc)], ignore_index=True)
    diag = both[both["e_diag_deg"].abs() >= DIAGONAL_MIN_DEG]
    v1 = diag["variation_pa_1"].to_numpy(float)
    v2 = diag["variation_pa_2"].to_numpy(float)
    if v1.size == 0:
        return Finding("opposite_signs", _SIGN_PAPER, "No diagonal cases.", "not checked")
    share = float(np.mean(v1 * v2 < 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        imbalance = np.abs(v1 + v2) / (np.abs(v1) + np.abs(v2))
    median_imbalance = float(np.nanmedian(imbalance))
    r1, r2 = _r(mc_corr, 1, "r_e_diag"), _r(mc_corr, 2, "r_e_diag")
    # the paper's simulation text: in its cases 2 and 8 the 1st bogie's dP positive, the
    # 2nd's negative (section 4)
    cases = _ok(table3).set_index("case")
    named = [c for c in (2, 8) if c in cases.index]
    as_text = [
        bool(cases.loc[c, "variation_pa_1"] > 0 > cases.loc[c, "variation_pa_2"]) for c in named
    ]
    signs_text = ", ".join(
        f"no. {c}: {cases.loc[c, 'variation_pa_1'] / 1e3:+.1f} / "
        f"{cases.loc[c, 'variation_pa_2'] / 1e3:+.1f} kPa"
        for c in named
    )
    verdict = "reproduced" if share >= OPPOSITE_SIGN_SHARE and all(as_text) else "not reproduced"
    text = (
        f"In {share:.1%} of the {v1.size} cases with |e_diag| >= {DIAGONAL_MIN_DEG} deg the "
        "variation has opposite signs on the two bogies; the median of "
        f"|var_1 + var_2| / (|var_1| + |var_2|) is {median_imbalance:.3f}, so the two roll "
        "moments nearly cancel and the change is an internal force (diagonal two-point "
        f"support). A positive e_diag gives var_1 {'< 0' if r1 < 0 else '> 0'} and var_2 "
        f"{'> 0' if r2 > 0 else '< 0'} (longer rods hold their corners higher, MODEL.md "
        f"section 4). Table 3 {signs_text}: "
        + (
            "the 1st bogie positive and the 2nd negative, as the paper's simulation text "
            "reports for its cases 2 and 8."
            if all(as_text)
            else "not the signs the paper's simulation text reports for its cases 2 and 8 "
            "(1st bogie positive, 2nd negative)."
        )
    )
    return Finding(
        "opposite_signs",
        _SIGN_PAPER,
        text,
        verdict,
        {
            "share": share,
            "n": int(v1.size),
            "median_imbalance": median_imbalance,
            "cases_2_8_as_paper_text": as_text,
        },
    )


_SIGN_PAPER = (
    "The variation has opposite signs on the two bogies: the roll moments cancel, the "
    "change is an internal force, a diagonal two-point support (section 4)."
)


def _finding_experiment(mc_corr: Mapping) -> Finding:
    r = [_r(mc_corr, b, "r_e_diag") for b in (1, 2)]
    ref = PAPER["experiment_r_e_diag"]
    few = _too_few(mc_corr)
    if few is not None:
        return Finding(
            "experiment_correlation",
            "Experiment, 44 cases: the variation correlates with e_diag with r = -0.998 "
            "(bogie 1) and 0.997 (bogie 2) (Fig. 7).",
            f"Monte Carlo: {few}",
            NOT_ENOUGH_CASES,
            {"r_e_diag": r, "paper": list(ref), "n_cases": _n_cases(mc_corr)},
        )
    diff = [abs(a - b) for a, b in zip(r, ref, strict=True)]
    same_sign = all(np.sign(a) == np.sign(b) for a, b in zip(r, ref, strict=True))
    flipped = all(np.sign(a) == -np.sign(b) for a, b in zip(r, ref, strict=True))
    strength = [abs(abs(a) - abs(b)) for a, b in zip(r, ref, strict=True)]
    if same_sign and all(d <= 0.02 for d in diff):
        verdict = "reproduced"
    elif (same_sign or flipped) and all(abs(x) >= STRONG_R for x in r):
        verdict = "partly reproduced"
    else:
        verdict = "not reproduced"
    if flipped:
        signs = (
            " The signs are the opposite pattern: the experiment's lever angles come from "
            "displacement sensors whose sign the paper does not define, while lvsim's e_diag "
            "comes from the rod offsets (a longer rod positive, MODEL.md section 7); the "
            f"strengths |r| differ by {strength[0]:.3f} and {strength[1]:.3f}."
        )
    else:
        signs = ""
    text = (
        f"The Monte Carlo gives r(e_diag) = {_fmt(r[0])} and {_fmt(r[1])} against the "
        f"experiment's {ref[0]:+.3f} and {ref[1]:+.3f} ({PAPER['experiment_cases']} cases), a "
        f"difference of {diff[0]:.3f} and {diff[1]:.3f}.{signs} The assumed vehicle is not "
        "the paper's (its Tables 1 and 2 are not available), so only the sign and strength "
        "can be compared."
    )
    return Finding(
        "experiment_correlation",
        "Experiment, 44 cases: the variation correlates with e_diag with r = -0.998 "
        "(bogie 1) and 0.997 (bogie 2) (Fig. 7).",
        text,
        verdict,
        {"r_e_diag": r, "paper": list(ref), "difference": diff, "strength_difference": strength},
    )


def _main_rate(peak: pd.DataFrame) -> float | None:
    """The loading rate of the main series: the first rate of the study [N/s]."""
    if "rate_n_per_s" not in peak or peak.empty:
        return None
    return float(peak["rate_n_per_s"].iloc[0])


def _at_rate(peak: pd.DataFrame, rate: float | None) -> pd.DataFrame:
    if rate is None or "rate_n_per_s" not in peak:
        return peak
    return peak[peak["rate_n_per_s"] == rate]


def _main_series(peak: pd.DataFrame, rate: float | None = None) -> pd.DataFrame:
    """The largest rod offset at one rate (default: the main rate), by force."""
    ok = _ok(_at_rate(peak, _main_rate(peak) if rate is None else rate))
    if ok.empty:
        return ok
    main = ok["rod_offset_mm"].abs().max()
    return ok[ok["rod_offset_mm"].abs() == main].sort_values("peak_force_abs_n")


def _knee(series: pd.DataFrame) -> float:
    """Saturation force of one series (mean |variation| of the bogies) [N]; NaN if none."""
    f = series["peak_force_abs_n"].to_numpy(float)
    mag = 0.5 * (
        series["variation_pa_1"].abs().to_numpy(float)
        + series["variation_pa_2"].abs().to_numpy(float)
    )
    return saturation_force(f, mag) if f.size >= 3 else math.nan


def _finding_peak_force(peak: pd.DataFrame) -> Finding:
    series = _main_series(peak)
    if len(series) < 3:
        return Finding("saturation", _SAT_PAPER, "Too few successful cases.", "not checked")
    f = series["peak_force_abs_n"].to_numpy(float)
    mag = 0.5 * (
        series["variation_pa_1"].abs().to_numpy(float)
        + series["variation_pa_2"].abs().to_numpy(float)
    )
    f_sat = saturation_force(f, mag)
    saturates = math.isfinite(f_sat)
    vmax = float(mag.max())
    below = f <= (f_sat if saturates else f[-1])
    r_lin = pearson_r(f[below], mag[below]) if below.sum() >= 3 else math.nan
    last_share = float(mag[-1] / vmax) if vmax > 0 else math.nan
    f_max_var = float(f[int(np.argmax(mag))])
    linear = math.isfinite(r_lin) and r_lin >= LINEAR_R
    plateau = saturates and last_share >= PLATEAU_SHARE
    in_band = SATURATION_BAND_N[0] <= f_sat <= SATURATION_BAND_N[1]
    if linear and plateau and in_band:
        verdict = "reproduced"
    elif saturates:
        verdict = "partly reproduced"
    else:
        verdict = "not reproduced"
    offset = float(series["rod_offset_mm"].iloc[0])
    rate = _main_rate(peak)
    rates = sorted(set(peak["rate_n_per_s"])) if "rate_n_per_s" in peak else []
    knees = {r: _knee(_main_series(peak, r)) for r in rates}
    loading = f" at {rate / 1e3:.2g} kN/s" if rate is not None else ""
    beside = "".join(
        f" At {r / 1e3:.3g} kN/s the knee falls at "
        + (f"{k / 1e3:g} kN." if math.isfinite(k) else "no force of the range (no plateau).")
        for r, k in knees.items()
        if r != rate
    )
    if not saturates:
        text = (
            f"With rods 2 and 3 longer by {offset:g} mm, loaded{loading}, the mean "
            f"|variation| of the two bogies still grows at the largest force studied "
            f"({f[-1] / 1e3:g} kN, {mag[-1] / 1e3:.1f} kPa): no saturation in the range (the "
            f"paper: about {PAPER['saturation_force_n'] / 1e3:g} kN); r with the force "
            f"{_fmt(r_lin)}.{beside}"
        )
        return Finding(
            "saturation",
            _SAT_PAPER,
            text,
            verdict,
            {
                "saturation_force_n": None,
                "max_variation_pa": vmax,
                "r_below": r_lin,
                "rate_n_per_s": rate,
                "knees_n": {str(r): (k if math.isfinite(k) else None) for r, k in knees.items()},
            },
        )
    if plateau:
        after = (
            f"above it the variation stays on a plateau (at {f[-1] / 1e3:g} kN still "
            f"{last_share:.0%} of its largest value)."
        )
    else:
        after = (
            f"above it the variation is bounded but does not stay on a plateau: it is "
            f"largest at {f_max_var / 1e3:g} kN and falls to {last_share:.0%} of that at "
            f"{f[-1] / 1e3:g} kN."
        )
    text = (
        f"With rods 2 and 3 longer by {offset:g} mm, loaded{loading}, the mean |variation| "
        f"of the two bogies reaches {SATURATION_FRACTION:.0%} of its largest value "
        f"({vmax / 1e3:.1f} kPa) at "
        f"{f_sat / 1e3:g} kN (the saturation force; the paper: about "
        f"{PAPER['saturation_force_n'] / 1e3:g} kN). Below it the variation grows "
        + (
            f"almost linearly with the force (r = {r_lin:.3f});"
            if linear
            else f"with r = {_fmt(r_lin)} against the force (not almost linear);"
        )
        + f" {after}{beside}"
    )
    return Finding(
        "saturation",
        _SAT_PAPER,
        text,
        verdict,
        {
            "saturation_force_n": f_sat,
            "max_variation_pa": vmax,
            "force_at_max_n": f_max_var,
            "r_below": r_lin,
            "last_share": last_share,
            "rate_n_per_s": rate,
            "knees_n": {str(r): (k if math.isfinite(k) else None) for r, k in knees.items()},
        },
    )


_SAT_PAPER = (
    "Experiment, rods 2 and 3 longer: the variation grows almost linearly with the maximum "
    "lateral force below about 20 kN and saturates at and above 20 kN (Fig. 8)."
)


def _finding_scatter(peak: pd.DataFrame) -> Finding:
    ok = _ok(_at_rate(peak, _main_rate(peak)))
    paper = (
        "Dividing the variation by e_diag reduces its scatter (Fig. 8, right), so the "
        "variation per e_diag characterises a vehicle."
    )
    if ok["rod_offset_mm"].nunique() < 2:
        return Finding(
            "scatter",
            paper,
            "Only one rod offset was run (quick study): not checked.",
            "not checked",
        )
    raw, norm = [], []
    for _, group in ok.groupby("peak_force_abs_n"):
        if len(group) < 2:
            continue
        for b in (1, 2):
            v = group[f"variation_pa_{b}"].to_numpy(float)
            w = group[f"variation_per_e_diag_pa_per_deg_{b}"].to_numpy(float)
            if abs(v.mean()) > 0 and abs(w.mean()) > 0:
                raw.append(v.std() / abs(v.mean()))
                norm.append(w.std() / abs(w.mean()))
    if not raw:
        return Finding("scatter", paper, "Too few successful cases.", "not checked")
    cv_raw, cv_norm = float(np.mean(raw)), float(np.mean(norm))
    verdict = "reproduced" if cv_norm < cv_raw else "not reproduced"
    offsets = ", ".join(f"{x:g}" for x in sorted(ok["rod_offset_mm"].unique()))
    text = (
        f"Across rod offsets of {offsets} mm (rods 2 and 3), the scatter of the variation "
        f"at a given force (coefficient of variation, mean over forces and bogies) is "
        f"{cv_raw:.2f}; divided by e_diag it is {cv_norm:.2f}: "
        + ("smaller, as in the paper." if cv_norm < cv_raw else "not smaller.")
    )
    return Finding("scatter", paper, text, verdict, {"cv_raw": cv_raw, "cv_per_e_diag": cv_norm})


# ----------------------------------------------------------------------------- the study
def _loops(
    vehicle: Vehicle, cases: pd.DataFrame, settings: SweepSettings
) -> dict[int, dict[str, Any]]:
    """The time series behind the Table 3 rows (same settings: the same runs), for Fig. 4."""
    options = settings.options
    scenario = LateralLoadTest(
        peak_force=settings.peak_force, duration=settings.duration, end_window=settings.end_window
    )
    loops = {}
    for row in cases.itertuples(index=False):
        rods = tuple(float(getattr(row, c)) for c in ROD_COLUMNS)
        try:
            res = simulate(vehicle, scenario, rods, options)
        except Exception:  # the table row already records the failure
            continue
        loops[int(row.case)] = {
            "force_n": res.lateral_force,
            "dp_pa": res.pressure_differences,
            "dp_before_pa": res.dp_start(),
            "dp_after_pa": res.dp_end(),
            "title": f"no. {row.case}: {row.label} ({', '.join(f'{r:g}' for r in rods)} mm)",
        }
    return loops


def run_paper_study(
    out_dir: str | Path | None = None,
    *,
    quick: bool = False,
    vehicle: Vehicle | None = None,
    simulation_vehicle: Vehicle | None = None,
    plan: PaperPlan | None = None,
    workers: int | None = None,
    progress: bool = False,
    svg: bool = False,
) -> PaperStudy:
    """Run the paper's study and, with ``out_dir``, write figures, tables and report.html.

    Parameters
    ----------
    out_dir : str or Path, optional
        Output folder (created; earlier study files in it are replaced).
    quick : bool, default False
        Use :meth:`PaperPlan.quick` (40 Monte Carlo cases, 4 forces, one offset).
    vehicle : Vehicle, optional
        The vehicle of the experiment-like parts (Monte Carlo, peak force);
        default: the built-in ``default`` (the car as built). Given alone, it
        runs the simulation figures too.
    simulation_vehicle : Vehicle, optional
        The vehicle of Table 3 and Fig. 4, 5; default: the built-in ``seed``
        (the paper's model), or ``vehicle`` when that is given.
    plan : PaperPlan, optional
        Study sizes; overrides ``quick``.
    workers : int, optional
        Local worker processes of the sweeps (default: all cores).
    progress : bool, default False
        Progress bars on stderr.
    svg : bool, default False
        Also write each figure as SVG beside its PNG.

    Returns
    -------
    PaperStudy
    """
    t0 = time.perf_counter()
    if simulation_vehicle is None:
        simulation_vehicle = vehicle if vehicle is not None else Vehicle.seed()
    vehicle = vehicle if vehicle is not None else Vehicle.default()
    plan = plan if plan is not None else (PaperPlan.quick() if quick else PaperPlan())
    settings = SweepSettings()
    out = Path(out_dir) if out_dir is not None else None
    sweeps = out / "sweeps" if out is not None else None
    timings: dict[str, float] = {}

    def sweep(name: str, cases: pd.DataFrame, veh: Vehicle, case_settings: SweepSettings):
        t = time.perf_counter()
        res = run_sweep(
            cases,
            sweeps / name if sweeps is not None else None,
            vehicle=veh,
            settings=case_settings,
            workers=workers,
            overwrite=True,
            progress=progress,
            description=name,
        )
        timings[name] = time.perf_counter() - t
        return res

    t3 = sweep("table3", table3_cases(), simulation_vehicle, settings)
    t = time.perf_counter()
    loops = _loops(simulation_vehicle, t3.table, settings)
    timings["table3_loops"] = time.perf_counter() - t
    table3 = t3.table.copy()
    table3["hysteresis_index"] = hysteresis_index(table3)
    mc = sweep("montecarlo", random_cases(plan.montecarlo_cases, seed=plan.seed), vehicle, settings)
    parts = []
    for rate in plan.peak_force_rates_n_per_s:
        name = f"peak_force_{rate:.0f}_n_per_s"
        pf = sweep(name, peak_force_cases(plan), vehicle, SweepSettings(rate=float(rate)))
        parts.append(_add_peak_force_columns(pf.table, rate))
    peak = pd.concat(parts, ignore_index=True)
    findings = compare_with_paper(table3, t3.correlation, mc.table, mc.correlation, peak)
    study = PaperStudy(
        vehicle=vehicle,
        plan=plan,
        quick=plan == PaperPlan.quick(plan.seed),
        table3=table3,
        table3_correlation=t3.correlation,
        loops=loops,
        montecarlo=mc.table,
        montecarlo_correlation=mc.correlation,
        peak_force=peak,
        findings=findings,
        timings_s=timings,
        out_dir=out,
        simulation_vehicle=simulation_vehicle,
    )
    if out is None:
        return study
    files = write_study(study, out, compute_time_s=time.perf_counter() - t0, svg=svg)
    timings["total"] = time.perf_counter() - t0
    return PaperStudy(**{**study.__dict__, "files": tuple(files), "timings_s": timings})


# ----------------------------------------------------------------------------- output
_FIGURES = {
    "fig4_loops.png": "Fig. 4: pressure difference against lateral force, Table 3 conditions",
    "fig5_indicators.png": "Fig. 5: variation against e_LR and e_diag, Table 3 conditions",
    "fig_montecarlo.png": "Monte Carlo: variation against e_LR and e_diag, random rods",
    "fig8_peak_force.png": "Fig. 8: variation and variation / e_diag against the peak force, "
    "main loading rate",
    "fig8_rates.png": "Fig. 8 at each loading rate: the largest rod offset",
}


def _kpa_table(table: pd.DataFrame, columns: Sequence[str]) -> pd.DataFrame:
    """Display copy: pressures in kPa (column names say so), selected columns."""
    out = pd.DataFrame()
    for col in columns:
        if col not in table:
            continue
        if col.endswith("_pa_1") or col.endswith("_pa_2"):
            out[col.replace("_pa_", "_kpa_")] = table[col] / 1e3
        elif "_pa_per_deg_" in col:
            out[col.replace("_pa_per_deg_", "_kpa_per_deg_")] = table[col] / 1e3
        elif col == "peak_force_abs_n":
            out["peak_force_kn"] = table[col] / 1e3
        else:
            out[col] = table[col]
    return out


def _correlation_frame(corrs: Mapping[str, Mapping]) -> pd.DataFrame:
    rows = []
    for study, corr in corrs.items():
        for b in (1, 2):
            c = corr[f"bogie_{b}"]
            rows.append(
                {
                    "study": study,
                    "bogie": b,
                    "r_e_diag": c["r_e_diag"],
                    "r_e_lr": c["r_e_lr"],
                    "slope_pa_per_deg": c["slope_pa_per_deg"],
                    "n_cases": c["n_cases"],
                }
            )
    return pd.DataFrame(rows)


def _vehicle_frame(vehicle: Vehicle, table3_vehicle: Vehicle | None = None) -> pd.DataFrame:
    """Every parameter: ``value`` of the experiment-like parts' vehicle and, if given,
    ``value_table3`` of the simulation figures' vehicle."""
    others = {"value_table3": table3_vehicle} if table3_vehicle is not None else None
    return report.vehicle_parameter_table(vehicle, others)


def _figures(study: PaperStudy) -> dict[str, Any]:
    loops = [study.loops[c] for c in sorted(study.loops)]
    return {
        "fig4_loops.png": plots.plot_dp_force_loops(loops) if loops else None,
        "fig5_indicators.png": plots.plot_variation_vs_indicators(
            study.table3, study.table3_correlation
        ),
        "fig_montecarlo.png": plots.plot_variation_vs_indicators(
            study.montecarlo, study.montecarlo_correlation
        ),
        "fig8_peak_force.png": plots.plot_variation_vs_peak_force(
            _at_rate(study.peak_force, _main_rate(study.peak_force)),
            group="rod_offset_mm",
            group_label=lambda v: f"rods 2, 3 +{v:g} mm",
        ),
        "fig8_rates.png": plots.plot_variation_vs_peak_force(
            _largest_offset(study.peak_force),
            group="rate_n_per_s",
            group_label=lambda v: f"{v / 1e3:.3g} kN/s",
        ),
    }


def _largest_offset(peak: pd.DataFrame) -> pd.DataFrame:
    if peak.empty:
        return peak
    return peak[peak["rod_offset_mm"].abs() == peak["rod_offset_mm"].abs().max()]


def write_study(
    study: PaperStudy, out: Path, compute_time_s: float | None = None, *, svg: bool = False
) -> list[str]:
    """Write the figures (PNG), tables (CSV, JSON) and ``report.html`` of a study to ``out``.

    The PNGs are at :data:`lvsim.output.report.PRINT_DPI`; with ``svg`` each figure
    is also written as SVG beside its PNG. Returns the names of the files
    written (relative to ``out``).
    """
    out.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    pngs: dict[str, bytes] = {}
    for name, fig in _figures(study).items():
        if fig is None:
            continue
        pngs[name] = report.save_figure(fig, out / name, svg=svg)
        written.append(name)
        if svg:
            written.append(str(Path(name).with_suffix(".svg")))
    correlations = _correlation_frame(
        {"table3": study.table3_correlation, "montecarlo": study.montecarlo_correlation}
    )
    findings = pd.DataFrame(
        [
            {"finding": f.key, "verdict": f.verdict, "paper": f.paper, "lvsim": f.lvsim}
            for f in study.findings
        ]
    )
    tables = {
        "table3.csv": study.table3,
        "montecarlo.csv": study.montecarlo,
        "peak_force.csv": study.peak_force,
        "correlations.csv": correlations,
        "findings.csv": findings,
        "vehicle_parameters.csv": _vehicle_frame(study.vehicle, study.table3_vehicle),
    }
    for name, table in tables.items():
        table.to_csv(out / name, index=False)
        written.append(name)
    (out / "findings.json").write_text(
        json.dumps(
            {
                f.key: {"verdict": f.verdict, "lvsim": f.lvsim, "values": _jsonable(f.values)}
                for f in study.findings
            },
            indent=2,
        )
        + "\n",
        encoding="utf-8",
    )
    written.append("findings.json")
    study.vehicle.to_toml(out / "vehicle.toml")
    written.append("vehicle.toml")
    study.table3_vehicle.to_toml(out / "vehicle_table3.toml")
    written.append("vehicle_table3.toml")
    page = _report_html(study, pngs, correlations, findings, compute_time_s)
    (out / "report.html").write_text(page, encoding="utf-8")
    written.append("report.html")
    return written


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


# Short names of the findings for the summary table: (what is checked, what the paper says).
_FINDING_LABELS = {
    "correlation_table3": (
        "Table 3: variation follows e_diag, not e_LR",
        "strong with e_diag, weak with e_LR",
    ),
    "correlation_montecarlo": (
        "Monte Carlo: variation follows e_diag, not e_LR",
        "strong with e_diag, weak with e_LR",
    ),
    "hysteresis": ("Hysteresis of no. 2 and 8", "large; no. 1, 6, 7, 10 almost linear"),
    "opposite_signs": ("Opposite signs on the two bogies", "opposite (diagonal support)"),
    "experiment_correlation": (
        "The experiment's r(e_diag)",
        f"{PAPER['experiment_r_e_diag'][0]:+.3f} / {PAPER['experiment_r_e_diag'][1]:+.3f} "
        f"({PAPER['experiment_cases']} cases)",
    ),
    "saturation": (
        "Saturation with the peak force",
        f"about {PAPER['saturation_force_n'] / 1e3:g} kN",
    ),
    "scatter": ("Variation / e_diag has less scatter", "less scatter"),
}


def _pair(values: Any, spec: str = "+.3f") -> str:
    """``"a / b"`` of two numbers (bogie 1 / bogie 2); ``"n/a"`` for missing ones."""
    try:
        return " / ".join(_fmt(float(v), spec) for v in values)
    except (TypeError, ValueError):
        return "n/a"


def _key_number(f: Finding) -> str:
    """The finding's key number(s), short, for the summary table."""
    v = f.values or {}
    try:
        if f.key.startswith("correlation_"):
            return f"r(e_diag) {_pair(v['r_e_diag'])}; r(e_LR) {_pair(v['r_e_lr'], '+.2f')}"
        if f.key == "hysteresis":
            return f"{_fmt(v['ratio'], '.1f')} x as open as the linear ones"
        if f.key == "opposite_signs":
            return f"{_fmt(v['share'] * 100, '.1f')} % of {v['n']} diagonal cases"
        if f.key == "experiment_correlation":
            return f"r(e_diag) {_pair(v['r_e_diag'])}"
        if f.key == "saturation":
            knees = v.get("knees_n", {})
            text = f"{_fmt(v['saturation_force_n'] / 1e3, 'g')} kN"
            others = [
                f"{_fmt(knee / 1e3, 'g')} kN at {float(rate) / 1e3:.3g} kN/s"
                for rate, knee in knees.items()
                if float(rate) != v.get("rate_n_per_s")
            ]
            rate = v.get("rate_n_per_s")
            if rate is not None:
                text += f" at {float(rate) / 1e3:.3g} kN/s"
            return "; ".join([text, *others])
        if f.key == "scatter":
            return f"CV {_fmt(v['cv_raw'], '.2f')} -> {_fmt(v['cv_per_e_diag'], '.2f')}"
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        pass
    return ""


def _summary_rows(study: PaperStudy) -> list[dict[str, str]]:
    """One row per finding: what is checked, this run's key number, the paper's, the verdict."""
    rows = []
    for f in study.findings:
        check, paper_says = _FINDING_LABELS.get(f.key, (f.key.replace("_", " "), ""))
        rows.append(
            {
                "check": check,
                "this run": _key_number(f) or "see below",
                "paper": paper_says,
                "verdict": f.verdict,
            }
        )
    return rows


# Order of the figures in the report: the correlations first (the paper's main result).
_REPORT_ORDER = (
    "fig5_indicators.png",
    "fig_montecarlo.png",
    "fig8_peak_force.png",
    "fig8_rates.png",
    "fig4_loops.png",
)


def _report_html(
    study: PaperStudy,
    pngs: Mapping[str, bytes],
    correlations: pd.DataFrame,
    findings: pd.DataFrame,
    compute_time_s: float | None,
) -> str:
    from lvsim._version import __version__

    figures = [
        report.ReportFigure(pngs[name], caption=_FIGURES[name], id=Path(name).stem)
        for name in _REPORT_ORDER
        if name in pngs
    ]
    not_drawn = [
        f"{_FIGURES[name]}: not drawn (no successful case)."
        for name in _REPORT_ORDER
        if name not in pngs
    ]
    counts = {v: int((findings["verdict"] == v).sum()) for v in findings["verdict"].unique()}
    overview = (
        f"{len(study.findings)} findings of the paper checked: "
        + ", ".join(f"{n} {v}" for v, n in counts.items())
        + "; every verdict computed from this run's numbers (in full below)."
    )
    plain: list[Any] = []
    for f in study.findings:
        plain.append(
            report.RawHtml(
                f"<p><b>{html.escape(f.key.replace('_', ' '))}: {html.escape(f.verdict)}.</b> "
                f"<i>Paper:</i> {html.escape(f.paper)} <i>lvsim:</i> {html.escape(f.lvsim)}</p>"
            )
        )
    plain.append(
        "Thresholds: strong |r| >= "
        f"{STRONG_R}, weak |r| < {WEAK_R}; hysteretic loops at least {HYSTERESIS_FACTOR:g} "
        f"times as open as the linear ones; opposite signs in at least "
        f"{OPPOSITE_SIGN_SHARE:.0%} of the cases with |e_diag| >= {DIAGONAL_MIN_DEG} deg; "
        f"saturation force where |variation| first reaches {SATURATION_FRACTION:.0%} of its "
        f"maximum and then grows at most {SATURATION_SLOPE_RATIO:g} times as fast as below "
        f"it, agreeing with the paper within {SATURATION_BAND_N[0] / 1e3:g}-"
        f"{SATURATION_BAND_N[1] / 1e3:g} kN, almost linear below it for r >= {LINEAR_R}, a "
        f"plateau if the last force keeps {PLATEAU_SHARE:.0%} of the maximum."
    )
    t3_cols = [
        "case",
        "label",
        *ROD_COLUMNS,
        "e_lr_deg",
        "e_diag_deg",
        "dp_start_pa_1",
        "dp_start_pa_2",
        "dp_peak_pa_1",
        "dp_peak_pa_2",
        "dp_end_pa_1",
        "dp_end_pa_2",
        "variation_pa_1",
        "variation_pa_2",
        "hysteresis_index",
        "valve_openings",
        "status",
    ]
    mc = study.montecarlo
    mc_ok = _ok(mc)
    mc_stats = pd.DataFrame(
        [
            {
                "cases": len(mc),
                "ok": len(mc_ok),
                "failed": len(mc) - len(mc_ok),
                "seed": study.plan.seed,
                "rod range mm": f"+-{4.9:g}",
                "e_diag min deg": mc_ok["e_diag_deg"].min(),
                "e_diag max deg": mc_ok["e_diag_deg"].max(),
                "variation_1 min kPa": mc_ok["variation_pa_1"].min() / 1e3,
                "variation_1 max kPa": mc_ok["variation_pa_1"].max() / 1e3,
                "variation_2 min kPa": mc_ok["variation_pa_2"].min() / 1e3,
                "variation_2 max kPa": mc_ok["variation_pa_2"].max() / 1e3,
            }
        ]
    )
    failed = mc[mc["status"] != "ok"]
    pf_cols = [
        "rate_n_per_s",
        "rod_offset_mm",
        "peak_force_abs_n",
        "e_diag_deg",
        "variation_pa_1",
        "variation_pa_2",
        "variation_per_e_diag_pa_per_deg_1",
        "variation_per_e_diag_pa_per_deg_2",
        "status",
    ]
    timing = ", ".join(f"{k} {v:.1f} s" for k, v in study.timings_s.items())
    if compute_time_s is not None:
        timing += f"; whole study {compute_time_s:.1f} s"
    plan = study.plan
    what = (
        f"lvsim paper, {'quick' if study.quick else 'full'} study: the 11 Table 3 conditions, "
        f"{plan.montecarlo_cases} Monte Carlo cases, {len(plan.peak_forces_n)} peak forces x "
        f"{len(plan.peak_force_rods_mm)} rod offset(s) x "
        f"{len(plan.peak_force_rates_n_per_s)} loading rates"
    )
    vehicles = (
        f"Table 3, Fig. 4, 5: {study.table3_vehicle.name}; Monte Carlo, peak force: "
        f"{study.vehicle.name}"
        if study.table3_vehicle != study.vehicle
        else study.vehicle.name
    )
    sections = [
        ("Comparison with the paper", plain),
        (
            "Vehicles",
            [
                f"Table 3, Fig. 4 and Fig. 5 (the paper's simulation): "
                f"{study.table3_vehicle.name}. Monte Carlo and peak-force study (the paper's "
                f"experiment): {study.vehicle.name}. The paper's Tables 1 and 2 are not "
                "available; the built-in vehicles are assumed ones (MODEL.md sections 8 and "
                "12). Stationary lateral-force test; Table 3 and the Monte Carlo with the "
                "force pattern 0 N to 10 s, ramp to the peak by 25 s, hold to 100 s, ramp to 0 "
                "by 115 s, 200 s in all; the peak-force study at constant loading rates "
                f"({', '.join(f'{r:.0f}' for r in study.plan.peak_force_rates_n_per_s)} N/s; "
                "10 s at rest, ramp, 75 s hold, ramp, 85 s at rest). The dP end value is the "
                f"mean of the last {SweepSettings().end_window:g} s. SI units. Every parameter "
                "of both vehicles is in the table at the end of this page.",
            ],
        ),
        (
            "Table 3: the 11 rod conditions (Fig. 4, Fig. 5)",
            [
                "Results per case (pressures in kPa; e > 0 is a longer rod, MODEL.md section 4):",
                _kpa_table(study.table3, t3_cols),
            ],
        ),
        (
            "Correlations",
            [
                "Pearson r of the variation with e_diag and with e_LR, and the least-squares "
                "slope of the variation against e_diag [Pa/deg], per bogie:",
                correlations,
            ],
        ),
        (
            f"Monte Carlo: {len(mc)} random rod settings",
            [
                mc_stats,
                report.RawHtml('<p>Every case: <a href="montecarlo.csv">montecarlo.csv</a>.</p>'),
                *(
                    [
                        f"{len(failed)} failed; first: case {failed.iloc[0]['case']}: "
                        f"{failed.iloc[0]['message']}"
                    ]
                    if len(failed)
                    else []
                ),
            ],
        ),
        (
            "Peak-force study (Fig. 8): rods 2 and 3 longer, constant loading rate",
            [_kpa_table(study.peak_force, pf_cols)],
        ),
        (
            "Run",
            [
                f"lvsim {__version__}; {'quick' if study.quick else 'full'} study; "
                f"Monte Carlo {study.plan.montecarlo_cases} cases, seed {study.plan.seed}; "
                f"peak forces {', '.join(f'{x / 1e3:g}' for x in study.plan.peak_forces_n)} "
                f"kN; offsets {', '.join(f'{x:g}' for x in study.plan.peak_force_rods_mm)} mm. "
                f"Wall time: {timing}.",
                "Files next to this page: the figures (PNG), table3.csv, montecarlo.csv, "
                "peak_force.csv, correlations.csv, findings.csv/json, vehicle_parameters.csv, "
                "vehicle.toml (Monte Carlo, peak force), vehicle_table3.toml (Table 3), and "
                "the sweeps (sweeps/*/cases.parquet, correlation.json).",
            ],
        ),
    ]
    return report.render_report(
        "lvsim: the paper's study of LV rod settings",
        what=what,
        vehicle=vehicles,
        summary=_summary_rows(study),
        summary_notes=[overview, *not_drawn],
        figures=figures,
        sections=sections,
        parameters=[
            "Every parameter (SI units). value: Monte Carlo and peak force "
            f"({study.vehicle.name}); value_table3: Table 3 ({study.table3_vehicle.name}).",
            _vehicle_frame(study.vehicle, study.table3_vehicle),
        ],
        parameters_heading="Vehicle parameters",
    )
