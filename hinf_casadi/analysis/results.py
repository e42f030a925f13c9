"""The results of the reduction metric: :class:`PeakReduction` and its :class:`Resonance` rows."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._result import Result

__all__ = ["PeakReduction", "Resonance"]


@dataclass(frozen=True)
class Resonance:
    """One open-loop resonance in the band and what the controller does there.

    Attributes
    ----------
    frequency_hz : float
        Frequency of the local maximum of |T_ol| (Hz).
    open_loop_gain, closed_loop_gain : float
        |T_ol| and |T_cl| there ((m/s^2)/N); closed ``nan`` when unstable.
    reduction_db : float
        20 log10(closed / open); ``nan`` when the loop is unstable.
    """

    frequency_hz: float
    open_loop_gain: float
    closed_loop_gain: float
    reduction_db: float


@dataclass(frozen=True)
class PeakReduction(Result):
    """Vibration reduction at the open-loop peak (Table 2 of the paper).

    Attributes
    ----------
    reduction_db : float
        20 log10(|T_cl(j w_pk)| / |T_ol(j w_pk)|) at the highest open-loop peak
        in the band (negative = reduction); ``nan`` when the closed loop is
        unstable.
    efficiency_percent : float
        100 (1 - 10^(dB/20)) (-31.3 dB <-> 97.3 %); ``nan`` when unstable.
    peak_frequency_hz : float
        Frequency of the highest open-loop peak inside the band.
    open_loop_gain : float
        |T_ol| at the peak (m/s^2/N).
    closed_loop_gain : float
        |T_cl| at the same frequency (``nan`` when unstable).
    stable : bool
        All closed-loop poles in the open left half-plane
        (:func:`hinf_casadi.lft.is_stable`).
    max_pole_real : float
        Largest real part of the closed-loop poles (rad/s).
    band : tuple of float
        (f1, f2) in Hz.
    resonances : tuple of Resonance
        Every open-loop resonance (local maximum of |T_ol|) in the band, by
        frequency; for a multi-mode structure each mode's reduction.
    peak_to_peak_db : float
        20 log10(max |T_cl| / max |T_ol|) with both maxima over
        :data:`PEAK_TO_PEAK_RANGE_HZ` (1 Hz - 100 kHz), each at its own
        frequency: the honest figure, which a controller cannot improve by
        moving a mode instead of damping it. ``nan`` when unstable.
    closed_loop_peak_hz : float
        Where the closed loop's maximum over that range lies.
    """

    reduction_db: float
    efficiency_percent: float
    peak_frequency_hz: float
    open_loop_gain: float
    closed_loop_gain: float
    stable: bool
    max_pole_real: float
    band: tuple
    resonances: tuple = ()
    peak_to_peak_db: float = math.nan
    closed_loop_peak_hz: float = math.nan

    def summary(self) -> str:
        """One line: ``-31.3 dB (97.3 %) at 146.0 Hz`` (plus other resonances) or ``UNSTABLE``."""
        if not self.stable:
            return (f"UNSTABLE (max Re pole = {self.max_pole_real:.4g} rad/s); "
                    f"open-loop peak at {self.peak_frequency_hz:.1f} Hz")
        s = (f"{self.reduction_db:.1f} dB ({self.efficiency_percent:.1f} %) at "
             f"{self.peak_frequency_hz:.1f} Hz; peak to peak {self.peak_to_peak_db:.1f} dB "
             f"(closed-loop peak at {self.closed_loop_peak_hz:.1f} Hz)")
        others = [r for r in self.resonances if r.frequency_hz != self.peak_frequency_hz]
        if others:
            s += "; other resonances: " + ", ".join(
                f"{r.reduction_db:.1f} dB at {r.frequency_hz:.1f} Hz" for r in others)
        return s
