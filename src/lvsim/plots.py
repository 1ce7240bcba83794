"""Figures of results (matplotlib, object API, no pyplot state).

Every function draws results that were computed elsewhere; none recomputes
them. Each takes an optional ``ax`` (or ``axes``) to draw into and returns the
matplotlib ``Figure``; without one it makes a new figure, rendered by the Agg
backend when saved. SI values come in; the axes show kN and kPa (display
conversion only).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

__all__ = [
    "plot_channel_overlay",
    "plot_dp_force_loop",
    "plot_dp_force_loops",
    "plot_force_phases",
    "plot_variation_vs_indicators",
    "plot_variation_vs_peak_force",
]

_BOGIE_STYLE = {1: {"color": "tab:blue", "marker": "o"}, 2: {"color": "tab:red", "marker": "s"}}
_PHASE_COLORS = {
    "before": "tab:green",
    "loading": "tab:orange",
    "hold": "tab:red",
    "unloading": "tab:purple",
    "after": "tab:cyan",
}


def _axes(axes: Sequence[Axes] | Axes | None, n: int, width: float = 5.0) -> list[Axes]:
    if axes is None:
        fig = Figure(figsize=(width * n, 4.0), layout="constrained")
        return list(np.atleast_1d(fig.subplots(1, n)))
    return list(np.atleast_1d(np.asarray(axes, dtype=object)))


def _ok_rows(table: pd.DataFrame) -> pd.DataFrame:
    if "status" in table:
        return table[table["status"] == "ok"]
    return table


def _fmt_r(r: float | None) -> str:
    return "n/a" if r is None else f"{r:+.3f}"


def plot_variation_vs_indicators(
    table: pd.DataFrame, correlation: Mapping, axes: Sequence[Axes] | None = None
) -> Figure:
    """Variation amount against e_LR and against e_diag, per bogie (seed Fig. 5, 7).

    Parameters
    ----------
    table : DataFrame
        One row per case with ``e_lr_deg``, ``e_diag_deg`` [deg] and
        ``variation_pa_1``, ``variation_pa_2`` [Pa]; rows with a ``status``
        other than ``"ok"`` are left out.
    correlation : mapping
        The ``correlation.json`` dict (``analysis.correlation_summary``); its
        ``r_e_lr`` and ``r_e_diag`` go into the legends.
    axes : two Axes, optional
        Where to draw (e_LR, e_diag); a new figure if omitted.
    """
    ax_lr, ax_diag = _axes(axes, 2)
    rows = _ok_rows(table)
    for b in (1, 2):
        c = correlation.get(f"bogie_{b}", {})
        y = rows[f"variation_pa_{b}"].to_numpy(float) * 1e-3
        style = _BOGIE_STYLE[b]
        ax_lr.plot(
            rows["e_lr_deg"],
            y,
            ls="none",
            **style,
            label=f"bogie {b} (r = {_fmt_r(c.get('r_e_lr'))})",
        )
        ax_diag.plot(
            rows["e_diag_deg"],
            y,
            ls="none",
            **style,
            label=f"bogie {b} (r = {_fmt_r(c.get('r_e_diag'))})",
        )
    for ax, name in (
        (ax_lr, "left/right difference e_LR"),
        (ax_diag, "diagonal difference e_diag"),
    ):
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.set_xlabel(f"{name} [deg]")
        ax.set_ylabel("variation of pressure difference [kPa]")
        ax.grid(True, alpha=0.3)
        ax.legend()
    return ax_lr.figure


def plot_variation_vs_peak_force(
    table: pd.DataFrame, axes: Sequence[Axes] | None = None, *, group: str | None = None
) -> Figure:
    """Variation and variation / e_diag against the peak lateral force (seed Fig. 8).

    Parameters
    ----------
    table : DataFrame
        One row per case with ``peak_force_abs_n`` [N], ``variation_pa_1/2``
        [Pa] and ``variation_per_e_diag_pa_per_deg_1/2`` [Pa/deg]; rows with a
        ``status`` other than ``"ok"`` are left out.
    axes : two Axes, optional
        Where to draw (variation, variation / e_diag); a new figure if omitted.
    group : str, optional
        A column (e.g. a rod offset) whose values are drawn as separate series,
        points joined by lines in order of force; default one point cloud per bogie.
    """
    ax_v, ax_n = _axes(axes, 2)
    rows = _ok_rows(table)
    if group is None:
        series = [("", rows, 1.0)]
    else:
        values = sorted(rows[group].unique())
        series = [
            (f", {group} = {v:g}", rows[rows[group] == v].sort_values("peak_force_abs_n"),
             0.35 + 0.65 * (k + 1) / len(values))
            for k, v in enumerate(values)
        ]  # fmt: skip
    for suffix, part, alpha in series:
        f_kn = part["peak_force_abs_n"].to_numpy(float) * 1e-3
        for b in (1, 2):
            style = _BOGIE_STYLE[b]
            ls = "none" if group is None else "-"
            ax_v.plot(
                f_kn,
                part[f"variation_pa_{b}"].to_numpy(float) * 1e-3,
                ls=ls,
                alpha=alpha,
                **style,
                label=f"bogie {b}{suffix}",
            )
            ax_n.plot(
                f_kn,
                part[f"variation_per_e_diag_pa_per_deg_{b}"].to_numpy(float) * 1e-3,
                ls=ls,
                alpha=alpha,
                **style,
                label=f"bogie {b}{suffix}",
            )
    ax_v.set_ylabel("variation of pressure difference [kPa]")
    ax_n.set_ylabel("variation / e_diag [kPa/deg]")
    for ax in (ax_v, ax_n):
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.set_xlabel("max. lateral force [kN]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small" if group is not None else None)
    return ax_v.figure


def plot_dp_force_loop(
    force_n: np.ndarray,
    dp_pa: np.ndarray,
    *,
    dp_before_pa: Sequence[float] | None = None,
    dp_after_pa: Sequence[float] | None = None,
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Pressure difference per bogie against the lateral force (seed Fig. 4).

    Parameters
    ----------
    force_n : array (n,)
        Lateral force [N].
    dp_pa : array (n, 2)
        dP_1 = p_1 - p_2 and dP_2 = p_3 - p_4 [Pa].
    dp_before_pa, dp_after_pa : 2 floats, optional
        dP before loading and after unloading [Pa], drawn as markers at zero force.
    title : str, optional
    ax : Axes, optional
    """
    (ax,) = _axes(ax, 1, width=5.5)
    f_kn = np.asarray(force_n, dtype=float) * 1e-3
    dp = np.asarray(dp_pa, dtype=float) * 1e-3
    for b in (1, 2):
        color = _BOGIE_STYLE[b]["color"]
        ax.plot(f_kn, dp[:, b - 1], color=color, lw=1.0, label=f"bogie {b}")
        if dp_before_pa is not None:
            ax.plot(
                0.0, dp_before_pa[b - 1] * 1e-3, "o", color=color, mfc="w", ms=9, mew=2, zorder=3
            )
        if dp_after_pa is not None:
            ax.plot(0.0, dp_after_pa[b - 1] * 1e-3, "x", color="k", ms=9, mew=2, zorder=4)
    ax.set_xlabel("lateral force [kN]")
    ax.set_ylabel("pressure difference left - right [kPa]")
    ax.grid(True, alpha=0.3)
    ax.legend(title="o before, x after" if dp_before_pa is not None else None)
    if title:
        ax.set_title(title)
    return ax.figure


