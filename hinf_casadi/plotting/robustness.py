"""Figures of the certificates: robustness map, data-based alpha(f), passivity, deficit."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ..exceptions import ParameterError
from ._style import design_color, legend_outside, new_axes, style_log_axis

__all__ = ["plot_robustness", "plot_frd_robustness", "plot_passivity"]


#: robustness map quantities: report field, colour map, colour-bar label
_MAPS = {
    "reduction": ("reduction_db", "viridis_r",
                  "reduction at the open-loop peak [dB] (lower = better)"),
    "peak_ratio": ("peak_ratio_db", "viridis_r",
                   "in-band peak ratio, controlled / uncontrolled [dB]"),
    "damping": ("min_damping", "magma", "minimum closed-loop damping ratio [-]"),
    "max_real_part": ("max_real_part", "coolwarm", "max Re(closed-loop pole) [rad/s]"),
}


def plot_robustness(report, ax=None, quantity=None) -> Figure:
    """Robustness heat-map over (ErK %, ErC %) with the unstable region and the certified box.

    Parameters
    ----------
    report : RobustnessReport
        From :func:`hinf_casadi.robustness`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is created if omitted.
    quantity : {"reduction", "peak_ratio", "damping", "max_real_part"}, optional
        Colour map (``reduction_db``, ``peak_ratio_db``, ``min_damping``,
        ``max_real_part``). Default: ``"reduction"`` when an actual structure was
        given, else ``"damping"``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    if not hasattr(report, "max_real_part"):
        raise TypeError(f"report must be a RobustnessReport, got {type(report).__name__}")
    if quantity is None:
        quantity = "reduction" if report.reduction_db is not None else "damping"
    if quantity not in _MAPS:
        raise ParameterError(f"quantity = {quantity!r}; allowed: "
                             + ", ".join(repr(k) for k in _MAPS))
    field, cmap, clabel = _MAPS[quantity]
    Z = getattr(report, field)
    if Z is None:
        raise ParameterError(
            f"quantity = {quantity!r} needs an actual structure; this report is for the "
            "design model (allowed: 'damping', 'max_real_part')")
    fk, fc = report.uncertainty.fractions_of(report.actuator)
    xs, xlabel = ((report.erk_percent, "ErK: actuator stiffness error [%]") if fk > 0 else
                  (report.delta_k, "Delta_k (normalized; k_e = 0)"))
    ys, ylabel = ((report.erc_percent, "ErC: actuator damping error [%]") if fc > 0 else
                  (report.delta_c, "Delta_c (normalized; c_e = 0)"))
    sx = 100.0 * fk if fk > 0 else 1.0
    sy = 100.0 * fc if fc > 0 else 1.0
    if ax is None:
        fig = Figure(figsize=(7.6, 5.2), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    Zm = np.ma.masked_invalid(np.where(report.stable, Z, np.nan) if quantity != "max_real_part"
                              else Z)
    vals = Zm.compressed()
    vmin = vmax = None
    if vals.size and quantity in ("reduction", "peak_ratio"):
        # robust colour range: a few near-marginal points must not wash out the map
        vmin, vmax = np.percentile(vals, [1.0, 99.0])
        if vmax <= vmin:
            vmin, vmax = None, None
    mesh = ax.pcolormesh(xs, ys, Zm.T, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label=clabel, extend="neither" if vmin is None else "both")
    handles = []
    if not np.all(report.stable):
        ax.contourf(xs, ys, (~report.stable).T.astype(float), levels=[0.5, 1.5],
                    colors="0.6", hatches=["//"], alpha=0.85)
        handles.append(Patch(facecolor="0.6", hatch="//", label="unstable (grid)"))
    if report.margin_exact and math.isfinite(report.margin) and report.margin > 0:
        a = report.margin
        ax.add_patch(Rectangle((-a * sx, -a * sy), 2 * a * sx, 2 * a * sy, fill=False,
                               ec="tab:green", lw=2.0))
        handles.append(Patch(fill=False, ec="tab:green", lw=2.0,
                             label=f"certified box, alpha* = {a:.4g}"))
    ax.add_patch(Rectangle((-sx, -sy), 2 * sx, 2 * sy, fill=False, ec="k", ls="--", lw=1.2))
    handles.append(Patch(fill=False, ec="k", ls="--", label="uncertainty box (eq 10)"))
    if math.isfinite(report.critical_point[0]):
        px, py = report.critical_point[0] * sx, report.critical_point[1] * sy
        ax.plot([px], [py], marker="x", color="red", ms=10, mew=2, ls="none")
        handles.append(Line2D([], [], marker="x", color="red", ls="none", mew=2,
                              label=f"critical point ({report.critical_frequency_hz:.3g} Hz)"))
    # show the certified box and the critical point too when they lie just outside the grid
    ext = report.box
    if report.margin_exact and math.isfinite(report.margin) and report.margin <= 3 * report.box:
        ext = max(ext, report.margin)
    xlo, xhi = min(xs[0], -ext * sx), max(xs[-1], ext * sx)
    ylo, yhi = min(ys[0], -ext * sy), max(ys[-1], ext * sy)
    pad_x = 0.04 * (xhi - xlo) if xhi > xlo else 1.0
    pad_y = 0.04 * (yhi - ylo) if yhi > ylo else 1.0
    ax.set_xlim(xlo - pad_x, xhi + pad_x)
    ax.set_ylim(ylo - pad_y, yhi + pad_y)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(f"Robustness over the actuator box ({report.model})\n"
                 f"alpha* = {report.margin:.4g}" + ("" if report.margin_exact else " (grid bound)")
                 + (", certified" if report.certified else ", not certified"))
    legend_outside(ax, handles=handles)
    return fig




def plot_frd_robustness(report, ax=None) -> Figure:
    """alpha(f) over the measured frequencies with alpha* and the box (data-based).

    Parameters
    ----------
    report : FRDRobustnessReport
        From :func:`hinf_casadi.robustness` with a measured structure.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is created if omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not hasattr(report, "alpha_per_frequency"):
        raise TypeError(f"report must be an FRDRobustnessReport, got {type(report).__name__}")
    fig, ax = new_axes(ax, (7.6, 4.4))
    a = np.where(np.isfinite(report.alpha_per_frequency), report.alpha_per_frequency, np.nan)
    ax.loglog(report.frequency_hz, a, color="tab:blue", label="alpha(f) from the data")
    if math.isfinite(report.margin) and report.margin > 0:
        ax.axhline(report.margin, color="tab:green", lw=1.5,
                   label=f"alpha* = {report.margin:.4g} (data-based)")
    ax.axhline(1.0, color="k", ls="--", lw=1.0, label="uncertainty box (eq 10)")
    if math.isfinite(report.critical_frequency_hz) and report.critical_frequency_hz > 0:
        ax.plot([report.critical_frequency_hz], [report.margin_data], "x", color="red", ms=9,
                mew=2, label=f"critical {report.critical_frequency_hz:.4g} Hz")
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel("alpha(f): smallest destabilizing box [1]")
    ax.set_title(f"Data-based robustness ({report.model})")
    ax.grid(True, which="both", alpha=0.3)
    legend_outside(ax)
    return fig


def plot_passivity(report, ax=None) -> Figure:
    """Added damping Re Z_a (nominal and worst case over the box) against frequency.

    Parameters
    ----------
    report : PassivityReport
        From :func:`hinf_casadi.passivity`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is created if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Re Z_a in N s/m (symmetric log scale) against frequency in Hz (log).
    """
    if not hasattr(report, "worst_added_damping"):
        raise TypeError(f"report must be a PassivityReport, got {type(report).__name__}")
    fig, ax = new_axes(ax)
    f = report.frequency_hz
    ax.plot(f, report.nominal_added_damping, color=design_color("nominal actuator"), lw=1.4,
            label="nominal actuator")
    ax.plot(f, report.worst_added_damping, color=design_color("worst case over the box"),
            lw=1.4, label="worst case over the box (eq 10)")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_yscale("symlog", linthresh=1.0)
    style_log_axis(ax, "Added damping Re Z_a [N s/m]")
    ax.set_xlabel("Frequency [Hz]")
    ax.set_title(
        f"Passivity: beta* = {report.margin:.4g} "
        f"({'passive' if report.certified else 'not passive'})"
    )
    legend_outside(ax)
    return fig
