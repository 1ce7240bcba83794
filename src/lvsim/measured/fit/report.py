"""Files and HTML report of a fit (:func:`write_fit`) and its overlay figure
(:func:`plot_fit_overlay`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from lvsim.measured.fit.options import ALIAS_OF
from lvsim.measured.fit.result import FitResult


def write_fit(result: FitResult, out_dir: str | Path, *, svg: bool = False) -> dict[str, Any]:
    """Write the calibration report to a folder.

    Files: ``fit_summary.json`` (:meth:`FitResult.summary`),
    ``fitted_vehicle.toml`` (``Vehicle.to_toml``), ``fit_channels.parquet``
    (measured, start and fitted channels on the grid, per record),
    ``fit_overlay.png`` (measured and simulated channels, at
    :data:`lvsim.output.report.PRINT_DPI`; with ``svg`` also ``fit_overlay.svg``) and
    ``fit.html``.

    Parameters
    ----------
    result : FitResult
    out_dir : str or Path
        Created if missing.
    svg : bool, default False
        Also write the figure as SVG.

    Returns
    -------
    dict
        The summary.
    """
    import pandas as pd

    from lvsim.output.report import save_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    (out / "fit_summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    result.vehicle.to_toml(out / "fitted_vehicle.toml")
    pd.concat(_channel_frames(result), ignore_index=True).to_parquet(
        out / "fit_channels.parquet", index=False
    )
    fig = plot_fit_overlay(result)
    png = save_figure(fig, out / "fit_overlay.png", svg=svg)
    (out / "fit.html").write_text(_fit_page(result, summary, png), encoding="utf-8")
    return summary


def _channel_frames(result: FitResult) -> list[Any]:
    """Per record: measured, fitted and start channels on the grid (``fit_channels.parquet``)."""
    import pandas as pd

    frames = []
    for t, (p, lv), (p0, lv0) in zip(
        result.targets, result.simulated, result.simulated_start, strict=True
    ):
        cols: dict[str, Any] = {"record": t.name, "time_s": t.grid_s}
        for k in range(4):
            cols[f"p{k + 1}_change_measured_pa"] = t.pressure_change_pa[:, k]
            cols[f"p{k + 1}_change_fitted_pa"] = p[:, k]
            cols[f"p{k + 1}_change_start_pa"] = p0[:, k]
        for k in range(4):
            cols[f"lever{k + 1}_measured_mm"] = t.lever_mm[:, k]
            cols[f"lever{k + 1}_fitted_mm"] = lv[:, k]
            cols[f"lever{k + 1}_start_mm"] = lv0[:, k]
        frames.append(pd.DataFrame(cols))
    return frames


def _rms_rows(result: FitResult) -> list[dict[str, Any]]:
    """Residual RMS per record, vehicle (start, fitted) and channel."""
    rms_rows = []
    for r in result.rms:
        for stage in ("start", "fitted"):
            rms_rows.append(
                {
                    "record": r["record"],
                    "vehicle": stage,
                    **{f"p{k + 1} [Pa]": v for k, v in enumerate(r[stage]["pressure_pa"])},
                    **{f"lever{k + 1} [mm]": v for k, v in enumerate(r[stage]["lever_mm"])},
                }
            )
    return rms_rows


def _method_text(result: FitResult) -> list[str]:
    """The report's one-line outcome and its method paragraph."""
    return [
        f"{len(result.targets)} record(s), {len(result.parameters)} parameter(s); "
        f"{result.evaluations} evaluations ({result.model_runs} model runs, "
        f"{result.failed_runs} failed) in {result.wall_s:.1f} s; cost "
        f"{result.cost_start:.4g} -> {result.cost:.4g}; optimizer: {result.message}",
        "Residuals: pressure changes from the rest before loading and lever-tip "
        "displacements, bin means on a fixed grid; standard errors from the "
        "finite-difference Jacobian at the optimum (lower bounds: the residuals of "
        "neighbouring bins are correlated and the model's inputs come from the same "
        "noisy records).",
        _interval_text(result),
    ]


