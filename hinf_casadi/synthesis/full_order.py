"""Full-order H-infinity synthesis: Riccati (gamma-iteration) and LMI (SDP) paths.

Both paths minimize ||F_l(G, K)||_inf over full-order controllers u = K y'
for the generalized plants of eqs (15)-(18) (Fig. 4(b)); the paper solved
the same problem with MATLAB's LMI solver (Section 3.2).

Strategy (both paths)
---------------------
1. Check the standard assumptions on a well-scaled copy of the plant
   (:func:`check_assumptions`): A1 (A, B2) stabilizable and (C2, A)
   detectable; A2 D12 full column rank and D21 full row rank; A3/A4 no
   imaginary-axis zeros of P12 = (A, B2, C1, D12) and P21 = (A, B1, C2, D21).
2. Work on the scaled plant of :func:`~hinf_casadi.scaling.scale_plant` (the
   paper's plants have poles from 21 Hz to 42 kHz and a feed-through of 1e5).
3. Find the optimal level gamma_opt: bisection on the Riccati existence test
   (Riccati path), or minimize gamma subject to the Scherer LMIs (LMI path).
4. Compute controllers at slightly sub-optimal levels (1 + delta) gamma_opt
   for a few back-offs delta -- close to the optimum the Riccati solutions
   and LMI variables are ill-conditioned -- and **certify every candidate**
   with the independent :func:`hinf_casadi.norms.hinf_norm` of the closed
   loop on the *original* plant. The best certified candidate is returned;
   ``Design.gamma`` is its certified norm, ``Design.gamma_bound`` the level
   the solver claimed.

References
----------
K. Glover, J.C. Doyle, "State-space formulae for all stabilizing controllers
that satisfy an H-infinity norm bound and relations to risk sensitivity",
Systems & Control Letters 11 (1988) 167-172.
M. Green, D.J.N. Limebeer, *Linear Robust Control*, Prentice Hall 1995,
Ch. 8 (general D11: the Riccati equations with indefinite R used here).
C. Scherer, P. Gahinet, M. Chilali, "Multiobjective output-feedback control
via LMI optimization", IEEE TAC 42(7) (1997) 896-911 (change of variables).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import control as ct
import numpy as np
import scipy.linalg as sl

from .. import _validate as v
from ..design import Design
from ..exceptions import AssumptionError, ParameterError, SynthesisError
from ..norms import hinf_norm
from ..plant import GeneralizedPlant
from ..scaling import PlantScaling, scale_plant

__all__ = [
    "AssumptionReport",
    "check_assumptions",
    "riccati_synthesis",
    "lmi_synthesis",
    "full_order_synthesis",
    "riccati_gamma_test",
    "regularize",
    "DEFAULT_BACKOFFS",
]

#: relative back-offs delta tried above the optimal level, smallest first
DEFAULT_BACKOFFS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2)
#: an eigenvalue lam of a (scaled) Hamiltonian pencil counts as imaginary-axis
#: when |Re lam| <= AXIS_TOL * (1 + |lam|)
AXIS_TOL = 1e-7
#: zeros closer than this to s = 0 (scaled units) are reported as exactly 0
ZERO_SNAP = 1e-5
#: relative tolerance of the X >= 0, Y >= 0 tests (rounding leaves ~1e-9 negative)
PSD_TOL = 1e-6
#: relative rank / PBH tolerance on the scaled plant
RANK_TOL = 1e-9
#: a zero z (scaled units) is on the imaginary axis when |Re z| <= JW_TOL * (1 + |z|)
JW_TOL = 1e-6


# --------------------------------------------------------------------------- assumptions


@dataclass(frozen=True)
class AssumptionReport:
    """Result of the standard H-infinity assumption checks (A1-A4).

    Attributes
    ----------
    stabilizable : bool
        A1: (A, B2) stabilizable.
    detectable : bool
        A1: (C2, A) detectable.
    d12_full_column_rank : bool
        A2: rank D12 = ncon.
    d21_full_row_rank : bool
        A2: rank D21 = nmeas.
    p12_jw_zeros : tuple of complex
        A3: imaginary-axis zeros (rad/s, original time) of
        [[A - sI, B2], [C1, D12]] (loses column rank); empty when A2 fails.
    p21_jw_zeros : tuple of complex
        A4: imaginary-axis zeros (rad/s) of [[A - sI, B1], [C2, D21]] (loses
        row rank); empty when A2 fails.
    gamma_d : float
        Lower bound on gamma from the feed-through D11 alone
        (max(||U12_perp' D11||, ||D11 V21_perp||)); 0 when A2 fails.
    """

    stabilizable: bool
    detectable: bool
    d12_full_column_rank: bool
    d21_full_row_rank: bool
    p12_jw_zeros: tuple
    p21_jw_zeros: tuple
    gamma_d: float

    @property
    def a1(self) -> bool:
        """A1 holds (stabilizable and detectable)."""
        return self.stabilizable and self.detectable

    @property
    def a2(self) -> bool:
        """A2 holds (D12 full column rank, D21 full row rank)."""
        return self.d12_full_column_rank and self.d21_full_row_rank

    @property
    def regular(self) -> bool:
        """A1-A4 all hold: the Riccati path applies."""
        return self.a1 and self.a2 and not self.p12_jw_zeros and not self.p21_jw_zeros

    def failed(self) -> list[str]:
        """Human-readable list of the failed assumptions (empty when regular)."""
        out = []
        if not self.stabilizable:
            out.append("A1: (A, B2) is not stabilizable")
        if not self.detectable:
            out.append("A1: (C2, A) is not detectable")
        if not self.d12_full_column_rank:
            out.append("A2: D12 does not have full column rank")
        if not self.d21_full_row_rank:
            out.append("A2: D21 does not have full row rank")
        if self.p12_jw_zeros:
            out.append("A3: P12 = (A, B2, C1, D12) has imaginary-axis zeros at "
                       + _fmt_zeros(self.p12_jw_zeros) + " rad/s")
        if self.p21_jw_zeros:
            out.append("A4: P21 = (A, B1, C2, D21) has imaginary-axis zeros at "
                       + _fmt_zeros(self.p21_jw_zeros) + " rad/s")
        return out

    def as_dict(self) -> dict:
        """Plain dict (for ``Design.settings``)."""
        return {
            "stabilizable": self.stabilizable,
            "detectable": self.detectable,
            "d12_full_column_rank": self.d12_full_column_rank,
            "d21_full_row_rank": self.d21_full_row_rank,
            "p12_jw_zeros_rad_s": [complex(z) for z in self.p12_jw_zeros],
            "p21_jw_zeros_rad_s": [complex(z) for z in self.p21_jw_zeros],
            "gamma_d": self.gamma_d,
            "regular": self.regular,
        }


def _fmt_zeros(zs) -> str:
    return ", ".join(f"{complex(z).real:.3g}{complex(z).imag:+.3g}j" for z in zs)


def _rank(M, tol=RANK_TOL) -> int:
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > tol * max(s[0], np.finfo(float).tiny)))


def _pbh_uncontrollable(A, B, lams, tol=RANK_TOL):
    """Eigenvalues in ``lams`` at which [A - lam I, B] loses row rank."""
    n = A.shape[0]
    scale = max(np.linalg.norm(np.hstack([A, B]), 2), 1.0)
    out = []
    for lam in lams:
        M = np.hstack([A - lam * np.eye(n), B]) if B.size else A - lam * np.eye(n)
        s = np.linalg.svd(M, compute_uv=False)
        if s[-1] <= 10 * tol * scale:
            out.append(lam)
    return out


def _complement(M, side):
    """Orthonormal basis of the left ('left') or right ('right') null space of M."""
    if M.size == 0:
        k = M.shape[0] if side == "left" else M.shape[1]
        return np.eye(k)
    U, s, Vt = np.linalg.svd(M)
    r = int(np.sum(s > RANK_TOL * max(s[0], np.finfo(float).tiny)))
    return U[:, r:] if side == "left" else Vt[r:].T


def _gamma_d(D11, D12, D21) -> float:
    Up = _complement(D12, "left")
    Vp = _complement(D21, "right")
    a = np.linalg.norm(Up.T @ D11, 2) if Up.size and D11.size else 0.0
    b = np.linalg.norm(D11 @ Vp, 2) if Vp.size and D11.size else 0.0
    return float(max(a, b))


def _jw_zeros_p12(A, B2, C1, D12):
    """Imaginary-axis zeros of the tall pencil [[A - sI, B2], [C1, D12]] (D12 full col. rank).

    Column rank is lost at s iff s is an unobservable mode of
    (U_perp' C1, A - B2 D12^+ C1).
    """
    Dp = np.linalg.pinv(D12)
    At = A - B2 @ Dp @ C1
    Ct = _complement(D12, "left").T @ C1
    lams = np.linalg.eigvals(At)
    # a multiple zero at s = 0 (the Controller 1 plant) splits by ~sqrt(eps): snap it
    lams = np.where(np.abs(lams) <= ZERO_SNAP, 0.0, lams)
    cand = [lam for lam in lams if abs(lam.real) <= JW_TOL * (1 + abs(lam))]
    if Ct.size == 0:
        return cand
    return _pbh_uncontrollable(At.T, Ct.T, cand)


def _jw_zeros_p21(A, B1, C2, D21):
    """Imaginary-axis zeros of [[A - sI, B1], [C2, D21]] (D21 full row rank), by duality."""
    return _jw_zeros_p12(A.T, C2.T, B1.T, D21.T)


def check_assumptions(plant: GeneralizedPlant) -> AssumptionReport:
    """Check the standard H-infinity assumptions A1-A4 on a generalized plant.

    The checks run on the scaled copy of :func:`~hinf_casadi.scaling.scale_plant`
    (relative tolerances ``RANK_TOL``, ``JW_TOL``); zero locations are reported
    in rad/s of the original plant.

    Parameters
    ----------
    plant : GeneralizedPlant
        Plant of eqs (15)-(18) or any user plant.

    Returns
    -------
    AssumptionReport
        Never raises on a failed assumption; see :func:`require_regular`.

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> act, vs = hc.ProofMassActuator.paper(), hc.VirtualStructure.paper()
    >>> rep = hc.check_assumptions(hc.generalized_plant(act, vs))  # Controller 1
    >>> rep.regular, len(rep.p21_jw_zeros)
    (False, 2)
    """
    if not isinstance(plant, GeneralizedPlant):
        raise TypeError(f"plant must be a GeneralizedPlant, got {type(plant).__name__}")
    gs, sc = scale_plant(plant)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = gs.blocks()
    n = A.shape[0]
    lams = np.linalg.eigvals(A) if n else np.array([])
    bad = [lam for lam in lams if lam.real >= -JW_TOL * (1 + abs(lam))]
    stabilizable = not _pbh_uncontrollable(A, B2, bad)
    detectable = not _pbh_uncontrollable(A.T, C2.T, bad)
    r12 = D12.shape[0] >= D12.shape[1] and _rank(D12) == D12.shape[1]
    r21 = D21.shape[1] >= D21.shape[0] and _rank(D21) == D21.shape[0]
    z12: tuple = ()
    z21: tuple = ()
    gd = 0.0
    if r12 and r21:
        w0 = sc.time_scale
        z12 = tuple(sorted((complex(z) * w0 for z in _jw_zeros_p12(A, B2, C1, D12)),
                           key=lambda z: (abs(z), z.imag)))
        z21 = tuple(sorted((complex(z) * w0 for z in _jw_zeros_p21(A, B1, C2, D21)),
                           key=lambda z: (abs(z), z.imag)))
        gd = _gamma_d(D11, D12, D21)
    return AssumptionReport(stabilizable, detectable, bool(r12), bool(r21), z12, z21, gd)


def require_regular(plant: GeneralizedPlant, need: str = "riccati") -> AssumptionReport:
    """Raise :class:`AssumptionError` naming the failed assumption(s).

    Parameters
    ----------
    plant : GeneralizedPlant
    need : {"riccati", "lmi"}
        ``"riccati"`` needs A1-A4; ``"lmi"`` needs only A1.

    Returns
    -------
    AssumptionReport
    """
    rep = check_assumptions(plant)
    failed = rep.failed()
    if need == "lmi":
        failed = [f for f in failed if f.startswith("A1")]
    if failed:
        hint = ""
        if need == "riccati" and rep.a1:
            hint = " (method='lmi' or 'auto' handles A2-A4 failures)"
        raise AssumptionError(
            f"plant {plant.name!r} fails the H-infinity assumption(s) required by the "
            f"{need} path: " + "; ".join(failed) + hint
        )
    return rep


# --------------------------------------------------------------------------- helpers


def _as_plant(plant, nmeas=None, ncon=None) -> GeneralizedPlant:
    if isinstance(plant, GeneralizedPlant):
        if nmeas is not None and int(nmeas) != plant.nmeas:
            raise ParameterError(f"nmeas = {nmeas!r} contradicts plant.nmeas = {plant.nmeas}")
        if ncon is not None and int(ncon) != plant.ncon:
            raise ParameterError(f"ncon = {ncon!r} contradicts plant.ncon = {plant.ncon}")
        return plant
    if isinstance(plant, ct.StateSpace):
        if nmeas is None or ncon is None:
            raise ParameterError(
                "a plain StateSpace plant needs nmeas and ncon (got "
                f"nmeas = {nmeas!r}, ncon = {ncon!r}); allowed: integers >= 1"
            )
        return GeneralizedPlant(plant, nmeas, ncon, name=plant.name or "plant")
    raise TypeError(f"plant must be a GeneralizedPlant, got {type(plant).__name__}")


def _scaled(plant, scaling):
    """Scaled copy of the plant; ``scaling`` is None (defaults) or kwargs of scale_plant."""
    if scaling is None:
        scaling = {}
    if scaling is False:
        scaling = {"time_scale": 1.0, "u_scale": 1.0, "y_scale": 1.0, "balance": False}
    if not isinstance(scaling, dict):
        raise ParameterError(
            f"scaling = {scaling!r}; allowed: None, False or a dict of scale_plant keywords"
        )
    unknown = set(scaling) - {"time_scale", "u_scale", "y_scale", "balance"}
    if unknown:
        raise ParameterError(f"unknown scaling option(s) {sorted(unknown)}; allowed: "
                             "time_scale, u_scale, y_scale, balance")
    return scale_plant(plant, **scaling)


def _scaling_info(sc: PlantScaling) -> dict:
    return {"time_scale": float(sc.time_scale), "u_scale": sc.u_scale.tolist(),
            "y_scale": sc.y_scale.tolist()}


def _certify(plant: GeneralizedPlant, K: ct.StateSpace):
    """Independent certificate: (gamma, omega_peak, closed-loop poles, stable)."""
    cl = plant.closed_loop(K)
    poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float)) if cl.nstates else np.array([])
    gamma, wpk = hinf_norm(cl)
    stable = bool(math.isfinite(gamma))
    return float(gamma), float(wpk), poles, stable


def _backoffs(backoff) -> tuple:
    if backoff is None:
        return DEFAULT_BACKOFFS
    vals = tuple(np.atleast_1d(np.asarray(backoff, dtype=float)).tolist())
    for b in vals:
        v.in_range("backoff", b, 0.0, 1.0, lo_open=True)
    return tuple(sorted(vals))


def _select(candidates, rtol):
    """Best certified candidate; stop early once one meets its claim within rtol."""
    good = [c for c in candidates if c["stable"]]
    if not good:
        return None
    return min(good, key=lambda c: c["gamma"])


def _shift_d22(K0: ct.StateSpace | tuple, D22):
    """Controller for the plant with D22 from K0 designed for D22 = 0 (u = K y convention).

    With y~ = y - D22 u and u = K0 y~:  K = K0 (I + D22 K0)^-1.
    """
    Ak, Bk, Ck, Dk = K0
    m2 = Ck.shape[0]
    Z = np.linalg.inv(np.eye(m2) + Dk @ D22)
    A = Ak - Bk @ D22 @ Z @ Ck
    B = Bk @ (np.eye(D22.shape[0]) - D22 @ Z @ Dk)
    return A, B, Z @ Ck, Z @ Dk


# --------------------------------------------------------------------------- Riccati path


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


def _pencil_axis_eigs(A, B, Q, R, S):
    """Eigenvalues of the extended Hamiltonian pencil that lie on the imaginary axis."""
    n, m = B.shape
    H = np.block([[A, np.zeros((n, n)), B], [-Q, -A.T, -S], [S.T, B.T, R]])
    E = np.zeros_like(H)
    E[: 2 * n, : 2 * n] = np.eye(2 * n)
    lam = sl.eigvals(H, E)
    lam = lam[np.isfinite(lam)]
    return lam[np.abs(lam.real) <= AXIS_TOL * (1 + np.abs(lam))]


def _are(A, B, Q, R, S):
    """Stabilizing solution of A'X + XA + Q - (XB + S) R^-1 (B'X + S') = 0, or a reason."""
    ax = _pencil_axis_eigs(A, B, Q, R, S)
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


def riccati_gamma_test(blocks, gamma: float, gamma_d: float | None = None) -> RiccatiTest:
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

    Returns
    -------
    RiccatiTest
    """
    A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
    m1, p1 = B1.shape[1], C1.shape[0]
    if gamma_d is None:
        gamma_d = _gamma_d(D11, D12, D21)
    if gamma <= gamma_d * (1 + 1e-12):
        return RiccatiTest(gamma, False, f"gamma <= gamma_d = {gamma_d:.8g} (D11 condition)")
    B = np.hstack([B1, B2])
    D1 = np.hstack([D11, D12])
    Rx = D1.T @ D1
    Rx[:m1, :m1] -= gamma**2 * np.eye(m1)
    X, why = _are(A, B, C1.T @ C1, Rx, C1.T @ D1)
    if X is None:
        return RiccatiTest(gamma, False, "X: " + why)
    C = np.vstack([C1, C2])
    Dd = np.vstack([D11, D21])
    Ry = Dd @ Dd.T
    Ry[:p1, :p1] -= gamma**2 * np.eye(p1)
    Y, why = _are(A.T, C.T, B1 @ B1.T, Ry, B1 @ Dd.T)
    if Y is None:
        return RiccatiTest(gamma, False, "Y: " + why, X=X)
    for name, M in (("X", X), ("Y", Y)):
        ev = np.linalg.eigvalsh(M)
        if ev.min() < -PSD_TOL * max(1.0, np.abs(ev).max()):
            return RiccatiTest(gamma, False, f"{name} is not positive semidefinite", X=X, Y=Y)
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y)))) / gamma**2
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
    A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
    gd = _gamma_d(D11, D12, D21)
    lo = gd
    reason = "gamma_d (D11 condition)"
    hi = max(2.0 * gd, 1.0)
    it = 0
    while not riccati_gamma_test(blocks, hi, gd).feasible:
        lo, hi = hi, 2.0 * hi
        it += 1
        if it > 60:
            raise SynthesisError("Riccati gamma-iteration found no feasible level up to "
                                 f"{hi:.3g}", status="no feasible gamma")
    while hi - lo > rtol * hi and it < max_iter:
        mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
        t = riccati_gamma_test(blocks, mid, gd)
        it += 1
        if t.feasible:
            hi = mid
        else:
            lo, reason = mid, t.reason
    return lo, hi, it, reason


def _sb10ad(blocks, sys_scaled, ncon, nmeas, gamma):
    """Central controller at level gamma by SLICOT SB10AD (job=4, no gamma search)."""
    from slycot import sb10ad

    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys_scaled.A, sys_scaled.B,
                                                        sys_scaled.C, sys_scaled.D))
    n, m = B.shape
    p = C.shape[0]
    out = sb10ad(n, m, p, ncon, nmeas, gamma, A, B, C, D, job=4)
    return tuple(np.asarray(M, dtype=float) for M in out[1:5])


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
        ``gamma_bound`` the level used by SB10AD, ``settings`` with the
        bisection bracket, the scaling and every candidate.

    Raises
    ------
    AssumptionError
        A1-A4 fail.
    SynthesisError
        No candidate gives a stable closed loop (``.status`` says why).
    """
    t0 = time.perf_counter()
    plant = _as_plant(plant)
    rtol = v.in_range("rtol", rtol, 0.0, 0.5, lo_open=True)
    rep = require_regular(plant, "riccati")
    gs, sc = _scaled(plant, scaling)
    blocks = gs.blocks()
    if gamma is None:
        lo, hi, it, reason = riccati_gamma_opt(blocks, rtol)
        levels = [hi * (1 + d) for d in _backoffs(backoff)]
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
            K0 = _sb10ad(blocks, gs.system, plant.ncon, plant.nmeas, lev)
        except Exception as exc:  # slycot raises ValueError/ArithmeticError with SLICOT info
            cands.append({"level": lev, "gamma": math.inf, "stable": False,
                          "status": f"SB10AD failed: {exc}"})
            continue
        K = sc.controller_to_original(ct.ss(*K0))
        g_c, wpk, poles, stable = _certify(plant, K)
        cands.append({"level": lev, "gamma": g_c, "stable": stable, "status": "ok",
                      "K": K, "omega": wpk, "poles": poles})
        if stable and g_c <= lev * (1 + 1e-6):
            break  # meets its claim: no need for a larger back-off
    best = _select(cands, rtol)
    settings = {"rtol": rtol, "bisection": {"gamma_lo": lo, "gamma_hi": hi,
                                            "lo_reason": reason, "iterations": it},
                "scaling": _scaling_info(sc), "assumptions": rep.as_dict(),
                "candidates": [{k: c[k] for k in ("level", "gamma", "stable", "status")}
                               for c in cands],
                "controller_formula": "SLICOT SB10AD job=4 (Glover-Doyle 1988)"}
    if best is None:
        raise SynthesisError("Riccati path: no candidate controller stabilizes the plant "
                             f"(candidates: {settings['candidates']})", status="unstable")
    return Design(controller=best["K"], gamma=best["gamma"], gamma_bound=float(best["level"]),
                  peak_frequency_hz=best["omega"] / (2 * math.pi),
                  closed_loop_poles=best["poles"], stable=True, method="riccati",
                  order=best["K"].nstates, solver_status="SB10AD ok", iterations=it,
                  wall_time=time.perf_counter() - t0, seed=None, plant=plant,
                  settings=settings)


# --------------------------------------------------------------------------- LMI path


def _lmi_problem(blocks, gamma_fixed=None, margin=1e-9, kappa=None):
    """cvxpy problem of the Scherer change of variables (D22 = 0 assumed).

    Variables X, Y (symmetric), Ah, Bh, Ch, Dh and g. Bounded-real LMI::

        [[sym(A Y + B2 Ch), *, *, *],
         [Ah + (A + B2 Dh C2)', sym(X A + Bh C2), *, *],
         [(B1 + B2 Dh D21)', (X B1 + Bh D21)', -g I, *],
         [C1 Y + D12 Ch, C1 + D12 Dh C2, D11 + D12 Dh D21, -g I]] < 0,
        [[Y, t I], [t I, X]] >= 0.

    ``gamma_fixed=None``: minimize g with t = 1. Otherwise g is fixed and t is
    maximized subject to X, Y <= kappa I: the most interior solution, which
    keeps the controller reconstruction (I - X Y invertible) well conditioned.
    """
    import cvxpy as cp

    A, B1, B2, C1, C2, D11, D12, D21, _ = blocks
    n, m1, m2 = A.shape[0], B1.shape[1], B2.shape[1]
    p1, p2 = C1.shape[0], C2.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((n, n), symmetric=True)
    Ah = cp.Variable((n, n))
    Bh = cp.Variable((n, p2))
    Ch = cp.Variable((m2, n))
    Dh = cp.Variable((m2, p2))
    g = cp.Variable(nonneg=True) if gamma_fixed is None else float(gamma_fixed)
    t = 1.0 if gamma_fixed is None else cp.Variable()
    a11 = A @ Y + B2 @ Ch
    a22 = X @ A + Bh @ C2
    a21 = Ah + (A + B2 @ Dh @ C2).T
    b1 = B1 + B2 @ Dh @ D21
    b2 = X @ B1 + Bh @ D21
    c1 = C1 @ Y + D12 @ Ch
    c2 = C1 + D12 @ Dh @ C2
    d = D11 + D12 @ Dh @ D21
    M = cp.bmat([
        [a11 + a11.T, a21.T, b1, c1.T],
        [a21, a22 + a22.T, b2, c2.T],
        [b1.T, b2.T, -g * np.eye(m1), d.T],
        [c1, c2, d, -g * np.eye(p1)],
    ])
    M = 0.5 * (M + M.T)
    P = cp.bmat([[Y, t * np.eye(n)], [t * np.eye(n), X]])
    P = 0.5 * (P + P.T)
    cons = [M << -margin * np.eye(M.shape[0])]
    if gamma_fixed is None:
        cons.append(P >> margin * np.eye(2 * n))
        obj = cp.Minimize(g)
    else:
        cons += [P >> 0, X << kappa * np.eye(n), Y << kappa * np.eye(n)]
        obj = cp.Maximize(t)
    return cp.Problem(obj, cons), dict(X=X, Y=Y, Ah=Ah, Bh=Bh, Ch=Ch, Dh=Dh, g=g, t=t)


def _lmi_reconstruct(blocks, var):
    """Controller matrices (for D22 = 0) from the LMI variables (Scherer et al. 1997).

    With U V' = I - X Y (balanced SVD split)::

        Dk = Dh,  Ck = (Ch - Dk C2 Y) V'^-1,  Bk = U^-1 (Bh - X B2 Dk),
        Ak = U^-1 (Ah - U Bk C2 Y - X B2 Ck V' - X (A + B2 Dk C2) Y) V'^-1.
    """
    A, B1, B2, C1, C2, D11, D12, D21, _ = blocks
    X, Y = var["X"].value, var["Y"].value
    Ah, Bh, Ch, Dh = (var[k].value for k in ("Ah", "Bh", "Ch", "Dh"))
    X, Y = 0.5 * (X + X.T), 0.5 * (Y + Y.T)
    P, s, Qt = np.linalg.svd(np.eye(A.shape[0]) - X @ Y)
    U = P * np.sqrt(s)
    V = Qt.T * np.sqrt(s)
    Dk = Dh
    Ck = np.linalg.solve(V, (Ch - Dk @ C2 @ Y).T).T
    Bk = np.linalg.solve(U, Bh - X @ B2 @ Dk)
    rhs = Ah - U @ Bk @ C2 @ Y - X @ B2 @ Ck @ V.T - X @ (A + B2 @ Dk @ C2) @ Y
    Ak = np.linalg.solve(V, np.linalg.solve(U, rhs).T).T
    return Ak, Bk, Ck, Dk


def _solve(prob, solver, solver_opts):
    """Solve; return the solver status string (cvxpy's own accuracy warning is recorded
    in the status instead, since every controller is certified independently)."""
    import warnings

    import cvxpy as cp

    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            prob.solve(solver=solver, **solver_opts)
    except cp.error.SolverError as exc:
        return f"solver error: {str(exc).splitlines()[0]}"
    return str(prob.status)


def _gramian_balance(blocks):
    """Balanced realization (equal diagonal Gramians) of a stable plant, else unchanged."""
    A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
    if A.size == 0 or np.max(np.linalg.eigvals(A).real) >= 0:
        return blocks, False
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    try:
        Wc = sl.solve_continuous_lyapunov(A, -B @ B.T)
        Wo = sl.solve_continuous_lyapunov(A.T, -C.T @ C)
        Lc = np.linalg.cholesky(0.5 * (Wc + Wc.T))
        Lo = np.linalg.cholesky(0.5 * (Wo + Wo.T))
    except np.linalg.LinAlgError:
        return blocks, False
    U, hsv, Vt = np.linalg.svd(Lo.T @ Lc)
    if hsv[-1] <= 1e-13 * hsv[0]:
        return blocks, False
    T = Lc @ Vt.T / np.sqrt(hsv)
    Ti = (U / np.sqrt(hsv)).T @ Lo.T
    return (Ti @ A @ T, Ti @ B1, Ti @ B2, C1 @ T, C2 @ T, D11, D12, D21, D22), True


def _gamma_ref(blocks) -> float:
    """Rough level for normalizing the SDP: gamma_d, else ||P11||_inf, else 1."""
    A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
    ref = _gamma_d(D11, D12, D21) if (_rank(D12) == D12.shape[1]
                                       and _rank(D21) == D21.shape[0]) else 0.0
    if ref > 0:
        return ref
    try:
        g, _ = hinf_norm(ct.ss(A, B1, C1, D11))
    except Exception:  # noqa: BLE001 - any failure just means "no estimate"
        g = math.inf
    return g if math.isfinite(g) and g > 0 else 1.0


def lmi_synthesis(plant: GeneralizedPlant, *, rtol: float = 1e-4, backoff=None,
                  scaling=None, solver: str = "CLARABEL", solver_opts: dict | None = None,
                  margin: float = 1e-9, kappa_factor: float = 10.0,
                  gamma: float | None = None) -> Design:
    """Full-order H-infinity controller from the Scherer LMIs, solved as an SDP.

    Works for singular plants (A2-A4 may fail; only A1 is needed), e.g. the
    paper's Controller 1 plant whose w -> y' channel has a double zero at
    s = 0 -- the paper itself used an LMI solver (Section 3.2). The SDP's
    optimum is the infimum of ||F_l(G, K)||_inf over all full-order
    controllers, so it brackets gamma_opt from below up to the solver's
    tolerance; the returned controller's certified norm brackets it from above.

    Conditioning (the LMI variables of the raw plant span ~17 decades and
    Clarabel fails on it): the plant is (1) scaled by
    :func:`~hinf_casadi.scaling.scale_plant`, (2) loop-shifted to D22 = 0,
    (3) normalized by w = sqrt(g_ref) w~, z~ = z / sqrt(g_ref) (the SDP's gamma
    is then O(1); the norm scales exactly by 1/g_ref) and (4) put in balanced
    coordinates (equal diagonal Gramians) when A is stable.

    Parameters
    ----------
    plant : GeneralizedPlant
    rtol : float
        A candidate whose certified gamma is within ``rtol`` of its level
        stops the back-off loop.
    backoff : sequence of float, optional
        Relative back-offs delta; the second SDP fixes gamma = (1 + delta)
        gamma_lmi and maximizes t in [[Y, tI], [tI, X]] >= 0 with X, Y <=
        kappa I. Default :data:`DEFAULT_BACKOFFS`.
    scaling : None, False or dict
        As :func:`riccati_synthesis`.
    solver : str
        cvxpy solver (default Clarabel, an interior-point conic solver).
    solver_opts : dict, optional
        Passed to ``Problem.solve``.
    margin : float
        Strictness margin of the LMIs (normalized units).
    kappa_factor : float
        kappa = kappa_factor * max eigenvalue of X, Y at the gamma minimum.
    gamma : float, optional
        Skip the minimization and design at this level (original units).

    Returns
    -------
    Design
        ``method="lmi"``; ``gamma_bound`` the level of the chosen candidate;
        ``settings["gamma_lmi"]`` the SDP optimum, solver statuses and all
        candidates.

    Raises
    ------
    AssumptionError
        A1 fails.
    SynthesisError
        The SDP fails (``.status`` is the solver's status) or no candidate
        stabilizes.
    """
    t0 = time.perf_counter()
    plant = _as_plant(plant)
    rtol = v.in_range("rtol", rtol, 0.0, 0.5, lo_open=True)
    margin = v.in_range("margin", margin, 0.0, 1.0)
    kappa_factor = v.in_range("kappa_factor", kappa_factor, 1.0, math.inf)
    rep = require_regular(plant, "lmi")
    gs, sc = _scaled(plant, scaling)
    blocks = gs.blocks()
    D22 = blocks[8]
    opts = dict(solver_opts or {})
    gref = _gamma_ref(blocks)
    r = 1.0 / math.sqrt(gref)
    A, B1, B2, C1, C2, D11, D12, D21, _ = blocks
    nb = (A, B1 * r, B2, C1 * r, C2, D11 * r * r, D12 * r, D21 * r, np.zeros_like(D22))
    nb, balanced = _gramian_balance(nb)
    n = A.shape[0]
    statuses = []
    kappa = None
    if gamma is None:
        prob, var = _lmi_problem(nb, None, margin)
        st = _solve(prob, solver, opts)
        statuses.append(("min gamma", st))
        if st not in ("optimal", "optimal_inaccurate") or var["g"].value is None:
            raise SynthesisError(f"LMI path: gamma minimization failed with status {st!r}",
                                 status=st)
        g_lmi = float(var["g"].value) * gref
        eig_max = max(np.linalg.eigvalsh(var["X"].value).max(),
                      np.linalg.eigvalsh(var["Y"].value).max()) if n else 1.0
        kappa = kappa_factor * max(eig_max, 1.0)
        levels = [g_lmi * (1 + d) for d in _backoffs(backoff)]
    else:
        g_lmi = float("nan")
        levels = [v.positive("gamma", gamma)]
        kappa = kappa_factor * 1e6
    cands = []
    for lev in levels:
        prob, var = _lmi_problem(nb, lev / gref, margin, kappa)
        st = _solve(prob, solver, opts)
        statuses.append((f"gamma={lev:.10g}", st))
        if st not in ("optimal", "optimal_inaccurate") or var["X"].value is None:
            cands.append({"level": lev, "gamma": math.inf, "stable": False,
                          "status": f"SDP {st}"})
            continue
        K0 = _shift_d22(_lmi_reconstruct(nb, var), D22)
        K = sc.controller_to_original(ct.ss(*K0))
        g_c, wpk, poles, stable = _certify(plant, K)
        cands.append({"level": lev, "gamma": g_c, "stable": stable, "status": st,
                      "K": K, "omega": wpk, "poles": poles,
                      "t": float(var["t"].value) if n else 1.0})
        if stable and g_c <= lev * (1 + rtol):
            break
    best = _select(cands, rtol)
    settings = {"rtol": rtol, "gamma_lmi": g_lmi, "solver": solver, "solver_opts": opts,
                "margin": margin, "kappa": kappa, "gamma_ref": gref, "balanced": balanced,
                "scaling": _scaling_info(sc), "assumptions": rep.as_dict(),
                "statuses": statuses,
                "candidates": [{k: c.get(k) for k in ("level", "gamma", "stable", "status", "t")}
                               for c in cands],
                "formulation": "Scherer-Gahinet-Chilali 1997 change of variables"}
    if best is None:
        raise SynthesisError("LMI path: no candidate controller stabilizes the plant "
                             f"(candidates: {settings['candidates']})",
                             status=statuses[-1][1])
    return Design(controller=best["K"], gamma=best["gamma"], gamma_bound=float(best["level"]),
                  peak_frequency_hz=best["omega"] / (2 * math.pi),
                  closed_loop_poles=best["poles"], stable=True, method="lmi",
                  order=best["K"].nstates, solver_status=f"{solver}: {best['status']}",
                  iterations=len(statuses), wall_time=time.perf_counter() - t0, seed=None,
                  plant=plant, settings=settings)


# --------------------------------------------------------------------------- dispatcher


def full_order_synthesis(plant, method: str = "auto", seed: int | None = 0, **options) -> Design:
    """Full-order H-infinity synthesis (order = number of plant states).

    Parameters
    ----------
    plant : GeneralizedPlant or control.StateSpace
        A plain StateSpace needs ``nmeas`` and ``ncon`` in ``options``.
    method : {"auto", "riccati", "lmi"}
        ``"auto"``: Riccati when A1-A4 hold (the plant is regular), else LMI;
        ``Design.settings["auto"]`` records the choice and why.
    seed : int or None
        Unused (deterministic); accepted for a uniform signature.
    **options
        Passed to :func:`riccati_synthesis` or :func:`lmi_synthesis`.

    Returns
    -------
    Design

    Raises
    ------
    ParameterError
        Unknown method or options, bad partition.
    AssumptionError
        A required assumption fails.
    SynthesisError
        The solver fails or no stabilizing controller is found.
    """
    t0 = time.perf_counter()
    nmeas = options.pop("nmeas", None)
    ncon = options.pop("ncon", None)
    plant = _as_plant(plant, nmeas, ncon)
    allowed = {"riccati": {"rtol", "backoff", "scaling", "gamma"},
               "lmi": {"rtol", "backoff", "scaling", "gamma", "solver", "solver_opts",
                       "margin", "kappa_factor"}}
    if method not in ("auto", "riccati", "lmi"):
        raise ParameterError(f"method = {method!r}; allowed: 'auto', 'riccati', 'lmi'")
    auto_note = None
    if method == "auto":
        rep = check_assumptions(plant)
        if not rep.a1:
            require_regular(plant, "lmi")  # raises naming A1
        method = "riccati" if rep.regular else "lmi"
        auto_note = {"chosen": method, "reason": "plant is regular (A1-A4 hold)"
                     if rep.regular else "; ".join(rep.failed())}
        if method == "riccati":
            options = {k: val for k, val in options.items() if k in allowed["riccati"]}
    unknown = set(options) - allowed[method]
    if unknown:
        raise ParameterError(f"unknown option(s) {sorted(unknown)} for method {method!r}; "
                             f"allowed: {sorted(allowed[method])}")
    fn = riccati_synthesis if method == "riccati" else lmi_synthesis
    d = fn(plant, **options)
    if auto_note is None:
        return d
    settings = dict(d.settings)
    settings["auto"] = auto_note
    return Design(controller=d.controller, gamma=d.gamma, gamma_bound=d.gamma_bound,
                  peak_frequency_hz=d.peak_frequency_hz, closed_loop_poles=d.closed_loop_poles,
                  stable=d.stable, method=d.method, order=d.order,
                  solver_status=d.solver_status, iterations=d.iterations,
                  wall_time=time.perf_counter() - t0,
                  seed=None, plant=d.plant, settings=settings)


# --------------------------------------------------------------------------- regularization


def regularize(plant: GeneralizedPlant, eps: float) -> GeneralizedPlant:
    """Regular approximation of a singular plant by small extra channels.

    Adds a sensor-noise input v (y += eps v, one per measurement) when P21
    fails A2/A4, and a control penalty output e = eps u when P12 fails A2/A3
    (this removes every P12 zero that is not an unobservable mode of (C1, A)).
    As eps -> 0 the optimal gamma of the regularized plant decreases to that of
    the singular one (the extra channels only add to the closed loop), which
    :func:`lmi_synthesis` computes directly.

    Parameters
    ----------
    plant : GeneralizedPlant
    eps : float
        > 0, in the units of the measurement (and of the control) signal.

    Returns
    -------
    GeneralizedPlant
        Same states, control inputs and measurements; extra exogenous inputs
        ``v_i`` and/or performance outputs ``e_i``; ``meta['regularized']``
        holds eps.
    """
    eps = v.positive("eps", eps)
    rep = check_assumptions(plant)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = plant.blocks()
    n, m2, p2 = A.shape[0], B2.shape[1], C2.shape[0]
    sysl = plant.system
    inl = list(sysl.input_labels)
    outl = list(sysl.output_labels)
    m1, p1 = B1.shape[1], C1.shape[0]
    ex_in = []
    ex_out = []
    if not rep.d21_full_row_rank or rep.p21_jw_zeros:
        B1 = np.hstack([B1, np.zeros((n, p2))])
        D11 = np.hstack([D11, np.zeros((p1, p2))])
        D21 = np.hstack([D21, eps * np.eye(p2)])
        ex_in = [f"v_{i}" for i in range(p2)]
    if not rep.d12_full_column_rank or rep.p12_jw_zeros:
        C1 = np.vstack([C1, np.zeros((m2, n))])
        D11 = np.vstack([D11, np.zeros((m2, D11.shape[1]))])
        D12 = np.vstack([D12, eps * np.eye(m2)])
        ex_out = [f"e_{i}" for i in range(m2)]
    if not ex_in and not ex_out:
        return plant
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D = np.block([[D11, D12], [D21, D22]])
    sysr = ct.ss(A, B, C, D, inputs=inl[:m1] + ex_in + inl[m1:],
                 outputs=outl[:p1] + ex_out + outl[p1:], states=list(sysl.state_labels),
                 name=f"{sysl.name}_reg")
    meta = dict(plant.meta)
    meta["regularized"] = eps
    return GeneralizedPlant(sysr, plant.nmeas, plant.ncon, plant.actuator, plant.vs,
                            plant.uncertainty, plant.Q, plant.R, f"{plant.name}_eps", meta)
