"""Measured structures: a driving-point FRF as a :class:`MeasuredStructure`.

A model-free user has a measured driving-point FRF of the structure, the accelerance
G(j w) = a_1 / f (force at the actuator point to the acceleration there, (m/s^2)/N),
not a model. :func:`validate_frd` checks such data (SISO, continuous time, increasing
finite frequencies, finite values, and units by the end slopes of
:func:`~hinf_casadi.structures.frf_kind`); :class:`MeasuredStructure` wraps them as a
:class:`~hinf_casadi.structures.Structure` without a state space; :func:`sample_frd`
makes such data from a model (tests, studies of noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.interpolate import CubicSpline

from .. import _validate as v
from ..exceptions import ParameterError
from ._base import Structure
from .kind import MIN_POINTS, reject_kind

__all__ = ["MeasuredStructure", "validate_frd"]


def validate_frd(frd, name: str = "structure") -> ct.FrequencyResponseData:
    """Check an FRD structure: SISO, continuous-time, increasing frequencies, finite, accelerance.

    Parameters
    ----------
    frd : control.FrequencyResponseData
        Driving-point accelerance (m/s^2)/N at the actuator point, ``omega`` in rad/s.
    name : str
        How the data are named in error messages.

    Returns
    -------
    control.FrequencyResponseData
        The same object.

    Raises
    ------
    ParameterError
        Wrong shape, fewer than :data:`MIN_POINTS` frequencies, a frequency that is not
        finite and > 0, non-increasing or duplicate frequencies, NaN or infinite entries,
        or slopes that look like another quantity (receptance, mobility, ...).
    """
    if not isinstance(frd, ct.FrequencyResponseData):
        raise TypeError(f"{name} must be a control.FrequencyResponseData, got "
                        f"{type(frd).__name__}")
    data = np.asarray(frd.frdata)
    w = np.asarray(frd.omega, dtype=float)
    if data.ndim != 3 or data.shape[:2] != (1, 1) or w.ndim != 1 or data.shape[2] != w.size:
        raise ParameterError(
            f"{name} has response shape {data.shape} and {w.size} frequencies; allowed: SISO "
            "(1, 1, n) force -> acceleration at the actuator point")
    if frd.dt not in (0, None):
        raise ParameterError(f"{name}.dt = {frd.dt!r}; allowed: continuous-time data (dt = 0)")
    if w.size < MIN_POINTS:
        raise ParameterError(f"{name} has {w.size} frequencies; allowed: >= {MIN_POINTS}")
    f = w / (2 * math.pi)
    bad = np.flatnonzero(~np.isfinite(w) | (w <= 0))
    if bad.size:
        i = int(bad[0])
        raise ParameterError(f"{name}: frequency [{i}] = {f[i]!r} Hz; allowed: finite and > 0 "
                             "(drop a DC bin)")
    d = np.diff(w)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0])
        what = "duplicate" if d[i] == 0 else "non-increasing"
        raise ParameterError(
            f"{name}: {what} frequencies: [{i}] = {f[i]!r} Hz and [{i + 1}] = {f[i + 1]!r} Hz; "
            "allowed: strictly increasing")
    g = data[0, 0]
    bad = np.flatnonzero(~np.isfinite(g))
    if bad.size:
        i = int(bad[0])
        raise ParameterError(f"{name}: response [{i}] at {f[i]:.6g} Hz is {g[i]!r}; allowed: "
                             f"finite ({bad.size} non-finite entries)")
    reject_kind(frd, name)
    return frd




@dataclass(frozen=True, eq=False)
class MeasuredStructure(Structure):
    """A structure known only by its measured driving-point accelerance.

    Parameters
    ----------
    frd : control.FrequencyResponseData
        SISO accelerance (m/s^2)/N at the actuator point, ``omega`` in rad/s; checked
        by :func:`validate_frd`.
    label : str, optional
        Name for reports (default: the data's own name).
    phase_error_deg : float
        Stated phase uncertainty of the data in degrees (>= 0): checks that depend on
        the phase (the structure's own damping Re Z_s) account for it.

    Notes
    -----
    :meth:`state_space` is ``None``: analyses that need poles use a data-based method
    (the Nyquist test of the measured loop, zero exclusion per measured frequency) or
    refuse with the reason. :meth:`accelerance` interpolates the data (cubic in log
    frequency) and refuses frequencies outside :attr:`frequency_range_hz`.
    """

    frd: ct.FrequencyResponseData
    label: str = ""
    phase_error_deg: float = 0.0

    def __post_init__(self):
        validate_frd(self.frd)
        object.__setattr__(self, "phase_error_deg",
                           v.nonnegative("phase_error_deg", self.phase_error_deg, "deg"))
        name = getattr(self.frd, "name", "") or ""
        if not self.label and name and not name.startswith("sys["):
            object.__setattr__(self, "label", name)

    @property
    def name(self) -> str:
        """The label, else ``"measured FRF"``."""
        return self.label or "measured FRF"

    @property
    def frequency_hz(self) -> np.ndarray:
        """The measured frequencies (Hz)."""
        return np.asarray(self.frd.omega, dtype=float) / (2 * math.pi)

    @property
    def data(self) -> np.ndarray:
        """The measured accelerance values ((m/s^2)/N)."""
        return np.asarray(self.frd.frdata)[0, 0].astype(complex)

    @property
    def frequency_range_hz(self) -> tuple[float, float]:
        """(first, last) measured frequency in Hz."""
        f = self.frequency_hz
        return float(f[0]), float(f[-1])

    def state_space(self) -> None:
        """None: measured data have no state space."""
        return None

    def accelerance(self, frequency_hz) -> np.ndarray:
        """The data at ``frequency_hz``, cubic in log frequency between measured points.

        Raises
        ------
        ParameterError
            A frequency outside :attr:`frequency_range_hz` (nothing is measured there).
        """
        f = np.asarray(frequency_hz, dtype=float)
        lo, hi = self.frequency_range_hz
        if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < lo * (1 - 1e-12)) \
                or np.any(f > hi * (1 + 1e-12)):
            raise ParameterError(
                f"frequency_hz spans {np.min(f) if f.size else math.nan:.6g}-"
                f"{np.max(f) if f.size else math.nan:.6g} Hz; allowed: inside the measured "
                f"range {lo:.6g}-{hi:.6g} Hz of {self.describe()}")
        x = np.log(self.frequency_hz)
        g = self.data
        xe = np.clip(np.log(f), x[0], x[-1])
        return CubicSpline(x, g.real)(xe) + 1j * CubicSpline(x, g.imag)(xe)

    def describe(self) -> str:
        """``"measured FRF ('name', n points, f1-f2 Hz)"``."""
        f1, f2 = self.frequency_range_hz
        label = f"'{self.label}', " if self.label else ""
        return f"measured FRF ({label}{self.frequency_hz.size} points, {f1:.4g}-{f2:.4g} Hz)"
