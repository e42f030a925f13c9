"""Figures of the paper and of designs (matplotlib; headless-safe).

Every function returns a :class:`matplotlib.figure.Figure` created without
pyplot, so nothing depends on a GUI backend or on global figure state, and
figures are garbage-collected like any other object. Frequency axes are in
Hz (logarithmic), magnitudes in dB, every axis is labelled with its unit.
:func:`save_figure` writes PNG and PDF.

* :func:`plot_transmissibility` -- Fig. 3: Bode plot of T_xv x1 (eq 3) with
  the band where eq (9) holds shaded.
* :func:`plot_fig6` / :func:`plot_paper_frf` -- Fig. 6: disturbance force to
  structure acceleration without control and with each controller, one panel
  per actuator error case (ErK, ErC).
* :func:`plot_controller_bode` -- Bode plot of one or more controllers K(s).
* :func:`plot_robustness` -- the robustness heat-map (delegates to
  ``RobustnessReport.plot``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping

import control as ct
import numpy as np
from matplotlib.figure import Figure

from .archive import PaperFRF, paper_frf
from .design import Design
from .models import ProofMassActuator, SDOFStructure, VirtualStructure, transmissibility, valid_band

__all__ = [
    "plot_transmissibility",
    "plot_fig6",
    "plot_paper_frf",
    "plot_controller_bode",
    "plot_robustness",
    "save_figure",
]

# Colours of the paper's Fig. 6: blue without control, red Controller 1, green Controller 2.
_COLORS = ("tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:olive")
_OPEN_COLOR = "tab:blue"


def _db(h) -> np.ndarray:
    """20 log10 |h| (dB); -inf where h == 0."""
    mag = np.abs(np.asarray(h))
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(mag)


def _freq(frequency_hz, default: tuple[float, float, int]) -> np.ndarray:
    if frequency_hz is None:
        lo, hi, n = default
        return np.logspace(math.log10(lo), math.log10(hi), n)
    f = np.asarray(frequency_hz, dtype=float).ravel()
    if f.size < 2 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError(
            f"frequency_hz must hold at least 2 finite frequencies > 0 Hz, got {f.size} values"
        )
    return f


def _error_label(erk: float, erc: float) -> str:
    return f"ErK: {100 * erk:+.0f} %, ErC: {100 * erc:+.0f} %".replace("+0 %", "0 %")


def _style(ax, ylabel: str) -> None:
    ax.set_xscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", alpha=0.5)
    ax.grid(True, which="minor", alpha=0.15)


def plot_transmissibility(
    actuator: ProofMassActuator | None = None,
    vs: VirtualStructure | None = None,
    frequency_hz=None,
) -> Figure:
    """Fig. 3: Bode plot of T_xv x1(s) = X_v/X_1 (eq 3) with the valid band shaded.

    The shaded band is where the design condition eq (9) holds
    (:func:`~hinf_casadi.valid_band`), inside which T_xv x1 ~ 1 (eq 4):
    gain 0 dB and phase 0 deg.

    Parameters
    ----------
    actuator : ProofMassActuator, optional
        Default :meth:`ProofMassActuator.paper` (Table 1).
    vs : VirtualStructure, optional
        Default :meth:`VirtualStructure.paper` (Table 1).
    frequency_hz : array_like, optional
        Frequencies in Hz; default 1 Hz - 1 MHz (2000 log-spaced points).

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: magnitude (dB) and phase (deg) against frequency (Hz).
    """
    actuator = ProofMassActuator.paper() if actuator is None else actuator
    vs = VirtualStructure.paper() if vs is None else vs
    f = _freq(frequency_hz, (1.0, 1e6, 2000))
    T = transmissibility(actuator, vs)
    num = np.asarray(T.num[0][0], dtype=float)
    den = np.asarray(T.den[0][0], dtype=float)
    s = 2j * np.pi * f
    h = np.polyval(num, s) / np.polyval(den, s)
    f_lo, f_hi = valid_band(actuator, vs)

    fig = Figure(figsize=(7.0, 5.5), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    for ax in (ax_m, ax_p):
        ax.axvspan(f_lo, f_hi, color="tab:green", alpha=0.12, lw=0,
                   label=f"eq (9) holds: {f_lo:.3g} Hz - {f_hi / 1e3:.3g} kHz")
        ax.axvline(f_lo, color="tab:green", lw=0.8, ls="--")
        ax.axvline(f_hi, color="tab:green", lw=0.8, ls="--")
    ax_m.plot(f, _db(h), color=_OPEN_COLOR, lw=1.5, label=r"$T_{x_v x_1}$")
    ax_p.plot(f, np.degrees(np.unwrap(np.angle(h))), color=_OPEN_COLOR, lw=1.5)
    _style(ax_m, "Magnitude [dB]")
    _style(ax_p, "Phase [deg]")
    ax_p.set_xlabel("Frequency [Hz]")
    ax_p.set_xlim(f[0], f[-1])
    ax_m.legend(loc="lower left", fontsize=8)
    ax_m.set_title(r"Fig. 3: transfer property from $x_1$ to $x_v$ (eq 3)")
    return fig


def _as_controller(obj) -> ct.StateSpace:
    if isinstance(obj, Design):
        return obj.controller
    if isinstance(obj, ct.StateSpace):
        return obj
    if isinstance(obj, ct.TransferFunction):
        return ct.ss(obj)
    raise TypeError(
        f"controllers must map names to Design or control.StateSpace, got {type(obj).__name__}"
    )


def plot_fig6(
    controllers: Mapping,
    actuator: ProofMassActuator | None = None,
    structure: SDOFStructure | None = None,
    errors=((0.0, 0.0), (0.5, -0.5)),
    frequency_hz=None,
) -> Figure:
    """Fig. 6: FRF without control and with each controller, per actuator error case.

    Disturbance force (N) to structure acceleration (m/s^2) on the actual
    system of Fig. 5 (no virtual structure; u = K a_1), see
    :func:`~hinf_casadi.archive.paper_frf`.

    Parameters
    ----------
    controllers : mapping of str to Design or control.StateSpace
        E.g. ``{"Controller 1": d1, "Controller 2": d2}`` (drawn red, green, ...).
    actuator : ProofMassActuator, optional
        Nominal actuator; default Table 1.
    structure : SDOFStructure, optional
        Controlled object; default Section 4.1.
    errors : sequence of (float, float)
        Actuator error cases (ErK, ErC) as fractions, one panel each; default
        the paper's (0, 0) and (+0.5, -0.5).
    frequency_hz : array_like, optional
        Frequencies in Hz; default 10 Hz - 2 kHz (3000 log-spaced points).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(controllers, Mapping) or not controllers:
        raise TypeError("controllers must be a non-empty mapping of name -> controller")
    actuator = ProofMassActuator.paper() if actuator is None else actuator
    f = _freq(frequency_hz, (10.0, 2000.0, 3000))
    frfs = {name: paper_frf(_as_controller(K), actuator, structure, errors, f)
            for name, K in controllers.items()}
    return plot_paper_frf(frfs)


