"""The loop closed around a measured FRF: closed loops, Nyquist test, coverage, reduction.

A model-free user has a measured driving-point FRF of the structure, the accelerance
G(j w) = a_1 / f (force at the actuator point to the acceleration there, (m/s^2)/N),
not a model. With the actuator + controller impedance of
:mod:`hinf_casadi.robust.passivity`,

    Z_a(s) = m0 s (K(s) s^2 + c s + k) / (m0 s^2 + c s + k),   H(s) = Z_a(s) / s,

a structure with mobility Y = G / s moves as v = Y f / (1 + Y Z_a), so the loop closed
with u = K a_1 (positive feedback, Fig. 4(b)) has the return difference

    psi(s; Delta) = 1 + G(s) H(s; Delta),        T_cl = G / (1 + G H)          (F1)

with the actual actuator of eq (10), k = k_0n + Delta_k k_e, c = c_0n + Delta_c c_e.
Everything but G is known in closed form at every frequency, so the FRF is all that is
needed.

**Characteristic function, affine in Delta.** With G = N_G / D_G, K = N_K / D_K and
P = m0 s^2 + c s + k, the closed-loop characteristic polynomial is
chi = D_G D_K P + m0 N_G (N_K s^2 + D_K (c s + k)); dividing by the nominal
D_G D_K P_0,

    phi(s; Delta) = F_0(s) + Delta_k F_k(s) + Delta_c F_c(s),                    (F2)
    F_0 = 1 + G m0 (K s^2 + c_0 s + k_0) / P_0,
    F_k = k_e (1 + m0 G) / P_0,        F_c = c_e s (1 + m0 G) / P_0,

affine in (Delta_k, Delta_c) as in :mod:`hinf_casadi.robust.margin`, and the degree of
chi never drops (the Delta terms have degree n_G + n_K + 1 < deg chi). Zero exclusion
per measured frequency: phi(j w; Delta) = 0 is a 2x2 real linear system with the
solution Delta(w), so alpha(w) = ||Delta(w)||_inf and alpha* = inf_w alpha(w). At
w = 0, phi = (1 + m0 G(0)) k / k_0 vanishes only at k = 0 (alpha = k_0 / k_e).

**Nyquist on the measured loop.** psi = chi / (D_G D_K P): with a stable structure
and c > 0 its right-half-plane poles are those of K, P_K (known). With the argument
principle, the number of unstable closed-loop poles is

    Z = P_K - Delta arg psi(j w) |_{w = 0}^{inf} / pi,                          (F3)

psi(0) = 1 + m0 G(0) > 0 (G(0) = 0 grounded, 1/M free) and psi(inf) = 1 + G(inf) D_K.
Inside the data the phase is unwrapped on the measured grid, refined where a step
exceeds pi/4 by evaluating H exactly and G by cubic interpolation in log w.

**Outside the data** nothing is measured; two facts close the gap without a model. At
a frequency where, for every actuator of the (scaled) box,

* (a) the actuator + controller is passive, Re Z_a(j w) >= 0 (exact per frequency: its
  sign is affine in Delta, :mod:`hinf_casadi.robust.passivity`), and the structure is
  passive (Re Y > 0), then Y Z_a is never on the negative real axis; or
* (b) below the data, where the structure is assumed to have no resonance
  (|G(j w)| <= |G(j w_1)|, true for a stiffness- or mass-controlled structure), the
  small-gain bound |G(j w_1)| max_Delta |H(j w; Delta)| < 1 holds (|H| is bounded in
  closed form: H = m0 + m0 (K - m0) s^2 / P and the distance from -m0 s^2 to the
  rectangle of c s + k is explicit),

psi(j w) cannot vanish nor cross the negative real axis, so no crossing can happen
there and the phase change over the out-of-band interval is the difference of the
principal arguments at its ends. The largest box for which (a) or (b) holds at every
out-of-band frequency is the *coverage margin*; the reported alpha* is
min(alpha*_data, coverage margin, k_0/k_e) and is said to be limited by the coverage
when the data do not reach every frequency where the loop could go unstable.

A data-based margin is never a certificate (``certified`` is always False): the
measured FRF is one realization with noise, and the assumptions (stable, passive
structure; no resonance below the data; the data resolve the modes) are stated in every
report. The data-based robustness margin (eq F2) is
:func:`hinf_casadi.robust.measured.frd_robustness`; it and :func:`frd_peak_reduction`
are reached through :func:`hinf_casadi.robustness` and :func:`hinf_casadi.peak_reduction`
with a measured ``structure=``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.interpolate import CubicSpline

from .. import _validate as v
from ..exceptions import ParameterError
from ..lft import as_controller, balance_states, controller_matrices, stability_margin
from ..models import CONTROL_BAND_HZ, ProofMassActuator
from ..structures import MeasuredStructure, as_structure
from ..uncertainty import ActuatorUncertainty
from .results import PeakReduction, Resonance

__all__ = ["FRDNyquist", "FRDPeakReduction", "MeasuredLoop", "frd_closed_loop", "frd_open_loop",
           "frd_peak_reduction", "out_of_band", "refined_grid", "nyquist_from",
           "winding_points", "controller_rhp", "peak_refine", "kjw", "frd_out", "loop_inputs"]

#: Largest phase step (rad) of psi between evaluation points before refinement.
_MAX_STEP = math.pi / 4
#: Refinement rounds (each halves the offending intervals in log w).
_REFINE_ROUNDS = 8
#: Out-of-band grid: points per decade, and extension (decades) past the loop's features.
_OOB_PER_DECADE = 100
_OOB_DECADES = 3.0
#: Frequencies per chunk of the (grid point x frequency) evaluation.
_CHUNK = 256


def _measured(structure) -> MeasuredStructure:
    st = as_structure(structure)
    if not isinstance(st, MeasuredStructure):
        raise ParameterError(f"structure = {structure!r}; allowed: measured data "
                             "(control.FrequencyResponseData or MeasuredStructure)")
    return st


def kjw(K: ct.StateSpace, w) -> np.ndarray:
    """K(j w) at many frequencies (balanced, one batched solve)."""
    A, B, C, D = controller_matrices(K)
    w = np.asarray(w, dtype=float)
    if A.shape[0] == 0:
        return np.full(w.shape, complex(D[0, 0]))
    A, B, C, _ = balance_states(A, B, C)
    n = A.shape[0]
    flat = w.ravel()
    out = np.empty(flat.size, dtype=complex)
    for i in range(0, flat.size, 4096):
        wi = flat[i:i + 4096]
        M = 1j * wi[:, None, None] * np.eye(n) - A
        x = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (wi.size, n, 1)))
        out[i:i + wi.size] = (C @ x)[:, 0, 0] + D[0, 0]
    return out.reshape(w.shape)


class MeasuredLoop:
    """The measured loop: data, interpolation of G, exact actuator + controller terms."""

    def __init__(self, frd, K, actuator, uncertainty):
        frd = getattr(frd, "frd", frd)   # a MeasuredStructure or its data
        self.frd = frd
        self.w = np.asarray(frd.omega, dtype=float)
        self.G = np.asarray(frd.frdata)[0, 0].astype(complex)
        x = np.log(self.w)
        self._x = x
        self._re = CubicSpline(x, self.G.real)
        self._im = CubicSpline(x, self.G.imag)
        self.K = K
        self.m0 = actuator.mass
        self.k0 = actuator.stiffness
        self.c0 = actuator.damping
        self.ke = uncertainty.stiffness
        self.ce = uncertainty.damping
        self.Kdata = kjw(K, self.w)

    def g_at(self, w) -> np.ndarray:
        """G at w (rad/s): the data where measured, cubic in log w in between."""
        w = np.asarray(w, dtype=float)
        x = np.clip(np.log(w), self._x[0], self._x[-1])
        return self._re(x) + 1j * self._im(x)

    def terms(self, w, G=None, Kj=None):
        """(F_0, F_k, F_c) of eq (F2) at w (rad/s)."""
        w = np.asarray(w, dtype=float)
        G = self.g_at(w) if G is None else G
        Kj = kjw(self.K, w) if Kj is None else Kj
        s = 1j * w
        P0 = self.m0 * s * s + self.c0 * s + self.k0
        F0 = 1.0 + G * self.m0 * (Kj * s * s + self.c0 * s + self.k0) / P0
        common = (1.0 + self.m0 * G) / P0
        return F0, self.ke * common, self.ce * s * common

    def psi(self, w, dk, dc, G=None, Kj=None, controlled=True):
        """Return difference 1 + G H(Delta) (eq F1); shapes of dk, dc broadcast against w."""
        w = np.asarray(w, dtype=float)
        G = self.g_at(w) if G is None else G
        s = 1j * w
        k = self.k0 + np.asarray(dk, dtype=float)[..., None] * self.ke
        c = self.c0 + np.asarray(dc, dtype=float)[..., None] * self.ce
        P = self.m0 * s * s + c * s + k
        if controlled:
            Kj = kjw(self.K, w) if Kj is None else Kj
            num = Kj * s * s + c * s + k
        else:
            num = c * s + k
        return 1.0 + G * self.m0 * num / P

    def response(self, w, dk, dc, G=None, Kj=None, controlled=True):
        """f -> a_1 with (controlled) and without control, T = G / psi (eq F1)."""
        G = self.g_at(w) if G is None else G
        return G / self.psi(w, dk, dc, G=G, Kj=Kj, controlled=controlled)


def _beta_w(loop: MeasuredLoop, w, Kj):
    """Per-frequency passivity margin beta(w) (largest box scaling with Re Z_a >= 0)."""
    im_over_w = Kj.imag / w
    L0 = im_over_w * (loop.k0 - loop.m0 * w * w) + (loop.m0 - Kj.real) * loop.c0
    den = np.abs(im_over_w * loop.ke) + np.abs((loop.m0 - Kj.real) * loop.ce)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(den > 0, L0 / np.where(den > 0, den, 1.0), np.inf)
    return np.where(L0 < 0, -np.inf, b)


def _smallgain_alpha(loop: MeasuredLoop, w, Kj, g_bound, limit):
    """Largest box scaling with g_bound max_Delta |H(j w; Delta)| < 1 (-inf if none)."""
    m0 = loop.m0
    w2 = w * w
    with np.errstate(divide="ignore", invalid="ignore"):
        need = m0 * np.abs(Kj - m0) * w2 * g_bound / (1.0 - g_bound * m0)
    if g_bound * m0 >= 1.0:
        return np.full(w.shape, -np.inf)

    def dist(a):
        klo, khi = loop.k0 - a * loop.ke, loop.k0 + a * loop.ke
        clo = np.maximum(loop.c0 - a * loop.ce, 0.0)
        p = m0 * w2
        dx = np.maximum(np.maximum(klo - p, p - khi), 0.0)
        return np.hypot(dx, w * clo)

    ok0 = dist(np.zeros_like(w)) > need
    lo = np.zeros_like(w)
    hi = np.full(w.shape, float(limit))
    full = dist(hi) > need
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        good = dist(mid) > need
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    out = np.where(full, float(limit), lo)
    return np.where(ok0, out, -np.inf)


def _pole_mags(loop: MeasuredLoop):
    A = controller_matrices(loop.K)[0]
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
    mags = list(np.abs(lam[np.abs(lam) > 0]))
    for a in (-1.0, 0.0, 1.0):
        k = loop.k0 + a * loop.ke
        if k > 0:
            mags.append(math.sqrt(k / loop.m0))
    return np.asarray(mags)


def out_of_band(loop: MeasuredLoop, limit: float):
    """Coverage margin below and above the data, and where it is smallest."""
    no_unc = loop.ke == 0 and loop.ce == 0
    if no_unc or not math.isfinite(limit):
        limit = 1.0  # without uncertainty every box is the nominal actuator: a flag only
    w1, w2 = float(loop.w[0]), float(loop.w[-1])
    mags = _pole_mags(loop)
    lo_ext = min(w1, mags.min()) * 10.0 ** (-_OOB_DECADES)
    hi_ext = max(w2, mags.max()) * 10.0 ** _OOB_DECADES
    out = {}
    g1 = float(abs(loop.G[0]))
    for region, a, b in (("below", lo_ext, w1), ("above", w2, hi_ext)):
        n = max(16, int(_OOB_PER_DECADE * math.log10(b / a)))
        w = np.geomspace(a, b, n)
        feats = mags[(mags > a) & (mags < b)]
        w = np.unique(np.concatenate([w, feats, feats * 0.999, feats * 1.001]))
        w = w[(w > a) & (w < b)] if region == "below" else w[(w > a) & (w <= b)]
        Kj = kjw(loop.K, w)
        beta = np.minimum(_beta_w(loop, w, Kj), limit)
        if region == "below":
            sg = _smallgain_alpha(loop, w, Kj, g1, limit)
            cov = np.maximum(beta, sg)
        else:
            cov = beta
        i = int(np.argmin(cov))
        out[region] = (float(cov[i]), float(w[i]), float(a), float(b))
    # w -> inf: L -> m0 C_K B_K + (m0 - D_K) c (the passivity limit)
    A, B, C, D = controller_matrices(loop.K)
    cb = float((C @ B)[0, 0]) if A.shape[0] else 0.0
    d = float(D[0, 0])
    L0 = loop.m0 * cb + (loop.m0 - d) * loop.c0
    Lc = abs((loop.m0 - d) * loop.ce)
    b_inf = -math.inf if L0 < 0 else (min(L0 / Lc, limit) if Lc > 0 else limit)
    if b_inf < out["above"][0]:
        out["above"] = (b_inf, math.inf, out["above"][2], math.inf)
    if no_unc:
        out = {k: ((math.inf if c[0] >= 0 else -math.inf),) + c[1:] for k, c in out.items()}
    return out


# ---------------------------------------------------------------------------- Nyquist


@dataclass(frozen=True)
class FRDNyquist:
    """The Nyquist test of the measured loop with the nominal actuator (eq F3).

    Attributes
    ----------
    open_loop_unstable : int
        Right-half-plane poles of psi = 1 + G H: the controller's (the structure is
        assumed stable and the actuator has c > 0).
    phase_change : float
        Delta arg psi(j w) over w from 0 to infinity, in units of pi (data band unwrapped,
        out-of-band ends by principal values).
    closed_loop_unstable : int
        Z = P_K - phase change / pi, rounded.
    resolved : bool
        Every phase step on the (refined) grid is below pi/2 and Z is close to an integer.
    max_phase_step : float
        Largest phase step (rad) between evaluation points after refinement.
    n_points : int
        Evaluation points in the data band (measured plus refined).
    """

    open_loop_unstable: int
    phase_change: float
    closed_loop_unstable: int
    resolved: bool
    max_phase_step: float
    n_points: int

    @property
    def stable(self) -> bool:
        """Z = 0 and the phase is resolved."""
        return bool(self.resolved and self.closed_loop_unstable == 0)


def refined_grid(loop: MeasuredLoop, dk=0.0, dc=0.0):
    """Evaluation grid (rad/s) and psi on it, with intervals of large phase steps refined."""
    w = loop.w.copy()
    G = loop.G.copy()
    p = loop.psi(w, dk, dc, G=G, Kj=loop.Kdata)
    for _ in range(_REFINE_ROUNDS):
        step = np.abs(np.angle(p[1:] / p[:-1]))
        bad = np.flatnonzero(step > _MAX_STEP)
        if bad.size == 0:
            break
        wm = np.sqrt(w[bad] * w[bad + 1])
        pm = loop.psi(wm, dk, dc)
        w = np.concatenate([w, wm])
        p = np.concatenate([p, pm])
        order = np.argsort(w)
        w, p = w[order], p[order]
    return w, p


def controller_rhp(K: ct.StateSpace) -> int:
    A = controller_matrices(K)[0]
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
    if lam.size == 0:
        return 0
    scale = max(1.0, float(np.abs(lam).max()))
    axis = np.abs(lam.real) <= 1e-10 * np.maximum(np.abs(lam), 1e-300) + 1e-13 * scale
    if np.any(axis):
        j = int(np.flatnonzero(axis)[0])
        raise ParameterError(
            f"the controller has a pole on the imaginary axis ({lam[j]:.6g} rad/s); the "
            "Nyquist test on measured data needs a controller without imaginary-axis poles")
    return int(np.count_nonzero(stability_margin(lam[:, None]) >= 0))


def nyquist_from(p, w, P_K):
    """Nyquist result from psi on the refined data grid (ends by principal arguments)."""
    steps = np.angle(p[1:] / p[:-1])
    inner = float(np.sum(steps))
    # out-of-band: principal values, psi(0) > 0 and psi(inf) > 0
    total = (float(np.angle(p[0])) - 0.0) + inner + (0.0 - float(np.angle(p[-1])))
    z = P_K - total / math.pi
    zr = int(round(z))
    max_step = float(np.max(np.abs(steps))) if steps.size else 0.0
    resolved = bool(max_step < math.pi / 2 and abs(z - zr) < 1e-3)
    return FRDNyquist(P_K, total / math.pi, zr, resolved, max_step, int(w.size))


def winding_points(loop: MeasuredLoop, w, fk, fc, P_K):
    """Z at many (Delta_k, Delta_c) on the grid w (refining points whose steps are large)."""
    G = loop.g_at(w)
    Kj = kjw(loop.K, w)
    Z = np.empty(fk.size)
    for i in range(0, fk.size, _CHUNK):
        sl = slice(i, min(i + _CHUNK, fk.size))
        p = loop.psi(w, fk[sl], fc[sl], G=G, Kj=Kj)
        steps = np.angle(p[:, 1:] / p[:, :-1])
        total = np.angle(p[:, 0]) + steps.sum(axis=1) - np.angle(p[:, -1])
        Z[sl] = P_K - total / math.pi
        for j in np.flatnonzero(np.abs(steps).max(axis=1) >= _MAX_STEP * 2):
            ww, pp = refined_grid(loop, fk[sl][j], fc[sl][j])
            Z[i + j] = nyquist_from(pp, ww, P_K).closed_loop_unstable
    return np.rint(Z).astype(int)


def peak_refine(w, Tol, Tcl, i):
    """Open-loop peak between the samples: local quadratics of 1/T_ol and 1/T_cl in w.

    Near a lightly damped resonance 1/T_ol ~ (w_r^2 - w^2 + 2 j zeta w_r w) / R is a
    quadratic in w, so a least-squares quadratic through the 5 samples around the sampled
    maximum ``i`` locates the peak between samples (and 1/T_cl, smooth there, is
    evaluated at the same frequency). Vectorized over the leading axes of ``Tol``, ``Tcl``
    (last axis: the frequencies ``w``); ``i`` has the leading shape. Returns (w_peak,
    |T_ol|, |T_cl|) at the peak; at a band edge the sample itself.
    """
    m = w.size
    i = np.asarray(i)
    take = np.take_along_axis
    s_ol = np.abs(take(Tol, i[..., None], -1)[..., 0])
    s_cl = np.abs(take(Tcl, i[..., None], -1)[..., 0])
    if m < 5:
        return w[i], s_ol, s_cl
    lo = np.clip(i - 2, 0, m - 5)
    idx = lo[..., None] + np.arange(5)
    x = w[idx] / w[i][..., None] - 1.0
    V = np.stack([np.ones_like(x), x, x * x], axis=-1)  # (..., 5, 3)
    Vh = np.swapaxes(V, -1, -2)
    N = Vh @ V
    out = []
    for T in (Tol, Tcl):
        y = 1.0 / take(T, idx, -1)
        c = np.linalg.solve(N, (Vh @ y[..., None]))[..., 0]  # (..., 3) complex
        out.append(c)
    c_ol, c_cl = out
    x_lo = w[np.maximum(i - 1, 0)] / w[i] - 1.0
    x_hi = w[np.minimum(i + 1, m - 1)] / w[i] - 1.0
    t = np.linspace(0.0, 1.0, 81)
    xs = x_lo[..., None] + (x_hi - x_lo)[..., None] * t
    q = c_ol[..., :1] + c_ol[..., 1:2] * xs + c_ol[..., 2:3] * xs * xs
    j = np.argmin(np.abs(q), axis=-1)
    xb = take(xs, j[..., None], -1)[..., 0]
    g_ol = 1.0 / np.abs(c_ol[..., 0] + c_ol[..., 1] * xb + c_ol[..., 2] * xb * xb)
    g_cl = 1.0 / np.abs(c_cl[..., 0] + c_cl[..., 1] * xb + c_cl[..., 2] * xb * xb)
    edge = (i == 0) | (i == m - 1) | ~np.isfinite(g_ol) | ~np.isfinite(g_cl) | (g_ol < s_ol)
    return (np.where(edge, w[i], w[i] * (1.0 + xb)), np.where(edge, s_ol, g_ol),
            np.where(edge, s_cl, g_cl))


def _band_peaks(f, T):
    """Local maxima of |T| (indices) on the data grid, the highest always included."""
    g = np.abs(T)
    idx = [i for i in range(1, g.size - 1) if g[i] >= g[i - 1] and g[i] > g[i + 1]]
    top = int(np.argmax(g))
    if top not in idx:
        idx.append(top)
    return sorted(idx)


@dataclass(frozen=True)
class FRDPeakReduction(PeakReduction):
    """:class:`~hinf_casadi.PeakReduction` computed from measured data (eq F1).

    Peaks are located between the measured points by local quadratics of 1/T through the
    five samples around each sampled maximum (exact for an isolated lightly damped mode);
    ``peak_to_peak_db`` is taken over the data range, not over 1 Hz - 100 kHz;
    ``max_pole_real`` is ``nan`` (no poles without a model) and ``stable`` comes from the
    Nyquist test of the measured loop.

    Attributes
    ----------
    reduction_db, efficiency_percent, peak_frequency_hz : float
        As in :class:`~hinf_casadi.PeakReduction`, from the data.
    open_loop_gain, closed_loop_gain, stable, max_pole_real : float or bool
        As in PeakReduction; ``max_pole_real`` is ``nan``.
    band, resonances, peak_to_peak_db, closed_loop_peak_hz : tuple or float
        As in PeakReduction, over the data range.
    frequency_range_hz : tuple of float
        The data's (f1, f2) in Hz.
    nyquist : FRDNyquist or None
        The Nyquist test that decided ``stable``.
    coverage_ok : bool
        The out-of-band arguments (module docstring, (a) or (b)) hold for the nominal
        actuator; otherwise ``stable`` is False (undetermined).
    """

    frequency_range_hz: tuple = (math.nan, math.nan)
    nyquist: object = None
    coverage_ok: bool = True

    @property
    def data_based(self) -> bool:
        """Always True: computed from measured FRF values."""
        return True

    def summary(self) -> str:
        """The reduction line of :class:`PeakReduction`, labelled data-based with its range."""
        f1, f2 = self.frequency_range_hz
        head = f"data-based over {f1:.4g}-{f2:.4g} Hz: "
        if not self.coverage_ok:
            return head + ("stability undetermined (the data do not cover a frequency where "
                           "the actuator + controller could destabilize a structure); "
                           f"open-loop peak at {self.peak_frequency_hz:.1f} Hz")
        if not self.stable:
            return head + (f"UNSTABLE by the Nyquist test (Z = "
                           f"{self.nyquist.closed_loop_unstable}); open-loop peak at "
                           f"{self.peak_frequency_hz:.1f} Hz")
        return head + super().summary()


def loop_inputs(controller, actuator, uncertainty):
    if not isinstance(actuator, ProofMassActuator):
        raise TypeError(f"actuator must be a ProofMassActuator, got {type(actuator).__name__}")
    if not isinstance(uncertainty, ActuatorUncertainty):
        raise TypeError(
            f"uncertainty must be an ActuatorUncertainty, got {type(uncertainty).__name__}")
    return as_controller(controller, ninputs=1, noutputs=1)


def frd_peak_reduction(controller, *, structure, actuator: ProofMassActuator,
                       band=CONTROL_BAND_HZ) -> FRDPeakReduction:
    """Reduction at the open-loop peak (Table 2/3 metric) from a measured FRF.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u = K a_1 (positive feedback).
    structure : MeasuredStructure or control.FrequencyResponseData
        Driving-point accelerance at the actuator point ((m/s^2)/N, omega in rad/s).
    actuator : ProofMassActuator
        The actual actuator.
    band : (float, float)
        Band in Hz for the peaks (inside the data range).

    Returns
    -------
    FRDPeakReduction
        ``T_cl / T_ol = (1 + G H_pass) / (1 + G H_K)`` at every open-loop peak of the
        data in the band (eq F1); unstable or undetermined loops give ``nan`` dB.
    """
    frd = _measured(structure).frd
    K = loop_inputs(controller, actuator, ActuatorUncertainty(0.0, 0.0))
    f1, f2 = v.band_hz(band)
    loop = MeasuredLoop(frd, K, actuator, ActuatorUncertainty(0.0, 0.0))
    f = loop.w / (2 * math.pi)
    inband = (f >= f1) & (f <= f2)
    if np.count_nonzero(inband) < 3:
        raise ParameterError(
            f"band = ({f1!r}, {f2!r}) Hz holds {np.count_nonzero(inband)} of the data's "
            f"frequencies ({f[0]:.4g}-{f[-1]:.4g} Hz); allowed: a band inside the data with "
            ">= 3 points")
    P_K = controller_rhp(K)
    oob = out_of_band(loop, 1.0)
    cover = min(oob["below"][0], oob["above"][0]) >= 0.0
    w, p = refined_grid(loop)
    nyq = nyquist_from(p, w, P_K)
    stable = bool(cover and nyq.stable)
    T_ol = loop.response(loop.w, 0.0, 0.0, G=loop.G, controlled=False)
    T_cl = loop.response(loop.w, 0.0, 0.0, G=loop.G, Kj=loop.Kdata)
    fb, tol, tcl = f[inband], T_ol[inband], T_cl[inband]
    idx = _band_peaks(fb, tol)
    top = max(idx, key=lambda i: abs(tol[i]))
    fpk, gol = float(fb[top]), float(abs(tol[top]))
    if not stable:
        res = tuple(Resonance(float(fb[i]), float(abs(tol[i])), math.nan, math.nan) for i in idx)
        return FRDPeakReduction(math.nan, math.nan, fpk, gol, math.nan, False, math.nan,
                                (f1, f2), res, frequency_range_hz=(float(f[0]), float(f[-1])),
                                nyquist=nyq, coverage_ok=bool(cover))
    wb = 2 * math.pi * fb
    shape = (len(idx), tol.size)
    wp, gp_ol, gp_cl = peak_refine(wb, np.broadcast_to(tol, shape), np.broadcast_to(tcl, shape),
                                    np.asarray(idx))
    res = tuple(Resonance(float(wq / (2 * math.pi)), float(a), float(b), 20 * math.log10(b / a))
                for wq, a, b in zip(wp, gp_ol, gp_cl, strict=True))
    fpk = float(wp[idx.index(top)] / (2 * math.pi))
    gol = float(gp_ol[idx.index(top)])
    main = res[idx.index(top)]
    db = main.reduction_db
    # peak to peak over the data range, each maximum refined between the samples
    iol, jcl = np.argmax(np.abs(T_ol)), np.argmax(np.abs(T_cl))
    g_ol = peak_refine(loop.w, T_ol[None], T_cl[None], np.array([iol]))[1][0]
    w_cl, g_cl, _ = peak_refine(loop.w, T_cl[None], T_ol[None], np.array([jcl]))
    p2p = 20 * math.log10(float(g_cl[0]) / float(g_ol))
    return FRDPeakReduction(db, 100.0 * (1.0 - 10 ** (db / 20)), fpk, gol,
                            main.closed_loop_gain, True, math.nan, (f1, f2), res, p2p,
                            float(w_cl[0] / (2 * math.pi)),
                            frequency_range_hz=(float(f[0]), float(f[-1])),
                            nyquist=nyq, coverage_ok=True)


def frd_out(frd, values, name):
    return ct.frd(np.asarray(values).reshape(1, 1, -1), np.asarray(frd.omega, dtype=float),
                  inputs="f", outputs="a_1", name=name)


def frd_closed_loop(controller, *, structure, actuator: ProofMassActuator):
    """Predicted closed-loop FRF f -> a_1 at the measured frequencies, T = G / (1 + G H) (F1).

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u = K a_1.
    structure : MeasuredStructure or control.FrequencyResponseData
        Driving-point accelerance.
    actuator : ProofMassActuator
        The actual actuator (e.g. ``uncertainty.actual(nominal, dk, dc)``).

    Returns
    -------
    control.FrequencyResponseData
        Only meaningful if the loop is stable (:func:`frd_peak_reduction` tells).
    """
    frd = _measured(structure).frd
    K = loop_inputs(controller, actuator, ActuatorUncertainty(0.0, 0.0))
    loop = MeasuredLoop(frd, K, actuator, ActuatorUncertainty(0.0, 0.0))
    return frd_out(frd, loop.response(loop.w, 0.0, 0.0, G=loop.G, Kj=loop.Kdata),
                    "closed_loop_frd")


def frd_open_loop(structure, actuator: ProofMassActuator):
    """Uncontrolled FRF f -> a_1 with the passive actuator mounted, at the measured frequencies.

    Parameters
    ----------
    structure : MeasuredStructure or control.FrequencyResponseData
        Driving-point accelerance of the bare structure.
    actuator : ProofMassActuator
        The actual actuator (its proof mass rides on the suspension).

    Returns
    -------
    control.FrequencyResponseData
    """
    frd = _measured(structure).frd
    K0 = ct.ss([], [], [], [[0.0]])
    loop = MeasuredLoop(frd, K0, actuator, ActuatorUncertainty(0.0, 0.0))
    return frd_out(frd, loop.response(loop.w, 0.0, 0.0, G=loop.G, controlled=False),
                    "open_loop_frd")


