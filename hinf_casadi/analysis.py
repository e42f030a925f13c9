"""Closed loops with an actual structure and the paper's reduction metric (Section 4).

The controller is designed on the virtual structure (eqs 6-8) but runs on the
real system of Fig. 2(a): the actuator mounted on the actual structure, with
the structure's acceleration a_1 fed back in place of y' (eq 4: x_v ~ x_1).
All loops use the design convention u = K a_1 (positive feedback, as
u = K y' in Fig. 4(b)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.optimize import minimize_scalar

from . import _validate as v
from .lft import freqresp, lower_lft
from .models import ProofMassActuator, actual_system
from .plant import GeneralizedPlant

__all__ = ["PeakReduction", "closed_loop", "open_loop", "peak_reduction"]


def _loop_plant(structure, actuator: ProofMassActuator) -> GeneralizedPlant:
    """actual_system with a_1 both as performance output and as measurement."""
    G = actual_system(structure, actuator)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    sys = ct.ss(A, B, np.vstack([C, C]), np.vstack([D, D]), inputs=["f", "u"],
                outputs=["a_1", "a_1_meas"], states=list(G.state_labels),
                name="actual_loop_plant")
    return GeneralizedPlant(sys, 1, 1, actuator=actuator, name="actual_system")


def closed_loop(structure, actuator: ProofMassActuator, controller) -> ct.StateSpace:
    """Disturbance force f (N) to structure acceleration a_1 (m/s^2) with u = K a_1.

    Parameters
    ----------
    structure : SDOFStructure or control.StateSpace
        The actual controlled object (Fig. 5 for the paper's simulation).
    actuator : ProofMassActuator
        The *actual* actuator, e.g. ``act.with_errors(0.5, -0.5)`` for the
        paper's (ErK, ErC) = (+50 %, -50 %) (eq 10).
    controller : control.StateSpace or Design
        K designed on the virtual structure (u = K y', Fig. 4(b)), SISO.

    Returns
    -------
    control.StateSpace
        Input ``f``, output ``a_1``; states of the structure, the actuator
        stroke and the controller.
    """
    K = getattr(controller, "controller", controller)
    return lower_lft(_loop_plant(structure, actuator), K)


def open_loop(structure, actuator: ProofMassActuator) -> ct.StateSpace:
    """f -> a_1 without control (K = 0; the passive actuator stays mounted).

    Parameters
    ----------
    structure : SDOFStructure or control.StateSpace
        The controlled object (force -> acceleration at the actuator point).
    actuator : ProofMassActuator
        The actual actuator.

    Returns
    -------
    control.StateSpace
        Disturbance force f (N) to structure acceleration a_1 (m/s^2).
    """
    G = actual_system(structure, actuator)
    return G[0, 0]


@dataclass(frozen=True)
class PeakReduction:
    """Vibration reduction at the open-loop peak (Table 2 of the paper).

    Attributes
    ----------
    reduction_db : float
        20 log10(|T_cl(j w_pk)| / |T_ol(j w_pk)|) (negative = reduction);
        ``nan`` when the closed loop is unstable.
    efficiency_percent : float
        100 (1 - 10^(dB/20)) (-31.3 dB <-> 97.3 %); ``nan`` when unstable.
    peak_frequency_hz : float
        Frequency of the open-loop peak inside the band.
    open_loop_gain : float
        |T_ol| at the peak (m/s^2/N).
    closed_loop_gain : float
        |T_cl| at the same frequency (``nan`` when unstable).
    stable : bool
        All closed-loop poles in the open left half-plane.
    max_pole_real : float
        Largest real part of the closed-loop poles (rad/s).
    band : tuple of float
        (f1, f2) in Hz.
    """

    reduction_db: float
    efficiency_percent: float
    peak_frequency_hz: float
    open_loop_gain: float
    closed_loop_gain: float
    stable: bool
    max_pole_real: float
    band: tuple

    def summary(self) -> str:
        """One line: ``-31.3 dB (97.3 %) at 146.0 Hz`` or ``UNSTABLE``."""
        if not self.stable:
            return (f"UNSTABLE (max Re pole = {self.max_pole_real:.4g} rad/s); "
                    f"open-loop peak at {self.peak_frequency_hz:.1f} Hz")
        return (f"{self.reduction_db:.1f} dB ({self.efficiency_percent:.1f} %) at "
                f"{self.peak_frequency_hz:.1f} Hz")


def _gain(sys, f_hz):
    return np.abs(freqresp(sys, 2 * np.pi * np.atleast_1d(f_hz))[:, 0, 0])


def _peak_in_band(sys, f1, f2, npts=4000):
    f = np.geomspace(f1, f2, npts)
    g = _gain(sys, f)
    i = int(np.argmax(g))
    lo, hi = f[max(i - 1, 0)], f[min(i + 1, npts - 1)]
    if hi > lo:
        res = minimize_scalar(lambda x: -_gain(sys, x)[0], bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-9 * hi})
        if -res.fun > g[i]:
            return float(res.x), float(-res.fun)
    return float(f[i]), float(g[i])


def peak_reduction(structure, actuator: ProofMassActuator, controller,
                   band=(50.0, 1000.0)) -> PeakReduction:
    """Reduction (dB, %) at the open-loop peak in ``band`` (paper Section 4.2, Table 2).

    Parameters
    ----------
    structure : SDOFStructure or control.StateSpace
    actuator : ProofMassActuator
        Actual actuator (errors ErK, ErC applied by the caller).
    controller : control.StateSpace or Design
    band : (float, float)
        Frequency band in Hz, 0 < f1 < f2 (default 50-1000 Hz, the paper's
        control band of Section 5.1).

    Returns
    -------
    PeakReduction
        An unstable loop gives ``stable=False`` and ``nan`` dB/% (no exception).

    Examples
    --------
    >>> import control as ct, hinf_casadi as hc
    >>> from hinf_casadi.analysis import peak_reduction
    >>> r = peak_reduction(hc.SDOFStructure.paper(), hc.ProofMassActuator.paper(),
    ...                    ct.ss([], [], [], [[0.0]]))
    >>> round(r.peak_frequency_hz), r.reduction_db
    (146, 0.0)
    """
    f1, f2 = v.band_hz(band)
    ol = open_loop(structure, actuator)
    cl = closed_loop(structure, actuator, controller)
    fpk, gol = _peak_in_band(ol, f1, f2)
    poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float)) if cl.nstates else np.array([])
    maxre = float(poles.real.max()) if poles.size else -math.inf
    scale = max(float(np.abs(poles).max()) if poles.size else 1.0, 1.0)
    stable = bool(maxre < -1e-12 * scale)
    if not stable:
        return PeakReduction(math.nan, math.nan, fpk, gol, math.nan, False, maxre, (f1, f2))
    gcl = float(_gain(cl, fpk)[0])
    db = 20 * math.log10(gcl / gol)
    eff = 100.0 * (1.0 - 10 ** (db / 20))
    return PeakReduction(db, eff, fpk, gol, gcl, True, maxre, (f1, f2))
