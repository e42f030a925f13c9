"""Frequency data of a (scaled) generalized plant for the fixed-order NLP.

The closed loop of eqs (15)-(18) with u = K y' is, at every frequency,

    T(j w) = G11 + G12 K (I - G22 K)^-1 G21 ,

so once the plant's frequency response is computed (accurately, by one
Hessenberg solve per frequency), T(j w) for any controller costs only K(j w)
and an nmeas x nmeas solve. The NLP samples T at a finite set of frequencies;
this module also evaluates T on a dense grid and polishes its local maxima,
which is how the sample set is refined.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sl
from scipy.optimize import minimize_scalar

from .params import _dk, _np_zeros, _unpack, freq_response_grid

__all__ = ["PlantFreq"]


#: polish the peaks of MIMO controllers by batched zooming (:meth:`PlantFreq._zoom_maxima`)
ZOOM_POLISH = True


def _hess(A, B, C):
    H, Z = sl.hessenberg(A, calc_q=True)
    return H, Z.T @ B, C @ Z


@dataclass
class PlantFreq:
    """Plant blocks, its loop realization and frequency responses (scaled units).

    Attributes
    ----------
    blocks : tuple
        (A, B1, B2, C1, C2, D11, D12, D21, D22) of the scaled plant.
    loop : tuple
        Realization (A22, B2, C2, D22) of G22 (u -> y') on the states that are
        structurally reachable from u and observable by y', used by the
        NLP's spectral-abscissa stability constraint.
    fixed_modes : numpy.ndarray
        Eigenvalues of A that are not poles of the loop realization (modes no
        controller can move).
    wmin, wmax : float
        Frequency range (rad/s, scaled): the smallest and largest nonzero pole magnitude.
    """

    blocks: tuple
    loop: tuple
    fixed_modes: np.ndarray
    wmin: float
    wmax: float
    #: Hessenberg form (H, Z' B, C Z) of the plant, computed on the first response
    _hz: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def from_plant(cls, scaled_plant) -> PlantFreq:
        """Frequency data of a scaled :class:`~hinf_casadi.GeneralizedPlant`."""
        blocks = scaled_plant.blocks()
        A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
        n = A.shape[0]
        R, O = _structural_sets(A, B2, C2)
        loop_idx = [i for i in range(n) if R[i] and O[i]]
        not_r = [i for i in range(n) if not R[i]]
        r_not_o = [i for i in range(n) if R[i] and not O[i]]
        loop = (A[np.ix_(loop_idx, loop_idx)], B2[loop_idx], C2[:, loop_idx], D22)
        fixed = np.concatenate([np.linalg.eigvals(A[np.ix_(ix, ix)]) if ix else np.zeros(0)
                                for ix in (not_r, r_not_o)])
        lam = np.linalg.eigvals(A) if n else np.array([])
        mags = np.abs(lam)
        mags = mags[mags > 1e-12 * max(1.0, mags.max(initial=0.0))]
        if mags.size:
            wmin, wmax = float(mags.min()), float(mags.max())
        else:
            wmin = wmax = 1.0
        return cls(blocks, loop, fixed, wmin, wmax)

    # ----------------------------------------------------------------- evaluation
    @property
    def dims(self):
        """(n, m1, ncon, p1, nmeas)."""
        A, B1, B2, C1, C2 = self.blocks[:5]
        return A.shape[0], B1.shape[1], B2.shape[1], C1.shape[0], C2.shape[0]

    def response(self, omega) -> tuple:
        """(G11, G12, G21, G22) at rad/s ``omega`` (scaled): complex (nw, ., .) arrays.

        ``omega = inf`` gives the feed-through blocks.
        """
        A, B1, B2, C1, C2, D11, D12, D21, D22 = self.blocks
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        n = A.shape[0]
        B = np.hstack([B1, B2])
        C = np.vstack([C1, C2])
        D = np.block([[D11, D12], [D21, D22]])
        out = np.empty((omega.size,) + D.shape, dtype=complex)
        out[:] = D
        if n:
            if self._hz is None:
                self._hz = _hess(A, B, C)
            H, Bt, Ct = self._hz
            fin = np.isfinite(omega)
            if fin.any():
                # one batched LU solve (numpy) for all frequencies: the same pivoted LU as a
                # per-frequency scipy solve, without its per-call overhead (this is called
                # for every function value of the peak polishing)
                M = 1j * omega[fin, None, None] * np.eye(n)[None] - H[None]
                try:
                    X = np.linalg.solve(M, np.broadcast_to(Bt, M.shape[:1] + Bt.shape))
                except np.linalg.LinAlgError:
                    X = _solve_near_poles(M, Bt, omega[fin])
                out[fin] = Ct[None] @ X + D
        m1, p1 = B1.shape[1], C1.shape[0]
        return out[:, :p1, :m1], out[:, :p1, m1:], out[:, p1:, :m1], out[:, p1:, m1:]

    @staticmethod
    def closed_loop_response(G, Kjw) -> np.ndarray:
        """T(j w) = G11 + G12 K (I - G22 K)^-1 G21 for stacked K(j w) (nw, ncon, nmeas)."""
        G11, G12, G21, G22 = G
        ny = G22.shape[1]
        M = np.eye(ny)[None] - G22 @ Kjw
        return G11 + G12 @ Kjw @ np.linalg.solve(M, G21)

    @staticmethod
    def sigma_max(T) -> np.ndarray:
        """Largest singular value per frequency; inf where T(j w) is not finite (a loop
        with a pole at that frequency, or a singular I - G22 K)."""
        if T.shape[1] == 1 or T.shape[2] == 1:
            out = np.sqrt(np.sum(np.abs(T) ** 2, axis=(1, 2)))
            return np.where(np.isfinite(out), out, np.inf)
        finite = np.isfinite(T).all(axis=(1, 2))
        if finite.all():
            return np.linalg.svd(T, compute_uv=False)[:, 0]
        out = np.full(T.shape[0], np.inf)
        if finite.any():
            out[finite] = np.linalg.svd(T[finite], compute_uv=False)[:, 0]
        return out

    def sigma(self, st, theta, omegas, betas, omega, G=None) -> np.ndarray:
        """sigma_max(T(j w)) of the controller ``theta`` at ``omega`` (finite)."""
        if G is None:
            G = self.response(omega)
        K = freq_response_grid(st, theta, omegas, betas, omega)
        return self.sigma_max(self.closed_loop_response(G, K))

    def sigma_inf(self, st, theta) -> float:
        """sigma_max(T(j inf)) (feed-through of the closed loop)."""
        A, B1, B2, C1, C2, D11, D12, D21, D22 = self.blocks
        _, d = _unpack(st, np.asarray(theta, dtype=float))
        Dk = _dk(st, d, _np_zeros)
        M = np.eye(D22.shape[0]) - D22 @ Dk
        T = D11 + D12 @ Dk @ np.linalg.solve(M, D21)
        return float(np.linalg.svd(T, compute_uv=False)[0]) if T.size else 0.0

    def local_maxima(self, st, theta, omegas, betas, grid, Ggrid, top: int = 6,
                     xrtol: float = 1e-7):
        """Polished local maxima (omega, sigma) of sigma_max(T) on ``grid``, best first."""
        s = self.sigma(st, theta, omegas, betas, grid, Ggrid)
        nw = s.size
        idx = [i for i in range(nw)
               if (i == 0 or s[i] >= s[i - 1]) and (i == nw - 1 or s[i] >= s[i + 1])]
        idx = sorted(idx, key=lambda i: -s[i])[:top]
        if ZOOM_POLISH and st.ncon * st.nmeas > 1:
            return self._zoom_maxima(st, theta, omegas, betas, grid, s, idx, xrtol)
        out = []
        lg = np.log(grid)
        for i in idx:
            lo = lg[max(i - 1, 0)]
            hi = lg[min(i + 1, nw - 1)]
            best_w, best_s = float(grid[i]), float(s[i])
            if hi > lo:
                def f(x):
                    return -float(self.sigma(st, theta, omegas, betas, np.array([math.exp(x)]))[0])

                r = minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                    options={"xatol": xrtol, "maxiter": 60})
                if -r.fun > best_s:
                    best_w, best_s = math.exp(float(r.x)), float(-r.fun)
            out.append((best_w, best_s))
        out.sort(key=lambda p: -p[1])
        return out


    def _zoom_maxima(self, st, theta, omegas, betas, grid, s, idx, xrtol: float,
                     npts: int = 8):
        """Polish the grid maxima ``idx`` of a MIMO controller all at once (best first).

        Each round evaluates ``npts`` points inside every peak's bracket in one batched
        call and shrinks the bracket around the best point (by npts / 2 per round), until
        it is ``xrtol`` wide in log frequency: 8-10 batched evaluations instead of a
        scalar search per peak (the scalar searches were a third of a MIMO design's time,
        each call paying the plant response's overhead).
        """
        if not idx:
            return []
        lg = np.log(grid)
        nw = grid.size
        lo = np.array([lg[max(i - 1, 0)] for i in idx])
        hi = np.array([lg[min(i + 1, nw - 1)] for i in idx])
        best_x = np.array([lg[i] for i in idx])
        best_s = np.array([s[i] for i in idx], dtype=float)
        t = np.linspace(0.0, 1.0, npts + 2)[1:-1]
        for _ in range(60):
            width = hi - lo
            if width.max() <= xrtol:
                break
            x = lo[:, None] + width[:, None] * t[None, :]           # (npk, npts)
            sv = self.sigma(st, theta, omegas, betas, np.exp(x.ravel())).reshape(x.shape)
            j = np.argmax(sv, axis=1)
            r = np.arange(len(idx))
            better = sv[r, j] > best_s
            best_s = np.where(better, sv[r, j], best_s)
            best_x = np.where(better, x[r, j], best_x)
            step = width / (npts + 1)
            lo, hi = np.maximum(lo, best_x - step), np.minimum(hi, best_x + step)
        out = [(float(math.exp(x)), float(v)) for x, v in zip(best_x, best_s, strict=True)]
        out.sort(key=lambda p: -p[1])
        return out


def _solve_near_poles(M, Bt, omega) -> np.ndarray:
    """(j w I - H)^-1 B per frequency where some j w is exactly a plant pole (e.g. an
    undamped mode, COMPleib NN2): such a frequency is moved by a relative 1e-9 (the
    closed loop, which is what is sampled, has no pole there)."""
    n = M.shape[1]
    X = np.empty(M.shape[:1] + Bt.shape, dtype=complex)
    eye = np.eye(n)
    for i in range(M.shape[0]):
        try:
            X[i] = np.linalg.solve(M[i], Bt)
        except np.linalg.LinAlgError:
            dw = 1e-9 * max(abs(float(omega[i])), 1e-12)
            X[i] = np.linalg.solve(M[i] + 1j * dw * eye, Bt)
    return X


def _structural_sets(A, B2, C2):
    """Boolean masks (reachable from u, observable by y') from the sparsity pattern.

    A state is structurally reachable if a path of nonzero entries leads from
    a control input to it, observable if one leads from it to a measurement.
    The sets are exact (no rank tolerance): the states outside both are modes
    that no controller can move (e.g. the weights W_1, W_2 of eqs (16)-(17),
    which only feed the performance outputs z_e).
    """
    n = A.shape[0]
    adj = A != 0
    R = np.any(B2 != 0, axis=1)
    O = np.any(C2 != 0, axis=0)
    for _ in range(n):
        R_new = R | np.any(adj[:, R], axis=1)      # j reachable and A[i, j] != 0 -> i
        O_new = O | np.any(adj[O, :], axis=0)      # i observable and A[i, j] != 0 -> j
        if np.array_equal(R_new, R) and np.array_equal(O_new, O):
            break
        R, O = R_new, O_new
    return R, O


def base_grid(wmin: float, wmax: float, npts: int, decades_out: float = 1.5) -> np.ndarray:
    """Log-spaced grid covering the plant's dynamics plus ``decades_out`` each side, and 0."""
    lo = math.log10(wmin) - decades_out
    hi = math.log10(wmax) + decades_out
    return np.concatenate([[0.0], np.logspace(lo, hi, npts - 1)])