def plot_paper_frf(frfs: Mapping[str, PaperFRF]) -> Figure:
    """Draw Fig. 6 from precomputed (e.g. archived) :class:`PaperFRF` objects.

    Parameters
    ----------
    frfs : mapping of str to PaperFRF
        One entry per controller, all with the same frequencies and error
        cases. The open-loop curve is taken from the first entry. An unstable
        closed loop is not drawn (its FRF is not a steady-state response); its
        legend entry says "unstable".

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(frfs, Mapping) or not frfs:
        raise TypeError("frfs must be a non-empty mapping of name -> PaperFRF")
    items = list(frfs.items())
    first = items[0][1]
    for name, frf in items:
        if not isinstance(frf, PaperFRF):
            raise TypeError(f"frfs[{name!r}] is a {type(frf).__name__}, not a PaperFRF")
        if frf.errors.shape != first.errors.shape or not np.array_equal(
                frf.frequency_hz, first.frequency_hz):
            raise ValueError(f"frfs[{name!r}] has different frequencies or error cases")
    ncase = first.errors.shape[0]
    f = first.frequency_hz
    fig = Figure(figsize=(7.5, 3.2 * ncase + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(ncase, 1, sharex=True, squeeze=False)[:, 0])
    for i, ax in enumerate(axes):
        erk, erc = first.errors[i]
        ax.plot(f, _db(first.open_loop[i]), color=_OPEN_COLOR, lw=1.4, label="Without control")
        for j, (name, frf) in enumerate(items):
            color = _COLORS[j % len(_COLORS)]
            if frf.closed_loop_stable[i]:
                ax.plot(f, _db(frf.closed_loop[i]), color=color, lw=1.4, label=name)
            else:
                ax.plot([], [], color=color, lw=1.4, ls=":", label=f"{name}: unstable")
        _style(ax, "Acceleration / force [dB re 1 (m/s$^2$)/N]")
        ax.set_title(f"({chr(ord('a') + i)}) {_error_label(erk, erc)}", fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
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
    from .lft import freqresp

    if isinstance(controllers, Mapping):
        items = [(str(k), _as_controller(v)) for k, v in controllers.items()]
        if not items:
            raise TypeError("controllers must not be empty")
    else:
        K = _as_controller(controllers)
        items = [(f"K (order {K.nstates})", K)]
    f = _freq(frequency_hz, (1.0, 1e5, 2000))
    fig = Figure(figsize=(7.0, 5.5), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    for j, (name, K) in enumerate(items):
        if K.ninputs != 1 or K.noutputs != 1:
            raise ValueError(f"controller {name!r} must be SISO, it is "
                             f"{K.noutputs}x{K.ninputs}")
        h = freqresp(K, 2 * np.pi * f)[:, 0, 0]
        color = _COLORS[(j + 1) % len(_COLORS)] if len(items) > 1 else _OPEN_COLOR
        ax_m.plot(f, _db(h), color=color, lw=1.4, label=name)
        ax_p.plot(f, np.degrees(np.unwrap(np.angle(h))), color=color, lw=1.4)
    _style(ax_m, "Magnitude [dB re 1 N/(m/s$^2$)]")
    _style(ax_p, "Phase [deg]")
    ax_p.set_xlabel("Frequency [Hz]")
    ax_p.set_xlim(f[0], f[-1])
    ax_m.legend(loc="best", fontsize=8)
    ax_m.set_title("Controller K(s): u [N] = K y' [m/s$^2$]")
    return fig


def plot_robustness(report, **kwargs) -> Figure:
    """Robustness heat-map over the actuator error box (eq 10).

    Delegates to ``report.plot(**kwargs)`` of a ``RobustnessReport``
    (robustness module) and returns its figure.

    Parameters
    ----------
    report : RobustnessReport
        The report to draw.
    **kwargs
        Passed to ``report.plot``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plot = getattr(report, "plot", None)
    if plot is None:
        raise TypeError(f"report must have a plot() method, got {type(report).__name__}")
    out = plot(**kwargs)
    if isinstance(out, Figure):
        return out
    fig = getattr(out, "figure", None)
    if isinstance(fig, Figure):
        return fig
    raise TypeError(f"report.plot() returned {type(out).__name__}, not a Figure")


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
        raise ValueError(f"formats = {formats!r}; allowed: 'png', 'pdf'")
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
