"""Full-order H-infinity synthesis by Riccati gamma-iteration (regular plants).

1. Check A1-A4 on a well-scaled copy of the plant
   (:func:`~hinf_casadi.synthesis.assumptions.check_assumptions`).
2. Work on the scaled plant of :func:`~hinf_casadi.scale_plant` (the paper's
   plants have poles from 21 Hz to 42 kHz and a feed-through of 1e5).
3. Bisect the Riccati existence test (general D11, Green & Limebeer 1995,
   Thm 8.3.2; each Riccati equation solved by one ordered real Schur form of its
   symplectically balanced Hamiltonian, SciPy's extended-pencil solver as the
   fallback) for the optimal level: the bracket [gamma_lo, gamma_hi] is what
   is proven (gamma_lo infeasible, gamma_hi feasible, up to the test's
   tolerances :data:`AXIS_TOL`, lowered below the plant's own damping by
   :func:`axis_tol`, and :data:`PSD_TOL`).
4. Compute central controllers (SLICOT SB10AD, Glover-Doyle formulas) at
   slightly sub-optimal levels (1 + delta) gamma_hi and **certify every
   candidate** with :func:`hinf_casadi.certify` on the *original* plant; the
   best certified one is returned. ``Design.gamma`` is its certified norm,
   ``Design.gamma_claimed`` the level SB10AD was asked for.

References
----------
K. Glover, J.C. Doyle, "State-space formulae for all stabilizing controllers
that satisfy an H-infinity norm bound and relations to risk sensitivity",
Systems & Control Letters 11 (1988) 167-172.
M. Green, D.J.N. Limebeer, *Linear Robust Control*, Prentice Hall 1995,
Ch. 8 (general D11: the Riccati equations with indefinite R used here).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import control as ct
import numpy as np
import scipy.linalg as sl
from scipy.linalg import lapack

from .. import _validate as v
from ..design import Design
from ..exceptions import SynthesisError
from ..plant import GeneralizedPlant, as_plant
from ._common import backoffs, best_candidate, candidate, scaled, scaling_info
from ._slicot import sb10ad
from .assumptions import gamma_d as d11_bound
from .assumptions import require_regular

__all__ = ["RiccatiTest", "riccati_gamma_test", "riccati_gamma_opt", "riccati_synthesis",
           "axis_tol", "AXIS_TOL", "PSD_TOL"]

#: an eigenvalue lam of a (scaled) Hamiltonian pencil counts as imaginary-axis
#: when |Re lam| <= AXIS_TOL * (1 + |lam|)
AXIS_TOL = 1e-7
#: ... but at most this fraction of the plant's own least relative damping
#: |Re p| / (1 + |p|) (COMPleib EB4: every mode has damping ratio 1e-7, so its Hamiltonian's
#: copies of the plant's poles sat on the 1e-7 threshold and every level up to 400 tested
#: "infeasible", while the LMI reaches 1.85); damping below AXIS_FLOOR counts as on the axis
AXIS_DAMPING_FRACTION, AXIS_FLOOR = 0.01, 1e-12
#: relative tolerance of the X >= 0, Y >= 0 tests (rounding leaves ~1e-9 negative)
PSD_TOL = 1e-6
_EPS = float(np.finfo(float).eps)

@dataclass(frozen=True)
class RiccatiTest:
    """Outcome of the Riccati existence test at one level gamma (scaled plant).

    Attributes
    ----------
    gamma : float
    feasible : bool
        A gamma-suboptimal controller exists (X >= 0, Y >= 0 stabilizing, rho(XY) < gamma^2).
    reason : str
        Which condition failed (``""`` when feasible).
    rho : float
        rho(X Y) / gamma^2 (nan when X or Y does not exist).
    """

    gamma: float
    feasible: bool
    reason: str
    rho: float = float("nan")
    X: np.ndarray | None = field(default=None, repr=False)
    Y: np.ndarray | None = field(default=None, repr=False)


def axis_tol(A) -> float:
    """The imaginary-axis tolerance of the Hamiltonian tests for a plant with state matrix A.

    :data:`AXIS_TOL`, lowered below the plant's least damped stable pole (an
    eigenvalue as far from the axis as a pole of the plant itself is not on it).
    """
    lam = np.linalg.eigvals(np.asarray(A, dtype=float)) if np.size(A) else np.zeros(0)
    rel = -lam.real / (1.0 + np.abs(lam))
    rel = rel[rel > AXIS_FLOOR]
    if not rel.size:
        return AXIS_TOL
    return float(min(AXIS_TOL, max(AXIS_FLOOR, AXIS_DAMPING_FRACTION * rel.min())))


def _pencil_axis_eigs(A, B, Q, R, S, tol=AXIS_TOL):
    """Eigenvalues of the extended Hamiltonian pencil that lie on the imaginary axis."""
    n, m = B.shape
    H = np.block([[A, np.zeros((n, n)), B], [-Q, -A.T, -S], [S.T, B.T, R]])
    E = np.zeros_like(H)
    E[: 2 * n, : 2 * n] = np.eye(2 * n)
    lam = sl.eigvals(H, E)
    lam = lam[np.isfinite(lam)]
    return lam[np.abs(lam.real) <= tol * (1 + np.abs(lam))]


def _lhp(wr, wi):
    """dgees selection (unused: dgees runs unsorted, :func:`_are` reorders by dtrsen)."""
    return wr < 0.0


def _are(A, B, Q, R, S, tol=AXIS_TOL):
    """Stabilizing solution of A'X + XA + Q - (XB + S) R^-1 (B'X + S') = 0, or a reason.

    R is nonsingular here (indefinite for gamma > gamma_d), so the extended pencil
    reduces to the 2n x 2n Hamiltonian H = [[Ah, -B R^-1 B'], [-Qh, -Ah']] with
    Ah = A - B R^-1 S', Qh = Q - S R^-1 S' (the same eigenvalues). One ordered real
    Schur form H U = U T (LAPACK dgees, then dtrsen: stable eigenvalues first) gives
    both the imaginary-axis test, on T's eigenvalues with the tolerance of
    :func:`_pencil_axis_eigs`, and X = U21 U11^-1. Falls back to the extended pencil
    (:func:`_are_pencil`) when R is singular, the stable eigenvalues are not half of
    them, or U11 is ill-conditioned.
    """
    n = B.shape[0]
    _, _, RiBS, info = lapack.dgesv(R, np.hstack([B.T, S.T]))      # R^-1 [B', S']
    if info != 0:
        return _are_pencil(A, B, Q, R, S, tol)
    Ah = A - B @ RiBS[:, n:]
    H = np.empty((2 * n, 2 * n), order="F")
    H[:n, :n] = Ah
    H[:n, n:] = B @ RiBS[:, :n]
    H[:n, n:] *= -1.0
    H[n:, :n] = S @ RiBS[:, n:] - Q
    H[n:, n:] = -Ah.T
    # symplectic power-of-two balancing H <- S^-1 H S, S = diag(d, 1/d) (exact; keeps the
    # Hamiltonian structure), from LAPACK dgebal's scaling of H; then X = D^-1 X~ D^-1
    sc = lapack.dgebal(H, scale=1, permute=0)[3]
    e = np.frexp(sc)[1]
    dexp = np.round(0.5 * (e[:n] - e[n:])).astype(int)
    if dexp.any():
        se = np.concatenate([dexp, -dexp])
        H = np.asfortranarray(np.ldexp(H, se[None, :] - se[:, None]))
    T, _, wr, wi, U, _, info = lapack.dgees(_lhp, H, compute_v=1, sort_t=0, overwrite_a=1)
    if info != 0:
        return _are_pencil(A, B, Q, R, S, tol)
    on_axis = np.abs(wr) <= tol * (1.0 + np.hypot(wr, wi))
    if on_axis.any():
        k = int(np.flatnonzero(on_axis)[0])
        return None, ("Hamiltonian has imaginary-axis eigenvalues near "
                      f"{math.hypot(wr[k], wi[k]):.4g} (scaled)")
    stable = wr < 0.0
    if int(stable.sum()) != n:  # no dichotomy off the axis (rounding): the robust solver
        return _are_pencil(A, B, Q, R, S, tol)
    # reorder the Schur form: stable eigenvalues first (LAPACK dtrsen)
    T, U, _, _, _, _, _, info = lapack.dtrsen(stable.astype(np.int32), T, U, job="N",
                                              overwrite_t=1, overwrite_q=1)
    if info != 0:
        return _are_pencil(A, B, Q, R, S, tol)
    U11, U21 = U[:n, :n], U[n:, :n]
    lu11, piv11, info = lapack.dgetrf(U11)
    if info != 0:
        return _are_pencil(A, B, Q, R, S, tol)
    rc, _ = lapack.dgecon(lu11, float(np.abs(U11).sum(axis=0).max()))
    if not rc > 1e3 * _EPS:
        return _are_pencil(A, B, Q, R, S, tol)
    X, info = lapack.dgetrs(lu11, piv11, U21.T, trans=1)   # U11' X' = U21'
    X = X.T
    if dexp.any():
        X = np.ldexp(X, -dexp[:, None] - dexp[None, :])
    X = 0.5 * (X + X.T)
    F = -(RiBS[:, :n] @ X + RiBS[:, n:])                        # -R^-1 (B'X + S')
    if _eig_re_max(A + B @ F) >= 0:
        return None, "Riccati solution is not stabilizing"
    return X, ""


def _eig_re_max(M) -> float:
    """max Re of the eigenvalues of a real square matrix (LAPACK dgeev, no vectors)."""
    wr, _, _, _, info = lapack.dgeev(M, compute_vl=0, compute_vr=0, overwrite_a=1)
    return float(wr.max()) if info == 0 else float(np.linalg.eigvals(M).real.max())


def _are_pencil(A, B, Q, R, S, tol=AXIS_TOL):
    """:func:`_are` by the extended pencil and SciPy's solver (R may be singular)."""
    ax = _pencil_axis_eigs(A, B, Q, R, S, tol)
    if ax.size:
        return None, f"Hamiltonian has imaginary-axis eigenvalues near {abs(ax[0]):.4g} (scaled)"
    try:
        X = sl.solve_continuous_are(A, B, Q, R, s=S)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return None, f"Riccati solver failed: {exc}"
    X = 0.5 * (X + X.T)
    F = -np.linalg.solve(R, B.T @ X + S.T)
    if np.max(np.linalg.eigvals(A + B @ F).real) >= 0:
        return None, "Riccati solution is not stabilizing"
    return X, ""


