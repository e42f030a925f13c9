"""The damping limit: the most worst-case added damping a passive actuator loop can give.

:func:`damping_limit` answers "how much damping can *any* controller add over a band,
for every actuator of the error box (eq 10), while the actuator + controller stays
passive (or within the structure's own damping floor)?" -- the yardstick every design
is compared with (:meth:`DampingLimit.fraction`: "this design reaches x % of the best
known").

Formulation (what is linear in what)
------------------------------------
With u = K a (positive feedback, the paper's Fig. 4(b)), eqs (1)-(2) give the
driving-point impedance of the actuator + controller at the attachment point
(:mod:`hinf_casadi.robust.passivity`), for the actual stiffness k and damping c of the
box,

    Z_a(j w) = m0 s (c s + k) / P(s) + g(s) K(j w),   g = m0 s^3 / P,  P = m0 s^2 + c s + k.

The controller's input is the motion of the structure, not a signal inside the
actuator, so there is no loop to close: **Z_a is affine in K(j w)** at each frequency
and box point, and Re Z_a = Re(m0 s (c s + k) / P) + Re(g) Re K - Im(g) Im K is
**linear in the coefficients x** of K = sum_i x_i phi_i over a fixed stable basis
phi_i. No Youla parametrization is needed. For the sampled controller the
fundamental-harmonic response is K_eff(j w) = K_d(e^{j w T}) M(j w), with
M = ZOH x delay x filters (:meth:`hinf_casadi.sampling.Sampled.multiplier`), again
linear in the coefficients of K_d.

The linear program (scipy.optimize.linprog, HiGHS) over (x, t):

* maximize t subject to Re Z_a(j w_i; k, c) >= t at in-band grid frequencies and box
  points (the worst-case added damping; the objective of
  :class:`~hinf_casadi.AddedDamping`);
* Re Z_a(j w; k, c) >= -floor(f) at every grid frequency up to well beyond the basis'
  (and, sampled, many multiples of fs: K_d is periodic, M is not), with
  floor = ``structure_damping_ns_per_m`` above ``above_hz`` and 0 below it (``above_hz``
  None: the floor everywhere). Where the floor is 0 the constraint is L(w; k, c) >= 0
  (the sign of Re Z_a, affine in (Delta_k, Delta_c)), so the four corners are exact;
  where it is positive, and in the band, the box is imposed by **cutting planes**: the
  exact worst point of the box at each frequency (the closed-form edge minimum of
  :func:`~hinf_casadi.robust.added_damping_bounds`) is added as a row wherever the
  current solution violates it, until none does. Passivity rows use the box scaled by
  1 + ``BOX_MARGIN`` so that the rechecked controller keeps a margin between grid points;
* sampled, the **alias terms**: at fold frequencies f <= fs/2 with a positive floor,
  Re Z_a + floor - alias(f) |K_d|^2 >= 0 (every alias harmonic given exactly its floor,
  :func:`hinf_casadi.robust.sampled.alias_coefficients`; the row the design's NLP carries,
  :mod:`hinf_casadi.synthesis.implemented`). The constraint is convex (|K_d|^2 is convex
  in x) and is imposed by tangent cuts |u|^2 >= 2 Re(conj(u*) u) - |u*|^2 at the current
  solution wherever it is violated: an outer approximation, tightened round by round;
  the recheck's repair scaling removes what is left (the slack is concave in the
  scaling);
* continuous time: the feed-through D_K >= 0 (a positive added mass; D_K < 0 is an
  active negative mass, not passive at s -> infinity) and rows at w -> 0 and w -> inf.

Rows are in N s/m, columns are normalized. After each solve the controller is
evaluated on a 4x denser grid and, between its points, at the Brent-refined local
minima of the floor slack; frequencies where the floor is violated are added to the
LP's grid and it is solved again. Sign rows ask L / m0 >= ``SIGN_MARGIN``.

Conditioning. Neighbouring sections of a basis are nearly dependent (the normalized
columns of the sampled rows have a condition number of ~1e16), and the LP's optimum is
built from huge, cancelling coefficients in them. Solved over the plain coefficients,
HiGHS leaves row violations of ~5e-3 N s/m, and a bound on the coefficients (which
keeps them resolvable) costs value (66.1 instead of 71 N s/m at 10 kHz). So the LP is
solved in **orthonormal coordinates** (:class:`_LP`): the column-normalized rows of the
base grid are factored An = U S V^T, the LP's variables are z = S V^T x_n (the rows are
U z, orthonormal columns: a bound on |z_i| bounds what the rows see, not the
cancellation), and directions with S_i < ``rcond`` S_0 (no effect on any row to working
precision) are dropped. With a DSP the coordinates are bounded,
|z_i| <= :data:`SAMPLED_COEFFICIENT_BOUND` (the low-frequency rows, where L has the
factor k / w in front of Im K_eff, are otherwise unresolvable); in continuous time they
are not. Rows are generated (the LP is solved over a working set and every violated row
is added). What the LP's accuracy leaves is removed by a final exact repair: Re Z_a (and
L) of lam K is the convex combination of those of K and of K = 0, and K = 0 is strictly
passive (L / m0 = c > 0, Re Z_a + floor > 0), so scaling K by
lam = s0 / (s0 - s_min) < 1 at the refined worst frequency removes a violation
(:attr:`DampingLimit.repair_scale`, typically 0.99-1). ``rcond`` trades value against
that accuracy: with 185 functions, 1e-12 gives 71.4 N s/m at 10 kHz (repair 1.0) and
178.9 at 20 kHz, where near-DC sign rows lose ~0.02 N s/m to the rounding of the
cancelling coefficients and the repair costs 5 % (LP 188.7); 1e-11 gives 70.8 and 187.1
(repair 1.0).

Bases
-----
Continuous time (:class:`LimitBasis` defaults): the feed-through D >= 0 plus
second-order sections w_p (s + zeta w_p) / (s^2 + 2 zeta w_p s + w_p^2) and
w_p w_d / (...) (the modal pair, w_d = w_p sqrt(1 - zeta^2)) at ``n_sections``
log-spaced frequencies from 1 Hz to 50 kHz: 121 functions.
Sampled: FIR taps z^-i, i < ``n_taps``, plus discrete modal sections with poles
e^{s_p T} (s_p the continuous section poles, frequencies up to ``0.45 fs``).

What the value is
-----------------
:attr:`DampingLimit.ns_per_m` is the **best value found**, recomputed from the
returned controller (continuous: the exact worst case over the box on a refined grid,
:meth:`~hinf_casadi.PassivityReport.min_added_damping`; sampled: the exact box minimum
at every frequency of a 4x denser grid, with Brent refinement), **not an upper
bound**: a richer basis raises it (every basis function of a coarser basis that is
also in the richer one keeps its solution feasible; exactly so without a coordinate
bound and with ``rcond`` small, up to the repair and the LP's accuracy otherwise), and
no claim is made that a controller outside the basis cannot do better.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import control as ct
import numpy as np
import scipy.linalg as sl
from scipy import optimize
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from .. import _validate as v
from .._result import Result
from ..exceptions import ParameterError, SynthesisError
from ..lft import balance_states, controller_matrices, is_stable
from ..models import DAMPING_BAND_HZ, ProofMassActuator
from ..robust import passivity
from ..robust.margin import refine_local_minima
from ..robust.passivity import _worst_on_box
from ..robust.report import readonly
from ..sampling import Sampled
from ..uncertainty import ActuatorUncertainty
from .implemented import _local_minima, _refine, alias_weight

__all__ = ["DampingLimit", "LimitBasis", "damping_limit", "worst_in_band", "controller_response",
           "BOX_MARGIN", "SIGN_MARGIN", "SAMPLED_COEFFICIENT_BOUND"]

#: passivity / floor rows use the box scaled by 1 + BOX_MARGIN (a margin between grid points)
BOX_MARGIN = 0.01
#: sign rows (where the floor is 0) ask L / m0 >= SIGN_MARGIN N s/m at the grid points
SIGN_MARGIN = 5e-3
#: a cutting plane is added where the LP's solution violates the box by more than this
#: (relative to max(1, |value|))
CUT_RTOL = 1e-5
#: a floor violation below this (N s/m) on the recheck counts as met
FLOOR_ATOL = 1e-6
#: an alias term alias(f) |K_eff|^2 below this (N s/m) is rounding: the sign rows decide
#: passivity there
ALIAS_ATOL = 1e-9
#: cutting-plane rounds at most
MAX_ROUNDS = 25
#: default bound of a sampled basis' LP coordinates (orthonormal units: N s/m of the rows)
SAMPLED_COEFFICIENT_BOUND = 1e4
#: a row outside the LP's working set enters it when violated by more than this
#: (relative to max(1, |t|))
_GEN_RTOL = 1e-9
#: states of a controller evaluated together (memory of the batched solve)
_CHUNK = 256


@dataclass(frozen=True)
class LimitBasis:
    """The stable basis of :func:`damping_limit` (richer: higher value, slower).

    Parameters
    ----------
    n_sections : int
        Second-order sections per damping ratio (>= 1). Default 60.
    zetas : tuple of float
        Damping ratios of the sections, each in (0, 1). Default (0.5,).
    f_min_hz, f_max_hz : float
        Lowest and highest section frequency in Hz. Defaults 1 Hz and 50 kHz; with a
        DSP the highest is capped at ``0.45 fs``.
    n_taps : int
        Sampled only: FIR taps z^0 ... z^-(n_taps - 1) (>= 1). Default 16.
    points_per_decade : int
        Density of the LP's frequency grid (>= 20). Default 100.
    n_images : int
        Sampled only: the grid covers f up to ``n_images`` x fs (>= 2). Default 20.
    coefficient_bound : float or None
        Bound (> 0) on each of the LP's coordinates: orthonormal ones (module
        docstring, N s/m of the rows), or the column-normalized coefficients with
        ``rcond=None``. It keeps the sampled LP resolvable. Default None: unbounded in
        continuous time, :data:`SAMPLED_COEFFICIENT_BOUND` with a DSP.
    rcond : float or None
        In (0, 1): the LP is solved in orthonormal coordinates of the basis' columns,
        dropping directions whose singular value is below ``rcond`` times the largest
        (default 1e-12). None: over the column-normalized coefficients.

    Attributes
    ----------
    n_sections, zetas, f_min_hz, f_max_hz, n_taps, points_per_decade, n_images
        As given.
    coefficient_bound, rcond : float or None
        As given.
    """

    n_sections: int = 60
    zetas: tuple = (0.5,)
    f_min_hz: float = 1.0
    f_max_hz: float = 5e4
    n_taps: int = 16
    points_per_decade: int = 100
    n_images: int = 20
    coefficient_bound: float | None = None
    rcond: float | None = 1e-12

    def __post_init__(self):
        object.__setattr__(self, "n_sections",
                           v.integer("basis.n_sections", self.n_sections, 1, 2000))
        try:
            zetas = tuple(float(z) for z in self.zetas)
        except TypeError:
            raise ParameterError(f"basis.zetas = {self.zetas!r}; allowed: a sequence of "
                                 "damping ratios in (0, 1)") from None
        if not zetas:
            raise ParameterError("basis.zetas = (); allowed: at least one damping ratio in "
                                 "(0, 1)")
        for z in zetas:
            v.in_range("basis.zetas[i]", z, 0.0, 1.0, lo_open=True, hi_open=True)
        object.__setattr__(self, "zetas", zetas)
        lo = v.positive("basis.f_min_hz", self.f_min_hz, "Hz")
        hi = v.positive("basis.f_max_hz", self.f_max_hz, "Hz")
        if hi <= lo:
            raise ParameterError(f"basis.f_max_hz = {hi!r} Hz; allowed range: > f_min_hz = "
                                 f"{lo!r} Hz")
        object.__setattr__(self, "f_min_hz", lo)
        object.__setattr__(self, "f_max_hz", hi)
        object.__setattr__(self, "n_taps", v.integer("basis.n_taps", self.n_taps, 1, 4096))
        object.__setattr__(self, "points_per_decade",
                           v.integer("basis.points_per_decade", self.points_per_decade, 20,
                                     5000))
        object.__setattr__(self, "n_images", v.integer("basis.n_images", self.n_images, 2, 1000))
        if self.coefficient_bound is not None:
            object.__setattr__(self, "coefficient_bound", v.positive(
                "basis.coefficient_bound", self.coefficient_bound))
        if self.rcond is not None:
            object.__setattr__(self, "rcond", v.in_range("basis.rcond", self.rcond, 0.0, 1.0,
                                                         lo_open=True, hi_open=True))

    def bound_for(self, dsp: Sampled | None = None) -> float | None:
        """The coefficient bound used with ``dsp`` (None: unbounded).

        Parameters
        ----------
        dsp : Sampled or None
            The chain (None: continuous time).

        Returns
        -------
        float or None
        """
        if self.coefficient_bound is not None:
            return self.coefficient_bound
        return None if dsp is None else SAMPLED_COEFFICIENT_BOUND

    def size(self, dsp: Sampled | None = None) -> int:
        """Number of basis functions (continuous: 1 + 2 sections; sampled: taps + 2 sections).

        Parameters
        ----------
        dsp : Sampled or None
            The chain (None: continuous time).

        Returns
        -------
        int
        """
        n_sec = 2 * self.n_sections * len(self.zetas)
        return (1 if dsp is None else self.n_taps) + n_sec

    def describe(self, dsp: Sampled | None = None) -> str:
        """One line, e.g. ``121 functions: D >= 0 + 60 sections (zeta 0.5) at 1-5e+04 Hz``."""
        hi = self.f_max_hz if dsp is None else min(self.f_max_hz, 0.45 * dsp.fs)
        head = "D >= 0" if dsp is None else f"{self.n_taps} FIR taps"
        z = ", ".join(f"{x:g}" for x in self.zetas)
        return (f"{self.size(dsp)} functions: {head} + {self.n_sections} second-order "
                f"sections per zeta ({z}) at {self.f_min_hz:g}-{hi:.4g} Hz"
                + ("" if dsp is None else " (poles e^{s_p T})"))


# --------------------------------------------------------------------------- the basis


class _Basis:
    """Basis responses K_eff(j w) per unit coefficient and the realization of a solution."""

    def __init__(self, spec: LimitBasis, dsp: Sampled | None, poles=None):
        self.spec, self.dsp = spec, dsp
        self.reals = []
        self.zsections = None
        self.n_head = 1 if dsp is None else spec.n_taps
        if poles is not None and dsp is not None:
            # the given stable discrete poles (|z| < 1) and the feed-through only: pairs as
            # sections (z - re, im) / ((z - re)^2 + im^2), real ones 1 / (z - r)
            self.sections = []
            self.zsections = [(float(p.real), float(p.imag)) for p in poles if p.imag > 0]
            self.reals = [float(p.real) for p in poles if p.imag == 0]
            self.n_head = 1
        elif poles is None:
            hi = spec.f_max_hz if dsp is None else min(spec.f_max_hz, 0.45 * dsp.fs)
            lo = min(spec.f_min_hz, 0.5 * hi)
            self.fp = np.geomspace(lo, hi, spec.n_sections)
            # sections: (wp, zeta) pairs
            self.sections = [(2 * math.pi * f, z) for z in spec.zetas for f in self.fp]
        else:
            # the given stable continuous poles: pairs as sections, real ones first order
            self.sections = [(abs(p), -p.real / abs(p)) for p in poles if p.imag > 0]
            self.reals = [-p.real for p in poles if p.imag == 0]
        n_pairs = len(self.sections) if self.zsections is None else len(self.zsections)
        self.size = self.n_head + 2 * n_pairs + len(self.reals)
        self.dsp_mult = True

    def pole_frequencies_hz(self) -> np.ndarray:
        """Section frequencies in Hz (for the grids)."""
        return np.array([wp / (2 * math.pi) for wp, _ in self.sections])

    def response(self, f: np.ndarray) -> np.ndarray:
        """(nf, size) complex: column i is phi_i's fundamental response at f (Hz)."""
        f = np.asarray(f, dtype=float)
        out = np.empty((f.size, self.size), dtype=complex)
        if self.dsp is None:
            s = 2j * math.pi * f
            out[:, 0] = 1.0
            for j, (wp, z) in enumerate(self.sections):
                den = s * s + 2 * z * wp * s + wp * wp
                wd = wp * math.sqrt(1 - z * z)
                out[:, 1 + 2 * j] = wp * (s + z * wp) / den
                out[:, 2 + 2 * j] = wp * wd / den
            for r, wr in enumerate(self.reals):
                out[:, 1 + 2 * len(self.sections) + r] = wr / (s + wr)
            return out
        T = self.dsp.dt
        zinv = np.exp(-2j * math.pi * f * T)
        for i in range(self.n_head):
            out[:, i] = zinv**i
        z = 1.0 / zinv
        pairs = self._discrete_poles()
        for j, (re, im) in enumerate(pairs):
            det = (z - re) ** 2 + im * im
            out[:, self.n_head + 2 * j] = (z - re) / det
            out[:, self.n_head + 2 * j + 1] = im / det
        for r, zr in enumerate(self.reals):
            out[:, self.n_head + 2 * len(pairs) + r] = 1.0 / (z - zr)
        if not self.dsp_mult:
            return out
        return out * self.dsp.multiplier(f)[:, None]

    def evaluate(self, x: np.ndarray, f: np.ndarray) -> np.ndarray:
        """sum_i x_i phi_i at f (Hz), without forming the whole response matrix."""
        f = np.asarray(f, dtype=float)
        if self.dsp is None:
            out = np.empty(f.size, dtype=complex)
            for i0 in range(0, f.size, 2048):
                out[i0:i0 + 2048] = self.response(f[i0:i0 + 2048]) @ x
            return out
        uniq, inv = np.unique(np.mod(f, self.dsp.fs), return_inverse=True)
        saved, self.dsp_mult = self.dsp, False
        try:
            kd = np.concatenate([self.response(uniq[i0:i0 + 2048]) @ x
                                 for i0 in range(0, uniq.size, 2048)])
        finally:
            self.dsp_mult = True
        return kd[inv] * saved.multiplier(f)

    def _discrete_poles(self):
        if self.zsections is not None:
            return list(self.zsections)
        T = self.dsp.dt
        out = []
        for wp, z in self.sections:
            p = complex(-z * wp, wp * math.sqrt(1 - z * z))
            zp = np.exp(p * T)
            out.append((float(zp.real), float(zp.imag)))
        return out

    def realize(self, x: np.ndarray, keep: np.ndarray) -> ct.StateSpace:
        """The controller sum_i x_i phi_i as a stable StateSpace (only the kept functions)."""
        blocks_a, blocks_b, blocks_c = [], [], []
        if self.dsp is None:
            d = float(x[0])
            for j, (wp, z) in enumerate(self.sections):
                ia, ib = 1 + 2 * j, 2 + 2 * j
                if not (keep[ia] or keep[ib]):
                    continue
                wd = wp * math.sqrt(1 - z * z)
                # x' = A x + B u with A = [[-z wp, wd], [-wd, -z wp]], B = [wp, 0]:
                # x1 = wp (s + z wp) / den u, x2 = -wp wd / den u
                blocks_a.append(np.array([[-z * wp, wd], [-wd, -z * wp]]))
                blocks_b.append(np.array([[wp], [0.0]]))
                blocks_c.append(np.array([[x[ia] * keep[ia], -x[ib] * keep[ib]]]))
            for r, wr in enumerate(self.reals):
                i = 1 + 2 * len(self.sections) + r
                if keep[i]:
                    blocks_a.append(np.array([[-wr]]))
                    blocks_b.append(np.array([[wr]]))
                    blocks_c.append(np.array([[x[i]]]))
            dt = 0
        else:
            taps = np.where(keep[:self.n_head], x[:self.n_head], 0.0)
            d = float(taps[0])
            last = int(np.max(np.flatnonzero(taps), initial=0))
            if last >= 1:
                # shift register: x_i[k+1] = x_{i-1}[k], x_0[k+1] = u[k]; y = sum taps[i] x_{i-1}
                A = np.eye(last, k=-1)
                B = np.zeros((last, 1))
                B[0, 0] = 1.0
                blocks_a.append(A)
                blocks_b.append(B)
                blocks_c.append(taps[1:last + 1].reshape(1, -1))
            pairs = self._discrete_poles()
            for j, (re, im) in enumerate(pairs):
                ia, ib = self.n_head + 2 * j, self.n_head + 2 * j + 1
                if not (keep[ia] or keep[ib]):
                    continue
                # (zI - A)^-1 [1, 0]' = [z - re, im]' / det  with A = [[re, -im], [im, re]]
                blocks_a.append(np.array([[re, -im], [im, re]]))
                blocks_b.append(np.array([[1.0], [0.0]]))
                blocks_c.append(np.array([[x[ia] * keep[ia], x[ib] * keep[ib]]]))
            for r, zr in enumerate(self.reals):
                i = self.n_head + 2 * len(pairs) + r
                if keep[i]:
                    blocks_a.append(np.array([[zr]]))
                    blocks_b.append(np.array([[1.0]]))
                    blocks_c.append(np.array([[x[i]]]))
            dt = self.dsp.dt
        if blocks_a:
            A = sl.block_diag(*blocks_a)
            B = np.vstack(blocks_b)
            C = np.hstack(blocks_c)
        else:
            A, B, C = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
        return ct.ss(A, B, C, [[d]], dt, inputs=["a"], outputs=["u"], name="damping_limit")


