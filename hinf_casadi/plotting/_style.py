"""Shared style of every figure: colours, dB, axes, legends, saving (private)."""

from __future__ import annotations

import math
import os

import numpy as np
from matplotlib.figure import Figure

from ..exceptions import ParameterError

__all__ = ["OPEN_LOOP_COLOR", "design_color", "order_colors", "save_figure", "legend_outside",
           "db", "freq_grid", "error_label", "style_log_axis", "bode_axes", "draw_bode",
           "new_axes"]

#: the uncontrolled (open-loop) response, in every figure
OPEN_LOOP_COLOR = "black"
#: palette of designs (tab10 without grey; red is kept for critical points last)
_PALETTE = ("tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink",
            "tab:olive", "tab:cyan", "tab:red")
_ASSIGNED: dict[str, str] = {}


def design_color(label: str) -> str:
    """The colour of a design, the same in every figure of this session.

    Labels are assigned palette colours in order of first use, so a script that
    draws several figures of the same designs shows each in one colour.

    Parameters
    ----------
    label : str
        The design's label (legend text).

    Returns
    -------
    str
        A matplotlib colour name.
    """
    label = str(label)
    if label not in _ASSIGNED:
        _ASSIGNED[label] = _PALETTE[len(_ASSIGNED) % len(_PALETTE)]
    return _ASSIGNED[label]


def order_colors(orders):
    """Discrete colour map and norm for controller orders (a colour bar with one step each).

    Parameters
    ----------
    orders : sequence of int
        The orders to show.

    Returns
    -------
    (cmap, norm, ticks)
        A ``ListedColormap``, a ``BoundaryNorm`` with one bin per order *index*
        and the sorted orders: order ``ticks[i]`` is drawn with value ``i``
        (``cmap(norm(i))``); label the colour bar ticks ``range(len(ticks))``
        with ``ticks``.
    """
    from matplotlib import colormaps
    from matplotlib.colors import BoundaryNorm, ListedColormap

    ticks = sorted({int(k) for k in orders})
    if not ticks:
        raise ParameterError("orders is empty; allowed: at least one controller order")
    base = colormaps["viridis"].resampled(max(len(ticks), 2))
    cmap = ListedColormap([base(i) for i in range(len(ticks))])
    # one bin per order index (orders need not be contiguous): colour = cmap(norm(index))
    norm = BoundaryNorm(np.arange(len(ticks) + 1) - 0.5, cmap.N)
    return cmap, norm, ticks


def legend_outside(ax, **kwargs) -> None:
    """Legend to the right of the axes, off the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              fontsize="small", **kwargs)


def db(h) -> np.ndarray:
    """20 log10 |h| (dB); -inf where h == 0."""
    mag = np.abs(np.asarray(h))
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(mag)


def freq_grid(frequency_hz, default: tuple[float, float, int]) -> np.ndarray:
    if frequency_hz is None:
        lo, hi, n = default
        return np.logspace(math.log10(lo), math.log10(hi), n)
    f = np.asarray(frequency_hz, dtype=float).ravel()
    if f.size < 2 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(
            f"frequency_hz has {f.size} values; allowed: at least 2 finite frequencies > 0 Hz")
    return f


def error_label(erk: float, erc: float) -> str:
    return f"ErK: {100 * erk:+.0f} %, ErC: {100 * erc:+.0f} %".replace("+0 %", "0 %")


def style_log_axis(ax, ylabel: str) -> None:
    ax.set_xscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", alpha=0.5)
    ax.grid(True, which="minor", alpha=0.15)


def bode_axes() -> tuple:
    """A new Bode figure: (figure, magnitude axes, phase axes below it)."""
    fig = Figure(figsize=(7.0, 5.5), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    return fig, ax_m, ax_p


def draw_bode(ax_m, ax_p, f, curves, magnitude_label: str, title: str) -> None:
    """Draw (response, colour, line width, label) curves in dB and degrees, then label the axes."""
    for h, color, lw, label in curves:
        ax_m.plot(f, db(h), color=color, lw=lw, label=label)
        ax_p.plot(f, np.degrees(np.unwrap(np.angle(h))), color=color, lw=lw)
    style_log_axis(ax_m, magnitude_label)
    style_log_axis(ax_p, "Phase [deg]")
    ax_p.set_xlabel("Frequency [Hz]")
    ax_p.set_xlim(f[0], f[-1])
    legend_outside(ax_m)
    ax_m.set_title(title)


def save_figure(fig: Figure, path, formats=("png", "pdf"), dpi: int = 150) -> list[str]:
    """Save a figure as PNG and/or PDF next to each other.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
        Output path without suffix (``out/fig6`` -> ``out/fig6.png``,
        ``out/fig6.pdf``); a given ``.png``/``.pdf`` suffix is replaced.
    formats : sequence of str
        Any of ``"png"``, ``"pdf"``.
    dpi : int
        Resolution of raster output.

    Returns
    -------
    list of str
        The files written.
    """
    if not isinstance(fig, Figure):
        raise TypeError(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    fmts = [formats] if isinstance(formats, str) else list(formats)
    bad = [x for x in fmts if x not in ("png", "pdf")]
    if bad or not fmts:
        raise ParameterError(f"formats = {formats!r}; allowed: 'png', 'pdf'")
    stem = os.fspath(path)
    root, ext = os.path.splitext(stem)
    if ext.lower() in (".png", ".pdf"):
        stem = root
    out = []
    for fmt in fmts:
        target = f"{stem}.{fmt}"
        fig.savefig(target, format=fmt, dpi=dpi)
        out.append(target)
    return out




def new_axes(ax=None, figsize=(7.6, 4.6)):
    """(figure, axes): the given axes and their figure, or a new figure with one axes."""
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.subplots()
    return ax.figure, ax
