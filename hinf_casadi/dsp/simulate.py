"""Time simulation of the sampled loop at box points: the certificate's cross-check (private).

Independent of the certificate's construction except for the physical models:

* the analog part is built from :func:`~hinf_casadi.models.vco_state_space` or
  :func:`~hinf_casadi.models.actual_system` for each actual actuator (not from
  the rank-one identification), with the Butterworth where it physically sits
  (``filter_position``: before the ADC, or between the DAC and the plant);
* it is integrated by classical 4th-order Runge-Kutta substeps within each
  sample (h <= 0.4 / rho(A), the input held constant), not by a matrix
  exponential;
* the controller is the exported second-order-section cascade run in direct
  form II transposed, section by section, from its coefficients;
* the delay is a buffer of ``delay_samples`` past outputs; the ADC samples
  just before the DAC updates.

One sample of this loop is a linear map; :func:`_step` is written sample by
sample and applied once to the identity to obtain that map, after which each
simulated sample is one matrix-vector product. When the slowest mode needs more
than ``max_steps`` samples to show its growth or decay (high fs against slow
dynamics), the run steps with the exact B-sample map (the one-sample map
composed B times, by repeated squaring, B a power of two) and records every
B-th sample. The verdict comes from the trajectory: the slope of log max|state|
over the second half of the run.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as v
from ..models import ProofMassActuator, actual_system, vco_state_space
from ..sampling import Butterworth

__all__ = ["simulate_points"]

#: total change of log(envelope) over the fitted half that counts as growth or decay
DECISION_LOG_CHANGE = 0.5


def _analog(structure, actuator, vs, filt: Butterworth | None, position: str):
    if structure is None:
        G = vco_state_space(actuator, vs)
        Ap, Bp = np.asarray(G.A, float), np.asarray(G.B, float)[:, 1:2]
        Cp, Dp = np.asarray(G.C, float)[4:5], np.asarray(G.D, float)[4:5, 1:2]
    else:
        G = actual_system(structure, actuator)
        Ap, Bp = np.asarray(G.A, float), np.asarray(G.B, float)[:, 1:2]
        Cp, Dp = np.asarray(G.C, float), np.asarray(G.D, float)[:, 1:2]
    if filt is None:
        return Ap, Bp, Cp, Dp
    Af, Bf, Cf = filt.matrices()
    n, nf = Ap.shape[0], Af.shape[0]
    if position == "input":  # plant -> filter -> ADC
        A = np.block([[Ap, np.zeros((n, nf))], [Bf @ Cp, Af]])
        B = np.vstack([Bp, Bf @ Dp])
        C = np.hstack([np.zeros((1, n)), Cf])
    else:  # DAC -> filter -> plant -> ADC
        A = np.block([[Af, np.zeros((nf, n))], [Bp @ Cf, Ap]])
        B = np.vstack([Bf, np.zeros((n, 1))])
        C = np.hstack([Dp @ Cf, Cp])
    return A, B, C, np.zeros((1, 1))


def _rk4_sample(A, B, T):
    """Maps (R, S) of one sample of x' = A x + B v (v held) by RK4 substeps."""
    n = A.shape[0]
    rad = float(np.max(np.abs(np.linalg.eigvals(A)))) if n else 0.0
    m = max(16, 2 ** math.ceil(math.log2(max(1.0, rad * T / 0.4))))
    h = T / m
    hA = h * A
    eye = np.eye(n)
    hA2 = hA @ hA
    hA3 = hA2 @ hA
    R = eye + hA + hA2 / 2 + hA3 / 6 + hA3 @ hA / 24
    S = h * (eye + hA / 2 + hA2 / 6 + hA3 / 24) @ B
    k = int(round(math.log2(m)))
    for _ in range(k):  # m = 2^k substeps by doubling: (R, S) -> (R^2, R S + S)
        S = R @ S + S
        R = R @ R
    return R, S, m


def _step(state, R, S, C, D, sos, delay, n):
    """One sample of the loop for a stack of states (columns), written out sample by sample.

    state rows: analog x (n), then per section (s1, s2), then the output buffer
    u_{k-1}, ..., u_{k-d'} (d' = max(delay, 1) when D != 0, else delay), then the held
    input v_{k-1} (only when D != 0).
    """
    ns = sos.shape[0]
    ft = D[0, 0] != 0.0
    x = state[:n]
    sec = state[n:n + 2 * ns].copy()
    nb = delay
    buf = state[n + 2 * ns:n + 2 * ns + nb]
    vprev = state[n + 2 * ns + nb] if ft else None
    # ADC at t_k^- (before the DAC update)
    y = C[0] @ x + (D[0, 0] * vprev if ft else 0.0)
    # DSP: the DF2T cascade
    xin = y
    for i, (b0, b1, b2, a0, a1, a2) in enumerate(sos):
        s1, s2 = sec[2 * i], sec[2 * i + 1]
        out = (b0 * xin + s1) / a0
        sec[2 * i] = (b1 * xin - a1 * out + s2) / a0
        sec[2 * i + 1] = (b2 * xin - a2 * out) / a0
        xin = out
    u = xin
    # delay buffer: the DAC gets the output computed `delay` samples ago
    if delay == 0:
        vk = u
        newbuf = buf
    else:
        vk = buf[delay - 1]
        newbuf = np.concatenate([u[None], buf[:-1]], axis=0)
    xn = R @ x + S[:, :1] * vk[None]
    parts = [xn, sec, newbuf]
    if ft:
        parts.append(vk[None])
    return np.concatenate(parts, axis=0)