def controller_response(K: ct.StateSpace, frequency_hz, dsp: Sampled | None = None):
    """K(j w) (continuous) or K_eff = K_d(e^{j w T}) x the chain (sampled), at f in Hz.

    Evaluated from the realization (exact diagonal balancing, batched solves in chunks);
    a discrete K_d is evaluated once per frequency modulo fs (it is periodic).

    Parameters
    ----------
    K : control.StateSpace
        SISO; discrete with dt = 1/fs when ``dsp`` is given.
    frequency_hz : array_like
        Frequencies in Hz (> 0).
    dsp : Sampled or None
        The chain of a discrete K.

    Returns
    -------
    numpy.ndarray of complex
    """
    return _Response(K, dsp)(frequency_hz)


class _Response:
    """K(j w) or K_eff(j w) of one realization, balanced and split into blocks once.

    (see controller_response) The states fall apart into the connected components of
    A's sparsity (a section, the FIR shift register); each component's batched solve
    is exact for it (no rounding mixes one block into another, which matters where Im K
    is tiny, near DC), and costs O(m^3) per point for a block of m states instead of
    O(n^3) for the whole.
    """

    def __init__(self, K: ct.StateSpace, dsp: Sampled | None):
        A, B, C, D = controller_matrices(K)
        self.blocks = []
        if A.shape[0]:
            A, B, C, _ = balance_states(A, B, C)
            n_comp, label = connected_components(csr_matrix((A != 0) | (A.T != 0)),
                                                 directed=False)
            for j in range(n_comp):
                idx = np.flatnonzero(label == j)
                if np.any(B[idx] != 0) and np.any(C[:, idx] != 0):
                    self.blocks.append((A[np.ix_(idx, idx)], B[idx].astype(complex),
                                        C[:, idx]))
        self.d = complex(D[0, 0])
        self.dsp = dsp

    def __call__(self, frequency_hz) -> np.ndarray:
        f = np.asarray(frequency_hz, dtype=float).ravel()
        dsp = self.dsp
        if dsp is None:
            pts, inv = 2j * math.pi * f, None
        else:
            uniq, inv = np.unique(np.mod(f, dsp.fs), return_inverse=True)
            pts = np.exp(2j * math.pi * uniq / dsp.fs)
        vals = np.full(pts.size, self.d)
        for A, B, C in self.blocks:
            m = A.shape[0]
            eye = np.eye(m)
            chunk = max(_CHUNK, (_CHUNK * 64) // (m * m))
            for i0 in range(0, pts.size, chunk):
                p = pts[i0:i0 + chunk]
                xs = np.linalg.solve(p.reshape(-1, 1, 1) * eye - A,
                                     np.broadcast_to(B, (p.size, m, 1)))
                vals[i0:i0 + chunk] += (C @ xs)[:, 0, 0]
        if dsp is None:
            return vals
        return vals[inv] * dsp.multiplier(f)


# --------------------------------------------------------------------------- the rows


@dataclass(frozen=True)
class _Act:
    m0: float
    k0: float
    c0: float
    ke: float
    ce: float

    def kc(self, dk, dc):
        return self.k0 + dk * self.ke, self.c0 + dc * self.ce


def _rez_rows(act: _Act, f, phi, dk, dc):
    """Re Z_a = z0 + a @ x at box points (dk, dc) (arrays broadcast with f)."""
    s = 2j * math.pi * f
    k, c = act.kc(dk, dc)
    P = act.m0 * s * s + c * s + k
    z0 = (act.m0 * s * (c * s + k) / P).real
    g = act.m0 * s**3 / P
    return z0, (g[:, None] * phi).real


def _sign_rows(act: _Act, f, phi, dk, dc):
    """L / m0 = z0 + a @ x (N s/m, the sign of Re Z_a, equal to it as w -> inf)."""
    w = 2 * math.pi * f
    k, c = act.kc(dk, dc)
    cm = np.broadcast_to(np.asarray(c, dtype=float), f.shape)[:, None] / act.m0
    a = phi.imag * ((k - act.m0 * w * w) / (act.m0 * w))[:, None] - cm * phi.real
    return np.broadcast_to(np.asarray(c, dtype=float), f.shape).astype(float), a


def _corners(box):
    return [(-box, -box), (box, -box), (box, box), (-box, box)]


class _Rows:
    """Accumulated LP rows A y <= b over y = (x, t)."""

    def __init__(self, nb):
        self.nb = nb
        self.A, self.b = [], []

    def add(self, z0, a, rhs_extra, t_coef):
        # z0 + a x - t_coef t >= -rhs_extra   <=>   -a x + t_coef t <= z0 + rhs_extra
        rows = np.hstack([-a, np.full((a.shape[0], 1), float(t_coef))])
        self.A.append(rows)
        self.b.append(z0 + rhs_extra)

    def matrices(self):
        return np.vstack(self.A), np.concatenate(self.b)


class _LP:
    """max t over A y <= b, y = (x, t), in orthonormal coordinates of the basis' columns.

    The columns of the first rows (the whole base grid) are normalized and
    orthonormalized by an SVD, An = U S V^T: the LP is solved over the coordinates
    z = S V^T x_n, whose columns U are orthonormal, so a bound on |z_i| bounds the
    rows' values rather than cancelling coefficients; directions with
    S_i < ``rcond`` S_0 (no effect on any row to working precision) are dropped. The
    same transformation is kept for the rows of later rounds (a row's frequency is on,
    or between points of, the base grid). Rows are generated: the LP is solved over a
    working set (every 8th row and every band row at first), and every row its solution
    violates is added until none is.
    """

    def __init__(self, nb, nonneg, bound, rcond):
        self.nb, self.nonneg, self.bound, self.rcond = nb, sorted(nonneg), bound, rcond
        self.T = self.cs = None
        self.work = np.zeros(0, dtype=bool)
        self.rank = nb
        self.n_solves = 0

    def _setup(self, A):
        nb = self.nb
        cs = np.linalg.norm(A[:, :nb], axis=0)
        cs[cs == 0] = 1.0
        if self.rcond is None:
            self.T = np.eye(nb)
        else:
            _, sv, vt = np.linalg.svd(A[:, :nb] / cs, full_matrices=False)
            r = max(1, int(np.sum(sv > self.rcond * sv[0])))
            self.T = vt[:r].T / sv[:r]
        self.cs, self.rank = cs, self.T.shape[1]

    def solve(self, A, b):
        """(x, t, result) of the LP over all rows A y <= b (rows only ever appended)."""
        if self.T is None:
            self._setup(A)
        nb, r = self.nb, self.rank
        M = np.hstack([(A[:, :nb] / self.cs) @ self.T, A[:, nb:]])
        bb = b
        if self.nonneg:
            # x_i >= 0 (continuous feed-through): -T[i] z <= 0
            M = np.vstack([M, np.hstack([-self.T[self.nonneg], np.zeros((len(self.nonneg), 1))])])
            bb = np.concatenate([b, np.zeros(len(self.nonneg))])
        n_old = self.work.size
        work = np.ones(M.shape[0], dtype=bool)
        if n_old == 0:
            work[:] = False
            work[::8] = True
            work |= M[:, -1] != 0.0
        else:
            work[:n_old] = self.work[:n_old]
        work[A.shape[0]:] = True
        c = np.zeros(r + 1)
        c[-1] = -1.0
        zm = None if self.bound is None else float(self.bound)
        bounds = [(None if zm is None else -zm, zm)] * r + [(None, None)]
        while True:
            res = optimize.linprog(c, A_ub=M[work], b_ub=bb[work], bounds=bounds,
                                   method="highs")
            self.n_solves += 1
            if res.status == 3 and not np.all(work):
                work[:] = True  # unbounded over the working set: all rows
                continue
            if res.status != 0 or res.x is None:
                raise SynthesisError(f"damping_limit: the LP failed (HiGHS status "
                                     f"{res.status}: {res.message})", status=str(res.message))
            viol = M @ res.x - bb
            new = (viol > _GEN_RTOL * max(1.0, abs(float(res.x[-1])))) & ~work
            if not np.any(new):
                break
            work |= new
        self.work = work[:A.shape[0]]
        x = (self.T @ res.x[:r]) / self.cs
        return x, float(res.x[-1]), res


# --------------------------------------------------------------------------- the result


@dataclass(frozen=True, eq=False)
class DampingLimit(Result):
    """The best worst-case added damping found by :func:`damping_limit`, with its controller.

    Attributes
    ----------
    ns_per_m : float
        The worst-case added damping min over band x box of Re Z_a(j w), N s/m,
        recomputed from :attr:`controller` (the best value found, not a bound).
    controller : control.StateSpace
        The LP's controller, u = K a (stable; discrete with dt = 1/fs for a DSP).
    method : str
        What was solved and how it was rechecked.
    lp_value : float
        The LP's own value on its grid (>= ``ns_per_m`` up to grid effects).
    band_hz : tuple of float
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    dsp : Sampled or None
    structure_damping_ns_per_m : float
        The floor d: Re Z_a >= -d where it applies.
    above_hz : float or None
        The floor applies above this frequency (0 tolerance below); None: everywhere.
    floor_slack_ns_per_m : float
        Recheck: min over frequency and box of Re Z_a + floor(f), N s/m (>= 0 up to
        :data:`FLOOR_ATOL`: the floor holds).
    critical_frequency_hz : float
        Where that minimum is.
    passivity_margin : float
        Continuous time: beta* of :func:`hinf_casadi.passivity` (floor 0 everywhere
        needs >= 1); nan otherwise.
    feedthrough_kg : float
        D_K of the controller (continuous: >= 0).
    basis : LimitBasis
    n_basis : int
    n_rounds : int
        LP solves (cutting-plane and grid-refinement rounds).
    n_rows : int
        Rows of the last LP.
    frequency_hz, worst_added_damping : numpy.ndarray
        The recheck grid and min over the box of Re Z_a at each frequency, N s/m.
    repair_scale : float
        The factor (<= 1) applied to the LP's controller so that the refined recheck
        meets the floor with the box margin (module docstring); 1 when none was needed.
    timings : dict
        Wall seconds (``lp``, ``recheck``, ``total``).
    """

    ns_per_m: float
    controller: ct.StateSpace
    method: str
    lp_value: float
    band_hz: tuple
    actuator: ProofMassActuator
    uncertainty: ActuatorUncertainty
    dsp: Sampled | None
    structure_damping_ns_per_m: float
    above_hz: float | None
    floor_slack_ns_per_m: float
    critical_frequency_hz: float
    passivity_margin: float
    feedthrough_kg: float
    basis: LimitBasis
    n_basis: int
    n_rounds: int
    n_rows: int
    frequency_hz: np.ndarray = field(repr=False)
    worst_added_damping: np.ndarray = field(repr=False)
    repair_scale: float = 1.0
    timings: dict = field(default_factory=dict)
    alias_terms: bool = True

    @property
    def floor_met(self) -> bool:
        """The rechecked controller meets the floor (slack >= -FLOOR_ATOL N s/m)."""
        return bool(self.floor_slack_ns_per_m >= -FLOOR_ATOL)

    @property
    def success(self) -> bool:
        """The floor holds on the recheck (and, continuous with floor 0, beta* >= 1)."""
        ok = self.floor_met
        if self.dsp is None and self.structure_damping_ns_per_m == 0.0:
            ok = ok and self.passivity_margin >= 1.0
        return bool(ok)

    def floor_ns_per_m(self, frequency_hz) -> np.ndarray:
        """floor(f): the damping the structure must bring at ``frequency_hz`` (Hz).

        Parameters
        ----------
        frequency_hz : array_like

        Returns
        -------
        numpy.ndarray
        """
        return _floor(np.asarray(frequency_hz, dtype=float), self.structure_damping_ns_per_m,
                      self.above_hz)

    def fraction(self, design_or_value) -> float:
        """What fraction of this limit a design (or a damping value) reaches.

        Parameters
        ----------
        design_or_value : float, Design, control.StateSpace or control.TransferFunction
            A worst-case in-band damping in N s/m, or a controller whose worst-case
            damping over this limit's band and box is computed (continuous: exactly,
            :func:`hinf_casadi.passivity`; for a sampled limit, a discrete controller
            at dt = 1/fs through this limit's chain, on a dense grid).

        Returns
        -------
        float
            value / :attr:`ns_per_m` (1.0 = as good as the best known).

        Raises
        ------
        ParameterError
            A controller of the wrong kind (continuous for a sampled limit, or the
            other way round, or another sample period).
        """
        if isinstance(design_or_value, (int, float, np.floating, np.integer)) \
                and not isinstance(design_or_value, bool):
            val = v.finite("design_or_value", design_or_value)
        else:
            val = worst_in_band(design_or_value, self.actuator, self.uncertainty, self.band_hz,
                                dsp=self.dsp)
        return float(val / self.ns_per_m)

    def reduced_controller(self, order: int, *, refit: bool = True,
                           pole_search: int = 0) -> ct.StateSpace:
        """The limit controller reduced to ``order`` states: a synthesis start.

        Continuous limit: balanced truncation
        (:func:`~hinf_casadi.synthesis.balanced_truncation`) keeps the limit's dominant
        poles; a truncation is in general not passive. With ``refit`` the truncation's
        poles are kept and its residues and feed-through are re-optimized by this
        limit's LP (the same band, box and floor), which gives the best controller found
        with those poles, passive again (rechecked like the limit).

        Sampled limit: balanced truncation of K_d keeps the large, cancelling
        low-frequency coefficients of the LP's solution (poles at ~1 Hz) and loses what
        matters, so the poles come from a weighted fit instead: Sanathanan-Koerner
        least squares of K_d(e^{j w T}) (relative error, ``band_hz[0] / 20`` to 0.499 fs)
        at orders ``order``, ``order + 2`` and ``order + 4``; every subset of ``order``
        poles of those fits (conjugate pairs together) is scored by a coarse LP over the
        residues, and the best set is refit by this limit's LP (always: a fit is not
        passive). Returned is the **continuous Tustin prototype** of that K_d
        (:func:`hinf_casadi.sampling.tustin_prototype`, the chain's prewarping): the
        start a design made for the chain takes, ``hc.synthesize(..., dsp=lim.dsp,
        init=lim.reduced_controller(k))``; its Tustin transform is the refit K_d.

        Parameters
        ----------
        order : int
            States wanted, in [0, controller.nstates].
        refit : bool
            Continuous limit: re-optimize the residues for the floor (default True);
            False: the plain truncation. A sampled limit is always refit.
        pole_search : int
            Sampled limit only: LP evaluations of a local search over the poles after
            the fit (:meth:`reduced_limit`; default 0, none).

        Returns
        -------
        control.StateSpace
            Continuous (for a sampled limit: the Tustin prototype of the refit K_d).

        Raises
        ------
        ParameterError
            ``order`` out of range.
        SynthesisError
            The refit LP fails.
        """
        from .reduction import balanced_truncation

        order = v.integer("order", order, 0, self.controller.nstates)
        if self.dsp is not None:
            return self._reduced_sampled(order, pole_search)
        if order == self.controller.nstates:
            return self.controller
        Kr = balanced_truncation(self.controller, order, scaling=False)
        if not refit:
            return Kr
        poles = np.linalg.eigvals(Kr.A) if Kr.nstates else np.zeros(0, dtype=complex)
        poles = np.where(np.abs(poles.imag) <= 1e-9 * np.abs(poles), poles.real, poles)
        B = _Basis(self.basis, None, poles=poles)
        lim = _solve(B, self.actuator, self.uncertainty, self.band_hz[0], self.band_hz[1],
                     None, self.structure_damping_ns_per_m, self.above_hz,
                     time.perf_counter(), self.alias_terms)
        return lim.controller

    def reduced_limit(self, order: int, *, pole_search: int = 0) -> DampingLimit:
        """Sampled limit: the refit of :meth:`reduced_controller` as a DampingLimit.

        Its ``controller`` is the discrete K_d of ``order`` states, ``ns_per_m`` its
        rechecked in-band value (exact box minimum on a 4x denser grid, Brent
        refinement) and ``floor_slack_ns_per_m`` the floor's recheck.

        Parameters
        ----------
        order : int
            States, in [0, controller.nstates].
        pole_search : int
            0 (default): the best fitted pole subset. > 0: then at most this many
            evaluations of a Nelder-Mead search over the poles (radius and angle of each
            pair, each real pole), each scored by the coarse LP over the residues (convex
            for fixed poles, fundamental harmonic only); the searched set and the fitted one
            are both refit (with the alias rows) and the better refit is returned. About
            0.2-0.5 s per evaluation.

        Returns
        -------
        DampingLimit

        Raises
        ------
        ParameterError
            A continuous limit, or ``order`` out of range.
        """
        if self.dsp is None:
            raise ParameterError("reduced_limit on a continuous limit; allowed: a sampled "
                                 "limit (dsp=...); use reduced_controller")
        order = v.integer("order", order, 0, self.controller.nstates)
        pole_search = v.integer("pole_search", pole_search, 0, 100000)
        poles = _fit_pole_sets(self, order)
        best = max(poles, key=lambda z: _screen_value(self, z)) if poles else np.zeros(0)
        sets = [best]
        if pole_search and best.size:
            # the screen has no alias rows: the searched set is refit next to the fitted one,
            # and the better refit is kept (the search never loses on the rechecked value)
            sets.insert(0, _search_poles(self, best, pole_search))
        from dataclasses import replace

        spec = replace(self.basis, points_per_decade=min(self.basis.points_per_decade,
                                                         REFIT_POINTS_PER_DECADE),
                       n_images=min(self.basis.n_images, REFIT_IMAGES))
        out = None
        for z in sets:
            lim = _solve(_Basis(spec, self.dsp, poles=z), self.actuator, self.uncertainty,
                         self.band_hz[0], self.band_hz[1], self.dsp,
                         self.structure_damping_ns_per_m, self.above_hz, time.perf_counter(),
                         self.alias_terms)
            if out is None or (lim.floor_met and lim.ns_per_m > out.ns_per_m):
                out = lim
        return out

    def _reduced_sampled(self, order: int, pole_search: int = 0) -> ct.StateSpace:
        from ..sampling import tustin_prototype

        return tustin_prototype(self.reduced_limit(order, pole_search=pole_search).controller,
                                self.dsp)

    def summary(self) -> str:
        """One line: the value, the chain, the floor, the basis and the recheck."""
        where = "continuous" if self.dsp is None else (
            f"fs {self.dsp.fs:g} Hz, delay {self.dsp.delay_samples}, "
            + ("alias terms in" if self.alias_terms else "fundamental only"))
        floor = (f"floor {self.structure_damping_ns_per_m:g} N s/m"
                 + ("" if self.above_hz is None else f" above {self.above_hz:g} Hz"))
        pm = "" if math.isnan(self.passivity_margin) else f", beta* {self.passivity_margin:.4g}"
        return (f"damping limit {self.ns_per_m:.4g} N s/m over {self.band_hz[0]:g}-"
                f"{self.band_hz[1]:g} Hz ({where}, {floor}; best found over {self.n_basis} "
                f"basis functions, not a bound; floor slack {self.floor_slack_ns_per_m:.3g} "
                f"N s/m{pm})")


# --------------------------------------------------------------------------- helpers


def _floor(f, d, above_hz):
    if above_hz is None:
        return np.full(f.shape, float(d))
    return np.where(f > above_hz, float(d), 0.0)


def _act(actuator, uncertainty) -> _Act:
    return _Act(actuator.mass, actuator.stiffness, actuator.damping, uncertainty.stiffness,
                uncertainty.damping)


def _worst(Kj, f, actuator, uncertainty, box=1.0):
    return _worst_on_box(Kj, 2 * math.pi * f, actuator, uncertainty, box)


def _alias_weight(f, dsp, actuator, uncertainty, box, d, above_hz):
    """alias(f) / |multiplier(f)|^2 (N s/m per kg^2 per |K_eff / K_d|^2): the sampled loop's
    alias term per unit |K_eff|^2 at fold frequencies f <= fs/2 (0 above, without a chain
    and for filters of relative degree < 2;
    :func:`hinf_casadi.synthesis.implemented.alias_weight`)."""
    f = np.asarray(f, dtype=float)
    out = alias_weight(f, actuator, uncertainty, dsp, d, above_hz, box).reshape(f.shape)
    sel = out > 0
    if np.any(sel):
        out[sel] /= np.abs(dsp.multiplier(f[sel])) ** 2
    return out


def _floor_slack(Kj, f, fl, act: _Act, actuator, uncertainty, box, alias=None):
    """Per frequency: min over the box of L / m0 where the floor is 0 (the sign of Re Z_a,
    exact at the corners), of Re Z_a + floor - alias |K_eff|^2 where it is positive; and
    the worst point."""
    w = 2 * math.pi * f
    out = np.empty(f.shape)
    pts = np.zeros(f.shape + (2,))
    zero = fl == 0.0
    if np.any(zero):
        wz = w[zero]
        kj = Kj[zero]
        best = np.full(wz.shape, np.inf)
        for dk, dc in _corners(box):
            k, c = act.kc(dk, dc)
            L = (kj.imag * (k - act.m0 * wz * wz) / wz + (act.m0 - kj.real) * c) / act.m0
            best = np.minimum(best, L)
        out[zero] = best
    pos = ~zero
    if np.any(pos):
        wst, arg = _worst_on_box(Kj[pos], w[pos], actuator, uncertainty, box)
        out[pos] = wst + fl[pos]
        if alias is not None:
            out[pos] -= alias[pos] * np.abs(Kj[pos]) ** 2
        pts[pos] = arg
    return out, pts


def _alias_slack(u, f, fl, alias, act: _Act, actuator, uncertainty, box, mask=True):
    """The alias row's slack at the box point of the worst Re Z_a, and that point.

    Re Z_a + floor - alias |u|^2 where the floor is positive (N s/m); where it is 0 the
    same row times |P|^2 / (m0^2 w^4) > 0, L / m0 - alias |u|^2 |P|^2 / (m0^2 w^4) (the
    sign form: its K = 0 value is c, not the vanishing Re Z_a of K = 0 near DC). 1 (no
    constraint) where the term is below ALIAS_ATOL or there is no alias term (with
    ``mask``).
    """
    worst, pts = _worst(u, f, actuator, uncertainty, box)
    term = alias * np.abs(u) ** 2
    out = worst + fl - term
    zero = fl == 0.0
    if np.any(zero):
        w = 2 * math.pi * f[zero]
        k, c = act.kc(pts[zero, 0], pts[zero, 1])
        uz = u[zero]
        P2 = (k - act.m0 * w * w) ** 2 + (c * w) ** 2
        L = (uz.imag * (k - act.m0 * w * w) / w + (act.m0 - uz.real) * c) / act.m0
        out[zero] = L - term[zero] * P2 / (act.m0 ** 2 * w ** 4)
    return (np.where(term > ALIAS_ATOL, out, 1.0) if mask else out), pts


def _refined_minima(fun, f_grid, n_refine=24):
    """The lowest local minima of fun over f_grid (Hz), refined by Brent: [(f, value)]."""
    vals = fun(f_grid)
    w = 2 * math.pi * f_grid
    return [(om / (2 * math.pi), val) for _, val, om, _ in refine_local_minima(
        vals, w, lambda x: float(fun(np.array([math.exp(x) / (2 * math.pi)]))[0]),
        n_refine=n_refine, xatol=1e-10)]


def _refined_minima_batch(fun, f_grid, n_refine=64):
    """The lowest local minima of fun over f_grid (Hz), refined together by a vectorized
    golden-section search in log f between their neighbours (one call of fun per step, for
    the costly alias slack): [(f, value)]."""
    return _refine(fun, f_grid, _local_minima(fun(f_grid), n_refine))


def _minimum(fun, f_grid, n_refine=24):
    """(min, f_min) of fun over f_grid (Hz), the lowest local minima refined by Brent."""
    vals = fun(f_grid)
    best_i = int(np.argmin(vals))
    best, fb = float(vals[best_i]), float(f_grid[best_i])
    w = 2 * math.pi * f_grid
    for _, val, om, _ in refine_local_minima(
            vals, w, lambda x: float(fun(np.array([math.exp(x) / (2 * math.pi)]))[0]),
            n_refine=n_refine, xatol=1e-10):
        if val < best:
            best, fb = val, om / (2 * math.pi)
    return best, fb


def worst_in_band(controller, actuator, uncertainty, band_hz=DAMPING_BAND_HZ, *, dsp=None):
    """Worst-case (over the box) in-band added damping of a controller, N s/m.

    Parameters
    ----------
    controller : Design, control.StateSpace or control.TransferFunction
        Continuous (``dsp=None``; exact, :meth:`~hinf_casadi.PassivityReport.min_added_damping`)
        or discrete with dt = 1/fs (through the chain ``dsp``, dense grid with
        refinement).
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    band_hz : (float, float)
    dsp : Sampled or None

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        The controller does not match ``dsp`` (continuous vs sampled, or its dt).
    """
    f1, f2 = v.band_hz(band_hz)
    K = getattr(controller, "controller", controller)
    if isinstance(K, ct.TransferFunction):
        K = ct.ss(K)
    if not isinstance(K, ct.StateSpace) or K.ninputs != 1 or K.noutputs != 1:
        raise ParameterError(f"controller = {type(controller).__name__}; allowed: a SISO "
                             "Design, StateSpace or TransferFunction")
    if dsp is None:
        if not K.isctime():
            raise ParameterError(f"controller.dt = {K.dt!r} with dsp = None; allowed: a "
                                 "continuous-time controller")
        return float(passivity(K, actuator=actuator, uncertainty=uncertainty)
                     .min_added_damping((f1, f2)))
    if K.isctime() or not math.isclose(float(K.dt), dsp.dt, rel_tol=1e-9):
        raise ParameterError(f"controller.dt = {K.dt!r}; allowed: a discrete controller with "
                             f"dt = 1/fs = {dsp.dt!r} s for this chain")
    fb = np.geomspace(f1, f2, 2000)
    resp = _Response(K, dsp)
    return float(_minimum(lambda f: _worst(resp(f), f, actuator, uncertainty)[0], fb)[0])


# --------------------------------------------------------------------------- sampled starts

#: Sanathanan-Koerner iterations of the pole fit of a sampled reduced controller
SK_ITERATIONS = 30
#: fitted poles are kept inside this radius (|z| < 1: a stable K_d)
SK_MAX_RADIUS = 0.999
#: at most this many pole subsets are scored per reduction
MAX_SUBSETS = 400
#: grid of the refit LP of a sampled reduced controller (the design re-checks it densely)
REFIT_POINTS_PER_DECADE, REFIT_IMAGES = 50, 10


def _discrete_frf(K: ct.StateSpace, f) -> np.ndarray:
    """K_d(e^{j w T}) of a discrete SISO StateSpace at f (Hz), without the chain."""
    A, B, C, D = controller_matrices(K)
    z = np.exp(2j * math.pi * np.asarray(f, dtype=float) * float(K.dt))
    n = A.shape[0]
    if not n:
        return np.full(z.shape, complex(D[0, 0]))
    A, B, C, _ = balance_states(A, B, C)
    xs = np.linalg.solve(z.reshape(-1, 1, 1) * np.eye(n) - A,
                         np.broadcast_to(B.astype(complex), (z.size, n, 1)))
    return (C @ xs)[:, 0, 0] + D[0, 0]


def _sk_poles(H, z, order):
    """Poles of an order-``order`` fit N(z^-1) / D(z^-1) of H at z (relative least squares,
    Sanathanan-Koerner iterations; poles reflected into |z| <= SK_MAX_RADIUS)."""
    if order == 0:
        return np.zeros(0, dtype=complex)
    zi = 1.0 / z
    Vn = np.stack([zi**i for i in range(order + 1)], 1)
    Vd = np.stack([zi**i for i in range(1, order + 1)], 1)
    w0 = 1.0 / np.maximum(np.abs(H), 1e-300)
    den = np.zeros(order)
    for _ in range(SK_ITERATIONS):
        w = w0 / np.abs(1.0 + Vd @ den)
        M = np.hstack([Vn, -H[:, None] * Vd]) * w[:, None]
        rhs = H * w
        sol = np.linalg.lstsq(np.vstack([M.real, M.imag]),
                              np.concatenate([rhs.real, rhs.imag]), rcond=None)[0]
        den = sol[order + 1:]
        r = np.roots(np.concatenate([[1.0], den]))
        big = np.abs(r) > SK_MAX_RADIUS
        if np.any(big):
            r = np.where(big, r / np.abs(r) ** 2, r)
            r = np.where(np.abs(r) > SK_MAX_RADIUS, SK_MAX_RADIUS * r / np.abs(r), r)
            den = np.real(np.poly(r))[1:]
    r = np.roots(np.concatenate([[1.0], den]))
    r = np.where(np.abs(r) > SK_MAX_RADIUS, SK_MAX_RADIUS * r / np.abs(r), r)
    return np.where(np.abs(r.imag) <= 1e-9 * np.maximum(np.abs(r), 1e-300), r.real + 0j, r)


def _fit_pole_sets(lim: DampingLimit, order: int) -> list:
    """Candidate discrete pole sets of ``order`` poles for a sampled reduced controller."""
    if order == 0:
        return [np.zeros(0, dtype=complex)]
    dsp = lim.dsp
    f = np.geomspace(lim.band_hz[0] / 20.0, 0.499 * dsp.fs, 600)
    H = _discrete_frf(lim.controller, f)
    z = np.exp(2j * math.pi * f * dsp.dt)
    out, seen = [], set()
    for n_fit in (order, order + 2, order + 4):
        if n_fit > lim.controller.nstates:
            continue
        r = _sk_poles(H, z, n_fit)
        units = [[p, np.conj(p)] for p in r if p.imag > 0] + [[p] for p in r if p.imag == 0]
        count = 0
        for m in range(1, len(units) + 1):
            for sub in itertools.combinations(range(len(units)), m):
                if sum(len(units[i]) for i in sub) != order or count >= MAX_SUBSETS:
                    continue
                zs = np.array([q for i in sub for q in units[i]], dtype=complex)
                key = tuple(np.round(np.sort_complex(zs), 9))
                if key not in seen:
                    seen.add(key)
                    out.append(zs)
                    count += 1
    return out


def _search_poles(lim: DampingLimit, poles, max_evaluations: int):
    """Nelder-Mead over the poles (pairs: radius and angle; reals: position), each point
    scored by :func:`_screen_value`; the best set found (never worse than ``poles``)."""
    pairs = [p for p in poles if p.imag > 0]
    n_real = sum(1 for p in poles if p.imag == 0)
    rmax = SK_MAX_RADIUS

    def atanh(y):
        return math.atanh(min(max(y, -1 + 1e-9), 1 - 1e-9))

    def enc(zs):
        x = []
        for p in (q for q in zs if q.imag > 0):
            x += [atanh(2 * abs(p) / rmax - 1), atanh(2 * np.angle(p) / math.pi - 1)]
        for p in (q for q in zs if q.imag == 0):
            x.append(atanh(p.real / rmax))
        return np.array(x)

    def dec(x):
        out = []
        for i in range(len(pairs)):
            r = rmax * (math.tanh(x[2 * i]) + 1) / 2
            th = math.pi * (math.tanh(x[2 * i + 1]) + 1) / 2
            out += [r * np.exp(1j * th), r * np.exp(-1j * th)]
        for i in range(n_real):
            out.append(complex(rmax * math.tanh(x[2 * len(pairs) + i]), 0.0))
        return np.array(out, dtype=complex)

    x0 = enc(poles)
    best = [_screen_value(lim, dec(x0)), x0]

    def obj(x):
        val = _screen_value(lim, dec(x))
        if val > best[0]:
            best[0], best[1] = val, np.array(x, dtype=float)
        return -val if math.isfinite(val) else 1e30

    optimize.minimize(obj, x0, method="Nelder-Mead",
                      options={"maxfev": int(max_evaluations), "xatol": 1e-4, "fatol": 1e-3,
                               "adaptive": True})
    return dec(best[1])


#: the coarse grid of the subset scoring
_SCREEN_BASIS = LimitBasis(points_per_decade=30, n_images=6)


def _screen_value(lim: DampingLimit, poles) -> float:
    """A coarse LP over the residues of K_d with the given poles: its in-band value on
    the corners, edge midpoints and centre of the box (no cuts, no recheck)."""
    dsp = lim.dsp
    B = _Basis(_SCREEN_BASIS, dsp, poles=poles)
    f1, f2 = lim.band_hz
    fb, fa = _base_grid(B, f1, f2, dsp, 1)
    act = _act(lim.actuator, lim.uncertainty)
    fl = _floor(fa, lim.structure_damping_ns_per_m, lim.above_hz)
    rows = _Rows(B.size)
    phia, phib = B.response(fa), B.response(fb)
    zero = fl == 0.0
    box_p = 1.0 + BOX_MARGIN
    for dk, dc in _corners(box_p):
        if np.any(zero):
            z0, a = _sign_rows(act, fa[zero], phia[zero], dk, dc)
            rows.add(z0, a, -SIGN_MARGIN, 0.0)
    pts = _corners(box_p) + [(0.0, box_p), (0.0, -box_p), (box_p, 0.0), (-box_p, 0.0)]
    if np.any(~zero):
        for dk, dc in pts:
            z0, a = _rez_rows(act, fa[~zero], phia[~zero], dk, dc)
            rows.add(z0, a, fl[~zero], 0.0)
    for dk, dc in _corners(1.0) + [(0.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 0.0),
                                   (-1.0, 0.0)]:
        z0, a = _rez_rows(act, fb, phib, dk, dc)
        rows.add(z0, a, 0.0, 1.0)
    A_ub, b_ub = rows.matrices()
    try:
        return _LP(B.size, set(), _SCREEN_BASIS.bound_for(dsp), _SCREEN_BASIS.rcond).solve(
            A_ub, b_ub)[1]
    except SynthesisError:
        return -math.inf


def _base_grid(basis: _Basis, f1, f2, dsp, density):
    """LP grids (Hz): the band, and everything (passivity / floor), with the box modes."""
    per = basis.spec.points_per_decade * density
    fb = np.geomspace(f1, f2, int(per * math.log10(f2 / f1)) * 2 + 2)
    if dsp is None:
        core = np.geomspace(1e-2, 1e6, int(per * 8))
        extra = [[1e-6, 1e9]]
    else:
        nyq = dsp.fs / 2
        low = np.geomspace(1e-2, nyq, int(per * math.log10(nyq / 1e-2)))
        # one period [0, fs) resolved finely near its ends too, then its images up to 20 fs
        per_period = np.unique(np.concatenate([low, dsp.fs - low[low > 1.0]]))
        n_img = basis.spec.n_images
        images = [per_period + m * dsp.fs for m in range(1, 4)]
        coarse = per_period[:: max(1, 4 // density)]
        images += [coarse + m * dsp.fs for m in range(4, n_img)]
        core = np.concatenate([per_period] + images)
        extra = []
    fa = np.unique(np.concatenate([core] + [np.asarray(e, dtype=float) for e in extra]))
    # (the grid does not depend on the basis' poles: a richer basis keeps every row)
    return fb, fa[fa > 0]


def damping_limit(actuator: ProofMassActuator, uncertainty: ActuatorUncertainty,
                  band_hz=DAMPING_BAND_HZ, *, dsp: Sampled | None = None,
                  structure_damping_ns_per_m: float = 0.0, above_hz: float | None = None,
                  basis: LimitBasis | None = None, alias_terms: bool = True) -> DampingLimit:
    """The most worst-case added damping found over a band, passive (or above a floor).

    Solves the linear program of the module docstring over a stable basis: maximize
    min over the band and the actuator box (eq 10) of Re Z_a(j w), subject to
    Re Z_a(j w) >= -floor(f) at every frequency for every actuator of the box. The
    returned controller is re-checked independently and :attr:`DampingLimit.ns_per_m`
    is its re-checked value: **the best value found, not an upper bound** (a richer
    ``basis`` can only raise it).

    Parameters
    ----------
    actuator : ProofMassActuator
        Nominal actuator (eqs 1-2).
    uncertainty : ActuatorUncertainty
        Maximum errors (k_e, c_e) of eq (10); the box is |Delta_k|, |Delta_c| <= 1.
    band_hz : (float, float)
        The band of the added damping, Hz (default 100-1000 Hz).
    dsp : Sampled or None
        None: a continuous-time controller. A chain: the controller is K_d(z) on a DSP
        at fs, and Re Z_a is that of the fundamental harmonic of the implemented loop,
        K_eff(j w) = K_d(e^{j w T}) x ZOH x delay x filters, at every frequency up to
        ``basis.n_images`` x fs (default 20).
    structure_damping_ns_per_m : float
        The floor d >= 0 in N s/m: the driving-point damping the structure is assumed
        to have of its own; Re Z_a >= -d where it applies (default 0: passive).
    above_hz : float or None
        The floor applies above this frequency (Hz, > 0), and Re Z_a >= 0 (tolerance
        0) below it. None (default): the floor applies at every frequency.
    basis : LimitBasis or None
        The stable basis (default :class:`LimitBasis()`: 121 functions in continuous
        time).
    alias_terms : bool
        Sampled: also impose the alias rows (module docstring), so that the controller's
        harmonic certificate (:func:`hinf_casadi.robust.sampled_passivity`) meets the
        floor (default). False: the fundamental harmonic only, the estimate of the
        issue's table (a controller whose certificate may need far more than the floor
        near fs/2).

    Returns
    -------
    DampingLimit

    Raises
    ------
    ParameterError
        A parameter outside its range (named, with the range).
    TypeError
        ``actuator`` or ``uncertainty`` of the wrong type.
    SynthesisError
        The LP fails (HiGHS status in ``.status``).

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> from hinf_casadi.synthesis import LimitBasis
    >>> act = hc.ProofMassActuator.paper()
    >>> unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    >>> lim = hc.damping_limit(act, unc, (100, 1000), basis=LimitBasis(n_sections=12))
    >>> lim.ns_per_m > 100, lim.passivity_margin >= 1.0
    (True, True)
    """
    t0 = time.perf_counter()
    if not isinstance(actuator, ProofMassActuator):
        raise TypeError(f"actuator must be a ProofMassActuator, got {type(actuator).__name__}")
    if not isinstance(uncertainty, ActuatorUncertainty):
        raise TypeError("uncertainty must be an ActuatorUncertainty, got "
                        f"{type(uncertainty).__name__}")
    f1, f2 = v.band_hz(band_hz)
    if dsp is not None and not isinstance(dsp, Sampled):
        raise ParameterError(f"dsp = {dsp!r}; allowed: None or a hinf_casadi.Sampled chain")
    if dsp is not None and f2 >= dsp.fs / 2:
        raise ParameterError(f"band_hz = ({f1!r}, {f2!r}) Hz; allowed: f2 < fs/2 = "
                             f"{dsp.fs / 2!r} Hz for this chain")
    d = v.nonnegative("structure_damping_ns_per_m", structure_damping_ns_per_m, "N s/m")
    if above_hz is not None:
        above_hz = v.positive("above_hz", above_hz, "Hz")
    if basis is None:
        basis = LimitBasis()
    if not isinstance(basis, LimitBasis):
        raise ParameterError(f"basis = {basis!r}; allowed: None or a LimitBasis")
    if uncertainty.stiffness * (1 + BOX_MARGIN) >= actuator.stiffness or \
            uncertainty.damping * (1 + BOX_MARGIN) >= actuator.damping:
        raise ParameterError(
            f"uncertainty = ({uncertainty.stiffness!r} N/m, {uncertainty.damping!r} N s/m); "
            f"allowed: k_e < k0 / {1 + BOX_MARGIN:g} and c_e < c0 / {1 + BOX_MARGIN:g} "
            "(every actuator of the box, with the LP's margin, has k > 0 and c > 0)")
    if not isinstance(alias_terms, bool):
        raise ParameterError(f"alias_terms = {alias_terms!r}; allowed: True or False")
    return _solve(_Basis(basis, dsp), actuator, uncertainty, f1, f2, dsp, d, above_hz, t0,
                  alias_terms)


def _solve(B: _Basis, actuator, uncertainty, f1, f2, dsp, d, above_hz, t0,
           alias_terms: bool = True) -> DampingLimit:
    """The cutting-plane LP of the module docstring over the basis B, and the recheck."""
    basis = B.spec
    act = _act(actuator, uncertainty)
    nb = B.size
    fb, fa = _base_grid(B, f1, f2, dsp, 1)
    floor_a = _floor(fa, d, above_hz)
    box_p = 1.0 + BOX_MARGIN
    rows = _Rows(nb)
    phib = B.response(fb)

    def add_floor_rows(f, pts=None):
        """Floor rows at f: sign rows at the corners where the floor is 0, else Re Z_a."""
        fl = _floor(f, d, above_hz)
        phi = B.response(f)
        zero = fl == 0.0
        for dk, dc in (_corners(box_p) if pts is None else []):
            if np.any(zero):
                z0, a = _sign_rows(act, f[zero], phi[zero], dk, dc)
                rows.add(z0, a, -SIGN_MARGIN, 0.0)
        pos = ~zero
        if np.any(pos):
            cand = (_corners(box_p) + [(0.0, box_p), (0.0, -box_p), (box_p, 0.0),
                                       (-box_p, 0.0)]) if pts is None else None
            if cand is not None:
                for dk, dc in cand:
                    z0, a = _rez_rows(act, f[pos], phi[pos], dk, dc)
                    rows.add(z0, a, fl[pos], 0.0)
            else:
                z0, a = _rez_rows(act, f[pos], phi[pos], pts[pos, 0], pts[pos, 1])
                rows.add(z0, a, fl[pos], 0.0)

    def alias_w(f, box):
        if not alias_terms:
            return np.zeros(np.shape(f))
        return _alias_weight(f, dsp, actuator, uncertainty, box, d, above_hz)

    def alias_of(f):
        return alias_w(f, box_p)

    def add_alias_cuts(f, pts, x):
        """Tangent cuts of Re Z_a + floor - alias |K_eff|^2 >= 0 at the current x (|u|^2 >=
        2 Re(conj(u*) u) - |u*|^2: an outer approximation of the convex constraint)."""
        al = alias_of(f)
        sel = al > 0
        if not np.any(sel):
            return 0
        f, pts, al = f[sel], pts[sel], al[sel]
        phi = B.response(f)
        u = phi @ x
        fl = _floor(f, d, above_hz)
        zero = fl == 0.0
        z0, a = _rez_rows(act, f, phi, pts[:, 0], pts[:, 1])
        if np.any(zero):    # the sign form (see _alias_slack)
            w = 2 * math.pi * f[zero]
            k, c = act.kc(pts[zero, 0], pts[zero, 1])
            al[zero] = al[zero] * ((k - act.m0 * w * w) ** 2 + (c * w) ** 2) / (act.m0 ** 2
                                                                              * w ** 4)
            z0[zero], a[zero] = _sign_rows(act, f[zero], phi[zero], pts[zero, 0], pts[zero, 1])
        a = a - 2.0 * al[:, None] * (np.conj(u)[:, None] * phi).real
        rows.add(z0, a, fl + al * np.abs(u) ** 2, 0.0)
        return int(sel.sum())

    add_floor_rows(fa)
    for dk, dc in _corners(1.0) + [(0.0, 0.0)]:
        z0, a = _rez_rows(act, fb, phib, dk, dc)
        rows.add(z0, a, 0.0, 1.0)
    nonneg = {0} if dsp is None else set()

    # dense recheck grid (4x) for the refinement rounds
    fb_dense, fa_dense = _base_grid(B, f1, f2, dsp, 4)
    t_lp = 0.0
    n_rounds = 0
    lp = _LP(nb, nonneg, basis.bound_for(dsp), basis.rcond)
    phia = B.response(fa)
    fl_dense = _floor(fa_dense, d, above_hz)
    alias_a, alias_dense = alias_of(fa), alias_of(fa_dense)
    x = t = None
    for n_rounds in range(1, MAX_ROUNDS + 1):  # noqa: B007 (n_rounds is reported)
        A_ub, b_ub = rows.matrices()
        t1 = time.perf_counter()
        x, t, _ = lp.solve(A_ub, b_ub)
        t_lp += time.perf_counter() - t1
        # the LP's own accuracy in N s/m (its solution may violate rows by this much):
        # cuts below it would repeat forever
        resid = max(0.0, float(np.max(A_ub @ np.concatenate([x, [t]]) - b_ub)))
        tol_cut = max(CUT_RTOL * max(1.0, abs(t)), 2.0 * resid)
        tol_floor = max(FLOOR_ATOL, 2.0 * resid)
        added = 0
        # band cuts: the exact worst box point at each band frequency
        wb, ab = _worst(phib @ x, fb, actuator, uncertainty, 1.0)
        bad = wb < t - tol_cut
        if np.any(bad):
            z0, a = _rez_rows(act, fb[bad], phib[bad], ab[bad, 0], ab[bad, 1])
            rows.add(z0, a, 0.0, 1.0)
            added += int(bad.sum())
        # floor cuts on the LP grid (positive floor: worst box point)
        pos = floor_a > 0
        if np.any(pos):
            ua = phia[pos] @ x
            wa, aa = _worst(ua, fa[pos], actuator, uncertainty, box_p)
            badp = wa < -floor_a[pos] - tol_cut
            if np.any(badp):
                fsel = fa[pos][badp]
                add_floor_rows(fsel, pts=aa[badp])
                added += int(badp.sum())
        # alias cuts at every fold frequency (the sign form where the floor is 0)
        fold = alias_a > 0
        if np.any(fold):
            sa, pa = _alias_slack(phia[fold] @ x, fa[fold], floor_a[fold], alias_a[fold], act,
                                  actuator, uncertainty, box_p)
            if np.any(sa < -tol_cut):
                added += add_alias_cuts(fa[fold][sa < -tol_cut], pa[sa < -tol_cut], x)
        fold_d = alias_dense > 0
        if np.any(fold_d):
            sd, pd = _alias_slack(B.evaluate(x, fa_dense[fold_d]), fa_dense[fold_d],
                                  fl_dense[fold_d], alias_dense[fold_d], act, actuator,
                                  uncertainty, box_p)
            if np.any(sd < -tol_floor):
                added += add_alias_cuts(fa_dense[fold_d][sd < -tol_floor],
                                        pd[sd < -tol_floor], x)
        # the denser grid: frequencies where the floor fails are added to the LP's grid
        sl_d, ad_ = _floor_slack(B.evaluate(x, fa_dense), fa_dense, fl_dense, act, actuator,
                                 uncertainty, box_p, alias_dense)
        badd = sl_d < -tol_floor
        if np.any(badd):
            fnew = fa_dense[badd]
            add_floor_rows(fnew)
            add_floor_rows(fnew, pts=ad_[badd])
            add_alias_cuts(fnew, ad_[badd], x)
            added += int(badd.sum())
        elif not added:
            # between the dense points: the refined local minima of the floor slack
            def basis_slack(f, x=x):
                return _floor_slack(B.evaluate(x, f), f, _floor(f, d, above_hz), act,
                                    actuator, uncertainty, box_p, alias_of(f))[0]

            def basis_alias_slack(f, x=x):
                return _alias_slack(B.evaluate(x, f), f, _floor(f, d, above_hz), alias_of(f),
                                    act, actuator, uncertainty, box_p)[0]

            # (sampled: the vectorized refinement, one call of the alias weight per step)
            refine = _refined_minima if dsp is None else _refined_minima_batch
            fnew = np.array([fm for fm, val in refine(basis_slack, fa_dense, 64)
                             if val < -tol_floor])
            f_fold_d = fa_dense[alias_dense > 0]
            fal = np.array([fm for fm, val in _refined_minima_batch(basis_alias_slack, f_fold_d)
                            if val < -tol_floor]) if f_fold_d.size else np.zeros(0)
            if fal.size:
                fal = np.unique(np.concatenate([fal * (1 + r) for r in (-1e-3, 0, 1e-3)]))
                added += add_alias_cuts(fal, _alias_slack(
                    B.evaluate(x, fal), fal, _floor(fal, d, above_hz), alias_of(fal), act,
                    actuator, uncertainty, box_p)[1], x)
            if fnew.size:
                fnew = np.unique(np.concatenate([fnew * (1 + r) for r in (-1e-3, 0, 1e-3)]))
                _, pts_new = _floor_slack(B.evaluate(x, fnew), fnew, _floor(fnew, d, above_hz),
                                          act, actuator, uncertainty, box_p)
                add_floor_rows(fnew)
                add_floor_rows(fnew, pts=pts_new)
                add_alias_cuts(fnew, pts_new, x)
                added += int(fnew.size)
        if not added:
            break
    keep = np.abs(x) > 1e-12 * max(np.max(np.abs(x)), 1e-300)
    K = B.realize(x, keep)
    t_re = time.perf_counter()
    # independent recheck of the realized controller
    lam = np.linalg.eigvals(controller_matrices(K)[0]) if K.nstates else np.zeros(0)
    stable = bool(is_stable(lam)) if dsp is None else bool(np.all(np.abs(lam) < 1.0))
    if not stable:
        raise SynthesisError("damping_limit: the realized controller is not stable "
                             "(a basis with poles on the stability boundary?)")
    f_chk = fa_dense

    resp = _Response(K, dsp)

    def sign_slack(f, kj=None):
        kj = resp(f) if kj is None else kj
        return _floor_slack(kj, f, _floor(f, d, above_hz), act, actuator, uncertainty, box_p)[0]

    # exact repair of what the LP's finite accuracy left: Re Z_a (and L) of lam K is the
    # convex combination of K's and of K = 0's, which is strictly passive (L / m0 = c > 0,
    # Re Z_a + floor > 0), so a scaling lam < 1 of K removes a violation found by the refined
    # recheck without creating another at that frequency
    def reza_slack(f, kj=None):
        kj = resp(f) if kj is None else kj
        return _worst(kj, f, actuator, uncertainty, 1.0)[0] + _floor(f, d, above_hz)

    def alias_slack(f, kj=None):
        """The alias row's slack on the unit box (:func:`_alias_slack`)."""
        kj = resp(f) if kj is None else kj
        return _alias_slack(kj, f, _floor(f, d, above_hz), alias_w(f, 1.0), act, actuator,
                            uncertainty, 1.0)[0]

    f_fold = f_chk[f_chk <= dsp.fs / 2] if dsp is not None else f_chk[:0]
    scale = 1.0
    for _ in range(16):
        worst_found = None
        for fun, grid in ((sign_slack, f_chk), (reza_slack, f_chk), (alias_slack, f_fold)):
            refine = _refined_minima_batch if fun is alias_slack else _refined_minima
            mins = refine(fun, grid, n_refine=64) if grid.size else []
            fm, sm = min(mins, key=lambda m: m[1]) if mins else (f_chk[0], 0.0)
            if sm < 0.0:
                worst_found = (fun, fm, sm)
                break
        if worst_found is None:
            break
        fun, fmin, smin = worst_found
        f0 = np.array([fmin])
        if fun is reza_slack and _floor(f0, d, above_hz)[0] == 0.0:
            # where the floor is 0 the sign of Re Z_a is that of L: repair in the sign form,
            # whose K = 0 value (c) is not the vanishing Re Z_a of K = 0 near DC
            s_sign = float(sign_slack(f0)[0])
            if s_sign >= 0.0:
                break  # L >= 0 on the larger box: a rounding-level Re Z_a, nothing to repair
            fun, smin = sign_slack, s_sign
        # the slack of K = 0 (the alias term vanishes with K; in the sign form it is c)
        k0 = np.zeros(1, dtype=complex)
        s0 = float(fun(f0, k0)[0])
        if fun is alias_slack:
            s0 = float(_alias_slack(k0, f0, _floor(f0, d, above_hz), np.zeros(1), act,
                                    actuator, uncertainty, 1.0, mask=False)[0])
        lam = s0 / (s0 - smin) * (1.0 - 1e-9)
        scale *= lam
        A_, B_, C_, D_ = controller_matrices(K)
        K = ct.ss(A_, B_, lam * C_, lam * D_, K.dt, inputs=["a"], outputs=["u"],
                  name="damping_limit")
        resp = _Response(K, dsp)

    def worst_curve(f):
        return _worst(resp(f), f, actuator, uncertainty, 1.0)[0]

    def slack(f):
        return worst_curve(f) + _floor(f, d, above_hz) - alias_w(f, 1.0) * np.abs(resp(f)) ** 2

    slack_min, f_crit = _minimum(slack, f_chk)
    curve = worst_curve(f_chk)
    if dsp is None:
        rep = passivity(K, actuator=actuator, uncertainty=uncertainty)
        value = float(rep.min_added_damping((f1, f2)))
        beta = float(rep.margin)
        method = ("LP (HiGHS) over a continuous stable basis, Re Z_a affine in K; box by "
                  "corners (sign rows) and cutting planes (exact edge minima); recheck: "
                  "hinf_casadi.passivity (exact beta*, refined band minimum)")
    else:
        value = float(_minimum(worst_curve, fb_dense)[0])
        beta = math.nan
        method = ("LP (HiGHS) over a discrete basis (FIR + sections with poles e^{s_p T}), "
                  "fundamental harmonic K_eff = K_d(e^{jwT}) x ZOH x delay x filters up to "
                  f"{basis.n_images} fs; "
                  + ("alias terms by tangent cuts (every alias at its floor); " if alias_terms
                     else "alias terms neglected (fundamental only); ")
                  + "box by corners and cutting planes; recheck: exact box minimum per "
                  "frequency on a 4x denser grid with Brent refinement")
    t_end = time.perf_counter()
    return DampingLimit(
        ns_per_m=value, controller=K, method=method, lp_value=float(t), band_hz=(f1, f2),
        actuator=actuator, uncertainty=uncertainty, dsp=dsp, structure_damping_ns_per_m=d,
        above_hz=above_hz, floor_slack_ns_per_m=float(slack_min),
        critical_frequency_hz=float(f_crit), passivity_margin=beta,
        feedthrough_kg=float(controller_matrices(K)[3][0, 0]), basis=basis, n_basis=nb,
        n_rounds=n_rounds, n_rows=int(rows.matrices()[0].shape[0]),
        frequency_hz=readonly(f_chk), worst_added_damping=readonly(curve), repair_scale=scale,
        timings={"lp": t_lp, "recheck": t_end - t_re, "total": t_end - t0},
        alias_terms=bool(alias_terms and dsp is not None))
