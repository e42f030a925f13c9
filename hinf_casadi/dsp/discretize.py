"""Controller side of the DSP: fast modes, discretization, second-order sections (private).

* :func:`split_fast_modes` -- the poles of K(s) at or above the Nyquist
  frequency fs/2 cannot be represented at fs; they are kept (the mapping folds
  them towards z = -1), replaced by their DC gain (singular perturbation of the
  fast modal part: exact at s = 0, error O(w / w_fast) in band) or removed.
* :func:`discretize` -- Tustin (optionally prewarped), ZOH or FOH of a
  balanced realization, as a python-control StateSpace with ``dt = 1/fs``.
* :func:`to_sos` -- zeros, poles and gain of the discrete controller to
  second-order sections in scipy.signal's layout (``pairing='nearest'``,
  poles closest to the unit circle last), and :func:`sos_to_ss`, the exact
  direct-form-II-transposed cascade as a state-space model (no root finding).
* :func:`quantize_sos` -- float32, Q15 and Q31 coefficients.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import scipy.linalg as sl
import scipy.signal as ss

from ..exceptions import ParameterError
from ..lft import balance_states, controller_matrices
from ..sampling import FAST_MODE_POLICIES, METHODS

__all__ = ["FAST_MODE_POLICIES", "METHODS", "QUANTIZE_FORMATS", "split_fast_modes",
           "discretize", "to_sos", "sos_to_ss", "discrete_frf", "sos_frf", "quantize_sos",
           "sos_error"]

#: coefficient formats of :func:`quantize_sos`
QUANTIZE_FORMATS = ("float32", "q15", "q31")


def _ss(A, B, C, D, dt=None, name="controller", inputs=("y",), outputs=("u",)):
    n = A.shape[0]
    kw = {} if dt is None else {"dt": dt}
    return ct.ss(A, B, C, D, inputs=list(inputs), outputs=list(outputs),
                 states=[f"xk{i}" for i in range(n)], name=name, **kw)


def split_fast_modes(K: ct.StateSpace, nyquist_rad_s: float, policy: str):
    """Handle the poles of K with natural frequency |p| >= the Nyquist frequency.

    Parameters
    ----------
    K : control.StateSpace
        Continuous-time SISO controller.
    nyquist_rad_s : float
        pi fs in rad/s.
    policy : {"residualize", "truncate", "keep"}
        ``residualize``: the fast modal part C2 (sI - A2)^-1 B2 is replaced by its
        DC gain -C2 A2^-1 B2 (added to D); ``truncate``: it is removed;
        ``keep``: nothing changes.

    Returns
    -------
    K_new : control.StateSpace
        The controller that is discretized (balanced realization).
    fast_poles : numpy.ndarray of complex
        The poles at or above the Nyquist frequency (rad/s).
    """
    A, B, C, D = controller_matrices(K)
    n = A.shape[0]
    if n:
        A, B, C, _ = balance_states(A, B, C)
    lam = np.linalg.eigvals(A) if n else np.zeros(0, dtype=complex)
    fast = np.abs(lam) >= nyquist_rad_s
    fast_poles = lam[fast]
    if not fast.any() or policy == "keep":
        return _ss(A, B, C, D, name="controller_ct"), fast_poles
    T, Z, sdim = sl.schur(A, output="real", sort=lambda re, im: math.hypot(re, im) < nyquist_rad_s)
    Bt, Ct = Z.T @ B, C @ Z
    T11, T12, T22 = T[:sdim, :sdim], T[:sdim, sdim:], T[sdim:, sdim:]
    # block-diagonalize: T11 X - X T22 = -T12  (distinct spectra: slow vs fast)
    X = sl.solve_sylvester(T11, -T22, -T12) if sdim else np.zeros((0, n - sdim))
    B1 = Bt[:sdim] - X @ Bt[sdim:]
    B2 = Bt[sdim:]
    C1 = Ct[:, :sdim]
    C2 = Ct[:, sdim:] + C1 @ X
    Dn = D.copy()
    if policy == "residualize":
        Dn = D - C2 @ np.linalg.solve(T22, B2)
    elif policy != "truncate":
        raise ParameterError(f"fast_modes = {policy!r}; allowed: "
                             + ", ".join(repr(p) for p in FAST_MODE_POLICIES))
    A1, B1, C1 = T11, B1, C1
    if sdim:
        A1, B1, C1, _ = balance_states(A1, B1, C1)
    return _ss(A1, B1, C1, Dn, name="controller_ct"), fast_poles


def discretize(K: ct.StateSpace, fs: float, method: str, prewarp_hz: float | None):
    """The discrete controller (dt = 1/fs) by Tustin (prewarped), ZOH or FOH.

    Parameters
    ----------
    K : control.StateSpace
        Continuous-time SISO controller (balanced).
    fs : float
        Sample rate in Hz.
    method : {"tustin", "zoh", "foh"}
    prewarp_hz : float or None
        Tustin only: frequency (Hz) where the discrete response matches K exactly.

    Returns
    -------
    control.StateSpace
        Inputs ``y`` (m/s^2), outputs ``u`` (N), ``dt = 1/fs``.
    """
    T = 1.0 / fs
    A, B, C, D = controller_matrices(K)
    n = A.shape[0]
    if n == 0:
        return _ss(A, B, C, D, dt=T, name="controller_dsp")
    if method == "tustin":
        # Tustin with prewarping at w0 is Tustin with the step 2 tan(w0 T/2)/w0
        h = T
        if prewarp_hz is not None:
            w0 = 2 * math.pi * prewarp_hz
            h = 2 * math.tan(w0 * T / 2) / w0
        Ad, Bd, Cd, Dd, _ = ss.cont2discrete((A, B, C, D), h, method="bilinear")
    else:
        Ad, Bd, Cd, Dd, _ = ss.cont2discrete((A, B, C, D), T, method=method)
    return _ss(np.asarray(Ad), np.asarray(Bd), np.asarray(Cd), np.asarray(Dd), dt=T,
               name="controller_dsp")


def discrete_frf(Kd: ct.StateSpace, f_hz) -> np.ndarray:
    """K_d(e^{j 2 pi f T}) by a Hessenberg solve per frequency (complex, shape (nf,)).

    Parameters
    ----------
    Kd : control.StateSpace
        Discrete SISO controller.
    f_hz : array_like
        Frequencies in Hz.

    Returns
    -------
    numpy.ndarray of complex
    """
    A, B, C, D = controller_matrices(Kd)
    z = np.exp(2j * math.pi * np.atleast_1d(np.asarray(f_hz, dtype=float)) * float(Kd.dt))
    return _ss_eval(A, B, C, D, z)


def _ss_eval(A, B, C, D, x) -> np.ndarray:
    """C (x I - A)^-1 B + D for SISO (A, B, C, D) at complex points x (batched solves)."""
    from ._freq import evaluate_siso

    return evaluate_siso(A, B, C, D, np.asarray(x, dtype=complex))


def _zeros_gain(A, B, C, D):
    """Finite transmission zeros and the high-frequency gain of a SISO discrete model."""
    n = A.shape[0]
    d = float(D[0, 0])
    scale = np.linalg.norm(C) * np.linalg.norm(B) / max(np.linalg.norm(A), 1.0) if n else 0.0
    if n == 0:
        return np.zeros(0, complex), d
    if abs(d) > 1e-12 * scale:
        return np.linalg.eigvals(A - np.outer(B[:, 0], C[0]) / d), d
    # strictly proper: finite generalized eigenvalues of the Rosenbrock pencil, and the
    # first nonzero Markov parameter as gain
    M = np.block([[A, B], [C, D]])
    E = np.zeros_like(M)
    E[:n, :n] = np.eye(n)
    w = sl.eigvals(M, E)
    z = w[np.isfinite(w) & (np.abs(w) < 1e12)]
    mk, v = 0.0, B[:, 0]
    for _ in range(n):
        mk = float(C[0] @ v)
        if abs(mk) > 1e-14 * np.linalg.norm(C) * np.linalg.norm(v):
            break
        v = A @ v
    return z, mk


def to_sos(Kd: ct.StateSpace) -> np.ndarray:
    """Second-order sections of a discrete SISO controller in scipy.signal's layout.

    ``pairing='nearest'`` (each pole pair with its nearest zeros) and scipy's
    ordering (the poles closest to the unit circle in the last section); the
    overall gain is in the first section's numerator, as :func:`scipy.signal.zpk2sos`.

    Parameters
    ----------
    Kd : control.StateSpace

    Returns
    -------
    numpy.ndarray
        Shape (n_sections, 6): ``[b0, b1, b2, 1, a1, a2]`` per row.
    """
    A, B, C, D = controller_matrices(Kd)
    n = A.shape[0]
    if n == 0:
        return np.array([[float(D[0, 0]), 0.0, 0.0, 1.0, 0.0, 0.0]])
    A, B, C, _ = balance_states(A, B, C)
    p = np.linalg.eigvals(A)
    z, k = _zeros_gain(A, B, C, D)
    # the realization has n poles; pad the zeros to n with zeros at the origin (z^-1 terms)
    z = np.concatenate([z, np.zeros(n - z.size)])
    p, z = _clean_pairs(p), _clean_pairs(z)
    return ss.zpk2sos(z, p, k, pairing="nearest")


def _clean_pairs(r: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Make nearly real roots real and the others exact conjugate pairs."""
    r = np.asarray(r, dtype=complex)
    mag = np.maximum(np.abs(r), 1e-300)
    real = np.abs(r.imag) <= tol * mag
    out = list(r[real].real.astype(complex))
    cpx = r[~real]
    up = cpx[cpx.imag > 0]
    lo = list(cpx[cpx.imag < 0])
    for u in up:
        if not lo:
            raise ParameterError("the controller's poles/zeros are not in conjugate pairs "
                                 "(not a real system)")
        j = int(np.argmin([abs(u - np.conj(x)) for x in lo]))
        m = 0.5 * (u + np.conj(lo.pop(j)))
        out += [m, np.conj(m)]
    if lo:
        raise ParameterError("the controller's poles/zeros are not in conjugate pairs")
    return np.array(out, dtype=complex)