def simulate_points(points, structure, actuator: ProofMassActuator, uncertainty, vs,
                    filt, position: str, sos: np.ndarray, fs: float, delay: int,
                    rho_hint=None, n_samples: int | None = None, max_steps: int = 50000,
                    max_samples: int = 4_000_000, seed: int = 0) -> dict:
    """Simulate the sampled loop at each point (Delta_k, Delta_c); return the verdicts.

    Parameters
    ----------
    points : sequence of (float, float)
    structure, actuator, uncertainty, vs, filt, position
        The loop (filter resolved to Hz).
    sos : numpy.ndarray
        The controller cascade (scipy layout).
    fs : float
        Sample rate, Hz.
    delay : int
        delay_samples.
    rho_hint : array_like, optional
        Spectral radius per point (only used to choose the run length).
    n_samples : int, optional
        Run length in samples (default from ``rho_hint``: 8 / |log rho|, within
        [2000, ``max_samples``]).
    max_steps : int
        Matrix-vector steps at most; longer runs step B samples at a time.
    max_samples : int
        Longest run in samples.
    seed : int
        Seed of the random initial analog state.

    Returns
    -------
    dict
        ``growth_per_s`` (fitted growth rate of the envelope, 1/s), ``log_change``
        (over the fitted half), ``verdict`` ("decaying", "growing", "undecided"),
        ``n_samples``, ``substeps``.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    T = 1.0 / fs
    rng = np.random.default_rng(v.integer("seed", seed, 0, None))
    maps, x0s, subs = [], [], []
    for dk, dc in pts:
        act = ProofMassActuator(actuator.mass, actuator.stiffness + dk * uncertainty.stiffness,
                                actuator.damping + dc * uncertainty.damping)
        A, B, C, D = _analog(structure, act, vs, filt, position)
        # exact power-of-two balancing keeps the RK4 maps well scaled
        from ..lft import balance_states

        A, B, C, t = balance_states(A, B, C)
        R, S, m = _rk4_sample(A, B, T)
        n = A.shape[0]
        ft = D[0, 0] != 0.0
        N = n + 2 * sos.shape[0] + delay + int(ft)
        M = _step(np.eye(N), R, S, C, D, sos, delay, n)
        maps.append(M)
        x0 = np.zeros(N)
        x0[:n] = rng.standard_normal(n)
        x0s.append(x0)
        subs.append(m)
    if n_samples is None:
        if rho_hint is None:
            n_samples = max_steps
        else:
            lr = np.abs(np.log(np.clip(np.asarray(rho_hint, dtype=float), 1e-300, None)))
            lr = np.where(lr > 0, lr, 1e-300)
            n_samples = int(np.clip(np.max(8.0 / lr), 2000, max_samples))
    n_samples = v.integer("n_samples", n_samples, 100, None)
    stride = 1
    while n_samples > stride * max_steps:
        stride *= 2
    P = len(maps)
    Nmax = max(M.shape[0] for M in maps)
    Ms = np.zeros((P, Nmax, Nmax))
    X = np.zeros((P, Nmax))
    for i, (M, x0) in enumerate(zip(maps, x0s, strict=True)):
        Ms[i, :M.shape[0], :M.shape[0]] = M
        X[i, :x0.size] = x0
    for _ in range(int(round(math.log2(stride)))):
        Ms = Ms @ Ms  # the exact 2^j-sample map
    n_steps = -(-n_samples // stride)
    n_win = 50
    win = max(1, n_steps // n_win)
    env = np.zeros((P, n_win))
    logscale = np.zeros(P)
    k = 0
    X = X[:, :, None]
    for w in range(n_win):
        mx = np.zeros(P)
        for j in range(win):
            X = Ms @ X
            if j % 4 == 3 or j == win - 1:  # the envelope from every 4th step
                np.maximum(mx, np.max(np.abs(X[:, :, 0]), axis=1), out=mx)
            k += stride
        # renormalize to avoid overflow/underflow; keep the scale in logscale
        safe = np.where(mx > 0, mx, 1.0)
        env[:, w] = logscale + np.log(safe)
        X = X / safe[:, None, None]
        logscale = logscale + np.log(safe)
    half = np.arange(n_win // 2, n_win)
    t = (half + 0.5) * win * stride
    slope = np.array([np.polyfit(t, env[i, half], 1)[0] for i in range(P)])
    change = slope * (t[-1] - t[0])
    verdict = np.where(change < -DECISION_LOG_CHANGE, "decaying",
                       np.where(change > DECISION_LOG_CHANGE, "growing", "undecided"))
    return {"growth_per_s": slope * fs, "log_change": change, "verdict": verdict,
            "n_samples": int(k), "substeps": int(max(subs)), "stride": int(stride)}