def plot_force_phases(
    time_s: np.ndarray,
    force_n: np.ndarray,
    intervals: Mapping[str, tuple[float, float]],
    *,
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Lateral force against time with the detected test phases shaded.

    Parameters
    ----------
    time_s : array (n,)
        Time [s].
    force_n : array (n,)
        Lateral force [N].
    intervals : mapping phase name -> (t_start, t_stop) [s]
        E.g. ``Phases.intervals()`` of :mod:`lvsim.measured`.
    title : str, optional
    ax : Axes, optional
    """
    (ax,) = _axes(ax, 1, width=5.5)
    for name, (t0, t1) in intervals.items():
        if t1 > t0:
            ax.axvspan(t0, t1, color=_PHASE_COLORS.get(name, "0.8"), alpha=0.15, lw=0, label=name)
    ax.plot(np.asarray(time_s, float), np.asarray(force_n, float) * 1e-3, color="k", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("lateral force [kN]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return ax.figure


def plot_dp_force_loops(
    loops: Sequence[Mapping], *, ncols: int = 4, width: float = 3.6, sharey: bool = True
) -> Figure:
    """A grid of dP-against-force loops, one panel per case (seed Fig. 4).

    Parameters
    ----------
    loops : sequence of mappings
        One per panel, with ``force_n`` (n,) [N], ``dp_pa`` (n, 2) [Pa] and
        optionally ``dp_before_pa``, ``dp_after_pa`` (2 floats each) [Pa] and
        ``title``; drawn by :func:`plot_dp_force_loop`.
    ncols : int, default 4
        Panels per row.
    width : float, default 3.6
        Width (and height) of one panel [inch].
    sharey : bool, default True
        One pressure scale for all panels, so loop sizes compare at a glance.
    """
    n = len(loops)
    if n == 0:
        raise ValueError("plot_dp_force_loops: no loops to draw")
    ncols = max(1, min(ncols, n))
    nrows = -(-n // ncols)
    fig = Figure(figsize=(width * ncols, 0.85 * width * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, sharey=sharey)).ravel()
    for ax, loop in zip(axes, loops, strict=False):
        plot_dp_force_loop(
            loop["force_n"],
            loop["dp_pa"],
            dp_before_pa=loop.get("dp_before_pa"),
            dp_after_pa=loop.get("dp_after_pa"),
            title=loop.get("title"),
            ax=ax,
        )
        ax.title.set_fontsize("small")
        if ax is not axes[0] and ax.get_legend() is not None:
            ax.get_legend().remove()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig


def plot_channel_overlay(
    time_s: np.ndarray,
    measured: np.ndarray,
    simulated: np.ndarray,
    *,
    start: np.ndarray | None = None,
    scale: float = 1.0,
    ylabel: str = "",
    labels: Sequence[str] = ("1", "2", "3", "4"),
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Measured channels (dots) against simulated ones (lines), e.g. a calibration.

    Parameters
    ----------
    time_s : array (n,)
        Time [s].
    measured, simulated : array (n, k)
        One column per channel, in SI units.
    start : array (n, k), optional
        A second simulation (e.g. before the fit), drawn dotted.
    scale : float, default 1.0
        Display factor (e.g. 1e-3 for kPa from Pa).
    ylabel : str
        Axis label with the display unit.
    labels : sequence of str
        Channel names.
    title : str, optional
    ax : Axes, optional
    """
    (ax,) = _axes(ax, 1, width=6.5)
    t = np.asarray(time_s, dtype=float)
    m = np.asarray(measured, dtype=float) * scale
    s = np.asarray(simulated, dtype=float) * scale
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    for k in range(m.shape[1]):
        c = colors[k % len(colors)]
        ax.plot(t, m[:, k], ".", ms=2.5, color=c, alpha=0.6)
        ax.plot(t, s[:, k], "-", lw=1.0, color=c, label=labels[k])
        if start is not None:
            ax.plot(t, np.asarray(start, dtype=float)[:, k] * scale, ":", lw=0.8, color=c)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    note = ". measured, - simulated" + (", : start" if start is not None else "")
    ax.legend(fontsize="small", ncol=min(4, m.shape[1]), title=note, title_fontsize="small")
    if title:
        ax.set_title(title)
    return ax.figure
