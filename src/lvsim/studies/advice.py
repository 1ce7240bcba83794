"""Rod adjustment advice: which LV rod to turn, by how much, and what it will change.

Pipeline (``lvsim advise``)::

    records / levers / heights / rods -> estimate (rod_estimate) -> change -> model check

1. **Estimate** the rod offsets e and what the inputs identify
   (:func:`lvsim.studies.rod_estimate.estimate_rods`; records through the ``analyze``
   reader: the lever readings and pressures over the rest before loading and
   over the final end window, each rest with its own body pose).
2. **Change.** The warp variation is driven by the warp combination
   w = e1 - e2 - e3 + e4 (e_diag = w / (2 L)); the change dE solves the small
   quadratic programme

       min  K (d . (e + dE))^2 [+ K (c_LR . (e + dE))^2 + K (c_FR . (e + dE))^2] + |dE|^2
       s.t. sum(dE) = 0                                 (mean ride height kept)
            |l_r,i - dE_i| <= d_z - margin  for every rest state r  (levers inside)
            |dE_i| <= max_change

   with d = (1, -1, -1, 1), K = 1e4 (the target terms dominate; |dE|^2 picks
   the smallest change among equals) and l_r the lever readings at rest (after
   the change a lever reads l - dE until the valves act). The bracketed terms
   (left/right and front/rear, which move the warp variation by up to ~2 kPa
   through the valves' timing) are a second candidate, used only where the
   inputs identify those combinations. The change is rounded per rod to
   ``turn_resolution`` turns of the thread (``pitch``; turns = dE / pitch) by
   trying the neighbouring steps of every rod (16 combinations) against the
   same objective and constraints.
3. **Model check.** Each candidate is simulated at the design forces (default
   5, 15, 30 kN) and at the reference force (20 kN); the one with the smallest
   mean |warp variation| is kept. A car already within the targets
   (|e_diag| <= 0.15 deg and |warp variation| <= 3 kPa at every force), or
   one no candidate improves, gets ``none``: the advice never makes a car worse.
4. **Uncertainty.** A Monte Carlo over the estimate (``n_samples`` draws of e
   from its posterior, seeded) simulates every draw before and after the
   change at the reference force: 90 % bands of e_diag, e_LR, the warp
   variation and the worst axle imbalance.

All simulations run through the sweep machinery (:func:`lvsim.studies.sweep.run_sweep`).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lvsim.analysis import window_mean
from lvsim.errors import AdviceError
from lvsim.model.params import Vehicle
from lvsim.scenarios.simulation import SolverOptions
from lvsim.studies.rod_estimate import (
    COMBINATIONS,
    LEVER_ZERO_STD_MM,
    RestObservation,
    RodEstimate,
    dead_zone_mm,
    estimate_rods,
)

__all__ = [
    "Advice",
    "AdviceError",
    "AdviceSettings",
    "RecordCheck",
    "advise",
    "check_heights",
    "check_levers",
    "rests_from_records",
]

_D = np.array([1.0, -1.0, -1.0, 1.0])
_K = 1e4
#: Tolerance on a lever reading at rest beyond the dead zone before it is refused [mm].
LEVER_OUTSIDE_TOLERANCE_MM = 0.5
#: Largest body corner height against nominal accepted [mm] (air spring travel).
MAX_HEIGHT_MM = 60.0
#: Largest warp of measured body corner heights a rigid body allows [mm] (~7 sigma).
MAX_HEIGHT_WARP_MM = 2.0


@dataclass(frozen=True)
class AdviceSettings:
    """How the advice is computed.

    Parameters
    ----------
    pitch_mm : float, default 1.5
        Turnbuckle thread pitch [mm per turn].
    max_change_mm : float, default 10.0
        Largest change of one rod [mm].
    turn_resolution : float, default 0.25
        Rounding step of the turns (a quarter turn).
    margin_mm : float, default 1.0
        Margin of every lever at rest from the dead zone's edge [mm].
    target_e_diag_deg, target_warp_pa : float
        Targets of a good car: |e_diag| [deg] and |warp variation| [Pa].
    design_forces_n : tuple of float
        Lateral loads the expected warp variation is evaluated at [N].
    reference_force_n : float
        Load of the before/after prediction and its Monte Carlo [N].
    n_samples : int, default 16
        Monte Carlo draws over the estimate.
    seed : int, default 0
        Seed of the draws.
    duration_s : float, optional
        Simulated time of each case [s] (default: the 200 s pattern).
    rate_n_per_s : float, optional
        Constant loading rate [N/s] instead of the default pattern.
    options : SolverOptions
    """

    pitch_mm: float = 1.5
    max_change_mm: float = 10.0
    turn_resolution: float = 0.25
    margin_mm: float = 1.0
    target_e_diag_deg: float = 0.15
    target_warp_pa: float = 3000.0
    design_forces_n: tuple[float, ...] = (5e3, 15e3, 30e3)
    reference_force_n: float = 20e3
    n_samples: int = 16
    seed: int = 0
    duration_s: float | None = None
    rate_n_per_s: float | None = None
    options: SolverOptions = field(default_factory=SolverOptions)

    def __post_init__(self) -> None:
        checks = (
            ("pitch_mm", 0.0, 20.0, "mm per turn"),
            ("max_change_mm", 0.0, 50.0, "mm"),
            ("turn_resolution", 0.0, 1.0, "turn"),
            ("target_e_diag_deg", 0.0, 10.0, "deg"),
            ("target_warp_pa", 0.0, 1e6, "Pa"),
        )
        for name, lo, hi, unit in checks:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and lo < v <= hi):
                raise AdviceError(f"{name} = {v!r} {unit}: must be > {lo:g} and <= {hi:g}")
        if not (math.isfinite(self.margin_mm) and 0.0 <= self.margin_mm < 5.0):
            raise AdviceError(f"margin_mm = {self.margin_mm!r} mm: must be within [0, 5)")
        if not isinstance(self.n_samples, int) or not 2 <= self.n_samples <= 10_000:
            raise AdviceError(f"n_samples = {self.n_samples!r}: must be an integer 2 .. 10000")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise AdviceError(f"seed = {self.seed!r}: must be an integer >= 0")
        forces = (*self.design_forces_n, self.reference_force_n)
        if not all(math.isfinite(f) and f != 0.0 for f in forces):
            raise AdviceError("design and reference forces must be finite and non-zero [N]")

    @property
    def step_mm(self) -> float:
        """Rounding step of a rod change, pitch * turn_resolution [mm]."""
        return self.pitch_mm * self.turn_resolution

    def sweep_settings(self):
        """The :class:`lvsim.studies.sweep.SweepSettings` of every simulated case."""
        from lvsim.studies.sweep import SweepSettings

        return SweepSettings(
            peak_force=self.reference_force_n,
            duration=self.duration_s,
            rate=self.rate_n_per_s,
            options=self.options,
        )


def check_levers(vehicle: Vehicle, levers_mm: Sequence[float], what: str = "--levers") -> None:
    """Refuse lever readings that cannot be readings at rest (outside the dead zone)."""
    dz = dead_zone_mm(vehicle)
    for k, value in enumerate(levers_mm, start=1):
        if not math.isfinite(value):
            raise AdviceError(f"{what}: lever {k} = {value} is not a finite number (mm)")
        if abs(value) > dz + LEVER_OUTSIDE_TOLERANCE_MM:
            raise AdviceError(
                f"{what}: lever {k} reads {value:+.2f} mm, outside the dead zone +-{dz:.2f} mm: "
                "its LV would still be filling or exhausting, so the car is not at rest; "
                "measure again after the valves have settled (or check the sensor's sign/zero)"
            )


def check_heights(heights_mm: Sequence[float], what: str = "--heights") -> None:
    """Refuse corner heights a rigid car body at rest cannot have."""
    z = np.asarray(heights_mm, dtype=float)
    for k, value in enumerate(z, start=1):
        if not math.isfinite(value):
            raise AdviceError(f"{what}: corner {k} = {value} is not a finite number (mm)")
        if abs(value) > MAX_HEIGHT_MM:
            raise AdviceError(
                f"{what}: corner {k} = {value:+.1f} mm against nominal is impossible: at most "
                f"+-{MAX_HEIGHT_MM:g} mm (the air spring's travel); heights are in mm"
            )
    warp = float(_D @ z)
    if abs(warp) > MAX_HEIGHT_WARP_MM:
        raise AdviceError(
            f"{what}: corner heights with z1 - z2 - z3 + z4 = {warp:+.2f} mm are impossible for "
            f"a rigid car body on a level track (at most +-{MAX_HEIGHT_WARP_MM:g} mm of "
            "measurement error); check the corner numbering (1 bogie 1 left, 2 bogie 1 right, "
            "3 bogie 2 left, 4 bogie 2 right)"
        )


# ----------------------------------------------------------------------------- records
@dataclass(frozen=True)
class RecordCheck:
    """A record's measured warp variation against the model's at the estimated rods.

    Attributes
    ----------
    name : str
    peak_force_n : float
    measured_warp_pa, predicted_warp_pa : float
        (var_1 - var_2) / 2 measured and simulated [Pa].
    time_s, force_n, dp_pa : arrays
        The record's re-zeroed force [N] and dP per bogie (n, 2) [Pa], for the loops.
    """

    name: str
    peak_force_n: float
    measured_warp_pa: float
    predicted_warp_pa: float
    time_s: np.ndarray
    force_n: np.ndarray
    dp_pa: np.ndarray


def _lever_stats(rec, t: np.ndarray, t0: float, t1: float, lever_length: float) -> tuple:
    mean, std = np.empty(4), np.empty(4)
    inside = (t >= t0) & (t <= t1)
    for k in range(1, 5):
        col = rec.lever_channel(k)
        v = rec.data[col].to_numpy(float)
        if not col.endswith("_mm"):
            v = np.radians(v) * lever_length * 1e3
        mean[k - 1] = float(window_mean(t, v, t0, t1))
        n = max(int(inside.sum()), 1)
        stat = float(np.std(v[inside])) / math.sqrt(n) if n > 1 else 0.0
        std[k - 1] = math.hypot(stat, LEVER_ZERO_STD_MM)
    return mean, std


def rests_from_records(
    paths: Sequence[str | Path],
    vehicle: Vehicle,
    mapping: Any = None,
    end_window: float = 10.0,
) -> tuple[list[RestObservation], list[Any]]:
    """Rest observations of measured records (the ``analyze`` reader and its checks).

    Each record gives two rest states: the rest before loading and the final
    end window, with the mean lever readings [mm], their standard deviations
    (the sample scatter over the window and :data:`LEVER_ZERO_STD_MM`) and the
    mean pressures (frames, Eq. 3 of :mod:`lvsim.studies.rod_estimate`).

    Returns
    -------
    rests : list of RestObservation
    analyses : list of lvsim.measured.RecordAnalysis
    """
    from lvsim import measured
    from lvsim.measured.mapping import _as_mapping

    lever_length = vehicle.leveling_valve.lever_length
    m = _as_mapping(mapping) if mapping is not None else None
    rests: list[RestObservation] = []
    analyses = []
    for p in paths:
        rec = measured.read_record(p, m)
        an = measured.analyze_record(
            rec, end_window, lever_length, m.phases if m is not None else None
        )
        t = rec.time_s
        ph = an.phases
        for label, (t0, t1) in (
            ("before loading", (ph.t_start_s, ph.t_load_start_s)),
            ("after the test", (ph.t_end_s - end_window, ph.t_end_s)),
        ):
            levers, std = _lever_stats(rec, t, t0, t1, lever_length)
            check_levers(vehicle, levers, f"{rec.source} ({label})")
            p_mean = np.asarray(window_mean(t, rec.pressures_pa, t0, t1), dtype=float)
            rests.append(
                RestObservation(
                    label=f"{rec.name}: {label}",
                    levers_mm=levers,
                    levers_std_mm=std,
                    pressures_pa=p_mean,
                    settled=label == "before loading",
                )
            )
        analyses.append(an)
    return rests, analyses


# ----------------------------------------------------------------------------- change
def _bounds(
    rest_levers: Sequence[np.ndarray], dz: float, settings: AdviceSettings
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Per-rod bounds of dE: |l - dE| <= dz - margin at every rest, |dE| <= max_change."""
    lo = np.full(4, -settings.max_change_mm)
    hi = np.full(4, settings.max_change_mm)
    notes = []
    for levers in rest_levers:
        lo = np.maximum(lo, levers - (dz - settings.margin_mm))
        hi = np.minimum(hi, levers + (dz - settings.margin_mm))
    for i in range(4):
        if lo[i] > hi[i]:  # the rests ask for more than one band: keep inside the dead zone
            notes.append(
                f"rod {i + 1}: its lever readings at the rest states differ by more than the "
                f"dead zone less the margin; only the dead zone itself is kept"
            )
            lo[i] = max(-settings.max_change_mm, max(r[i] - dz for r in rest_levers))
            hi[i] = min(settings.max_change_mm, min(r[i] + dz for r in rest_levers))
            if lo[i] > hi[i]:
                lo[i] = hi[i] = 0.0
    return lo, hi, notes