def riccati_gamma_test(blocks, gamma: float, gamma_d: float | None = None,
                       tol: float | None = None) -> RiccatiTest:
    """Riccati existence test for a gamma-suboptimal controller (general D11).

    X solves the full-information Riccati equation with
    R_x = D1.'D1 - diag(gamma^2 I, 0), D1 = [D11, D12], and Y the dual one
    (Green & Limebeer 1995, Thm 8.3.2); a controller with
    ||F_l(G, K)||_inf < gamma exists iff gamma > gamma_d, both stabilizing
    solutions exist and are positive semidefinite, and rho(XY) < gamma^2.

    Parameters
    ----------
    blocks : tuple
        (A, B1, B2, C1, C2, D11, D12, D21, D22) of a (scaled) plant.
    gamma : float
    gamma_d : float, optional
        Precomputed D11 bound.
    tol : float, optional
        Imaginary-axis tolerance (default :func:`axis_tol` of A).

    Returns
    -------
    RiccatiTest
    """
    A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
    if gamma_d is None:
        gamma_d = d11_bound(D11, D12, D21)
    if tol is None:
        tol = axis_tol(A)
    return _gamma_test(_Prepared.of(blocks), gamma, gamma_d, tol)


class _Prepared(NamedTuple):
    """The gamma-independent data of both Riccati equations (:func:`riccati_gamma_test`)."""

    A: np.ndarray
    B: np.ndarray     # [B1, B2]
    Qx: np.ndarray    # C1' C1
    Sx: np.ndarray    # C1' D1
    Rx0: np.ndarray   # D1' D1
    C: np.ndarray     # [C1; C2]
    Qy: np.ndarray    # B1 B1'
    Sy: np.ndarray    # B1 Dd'
    Ry0: np.ndarray   # Dd Dd'
    m1: int
    p1: int

    @classmethod
    def of(cls, blocks):
        A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
        D1, Dd = np.hstack([D11, D12]), np.vstack([D11, D21])
        return cls(A, np.hstack([B1, B2]), C1.T @ C1, C1.T @ D1, D1.T @ D1,
                   np.vstack([C1, C2]), B1 @ B1.T, B1 @ Dd.T, Dd @ Dd.T, B1.shape[1],
                   C1.shape[0])


