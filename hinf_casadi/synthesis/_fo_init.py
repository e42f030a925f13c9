"""Initial points of the fixed-order NLP: balanced truncations of full-order controllers.

Full-order central controllers at several levels gamma = (1 + delta) gamma_est
(SLICOT SB10AD, Glover-Doyle formulas, on the scaled plant; a singular plant
is first regularized by :func:`~hinf_casadi.synthesis.full_order.regularize`)
are reduced to order k by square-root balanced truncation of their stable
part (the unstable part, if any, is kept). Which full-order controller is
truncated matters (the truncations' gamma differ by several 0.1 %), so every
level gives a candidate start.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

__all__ = ["full_order_controllers", "balanced_truncation", "DEFAULT_LEVELS"]

#: relative back-offs delta of the full-order controllers that are truncated
DEFAULT_LEVELS = (1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0)


def _sb10ad(sys_mats, ncon, nmeas, gamma, job):
    from slycot import sb10ad

    A, B, C, D = sys_mats
    n, m = B.shape
    p = C.shape[0]
    return sb10ad(n, m, p, ncon, nmeas, gamma, A, B, C, D, job=job)


def full_order_controllers(scaled_plant, levels=DEFAULT_LEVELS, gamma_est=None):
    """Full-order controllers (A, B, C, D) on the scaled plant at (1 + delta) gamma_est.

    ``gamma_est`` (e.g. the feasible end of a Riccati bisection, which is
    accurate) replaces SB10AD's own estimate; SB10AD's estimate (job = 1) can
    be off by percents, so that levels just above it fall below the optimum.

    Returns ``(controllers, gamma_est, note)``; ``controllers`` may be empty
    when SB10AD fails on the plant and on its regularizations.
    """
    from .full_order import regularize

    plant = scaled_plant
    note = "SB10AD on the scaled plant"
    out = []
    for eps in (None, 1e-3, 1e-2, 1e-1, 1.0):
        if eps is not None:
            try:
                plant = regularize(scaled_plant, eps)
            except Exception:  # noqa: BLE001 -- any failure: no regularized start
                break
            note = f"SB10AD on the scaled plant regularized with eps = {eps:g}"
        sysm = tuple(np.asarray(M, dtype=float) for M in (plant.system.A, plant.system.B,
                                                          plant.system.C, plant.system.D))
        try:
            g_est = float(gamma_est) if gamma_est is not None and eps is None else \
                float(_sb10ad(sysm, plant.ncon, plant.nmeas, 1e8 * max(
                    1.0, float(np.abs(sysm[3]).max())), job=1)[0])
        except Exception:  # noqa: BLE001 -- slycot raises ValueError/ArithmeticError
            continue
        for d in levels:
            try:
                r = _sb10ad(sysm, plant.ncon, plant.nmeas, g_est * (1 + d), job=4)
            except Exception:  # noqa: BLE001
                continue
            out.append(tuple(np.asarray(M, dtype=float) for M in r[1:5]))
        if out:
            return out, g_est, note
    return out, float("nan"), "SB10AD failed on the plant and its regularizations"


def _stable_unstable_split(A, B, C, margin=0.0):
    """Additive decomposition K = K_s + K_u (real Schur + Sylvester)."""
    n = A.shape[0]
    T, Z, ns = sl.schur(A, output="real", sort=lambda x, y: x < margin)
    if ns in (0, n):
        return (A, B, C) if ns == n else None, (None if ns == n else (A, B, C))
    A11, A12, A22 = T[:ns, :ns], T[:ns, ns:], T[ns:, ns:]
    X = sl.solve_sylvester(A11, -A22, -A12)   # A11 X - X A22 = -A12
    Bz = Z.T @ B
    Cz = C @ Z
    B1 = Bz[:ns] - X @ Bz[ns:]
    B2 = Bz[ns:]
    C1 = Cz[:, :ns]
    C2 = Cz[:, :ns] @ X + Cz[:, ns:]
    return (A11, B1, C1), (A22, B2, C2)


def _sqrt_psd(M):
    M = 0.5 * (M + M.T)
    w, V = np.linalg.eigh(M)
    w = np.clip(w, 0.0, None)
    return V * np.sqrt(w)[None, :]


def balanced_truncation(A, B, C, D, k):
    """Order-k balanced truncation (square-root method) of (A, B, C, D); unstable part kept.

    Returns (Ar, Br, Cr, Dr) or ``None`` when k is smaller than the number of
    unstable poles.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if k >= n:
        return A, B, C, D
    if k == 0:
        return np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), D
    stab, unst = _stable_unstable_split(A, B, C)
    nu = 0 if unst is None else unst[0].shape[0]
    if k < nu:
        return None
    parts = []
    if stab is not None and k - nu > 0:
        As, Bs, Cs = stab
        P = sl.solve_continuous_lyapunov(As, -Bs @ Bs.T)
        Q = sl.solve_continuous_lyapunov(As.T, -Cs.T @ Cs)
        Lp, Lq = _sqrt_psd(P), _sqrt_psd(Q)
        U, s, Vt = np.linalg.svd(Lq.T @ Lp)
        r = k - nu
        s_r = s[:r]
        if np.any(s_r <= 1e-300):
            return None
        Tl = Lp @ Vt[:r].T / np.sqrt(s_r)[None, :]
        Tr = (U[:, :r] / np.sqrt(s_r)[None, :]).T @ Lq.T
        parts.append((Tr @ As @ Tl, Tr @ Bs, Cs @ Tl))
    if unst is not None:
        parts.append(unst)
    Ar = sl.block_diag(*[p[0] for p in parts])
    Br = np.vstack([p[1] for p in parts])
    Cr = np.hstack([p[2] for p in parts])
    return Ar, Br, Cr, np.asarray(D, dtype=float)
