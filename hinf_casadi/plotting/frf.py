"""Frequency-response figures: controller Bode plots and Fig. 6 from computed FRFs."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from ..exceptions import ParameterError
from ..lft import as_controller, frf
from ._style import (
    OPEN_LOOP_COLOR,
    bode_axes,
    db,
    design_color,
    draw_bode,
    error_label,
    freq_grid,
    legend_outside,
    style_log_axis,
)

__all__ = ["plot_controller_bode", "plot_paper_frf", "plot_transmissibility_curve"]


def plot_paper_frf(frfs) -> Figure:
    """Draw Fig. 6 from precomputed (e.g. archived) :class:`PaperFRF` objects.

    Parameters
    ----------
    frfs : PaperFRF or mapping of str to PaperFRF
        One entry per controller (:func:`hinf_casadi.paper.paper_frf`), all with
        the same frequencies and error
        cases. The open-loop curve is taken from the first entry. An unstable
        closed loop is not drawn (its FRF is not a steady-state response); its
        legend entry says "unstable".

    Returns
    -------
    matplotlib.figure.Figure
    """
    if hasattr(frfs, "closed_loop_stable"):   # one PaperFRF
        frfs = {"controller": frfs}
    if not isinstance(frfs, Mapping) or not frfs:
        raise TypeError("frfs must be a PaperFRF or a non-empty mapping of name -> PaperFRF")
    items = list(frfs.items())
    first = items[0][1]
    for name, resp in items:
        if not hasattr(resp, "closed_loop_stable"):
            raise TypeError(f"frfs[{name!r}] is a {type(resp).__name__}, not a PaperFRF")
        if resp.errors.shape != first.errors.shape or not np.array_equal(
                resp.frequency_hz, first.frequency_hz):
            raise ParameterError(f"frfs[{name!r}] has different frequencies or error cases "
                                 "than the first entry; allowed: the same for all")
    ncase = first.errors.shape[0]
    f = first.frequency_hz
    fig = Figure(figsize=(7.5, 3.2 * ncase + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(ncase, 1, sharex=True, squeeze=False)[:, 0])
    for i, ax in enumerate(axes):
        erk, erc = first.errors[i]
        ax.plot(f, db(first.open_loop[i]), color=OPEN_LOOP_COLOR, lw=1.4,
                label="Without control")
        for name, resp in items:
            color = design_color(name)
            if resp.closed_loop_stable[i]:
                ax.plot(f, db(resp.closed_loop[i]), color=color, lw=1.4, label=name)
            else:
                ax.plot([], [], color=color, lw=1.4, ls=":", label=f"{name}: unstable")
        style_log_axis(ax, "Acceleration / force [dB re 1 (m/s$^2$)/N]")
        ax.set_title(f"({chr(ord('a') + i)}) {error_label(erk, erc)}", fontsize=10)
        legend_outside(ax)
    axes[-1].set_xlabel("Frequency [Hz]")
    axes[-1].set_xlim(f[0], f[-1])
    fig.suptitle("Fig. 6: frequency response, disturbance force to structure acceleration",
                 fontsize=11)
    return fig


def plot_controller_bode(controllers, frequency_hz=None) -> Figure:
    """Bode plot of controllers K(s) (input y' in m/s^2, output u in N).

    Parameters
    ----------
    controllers : Design, control.StateSpace, or mapping of str to either
        One controller, or several to compare (e.g. full order vs order 4, 2).
    frequency_hz : array_like, optional
        Frequencies in Hz; default 1 Hz - 100 kHz (2000 log-spaced points).

    Returns
    -------
    matplotlib.figure.Figure
        Magnitude in dB re 1 N/(m/s^2) and phase in degrees against Hz.
    """
    if isinstance(controllers, Mapping):
        items = [(str(k), as_controller(c, ninputs=1, noutputs=1, name=f"controllers[{k!r}]"))
                 for k, c in controllers.items()]
        if not items:
            raise TypeError("controllers must not be empty")
    else:
        K = as_controller(controllers, ninputs=1, noutputs=1, name="controllers")
        items = [(f"K (order {K.nstates})", K)]
    f = freq_grid(frequency_hz, (1.0, 1e5, 2000))
    fig, ax_m, ax_p = bode_axes()
    curves = [(frf(K, 2 * np.pi * f)[:, 0, 0], design_color(name), 1.4, name) for name, K in items]
    draw_bode(ax_m, ax_p, f, curves, "Magnitude [dB re 1 N/(m/s$^2$)]",
               "Controller K(s): u [N] = K y' [m/s$^2$]")
    return fig


def plot_transmissibility_curve(frequency_hz, response, band_hz) -> Figure:
    """Fig. 3 from a computed T_xv x1(j w): Bode plot with the band of eq (9) shaded.

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies (Hz).
    response : array_like of complex
        T_xv x1 at those frequencies (dimensionless).
    band_hz : (float, float)
        Where eq (9) holds (Hz), from :func:`hinf_casadi.valid_band`.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: magnitude (dB) and phase (deg) against frequency (Hz).
    """
    f = np.asarray(frequency_hz, dtype=float)
    h = np.asarray(response, dtype=complex)
    f_lo, f_hi = band_hz
    fig, ax_m, ax_p = bode_axes()
    for ax in (ax_m, ax_p):
        ax.axvspan(f_lo, f_hi, color="tab:green", alpha=0.12, lw=0,
                   label=f"eq (9) holds: {f_lo:.3g} Hz - {f_hi / 1e3:.3g} kHz")
        ax.axvline(f_lo, color="tab:green", lw=0.8, ls="--")
        ax.axvline(f_hi, color="tab:green", lw=0.8, ls="--")
    draw_bode(ax_m, ax_p, f, [(h, OPEN_LOOP_COLOR, 1.5, r"$T_{x_v x_1}$")], "Magnitude [dB]",
              r"Fig. 3: transfer property from $x_1$ to $x_v$ (eq 3)")
    return fig