def _gamma_test(pr: _Prepared, gamma: float, gamma_d: float, tol: float) -> RiccatiTest:
    """:func:`riccati_gamma_test` on prepared data."""
    if gamma <= gamma_d * (1 + 1e-12):
        return RiccatiTest(gamma, False, f"gamma <= gamma_d = {gamma_d:.8g} (D11 condition)")
    g2 = gamma * gamma
    Rx = pr.Rx0.copy()
    Rx.flat[:pr.m1 * (Rx.shape[0] + 1):Rx.shape[0] + 1] -= g2   # - gamma^2 I (m1 x m1)
    X, why = _are(pr.A, pr.B, pr.Qx, Rx, pr.Sx, tol)
    if X is None:
        return RiccatiTest(gamma, False, "X: " + why)
    Ry = pr.Ry0.copy()
    Ry.flat[:pr.p1 * (Ry.shape[0] + 1):Ry.shape[0] + 1] -= g2   # - gamma^2 I (p1 x p1)
    Y, why = _are(pr.A.T, pr.C.T, pr.Qy, Ry, pr.Sy, tol)
    if Y is None:
        return RiccatiTest(gamma, False, "Y: " + why, X=X)
    for name, M in (("X", X), ("Y", Y)):
        ev, _, info = lapack.dsyevd(M, compute_v=0)
        if info != 0:
            ev = np.linalg.eigvalsh(M)
        if ev.min() < -PSD_TOL * max(1.0, np.abs(ev).max()):
            return RiccatiTest(gamma, False, f"{name} is not positive semidefinite", X=X, Y=Y)
    wr, wi, _, _, info = lapack.dgeev(X @ Y, compute_vl=0, compute_vr=0, overwrite_a=1)
    lam = np.hypot(wr, wi) if info == 0 else np.abs(np.linalg.eigvals(X @ Y))
    rho = float(lam.max()) / g2
    if rho >= 1.0:
        return RiccatiTest(gamma, False, f"coupling rho(XY)/gamma^2 = {rho:.6g} >= 1", rho, X, Y)
    return RiccatiTest(gamma, True, "", rho, X, Y)


