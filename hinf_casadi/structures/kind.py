"""What an FRF or a model measures, from its end slopes: the units check of every structure.

An accelerance (force -> acceleration) rises at +40 dB/decade below the first mode
(flat for a free structure) and flattens to a mass line above the last one; a
receptance is flat below and falls at -40 dB/decade above; a mobility rises at +20 and
falls at -20. :func:`frf_kind` classifies data or a model by these slopes, and
:func:`reject_kind` refuses anything that clearly is not an accelerance.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import ParameterError
from ..lft import frf

__all__ = ["FRF_KINDS", "MIN_POINTS", "frf_kind", "frf_slopes", "classify_slopes", "reject_kind",
           "kind_message"]

#: End slopes (low, high) in dB/decade of the FRF kinds recognised by :func:`frf_kind`.
FRF_KINDS = {
    "accelerance (force -> acceleration), grounded": (40.0, 0.0),
    "accelerance (force -> acceleration), free": (0.0, 0.0),
    "mobility (force -> velocity), grounded": (20.0, -20.0),
    "mobility (force -> velocity), free": (-20.0, -20.0),
    "receptance (force -> displacement), grounded": (0.0, -40.0),
    "receptance (force -> displacement), free": (-40.0, -40.0),
    "dynamic stiffness (displacement -> force)": (0.0, 40.0),
    "mechanical impedance (velocity -> force)": (-20.0, 20.0),
    "apparent mass (acceleration -> force)": (-40.0, 0.0),
}
#: Tolerance (dB/decade) of the slope classification of measured data.
SLOPE_TOL_DATA = 12.0
#: Tolerance (dB/decade) for a state-space model (asymptotes computed far from its poles).
SLOPE_TOL_MODEL = 5.0
#: Fewest frequencies accepted in an FRD structure.
MIN_POINTS = 8


def _running_median(y: np.ndarray, x: np.ndarray, half_width: float) -> np.ndarray:
    """Median of y over |x' - x| <= half_width at each x (x sorted)."""
    lo = np.searchsorted(x, x - half_width, side="left")
    hi = np.searchsorted(x, x + half_width, side="right")
    return np.array([np.median(y[a:b]) for a, b in zip(lo, hi, strict=True)])


def frf_slopes(frequency_hz, response) -> tuple[float, float]:
    """Slopes (dB/decade) of |H| at the low and the high end of an FRF.

    The log magnitude is smoothed by a running median over +-0.05 decade (which removes
    lightly damped peaks and notches), then a straight line is fitted over the lowest
    and the highest min(0.5, span / 5) decade.

    Parameters
    ----------
    frequency_hz : array_like
        Increasing frequencies (Hz, > 0).
    response : array_like of complex
        FRF values at those frequencies.

    Returns
    -------
    (low, high) : tuple of float
        dB/decade; ``nan`` when the data span less than 0.5 decade.
    """
    f = np.asarray(frequency_hz, dtype=float).ravel()
    h = np.abs(np.asarray(response, dtype=complex).ravel())
    x = np.log10(f)
    span = float(x[-1] - x[0]) if x.size > 1 else 0.0
    if span < 0.5 or x.size < MIN_POINTS:
        return math.nan, math.nan
    tiny = np.finfo(float).tiny
    mdb = 20.0 * np.log10(np.maximum(h, tiny))
    sm = _running_median(mdb, x, 0.05)
    w = min(0.5, span / 5.0)
    out = []
    for sel in (x <= x[0] + w, x >= x[-1] - w):
        if np.count_nonzero(sel) < 3:
            out.append(math.nan)
        else:
            out.append(float(np.polyfit(x[sel], sm[sel], 1)[0]))
    return out[0], out[1]


def classify_slopes(lo: float, hi: float, tol: float) -> str:
    """The key of :data:`FRF_KINDS` nearest to the end slopes (lo, hi) within ``tol``, or
    ``"unclear"``."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "unclear"
    best, dist = "unclear", math.inf
    for name, (a, b) in FRF_KINDS.items():
        d = max(abs(lo - a), abs(hi - b))
        if d < dist:
            best, dist = name, d
    return best if dist <= tol else "unclear"


def frf_kind(structure) -> tuple[str, float, float]:
    """What an FRF or a SISO model looks like from its end slopes.

    Parameters
    ----------
    structure : control.FrequencyResponseData or control.StateSpace
        SISO. For a model the slopes are its asymptotes, evaluated three decades
        beyond its slowest and fastest pole.

    Returns
    -------
    (kind, low, high) : tuple
        ``kind`` is a key of :data:`FRF_KINDS` or ``"unclear"``; ``low``, ``high`` the
        end slopes in dB/decade.

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> from hinf_casadi.structures import frf_kind
    >>> frf_kind(hc.SDOFStructure.paper().state_space())[0]
    'accelerance (force -> acceleration), grounded'
    """
    if hasattr(structure, "frdata"):   # control.FrequencyResponseData
        f = np.asarray(structure.omega, dtype=float) / (2 * math.pi)
        lo, hi = frf_slopes(f, np.asarray(structure.frdata)[0, 0])
        return classify_slopes(lo, hi, SLOPE_TOL_DATA), lo, hi
    A = np.asarray(structure.A, dtype=float)
    mags = np.abs(np.linalg.eigvals(A)) if A.size else np.zeros(0)
    mags = mags[mags > 1e-8 * mags.max()] if mags.size else mags  # rigid-body poles are 0
    w_lo = 1e-3 * mags.min() if mags.size else 1.0
    w_hi = 1e3 * mags.max() if mags.size else 1.0
    w = np.array([w_lo, 10 * w_lo, w_hi, 10 * w_hi])
    g = np.abs(frf(structure, w)[:, 0, 0])
    tiny = np.finfo(float).tiny
    db = 20.0 * np.log10(np.maximum(g, tiny))
    lo, hi = float(db[1] - db[0]), float(db[3] - db[2])
    return classify_slopes(lo, hi, SLOPE_TOL_MODEL), lo, hi


def kind_message(kind: str, lo: float, hi: float, what: str) -> str:
    """Why ``what`` (of kind ``kind``, end slopes lo/hi in dB/decade) is not an accelerance."""
    return (
        f"{what} looks like a {kind}, not an accelerance (force [N] -> acceleration [m/s^2] "
        f"at the actuator point): its magnitude changes at {lo:+.0f} dB/decade at the low end "
        f"and {hi:+.0f} dB/decade at the high end, while an accelerance rises at +40 "
        "dB/decade below the first mode (flat if free) and flattens to a mass line above the "
        "last one. Convert it (receptance x (j w)^2, mobility x j w) or check the units")


def reject_kind(structure, what: str) -> None:
    """Raise ParameterError when an FRD or a SISO model clearly is not an accelerance.

    Parameters
    ----------
    structure : control.FrequencyResponseData or control.StateSpace
        SISO data or model.
    what : str
        How it is named in the message.

    Raises
    ------
    ParameterError
        Its end slopes match another quantity (receptance, mobility, impedance, ...).
    """
    kind, lo, hi = frf_kind(structure)
    if kind == "unclear" or kind.startswith("accelerance"):
        return
    raise ParameterError(kind_message(kind, lo, hi, what))


