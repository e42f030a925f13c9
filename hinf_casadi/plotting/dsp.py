"""Figures of the DSP path: alpha* against the sample rate; the implemented deficit curve."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from ..exceptions import ParameterError
from ._style import design_color, legend_outside, style_log_axis

__all__ = ["plot_margin_vs_fs", "plot_deficit"]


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


def plot_deficit(report, structure=None, ax=None) -> Figure:
    """The implemented controller's deficit d(f) against a structure's own damping Re Z_s.

    Duck-typed: ``report`` is a :class:`~hinf_casadi.robust.SampledPassivityReport`
    (``Implementation.passivity``); the structure's damping comes from its
    ``structure_damping`` method, so this module imports nothing above its layer.

    Parameters
    ----------
    report : SampledPassivityReport
        The certificate (``frequency_hz``, ``deficit_ns_per_m``,
        ``fundamental_deficit_ns_per_m``, ``floor``).
    structure : object, optional
        A structure model or measured FRF (any form ``as_structure`` accepts): its
        Re Z_s is drawn (a band between the worst and best value within its stated
        phase error), and the check's status is in the title.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is created if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Damping [N s/m] (log) against frequency [Hz] (log): d(f) (solid), the
        fundamental deficit (dashed), the assumed floor (grey), fs/2 (vertical), and
        the structure's Re Z_s.
    """
    for name in ("frequency_hz", "deficit_ns_per_m", "fundamental_deficit_ns_per_m", "floor"):
        if not hasattr(report, name):
            raise TypeError(f"report must be a SampledPassivityReport (no {name!r}), got "
                            f"{type(report).__name__}")
    if ax is None:
        fig = Figure(figsize=(7.6, 4.6), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    f = np.asarray(report.frequency_hz, dtype=float)
    d = np.asarray(report.deficit_ns_per_m, dtype=float)
    d0 = np.asarray(report.fundamental_deficit_ns_per_m, dtype=float)
    tiny = 1e-3
    ax.plot(f, np.where(d > tiny, d, np.nan), color="C3", lw=1.6,
            label="deficit d(f): damping the structure must have (certified)")
    ax.plot(f, np.where(d0 > tiny, d0, np.nan), color="C3", ls="--", lw=1.0,
            label="fundamental deficit max(0, -min Re Z_a,impl)")
    floor = np.asarray(report.floor(f), dtype=float)
    if np.any(floor > 0):
        ax.plot(f, np.where(floor > 0, floor, np.nan), color="0.5", lw=1.0,
                label="assumed floor")
    title = "Deficit d(f) of the implemented impedance"
    if structure is not None:
        fs_, lo, hi = report.structure_damping(structure)
        if fs_.size:
            ax.fill_between(fs_, np.maximum(lo, tiny), np.maximum(hi, tiny), color="C0",
                            alpha=0.25, lw=0)
            ax.plot(fs_, np.where(lo > tiny, lo, np.nan), color="C0", lw=1.2,
                    label="structure: Re Z_s (worst within the phase error)")
        status = report.check(structure).status
        title += f"; the structure's own damping: {status}"
    dsp = getattr(report, "dsp", None)
    if dsp is not None:
        ax.axvline(dsp.nyquist_hz, color="k", lw=0.8, ls=":",
                   label=f"fs/2 = {dsp.nyquist_hz:g} Hz")
        import textwrap

        title += "\n" + "\n".join(textwrap.wrap(dsp.describe(), 80))
    ax.set_xscale("log")
    n_harm = getattr(report, "alias_harmonics", None)
    if dsp is not None and n_harm:
        # the computed harmonics (a floor carried beyond them is not drawn to its end)
        ax.set_xlim(f[0], min(f[-1], (n_harm + 1) * dsp.fs))
    ax.set_yscale("log")
    style_log_axis(ax, "Damping [N s/m]")
    ax.set_xlabel("Frequency [Hz]")
    ax.set_title(title, fontsize=8, loc="left")
    legend_outside(ax)
    return fig
