"""Figures of the DSP path: alpha* of the sampled loop against the sample rate."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from ..exceptions import ParameterError
from ._style import design_color, legend_outside, style_log_axis

__all__ = ["plot_margin_vs_fs"]


def plot_margin_vs_fs(sweeps, ax=None) -> Figure:
    """alpha* of the sampled loop against the sample rate (choosing the sample rate).

    Parameters
    ----------
    sweeps : FsSweep or mapping of str to FsSweep
        From :func:`hinf_casadi.dsp.sweep_fs`; several designs share one axes.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is created if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        alpha* [-] against fs [Hz] (log): the sampled loop (solid, markers), the
        continuous-time estimate with delays (dashed), continuous time without the
        DSP (dotted), alpha* = 1 (grey) and the lowest fs keeping alpha* >= 1
        (vertical line).
    """
    items = list(sweeps.items()) if isinstance(sweeps, Mapping) else [("sampled loop", sweeps)]
    if not items:
        raise ParameterError("sweeps is empty; allowed: an FsSweep or a mapping of them")
    for name, sw in items:
        if not hasattr(sw, "margin_estimate"):
            raise TypeError(f"sweeps[{name!r}] must be an FsSweep, got {type(sw).__name__}")
    if ax is None:
        fig = Figure(figsize=(7.6, 4.6), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    top = 1.0
    for name, sw in items:
        color = design_color(name)
        m = np.where(np.isfinite(sw.margin), sw.margin, np.nan)
        e = np.where(np.isfinite(sw.margin_estimate), sw.margin_estimate, np.nan)
        ax.plot(sw.fs, m, color=color, marker="o", ms=3.5, lw=1.5,
                label=f"{name}: sampled loop")
        ax.plot(sw.fs, e, color=color, ls="--", lw=1.0, label=f"{name}: estimate (delays)")
        if math.isfinite(sw.margin_continuous):
            ax.axhline(sw.margin_continuous, color=color, ls=":", lw=1.0,
                       label=f"{name}: continuous time, {sw.margin_continuous:.3g}")
            top = max(top, sw.margin_continuous)
        if math.isfinite(sw.lowest_fs_hz):
            ax.axvline(sw.lowest_fs_hz, color=color, lw=0.8, alpha=0.7,
                       label=f"{name}: lowest fs {sw.lowest_fs_hz:.4g} Hz")
        if np.any(np.isfinite(m)):
            top = max(top, float(np.nanmax(m)))
    ax.axhline(1.0, color="0.5", lw=1.0, label="alpha* = 1 (the box of eq 10)")
    ax.set_xscale("log")
    ax.set_ylim(0.0, 1.1 * top)
    style_log_axis(ax, "alpha* [-]")
    ax.set_xlabel("Sample rate fs [Hz]")
    first = items[0][1]
    filt = "no filter" if first.antialias is None else first.antialias.describe()
    ax.set_title(f"Robust stability margin of the sampled loop ({first.model})\n"
                 f"delay {first.delay_samples} sample(s), {filt}", fontsize=10)
    legend_outside(ax)
    return fig
