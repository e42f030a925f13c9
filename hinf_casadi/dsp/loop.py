"""The sampled-data loop: analog part, ZOH discretization, delay, discrete controller (private).

Loop (one sample period T = 1/fs, sampling instants t_k = k T)::

    y(t) --[analog low-pass F]--> ADC (samples at t_k^-) --> delay z^-d --> K_d(z)
      ^                                                                    |
      |                                                                    v
    plant (actuator + virtual structure or structure) <-- analog filter? <-- DAC (ZOH)

The analog part G(s; Delta) = F(s) P(s; Delta) (P: command force u -> measured
acceleration) is one SISO system; F and P commute, so the loop's sampled
dynamics, and hence alpha*, are the same whether the Butterworth is an
anti-aliasing filter before the ADC (the usual DSP loop) or the paper's
smoothing filter after the DAC (Section 5.1). The actuator errors enter G as
A(Delta) = A_0 + b g(Delta)^T, C(Delta) = C_0 + d g(Delta)^T
(:mod:`hinf_casadi.robust.loop`, verified numerically).

Exact discretization: over [t_k, t_{k+1}) the DAC holds v_k, so
x_{k+1} = Phi x_k + Gamma v_k with [[Phi, Gamma], [0, 1]] = expm(T [[A, B], [0, 0]])
(computed per Delta; batched). The ADC samples just before the DAC updates:
y_k = C x_k + D v_{k-1} (D != 0 only without a filter: an accelerometer sees the
force directly). ``delay_samples = d``: the value computed from y_k is applied
from t_{k+d} on (d = 1 is the usual one-sample computation delay; d = 0 an
instantaneous DSP). Everything is linear and time-invariant at the sampling
instants, so the loop is stable iff every eigenvalue of the closed-loop
transition matrix has modulus < 1 - :data:`DISCRETE_TOL`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sl

from ..exceptions import ParameterError
from ..lft import controller_matrices
from ..models import ProofMassActuator, actual_system, vco_state_space
from ..robust.loop import AffineLoop, build_affine_loop, loop_arrays
from ..sampling import Butterworth

__all__ = ["DISCRETE_TOL", "analog_model", "analog_loop", "SampledLoop"]

#: a discrete pole is stable when |z| < 1 - DISCRETE_TOL. 1e-12 is about 100 times the
#: rounding of the eigenvalues of these ~15-state transition matrices (a pole exactly on
#: the unit circle, e.g. a free actuator mass, counts as unstable); in continuous-time
#: terms Re s < -1e-12 fs (1e-8 rad/s at 10 kHz).
DISCRETE_TOL = 1e-12
#: points per batched expm / eigenvalue call (bounds memory)
_CHUNK = 4096


# Pade(13) coefficients and the scaling threshold of Higham (2005), the algorithm of
# scipy.linalg.expm
_B13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
        129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
        40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm_stack(M: np.ndarray) -> np.ndarray:
    """Matrix exponentials of a stack (P, n, n): scaling and squaring with Pade(13).

    The algorithm of :func:`scipy.linalg.expm` (Higham 2005, without the lower-degree
    shortcuts), written with numpy's batched matmul and solve: scipy's version calls
    a multithreaded BLAS per small matrix, which on a loaded two-core machine is
    several times slower than the arithmetic itself.
    """
    M = np.asarray(M, dtype=float)
    n = M.shape[-1]
    norms = np.abs(M).sum(axis=-2).max(axis=-1)
    with np.errstate(divide="ignore"):
        s = np.maximum(0, np.ceil(np.log2(np.maximum(norms, 1e-300) / _THETA13))).astype(int)
    A = M / np.ldexp(1.0, s)[:, None, None]
    eye = np.eye(n)
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A2 @ A4
    b = _B13
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4
             + b[3] * A2 + b[1] * eye)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 \
        + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for k in range(int(s.max()) if s.size else 0):
        sel = s > k
        if sel.all():
            R = R @ R
        else:
            R[sel] = R[sel] @ R[sel]
    return R


def _actuator_at(actuator, uncertainty, dk, dc) -> ProofMassActuator:
    return ProofMassActuator(actuator.mass, actuator.stiffness + dk * uncertainty.stiffness,
                             actuator.damping + dc * uncertainty.damping)


def _plant_matrices(structure, actuator, vs, exo: bool):
    """(A, B, C, D) of the plant: columns [u] or [exo, u]; one output (the measurement)."""
    if structure is None:
        G = vco_state_space(actuator, vs)
        A = np.asarray(G.A, dtype=float)
        cols = [0, 1] if exo else [1]
        B = np.asarray(G.B, dtype=float)[:, cols]
        C = np.asarray(G.C, dtype=float)[4:5]
        D = np.asarray(G.D, dtype=float)[4:5, cols]
    else:
        G = actual_system(structure, actuator)
        A = np.asarray(G.A, dtype=float)
        cols = [0, 1] if exo else [1]
        B = np.asarray(G.B, dtype=float)[:, cols]
        C = np.asarray(G.C, dtype=float)
        D = np.asarray(G.D, dtype=float)[:, cols]
    return A, B, C, D


def analog_model(structure, actuator, vs, filt: Butterworth | None, exo: bool = False):
    """The analog part F(s) P(s) as (A, B, C, D): plant states first, then the filter's.

    Parameters
    ----------
    structure : None or a Structure with a state space
        ``None``: the design model (actuator + virtual structure, output a_v).
    actuator : ProofMassActuator
        The actual actuator.
    vs : VirtualStructure or None
    filt : Butterworth or None
        With ``cutoff_hz`` set.
    exo : bool
        Also the disturbance column (w for the design model, f for a structure).

    Returns
    -------
    tuple of numpy.ndarray
    """
    Ap, Bp, Cp, Dp = _plant_matrices(structure, actuator, vs, exo)
    if filt is None:
        return Ap, Bp, Cp, Dp
    Af, Bf, Cf = filt.matrices()
    n, nf = Ap.shape[0], Af.shape[0]
    A = np.block([[Ap, np.zeros((n, nf))], [Bf @ Cp, Af]])
    B = np.vstack([Bp, Bf @ Dp])
    C = np.hstack([np.zeros((1, n)), Cf])
    D = np.zeros((1, Bp.shape[1]))
    return A, B, C, D


def analog_loop(structure, actuator, uncertainty, vs, filt) -> AffineLoop:
    """The analog part with the actuator errors as a verified rank-one model (u channel).

    Parameters
    ----------
    structure, actuator, vs, filt
        As :func:`analog_model`.
    uncertainty : ActuatorUncertainty

    Returns
    -------
    AffineLoop
        ``Bf``/``Df`` hold the command input column (u -> measurement).
    """

    def model(dk, dc):
        A, B, C, D = analog_model(structure, _actuator_at(actuator, uncertainty, dk, dc), vs,
                                  filt)
        return loop_arrays(A, np.hstack([B, B]), C, np.hstack([D, D]))

    loop = build_affine_loop(model, 1.0)
    if not loop.verified:
        raise ParameterError(
            "the structure's model is not affine (rank one) in the actuator errors "
            f"(residual {loop.residual:.3g}); the sampled-loop certificate needs a structure "
            "driven at the actuator point (force in, acceleration out)")
    return loop


@dataclass(frozen=True, eq=False)
class SampledLoop:
    """Closed-loop transition matrices of the sampled-data loop for actuator errors Delta.

    States: analog part x (n), controller xk (nk), delay line w_1..w_m with
    w_j = u_{k-j} (m = d, plus one when the analog part has a feedthrough D).
    """

    loop: AffineLoop
    T: float
    K: tuple
    delay: int

    @property
    def n(self) -> int:
        """Order of the analog part."""
        return self.loop.n

    @property
    def feedthrough(self) -> bool:
        """The sampled measurement sees the held input directly (no filter)."""
        return self.loop.Df != 0.0

    @property
    def order(self) -> int:
        """Dimension of the closed-loop transition matrix."""
        return self.n + self.K[0].shape[0] + self.delay + int(self.feedthrough)

    def zoh(self, dk, dc):
        """Stacked (Phi, Gamma, C) of the ZOH-discretized analog part at (dk, dc) arrays."""
        dk = np.atleast_1d(np.asarray(dk, dtype=float)).ravel()
        dc = np.atleast_1d(np.asarray(dc, dtype=float)).ravel()
        P, n, T = dk.size, self.n, self.T
        lp = self.loop
        g = dk[:, None] * lp.gk + dc[:, None] * lp.gc
        M = np.zeros((P, n + 1, n + 1))
        M[:, :n, :n] = (lp.A0 + lp.b[:, None] * g[:, None, :]) * T
        M[:, :n, n] = lp.Bf * T
        E = expm_stack(M)
        C = lp.C0 + lp.d * g
        return E[:, :n, :n], E[:, :n, n], C

    def matrices(self, dk, dc) -> np.ndarray:
        """Closed-loop transition matrices, shape (P, N, N), for arrays ``dk``, ``dc``."""
        Phi, Gam, Cx = self.zoh(dk, dc)
        P, n = Phi.shape[0], self.n
        Ak, Bk, Ck, Dk = self.K
        nk, d = Ak.shape[0], self.delay
        ft = self.feedthrough
        m = d + int(ft)
        N = n + nk + m
        iw = n + nk  # index of w_1
        # y_k = Cy s,  u_k = Cu s
        Cy = np.zeros((P, N))
        Cy[:, :n] = Cx
        if ft:
            Cy[:, iw + d] = self.loop.Df  # w_{d+1} = v_{k-1}
        Cu = Dk[0, 0] * Cy
        Cu[:, n:n + nk] += Ck[0]
        Mcl = np.zeros((P, N, N))
        Mcl[:, :n, :n] = Phi
        if d == 0:
            Mcl[:, :n, :] += Gam[:, :, None] * Cu[:, None, :]
        else:
            Mcl[:, :n, iw + d - 1] += Gam
        if nk:
            Mcl[:, n:n + nk, :] = Bk[None, :, 0:1] * Cy[:, None, :]
            Mcl[:, n:n + nk, n:n + nk] += Ak
        if m:
            Mcl[:, iw, :] = Cu
            for j in range(1, m):
                Mcl[:, iw + j, iw + j - 1] = 1.0
        return Mcl

    def eigvals(self, dk, dc) -> np.ndarray:
        """Closed-loop eigenvalues (z-plane), shape (P, N)."""
        dk = np.atleast_1d(np.asarray(dk, dtype=float)).ravel()
        dc = np.atleast_1d(np.asarray(dc, dtype=float)).ravel()
        out = np.empty((dk.size, self.order), dtype=complex)
        for i in range(0, dk.size, _CHUNK):
            sl_ = slice(i, i + _CHUNK)
            out[sl_] = np.linalg.eigvals(self.matrices(dk[sl_], dc[sl_]))
        return out

    def spectral_radius(self, dk, dc) -> np.ndarray:
        """max |z| over the closed-loop eigenvalues, shape (P,)."""
        return np.abs(self.eigvals(dk, dc)).max(axis=1)


def sampled_loop(loop: AffineLoop, Kd: ct.StateSpace, delay: int) -> SampledLoop:
    """A :class:`SampledLoop` of an analog loop and a discrete controller.

    Parameters
    ----------
    loop : AffineLoop
    Kd : control.StateSpace
        Discrete SISO controller (``dt`` = the sample period).
    delay : int
        delay_samples.

    Returns
    -------
    SampledLoop
    """
    return SampledLoop(loop, float(Kd.dt), controller_matrices(Kd), int(delay))


def nominal_frequency_data(structure, actuator, vs, filt, Kd: ct.StateSpace, delay: int,
                           f_hz) -> dict:
    """Sampled-loop fundamental response f -> a_1 and the open loop, at ``f_hz`` (< fs/2).

    For a disturbance e^{j w t} the loop's output has the fundamental
    T(jw) = P_af [1 + P_au F (H_0/T) L S] with L = z^-d K_d(z), S = 1/(1 - G_d L),
    G_d the ZOH-equivalent of F P_au and H_0/T = (1 - e^{-jwT})/(jwT) (the ZOH's
    fundamental), z = e^{jwT}; the aliases at w + k 2 pi fs are not counted. The
    same formula holds with the filter after the DAC (F commutes with P_au).

    Returns
    -------
    dict
        ``open`` (P_af), ``closed`` (T), ``stable`` (nominal sampled loop).
    """
    T = float(Kd.dt)
    w = 2 * math.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
    s = 1j * w
    z = np.exp(s * T)
    # analog parts (nominal actuator) by modal-free solves: small systems
    Ap, Bp, Cp, Dp = _plant_matrices(structure, actuator, vs, exo=True)
    from ._freq import evaluate

    Pj = evaluate(Ap, Bp, Cp, Dp, s)[:, 0, :]  # (nw, 2): [P_af, P_au]
    Fj = filt.frequency_response(w / (2 * math.pi)) if filt is not None else np.ones_like(s)
    A, B, C, D = analog_model(structure, actuator, vs, filt)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * T
    M[:n, n] = B[:, 0] * T
    E = sl.expm(M)
    Phi, Gam = E[:n, :n], E[:n, n]
    Dv = float(D[0, 0])
    # G_d(z) = C (zI - Phi)^-1 Gam + Dv z^-1  (sampled at t_k^-)
    from .discretize import _ss_eval, discrete_frf

    Gd = _ss_eval(Phi, Gam[:, None], C, np.zeros((1, 1)), z) + Dv / z
    Kz = discrete_frf(Kd, w / (2 * math.pi))
    L = Kz * z ** (-delay)
    S = 1.0 / (1.0 - Gd * L)
    h0 = np.where(w > 0, (1 - np.exp(-s * T)) / np.where(w > 0, s * T, 1.0), 1.0)
    closed = Pj[:, 0] * (1.0 + Pj[:, 1] * Fj * h0 * L * S)
    return {"open": Pj[:, 0], "closed": closed}
