"""The paper's reduction metric (Table 2): the open-loop peak and every resonance in a band.

:func:`peak_reduction` takes every form of structure: on a model the closed loop is a
state space (poles decide stability); on measured data the figures come from the
data (:func:`hinf_casadi.analysis.measured.frd_peak_reduction`, a Nyquist test on the
measured loop), reported as :class:`~hinf_casadi.analysis.measured.FRDPeakReduction`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from .. import _validate as v
from .._deprecation import keywords_after_controller
from ..lft import frf, is_stable
from ..models import CONTROL_BAND_HZ, ProofMassActuator
from ..structures import as_structure
from .loops import _actuator, closed_loop, legacy_structure_first, open_loop
from .measured import frd_peak_reduction
from .results import PeakReduction, Resonance

__all__ = ["PeakReduction", "Resonance", "peak_reduction", "PEAK_TO_PEAK_RANGE_HZ",
           "CONTROL_BAND_HZ"]

def _gain(sys, f_hz):
    return np.abs(frf(sys, 2 * np.pi * np.atleast_1d(f_hz))[:, 0, 0])


def _polish(sys, f, g, i):
    """Bounded Brent maximization of |T| between the grid neighbours of index i."""
    lo, hi = f[max(i - 1, 0)], f[min(i + 1, f.size - 1)]
    if hi > lo:
        res = minimize_scalar(lambda x: -_gain(sys, x)[0], bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-9 * hi})
        if -res.fun > g[i]:
            return float(res.x), float(-res.fun)
    return float(f[i]), float(g[i])


#: frequency range (Hz) of the peak-to-peak reduction
PEAK_TO_PEAK_RANGE_HZ = (1.0, 1e5)


def _global_peak(sys, f1, f2, npts=3000):
    """Polished maximum (f_hz, gain) of |T| over [f1, f2]: a log grid plus every pole's
    damped frequency (a resonance peak lies within O(zeta^2) of it)."""
    f = np.geomspace(f1, f2, npts)
    A = np.asarray(sys.A, dtype=float)
    if A.size:
        fp = np.abs(np.linalg.eigvals(A).imag) / (2 * np.pi)
        f = np.unique(np.concatenate([f, fp[(fp > f1) & (fp < f2)]]))
    g = _gain(sys, f)
    order = np.argsort(g)[::-1][:3]
    return max((_polish(sys, f, g, int(i)) for i in order), key=lambda p: p[1])


def _resonances_in_band(sys, f1, f2, npts=4000):
    """Polished local maxima (f_hz, gain) of |T| on a log grid over the band, by frequency.

    Band edges count only when |T| rises towards them (a peak may lie just
    outside; the edge is then the largest value in the band). The highest is
    always included.
    """
    f = np.geomspace(f1, f2, npts)
    g = _gain(sys, f)
    idx = [i for i in range(1, npts - 1) if g[i] >= g[i - 1] and g[i] > g[i + 1]]
    top = int(np.argmax(g))
    if top not in idx:
        idx.append(top)
    return sorted((_polish(sys, f, g, i) for i in idx), key=lambda p: p[0])


@keywords_after_controller(("structure", "actuator", "band"),
                           legacy=legacy_structure_first(("band",)))
def peak_reduction(controller, *, structure, actuator: ProofMassActuator | None = None,
                   band=CONTROL_BAND_HZ) -> PeakReduction:
    """Reduction (dB, %) at the open-loop peak in ``band`` (paper Section 4.2, Table 2).

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u = K a_1 (positive feedback).
    structure : any form :func:`hinf_casadi.structures.as_structure` accepts
        A model, or measured data (then the figures are data-based).
    actuator : ProofMassActuator, optional
        Actual actuator (errors ErK, ErC applied by the caller); default: a Design's
        nominal actuator.
    band : (float, float)
        Frequency band in Hz, 0 < f1 < f2 (default 50-1000 Hz, the paper's
        control band of Section 5.1).

    Returns
    -------
    PeakReduction
        The highest open-loop peak's figures, and every resonance in the band
        (``resonances``). An unstable loop gives ``stable=False`` and ``nan``
        dB/% (no exception).

    Examples
    --------
    >>> import control as ct, hinf_casadi as hc
    >>> r = hc.peak_reduction(ct.ss([], [], [], [[0.0]]), structure=hc.SDOFStructure.paper(),
    ...                       actuator=hc.ProofMassActuator.paper())
    >>> round(r.peak_frequency_hz), r.reduction_db, len(r.resonances)
    (146, 0.0, 1)
    """
    actuator = _actuator(controller, actuator)
    st = as_structure(structure)
    if st is not None and not st.has_model:   # measured FRF: data-based figures
        return frd_peak_reduction(controller, structure=st, actuator=actuator, band=band)
    f1, f2 = v.band_hz(band)
    ol = open_loop(st, actuator)
    cl = closed_loop(controller, structure=st, actuator=actuator)
    peaks = _resonances_in_band(ol, f1, f2)
    fpk, gol = max(peaks, key=lambda p: p[1])
    poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float)) if cl.nstates else np.array([])
    maxre = float(poles.real.max()) if poles.size else -math.inf
    stable = bool(is_stable(poles))
    if not stable:
        res = tuple(Resonance(f, g, math.nan, math.nan) for f, g in peaks)
        return PeakReduction(math.nan, math.nan, fpk, gol, math.nan, False, maxre, (f1, f2),
                             res)
    gcl = _gain(cl, [f for f, _ in peaks])
    res = tuple(Resonance(f, g, float(c), 20 * math.log10(c / g))
                for (f, g), c in zip(peaks, gcl, strict=True))
    main = next(r for r in res if r.frequency_hz == fpk)
    db = main.reduction_db
    eff = 100.0 * (1.0 - 10 ** (db / 20))
    _, g_ol = _global_peak(ol, *PEAK_TO_PEAK_RANGE_HZ)
    f_cl, g_cl = _global_peak(cl, *PEAK_TO_PEAK_RANGE_HZ)
    return PeakReduction(db, eff, fpk, gol, main.closed_loop_gain, True, maxre, (f1, f2), res,
                         20 * math.log10(g_cl / g_ol), f_cl)