def sos_to_ss(sos: np.ndarray, dt: float, name: str = "controller_sos") -> ct.StateSpace:
    """The DF2T biquad cascade as an exact state-space model (states: 2 per section).

    Section i: ``y = b0 x + s1;  s1' = b1 x - a1 y + s2;  s2' = b2 x - a2 y``
    (a0 = 1), its output the next section's input.

    Parameters
    ----------
    sos : numpy.ndarray
        (n_sections, 6), scipy layout with a0 = 1.
    dt : float
        Sample period in s.
    name : str
        System name.

    Returns
    -------
    control.StateSpace
    """
    sos = np.asarray(sos, dtype=float)
    m = sos.shape[0]
    n = 2 * m
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    C = np.zeros((1, n))
    # input of section i = cin[i] @ s + din[i] x
    cin = np.zeros(n)
    din = 1.0
    for i, (b0, b1, b2, a0, a1, a2) in enumerate(sos):
        if a0 != 1.0:
            b0, b1, b2, a1, a2 = b0 / a0, b1 / a0, b2 / a0, a1 / a0, a2 / a0
        j = 2 * i
        # y_i = b0 u_i + s1,  u_i = cin . s + din x
        cy = b0 * cin.copy()
        cy[j] += 1.0
        dy = b0 * din
        A[j] += b1 * cin - a1 * cy
        A[j, j + 1] += 1.0
        B[j, 0] += b1 * din - a1 * dy
        A[j + 1] += b2 * cin - a2 * cy
        B[j + 1, 0] += b2 * din - a2 * dy
        cin, din = cy, dy
    C[0] = cin
    D = np.array([[din]])
    return _ss(A, B, C, D, dt=dt, name=name)


