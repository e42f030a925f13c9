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
   and |Im p| of every pole, polished by a safeguarded parabolic (Newton-like)
   search in log-frequency (:func:`_polish`). Evaluations use the modal form
   G(j w) = sum_i R_i / (j w - lam_i) + D of the balanced realization (one
   eigen-decomposition for all frequencies) when its eigenvector matrix has a
   1-norm condition number <= ``MODAL_KAPPA_MAX`` = 1e8, else one dense
   complex solve per frequency; if the modal values that decided the search
   differ from their refined values (step 6) by more than
   ``MODAL_ERROR_MAX`` = 1e-7, the whole search is repeated with dense solves.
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
   Otherwise the best point, polished (step 3) between its neighbouring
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

**Optional start** (``ab13dd_start=True``): the peak frequency that SLICOT
AB13DD (slycot's compiled wrapper, no equilibration) returns for the scaled,
balanced realization replaces step 3 as the start of the level tests. Only its
frequency is used (the value there is evaluated as in step 3), so the
certificate is that of steps 4-6 either way. Step 3 runs as usual when AB13DD
fails, when its peak is within ``D_NEAR`` of sigma_max(D), or when the tests do
not certify from it (AB13DD's peak can be wrong: on a mode with damping ratio
1e-8 its value is 2e-4 low). Off by default: measured, it is not faster than
step 3 on the paper's loops (AB13DD alone costs about as much as step 3).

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
import scipy.linalg as sl
from scipy.linalg import lapack

from .exceptions import CertificateError, ParameterError
from .lft import balance_states, is_stable

try:  # the compiled SLICOT wrapper, for AB13DD's peak (optional start)
    from slycot import _wrapper as _slicot
except ImportError:  # pragma: no cover - slycot is a dependency
    _slicot = None

__all__ = ["NormCertificate", "LoopCertificate", "hinf_norm", "hinf_norm_certificate",
           "certify"]

_EPS = float(np.finfo(float).eps)
_EPS_LONG = float(np.finfo(np.longdouble).eps)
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
#: the modal evaluator is used when the 1-norm condition number of the (column-normalized)
#: eigenvector matrix of the scaled, balanced A is at most this; otherwise dense solves
MODAL_KAPPA_MAX = 1e8
#: if the modal evaluations that the search used differ from their refined values by more
#: than this (relative), the whole search is repeated with dense solves
MODAL_ERROR_MAX = 1e-7
#: number of local maxima of the initial grid polished before the first level test
POLISH_STARTS = 3
#: a level test whose largest double-precision value exceeds the level by more than this
#: (relative) made progress without refinement: polish it and test again
PROGRESS_MARGIN = 1e-6
#: relative tolerance passed to AB13DD for its candidate peak, as a fraction of rtol (at
#: least 1e-10): the candidate must be within rtol / 2 of the peak for one level test
#: to certify it; the certificate's accuracy comes from the level tests, not from this
AB13DD_TOL = 0.1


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
    path : str
        How the level tests were started: ``"ab13dd"`` (``ab13dd_start``: AB13DD's
        peak frequency certified by one level test), ``"ab13dd+tests"`` (more level
        tests from it were needed), ``"search"`` (step 3: AB13DD's start not asked
        for, unavailable or not certified), ``"none"`` (no level test: empty,
        static or unstable system).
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
    path: str = "none"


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
        if arr.dtype.kind == "c":
            if np.any(arr.imag != 0):
                raise ParameterError(f"sys.{name} has complex entries; a real system is required")
            arr = arr.real
        arr = np.asarray(arr, dtype=float)
        if arr.shape != shape:
            arr = arr.reshape(shape)
        mats.append(arr)
    # one reduction for all four (a sum of finite entries can only overflow, then look closer)
    if not math.isfinite(sum(float(M.sum()) for M in mats)):
        for name, M in zip("ABCD", mats, strict=True):
            if not np.isfinite(M).all():
                raise ParameterError(f"sys.{name} contains non-finite entries")
    return tuple(mats)


def _smax(G):
    """Largest singular value of one matrix (closed forms for min(p, m) <= 2)."""
    p, m = G.shape
    if p == 1 or m == 1:
        return math.sqrt(float((G.real * G.real + G.imag * G.imag).sum()))
    if min(p, m) == 2:  # the larger eigenvalue of the 2 x 2 Gram matrix (see _smax_stack)
        M = G.conj().T @ G if m == 2 else G @ G.conj().T
        a, d, b = float(M[0, 0].real), float(M[1, 1].real), abs(complex(M[0, 1]))
        return math.sqrt(0.5 * (a + d + math.hypot(a - d, 2.0 * b)))
    return float(np.linalg.svd(G, compute_uv=False)[0])


def _smax_stack(G):
    """Largest singular value of each matrix of the stack ``G`` (shape (k, p, m)).

    Scalars: modulus. Vectors: Euclidean norm. min(p, m) = 2: the larger
    eigenvalue of the 2 x 2 Gram matrix in closed form (the *largest*
    eigenvalue of a Gram matrix is computed to relative accuracy ~eps; only the
    smallest one suffers from the squaring). Otherwise a batched SVD.
    """
    k, p, m = G.shape
    if p * m == 1:
        return np.abs(G.reshape(k))
    if p == 1 or m == 1:
        a = np.abs(G.reshape(k, p * m))
        return np.sqrt((a * a).sum(axis=1))
    if min(p, m) == 2:
        M = G.conj().swapaxes(1, 2) @ G if m == 2 else G @ G.conj().swapaxes(1, 2)
        a, d = M[:, 0, 0].real, M[:, 1, 1].real
        return np.sqrt(0.5 * (a + d + np.hypot(a - d, 2.0 * np.abs(M[:, 0, 1]))))
    return np.linalg.svd(G, compute_uv=False)[:, 0]


def _eig_with_vectors(A):
    """Eigenvalues and (complex) right eigenvectors of a real matrix by LAPACK dgeev.

    Returns ``(lam, V)``; ``V`` is None if dgeev did not converge (then ``lam``
    comes from :func:`numpy.linalg.eigvals`).
    """
    wr, wi, _, vr, info = lapack.dgeev(A, compute_vl=0, compute_vr=1)
    if info != 0:
        return np.linalg.eigvals(A), None
    V = vr.astype(complex)
    # a complex pair is stored as (real part, imaginary part) of the first vector (a loop
    # over the pairs: cheaper than fancy indexing for the small n of interest)
    for j in np.flatnonzero(wi > 0).tolist():
        V[:, j] += 1j * vr[:, j + 1]
        V[:, j + 1] = V[:, j].conj()
    return wr + 1j * wi, V


def _balance_exponents(A, B, C, max_log2=60):
    """Integer exponents e of the power-of-two state balancing x = diag(2^e) x~.

    The objective of :func:`hinf_casadi.lft.balance_states` (row and column
    2-norms of [[A, B], [C, 0]] over the state indices, diagonal of A excluded),
    computed by LAPACK dgebal on the square embedding [[A0, B, 0], [0, 0, 0],
    [C, 0, 0]] (A0 = A without its diagonal): the input indices have an empty
    row and the output indices an empty column, which dgebal never scales, so
    inputs and outputs keep their scale. Falls back to ``balance_states`` if a
    port index was scaled all the same.
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    N = n + m + p
    M = np.zeros((N, N), order="F")
    M[:n, :n] = A
    M.flat[:n * (N + 1):N + 1] = 0.0  # the diagonal of the A block
    M[:n, n:n + m] = B
    M[n + m:, :n] = C
    _, _, _, scale, info = lapack.dgebal(M, scale=1, permute=0, overwrite_a=1)
    mant, e = np.frexp(scale)  # scale = 2^(e - 1) exactly when every mantissa is 1/2
    if info != 0 or (mant != 0.5).any() or (e[n:] != 1).any():
        t = balance_states(A, B, C, sweeps=60)[3]
        return np.round(np.log2(t)).astype(int)
    e = e[:n] - 1
    return np.minimum(np.maximum(e, -max_log2), max_log2)


class _Dense:
    """sigma_max(G(j w~)) on the balanced, time-scaled realization (w~ = w / w0).

    The robust evaluator: one dense complex solve per frequency (the fallback
    of :class:`_Modal`). Frequencies passed in are finite and >= 0; w = inf,
    where the value is sigma_max(D), is handled by the caller.
    """

    modal = False

    def __init__(self, A, B, C, D, sd):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.n, self.m, self.p = A.shape[0], B.shape[1], C.shape[0]
        self.sd = sd
        self.count = 0
        self._long = None

    def _prepare_long(self):
        L = np.longdouble
        self._long = (self.A.astype(L), self.B.astype(L), self.C.astype(L), self.D.astype(L))
        self._abs = (np.abs(self.C), np.abs(self.D))
        return self._long

    def __call__(self, w):
        """Batched double-precision sigma_max at the finite frequencies ``w`` (1-D array)."""
        self.count += w.size
        out = np.empty(w.size)
        eye = np.eye(self.n)
        for k in range(0, w.size, _CHUNK):
            wk = w[k:k + _CHUNK]
            M = 1j * wk[:, None, None] * eye - self.A
            X = np.linalg.solve(M, np.broadcast_to(self.B, (wk.size,) + self.B.shape))
            out[k:k + _CHUNK] = _smax_stack(self.C @ X + self.D)
        return out

    def _refine_dense(self, w, steps=8):
        """Iterative refinement at one frequency ``w`` with one LU factorization.

        Returns ``(sigma, err)``: the refined value and its estimated relative
        error (see :meth:`accurate`).
        """
        Al, Bl, Cl, Dl = self._long or self._prepare_long()
        lu = sl.lu_factor(1j * w * np.eye(self.n) - self.A, check_finite=False)
        X = sl.lu_solve(lu, self.B.astype(complex), check_finite=False)
        wl = np.longdouble(w)
        xr, xi = X.real.astype(np.longdouble), X.imag.astype(np.longdouble)
        last, prev = math.inf, math.inf
        xnorm = float(np.linalg.norm(X))
        for _ in range(steps):
            # residual B - (j w I - A)(xr + j xi), real and imaginary parts
            rr = Bl + wl * xi + Al @ xr
            ri = Al @ xi - wl * xr
            d = sl.lu_solve(lu, rr.astype(float) + 1j * ri.astype(float), check_finite=False)
            xr += d.real
            xi += d.imag
            prev, last = last, (float(np.linalg.norm(d)) / xnorm if xnorm > 0 else 0.0)
            if last < 1e-18 or last > 0.5 * prev:
                break  # converged, or stagnating (the realization is too ill-conditioned)
        G = (Cl @ xr + Dl).astype(float) + 1j * (Cl @ xi).astype(float)
        sigma = _smax(G)
        if sigma == 0.0:
            return sigma, (0.0 if last == 0.0 else math.inf)
        xa = np.hypot(xr.astype(float), xi.astype(float))
        absC, absD = self._abs
        # once refinement stagnates, the last correction is the size of the error floor
        cancel = float(np.linalg.norm(absC @ xa + absD)) / float(np.linalg.norm(G))
        return sigma, last + 16.0 * _EPS_LONG * cancel

    def accurate(self, w, plain, tol):
        """sigma_max with iterative refinement, residuals in extended precision.

        Parameters
        ----------
        w : numpy.ndarray
            Finite scaled frequencies.
        plain : numpy.ndarray
            The double-precision values of :meth:`__call__` at ``w`` (the ones
            the search used).
        tol : float
            Error below which a refined value needs no further work (used by
            :class:`_Modal` to decide on dense refinement).

        Returns
        -------
        (sigma, err, err_plain) : tuple of numpy.ndarray
            The refined values, estimates of their relative error (the last
            relative correction, which is the error floor once refinement
            stagnates, plus extended-precision rounding times the cancellation
            factor || |C| |X| + |D| ||_F / ||G||_F of C X + D), and the relative
            change from ``plain`` (an empirical error of :meth:`__call__`).
        """
        self.count += w.size
        sig, err = np.empty(w.size), np.empty(w.size)
        for k in range(w.size):
            sig[k], err[k] = self._refine_dense(float(w[k]))
        return sig, err, _rel_change(plain, sig)


def _rel_change(plain, sigma):
    """|plain - sigma| / sigma, elementwise (0 where both vanish, inf where only sigma does)."""
    if sigma.min() > 0:
        return np.abs(plain - sigma) / sigma
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.abs(plain - sigma) / sigma
    return np.where(sigma > 0, out, np.where(plain == 0, 0.0, np.inf))


class _Modal(_Dense):
    """The fast evaluator: G(j w~) = sum_i R_i / (j w~ - lam_i) + D, R_i = (C v_i)(u_i' B).

    Used when the eigenvector matrix V of the scaled, balanced A is well
    conditioned (:data:`MODAL_KAPPA_MAX`): one eigen-decomposition serves every
    frequency, and a batch of k frequencies is one (k x n) by (n x p m) complex
    product. The refined evaluations (:meth:`accurate`) iterate on the residual
    of the *given* matrices in extended precision, with the modal solve as the
    approximate inverse, so their accuracy does not rest on V; where that
    iteration stagnates above ``tol``, the dense refinement is used.
    """

    modal = True

    def __init__(self, A, B, C, D, sd, lam, V, Vinv):
        super().__init__(A, B, C, D, sd)
        self.lam, self.V, self.Vinv = lam, V, Vinv
        self.VB = Vinv @ B
        # residues C v_i u_i' B, flattened row-major over (output, input)
        self.W = ((C @ V).T[:, :, None] * self.VB[:, None, :]).reshape(self.n, self.p * self.m)
        self.Df = D.ravel()

    def __call__(self, w):
        self.count += w.size
        G = (1.0 / (1j * w[:, None] - self.lam)) @ self.W
        G += self.Df
        return _smax_stack(G.reshape(w.size, self.p, self.m))

    def accurate(self, w, plain, tol):
        self.count += w.size
        Al, Bl, Cl, Dl = self._long or self._prepare_long()
        k, n, m, p = w.size, self.n, self.m, self.p
        km = k * m
        # points side by side: columns i m ... (i + 1) m - 1 belong to w[i]
        jw = 1j * w
        R = (1.0 / (jw - self.lam[:, None]))[:, :, None]                 # (n, k, 1)
        X = self.V @ (R * self.VB[:, None, :]).reshape(n, km)
        ax = np.abs(X)
        axm = ax.max(axis=0)
        axm[axm == 0] = 1.0
        Z = X.astype(np.clongdouble)
        Z3 = Z.reshape(n, k, m)                                          # a view of Z
        B3, jwl = Bl[:, None, :], jw.astype(np.clongdouble)[:, None]
        prev = math.inf
        for _ in range(8):
            # residual B - (j w I - A) Z in extended precision, rounded to double
            res = (np.dot(Al, Z).reshape(n, k, m) + B3 - jwl * Z3).astype(complex)
            d = self.V @ (R * (self.Vinv @ res.reshape(n, km)).reshape(n, k, m)).reshape(n, km)
            Z += d
            col = np.abs(d).max(axis=0) / axm        # relative corrections, per column
            worst = float(col.max())
            # converged (to the extended-precision floor, or so fast that the last
            # correction bounds the error), or stagnating (see _Dense._refine_dense)
            if worst < 1e-18 or worst <= 1e-3 * min(tol, prev) or worst > 0.5 * prev:
                break
            prev = worst
        last = col.reshape(k, m).max(axis=1) if m > 1 else col
        G3 = (np.dot(Cl, Z).reshape(p, k, m) + Dl[:, None, :]).astype(complex).transpose(1, 0, 2)
        sig = _smax_stack(G3)
        # extended-precision rounding times the cancellation factor
        # || |C| |X| + |D| ||_F / ||G||_F of C X + D (as in _Dense._refine_dense)
        num = (self._abs[0] @ ax).reshape(p, k, m) + self._abs[1][:, None, :]
        num = np.sqrt((num * num).sum(axis=(0, 2)))
        ag = np.abs(G3)
        den = np.sqrt((ag * ag).sum(axis=(1, 2)))
        if den.min() > 0:
            err = last + (16.0 * _EPS_LONG) * num / den
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                err = last + (16.0 * _EPS_LONG) * num / den
            err = np.where(den > 0, err, np.where(last == 0, 0.0, np.inf))
        if not err.max() <= tol:
            for i in np.flatnonzero(~(err <= tol)):
                # the modal inverse was not good enough here: dense refinement
                s2, e2 = self._refine_dense(float(w[i]))
                if e2 < err[i]:
                    sig[i], err[i] = s2, e2
        return sig, err, _rel_change(plain, sig)


def _evaluator(As, Bs, Cs, D, sd, ps, V, ex):
    """The modal evaluator if the scaled eigenvectors are well conditioned, else dense."""
    if V is not None:
        Vs = V * np.ldexp(1.0, -ex)[:, None]     # eigenvectors of the balanced A (exact)
        a = np.abs(Vs)
        cn = np.sqrt((a * a).sum(axis=0))
        Vs /= cn                                 # unit columns (near-optimal for cond)
        _, _, Vinv, info = lapack.zgesv(Vs, np.eye(Vs.shape[0]))
        if info == 0:
            # 1-norm condition number (the columns of Vs have unit 2-norm)
            kappa = float((a.sum(axis=0) / cn).max() * np.abs(Vinv).sum(axis=0).max())
            if kappa <= MODAL_KAPPA_MAX:  # False for nan
                return _Modal(As, Bs, Cs, D, sd, ps, Vs, Vinv)
    return _Dense(As, Bs, Cs, D, sd)


def _hamiltonian_matrix(A, B, C, D, g):
    """The level-g Hamiltonian (module docstring, step 4), Fortran-ordered.

    (C~' S^-1 C~ is formed as C~'C~ + (D~'C~)' R^-1 (D~'C~), one solve with R.)
    """
    n = A.shape[0]
    ig = 1.0 / g
    Cg = C * ig
    # scalar similarity diag(I / b, b I) balancing the two off-diagonal blocks
    b1, c1 = B.ravel(), Cg.ravel()
    nb, nc = float(b1 @ b1), float(c1 @ c1)
    beta2 = math.sqrt(nc / nb) if nb > 0 and nc > 0 else 1.0
    H = np.empty((2 * n, 2 * n), order="F")  # LAPACK's layout: dgeev needs no copy
    if D.any():
        Dg = D * ig
        DC = Dg.T @ Cg
        R = np.eye(B.shape[1]) - Dg.T @ Dg
        _, _, X, info = lapack.dgesv(R, np.hstack([DC, B.T]))
        if info != 0:
            X = np.linalg.solve(R, np.hstack([DC, B.T]))
        X1 = X[:, :n]
        Ah = A + B @ X1
        H[:n, n:] = B @ X[:, n:] * beta2
        H[n:, :n] = (Cg.T @ Cg + DC.T @ X1) * (-1.0 / beta2)
    else:
        Ah = A
        H[:n, n:] = B @ B.T * beta2
        H[n:, :n] = Cg.T @ Cg * (-1.0 / beta2)
    H[:n, :n] = Ah
    H[n:, n:] = -Ah.T
    return H


def _hamiltonian_eigs(A, B, C, D, g):
    """Eigenvalues of the level-g Hamiltonian (:func:`_hamiltonian_matrix`), LAPACK dgeev."""
    wr, wi, _, _, info = lapack.dgeev(_hamiltonian_matrix(A, B, C, D, g), compute_vl=0,
                                      compute_vr=0, overwrite_a=1)
    if info != 0:
        return np.linalg.eigvals(_hamiltonian_matrix(A, B, C, D, g))
    return wr + 1j * wi


def _polish(f, starts, gtol, max_iter=40):
    """Safeguarded local maximization of sigma_max in log-frequency, all starts batched.

    Each start is ``(w, s, lo, hi, h)``: a frequency and its value, the bracket
    ``[lo, hi]`` (``lo = 0`` and ``hi = inf`` allowed) and an initial step ``h``
    in t = log w. Each iteration evaluates sigma_max at the centre and at
    t -+ h, fits the interpolating parabola and jumps to its vertex when it is
    concave (a Newton step with finite-difference derivatives, superlinear as h
    shrinks with the step), or climbs by 2 h otherwise. Log-frequency resolves
    the narrow peaks of lightly damped modes (relative width ~ the damping
    ratio, where ``h`` comes from). A start stops when the parabola predicts a
    relative gain below ``gtol``, when its best value plus twice the predicted
    gain stays below the best value of another start, when its second
    difference is at the rounding level, or at its bracket's end. All active
    starts share one batched evaluation per iteration; the bookkeeping is
    scalar (a handful of starts).

    Returns
    -------
    (w_best, s_best) : (float, float)
        The best point seen over all starts (never worse than the best start;
        starts at w = 0 or w = inf are not moved).
    """
    exp, log = math.exp, math.log
    best_w, best_s = starts[0][0], starts[0][1]
    state = []  # [t, h, a, b, own best value]
    for w, s, lo, hi, h in starts:
        if s > best_s:
            best_w, best_s = w, s
        if not (w > 0 and math.isfinite(w)):
            continue
        t = log(w)
        a = min(log(lo), t) if lo > 0 else t - 6.907755278982137  # log(1e3)
        b = max(log(hi), t) if math.isfinite(hi) else t + 1.3862943611198906  # log(4)
        if b > a:
            state.append([t, min(max(h, 1e-12), max(0.25 * (b - a), 1e-12)), a, b, s])
    for _ in range(max_iter):
        if not state:
            break
        pts = []
        for t, h, a, b, _s in state:
            pts += [exp(max(t - h, a)), exp(t), exp(min(t + h, b))]
        v = f(np.array(pts)).tolist()
        q_best = max(range(len(v)), key=v.__getitem__)
        if v[q_best] > best_s:
            best_w, best_s = pts[q_best], v[q_best]
        keep = []
        for q, st in enumerate(state):
            tc, h, a, b, own = st
            fm, fc, fp = v[3 * q:3 * q + 3]
            own = st[4] = max(own, fm, fc, fp)
            hl, hr = tc - log(pts[3 * q]), log(pts[3 * q + 2]) - tc
            if not (hl > 0 and hr > 0):
                continue  # squeezed against the bracket: done
            if abs(fp - 2.0 * fc + fm) <= 1e-13 * abs(fc):
                continue  # flat to rounding: nothing left to gain
            den = hl * hr * (hl + hr)
            d1 = (hl * hl * (fp - fc) + hr * hr * (fc - fm)) / den
            d2 = 2.0 * (hl * (fp - fc) - hr * (fc - fm)) / den
            if d2 < 0:
                gain = 0.5 * d1 * d1 / -d2
                if gain <= gtol * abs(fc) or (own < best_s and fc + 2.0 * gain < best_s):
                    continue  # the vertex gains less than gtol, or cannot win
                step = min(max(-d1 / d2, -8.0 * h), 8.0 * h)
                h_new = min(max(abs(step), 1e-3 * h), h)
            else:
                step = 2.0 * h if d1 > 0 else -2.0 * h
                h_new = 2.0 * h
            t_new = min(max(tc + step, a), b)
            if t_new == tc:
                continue
            st[0], st[1] = t_new, h_new
            keep.append(st)
        state = keep
    return best_w, best_s


def _passes(found, rtol):
    """Whether the result tuple of :func:`_level_tests` certifies the value within ``rtol``."""
    value, _, upper, tested, _, _, err, e_plain = found
    return bool(tested and err <= 0.25 * rtol and e_plain <= PLAIN_ERROR_MAX
                and upper <= (1.0 + rtol) * value)


def _ab13dd_peak(As, Bs, Cs, D, tol):
    """SLICOT AB13DD's peak frequency of the scaled realization: a candidate, or None.

    Called through slycot's compiled wrapper (no equilibration: the realization is
    already scaled and balanced). ``None`` when slycot is unavailable, AB13DD
    reports an error, or the peak is not at a finite frequency >= 0.
    """
    if _slicot is None:
        return None
    n, m, p = As.shape[0], Bs.shape[1], Cs.shape[0]
    try:
        # FPEAK on entry: the initial estimate w = 0 (a fresh list: the wrapper writes
        # the result into the array it is given)
        fpeak, _, info = _slicot.ab13dd("C", "I", "N", "D" if D.any() else "Z", n, m, p,
                                        [0.0, 1.0], As, np.eye(n), Bs, Cs, D, tol)
    except Exception:  # noqa: BLE001 - any failure of the candidate means: no candidate
        return None
    if info != 0 or not fpeak[1] > 0:
        return None
    w = float(fpeak[0]) / float(fpeak[1])
    return w if 0.0 <= w < math.inf else None


def _search(f, As, Bs, Cs, D, ps, rtol, max_iter):
    """Steps 3-6 on the scaled realization with evaluator ``f``.

    Returns ``(value, w_peak, upper, tested, iterations, axis, err, e_plain)``
    (``w_peak`` scaled), or ``None`` if G vanishes identically.
    """
    n, sd = As.shape[0], f.sd
    gtol = 1e-5 * rtol  # peaks are polished until the parabola predicts less (relative)
    # ---- step 3: initial lower bound on 0, |p|, |Im p| (each with its pole's damping
    # ratio, the relative width of its peak) and inf (value sigma_max(D))
    ph = ps[ps.imag >= 0]  # one pole of each conjugate pair (|p| > 0: the system is stable)
    mags = np.abs(ph)
    zeta = -ph.real / mags
    w = np.concatenate([[0.0], mags, ph.imag])
    order = w.argsort(kind="stable")
    grid = w[order]
    keep = np.concatenate([[True], grid[1:] != grid[:-1]])
    grid, zeta0 = grid[keep], np.concatenate([[1.0], zeta, zeta])[order][keep]
    vals = f(grid)
    k = int(vals.argmax())
    lower, w_peak = float(vals[k]), float(grid[k])
    if sd > lower:
        lower, w_peak = sd, math.inf
    if lower == 0.0:
        # a nonzero rational matrix of McMillan degree n cannot vanish at n + 1 points
        g2 = np.logspace(-3, 3, n + 2)
        v2 = f(g2)
        k = int(v2.argmax())
        lower, w_peak = float(v2[k]), float(g2[k])
        if lower == 0.0:
            return None
    if sd > 0 and lower <= sd * (1.0 + D_NEAR):
        # the feed-through (nearly) dominates: an interior peak slightly above it is what the
        # ill-conditioned Hamiltonian near sigma_max(D) would miss, so look for one on a grid
        am = np.abs(ps)
        lo_w, hi_w = float(am.min()), float(am.max())
        lo_w, hi_w = (lo_w if lo_w > 0 else 1e-3 * hi_w) / 10.0, 10.0 * hi_w
        num = int(min(400, max(20, GRID_PER_DECADE * math.log10(hi_w / lo_w))))
        g2 = np.logspace(math.log10(lo_w), math.log10(hi_w), num)
        order = np.concatenate([grid, g2]).argsort(kind="stable")
        grid = np.concatenate([grid, g2])[order]
        vals = np.concatenate([vals, f(g2)])[order]
        zeta0 = np.concatenate([zeta0, np.full(g2.size, 0.25)])[order]
        k = int(vals.argmax())
        if vals[k] > lower:
            lower, w_peak = float(vals[k]), float(grid[k])
    # polish the largest interior local maxima together (the value at inf is sigma_max(D))
    gl, vl, zl = grid.tolist() + [math.inf], vals.tolist() + [sd], zeta0.tolist()
    peaks = [i for i in range(1, len(gl) - 1) if vl[i] >= vl[i - 1] and vl[i] >= vl[i + 1]]
    if peaks:
        peaks.sort(key=vl.__getitem__, reverse=True)
        starts = [(gl[i], vl[i], gl[i - 1], gl[i + 1], 0.5 * zl[i]) for i in peaks[:POLISH_STARTS]]
        wp, sp = _polish(f, starts, gtol)
        if sp > lower:
            lower, w_peak = sp, wp

    return _level_tests(f, As, Bs, Cs, D, lower, w_peak, rtol, max_iter)


def _level_tests(f, As, Bs, Cs, D, lower, w_peak, rtol, max_iter):
    """Steps 4-6 from the attained lower bound ``lower`` = sigma_max(G(j w_peak)) (scaled).

    The certificate rests on these tests alone: where the start comes from (step 3, or
    an outside candidate such as AB13DD's peak) changes the work, not the result's
    validity. Returns ``(value, w_peak, upper, tested, iterations, axis, err, e_plain)``.
    """
    sd = f.sd
    gtol = 1e-5 * rtol
    # ---- steps 4-6: level tests, decided on refined evaluations. The current peak is
    # refined together with the test's decisive points (one batch per test).
    half = 0.5 * rtol
    acc_tol = 2.5e-4 * rtol  # a refined value this accurate needs no dense refinement
    upper, axis, tested, it, lams = math.inf, math.nan, False, 0, None
    err = e_plain = 0.0
    value, w_value = (sd, math.inf) if sd > 0 else (0.0, 0.0)  # best refined value and where
    while it < max_iter:
        it += 1
        level = max(lower * (1.0 + half), sd * (1.0 + D_LEVEL_MARGIN))
        lams = _hamiltonian_eigs(As, Bs, Cs, D, level)
        # candidates (sorted; exact repeats, e.g. of a conjugate pair, dropped: they are the
        # same point) and midpoints: geometric, arithmetic next to w = 0
        # (a real matrix: |Im| of the eigenvalues is the set of Im >= 0)
        cand = np.unique(lams.imag[lams.imag >= 0.0])
        nc = cand.size
        # points: [w_peak (if finite)], the arithmetic midpoint next to 0, the candidates
        # and their geometric midpoints
        h = 1 if math.isfinite(w_peak) else 0
        z = 1 if nc and cand[0] == 0.0 else 0  # (unique and sorted: a zero comes first)
        mid0 = z < nc
        pts = np.empty(h + mid0 + 2 * nc - 1 if nc else h)
        if h:
            pts[0] = w_peak
        if mid0:
            pts[h] = 0.5 * cand[z]
        k0 = h + mid0
        pts[k0:k0 + nc] = cand
        if nc > 1:
            np.sqrt(cand[:-1] * cand[1:], out=pts[k0 + nc:])
        vals = f(pts)
        j = int(vals.argmax())
        if vals[j] <= level * (1.0 + max(PROGRESS_MARGIN, 10.0 * e_plain)):
            # refine the peak and the three largest, then every point that the observed
            # double-precision error could lift to the level
            todo = vals.argsort()[-3:]
            if h and 0 not in todo.tolist():
                todo = np.append(todo, 0)
            s_, e_, ep_ = f.accurate(pts[todo], vals[todo], acc_tol)
            err, e_plain = max(err, float(e_.max())), max(e_plain, float(ep_.max()))
            more = vals * (1.0 + 10.0 * e_plain) >= level
            more[todo] = False
            if more.any():
                acc = np.full(pts.size, -math.inf)
                done = np.zeros(pts.size, dtype=bool)
                acc[todo], done[todo] = s_, True
                todo = np.flatnonzero(more)
                while todo.size:
                    s_, e_, ep_ = f.accurate(pts[todo], vals[todo], acc_tol)
                    acc[todo], done[todo] = s_, True
                    err, e_plain = max(err, float(e_.max())), max(e_plain, float(ep_.max()))
                    todo = np.flatnonzero((vals * (1.0 + 10.0 * e_plain) >= level) & ~done)
                j = int(acc.argmax())
                a_j = float(acc[j])
            else:
                q = int(s_.argmax())
                j, a_j = int(todo[q]), float(s_[q])
            if a_j > value:
                value, w_value = a_j, float(pts[j])
            if a_j < level:
                if level <= (1.0 + rtol) * value:
                    upper, tested = level, True
                    break
                # the refined peak is lower than its double value by more than rtol / 2:
                # test again from the refined value
                lower, w_peak = value, w_value
                continue
        # progress: sigma_max(pts[j]) >= level > lower; polish it between its neighbours
        wj = float(pts[j])
        i = int(np.searchsorted(cand, wj, side="left"))
        i2 = int(np.searchsorted(cand, wj, side="right"))
        lo_n = float(cand[i - 1]) if i > 0 else 0.0
        hi_n = float(cand[i2]) if i2 < cand.size else math.inf
        span = math.log(hi_n / lo_n) if lo_n > 0 and math.isfinite(hi_n) else 1.0
        w_peak, lower = _polish(f, [(wj, float(vals[j]), lo_n, hi_n, 0.25 * span)], gtol)
    if lams is not None:  # the diagnostic of the last test
        axis = float((np.abs(lams.real) / np.maximum(np.abs(lams), 1.0)).min())
    return value, w_value, upper, tested, it, axis, err, e_plain


# --------------------------------------------------------------------------- public API


def hinf_norm_certificate(sys, rtol: float = 1e-6, *, max_iter: int = 50,
                          ab13dd_start: bool = False) -> NormCertificate:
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
        Maximum number of Hamiltonian level tests (>= 1) of each path.
    ab13dd_start : bool
        Start the level tests from the peak frequency that SLICOT AB13DD
        (slycot) returns for the scaled realization instead of step 3 (module
        docstring, "Optional start"). It only decides where the tests start;
        if they do not certify from it, step 3 runs as usual. Off by default:
        it is not faster on the paper's loops (``benchmarks/bench_norm.py``).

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
    if not isinstance(ab13dd_start, (bool, np.bool_)):
        raise ParameterError(f"ab13dd_start = {ab13dd_start!r}; allowed values: True, False")
    A, B, C, D = _as_statespace(sys)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    sd = _smax(D) if D.size else 0.0

    def result(value, omega, lower, upper, certified, stable, abscissa, it, ev, w0, axis, err,
               err_plain, msg, path="none"):
        return NormCertificate(float(value), float(omega), float(lower), float(upper), rtol_f,
                               bool(certified), bool(stable), float(abscissa), int(it), int(ev),
                               float(w0), float(axis), float(err), float(err_plain), msg, path)

    if m == 0 or p == 0:
        return result(0.0, 0.0, 0.0, 0.0, True, True, -math.inf, 0, 0, 1.0, math.nan, 0.0, 0.0,
                      "empty system (no inputs or no outputs)")
    if n == 0:
        return result(sd, 0.0, sd, sd, True, True, -math.inf, 0, 1, 1.0, math.nan, 0.0, 0.0,
                      "static gain: ||D||_2")

    # ---- step 2: time scaling s = w0 s~ (w0 a power of two, so exact) and balancing
    poles, V = _eig_with_vectors(A)  # LAPACK geev balances A internally
    mags = np.abs(poles)
    nz = mags[mags > 1e3 * _EPS * max(1.0, float(mags.max()))]
    w0 = 2.0 ** round(0.5 * math.log2(float(nz.min() * nz.max()))) if nz.size else 1.0
    # ---- step 1: stability (the package's one test, hinf_casadi.lft.is_stable)
    abscissa = float(poles.real.max())
    if not is_stable(poles):
        return result(math.inf, math.nan, math.inf, math.inf, True, False, abscissa, 0, 0, w0,
                      math.nan, 0.0, 0.0,
                      "unstable: a pole has Re p >= -(1e-12 |p| + 100 eps max|p|)")
    A1, B1 = A / w0, B / w0
    ex = _balance_exponents(A1, B1, C)
    As = np.ldexp(A1, ex[None, :] - ex[:, None])
    Bs, Cs = np.ldexp(B1, -ex[:, None]), np.ldexp(C, ex[None, :])
    ps = poles / w0

    f = _evaluator(As, Bs, Cs, D, sd, ps, V, ex)
    found, path, it0, count = None, "search", 0, 0
    if ab13dd_start:
        # optional start: AB13DD's peak frequency instead of step 3. Only its frequency
        # is used; the value is ours, and the certificate is the level tests'.
        wc = _ab13dd_peak(As, Bs, Cs, D, max(1e-10, AB13DD_TOL * rtol_f))
        if wc is not None:
            vc = float(f(np.array([wc]))[0])
            if vc > sd * (1.0 + D_NEAR):  # else step 3's grid near sigma_max(D) is needed
                found = _level_tests(f, As, Bs, Cs, D, vc, wc, rtol_f, max_iter)
                it0 = found[4]
                modal_ok = not f.modal or found[7] <= MODAL_ERROR_MAX
                if _passes(found, rtol_f) and modal_ok:
                    path = "ab13dd" if it0 == 1 else "ab13dd+tests"
                    it0 = 0
                else:  # not certified from AB13DD's peak: step 3
                    found = None
                    if not modal_ok:  # ... with dense solves (below, the search's rule)
                        count, f = f.count, _Dense(As, Bs, Cs, D, sd)
    if found is None:
        found = _search(f, As, Bs, Cs, D, ps, rtol_f, max_iter)
    count += f.count
    if f.modal and found is not None and not found[7] <= MODAL_ERROR_MAX:
        # the modal evaluations were less accurate than they must be: dense solves
        f = _Dense(As, Bs, Cs, D, sd)
        found = _search(f, As, Bs, Cs, D, ps, rtol_f, max_iter)
        count += f.count
    if found is None:
        return result(0.0, 0.0, 0.0, 0.0, True, True, abscissa, it0, count, w0, math.nan,
                      0.0, 0.0, "G(s) = 0 identically (vanishes at n + 2 frequencies)", path)
    value, w_peak, upper, tested, it, axis, err, e_plain = found
    it += it0
    lower = value  # refined sigma_max(G(j w_peak)): an attained value
    certified = _passes(found, rtol_f)
    if certified:
        start = {"ab13dd": " from AB13DD's peak", "ab13dd+tests": " from AB13DD's peak"}
        msg = (f"certified: {value:.10g} <= ||G||_inf <= {upper:.10g} after {it} level "
               f"test(s){start.get(path, '')}; estimated evaluation error {err:.1e}")
    elif tested:
        msg = (f"NOT certified: the level test passed at {upper:.10g}, but the frequency "
               f"response cannot be evaluated reliably (estimated relative error {err:.1e} "
               f"refined, {e_plain:.1e} in double precision; allowed {0.25 * rtol_f:.1e} "
               f"and {PLAIN_ERROR_MAX:.0e}): the realization is too ill-conditioned; "
               f"{value:.10g} is the best estimate")
    else:
        msg = (f"NOT certified within rtol = {rtol_f:g} after {it} level tests; "
               f"{value:.10g} is an attained lower bound")
    return result(value, w_peak * w0, lower, upper, certified, True, abscissa, it, count, w0,
                  axis, err, e_plain, msg, path)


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
