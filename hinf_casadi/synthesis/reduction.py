"""Controller-order reduction by balanced truncation (stable/unstable split).

The full-order H-infinity controllers of eqs (15)-(18) have the plant's
order (8 for the paper's Controller 2 plant) and poles up to the virtual
structure's 42 kHz; a DSP runs a 2nd- or 4th-order filter. Balanced
truncation is the classical way down, and the baseline every direct
fixed-order design is compared with (``benchmarks/full_vs_reduced.py``).

Procedure (:func:`balanced_truncation_report`)
-----------------------------------------------
1. Map the controller to the well-scaled coordinates of the plant it was
   designed for, K~ = S_u^-1 K(w0 s~) S_y (:class:`~hinf_casadi.PlantScaling`,
   :func:`~hinf_casadi.scale_plant`): the raw controller's poles and gains span
   many decades, the scaled one's do not. Hankel singular values are
   invariant under the time scaling, so only the numerics change (and, for a
   MIMO controller, the relative weight of its channels).
2. Split K~ = K~_s + K~_u into a stable part (poles with
   Re p < -tol |p|) and the rest (unstable and imaginary-axis poles): ordered
   real Schur form plus one Sylvester equation that decouples the two blocks.
3. Keep K~_u unchanged and truncate K~_s by the square-root method: Gramian
   factors L_c L_c' = P, L_o L_o' = Q of the Lyapunov equations
   A P + P A' + B B' = 0, A' Q + Q A + C' C = 0, the SVD L_o' L_c = U S V'
   (S = the Hankel singular values sigma_i) and the projections
   T_r = L_c V_r S_r^-1/2, T_l = S_r^-1/2 U_r' L_o'. D is kept, so
   K~_s(inf) is unchanged. The factors come directly from Hammarling's
   method (SLICOT SB03OD, via slycot) after an exact power-of-two diagonal
   balancing; SciPy's Lyapunov solver is the fallback. (Forming P and Q
   first loses the small sigma_i: on the paper's controller, whose sigma_i
   span 1e9 ... 1e-3 and which has two nearly coincident lightly damped pole
   pairs, sigma_5 came out 2 % wrong that way.)
4. Map back to the original units.

For the stable part the classical bound holds:
sigma_{k+1} <= ||K~_s - K~_sr||_inf <= 2 (sigma_{k+1} + ... + sigma_n)
(Enns 1984; Glover 1984). A small controller error does not by itself
bound the closed-loop norm: every truncated controller must be certified
on the closed loop (:func:`hinf_casadi.hinf_norm`), which the benchmark does.

References
----------
B.C. Moore, "Principal component analysis in linear systems", IEEE TAC 26(1)
(1981) 17-32. M.S. Tombs, I. Postlethwaite, "Truncated balanced realization
of a stable non-minimal state-space system", Int. J. Control 46(4) (1987)
1319-1330 (square-root method). K. Glover, "All optimal Hankel-norm
approximations of linear multivariable systems and their L-infinity error
bounds", Int. J. Control 39(6) (1984) 1115-1193.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sl

from .. import _validate as v
from ..exceptions import ParameterError
from ..lft import as_controller, balance_states, controller_matrices
from ..plant import GeneralizedPlant
from ..scaling import PlantScaling, scale_plant

__all__ = [
    "BalancedTruncation",
    "balanced_truncation",
    "balanced_truncation_report",
    "stable_unstable_split",
]

#: a pole p is "stable" when Re p < -STABILITY_TOL * max(1, |p|) (scaled units)
STABILITY_TOL = 1e-9
#: Hankel singular values below this fraction of sigma_1 are numerically zero
HSV_RTOL = 1e-13


@dataclass(frozen=True, eq=False)
class BalancedTruncation:
    """Result of :func:`balanced_truncation_report`.

    Attributes
    ----------
    controller : control.StateSpace
        The reduced controller of order ``order`` in the original units
        (u = K y, as the full-order controller).
    order : int
        Its number of states: ``n_unstable`` + the kept stable states.
    full_order : int
        Order of the controller that was truncated.
    n_unstable : int
        Number of poles with Re p >= -tol |p| (kept exactly, never truncated).
    hankel_singular_values : numpy.ndarray
        sigma_1 >= ... >= sigma_ns of the stable part, in the scaled
        coordinates (invariant under the time scaling; under the I/O scaling a
        SISO controller's are multiplied by S_u / S_y).
    error_bound : float
        2 * (sum of the truncated sigma_i): bound on ||K~_s - K~_sr||_inf in the
        scaled coordinates (also on ||K~ - K~_r||_inf, the unstable part being
        identical).
    error_bound_original : float
        The same bound in the original units,
        ``error_bound * max(S_u) / min(S_y)``.
    scaled : bool
        Whether a plant scaling was applied.
    stable_part : control.StateSpace
        K~_s in the scaled coordinates (before truncation), feed-through D.
    unstable_part : control.StateSpace
        K~_u in the scaled coordinates, zero feed-through (may have 0 states).
    """

    controller: ct.StateSpace
    order: int
    full_order: int
    n_unstable: int
    hankel_singular_values: np.ndarray
    error_bound: float
    error_bound_original: float
    scaled: bool
    stable_part: ct.StateSpace
    unstable_part: ct.StateSpace


def _resolve_scaling(controller, scaling) -> PlantScaling | None:
    if scaling is False:
        return None
    if scaling is None:
        plant = getattr(controller, "plant", None)
        if isinstance(plant, GeneralizedPlant):
            return scale_plant(plant)[1]
        return None
    if isinstance(scaling, PlantScaling):
        return scaling
    if isinstance(scaling, GeneralizedPlant):
        return scale_plant(scaling)[1]
    raise TypeError("scaling must be None, False, a PlantScaling or a GeneralizedPlant, "
                    f"got {type(scaling).__name__}")


def stable_unstable_split(A, B, C, tol: float = STABILITY_TOL):
    """Block-diagonalize (A, B, C) into a stable and an unstable/marginal part.

    Ordered real Schur form A = Z T Z' (stable eigenvalues first), then the
    Sylvester equation T11 X - X T22 + T12 = 0 removes the coupling block, so
    C (sI - A)^-1 B = C_s (sI - A_s)^-1 B_s + C_u (sI - A_u)^-1 B_u exactly.

    Parameters
    ----------
    A, B, C : array_like
        Real state-space matrices, shapes (n, n), (n, m), (p, n).
    tol : float
        An eigenvalue lam counts as stable when Re lam < -tol max(1, |lam|).

    Returns
    -------
    (As, Bs, Cs) : tuple of numpy.ndarray
        Stable part (all eigenvalues of As satisfy the test).
    (Au, Bu, Cu) : tuple of numpy.ndarray
        Unstable and imaginary-axis part (may have 0 states).

    Raises
    ------
    ParameterError
        The two spectra are too close for a well-conditioned split.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    n = A.shape[0]
    if n == 0:
        e = np.zeros((0, 0))
        return (e, B[:0], C[:, :0]), (e, B[:0], C[:, :0])

    def is_stable(re, im):
        return re < -tol * max(1.0, math.hypot(re, im))

    T, Z, ns = sl.schur(A, output="real", sort=is_stable)
    Bt, Ct = Z.T @ B, C @ Z
    empty = (T[:0, :0], Bt[:0], Ct[:, :0])
    if ns == n:
        return (T, Bt, Ct), empty
    if ns == 0:
        return empty, (T, Bt, Ct)
    T11, T12, T22 = T[:ns, :ns], T[:ns, ns:], T[ns:, ns:]
    X = sl.solve_sylvester(T11, -T22, -T12)
    if not np.all(np.isfinite(X)) or np.linalg.norm(X) > 1e12 * max(1.0, np.linalg.norm(T12)):
        raise ParameterError("the stable and unstable controller poles are too close to be "
                             f"separated (||X|| = {np.linalg.norm(X):.3g}); allowed: spectra "
                             "separated by more than the rounding level")
    Bs = Bt[:ns] - X @ Bt[ns:]
    Cu = Ct[:, :ns] @ X + Ct[:, ns:]
    return (T11, Bs, Ct[:, :ns]), (T22, Bt[ns:], Cu)


def _factor_scipy(A, BB):
    """Square L with L L' = P, A P + P A' + BB = 0 (Bartels-Stewart, P clipped to >= 0)."""
    P = sl.solve_continuous_lyapunov(A, -BB)
    P = 0.5 * (P + P.T)
    w, V = np.linalg.eigh(P)
    return V * np.sqrt(np.clip(w, 0.0, None))


def _factor_hammarling(A, B, trans):
    """Cholesky factor of a Gramian directly (Hammarling's method, SLICOT SB03OD).

    ``trans='T'``: L with L L' = P, A P + P A' + B B' = 0 (B is n x m);
    ``trans='N'``: L with L L' = Q, A' Q + Q A + B' B = 0 (B is p x n).
    """
    from slycot import sb03od

    n = A.shape[0]
    if trans == "T":
        m = B.shape[1]
        Bp = np.zeros((n, max(n, m)))
        Bp[:, :m] = B
    else:
        m = B.shape[0]
        Bp = np.zeros((max(n, m), n))
        Bp[:m] = B
    U, scale, _ = sb03od(n, m, A.copy(), np.zeros((n, n)), Bp, dico="C", trans=trans)
    U = np.triu(U[:n, :n]) / scale
    return U if trans == "T" else U.T


def _gramian_factors(A, B, C):
    """(L_c, L_o) with L_c L_c' = P and L_o L_o' = Q for a stable (A, B, C).

    Hammarling's method (SLICOT SB03OD) computes the factors without forming
    P and Q, which keeps the small Hankel singular values accurate when they
    span many decades (the paper's controllers: 1e9 ... 1e-3); the fallback is
    SciPy's Bartels-Stewart solver plus a symmetric square root.
    """
    try:
        return _factor_hammarling(A, B, "T"), _factor_hammarling(A, C, "N")
    except Exception:  # noqa: BLE001 - slycot missing or SLICOT failure: use SciPy
        return _factor_scipy(A, B @ B.T), _factor_scipy(A.T, C.T @ C)


def hankel_singular_values(A, B, C) -> np.ndarray:
    """Hankel singular values of a stable (A, B, C), descending (square-root method)."""
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    if A.shape[0] == 0:
        return np.zeros(0)
    A, B, C, _ = balance_states(A, B, C)
    Lc, Lo = _gramian_factors(A, B, C)
    return np.linalg.svd(Lo.T @ Lc, compute_uv=False)


def _truncate_stable(A, B, C, k):
    """Square-root balanced truncation of a stable (A, B, C) to k states.

    ``k = None``: every state of numerically nonzero Hankel singular value, in
    balanced coordinates (``k = n`` returns (A, B, C) untransformed).
    """
    n = A.shape[0]
    if n == 0:
        return A, B, C, np.zeros(0)
    A, B, C, _ = balance_states(A, B, C)  # exact power-of-two similarity
    Lc, Lo = _gramian_factors(A, B, C)
    U, s, Vt = np.linalg.svd(Lo.T @ Lc)
    nonzero = int(np.sum(s > HSV_RTOL * max(s[0], np.finfo(float).tiny)))
    if k is None:
        k = nonzero
    elif k == n:
        return A, B, C, s
    if k == 0:
        return A[:0, :0], B[:0], C[:, :0], s
    if k > nonzero:
        raise ParameterError(
            f"order: the stable part has only {nonzero} numerically nonzero Hankel singular "
            f"values but {k} stable states were requested; allowed: fewer (a lower order), "
            "or the full order")
    sr = 1.0 / np.sqrt(s[:k])
    Tr = (Lc @ Vt[:k].T) * sr[None, :]
    Tl = (U[:, :k] * sr[None, :]).T @ Lo.T
    return Tl @ A @ Tr, Tl @ B, C @ Tr, s


def _residualize_stable(A, B, C, D, k):
    """Balanced residualization of a stable (A, B, C, D) to k states (DC gain kept).

    The states of numerically zero Hankel singular value are truncated first
    (they carry nothing); of the balanced rest, the weakest are set to their
    steady state: A_r = A11 - A12 A22^-1 A21, B_r = B1 - A12 A22^-1 B2,
    C_r = C1 - C2 A22^-1 A21, D_r = D - C2 A22^-1 B2 (the singular perturbation
    approximation; Liu and Anderson 1989). k = 0 gives the DC gain.
    """
    if A.shape[0] == 0 or k >= A.shape[0]:
        return A, B, C, D
    Ab, Bb, Cb, _s = _truncate_stable(A, B, C, None)
    m = Ab.shape[0]
    if k > m:
        raise ParameterError(f"order: the stable part has only {m} numerically nonzero Hankel "
                             f"singular values but {k} stable states were requested")
    A11, A12, A21, A22 = Ab[:k, :k], Ab[:k, k:], Ab[k:, :k], Ab[k:, k:]
    X = np.linalg.solve(A22, np.hstack([A21, Bb[k:]]))     # A22^-1 [A21, B2]
    XA, XB = X[:, :k], X[:, k:]
    return A11 - A12 @ XA, Bb[:k] - A12 @ XB, Cb[:, :k] - Cb[:, k:] @ XA, D - Cb[:, k:] @ XB


def balanced_truncation_report(controller, order: int, *, scaling=None) -> BalancedTruncation:
    """Balanced truncation of a possibly unstable controller, with diagnostics.

    See the module docstring for the method. Works on controllers of the
    generalized plants of eqs (15)-(18) (u = K y', Fig. 4(b)) or any
    continuous-time LTI system.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        The controller to reduce (e.g. a full-order ``synthesize(plant)``
        result), in the plant's original units.
    order : int
        Number of states wanted, in [n_unstable, n]: the unstable (and
        imaginary-axis) poles are always kept.
    scaling : None, False, PlantScaling or GeneralizedPlant
        Coordinates for the truncation. A :class:`~hinf_casadi.PlantScaling`
        (or a plant, whose default :func:`~hinf_casadi.scale_plant` scaling is
        used) maps K to the scaled plant's coordinates first and back after;
        ``None`` uses the plant of a :class:`~hinf_casadi.Design` when given
        one, else no scaling; ``False`` never scales.

    Returns
    -------
    BalancedTruncation
        ``.controller`` is the reduced controller in the original units.

    Raises
    ------
    ParameterError
        ``order`` outside [n_unstable, n], a non-integer order, a discrete-time
        or non-finite controller, inseparable stable/unstable spectra, or more
        stable states requested than the stable part has numerically nonzero
        Hankel singular values (below the full order).
    TypeError
        ``controller`` or ``scaling`` of the wrong type.

    Examples
    --------
    >>> import control as ct
    >>> from hinf_casadi.synthesis import balanced_truncation_report
    >>> K = ct.ss(ct.tf([1.0, 3.0], [1.0, 3.0, 2.0]) + ct.tf([1.0], [1.0, -1.0]))
    >>> r = balanced_truncation_report(K, 2)
    >>> r.n_unstable, r.order, r.hankel_singular_values.size
    (1, 2, 2)
    """
    K = as_controller(controller)
    n = K.nstates
    order = v.integer("order", order, 0, n)
    sc = _resolve_scaling(controller, scaling)
    Ks = sc.controller_to_scaled(K) if sc is not None else K
    A, B, C, D = controller_matrices(Ks)
    (As, Bs, Cs), (Au, Bu, Cu) = stable_unstable_split(A, B, C)
    nu = Au.shape[0]
    if order < nu:
        raise ParameterError(
            f"order = {order}; allowed range: [{nu}, {n}] -- the controller has {nu} unstable "
            "or imaginary-axis pole(s), which balanced truncation keeps")
    Ar, Br, Cr, hsv = _truncate_stable(As, Bs, Cs, order - nu)
    err = float(2.0 * np.sum(hsv[order - nu:]))
    Ared = sl.block_diag(Ar, Au)
    Bred = np.vstack([Br, Bu])
    Cred = np.hstack([Cr, Cu])
    labels = {"inputs": list(K.input_labels), "outputs": list(K.output_labels)}
    Kr_s = ct.ss(Ared, Bred, Cred, D, **labels, name=f"{K.name}_bt{order}")
    Kr = sc.controller_to_original(Kr_s) if sc is not None else Kr_s
    if sc is not None:
        gain = float(np.max(sc.u_scale) / np.min(sc.y_scale))
    else:
        gain = 1.0
    return BalancedTruncation(
        controller=Kr, order=order, full_order=n, n_unstable=nu,
        hankel_singular_values=hsv, error_bound=err, error_bound_original=err * gain,
        scaled=sc is not None,
        stable_part=ct.ss(As, Bs, Cs, D, **labels),
        unstable_part=ct.ss(Au, Bu, Cu, np.zeros_like(D), **labels),
    )


def balanced_truncation(controller, order: int, *, scaling=None) -> ct.StateSpace:
    """Reduce a (possibly unstable) controller to ``order`` states by balanced truncation.

    The unstable part is kept, the stable part is truncated by the
    square-root method, in the well-scaled coordinates of the plant
    (module docstring). Use :func:`balanced_truncation_report` for the Hankel
    singular values and the error bound. The result is *not* certified: check
    the closed loop ||F_l(G, K_r)||_inf (eqs 15-18) with
    :func:`hinf_casadi.hinf_norm`.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        Controller in the plant's original units (u = K y', Fig. 4(b)).
    order : int
        Number of states wanted, in [n_unstable, n].
    scaling : None, False, PlantScaling or GeneralizedPlant
        As :func:`balanced_truncation_report` (``None``: the plant of a
        Design, else unscaled).

    Returns
    -------
    control.StateSpace
        Reduced controller, original units, same I/O labels.

    Raises
    ------
    ParameterError, TypeError
        As :func:`balanced_truncation_report`.

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> g = hc.paper.reference_plant("paper_controller2")
    >>> d = hc.synthesize(g)                      # full order: 8 states
    >>> K4 = hc.synthesis.balanced_truncation(d.controller, 4, scaling=g)
    >>> K4.nstates, round(hc.certify(g, K4).gamma / d.gamma, 3)
    (4, 1.002)
    """
    return balanced_truncation_report(controller, order, scaling=scaling).controller
