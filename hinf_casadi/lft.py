"""Linear fractional transformations and frequency responses that stay accurate
on stiff plants (private helpers shared by synthesis, certificate and analysis)."""

from __future__ import annotations

import math

import control as ct
import numpy as np

from .exceptions import ParameterError

__all__ = ["lower_lft", "freqresp", "check_controller", "balance_states"]


def check_controller(plant, controller: ct.StateSpace) -> tuple:
    """Validate a controller's I/O size against a plant; return its float matrices."""
    if not isinstance(controller, ct.StateSpace):
        if isinstance(controller, ct.TransferFunction):
            controller = ct.ss(controller)
        else:
            raise TypeError(
                f"controller must be a control.StateSpace, got {type(controller).__name__}"
            )
    if controller.ninputs != plant.nmeas or controller.noutputs != plant.ncon:
        raise ParameterError(
            f"controller has {controller.ninputs} inputs and {controller.noutputs} outputs; "
            f"the plant needs {plant.nmeas} input(s) (measurements) and {plant.ncon} output(s) "
            "(control)"
        )
    if not controller.isctime():
        raise ParameterError("controller must be continuous-time (dt = 0)")
    return tuple(np.asarray(M, dtype=float).reshape(s) for M, s in (
        (controller.A, (controller.nstates, controller.nstates)),
        (controller.B, (controller.nstates, plant.nmeas)),
        (controller.C, (plant.ncon, controller.nstates)),
        (controller.D, (plant.ncon, plant.nmeas)),
    ))


def lower_lft(plant, controller: ct.StateSpace) -> ct.StateSpace:
    """F_l(G, K) for u = K y (positive feedback convention, as the paper's Fig. 4(b)).

    Parameters
    ----------
    plant : GeneralizedPlant
    controller : control.StateSpace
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
    Ak, Bk, Ck, Dk = check_controller(plant, controller)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = plant.blocks()
    n, nk = A.shape[0], Ak.shape[0]
    ny = C2.shape[0]
    M = np.eye(ny) - D22 @ Dk
    if np.linalg.cond(M) > 1e12:
        raise ParameterError("the loop is ill-posed: I - D22 D_K is singular")
    Minv = np.linalg.inv(M)
    # y = Minv (C2 x + D22 Ck xk + D21 w);  u = Ck xk + Dk y
    Yx = Minv @ np.hstack([C2, D22 @ Ck]) if nk else Minv @ C2
    Yw = Minv @ D21
    Ux = (np.hstack([Dk @ Minv @ C2, Ck + Dk @ Minv @ D22 @ Ck]) if nk else Dk @ Minv @ C2)
    Uw = Dk @ Yw
    Acl = np.zeros((n + nk, n + nk))
    Acl[:n, :n] = A
    Acl += np.vstack([B2 @ Ux, (Bk @ Yx) if nk else np.zeros((0, n + nk))])
    if nk:
        Acl[n:, n:] += Ak
    Bcl = np.vstack([B1 + B2 @ Uw, Bk @ Yw])
    Ccl = np.hstack([C1, np.zeros((C1.shape[0], nk))]) + D12 @ Ux
    Dcl = D11 + D12 @ Uw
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


def freqresp(sys: ct.StateSpace, omega) -> np.ndarray:
    """Frequency response C (jw I - A)^-1 B + D at rad/s ``omega``, shape (nw, ny, nu).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time system.
    omega : float or array_like
        Frequencies in rad/s.

    The realization is first balanced by an exact power-of-two diagonal
    similarity, then reduced to Hessenberg form, and one solve is made per
    frequency; this stays accurate for stiff systems (entries up to 1e16 here)
    where polynomial evaluation is not.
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