def sos_frf(sos: np.ndarray, f_hz, fs: float) -> np.ndarray:
    """Product of the sections' responses at ``f_hz`` (complex).

    Parameters
    ----------
    sos : numpy.ndarray
    f_hz : array_like
        Frequencies in Hz.
    fs : float
        Sample rate in Hz.

    Returns
    -------
    numpy.ndarray of complex
    """
    zi = np.exp(-2j * math.pi * np.atleast_1d(np.asarray(f_hz, dtype=float)) / fs)
    h = np.ones(zi.shape, dtype=complex)
    for b0, b1, b2, a0, a1, a2 in np.asarray(sos, dtype=float):
        h *= (b0 + zi * (b1 + zi * b2)) / (a0 + zi * (a1 + zi * a2))
    return h


def error_grid(fs: float, n: int = 4000) -> np.ndarray:
    """Frequencies (Hz) for response comparisons: log- and linearly spaced up to fs/2."""
    nyq = fs / 2
    return np.unique(np.concatenate([np.geomspace(nyq * 1e-6, nyq, n // 2),
                                     np.linspace(nyq / (n // 2), nyq, n // 2)]))


def sos_error(sos: np.ndarray, Kd: ct.StateSpace, fs: float) -> float:
    """max |H_sos - K_d| / max(|K_d|, 1e-6 max |K_d|) over :func:`error_grid` (0 < f <= fs/2).

    Relative error, with a floor of 1e-6 of the peak gain so that a transmission
    zero on the unit circle (Tustin puts one at z = -1 for a strictly proper K)
    does not divide by zero.

    Parameters
    ----------
    sos : numpy.ndarray
    Kd : control.StateSpace
    fs : float

    Returns
    -------
    float
    """
    f = error_grid(fs)
    return relative_error(sos_frf(sos, f, fs), discrete_frf(Kd, f))


def relative_error(h: np.ndarray, ref: np.ndarray) -> float:
    """max |h - ref| / max(|ref|, 1e-6 max |ref|) (see :func:`sos_error`)."""
    floor = max(1e-6 * float(np.max(np.abs(ref))), 1e-300)
    return float(np.max(np.abs(h - ref) / np.maximum(np.abs(ref), floor)))


def _q_round(x: np.ndarray, frac_bits: int) -> np.ndarray:
    scale = 2.0**frac_bits
    return np.round(x * scale) / scale


def quantize_sos(sos: np.ndarray, fmt: str):
    """Coefficients as a DSP would store them.

    ``float32``: every coefficient rounded to single precision. ``q15``/``q31``:
    fixed point with 16/32-bit words in the CMSIS-DSP style: the numerator of
    each section is normalized to max |b| = 1 and the gains are collected in
    one scalar output gain (stored as a float); all a and b coefficients share
    a post-shift ``shift`` = the smallest integer with max |coefficient| < 2^shift
    (1 for |a1| < 2), and are rounded to multiples of 2^-(15 - shift) (Q15) or
    2^-(31 - shift) (Q31). Only coefficient rounding is modelled; rounding of
    the signals and overflow inside the cascade are not.

    Parameters
    ----------
    sos : numpy.ndarray
        (n_sections, 6), a0 = 1.
    fmt : {"float32", "q15", "q31"}

    Returns
    -------
    sos_q : numpy.ndarray
        The quantized cascade (float64 values of the stored numbers), gain folded
        into the first section so that it is in scipy's layout again.
    info : dict
        ``shift`` (int or None), ``frac_bits`` (int or None), ``gain`` (float),
        ``max_coefficient_error`` (largest absolute change of a normalized coefficient).
    """
    sos = np.array(sos, dtype=float)
    if fmt == "float32":
        q = sos.astype(np.float32).astype(float)
        return q, {"shift": None, "frac_bits": None, "gain": 1.0,
                   "max_coefficient_error": float(np.max(np.abs(q - sos)))}
    if fmt not in ("q15", "q31"):
        raise ParameterError(f"quantize = {fmt!r}; allowed: "
                             + ", ".join(repr(x) for x in QUANTIZE_FORMATS))
    bits = 15 if fmt == "q15" else 31
    norm = sos.copy()
    gain = 1.0
    for row in norm:
        g = float(np.max(np.abs(row[:3])))
        if g > 0:
            row[:3] /= g
            gain *= g
    coef = np.concatenate([norm[:, :3].ravel(), norm[:, 4:].ravel()])
    cmax = float(np.max(np.abs(coef)))
    shift = max(0, math.ceil(math.log2(cmax * (1 + 2.0**-bits)))) if cmax > 0 else 0
    frac = bits - shift
    qn = norm.copy()
    qn[:, :3] = _q_round(norm[:, :3], frac)
    qn[:, 4:] = _q_round(norm[:, 4:], frac)
    err = float(np.max(np.abs(qn - norm)))
    out = qn.copy()
    out[0, :3] *= gain
    return out, {"shift": int(shift), "frac_bits": int(frac), "gain": float(gain),
                 "max_coefficient_error": err}
