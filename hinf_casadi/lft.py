"""Closed loops and their frequency responses, accurate on stiff plants.

This module owns the pieces every stage shares, so that each exists once:

* :func:`as_controller` -- the one coercion of a user's controller
  (a :class:`~hinf_casadi.Design`, ``control.StateSpace`` or
  ``control.TransferFunction``) with the size and time-domain checks;
* :func:`lft_matrices` / :func:`lower_lft` -- the one closed-loop builder,
  F_l(G, K) for u = K y (positive feedback, the paper's Fig. 4(b));
* :func:`is_stable` -- the one stability test, with the tolerance documented
  at :data:`STABILITY_RTOL`;
* :func:`frf` -- frequency responses that stay accurate when A has entries
  up to 1e16 (exact power-of-two balancing, Hessenberg form, one solve per
  frequency).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from .exceptions import ParameterError

__all__ = [
    "lower_lft",
    "lft_matrices",
    "frf",
    "as_controller",
    "controller_matrices",
    "is_stable",
    "stability_margin",
    "balance_states",
    "STABILITY_RTOL",
    "STABILITY_ATOL_EPS",
]

#: A pole p is stable when Re p < -(STABILITY_RTOL |p| + STABILITY_ATOL_EPS eps r), r the
#: largest pole magnitude. The relative part keeps lightly damped poles (damping ratio
#: down to ~1e-12) stable; the absolute part counts a pole within rounding error of s = 0
#: (relative to the fastest pole) as unstable, whatever the units.
STABILITY_RTOL = 1e-12
#: absolute part of the stability test, in units of eps times the largest pole magnitude
STABILITY_ATOL_EPS = 100.0
_EPS = float(np.finfo(float).eps)


def stability_margin(poles) -> np.ndarray:
    """max over the last axis of Re p + STABILITY_RTOL |p| + STABILITY_ATOL_EPS eps r.

    Negative means stable (see :data:`STABILITY_RTOL`). ``poles`` may be stacked
    (shape (..., n)); an empty last axis gives ``-inf``.

    Parameters
    ----------
    poles : array_like of complex
        Poles in rad/s.

    Returns
    -------
    numpy.ndarray or float
        One value per stack entry.
    """
    lam = np.asarray(poles, dtype=complex)
    if lam.shape[-1] == 0:
        return np.full(lam.shape[:-1], -np.inf) if lam.ndim > 1 else -math.inf
    mag = np.abs(lam)
    r = mag.max(axis=-1, keepdims=True)
    val = (lam.real + STABILITY_RTOL * mag + STABILITY_ATOL_EPS * _EPS * r).max(axis=-1)
    return val if val.ndim else float(val)


def is_stable(poles) -> bool | np.ndarray:
    """The package's one stability test: every pole strictly in the open left half-plane.

    Parameters
    ----------
    poles : array_like of complex
        Poles in rad/s, shape (n,) or stacked (..., n). A system without states
        (empty) is stable.

    Returns
    -------
    bool or numpy.ndarray of bool

    See Also
    --------
    stability_margin : the quantity compared with 0, with the tolerance.

    Examples
    --------
    >>> from hinf_casadi.lft import is_stable
    >>> is_stable([-1 + 100j, -1 - 100j]), is_stable([0.0, -2.0]), is_stable([])
    (True, False, True)
    """
    m = stability_margin(poles)
    return bool(m < 0) if np.ndim(m) == 0 else m < 0


def as_controller(controller, *, ninputs: int | None = None, noutputs: int | None = None,
                  name: str = "controller") -> ct.StateSpace:
    """The one coercion of a controller argument into a checked ``control.StateSpace``.

    Parameters
    ----------
    controller : Design, control.StateSpace or control.TransferFunction
        A :class:`~hinf_casadi.Design` contributes its ``controller``.
    ninputs, noutputs : int, optional
        Required numbers of inputs (measurements) and outputs (controls).
    name : str
        Name of the argument in error messages.

    Returns
    -------
    control.StateSpace
        Continuous-time, finite entries.

    Raises
    ------
    TypeError
        Not a Design, StateSpace or TransferFunction.
    ParameterError
        Discrete-time, non-finite entries, or the wrong number of inputs/outputs.
    """
    K = getattr(controller, "controller", controller)
    if isinstance(K, ct.TransferFunction):
        K = ct.ss(K)
    if not isinstance(K, ct.StateSpace):
        raise TypeError(f"{name} must be a control.StateSpace, control.TransferFunction or "
                        f"Design, got {type(controller).__name__}")
    if not K.isctime():
        raise ParameterError(f"{name}.dt = {K.dt!r}; allowed: continuous-time (dt = 0)")
    if (ninputs is not None and K.ninputs != ninputs) or (
            noutputs is not None and K.noutputs != noutputs):
        need = []
        if ninputs is not None:
            need.append(f"{ninputs} input(s) (measurements)")
        if noutputs is not None:
            need.append(f"{noutputs} output(s) (controls)")
        raise ParameterError(f"{name} has {K.ninputs} input(s) and {K.noutputs} output(s); "
                             f"allowed: {' and '.join(need)}")
    for nm, M in zip("ABCD", controller_matrices(K), strict=True):
        if not np.all(np.isfinite(M)):
            raise ParameterError(f"{name}.{nm} contains non-finite entries; allowed: finite")
    return K


def controller_matrices(sys: ct.StateSpace) -> tuple:
    """(A, B, C, D) of a StateSpace as float arrays of consistent shapes (also for n = 0)."""
    n, m, p = sys.nstates, sys.ninputs, sys.noutputs
    return tuple(np.asarray(M, dtype=float).reshape(s) for M, s in (
        (sys.A, (n, n)), (sys.B, (n, m)), (sys.C, (p, n)), (sys.D, (p, m))))


def lft_matrices(blocks, controller) -> tuple:
    """Matrices of F_l(G, K) for u = K y (positive feedback), from partitioned blocks.

    Parameters
    ----------
    blocks : tuple
        (A, B1, B2, C1, C2, D11, D12, D21, D22) of the plant.
    controller : tuple
        (Ak, Bk, Ck, Dk) float arrays.

    Returns
    -------
    (Acl, Bcl, Ccl, Dcl) : tuple of numpy.ndarray
        States [plant; controller].

    Raises
    ------
    ParameterError
        An ill-posed loop (I - D22 D_K singular).
    """
    A, B1, B2, C1, C2, D11, D12, D21, D22 = blocks
    Ak, Bk, Ck, Dk = controller
    n, nk = A.shape[0], Ak.shape[0]
    M = np.eye(C2.shape[0]) - D22 @ Dk
    if np.linalg.cond(M) > 1e12:
        raise ParameterError("the loop is ill-posed: I - D22 D_K is singular")
    Minv = np.linalg.inv(M)
    # y = Minv (C2 x + D22 Ck xk + D21 w);  u = Ck xk + Dk y
    Yx = Minv @ np.hstack([C2, D22 @ Ck])
    Yw = Minv @ D21
    Ux = Dk @ Yx
    Ux[:, n:] += Ck
    Uw = Dk @ Yw
    Acl = np.zeros((n + nk, n + nk))
    Acl[:n, :n] = A
    Acl += np.vstack([B2 @ Ux, Bk @ Yx])
    Acl[n:, n:] += Ak
    Bcl = np.vstack([B1 + B2 @ Uw, Bk @ Yw])
    Ccl = np.hstack([C1, np.zeros((C1.shape[0], nk))]) + D12 @ Ux
    Dcl = D11 + D12 @ Uw
    return Acl, Bcl, Ccl, Dcl


def lower_lft(plant, controller) -> ct.StateSpace:
    """F_l(G, K) for u = K y (positive feedback convention, as the paper's Fig. 4(b)).

    Parameters
    ----------
    plant : GeneralizedPlant
    controller : control.StateSpace, control.TransferFunction or Design
        K with ``plant.nmeas`` inputs and ``plant.ncon`` outputs.

    Returns
    -------
    control.StateSpace
        Exogenous inputs to performance outputs, states [plant; controller].

    Raises
    ------
    ParameterError
        Wrong controller size, or an ill-posed loop (I - D22 D_K singular).
    """
    K = as_controller(controller, ninputs=plant.nmeas, noutputs=plant.ncon)
    Acl, Bcl, Ccl, Dcl = lft_matrices(plant.blocks(), controller_matrices(K))
    sys = plant.system
    m1 = sys.ninputs - plant.ncon
    p1 = sys.noutputs - plant.nmeas
    return ct.ss(Acl, Bcl, Ccl, Dcl, inputs=list(sys.input_labels[:m1]),
                 outputs=list(sys.output_labels[:p1]), name="closed_loop")


def balance_states(A, B, C, sweeps=50, max_log2=60):
    """Diagonal power-of-two T balancing rows/columns of [[A, B], [C, 0]] over states.

    Osborne-type sweeps on the state indices only (inputs and outputs keep
    their scale, so the transfer function is unchanged and, T being a power
    of two, the balanced realization is *exactly* equivalent); each factor is
    clamped to 2**+-max_log2 so that a state weakly coupled to the ports
    cannot drift without bound. Returns (A~, B~, C~, t) with x = diag(t) x~.
    """
    n = A.shape[0]
    lt = np.zeros(n)
    A, B, C = (np.array(M, dtype=float) for M in (A, B, C))
    # squared off-diagonal row/column sums, updated in place as states are rescaled
    A2 = A * A
    np.fill_diagonal(A2, 0.0)
    rb = np.sum(B * B, axis=1)
    cc = np.sum(C * C, axis=0)
    for _ in range(sweeps):
        changed = False
        for i in range(n):
            r = A2[i].sum() + rb[i]
            c = A2[:, i].sum() + cc[i]
            if not (r > 0.0 and c > 0.0 and math.isfinite(r * c)):
                continue
            step = round(0.25 * math.log2(r / c))
            step = int(min(max(lt[i] + step, -max_log2), max_log2) - lt[i])
            if step:
                f = 2.0**step
                f2 = f * f
                # x_i = f x~_i : row i of A, B divided by f, column i of A, C times f
                A[i, :] /= f
                A[:, i] *= f
                B[i, :] /= f
                C[:, i] *= f
                A2[i, :] /= f2
                A2[:, i] *= f2
                rb[i] /= f2
                cc[i] *= f2
                lt[i] += step
                changed = True
        if not changed:
            break
    return A, B, C, 2.0**lt


def frf(sys: ct.StateSpace, omega) -> np.ndarray:
    """Frequency response C (jw I - A)^-1 B + D at ``omega`` rad/s, shape (nw, ny, nu).

    The frequency axis comes first (python-control's ``frequency_response`` puts
    it last). The realization is first balanced by an exact power-of-two
    diagonal similarity, then reduced to Hessenberg form, and one solve is made
    per frequency; this stays accurate for stiff systems (entries up to 1e16
    here) where polynomial evaluation is not.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time system.
    omega : float or array_like
        Frequencies in rad/s.

    Returns
    -------
    numpy.ndarray of complex
        ``out[i]`` is the ny x nu matrix G(j omega[i]).

    Examples
    --------
    >>> import control as ct
    >>> from hinf_casadi.lft import frf
    >>> frf(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), [0.0, 1.0]).shape
    (2, 1, 1)
    """
    import scipy.linalg as sl

    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    n = A.shape[0]
    if n:
        A, B, C, _ = balance_states(A, B, C)
    out = np.empty((omega.size, D.shape[0], D.shape[1]), dtype=complex)
    if n == 0:
        out[:] = D
        return out
    H, Z = sl.hessenberg(A, calc_q=True)
    Bt = Z.T @ B
    Ct = C @ Z
    eye = np.eye(n)
    for i, w in enumerate(omega):
        X = sl.solve(1j * w * eye - H, Bt)
        out[i] = Ct @ X + D
    return out
