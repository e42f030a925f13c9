"""An independent H-infinity norm certificate for continuous-time state-space systems.

Every synthesis path in this package reports ``gamma`` = ||F_l(G, K)||_inf of
its closed loop (the quantity bounded in eqs 16-18 of the paper) recomputed
here, never taken from the solver. The closed loops of the paper have poles
from about 21 Hz to 42 kHz (|p| ~ 1e2 ... 3e5 rad/s), matrix entries up to
1e15 and feed-through terms up to 1e5, so the algorithm below is a level-set
(Hamiltonian) method with explicit safeguards for stiff and lightly damped
systems:

1. **Stability.** A pole p counts as unstable when
   ``Re p >= -(1e-12 |p| + 100 eps max|p|)`` (:func:`hinf_casadi.lft.is_stable`,
   the package's one stability test). The relative part keeps lightly damped
   poles (damping ratio down to ~1e-12) stable; the absolute part makes a pole
   within rounding error of s = 0 unstable. An unstable or marginally stable system has norm
   ``inf``. This is *internal* stability: an unstable mode hidden from the
   ports still gives ``inf``.
2. **Conditioning.** Time scaling s = w0 s~, w0 the power of two nearest the
   geometric mean of the smallest and largest nonzero pole magnitude (the
   scaled poles straddle |s~| = 1), then diagonal power-of-two state
   balancing of [[A, B], [C, 0]]. Both are exact in binary floating point, so
   the scaled realization has *exactly* the transfer function of the given
   matrices; the norm is unchanged and peak frequencies are multiplied back
   by w0.
3. **Lower bound.** sigma_max(G(j w)) at w = 0, w = inf (sigma_max(D)), |p|
   and |Im p| of every pole, polished by a bounded Brent search in
   log-frequency. Evaluations are one dense complex solve per frequency on the
   balanced realization.
4. **Level test** (Boyd-Balakrishnan 1990; Bruinsma-Steinbuch 1990). For a
   level g > sigma_max(D), sigma_max(G(j w)) = g exactly when j w is an
   eigenvalue of the Hamiltonian

       H(g) = [[A + B R^-1 D~' C~,  B R^-1 B'], [-C~' S^-1 C~, -(A + B R^-1 D~' C~)']]

   with C~ = C/g, D~ = D/g, R = I - D~'D~, S = I - D~ D~'. The test level is
   g = (1 + rtol/2) * lower bound. **No imaginary-axis threshold is used:**
   the imaginary part of *every* eigenvalue of H is a candidate crossing
   frequency. A threshold on |Re lambda| can miss a true crossing whose
   eigenvalue rounding moved off the axis; a superset of candidates cannot,
   and a spurious candidate costs one frequency evaluation.
5. **Verification.** sigma_max is evaluated at every candidate and at the
   (geometric) midpoint of consecutive candidates (arithmetic next to w = 0).
   Every true crossing being a candidate, each interval where sigma_max > g
   contains a midpoint, so "all evaluations < g" certifies ||G||_inf < g.
   Otherwise the best point, polished by Brent between its neighbouring
   candidates, is the new lower bound and the test is repeated (quadratic
   convergence; usually one or two tests).
6. **Accuracy of the evaluations.** The decisive values (the three largest
   of the final test, every other point that the observed double-precision
   error could lift to the level, and the peak) are recomputed by iterative
   refinement with residuals in extended precision (``numpy.longdouble``,
   80-bit on x86-64), and the refined values are the ones reported. The
   result is *certified* only if (a) the refined values' estimated relative
   error is <= rtol/4 and (b) refinement changed no double-precision value by
   more than ``PLAIN_ERROR_MAX`` = 1e-3 (past that the Hamiltonian built from
   the same matrices is not trusted either). Realizations so ill-conditioned
   that C (j w I - A)^-1 B cannot be formed accurately are reported as not
   certified instead of returning a wrong number. Where ``longdouble`` is
   plain double, the check is weaker.

The returned value is sigma_max(G(j w_peak)) at a frequency actually
evaluated, i.e. an attained lower bound, and when certified the true norm lies
in [value, (1 + rtol) value].

References
----------
S. Boyd, V. Balakrishnan, "A regularity result for the singular values of a
transfer matrix and a quadratically convergent algorithm for computing its
L-infinity norm", Systems & Control Letters 15 (1990) 1-7.
N.A. Bruinsma, M. Steinbuch, "A fast algorithm to compute the H-infinity norm
of a transfer function matrix", Systems & Control Letters 14 (1990) 287-293.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import control as ct
import numpy as np
from scipy.optimize import minimize_scalar

from .exceptions import CertificateError, ParameterError
from .lft import balance_states, is_stable

__all__ = ["NormCertificate", "LoopCertificate", "hinf_norm", "hinf_norm_certificate",
           "certify"]

_EPS = float(np.finfo(float).eps)
#: largest empirical error of double-precision evaluations that still certifies
PLAIN_ERROR_MAX = 1e-3
_CHUNK = 64  # frequencies per batched solve (bounds memory for large n)
#: the level-g Hamiltonian is tested no closer than this (relative) to sigma_max(D): as g
#: approaches it, I - D'D / g^2 becomes singular and the computed eigenvalues lose the
#: crossings (seen: a loop whose interior peak 4e-4 above sigma_max(D) was missed at a
#: level 5e-10 above it, and found at 1e-7)
D_LEVEL_MARGIN = 1e-6
#: when the best first candidate is within this (relative) of sigma_max(D), a log grid
#: (GRID_PER_DECADE points per decade around the poles) looks for an interior peak first
D_NEAR = 1e-3
GRID_PER_DECADE = 10


@dataclass(frozen=True)
class NormCertificate:
    """Result of :func:`hinf_norm_certificate`.

    Attributes
    ----------
    value : float
        ||G||_inf as returned by :func:`hinf_norm`: the largest
        sigma_max(G(j w)) actually evaluated (an attained lower bound), ``inf``
        for an unstable system.
    omega_peak : float
        Frequency (rad/s) where ``value`` is attained; ``inf`` when the
        supremum is sigma_max(D) approached only as w -> inf, ``0.0`` for a
        static gain or when the peak is at w = 0, ``nan`` if unstable.
    lower, upper : float
        Certified bounds: ``lower <= ||G||_inf <= upper``. ``upper`` is the
        last level at which the Hamiltonian level test found no crossing
        (``inf`` if the test never succeeded).
    rtol : float
        Requested relative accuracy: certified means
        ``upper <= (1 + rtol) * lower``.
    certified : bool
        The level test confirmed ``upper`` within ``rtol`` of ``lower``.
    stable : bool
        All poles strictly in the open left half-plane (module docstring,
        step 1).
    spectral_abscissa : float
        max Re p over the poles (rad/s); ``-inf`` for n = 0.
    iterations : int
        Number of Hamiltonian level tests performed.
    evaluations : int
        Number of frequencies at which sigma_max(G(j w)) was evaluated.
    time_scale : float
        w0 (rad/s) used internally (s = w0 s~).
    axis_distance : float
        At the final level, min |Re lambda| / max(|lambda|, 1) over the
        Hamiltonian eigenvalues of the scaled system (diagnostic: how far the
        spectrum is from the imaginary axis; ``nan`` if no test was run).
    evaluation_error : float
        Estimated relative error of the refined (extended-precision residual)
        evaluations that decided the result. Certification requires it to be
        at most ``rtol / 4``.
    plain_error : float
        Largest relative change that refinement made to a double-precision
        evaluation (an empirical error of the search itself). Certification
        requires it to be at most ``PLAIN_ERROR_MAX`` = 1e-3.
    message : str
        Human-readable account of how the result was obtained.
    """

    value: float
    omega_peak: float
    lower: float
    upper: float
    rtol: float
    certified: bool
    stable: bool
    spectral_abscissa: float
    iterations: int
    evaluations: int
    time_scale: float
    axis_distance: float
    evaluation_error: float
    plain_error: float
    message: str


# --------------------------------------------------------------------------- helpers


def _as_statespace(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate ``sys`` and return float (A, B, C, D)."""
    if isinstance(sys, ct.TransferFunction):
        sys = ct.ss(sys)
    if not isinstance(sys, ct.StateSpace):
        raise TypeError(
            f"sys must be a control.StateSpace (or TransferFunction), got {type(sys).__name__}"
        )
    if sys.isdtime(strict=True):
        raise ParameterError(f"sys must be continuous-time (dt = 0), got dt = {sys.dt!r}")
    n, m, p = sys.nstates, sys.ninputs, sys.noutputs
    mats = []
    for name, M, shape in (("A", sys.A, (n, n)), ("B", sys.B, (n, m)),
                           ("C", sys.C, (p, n)), ("D", sys.D, (p, m))):
        arr = np.asarray(M)
        if np.iscomplexobj(arr):
            if np.any(arr.imag != 0):
                raise ParameterError(f"sys.{name} has complex entries; a real system is required")
            arr = arr.real
        arr = np.array(arr, dtype=float).reshape(shape)
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"sys.{name} contains non-finite entries")
        mats.append(arr)
    return tuple(mats)


