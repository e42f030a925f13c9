"""Figures of design sweeps: the scatter of two columns with its Pareto front."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from .._tables import default_direction, pareto, table_rows
from ..exceptions import ParameterError
from ._style import design_color, legend_outside, order_colors

__all__ = ["plot_pareto"]

#: axis labels of the sweep columns plot_pareto knows (others are shown by name)
_PARETO_LABELS = {
    "alpha_sdof": "alpha* on the SDOF object (1 = the whole check box)",
    "alpha_design": "alpha* on the design model (1 = the whole check box)",
    "beta": "beta* (>= 1: stable on every passive structure)",
    "min_added_damping": "min worst-case added damping in the band (N s/m)",
    "gamma": "certified gamma",
    "design_order": "controller order",
    "order": "controller order",
    "n_unstable": "unstable loops in the Monte-Carlo survey",
}


def plot_pareto(table, x: str = "alpha_sdof", y: str = "min_added_damping", *,
                color: str = "design_order", objectives=None, bounds=None, reference=None,
                reference_label: str = "paper's Controller 2", ax=None) -> Figure:
    """Scatter of a sweep table with its Pareto front, coloured by controller order.

    Parameters
    ----------
    table : SweepResult, list of dict or pandas.DataFrame
        Sweep rows (:func:`hinf_casadi.sweep`); rows whose status is not ``"ok"`` or
        whose x or y is not finite are left out (their count is in the title).
    x, y : str
        Columns on the axes (default alpha* on the SDOF object and the minimum
        added damping).
    color : str
        Integer column coloured with a discrete map (:func:`order_colors`), default
        the controller order; ``""`` for one colour.
    objectives : sequence, optional
        Objectives of the front (:func:`hinf_casadi.pareto`); default ``[x, y]``
        with their default directions (``"max:COLUMN"`` for unknown columns).
    bounds : dict, optional
        ``{column: (lo, hi)}`` restricting the front's candidates.
    reference : dict, optional
        A row to mark, e.g. :func:`hinf_casadi.paper.reference_row` (the paper's Controller 2).
    reference_label : str
        Legend text of the reference.
    ax : matplotlib.axes.Axes, optional
        Draw into these axes (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    rows, _ = table_rows(table)

    def num(r, c):
        try:
            val = float(r.get(c))
        except (TypeError, ValueError):
            return math.nan
        return val

    for c in (x, y) + ((color,) if color else ()):
        if rows and c not in rows[0]:
            raise ParameterError(f"column {c!r} is not in the table; allowed: {sorted(rows[0])}")
    shown = [r for r in rows if r.get("status") == "ok" and math.isfinite(num(r, x))
             and math.isfinite(num(r, y))]
    if objectives is None:
        objectives = [c if default_direction(c) else f"max:{c}" for c in (x, y)]
    front = pareto(shown, objectives, bounds=bounds) if shown else []
    if ax is None:
        fig = Figure(figsize=(7.5, 5.0), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    xs = np.array([num(r, x) for r in shown])
    ys = np.array([num(r, y) for r in shown])
    if color and shown and all(math.isfinite(num(r, color)) for r in shown):
        cmap, norm, ticks = order_colors([int(num(r, color)) for r in shown])
        idx = np.array([ticks.index(int(num(r, color))) for r in shown])
        sc = ax.scatter(xs, ys, c=idx, cmap=cmap, norm=norm, s=18, alpha=0.75,
                        label="designs", zorder=2)
        cb = fig.colorbar(sc, ax=ax, ticks=range(len(ticks)), location="bottom",
                           shrink=0.6, aspect=30)
        cb.ax.set_xticklabels([str(t) for t in ticks])
        cb.set_label(_PARETO_LABELS.get(color, color))
    else:
        ax.scatter(xs, ys, s=18, alpha=0.75, color=design_color("designs"), label="designs",
                   zorder=2)
    if front:
        fx = np.array([num(r, x) for r in front])
        fy = np.array([num(r, y) for r in front])
        ax.scatter(fx, fy, s=70, facecolors="none", edgecolors="black", linewidths=1.2,
                   label=f"Pareto front ({len(front)})", zorder=3)
        if len(objectives) == 2:
            order = np.argsort(fx)
            ax.plot(fx[order], fy[order], color="black", linewidth=0.8, alpha=0.6, zorder=3)
    if reference is not None:
        rx, ry = num(reference, x), num(reference, y)
        if math.isfinite(rx) and math.isfinite(ry):
            ax.scatter([rx], [ry], marker="*", s=260, color="tab:red", edgecolors="black",
                       linewidths=0.8, label=reference_label, zorder=4)
            ax.axvline(rx, color="tab:red", linewidth=0.7, linestyle="--", alpha=0.6)
            ax.axhline(ry, color="tab:red", linewidth=0.7, linestyle="--", alpha=0.6)
    ax.set_xlabel(_PARETO_LABELS.get(x, x))
    ax.set_ylabel(_PARETO_LABELS.get(y, y))
    ax.grid(True, alpha=0.4)
    left_out = len(rows) - len(shown)
    ax.set_title(f"{len(shown)} designs" + (f" ({left_out} failed or not finite, not shown)"
                                           if left_out else ""))
    legend_outside(ax)
    handles = getattr(ax.get_legend(), "legend_handles", None) or []
    if handles and color:  # the designs' entry: neutral, the colour bar gives the orders
        handles[0].set_array(None)
        handles[0].set_facecolor("0.5")
        handles[0].set_edgecolor("0.5")
    return fig


