"""Vectorized in-band peak of |T(j w)| at many actuator-error points (private).

For each point D = (Delta_k, Delta_c) the peak of the perturbed loop's
f -> a_1 frequency response over a band is located from three kinds of
candidates, all evaluated with the exact rank-one formula of
:meth:`~hinf_casadi._robust_loop.AffineLoop.response`:

1. a shared coarse log grid over the band (band edges included);
2. the damped natural frequencies Im(lambda) of the point's own poles that lie
   in the band (a resonance peak sits within O(zeta^2) of them);
3. a vectorized golden-section search (in log w) around the best candidate.

The final value is recomputed with LU solves (``tf_direct``) so that the fast
modal expansion only steers the search.
"""

from __future__ import annotations

import math

import numpy as np

from ._robust_loop import AffineLoop

__all__ = ["band_peaks", "band_peak_direct"]

_N_COARSE = 48
_N_GOLDEN = 20
_GOLD = (math.sqrt(5.0) - 1.0) / 2.0


def band_peaks(loop: AffineLoop, dk, dc, poles, band_rad, n_coarse=_N_COARSE,
               n_golden=_N_GOLDEN):
    """Peak of |T(j w; D)| over ``band_rad`` for each point.

    Parameters
    ----------
    loop : AffineLoop
    dk, dc : numpy.ndarray
        Normalized errors, shape (P,).
    poles : numpy.ndarray
        Poles of A(D) for each point, shape (P, n).
    band_rad : (float, float)
        Band in rad/s.
    n_coarse, n_golden : int
        Coarse grid size and golden-section iterations (each shrinks the
        bracket by 0.618; the bracket starts at <= 8 zeta in log w).

    Returns
    -------
    peak : numpy.ndarray
        Peak magnitude, shape (P,).
    omega : numpy.ndarray
        Frequency of the peak in rad/s, shape (P,).
    """
    lo, hi = band_rad
    dk = np.asarray(dk, dtype=float)
    dc = np.asarray(dc, dtype=float)
    P = dk.size
    dk2, dc2 = dk[:, None], dc[:, None]

    def mag(w):
        return np.abs(loop.response(dk2, dc2, loop.tf(1j * w)))

    wc = np.geomspace(lo, hi, n_coarse)
    Tc = np.abs(loop.response(dk2, dc2, loop.tf(1j * wc)[None, :, :]))
    Tc = np.where(np.isfinite(Tc), Tc, -np.inf)
    ic = np.argmax(Tc, axis=1)
    best = Tc[np.arange(P), ic]
    wbest = wc[ic]
    step = math.log(hi / lo) / (n_coarse - 1)
    a = np.log(wc[np.maximum(ic - 1, 0)])
    b = np.log(wc[np.minimum(ic + 1, n_coarse - 1)])

    wp = np.abs(poles.imag)
    inband = (wp >= lo) & (wp <= hi) & (poles.imag > 0)
    if np.any(inband):
        wp_safe = np.where(inband, wp, lo)
        rows, cols = np.nonzero(inband)
        Tp = np.full(wp.shape, -np.inf)
        vals = np.abs(loop.response(dk[rows], dc[rows], loop.tf(1j * wp[rows, cols])))
        Tp[rows, cols] = np.where(np.isfinite(vals), vals, -np.inf)
        ip = np.argmax(Tp, axis=1)
        vp = Tp[np.arange(P), ip]
        use = vp > best
        w0 = wp_safe[np.arange(P), ip]
        zeta = -poles.real[np.arange(P), ip] / np.maximum(np.abs(poles[np.arange(P), ip]), 1e-300)
        h = np.clip(4.0 * zeta, 1e-7, step)
        best = np.where(use, vp, best)
        wbest = np.where(use, w0, wbest)
        a = np.where(use, np.maximum(np.log(w0) - h, math.log(lo)), a)
        b = np.where(use, np.minimum(np.log(w0) + h, math.log(hi)), b)

    # golden-section maximization of |T| in log w on [a, b]
    c = b - _GOLD * (b - a)
    d = a + _GOLD * (b - a)
    fc = mag(np.exp(c)[:, None])[:, 0]
    fd = mag(np.exp(d)[:, None])[:, 0]
    for _ in range(n_golden):
        left = fc > fd  # maximum in [a, d]
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        c_new = b - _GOLD * (b - a)
        d_new = a + _GOLD * (b - a)
        newx = np.where(left, c_new, d_new)
        fnew = mag(np.exp(newx)[:, None])[:, 0]
        fc, fd, c, d = (np.where(left, fnew, fd), np.where(left, fc, fnew),
                        np.where(left, c_new, d), np.where(left, c, d_new))
    for x, fx in ((c, fc), (d, fd)):
        fx = np.where(np.isfinite(fx), fx, -np.inf)
        better = fx > best
        best = np.where(better, fx, best)
        wbest = np.where(better, np.exp(x), wbest)
    # recompute the reported value with LU solves (the modal form only steered the search)
    exact = np.abs(loop.response(dk, dc, loop.tf_direct(1j * wbest)))
    return exact, wbest


def band_peak_direct(A, B, C, D, band_rad, n=4000):
    """Reference peak of |C (jwI - A)^-1 B + D| over a band for one system (dense grid).

    A dense log grid followed by bounded Brent refinement around the best
    point; used to cross-check :func:`band_peaks`.
    """
    from scipy import optimize

    lo, hi = band_rad
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1)
    C = np.asarray(C, dtype=float).reshape(-1)
    eye = np.eye(A.shape[0])

    def resp(w):
        w = np.atleast_1d(w)
        X = np.linalg.solve(1j * w[:, None, None] * eye - A,
                            np.broadcast_to(B.astype(complex), (w.size, B.size))[..., None])
        return np.abs(X[..., 0] @ C + float(D))

    w = np.geomspace(lo, hi, n)
    lam = np.linalg.eigvals(A)
    w = np.unique(np.concatenate([w, [x for x in np.abs(lam.imag) if lo <= x <= hi]]))
    T = resp(w)
    i = int(np.argmax(T))
    x0 = math.log(w[max(i - 1, 0)])
    x1 = math.log(w[min(i + 1, w.size - 1)])
    r = optimize.minimize_scalar(lambda x: -resp(math.exp(x))[0], bounds=(x0, x1),
                                 method="bounded", options={"xatol": 1e-12})
    if -r.fun > T[i]:
        return float(-r.fun), float(math.exp(r.x))
    return float(T[i]), float(w[i])
