"""What a sweep returns: :class:`SweepResult` and the correlation summary of a sweep
table (:func:`correlation_of`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from lvsim.analysis import correlation_summary


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    table : DataFrame
        One row per case, in the order of the case table: the inputs, then
        :data:`OUTPUT_COLUMNS` (pressures [Pa], angles [deg]).
    correlation : dict
        The ``correlation.json`` summary over the cases with status ``ok``
        (:func:`lvsim.analysis.correlation_summary`).
    out_dir : Path or None
        Folder holding ``cases.parquet``, ``correlation.json``, ``sweep.json``
        and ``parts/``.
    n_computed : int
        Cases simulated by this call (the others came from existing parts).
    wall_time_s : float
        Wall time of this call [s].
    """

    table: pd.DataFrame
    correlation: dict
    out_dir: Path | None
    n_computed: int
    wall_time_s: float

    @property
    def n_failed(self) -> int:
        """Number of cases with status ``failed``."""
        return int((self.table["status"] != "ok").sum())

    def _repr_html_(self) -> str:
        """Summary table for a notebook, from the stored table (no case is run again)."""
        from lvsim.output.report import repr_html

        t = self.table
        ok = t[t["status"] == "ok"]
        n_failed = len(t) - len(ok)

        def pair(key: str, scale: float = 1.0, spec: str = "+.3f") -> str:
            vals = [self.correlation.get(f"bogie_{b}", {}).get(key) for b in (1, 2)]
            return " / ".join("n/a" if v is None else format(v * scale, spec) for v in vals)

        rows = [
            {
                "quantity": "cases",
                "value": f"{len(ok)} ok of {len(t)}",
                "verdict": "OK" if n_failed == 0 else f"{n_failed} failed",
            },
            {
                "quantity": "computed by this call",
                "value": f"{self.n_computed} in {self.wall_time_s:.1f} s",
            },
            {"quantity": "r(variation, e_diag), bogie 1 / 2", "value": pair("r_e_diag")},
            {"quantity": "r(variation, e_LR), bogie 1 / 2", "value": pair("r_e_lr")},
            {
                "quantity": "slope against e_diag, bogie 1 / 2 [kPa/deg]",
                "value": pair("slope_pa_per_deg", 1e-3, "+.2f"),
            },
        ]
        if len(ok):
            for b in (1, 2):
                v = ok[f"variation_pa_{b}"].to_numpy(float) * 1e-3
                rows.append(
                    {
                        "quantity": f"variation, bogie {b} [kPa]",
                        "value": f"{np.nanmin(v):+.2f} .. {np.nanmax(v):+.2f}",
                    }
                )
            if "imbalance_end_max" in ok:
                worst = float(np.nanmax(ok["imbalance_end_max"].to_numpy(float)))
                rows.append(
                    {"quantity": "worst axle imbalance at the end", "value": f"{worst:.2%}"}
                )
            if "max_unloading_1" in ok:
                unl = ok[["max_unloading_1", "max_unloading_2"]].to_numpy(float)
                rows.append({"quantity": "max dQ/Q0", "value": f"{np.nanmax(unl):.3f}"})
        for row in rows:
            row.setdefault("verdict", "")
        note = "res.table: one row per case; res.correlation: the correlation.json dict."
        if n_failed:
            first = t[t["status"] != "ok"].iloc[0]
            note = f"first failure: case {first['case']}: {first['message']}. " + note
        where = f" in {self.out_dir}" if self.out_dir is not None else ""
        return repr_html(f"lvsim SweepResult: {len(t)} cases{where}", rows, note=note)


def correlation_of(table: pd.DataFrame) -> dict:
    """``correlation.json`` summary of a sweep table (cases with status ``ok`` only)."""
    ok = table[table["status"] == "ok"] if "status" in table else table
    return correlation_summary(
        ok["e_lr_deg"].to_numpy(float),
        ok["e_diag_deg"].to_numpy(float),
        ok["variation_pa_1"].to_numpy(float),
        ok["variation_pa_2"].to_numpy(float),
    )
