"""Actuator identification from a measured FRF, and the error box of eq (10) from fits.

The proof-mass actuator of Section 2.1 is an SDOF system, m0 x0'' + c0 x0' + k0 x0 = u
with the base held fixed (eq (1) with x_v = 0). Two standard bench measurements:

* ``"blocked_force"``: drive force u to the force on a rigid base,
  H_b(s) = kappa m0 s^2 / (m0 s^2 + c0 s + k0)  (dimensionless for kappa = 1);
* ``"free_mass_acceleration"``: u to the proof mass's acceleration with the base fixed,
  H_a(s) = kappa s^2 / (m0 s^2 + c0 s + k0)  ((m/s^2)/N for kappa = 1).

Both are H(s) = A s^2 / (s^2 + b s + a) with a = k0/m0, b = c0/m0 and A = kappa (blocked
force) or kappa/m0 (free mass). The data therefore determine (A, a, b): m0 is identified
by the free-mass FRF when the drive is a force in N (kappa = 1 known, m0 = 1/A); the
blocked-force FRF, or any FRF whose input is a command with an unknown force constant
kappa (N/V, N/A: ``force_constant=True``), needs the weighed proof mass (``mass=``).

Fit: nonlinear least squares (``scipy.optimize.least_squares``, Levenberg-Marquardt) of
the complex log ratio r = log(H_model / H_measured) (log magnitude error and phase error,
both dimensionless), the natural error measure of a relative (multiplicative) noise and,
unlike H_model / H_measured - 1, free of a bias from weights that depend on the noise, in
the logarithms of the identifiable parameters (positivity is built in). The start comes from
the linear least-squares fit of 1/H = 1/A + (b/A)/s + (a/A)/s^2 with the same weights.
Confidence intervals: the Gauss-Newton covariance s^2 (J^T J)^-1 with s^2 = SSR / (2N - p),
Student-t quantiles, mapped through the (linear) log transform to (m0, k0, c0[, kappa]),
with the weighed mass's own standard uncertainty added in quadrature when it is used.

:func:`uncertainty_from_fits` turns one fit (or several, e.g. at different temperatures
or amplitudes) into the eq (10) error box (k_e, c_e) that contains every fit's interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
from scipy import optimize, stats

from . import _validate as v
from ._result import Result
from .exceptions import ParameterError
from .models import ProofMassActuator
from .structures.kind import classify_slopes, frf_slopes
from .uncertainty import ActuatorUncertainty, nominal_from_fits

__all__ = ["ActuatorFit", "identify_actuator", "uncertainty_from_fits", "actuator_from_fits",
           "actuator_frf", "KINDS"]

#: The measured FRF kinds :func:`identify_actuator` knows.
KINDS = ("blocked_force", "free_mass_acceleration")


def actuator_frf(actuator: ProofMassActuator, kind: str, frequency_hz, *,
                 force_constant: float = 1.0) -> np.ndarray:
    """The model FRF of a kind at frequencies (Hz): H_b or H_a of the module docstring.

    Parameters
    ----------
    actuator : ProofMassActuator
        m0, k0, c0.
    kind : {"blocked_force", "free_mass_acceleration"}
    frequency_hz : array_like
        Frequencies in Hz.
    force_constant : float
        kappa (N per input unit; 1 when the input is the force in N).

    Returns
    -------
    numpy.ndarray of complex
    """
    kind = _kind(kind)
    s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
    m, k, c = actuator.mass, actuator.stiffness, actuator.damping
    num = force_constant * (m if kind == "blocked_force" else 1.0) * s * s
    return num / (m * s * s + c * s + k)


def _kind(kind) -> str:
    if kind not in KINDS:
        raise ParameterError(f"kind = {kind!r}; allowed: " + ", ".join(repr(k) for k in KINDS))
    return kind


@dataclass(frozen=True, eq=False)
class ActuatorFit(Result):
    """The result of :func:`identify_actuator`.

    Attributes
    ----------
    actuator : ProofMassActuator
        The identified m0 (kg), k0 (N/m), c0 (N s/m).
    kind : str
        The measured FRF kind.
    parameters : dict
        ``{"mass", "stiffness", "damping"[, "force_constant"]}`` (SI).
    intervals : dict
        Same keys: (low, high) confidence interval at level ``confidence``.
    standard_errors : dict
        Same keys: standard error of the natural logarithm (a relative standard error).
    confidence : float
        Level of the intervals (e.g. 0.95).
    force_constant : float or None
        kappa if it was fitted, else None (1 assumed: the input is the force in N).
    mass_source : str
        ``"identified"`` (free-mass FRF with kappa = 1) or ``"given"`` (``mass=``).
    frequency_hz : numpy.ndarray
        Frequencies used (Hz).
    measured, fitted : numpy.ndarray
        Complex FRF values at those frequencies.
    residuals : numpy.ndarray
        Complex relative residuals fitted / measured - 1.
    rms_residual : float
        Root mean square of |residuals| (a relative FRF error; about the noise level for a
        good fit).
    dof : int
        Degrees of freedom 2N - p of the residual variance.
    covariance : numpy.ndarray
        Covariance of the logarithms of (mass, stiffness, damping[, force_constant]).
    """

    actuator: ProofMassActuator
    kind: str
    parameters: dict
    intervals: dict
    standard_errors: dict
    confidence: float
    force_constant: float | None
    mass_source: str
    frequency_hz: np.ndarray
    measured: np.ndarray
    fitted: np.ndarray
    residuals: np.ndarray
    rms_residual: float
    dof: int
    covariance: np.ndarray = field(repr=False, default=None)

    def covers(self, actuator: ProofMassActuator) -> dict:
        """Whether each interval contains another actuator's parameter (e.g. the truth).

        Parameters
        ----------
        actuator : ProofMassActuator

        Returns
        -------
        dict
            ``{"mass": bool, "stiffness": bool, "damping": bool}``.
        """
        truth = {"mass": actuator.mass, "stiffness": actuator.stiffness,
                 "damping": actuator.damping}
        return {k: bool(self.intervals[k][0] <= x <= self.intervals[k][1])
                for k, x in truth.items()}

    def summary(self) -> str:
        """One line: each parameter with its interval and the residual level."""
        units = {"mass": "kg", "stiffness": "N/m", "damping": "N s/m", "force_constant": "N/u"}
        parts = [f"{k} = {self.parameters[k]:.5g} {units[k]} [{self.intervals[k][0]:.5g}, "
                 f"{self.intervals[k][1]:.5g}]" for k in self.parameters]
        return (f"{self.kind} fit ({self.frequency_hz.size} points, "
                f"{self.frequency_hz[0]:.4g}-{self.frequency_hz[-1]:.4g} Hz, mass "
                f"{self.mass_source}): " + "; ".join(parts)
                + f" ({self.confidence:.0%} intervals); rms relative residual "
                f"{self.rms_residual:.3g}")

    _plotter = "plot_actuator_fit"


def _model(phi, s, fixed_A):
    """H = A s^2 / (s^2 + b s + a) with phi = log(A, a, b) (or log(a, b) when A is fixed)."""
    if fixed_A is None:
        A, a, b = np.exp(phi)
    else:
        A = fixed_A
        a, b = np.exp(phi)
    return A * s * s / (s * s + b * s + a)


def _start(H, s, fixed_A):
    """Linear least squares of 1/H = x0 + x1/s + x2/s^2 weighted by |H| (relative error)."""
    # residual: H (x0 + x1/s + x2/s^2) - 1  (x0 = 1/A, x1 = b/A, x2 = a/A)
    cols = [H, H / s, H / (s * s)]
    rhs = np.ones_like(H)
    if fixed_A is not None:
        rhs = rhs - H / fixed_A
        cols = cols[1:]
    M = np.stack(cols, axis=1)
    Mr = np.vstack([M.real, M.imag])
    br = np.concatenate([rhs.real, rhs.imag])
    x = np.linalg.lstsq(Mr, br, rcond=None)[0]
    if fixed_A is None:
        x0, x1, x2 = x
        A = 1.0 / x0
    else:
        A = fixed_A
        x1, x2 = x
        x0 = 1.0 / A
    a, b = x2 / x0, x1 / x0
    if not (A > 0 and a > 0 and b > 0):
        raise ParameterError(
            "the FRF does not look like a proof-mass actuator (the linear start gives "
            f"A = {A:.3g}, k/m = {a:.3g} 1/s^2, c/m = {b:.3g} 1/s; all must be > 0): check the "
            "kind, the sign convention and the units")
    return np.log([A, a, b]) if fixed_A is None else np.log([a, b])


def identify_actuator(frd, kind: str = "free_mass_acceleration", *, mass: float | None = None,
                      mass_std: float = 0.0, force_constant: bool = False, band=None,
                      confidence: float = 0.95, max_rms_residual: float = 0.3) -> ActuatorFit:
    """Identify m0, k0, c0 (and a force constant) of a proof-mass actuator from its FRF.

    Parameters
    ----------
    frd : control.FrequencyResponseData
        SISO measured FRF (``omega`` in rad/s) of the kind below.
    kind : {"blocked_force", "free_mass_acceleration"}
        ``"blocked_force"``: u -> force on a rigid base, kappa m0 s^2 / (m0 s^2 + c0 s + k0);
        ``"free_mass_acceleration"``: u -> proof-mass acceleration with the base fixed,
        kappa s^2 / (m0 s^2 + c0 s + k0).
    mass : float, optional
        The weighed proof mass m0 (kg). Required for ``"blocked_force"`` and with
        ``force_constant=True``; not allowed for a free-mass FRF driven in N (it identifies
        m0 itself).
    mass_std : float
        Standard uncertainty of ``mass`` (kg), added to the intervals.
    force_constant : bool
        Fit kappa (the input is a command in V or A, not the force in N).
    band : (float, float), optional
        Use only frequencies in this band (Hz); default all.
    confidence : float
        Level of the intervals, in (0, 1).
    max_rms_residual : float
        Largest rms relative residual |fitted / measured - 1| accepted (default 0.3,
        i.e. 30 %; measurement noise of a few percent gives about the noise level). A
        larger residual means the FRF is not of the stated kind -- a structure's FRF
        (several modes) or a different quantity -- and raises.

    Returns
    -------
    ActuatorFit

    Raises
    ------
    ParameterError
        Bad data (non-increasing frequencies, NaN, wrong shape), too few points, a
        parameter that the FRF cannot determine, or an FRF that does not look like the kind
        (rms relative residual above ``max_rms_residual``).

    Examples
    --------
    >>> import numpy as np, control as ct, hinf_casadi as hc
    >>> from hinf_casadi.identify import identify_actuator, actuator_frf
    >>> act = hc.ProofMassActuator.paper()
    >>> f = np.geomspace(5, 500, 200)
    >>> h = actuator_frf(act, "free_mass_acceleration", f)
    >>> fit = identify_actuator(ct.frd(h, 2 * np.pi * f), "free_mass_acceleration")
    >>> round(fit.actuator.stiffness)
    3518
    """
    kind = _kind(kind)
    if not isinstance(frd, ct.FrequencyResponseData):
        raise TypeError(f"frd must be a control.FrequencyResponseData, got {type(frd).__name__}")
    data = np.asarray(frd.frdata)
    if data.ndim != 3 or data.shape[:2] != (1, 1):
        raise ParameterError(f"frd has response shape {data.shape}; allowed: SISO (1, 1, n)")
    w = np.asarray(frd.omega, dtype=float)
    H = data[0, 0].astype(complex)
    if np.any(~np.isfinite(w)) or np.any(w <= 0):
        i = int(np.flatnonzero(~np.isfinite(w) | (w <= 0))[0])
        raise ParameterError(f"frd: frequency [{i}] = {w[i] / (2 * math.pi)!r} Hz; allowed: "
                             "finite and > 0")
    d = np.diff(w)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        what = "duplicate" if d[i] == 0 else "non-increasing"
        raise ParameterError(f"frd: {what} frequencies at [{i}] and [{i + 1}] "
                             f"({w[i] / (2 * math.pi):.6g} Hz); allowed: strictly increasing")
    if np.any(~np.isfinite(H)) or np.any(H == 0):
        i = int(np.flatnonzero(~np.isfinite(H) | (H == 0))[0])
        raise ParameterError(f"frd: response [{i}] at {w[i] / (2 * math.pi):.6g} Hz is "
                             f"{H[i]!r}; allowed: finite and nonzero")
    f = w / (2 * math.pi)
    if band is not None:
        f1, f2 = v.band_hz(band)
        sel = (f >= f1) & (f <= f2)
        f, w, H = f[sel], w[sel], H[sel]
    nparams = 3 + (1 if force_constant else 0) - (1 if mass is not None else 0) \
        - (1 if (kind == "blocked_force" and not force_constant) else 0)
    if f.size < 3 * max(nparams, 1):
        raise ParameterError(f"{f.size} frequencies in the band; allowed: >= {3 * nparams}")
    confidence = v.in_range("confidence", confidence, 0.0, 1.0, lo_open=True, hi_open=True)
    lo, hi = frf_slopes(f, H)
    shape = classify_slopes(lo, hi, 12.0)
    if shape != "unclear" and not shape.startswith("accelerance"):
        raise ParameterError(
            f"the {kind} FRF should rise at +40 dB/decade below the suspension mode and be "
            f"flat above it; these data change at {lo:+.0f} and {hi:+.0f} dB/decade (they look "
            f"like a {shape.split(',')[0].split(' (')[0]} shape): check the kind and units")
    if mass is None and (kind == "blocked_force" or force_constant):
        raise ParameterError(
            f"kind = {kind!r}{' with force_constant=True' if force_constant else ''} "
            "determines only k0/m0 and c0/m0 (and the force constant): pass mass= (the weighed "
            "proof mass in kg)")
    if mass is not None and kind == "free_mass_acceleration" and not force_constant:
        raise ParameterError(
            "mass is identified by the free-mass acceleration FRF with a force input (m0 = 1 / "
            "its high-frequency level); do not pass mass=, or pass force_constant=True when "
            "the input is a command in V or A")
    m_given = None if mass is None else v.positive("mass", mass, "kg")
    max_rms_residual = v.positive("max_rms_residual", max_rms_residual, "1")
    mass_std = v.nonnegative("mass_std", mass_std, "kg")
    fixed_A = 1.0 if (kind == "blocked_force" and not force_constant) else None
    s = 1j * w
    phi0 = _start(H, s, fixed_A)

    def resid(phi):
        # log of the ratio: unbiased for relative noise (E log(1 + e) = 0 for circular e),
        # unlike H_model / H - 1 whose weights 1/|H| correlate with the noise
        r = np.log(_model(phi, s, fixed_A) / H)
        return np.concatenate([r.real, r.imag])

    sol = optimize.least_squares(resid, phi0, method="lm", xtol=1e-14, ftol=1e-14,
                                 gtol=1e-14, max_nfev=2000)
    phi = sol.x
    J = sol.jac
    r = resid(phi)
    dof = r.size - phi.size
    s2 = float(r @ r) / dof
    try:
        cov_phi = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        raise ParameterError("the fit is degenerate (J^T J singular): the data do not "
                             "determine the parameters; widen the band around the resonance") \
            from None
    # map log(A, a, b) (or log(a, b)) and log m to log(m, k, c[, kappa])
    if fixed_A is None:
        logA, loga, logb = phi
        idx = {"A": 0, "a": 1, "b": 2}
    else:
        loga, logb = phi
        logA = 0.0
        idx = {"a": 0, "b": 1}
    p = phi.size
    rows, names = [], ["mass", "stiffness", "damping"]
    if m_given is None:  # free mass, kappa = 1: m = 1/A
        logm = -logA
        t_m = 0.0
        row_m = np.zeros(p)
        row_m[idx["A"]] = -1.0
    else:
        logm = math.log(m_given)
        t_m = 1.0
        row_m = np.zeros(p)
    rows.append((row_m, t_m))
    for key in ("a", "b"):  # k = a m, c = b m
        row = row_m.copy()
        row[idx[key]] += 1.0
        rows.append((row, t_m))
    values = [logm, loga + logm, logb + logm]
    if force_constant:
        names.append("force_constant")
        row = np.zeros(p)
        row[idx["A"]] = 1.0
        if kind == "free_mass_acceleration":  # A = kappa / m
            values.append(logA + logm)
            rows.append((row, t_m))
        else:  # A = kappa
            values.append(logA)
            rows.append((row, 0.0))
    T = np.array([rw for rw, _ in rows])
    tm = np.array([t for _, t in rows])
    var_logm = (mass_std / m_given) ** 2 if m_given is not None else 0.0
    cov = T @ cov_phi @ T.T + var_logm * np.outer(tm, tm)
    q = float(stats.t.ppf(0.5 + confidence / 2, dof))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    params = {n: float(math.exp(x)) for n, x in zip(names, values, strict=True)}
    if m_given is not None:
        params["mass"] = m_given  # exactly the weighed value
    intervals = {n: (params[n] * math.exp(-q * e), params[n] * math.exp(q * e))
                 for n, e in zip(names, se, strict=True)}
    errors = {n: float(e) for n, e in zip(names, se, strict=True)}
    act = ProofMassActuator(params["mass"], params["stiffness"], params["damping"])
    fitted = _model(phi, s, fixed_A)
    res = fitted / H - 1.0
    rms = float(np.sqrt(np.mean(np.abs(res) ** 2)))
    if not rms <= max_rms_residual:
        raise ParameterError(
            f"the FRF is not a {kind!r} FRF of a proof-mass actuator: the best fit leaves an "
            f"rms relative residual of {rms:.3g} (max_rms_residual = {max_rms_residual:g}); "
            "a structure's FRF or another quantity (check kind=, the units and the band)")
    return ActuatorFit(
        actuator=act, kind=kind, parameters=params, intervals=intervals,
        standard_errors=errors, confidence=float(confidence),
        force_constant=params.get("force_constant"),
        mass_source="identified" if m_given is None else "given",
        frequency_hz=f.copy(), measured=H.copy(), fitted=fitted, residuals=res,
        rms_residual=rms, dof=int(dof), covariance=cov)


#: nominal actuator of one or several fits: mid-range of the union of their k and c
#: intervals, mean fitted mass (the box itself is :func:`uncertainty_from_fits`)
actuator_from_fits = nominal_from_fits


def uncertainty_from_fits(fits, nominal: ProofMassActuator | None = None, *,
                          inflate: float = 1.0) -> ActuatorUncertainty:
    """The eq (10) error box (k_e, c_e) that contains every fit's confidence interval.

    ``k_e = inflate * max_i max(k_hi,i - k_0n, k_0n - k_lo,i)``, the same for c_e, so
    that the box k_0n +- k_e, c_0n +- c_e covers each fit (e.g. measured at several
    temperatures or drive amplitudes) with its statistical uncertainty.

    Parameters
    ----------
    fits : ActuatorFit or sequence of ActuatorFit
    nominal : ProofMassActuator, optional
        Nominal (design) actuator; default :func:`actuator_from_fits` (the tightest box).
    inflate : float
        Safety factor >= 1 on the half-widths.

    Returns
    -------
    ActuatorUncertainty

    Raises
    ------
    ParameterError
        When the box would reach k_0m <= 0 or c_0m < 0 (the spread is larger than the
        nominal values).
    """
    return ActuatorUncertainty.from_fit(fits, nominal, inflate=inflate)