def _interval_text(result: FitResult) -> str:
    """The paragraph on the 90 % intervals: method and its settings."""
    iv = result.intervals
    if iv is None:
        return "No parameter intervals."
    from lvsim.measured.fit.result import INTERVAL_METHODS

    extra = ""
    if iv.method == "sandwich":
        share = iv.detail.get("input_share", {})
        if share:
            extra = (
                " Share of each interval's variance from the records' inputs: "
                + ", ".join(f"{ALIAS_OF.get(n) or n} {100 * v:.0f} %" for n, v in share.items())
                + f"; HAC bandwidth {iv.detail.get('hac_bandwidth_bins')} bins; "
                f"{iv.detail.get('input_model_runs', 0)} model runs."
            )
        if "input_refits" in iv.detail:
            ratio = iv.detail.get("input_refit_max_cost_ratio")
            rule = (
                ""
                if ratio is None
                else f"; a refit ending above {ratio:g} times the fit's cost is not counted"
            )
            extra += (
                f" Inputs propagated by {iv.detail['input_refits']} refits on drawn inputs "
                f"(of {len(iv.detail.get('input_refit_costs', []))} drawn{rule}), "
                f"{iv.detail.get('input_refit_evaluations', 0)} evaluations."
            )
        elif iv.detail.get("input_propagation"):
            extra += f" Inputs propagated: {iv.detail['input_propagation']}."
    return f"90 % intervals ({iv.method}): {INTERVAL_METHODS[iv.method]}.{extra}"


def _key_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """Key numbers per fitted parameter: start, fitted, standard error, change."""
    key_rows = []
    for p in summary["parameters"]:
        rel = p["rel_std_error_pct"]
        lo, hi = p.get("ci90_low"), p.get("ci90_high")
        key_rows.append(
            {
                "parameter": p["alias"] or p["name"],
                "start": p["start"],
                "fitted": p["fitted"],
                "90 % interval": "none"
                if lo is None or hi is None
                else f"{lo:.4g} ... {hi:.4g} ({p['ci90_low_pct']:+.2g} %, "
                f"{p['ci90_high_pct']:+.2g} %)",
                "std error (lower bound)": "n/a" if rel is None else f"{rel:.2g} %",
                "change": "n/a" if p["change_pct"] is None else f"{p['change_pct']:+.2f} %",
            }
        )
    return key_rows


def _identifiability_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """What the records determine, per parameter (from the Jacobian at the optimum)."""
    ident = summary.get("identifiability") or {}
    rows = []
    for p in ident.get("parameters", []):
        hw = p["half_width90_pct"]
        rows.append(
            {
                "parameter": p["alias"] or p["name"],
                "status": p["status"] + (f" (with {p['combination']})" if p["combination"] else ""),
                "90 % half-width, independent residuals": "inf" if hw is None else f"{hw:.2g} %",
                "pressure RMS per 1 % [Pa]": f"{p['pressure_rms_pa_per_pct']:.3g}",
                "lever RMS per 1 % [mm]": f"{p['lever_rms_mm_per_pct']:.3g}",
            }
        )
    return rows


def _prediction_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """The fitted car's variation per bogie with its 90 % band, per rod setting."""
    rows = []
    for r in summary.get("prediction") or []:
        row: dict[str, Any] = {
            "rods": r["label"],
            "e1..e4 [mm]": ", ".join(f"{x:g}" for x in r["rods_mm"]),
        }
        for b in range(2):
            row[f"var {b + 1} [kPa]"] = (
                f"{r['variation_pa'][b] / 1e3:+.3f} ({r['band90_low_pa'][b] / 1e3:+.3f} ... "
                f"{r['band90_high_pa'][b] / 1e3:+.3f})"
            )
        rows.append(row)
    return rows


def _rms_summary(result: FitResult) -> list[dict[str, str]]:
    """Pressure and lever residual RMS per record, start -> fitted."""
    return [
        {
            "record": r["record"],
            "pressure RMS [Pa]": f"{r['start']['pressure_all_pa']:.0f} -> "
            f"{r['fitted']['pressure_all_pa']:.0f}",
            "lever RMS [mm]": f"{r['start']['lever_all_mm']:.3f} -> "
            f"{r['fitted']['lever_all_mm']:.3f}",
        }
        for r in result.rms
    ]