def _objective(
    delta: np.ndarray, rods: np.ndarray, targets: Sequence[np.ndarray]
) -> tuple[float, np.ndarray]:
    f = float(delta @ delta)
    g = 2.0 * delta
    for c in targets:
        r = float(c @ (rods + delta))
        f += _K * r * r
        g = g + 2.0 * _K * r * c
    return f, g


def _solve_change(
    rods: np.ndarray, targets: Sequence[np.ndarray], lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """The quadratic programme of the module docstring (SLSQP; 4 unknowns)."""
    from scipy.optimize import minimize

    x0 = np.clip(np.zeros(4), lo, hi)
    res = minimize(
        lambda x: _objective(x, rods, targets),
        x0,
        jac=True,
        method="SLSQP",
        bounds=list(zip(lo, hi, strict=True)),
        constraints=[{"type": "eq", "fun": lambda x: x.sum(), "jac": lambda x: np.ones(4)}],
        options={"maxiter": 200, "ftol": 1e-12},
    )
    return np.clip(res.x, lo, hi)


def _round_change(
    delta: np.ndarray,
    rods: np.ndarray,
    targets: Sequence[np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
    step: float,
    max_change: float,
) -> np.ndarray:
    """Round each rod to whole steps: the best of the 16 floor/ceil combinations.

    Never beyond ``max_change``; the lever bounds ``lo``, ``hi`` are kept where
    the steps allow it (a violation is penalised, not forbidden: a quarter turn
    may not fit a narrow band).
    """
    base = np.floor(delta / step)
    best, best_cost = np.zeros(4), math.inf
    for bits in itertools.product((0.0, 1.0), repeat=4):
        cand = (base + np.array(bits)) * step
        cand[np.abs(cand) < 1e-12] = 0.0
        if np.any(np.abs(cand) > max_change + 1e-9):  # --max-change is hard, the margin soft
            continue
        violation = float(np.sum(np.clip(lo - cand, 0, None) + np.clip(cand - hi, 0, None)))
        cost = _objective(cand, rods, targets)[0] + _K * float(cand.sum()) ** 2
        cost += 1e3 * _K * max(violation - 1e-9, 0.0)
        if cost < best_cost - 1e-12:
            best, best_cost = cand, cost
    return best


# ----------------------------------------------------------------------------- model
def _run_cases(
    vehicle: Vehicle, rods: np.ndarray, forces: np.ndarray, settings: AdviceSettings, workers
) -> pd.DataFrame:
    """Simulate rod sets (n, 4) at forces (n,) through the sweep machinery."""
    from lvsim.studies.sweep import ROD_COLUMNS, run_sweep

    table = pd.DataFrame(np.asarray(rods, float), columns=list(ROD_COLUMNS))
    table.insert(0, "case", np.arange(1, len(table) + 1, dtype=np.int64))
    table["peak_force_n"] = np.asarray(forces, float)
    res = run_sweep(
        table, None, vehicle=vehicle, settings=settings.sweep_settings(), workers=workers
    )
    return res.table


def _indicators(rods: np.ndarray, lever_length: float) -> tuple[np.ndarray, np.ndarray]:
    """e_diag and e_LR [deg] of rod sets (..., 4): 2 (c . e) / L."""
    k = math.degrees(2e-3 / lever_length)
    r = np.asarray(rods, float)
    return k * (r @ COMBINATIONS["warp"][0]), k * (r @ COMBINATIONS["left_right"][0])


def _band(values: np.ndarray) -> list[float | None]:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return [None, None]
    return [float(np.quantile(v, 0.05)), float(np.quantile(v, 0.95))]


# ----------------------------------------------------------------------------- result
@dataclass
class Advice:
    """Outcome of :func:`advise` (``advice.json``: :meth:`to_dict`).

    Attributes
    ----------
    vehicle : Vehicle
    settings : AdviceSettings
    estimate : RodEstimate
    change_mm : ndarray (4,)
        Recommended rod changes dE [mm] (> 0 lengthen), whole steps of
        ``settings.step_mm``; zeros for ``none``.
    recommendation : str
        ``"adjust"`` or ``"none"``.
    reason : str
    prediction : dict
        Before/after quantities with 90 % bands (``advice.json`` ``prediction``).
    levers_after_mm : list of ndarray
        Lever readings at each rest state after the change, l - dE [mm].
    record_checks : list of RecordCheck
    notes : list of str
    inputs : dict
    """

    vehicle: Vehicle
    settings: AdviceSettings
    estimate: RodEstimate
    change_mm: np.ndarray
    recommendation: str
    reason: str
    prediction: dict[str, Any]
    levers_after_mm: list[np.ndarray]
    record_checks: list[RecordCheck]
    notes: list[str]
    inputs: dict[str, Any]

    def _repr_html_(self) -> str:
        """Notebook view: the per-rod changes and the before/after prediction (nothing rerun)."""
        from lvsim.output.report import repr_html

        rows: list[dict[str, Any]] = [
            {
                "quantity": f"rod {r['rod']}",
                "value": f"{r['direction']} {abs(r['change_mm']):.3f} mm "
                f"({abs(r['turns']):.2f} turns)",
            }
            for r in self.rods()
        ]
        labels = (
            ("e_diag_deg", "e_diag [deg]", 1.0, "+.3f"),
            ("warp_variation_pa", "warp variation [kPa]", 1e-3, "+.2f"),
            ("worst_imbalance", "worst axle imbalance [%]", 100.0, "+.2f"),
        )
        pred = self.prediction
        force = pred.get("reference_force_n", float("nan")) / 1e3
        for key, label, scale, spec in labels:
            before = pred["before"][key]["value"] * scale
            after = pred["after"][key]["value"] * scale
            rows.append(
                {
                    "quantity": f"{label} at {force:g} kN",
                    "value": f"{before:{spec}} -> {after:{spec}}",
                }
            )
        return repr_html(f"lvsim advice: {self.recommendation}", rows, self.reason)

    @property
    def rods_after_mm(self) -> np.ndarray:
        """Estimated rod offsets after the change [mm]."""
        return self.estimate.rods_mm + self.change_mm

    def rods(self) -> list[dict[str, Any]]:
        """Per rod: ``rod``, ``change_mm``, ``turns`` (= change_mm / pitch), ``direction``."""
        out = []
        for k, dv in enumerate(self.change_mm, start=1):
            d = float(dv)
            direction = "none" if d == 0.0 else ("lengthen" if d > 0 else "shorten")
            out.append(
                {
                    "rod": k,
                    "change_mm": d,
                    "turns": d / self.settings.pitch_mm,
                    "direction": direction,
                }
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """The ``advice.json`` content (mm, deg, Pa, N; imbalance as a fraction)."""
        from lvsim._version import __version__

        lever = self.vehicle.leveling_valve.lever_length
        dz = dead_zone_mm(self.vehicle)
        return {
            "lvsim_version": __version__,
            "vehicle": self.vehicle.name,
            "recommendation": self.recommendation,
            "reason": self.reason,
            "rods": self.rods(),
            "pitch_mm_per_turn": self.settings.pitch_mm,
            "turn_resolution": self.settings.turn_resolution,
            "ride_height_change_mm": float(np.mean(self.change_mm)),
            "estimate": self.estimate.to_dict(lever),
            "prediction": self.prediction,
            "levers_at_rest": {
                "dead_zone_mm": dz,
                "margin_mm": self.settings.margin_mm,
                "states": [
                    {
                        "rest": label,
                        "settled": settled,
                        "measured": measured,
                        "before_mm": [float(x) for x in before],
                        "after_mm": [float(x) for x in after],
                        "inside_dead_zone_after": bool(np.all(np.abs(after) <= dz)),
                    }
                    for label, settled, measured, before, after in zip(
                        self.estimate.rest_labels,
                        self.estimate.rest_settled,
                        self.estimate.lever_measured,
                        self.estimate.rest_levers_mm,
                        self.levers_after_mm,
                        strict=True,
                    )
                ],
            },
            "record_checks": [
                {
                    "record": c.name,
                    "peak_force_n": c.peak_force_n,
                    "measured_warp_variation_pa": c.measured_warp_pa,
                    "predicted_warp_variation_pa": c.predicted_warp_pa,
                }
                for c in self.record_checks
            ],
            "inputs": self.inputs,
            "notes": list(self.notes),
        }

    def write(self, out_dir: str | Path) -> None:
        """Write ``advice.json`` and ``advice.html`` into ``out_dir`` (which must exist)."""
        from lvsim.output.advice_report import advice_html

        out = Path(out_dir)
        (out / "advice.json").write_text(
            json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8"
        )
        (out / "advice.html").write_text(advice_html(self), encoding="utf-8")


# ----------------------------------------------------------------------------- advise
def advise(
    vehicle: Vehicle | None = None,
    *,
    records: Sequence[str | Path] = (),
    mapping: Any = None,
    levers_mm: Sequence[float] | None = None,
    heights_mm: Sequence[float] | None = None,
    rods_mm: Sequence[float] | None = None,
    settings: AdviceSettings | None = None,
    end_window: float = 10.0,
    workers: int | None = 1,
) -> Advice:
    """Estimate the rod offsets and recommend a change per rod (module docstring).

    Parameters
    ----------
    vehicle : Vehicle, optional
        Default: the built-in ``default``.
    records : paths
        Stationary-test records (the ``analyze`` reader and checks).
    mapping : mapping file or ColumnMapping, optional
        For the records.
    levers_mm : 4 floats, optional
        Lever-tip readings at rest [mm] (> 0: corner high).
    heights_mm : 4 floats, optional
        Body corner heights above the rail against nominal at that rest [mm].
    rods_mm : 4 floats, optional
        Known rod offsets e_1..e_4 [mm] (> 0: longer rod, holds its corner higher).
    settings : AdviceSettings, optional
    end_window : float
        Final end window of the records [s].
    workers : int, optional
        Local processes for the simulations (1: this process; None: all cores).

    Returns
    -------
    Advice
    """
    vehicle = vehicle if vehicle is not None else Vehicle.default()
    settings = settings if settings is not None else AdviceSettings()
    lever = vehicle.leveling_valve.lever_length
    dz = dead_zone_mm(vehicle)
    rests: list[RestObservation] = []
    analyses = []
    if records:
        rests, analyses = rests_from_records(list(records), vehicle, mapping, end_window)
    if heights_mm is not None:
        check_heights(heights_mm)
        if levers_mm is None and rods_mm is None:
            raise AdviceError(
                "--heights alone do not tell the rod lengths: give --levers (the lever readings "
                "at the same rest) or --rods as well"
            )
    if levers_mm is not None:
        check_levers(vehicle, levers_mm)
    if levers_mm is not None or heights_mm is not None:
        rests.append(
            RestObservation(
                label="--levers/--heights",
                levers_mm=None if levers_mm is None else np.asarray(levers_mm, float),
                heights_mm=None if heights_mm is None else np.asarray(heights_mm, float),
            )
        )
    if rods_mm is not None:
        r = np.asarray(rods_mm, float)
        if not np.all(np.isfinite(r)):
            raise AdviceError("--rods: every offset must be a finite number (mm)")
    estimate = estimate_rods(vehicle, rests, rods_mm)
    e = estimate.rods_mm
    notes: list[str] = []
    settled = [
        lv for lv, ok in zip(estimate.rest_levers_mm, estimate.rest_settled, strict=True) if ok
    ]
    lo, hi, bound_notes = _bounds(settled or estimate.rest_levers_mm, dz, settings)
    notes.extend(bound_notes)

    # candidates: warp only; warp + left/right + front/rear where identified
    candidates: list[tuple[str, list[np.ndarray]]] = [("warp", [_D / 4.0])]
    if estimate.identified["left_right"] and estimate.identified["front_rear"]:
        candidates.append(
            (
                "warp, left/right and front/rear",
                [_D / 4.0, *(COMBINATIONS[k][0] for k in ("left_right", "front_rear"))],
            )
        )
    changes = []
    for name, targets in candidates:
        exact = _solve_change(e, targets, lo, hi)
        changes.append(
            (
                name,
                _round_change(exact, e, targets, lo, hi, settings.step_mm, settings.max_change_mm),
                exact,
            )
        )
    forces = np.array([*settings.design_forces_n, settings.reference_force_n])
    rod_sets = [e] + [e + c for _, c, _ in changes]
    table = _run_cases(
        vehicle,
        np.repeat(np.array(rod_sets), forces.size, axis=0),
        np.tile(forces, len(rod_sets)),
        settings,
        workers,
    )
    warp = table["variation_warp_pa"].to_numpy(float).reshape(len(rod_sets), forces.size)
    imb = table["imbalance_end_max"].to_numpy(float).reshape(len(rod_sets), forces.size)
    e_diag_sets, _ = _indicators(np.array(rod_sets), lever)

    def score(i: int) -> float:
        return max(
            abs(e_diag_sets[i]) / settings.target_e_diag_deg,
            float(np.nanmax(np.abs(warp[i]))) / settings.target_warp_pa,
        )

    before_ok = score(0) <= 1.0
    mean_abs = np.nanmean(np.abs(warp), axis=1)
    best = 1 + int(np.argmin(mean_abs[1:])) if changes else None
    if before_ok:
        change = np.zeros(4)
        recommendation = "none"
        reason = (
            f"already within the targets: |e_diag| = {abs(e_diag_sets[0]):.3f} deg <= "
            f"{settings.target_e_diag_deg:g} deg and |warp variation| <= "
            f"{settings.target_warp_pa / 1e3:g} kPa at every evaluated force "
            f"({', '.join(f'{f / 1e3:g}' for f in forces)} kN)"
        )
        chosen = 0
    elif best is None or not np.any(changes[best - 1][1]) or score(best) >= score(0):
        change = np.zeros(4)
        recommendation = "none"
        reason = "no rod change within the constraints improves the car (see notes)"
        chosen = 0
        notes.append(
            "outside the targets, but the lever margins and --max-change leave no change that "
            "improves it; consider a larger --max-change or recentring the levers"
        )
    else:
        chosen = best
        change = changes[best - 1][1]
        recommendation = "adjust"
        reason = (
            f"reduce the diagonal (warp) rod difference: e_diag {e_diag_sets[0]:+.3f} -> "
            f"{e_diag_sets[best]:+.3f} deg, mean |warp variation| over "
            f"{', '.join(f'{f / 1e3:g}' for f in forces)} kN {mean_abs[0] / 1e3:.2f} -> "
            f"{mean_abs[best] / 1e3:.2f} kPa (candidate: {changes[best - 1][0]})"
        )
        if abs(e_diag_sets[best]) > settings.target_e_diag_deg:
            notes.append(
                f"e_diag after the change {e_diag_sets[best]:+.3f} deg is still above the "
                f"target {settings.target_e_diag_deg:g} deg: limited by --max-change or the "
                "lever margins"
            )
    if not estimate.identified["common"] or not estimate.identified["left_right"]:
        notes.append(
            "the inputs do not identify every rod: the change acts on the identified warp "
            "combination; its other parts only keep the levers inside the dead zone"
        )

    prediction = _predict(vehicle, estimate, change, settings, workers, forces, warp, imb, chosen)
    levers_after = [lv - change for lv in estimate.rest_levers_mm]
    for label, ok, lv in zip(
        estimate.rest_labels, estimate.rest_settled, levers_after, strict=True
    ):
        if not ok and np.any(np.abs(lv) > dz):
            notes.append(
                f"{label}: after the change a lever would read outside the dead zone in that "
                "(unsettled) state; its LV re-levels that corner to the new setting"
            )
    checks = _record_checks(vehicle, analyses, e, settings, workers)
    inputs = {
        "records": [str(p) for p in records],
        "levers_mm": None if levers_mm is None else [float(x) for x in levers_mm],
        "heights_mm": None if heights_mm is None else [float(x) for x in heights_mm],
        "rods_mm": None if rods_mm is None else [float(x) for x in rods_mm],
        "max_change_mm": settings.max_change_mm,
        "margin_mm": settings.margin_mm,
        "targets": {
            "e_diag_deg": settings.target_e_diag_deg,
            "warp_variation_pa": settings.target_warp_pa,
        },
        "n_samples": settings.n_samples,
        "seed": settings.seed,
    }
    return Advice(
        vehicle=vehicle,
        settings=settings,
        estimate=estimate,
        change_mm=np.asarray(change, float),
        recommendation=recommendation,
        reason=reason,
        prediction=prediction,
        levers_after_mm=levers_after,
        record_checks=checks,
        notes=notes,
        inputs=inputs,
    )


def _predict(vehicle, estimate, change, settings, workers, forces, warp, imb, chosen) -> dict:
    """Point values at every force and the Monte Carlo bands at the reference force."""
    lever = vehicle.leveling_valve.lever_length
    samples = estimate.sample(settings.n_samples, settings.seed)
    n = samples.shape[0]
    table = _run_cases(
        vehicle,
        np.vstack([samples, samples + change]),
        np.full(2 * n, settings.reference_force_n),
        settings,
        workers,
    )
    mc_warp = table["variation_warp_pa"].to_numpy(float)
    mc_imb = table["imbalance_end_max"].to_numpy(float)
    diag_s, lr_s = _indicators(samples, lever)
    diag_a, lr_a = _indicators(samples + change, lever)
    e = estimate.rods_mm
    d0, l0 = _indicators(e, lever)
    d1, l1 = _indicators(e + change, lever)
    ref = forces.size - 1

    def state(i, diag, lr, sd, sl, sw, si) -> dict:
        return {
            "e_diag_deg": {"value": float(diag), "band_90": _band(sd)},
            "e_lr_deg": {"value": float(lr), "band_90": _band(sl)},
            "warp_variation_pa": {"value": float(warp[i, ref]), "band_90": _band(sw)},
            "worst_imbalance": {"value": float(imb[i, ref]), "band_90": _band(si)},
        }

    return {
        "reference_force_n": settings.reference_force_n,
        "before": state(0, d0, l0, diag_s, lr_s, mc_warp[:n], mc_imb[:n]),
        "after": state(chosen, d1, l1, diag_a, lr_a, mc_warp[n:], mc_imb[n:]),
        "forces_n": [float(f) for f in forces],
        "warp_variation_by_force_pa": {
            "before": [float(x) for x in warp[0]],
            "after": [float(x) for x in warp[chosen]],
        },
        "worst_imbalance_by_force": {
            "before": [float(x) for x in imb[0]],
            "after": [float(x) for x in imb[chosen]],
        },
        "monte_carlo": {"samples": n, "seed": settings.seed, "band": "5 % .. 95 %"},
    }


def _record_checks(vehicle, analyses, rods, settings, workers) -> list[RecordCheck]:
    if not analyses:
        return []
    peaks = np.array([a.phases.peak_force_n for a in analyses])
    table = _run_cases(
        vehicle, np.tile(rods, (len(analyses), 1)), peaks, replace(settings), workers
    )
    out = []
    for a, pred in zip(analyses, table["variation_warp_pa"].to_numpy(float), strict=True):
        out.append(
            RecordCheck(
                name=a.name,
                peak_force_n=float(a.phases.peak_force_n),
                measured_warp_pa=float(0.5 * (a.variation_pa[0] - a.variation_pa[1])),
                predicted_warp_pa=float(pred),
                time_s=a.time_s,
                force_n=a.force_n,
                dp_pa=a.dp_pa,
            )
        )
    return out