def _smax(G):
    """Largest singular value of one matrix (cheap for vectors)."""
    if min(G.shape) == 1:
        return float(np.sqrt(np.sum(G.real**2 + G.imag**2)))
    return float(np.linalg.svd(G, compute_uv=False)[0])


class _Evaluator:
    """sigma_max(G(j w~)) on the balanced, time-scaled realization (w~ = w / w0)."""

    def __init__(self, A, B, C, D):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.n = A.shape[0]
        self.sd = float(np.linalg.norm(D, 2)) if D.size else 0.0
        self.eye = np.eye(self.n)
        self.count = 0

    def __call__(self, w):
        """Batched double-precision evaluation at the array ``w`` (inf allowed)."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        out = np.empty(w.size)
        fin = np.isfinite(w)
        out[~fin] = self.sd
        idx = np.flatnonzero(fin)
        for k in range(0, idx.size, _CHUNK):
            sel = idx[k:k + _CHUNK]
            M = 1j * w[sel, None, None] * self.eye[None] - self.A[None]
            X = np.linalg.solve(M, np.broadcast_to(self.B, (sel.size,) + self.B.shape))
            G = self.C[None] @ X + self.D[None]
            if min(G.shape[1:]) == 1:
                out[sel] = np.sqrt(np.sum(G.real**2 + G.imag**2, axis=(1, 2)))
            else:
                out[sel] = np.linalg.svd(G, compute_uv=False)[:, 0]
        self.count += w.size
        return out

    def one(self, w: float) -> float:
        """Scalar fast path (used by the peak refinement)."""
        self.count += 1
        if not math.isfinite(w):
            return self.sd
        X = np.linalg.solve(1j * w * self.eye - self.A, self.B)
        return _smax(self.C @ X + self.D)

    def accurate(self, w: float, steps: int = 8) -> tuple[float, float, float]:
        """sigma_max with iterative refinement, residuals in extended precision.

        Returns ``(sigma, err, err_plain)``: the refined value, an estimate of
        its relative error (the last relative correction, which is the error
        floor once refinement stagnates, plus extended-precision rounding times
        the cancellation factor || |C| |X| + |D| || / ||G|| of C X + D), and
        the relative change from the plain double-precision value (an
        empirical error of :meth:`__call__` at this frequency).
        """
        self.count += 1
        if not math.isfinite(w):
            return self.sd, 0.0, 0.0
        M = 1j * w * self.eye - self.A
        X = np.linalg.solve(M, self.B)
        plain = _smax(self.C @ X + self.D)
        L = np.longdouble
        Al, Bl, Cl, Dl, wl = (self.A.astype(L), self.B.astype(L), self.C.astype(L),
                              self.D.astype(L), L(w))
        xr, xi = X.real.astype(L), X.imag.astype(L)
        last, prev = math.inf, math.inf
        for _ in range(steps):
            # residual B - (j w I - A)(xr + j xi), real and imaginary parts
            rr = Bl + wl * xi + Al @ xr
            ri = Al @ xi - wl * xr
            d = np.linalg.solve(M, rr.astype(float) + 1j * ri.astype(float))
            xr += d.real.astype(L)
            xi += d.imag.astype(L)
            xa = np.hypot(xr.astype(float), xi.astype(float))
            xnorm = float(np.linalg.norm(xa))
            prev, last = last, (float(np.linalg.norm(d)) / xnorm if xnorm > 0 else 0.0)
            if last < 1e-18 or last > 0.5 * prev:
                break  # converged, or stagnating (the realization is too ill-conditioned)
        Gr, Gi = Cl @ xr + Dl, Cl @ xi
        G = Gr.astype(float) + 1j * Gi.astype(float)
        sigma = _smax(G)
        if sigma == 0.0:
            return sigma, (0.0 if plain == 0.0 else math.inf), (0.0 if plain == 0.0 else math.inf)
        # once refinement stagnates, the last correction is the size of the error floor
        cancel = float(np.linalg.norm(np.abs(self.C) @ xa + np.abs(self.D))) / float(
            np.linalg.norm(G))
        err = last + 16.0 * float(np.finfo(L).eps) * cancel
        return sigma, err, abs(plain - sigma) / sigma


def _hamiltonian_eigs(A, B, C, D, g):
    """Eigenvalues of the level-g Hamiltonian (module docstring, step 4)."""
    Cg, Dg = C / g, D / g
    m, p = B.shape[1], C.shape[0]
    R = np.eye(m) - Dg.T @ Dg
    S = np.eye(p) - Dg @ Dg.T
    # scalar similarity diag(I / b, b I) balancing the two off-diagonal blocks
    nb, nc = np.linalg.norm(B), np.linalg.norm(Cg)
    beta2 = nc / nb if nb > 0 and nc > 0 else 1.0
    Ah = A + B @ np.linalg.solve(R, Dg.T @ Cg)
    H12 = beta2 * (B @ np.linalg.solve(R, B.T))
    H21 = -(Cg.T @ np.linalg.solve(S, Cg)) / beta2
    H = np.block([[Ah, H12], [H21, -Ah.T]])
    return np.linalg.eigvals(H)


def _candidates(lams):
    """Sorted nonnegative candidate crossing frequencies from *all* eigenvalues."""
    w = np.unique(np.abs(lams.imag))
    return w[np.isfinite(w)]


def _midpoints(w):
    """Midpoints of consecutive candidates: arithmetic next to 0, geometric elsewhere."""
    w = np.concatenate([[0.0], w[w > 0]])
    lo, hi = w[:-1], w[1:]
    return np.where(lo > 0, np.sqrt(lo * hi), 0.5 * hi)


def _refine(f, w_best, s_best, grid):
    """Bounded Brent maximization of sigma_max between the neighbours of ``w_best``.

    The new point is kept only if it beats ``s_best`` by more than 1e-13
    relative (evaluation noise), so flat peaks keep their candidate frequency.
    """
    if not math.isfinite(w_best):
        return w_best, s_best
    grid = grid[np.isfinite(grid)]
    lo_c = grid[grid < w_best]
    hi_c = grid[grid > w_best]
    lo = float(lo_c.max()) if lo_c.size else 0.0
    hi = float(hi_c.min()) if hi_c.size else (4.0 * w_best if w_best > 0 else 1.0)
    if w_best > 0:
        # maximize over t = log(w / w_best): narrow peaks of lightly damped modes
        # need *relative* frequency resolution (scipy's bounded Brent adds
        # sqrt(eps) |t| to its tolerance, harmless near t = 0)
        t_lo = math.log(lo / w_best) if lo > 0 else math.log(1e-3)
        t_hi = math.log(hi / w_best)
        res = minimize_scalar(lambda t: -f.one(w_best * math.exp(t)), bounds=(t_lo, t_hi),
                              method="bounded", options={"xatol": 1e-13, "maxiter": 100})
        w_new = w_best * math.exp(res.x)
    else:
        res = minimize_scalar(lambda x: -f.one(x), bounds=(0.0, hi), method="bounded",
                              options={"xatol": 1e-12 * hi, "maxiter": 100})
        w_new = float(res.x)
    s_new = float(-res.fun)
    if s_new > s_best * (1.0 + 1e-13):
        return w_new, s_new
    return w_best, s_best


# --------------------------------------------------------------------------- public API


def hinf_norm_certificate(sys, rtol: float = 1e-6, *, max_iter: int = 50) -> NormCertificate:
    """H-infinity norm of a continuous-time system with certified bounds.

    Computes ||G||_inf = sup_w sigma_max(G(j w)) for G(s) = C (sI - A)^-1 B + D
    (the norm bounded by gamma in eqs 16-18) by a level-set / Hamiltonian
    algorithm with time scaling, balancing and frequency-domain verification
    of every candidate; see the module docstring for the method and
    tolerances.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time, real, MIMO allowed, D != 0 allowed, n = 0 allowed.
    rtol : float
        Relative accuracy, in [1e-12, 0.1]: on success the true norm is in
        ``[value, (1 + rtol) * value]``.
    max_iter : int
        Maximum number of Hamiltonian level tests (>= 1).

    Returns
    -------
    NormCertificate
        ``value``, ``omega_peak`` (rad/s), bounds and diagnostics.
        ``certified`` is False if the level test did not confirm the bound
        within ``max_iter`` tests, or if the frequency response of this
        realization cannot be evaluated accurately enough (module docstring,
        step 6); ``value`` is then the best estimate and ``message`` says why.

    Raises
    ------
    TypeError
        ``sys`` is not a python-control system.
    ParameterError
        Discrete-time system, complex or non-finite matrices, ``rtol`` or
        ``max_iter`` out of range.

    See Also
    --------
    hinf_norm : the tuple-returning form used throughout the package.

    Examples
    --------
    >>> import control as ct
    >>> cert = hinf_norm_certificate(ct.tf([1.0], [1.0, 0.2, 1.0]))
    >>> round(cert.value, 6), cert.certified
    (5.025189, True)
    """
    rtol_f = float(rtol) if isinstance(rtol, (int, float, np.floating, np.integer)) else math.nan
    if not (1e-12 <= rtol_f <= 0.1):
        raise ParameterError(f"rtol = {rtol!r}; allowed range: [1e-12, 0.1]")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ParameterError(f"max_iter = {max_iter!r}; allowed range: integer >= 1")
    A, B, C, D = _as_statespace(sys)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    sd = float(np.linalg.norm(D, 2)) if D.size else 0.0

    def result(value, omega, lower, upper, certified, stable, abscissa, it, ev, w0, axis, err,
               err_plain, msg):
        return NormCertificate(float(value), float(omega), float(lower), float(upper), rtol_f,
                               bool(certified), bool(stable), float(abscissa), int(it), int(ev),
                               float(w0), float(axis), float(err), float(err_plain), msg)

    if m == 0 or p == 0:
        return result(0.0, 0.0, 0.0, 0.0, True, True, -math.inf, 0, 0, 1.0, math.nan, 0.0, 0.0,
                      "empty system (no inputs or no outputs)")
    if n == 0:
        return result(sd, 0.0, sd, sd, True, True, -math.inf, 0, 1, 1.0, math.nan, 0.0, 0.0,
                      "static gain: ||D||_2")

    # ---- step 2: time scaling s = w0 s~ (w0 a power of two, so exact) and balancing
    poles = np.linalg.eigvals(A)  # LAPACK geev balances A internally
    mags = np.abs(poles)
    nz = mags[mags > 1e3 * _EPS * max(1.0, float(mags.max()))]
    w0 = 2.0 ** round(0.5 * math.log2(float(nz.min() * nz.max()))) if nz.size else 1.0
    As, Bs, Cs, _ = balance_states(A / w0, B / w0, C, sweeps=60)
    ps = poles / w0
    # ---- step 1: stability (the package's one test, hinf_casadi.lft.is_stable)
    abscissa = float(poles.real.max())
    if not is_stable(poles):
        return result(math.inf, math.nan, math.inf, math.inf, True, False, abscissa, 0, 0, w0,
                      math.nan, 0.0, 0.0,
                      "unstable: a pole has Re p >= -(1e-12 |p| + 100 eps max|p|)")
    f = _Evaluator(As, Bs, Cs, D)

    # ---- step 3: initial lower bound
    cand0 = np.unique(np.concatenate([[0.0, math.inf], np.abs(ps), np.abs(ps.imag)]))
    vals = f(cand0)
    k = int(np.argmax(vals))
    lower, w_peak = float(vals[k]), float(cand0[k])
    if lower == 0.0:
        # a nonzero rational matrix of McMillan degree n cannot vanish at n + 1 points
        grid = np.logspace(-3, 3, n + 2)
        vals = f(grid)
        k = int(np.argmax(vals))
        lower, w_peak = float(vals[k]), float(grid[k])
        if lower == 0.0:
            return result(0.0, 0.0, 0.0, 0.0, True, True, abscissa, 0, f.count, w0, math.nan,
                          0.0, 0.0, "G(s) = 0 identically (vanishes at n + 2 frequencies)")
    if f.sd > 0 and lower <= f.sd * (1.0 + D_NEAR):
        # the feed-through (nearly) dominates: an interior peak slightly above it is what the
        # ill-conditioned Hamiltonian near sigma_max(D) would miss, so look for one on a grid
        lo_w, hi_w = float(np.abs(ps).min()), float(np.abs(ps).max())
        lo_w, hi_w = (lo_w if lo_w > 0 else 1e-3 * hi_w) / 10.0, 10.0 * hi_w
        num = int(min(400, max(20, GRID_PER_DECADE * math.log10(hi_w / lo_w))))
        grid = np.logspace(math.log10(lo_w), math.log10(hi_w), num)
        gv = f(grid)
        kg = int(np.argmax(gv))
        if gv[kg] > lower:
            lower, w_peak = float(gv[kg]), float(grid[kg])
            cand0 = np.unique(np.concatenate([cand0, grid]))
    w_peak, lower = _refine(f, w_peak, lower, cand0)

    # ---- steps 4-6: level tests, decided on refined evaluations
    half = 0.5 * rtol_f
    upper, axis, tested, it = math.inf, math.nan, False, 0
    lower, err, e_plain = f.accurate(w_peak)
    while it < max_iter:
        it += 1
        level = max(lower * (1.0 + half), f.sd * (1.0 + D_LEVEL_MARGIN))
        lams = _hamiltonian_eigs(As, Bs, Cs, D, level)
        axis = float(np.min(np.abs(lams.real) / np.maximum(np.abs(lams), 1.0)))
        cand = _candidates(lams)
        pts = np.concatenate([cand, _midpoints(cand)])
        vals = f(pts)
        # refine the three largest, then every point that the observed
        # double-precision error could lift to the level
        acc = {}
        todo = [int(j) for j in np.argsort(vals)[::-1][:3]]
        while todo:
            for j in todo:
                acc[j] = f.accurate(float(pts[j]))
            e_plain = max(e_plain, max(a[2] for a in acc.values()))
            reach = np.flatnonzero(vals * (1.0 + 10.0 * e_plain) >= level)
            todo = [int(j) for j in reach if int(j) not in acc]
        err = max(err, max(a[1] for a in acc.values()))
        j = max(acc, key=lambda i: acc[i][0])
        if acc[j][0] < level:
            upper, tested = level, True
            break
        # progress: acc[j] >= level > lower; polish it in double, keep the refined value
        w_new, _ = _refine(f, float(pts[j]), float(vals[j]), cand)
        s_new, e_new, ep_new = f.accurate(w_new)
        if s_new >= acc[j][0]:
            lower, w_peak = s_new, w_new
            err, e_plain = max(err, e_new), max(e_plain, ep_new)
        else:
            lower, w_peak = acc[j][0], float(pts[j])

    value = lower  # refined sigma_max(G(j w_peak)): an attained value
    certified = (tested and err <= 0.25 * rtol_f and e_plain <= PLAIN_ERROR_MAX
                 and upper <= (1.0 + rtol_f) * value)
    if certified:
        msg = (f"certified: {value:.10g} <= ||G||_inf <= {upper:.10g} after {it} level "
               f"test(s); estimated evaluation error {err:.1e}")
    elif tested:
        msg = (f"NOT certified: the level test passed at {upper:.10g}, but the frequency "
               f"response cannot be evaluated reliably (estimated relative error {err:.1e} "
               f"refined, {e_plain:.1e} in double precision; allowed {0.25 * rtol_f:.1e} "
               f"and {PLAIN_ERROR_MAX:.0e}): the realization is too ill-conditioned; "
               f"{value:.10g} is the best estimate")
    else:
        msg = (f"NOT certified within rtol = {rtol_f:g} after {it} level tests; "
               f"{value:.10g} is an attained lower bound")
    return result(value, w_peak * w0, lower, upper, certified, True, abscissa, it, f.count, w0,
                  axis, err, e_plain, msg)


def hinf_norm(sys, rtol: float = 1e-6) -> tuple[float, float]:
    """H-infinity norm and peak frequency of a continuous-time system.

    The package-wide certificate for gamma = ||F_l(G, K)||_inf (eqs 16-18):
    a Hamiltonian level-set algorithm whose every candidate is verified by a
    direct frequency-response evaluation (module docstring). The returned
    value is attained at ``omega_peak`` and the true norm lies within
    ``[gamma, (1 + rtol) gamma]``.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time, real; MIMO and D != 0 allowed; n = 0 allowed.
    rtol : float
        Relative accuracy in [1e-12, 0.1].

    Returns
    -------
    gamma : float
        ||sys||_inf; ``inf`` if any pole has Re p >= -(1e-12 |p| + 100 eps
        max|p|) (internal stability, hidden modes included).
    omega_peak : float
        Peak frequency in rad/s (``inf`` if the supremum sigma_max(D) is only
        approached as w -> inf; ``0.0`` for a static gain; ``nan`` if
        unstable).

    Raises
    ------
    CertificateError
        The value could not be certified within ``rtol``: the level test did
        not converge, or the realization is too ill-conditioned for an
        accurate frequency response (the message gives the best estimate and
        the estimated errors; :func:`hinf_norm_certificate` returns them
        without raising).
    TypeError, ParameterError
        Invalid input (see :func:`hinf_norm_certificate`).

    See Also
    --------
    hinf_norm_certificate : bounds and diagnostics as a :class:`NormCertificate`.

    Examples
    --------
    >>> import control as ct
    >>> gamma, w = hinf_norm(ct.tf([1.0], [1.0, 0.2, 1.0]))
    >>> round(gamma, 6), round(w, 6)
    (5.025189, 0.989949)
    """
    cert = hinf_norm_certificate(sys, rtol)
    if not cert.certified:
        raise CertificateError(cert.message)
    return cert.value, cert.omega_peak


class LoopCertificate(NamedTuple):
    """Independent certificate of one closed loop F_l(G, K) (:func:`certify`).

    Attributes
    ----------
    gamma : float
        ||F_l(G, K)||_inf by :func:`hinf_norm` (``inf`` when unstable or not certified).
    omega_peak : float
        Peak frequency in rad/s (``nan`` when there is none).
    poles : numpy.ndarray
        Closed-loop poles in rad/s.
    stable : bool
        :func:`hinf_casadi.lft.is_stable` of the poles and a finite gamma.
    certified : bool
        :func:`hinf_norm` certified the value.
    message : str
        What happened (the certificate's message when it failed).
    """

    gamma: float
    omega_peak: float
    poles: np.ndarray
    stable: bool
    certified: bool
    message: str


def certify(plant, controller, rtol: float = 1e-6) -> LoopCertificate:
    """The one independent certificate of a synthesized controller on its plant.

    Builds F_l(G, K) (u = K y', :func:`hinf_casadi.lower_lft`), computes its poles
    and its H-infinity norm with :func:`hinf_norm`. Never raises on an unstable or
    uncertifiable loop: that is reported in the result.

    Parameters
    ----------
    plant : GeneralizedPlant
    controller : control.StateSpace, control.TransferFunction or Design
    rtol : float
        Relative accuracy of the norm.

    Returns
    -------
    LoopCertificate

    Raises
    ------
    ParameterError
        Wrong controller size, or an ill-posed loop.

    Examples
    --------
    >>> import control as ct, hinf_casadi as hc
    >>> cert = hc.certify(hc.paper.reference_plant("ncf_integrator"), ct.ss([], [], [], [[-1.0]]))
    >>> round(cert.gamma, 6), cert.stable
    (1.414214, True)
    """
    cl = plant.closed_loop(controller)
    poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float)) if cl.nstates else np.zeros(0)
    try:
        g, w = hinf_norm(cl, rtol)
        certified, msg = True, "certified by hinf_norm"
    except CertificateError as exc:
        g, w, certified, msg = math.inf, math.nan, False, str(exc)
    stable = bool(is_stable(poles) and math.isfinite(g))
    return LoopCertificate(float(g), float(w), poles, stable, certified, msg)