def _fit_page(result: FitResult, summary: dict[str, Any], png: bytes) -> str:
    """The HTML page ``fit.html``; ``png`` is the overlay figure."""
    import dataclasses

    import pandas as pd

    from lvsim.output.report import ReportFigure, render_report, summary_table
    from lvsim.output.report import vehicle_parameter_table as vehicle_table

    params = pd.DataFrame(summary["parameters"]).drop(
        columns=["log_scaled", "std_error_kind"], errors="ignore"
    )
    text = _method_text(result)
    key_rows = _key_rows(summary)
    options = dataclasses.asdict(result.options) if dataclasses.is_dataclass(result.options) else {}
    names = ", ".join(t.name for t in result.targets)
    return render_report(
        "lvsim: calibration",
        what=f"lvsim fit of {', '.join(key['parameter'] for key in key_rows)} to "
        f"{len(result.targets)} record(s) ({names})",
        vehicle=result.vehicle.label,
        summary=key_rows,
        summary_notes=[text[0], summary_table(_rms_summary(result))],
        figures=[
            ReportFigure(
                png,
                "Every record's channels: measured (dots), simulated with the fitted values "
                "(lines) and with the start values (dotted)",
                alt="overlay",
                id="fit_overlay",
            )
        ],
        sections=[
            ("Method", text[1:]),
            ("Fitted parameters", [params]),
            *_uncertainty_sections(summary),
            ("Residual RMS per channel", [pd.DataFrame(_rms_rows(result))]),
            *_sensor_sections(result),
        ],
        parameters=[
            pd.DataFrame(
                [{"option": k, "value": str(v)} for k, v in options.items()],
                columns=["option", "value"],
            ),
            "The fitted vehicle (SI units):",
            vehicle_table(result.vehicle),
        ],
        parameters_heading="Fit options and the fitted vehicle",
    )


def _sensor_sections(result: FitResult) -> list[tuple[str, list[Any]]]:
    """The report's "Sensor checks": the suspect channels of records fitted with
    ``accept_suspect`` (:mod:`lvsim.measured.sensors`), none otherwise."""
    import pandas as pd

    rows = [
        {"record": t.name, "finding": n.removeprefix("sensor check: ")}
        for t in result.targets
        for n in getattr(t, "notes", ())
    ]
    if not rows:
        return []
    text = "Fitted with --accept-suspect despite these findings; the fit rests on them:"
    return [("Sensor checks", [text, pd.DataFrame(rows)])]


def _uncertainty_sections(summary: dict[str, Any]) -> list[tuple[str, list[Any]]]:
    """Report sections: what the records determine, the predicted variation with bands."""
    import pandas as pd

    out: list[tuple[str, list[Any]]] = []
    ident = _identifiability_rows(summary)
    if ident:
        out.append(
            (
                "What the records determine",
                [
                    "From the Jacobian at the optimum, each residual divided by its channel's "
                    "noise: the 90 % half-width if the residuals were independent (a lower "
                    "bound; the intervals above are the honest ones). Determined: at most "
                    f"{summary['identifiability']['determined_pct']:g} %.",
                    pd.DataFrame(ident),
                ],
            )
        )
    pred = _prediction_rows(summary)
    if pred:
        out.append(
            (
                "Predicted variation per bogie (stationary test, 20 kN)",
                [
                    "The fitted car's variation per bogie and, in brackets, its 90 % band "
                    "from the parameters' covariance (central differences over one standard "
                    "deviation of each parameter).",
                    pd.DataFrame(pred),
                ],
            )
        )
    return out


def plot_fit_overlay(result: FitResult):
    """Measured, start and fitted channels of every record (one row per record).

    Left: pressure changes from the rest before loading [kPa]; right: lever-tip
    displacement [mm] (:func:`lvsim.output.plots.plot_channel_overlay`). Returns a
    matplotlib Figure.
    """
    from matplotlib.figure import Figure

    from lvsim.output.plots import plot_channel_overlay

    n = len(result.targets)
    fig = Figure(figsize=(15.0, 3.8 * n), layout="constrained")
    axes = fig.subplots(n, 2, squeeze=False)
    for i, (t, (p, lv), (p0, lv0)) in enumerate(
        zip(result.targets, result.simulated, result.simulated_start, strict=True)
    ):
        plot_channel_overlay(
            t.grid_s,
            t.pressure_change_pa,
            p,
            start=p0,
            scale=1e-3,
            ylabel="p - p(rest) [kPa]",
            labels=[f"p{k} (spring {k})" for k in range(1, 5)],
            title=f"{t.name}: air spring pressures",
            ax=axes[i, 0],
        )
        plot_channel_overlay(
            t.grid_s,
            t.lever_mm,
            lv,
            start=lv0,
            ylabel="lever tip [mm]",
            labels=[f"LV {k} lever" for k in range(1, 5)],
            title=f"{t.name}: LV levers",
            ax=axes[i, 1],
        )
    return fig
