"""Nonsmooth BFGS on the true H-infinity norm of a static-gain loop (order 0).

The sampled NLP of :mod:`.nlp` finds a local minimum of its *sampled* problem
and then chases the peak with refinements; on static gains its points often sit
in a poor basin (COMPleib order 0, benchmark of 2026-12-18: HE5 53.5 -> 9.37 after
this stage, DLR2 8202 -> 4044). This stage minimizes f(K) = ||F_l(G, K)||_inf
itself, the way HIFOO does (Burke, Henrion, Lewis, Overton 2006; Lewis and
Overton, "Nonsmooth optimization via quasi-Newton methods", Math. Program.
2013): BFGS with an inexact weak-Wolfe line search, which copes with the kinks
of a max of singular values, and
f = inf outside the stable set (the line search backs off from it).

* f(K): the norm of the scaled closed loop by a level-set iteration (Boyd,
  Balakrishnan; Bruinsma, Steinbuch 1990): the largest sampled sigma_max is a
  lower bound, the Hamiltonian at a level just above it has imaginary
  eigenvalues exactly where sigma_max crosses the level, and their midpoints
  give a better lower bound, until no crossing is left (quadratic
  convergence). This is a fast inner estimate (relative accuracy ``rtol``, no
  extended precision): every point this stage returns is certified afterwards
  by :func:`~hinf_casadi.certify` on the original plant, like every other
  candidate.
* gradient: at the peak frequency w* with top singular pair (u, v) of
  T(j w*), T(K + E) = T + L E R + O(E^2) with L(j w*) the closed loop from an
  input added to u to z and R(j w*) the closed loop from w to y', so
  d sigma_max / d K = Re(conj(L^H u) (R v)^T) wherever the peak and sigma_max
  are simple (almost everywhere; BFGS needs no more).

BFGS stops where its line search finds no decrease, when f has stalled, at a
known lower bound (the full-order optimum, or ``ZERO_RTOL`` of the start's f:
a loop that static feedback decouples, COMPleib IH and UWV), or at its
iteration limit (then its point is not called converged).

Only static gains (order 0): for k > 0 the engine starts from the order k - 1
design (``init``), so a better static gain lifts every order. The search runs
it after IPOPT (polish), or instead of IPOPT (``nonsmooth="only"``, and by
default for gains of more than ``search.NONSMOOTH_ONLY_GAINS`` entries, where
IPOPT's exact Hessian is too costly per iteration). There, a start whose loop is
unstable is first stabilized by BFGS on the closed loop's spectral abscissa
(:func:`stabilize_static`, HIFOO's first phase), so no NLP is built or compiled.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ["LoopNorm", "LoopAbscissa", "NonsmoothResult", "bfgs_static", "stabilize_static"]

#: line-search constants (sufficient decrease, weak curvature) of Lewis and Overton
C1, C2 = 1e-4, 0.9
#: Hamiltonian eigenvalues with |Re| <= AXIS_TOL |lambda| are candidate crossings
AXIS_TOL = 1e-4
#: stop when f has fallen by less than this relative amount over STALL_ITERS iterations
STALL_RTOL, STALL_ITERS = 1e-7, 10
#: stop when f <= ZERO_RTOL f(K0): within that of the lower bound 0 (a loop that static
#: feedback can decouple: COMPleib IH, UWV; otherwise f keeps falling geometrically and no
#: relative stall test ever fires)
ZERO_RTOL = 1e-6


class NonsmoothResult(NamedTuple):
    """The best point of one BFGS run (scaled units)."""

    K: np.ndarray        # (ncon, nmeas) static gain, u = K y'
    gamma: float         # its closed-loop norm (inner estimate, scaled plant)
    iterations: int
    evaluations: int
    reason: str          # why it stopped


class LoopNorm:
    """f(K) = ||F_l(G, K)||_inf and its gradient for static gains of a scaled plant.

    Everything is computed from the *closed loop* (stable wherever f is finite),
    never from the open-loop plant's response, which is infinite at a plant pole
    on the imaginary axis (COMPleib TF1: an integrator, peak at w = 0).

    Parameters
    ----------
    blocks : tuple
        (A, B1, B2, C1, C2, D11, D12, D21, D22) of the scaled plant.
    rtol : float
        Relative accuracy of the level-set iteration.
    """

    def __init__(self, blocks, rtol: float = 1e-7):
        self.blocks = tuple(np.asarray(b, dtype=float) for b in blocks)
        self.rtol = float(rtol)
        self.evaluations = 0
        self.w_hint = math.nan      # the last peak frequency: a first candidate next time
        A, _B1, B2, _C1, C2 = self.blocks[:5]
        self.nu, self.ny = B2.shape[1], C2.shape[0]
        self.n = A.shape[0]

    def loops(self, K):
        """Closed-loop maps of u = K y' + du, or ``None`` if ill-posed.

        Returns (A, [B_w, B_du], [C_z, C_y], [D_zw, D_zdu, D_yw]): the
        loop w -> z is F_l(G, K), and perturbing K by E adds du = E y', so
        dT = T_(z <- du) E T_(y <- w) to first order.
        """
        A, B1, B2, C1, C2, D11, D12, D21, D22 = self.blocks
        W = np.eye(self.nu) - K @ D22
        if not np.all(np.isfinite(K)) or np.linalg.cond(W) > 1e12:
            return None
        W = np.linalg.inv(W)                    # u = W (K y0 + du), y0 = C2 x + D21 w
        WK = W @ K
        Y = np.eye(self.ny) + D22 @ WK          # y = Y y0 + D22 W du
        return (A + B2 @ WK @ C2, [B1 + B2 @ WK @ D21, B2 @ W], [C1 + D12 @ WK @ C2, Y @ C2],
                [D11 + D12 @ WK @ D21, D12 @ W, Y @ D21])

    def __call__(self, k_vec):
        """(f, gradient) at the flattened gain; (inf, None) for an unstable or ill-posed loop."""
        self.evaluations += 1
        K = np.asarray(k_vec, dtype=float).reshape(self.nu, self.ny)
        try:
            loops = self.loops(K)
            if loops is None:
                return math.inf, None
            A, (Bw, Bu), (Cz, Cy), (Dzw, Dzu, Dyw) = loops
            if not np.all(np.isfinite(A)):
                return math.inf, None
            poles = np.linalg.eigvals(A) if self.n else np.zeros(0)
            # stricter than lft.is_stable: a loop this close to the axis has a useless norm,
            # and the final certificate applies the package's test anyway
            if poles.size and poles.real.max() >= -1e-9 * max(1.0, float(np.abs(poles).max())):
                return math.inf, None
            gamma, w = _norm(A, Bw, Cz, Dzw, poles, self.rtol, self.w_hint)
            if not math.isfinite(gamma):
                return math.inf, None
            if math.isfinite(w) and self.n:
                X = np.linalg.solve(1j * w * np.eye(self.n) - A, np.hstack([Bw, Bu]))
                Xw, Xu = X[:, :Bw.shape[1]], X[:, Bw.shape[1]:]
                T, L, R = Cz @ Xw + Dzw, Cz @ Xu + Dzu, Cy @ Xw + Dyw
            else:
                T, L, R = Dzw.astype(complex), Dzu.astype(complex), Dyw.astype(complex)
            U, _s, Vh = np.linalg.svd(T)
        except np.linalg.LinAlgError:
            return math.inf, None
        self.w_hint = w
        a = L.conj().T @ U[:, 0]
        b = R @ Vh[0].conj()
        return gamma, (a.conj()[:, None] * b[None, :]).real.ravel()


def _sigma(A, B, C, D, w):
    """sigma_max of C (j w I - A)^-1 B + D at the frequencies ``w`` (inf allowed).

    The same quantity as :class:`hinf_casadi.norms._Evaluator`; kept separate (an SVD
    for every shape, no chunking): BFGS paths are sensitive to its rounding.
    """
    w = np.atleast_1d(np.asarray(w, dtype=float))
    out = np.empty(w.size)
    fin = np.isfinite(w)
    if (~fin).any():
        out[~fin] = np.linalg.norm(D, 2) if D.size else 0.0
    if fin.any():
        n = A.shape[0]
        M = 1j * w[fin, None, None] * np.eye(n)[None] - A[None]
        G = C[None] @ np.linalg.solve(M, np.broadcast_to(B, (int(fin.sum()),) + B.shape)) \
            + D[None]
        out[fin] = np.linalg.svd(G, compute_uv=False)[:, 0]
    return out


def _norm(A, B, C, D, poles, rtol, w_hint=math.nan):
    """(||G||_inf, peak frequency) by the level-set iteration (time-scaled realization).

    ``w_hint`` (rad/s, e.g. the previous point's peak) joins the first candidates:
    near a converging BFGS sequence it is almost the peak, so one level test suffices.
    """
    n = A.shape[0]
    if n == 0:
        return (float(np.linalg.norm(D, 2)) if D.size else 0.0), 0.0
    mags = np.abs(poles)
    w0 = 2.0 ** round(0.5 * math.log2(max(float(mags.min() * mags.max()), 1e-300)))
    As, Bs = A / w0, B / w0
    ps = poles / w0
    hint = [w_hint / w0] if math.isfinite(w_hint) else []
    cand = np.unique(np.concatenate([[0.0, math.inf], np.abs(ps), np.abs(ps.imag), hint]))
    vals = _sigma(As, Bs, C, D, cand)
    k = int(np.argmax(vals))
    lower, w_peak = float(vals[k]), float(cand[k])
    if lower <= 0.0:
        return 0.0, 0.0
    m, p = Bs.shape[1], C.shape[0]
    for _ in range(30):
        g = lower * (1.0 + 2.0 * rtol)
        Dg = D / g
        R = np.eye(m) - Dg.T @ Dg
        S = np.eye(p) - Dg @ Dg.T
        Cg = C / g
        Ah = As + Bs @ np.linalg.solve(R, Dg.T @ Cg)
        H = np.block([[Ah, Bs @ np.linalg.solve(R, Bs.T)],
                      [-(Cg.T @ np.linalg.solve(S, Cg)), -Ah.T]])
        lam = np.linalg.eigvals(H)
        # crossings are the imaginary eigenvalues; rounding moves them off the axis, so
        # take every eigenvalue near it (a spurious one only adds a candidate frequency)
        near = np.abs(lam.real) <= AXIS_TOL * np.maximum(np.abs(lam), 1.0)
        ws = np.unique(np.abs(lam[near].imag))
        if ws.size == 0:
            break
        edges = np.concatenate([[0.0], ws])
        mids = np.where(edges[:-1] > 0, np.sqrt(edges[:-1] * edges[1:]), 0.5 * edges[1:])
        pts = np.concatenate([mids, ws])
        vals = _sigma(As, Bs, C, D, pts)
        k = int(np.argmax(vals))
        if vals[k] <= lower * (1.0 + 0.5 * rtol):
            break
        lower, w_peak = float(vals[k]), float(pts[k])
    return lower, w_peak * w0


def _line_search(f, x, fx, gx, d, maxit=40):
    """Weak-Wolfe bracketing (Lewis-Overton): (x, f, g, step); step 0 if nothing was accepted."""
    lo, hi, t = 0.0, math.inf, 1.0
    gd = float(gx @ d)
    best = (x, fx, gx, 0.0)
    for _ in range(maxit):
        xn = x + t * d
        fn, gn = f(xn)
        if not fn <= fx + C1 * t * gd:        # no sufficient decrease (inf included)
            hi = t
        elif float(gn @ d) < C2 * gd:          # decrease, but the slope is still steep
            lo = t
            if fn < best[1]:
                best = (xn, fn, gn, t)
        else:
            return xn, fn, gn, t
        t = 2.0 * lo if hi == math.inf else 0.5 * (lo + hi)
        if hi < math.inf and hi - lo < 1e-12 * max(1.0, hi):
            break
    return best


def bfgs_static(norm: LoopNorm, K0: np.ndarray, max_iter: int = 200,
                floor: float = 0.0) -> NonsmoothResult:
    """BFGS on ``norm`` from the static gain ``K0`` (scaled units); the best point.

    Stops at a point where the line search finds no decrease, when f has
    stalled, at ``max_iter`` iterations, or when f reaches a known lower bound:
    ``floor`` (e.g. the full-order optimum; reason "at the lower bound") or
    ``ZERO_RTOL`` times the start's f (reason "at zero"). Returns the start
    itself (0 iterations) when its loop is unstable or ill-posed.
    """
    x = np.asarray(K0, dtype=float).ravel().copy()
    ev0 = norm.evaluations
    fx, gx = norm(x)
    if not math.isfinite(fx):
        return NonsmoothResult(x.reshape(norm.nu, norm.ny), math.inf, 0, 1, "unstable start")
    n = x.size
    zero = ZERO_RTOL * fx

    def first_h(x, g):
        # inverse Hessian of a steepest-descent first step of 1 % of the gain's size (or 1e-2)
        return np.eye(n) * (0.01 * max(float(np.linalg.norm(x)), 1.0)
                            / max(float(np.linalg.norm(g)), 1e-300))

    H = first_h(x, gx)
    hist = [fx]
    reason = "iteration limit"
    it = 0
    while it < max_iter:
        it += 1
        d = -H @ gx
        if not float(gx @ d) < 0:
            H = first_h(x, gx)
            d = -H @ gx
        xn, fn, gn, t = _line_search(norm, x, fx, gx, d)
        if t == 0.0:
            reason = "line search found no decrease"
            break
        s, y = xn - x, gn - gx
        sy = float(s @ y)
        if sy > 1e-12 * float(np.linalg.norm(s) * np.linalg.norm(y)):
            r = 1.0 / sy
            V = np.eye(n) - r * np.outer(s, y)
            H = V @ H @ V.T + r * np.outer(s, s)
        x, fx, gx = xn, fn, gn
        hist.append(fx)
        if fx <= max(floor, zero):
            reason = "at the lower bound" if fx <= floor else "at zero"
            break
        if len(hist) > STALL_ITERS and hist[-1 - STALL_ITERS] - fx <= STALL_RTOL * fx:
            reason = "stalled"
            break
    return NonsmoothResult(x.reshape(norm.nu, norm.ny), float(fx), it,
                           norm.evaluations - ev0, reason)


class LoopAbscissa:
    """f(K) = alpha(K) + margin and its gradient, alpha the closed loop's spectral abscissa.

    The first phase of HIFOO (Burke, Henrion, Lewis, Overton 2006) for a static gain
    whose loop is unstable: BFGS on max Re p over the closed-loop poles p, from the
    closed-loop maps of :class:`LoopNorm` (``norm``). With u = W (K y0 + du),
    W = (I - K D22)^-1 and Y = I + D22 W K, a perturbation E of K changes the loop
    matrix by B2 W E Y C2, so a simple eigenvalue l with right and left vectors v, w
    moves by a^T E b with a = (B2 W)^T conj(w) / (w^H v), b = Y C2 v: the gradient of
    Re l is Re(a b^T). ``margin`` (> 0) makes BFGS's stop "f at most 1e-6 f(K0)" a
    stable point (alpha <= -margin + 1e-6 f(K0)).
    """

    def __init__(self, norm: LoopNorm, margin: float):
        self.norm = norm
        self.margin = float(margin)
        self.nu, self.ny = norm.nu, norm.ny
        self.evaluations = 0

    def __call__(self, k_vec):
        self.evaluations += 1
        K = np.asarray(k_vec, dtype=float).reshape(self.nu, self.ny)
        loops = self.norm.loops(K)
        if loops is None or not np.all(np.isfinite(loops[0])):
            return math.inf, None
        A, (_Bw, Bu), (_Cz, Cy), _D = loops
        try:
            lam, V = np.linalg.eig(A)
            i = int(np.argmax(lam.real))
            wl = np.linalg.solve(V.conj().T, np.eye(A.shape[0])[:, i])   # left vector
        except np.linalg.LinAlgError:
            return math.inf, None
        den = wl.conj() @ V[:, i]
        if not (np.all(np.isfinite(lam)) and abs(den) > 1e-300):
            return math.inf, None
        a = (wl.conj() @ Bu) / den
        b = Cy @ V[:, i]
        return float(lam[i].real) + self.margin, (a[:, None] * b[None, :]).real.ravel()


def stabilize_static(norm: LoopNorm, K0: np.ndarray, max_iter: int = 200):
    """A stabilizing static gain near ``K0`` by BFGS on the spectral abscissa, or ``None``.

    The margin asked of the poles is 1e-3 times the largest open-loop pole magnitude
    (at least 1e-6), i.e. a strictly stable start for BFGS on the norm.
    """
    A = norm.blocks[0]
    if norm.n == 0:
        return np.asarray(K0, dtype=float)
    scale = max(float(np.abs(np.linalg.eigvals(A)).max()), 1e-3)
    f = LoopAbscissa(norm, 1e-3 * scale)
    r = bfgs_static(f, K0, max_iter=max_iter)
    K = r.K
    loops = norm.loops(K)
    if loops is None or not np.all(np.isfinite(loops[0])):
        return None
    poles = np.linalg.eigvals(loops[0])
    if poles.real.max() >= -1e-9 * max(1.0, float(np.abs(poles).max())):
        return None
    return K
