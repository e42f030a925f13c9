"""Figures of actuator identification: measured and fitted FRF, residuals."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ._style import OPEN_LOOP_COLOR, design_color

__all__ = ["plot_actuator_fit"]


def plot_actuator_fit(fit) -> Figure:
    """Measured and fitted FRF (magnitude, phase) and the relative residual.

    Parameters
    ----------
    fit : ActuatorFit
        From :func:`hinf_casadi.identify_actuator`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not hasattr(fit, "fitted"):
        raise TypeError(f"fit must be an ActuatorFit, got {type(fit).__name__}")
    unit = "1" if fit.kind == "blocked_force" else "(m/s^2)/N"
    fig = Figure(figsize=(7.6, 7.0), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    f = fit.frequency_hz
    col = design_color("actuator fit")
    ax1.semilogx(f, 20 * np.log10(np.abs(fit.measured)), ".", ms=3,
                 color=OPEN_LOOP_COLOR, label="measured")
    ax1.semilogx(f, 20 * np.log10(np.abs(fit.fitted)), "-", color=col, label="fit")
    ax1.set_ylabel(f"|H| [dB re {unit}]")
    ax1.set_title(f"Actuator identification ({fit.kind})")
    ax1.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax2.semilogx(f, np.degrees(np.angle(fit.measured)), ".", ms=3, color=OPEN_LOOP_COLOR)
    ax2.semilogx(f, np.degrees(np.angle(fit.fitted)), "-", color=col)
    ax2.set_ylabel("phase [deg]")
    ax3.semilogx(f, 100 * np.abs(fit.residuals), ".", ms=3, color=col)
    ax3.set_ylabel("|fit / measured - 1| [%]")
    ax3.set_xlabel("frequency [Hz]")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, which="both", alpha=0.3)
    return fig