def riccati_gamma_opt(blocks, rtol: float = 1e-4, max_iter: int = 200):
    """Bisection on :func:`riccati_gamma_test` to relative width ``rtol``.

    Returns
    -------
    (gamma_lo, gamma_hi, iterations, reason_lo) : (float, float, int, str)
        gamma_lo is infeasible (reason ``reason_lo``), gamma_hi feasible.
    """
    return _gamma_opt(blocks, rtol, max_iter)


def _gamma_opt(blocks, rtol, max_iter, gamma_d=None):
    """:func:`riccati_gamma_opt`, with the D11 bound ``gamma_d`` of ``blocks`` if known."""
    A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
    gd = d11_bound(D11, D12, D21) if gamma_d is None else gamma_d
    tol = axis_tol(A)
    pr = _Prepared.of(blocks)
    lo = gd
    reason = "gamma_d (D11 condition)"
    hi = max(2.0 * gd, 1.0)
    it = 0
    while not _gamma_test(pr, hi, gd, tol).feasible:
        lo, hi = hi, 2.0 * hi
        it += 1
        if it > 60:
            raise SynthesisError("Riccati gamma-iteration found no feasible level up to "
                                 f"{hi:.3g}", status="no feasible gamma")
    while hi - lo > rtol * hi and it < max_iter:
        mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
        t = _gamma_test(pr, mid, gd, tol)
        it += 1
        if t.feasible:
            hi = mid
        else:
            lo, reason = mid, t.reason
    return lo, hi, it, reason


def riccati_synthesis(plant: GeneralizedPlant, *, rtol: float = 1e-4, backoff=None,
                      scaling=None, gamma: float | None = None) -> Design:
    """Full-order H-infinity controller by Riccati gamma-iteration (regular plants).

    Parameters
    ----------
    plant : GeneralizedPlant
        Must satisfy A1-A4 (see :func:`check_assumptions`).
    rtol : float
        Relative width of the bisection on the optimal level (default 1e-4).
    backoff : sequence of float, optional
        Relative back-offs delta: controllers are computed (SLICOT SB10AD,
        job=4, Glover-Doyle formulas) at (1 + delta) gamma_hi and certified;
        default :data:`DEFAULT_BACKOFFS`.
    scaling : None, False or dict
        Keywords for :func:`~hinf_casadi.scaling.scale_plant` (None = its
        defaults; False = no scaling).
    gamma : float, optional
        Compute a sub-optimal controller at this level instead of searching.

    Returns
    -------
    Design
        ``method="riccati"``, ``gamma`` certified by ``hinf_norm``,
        ``gamma_claimed`` the level used by SB10AD, ``settings`` with the
        bisection bracket, the scaling and every candidate.

    Raises
    ------
    AssumptionError
        A1-A4 fail.
    SynthesisError
        No candidate gives a stable closed loop (``.status`` says why).
    """
    t0 = time.perf_counter()
    plant = as_plant(plant)
    rtol = v.in_range("rtol", rtol, 0.0, 0.5, lo_open=True)
    rep = require_regular(plant, "riccati")
    return _riccati(plant, rep, scaled(plant, scaling), rtol, backoff, gamma, t0)


def _riccati(plant, rep, scaled_plant, rtol, backoff, gamma, t0, *,
             report_is_of_scaled=False) -> Design:
    """:func:`riccati_synthesis` after its checks: ``rep`` the assumption report (A1-A4
    hold), ``scaled_plant`` the pair ``(scaled, scaling)`` to work on;
    ``report_is_of_scaled``: ``rep`` was computed on that scaled plant (its ``gamma_d``
    is the D11 bound of the bisection)."""
    gs, sc = scaled_plant
    blocks = gs.blocks()
    if gamma is None:
        lo, hi, it, reason = _gamma_opt(blocks, rtol, 200,
                                        rep.gamma_d if report_is_of_scaled else None)
        levels = [hi * (1 + d) for d in backoffs(backoff)]
    else:
        g = v.positive("gamma", gamma)
        t = riccati_gamma_test(blocks, g)
        if not t.feasible:
            raise SynthesisError(f"gamma = {g!r} is infeasible: {t.reason}", status=t.reason)
        lo, hi, it, reason = float("nan"), g, 0, ""
        levels = [g]
    cands = []
    for lev in levels:
        try:
            _, K0 = sb10ad(gs.system, plant.ncon, plant.nmeas, lev, job=4)
        except (ValueError, ArithmeticError) as exc:  # slycot reports SLICOT's INFO
            cands.append({"level": lev, "gamma": math.inf, "stable": False,
                          "status": f"SB10AD failed: {exc}"})
            continue
        c = candidate(plant, sc.controller_to_original(ct.ss(*K0)), lev, "ok")
        cands.append(c)
        if c["stable"] and c["gamma"] <= lev * (1 + 1e-6):
            break  # meets its claim: no need for a larger back-off
    best = best_candidate(cands)
    settings = {"rtol": rtol, "bisection": {"gamma_lo": lo, "gamma_hi": hi,
                                            "lo_reason": reason, "iterations": it},
                "scaling": scaling_info(sc), "assumptions": rep.as_dict(),
                "candidates": [{k: c[k] for k in ("level", "gamma", "stable", "status")}
                               for c in cands],
                "controller_formula": "SLICOT SB10AD job=4 (Glover-Doyle 1988)"}
    if best is None:
        raise SynthesisError("Riccati path: no candidate controller stabilizes the plant "
                             f"(candidates: {settings['candidates']})", status="unstable")
    return Design(controller=best["K"], gamma=best["gamma"], gamma_claimed=float(best["level"]),
                  peak_frequency_hz=best["omega"] / (2 * math.pi),
                  closed_loop_poles=best["poles"], stable=True, method="riccati",
                  order=best["K"].nstates, solver_status="SB10AD ok", iterations=it,
                  wall_time=time.perf_counter() - t0, seed=None, plant=plant,
                  settings=settings)
