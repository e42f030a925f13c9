"""Passivity of the controller *as implemented* on a DSP: the deficit curve d(f).

A controller running on a DSP chain (:class:`hinf_casadi.sampling.Sampled`: ADC,
``delay_samples`` of computation, K_d(z), zero-order hold, analog filters F before the
ADC or after the DAC, an optional sensor filter S) is not an LTI one-port: the
sampler folds every frequency w_n = w + n w_s (w_s = 2 pi fs) onto w. This module
certifies the sampled loop on a class of structures by its harmonic (lifted)
frequency response.

**The lifted loop.** With the package's convention (u = K a, Z_a = Z_0 + H K s,
:mod:`hinf_casadi.robust.passivity`), the force the actuator exerts on the structure is
F = -Z_0 v - H u, with the actuator's passive impedance and the command's reaction

    Z_0(s) = m0 s (c s + k) / P(s),   H(s) = m0 s^2 / P(s),   P = m0 s^2 + c s + k.

For a velocity v with components V_n at w_n, ideal sampling, the delay, K_d and the
ZOH give the command at every harmonic m (T = 1/fs, the 1/T of sampling cancels the T
of the hold)

    U_m = beta(w) b_m sum_n c_n V_n,   beta = K_d(e^{j w T}) e^{-j w T d},
    b_m = F_o(j w_m) H_0(j w_m),       c_n = F_i(j w_n) S(j w_n) j w_n,

with H_0(j w) = (1 - e^{-j w T}) / (j w T) (unit DC gain). The implemented actuator is
the harmonic impedance diag(Z_0(j w_n)) + beta h b^T c (h_n = H(j w_n)); its diagonal
entry at n = 0 is the *fundamental* impedance

    Z_a,impl(j w) = Z_0 + H K_eff(j w) j w,   K_eff = K_d(e^{j w T}) ZOH LPF e^{-j w T d}

(:meth:`Sampled.multiplier`). A structure is diagonal in the harmonics (LTI), with
Z_n = Z_s(j w_n) + Z_0(j w_n). By the matrix determinant lemma the sampled loop closes
through the scalar

    L(w) = sum_n p_n / Z_n,   p_n = beta h_n q_n,   q_n = b_n c_n = F S(j w_n) H_0 j w_n,

(L = -K_d z^{-d} G_d(e^{j w T}) with G_d the ZOH-equivalent of the analog loop, as in
:mod:`hinf_casadi.dsp.loop`), and the loop is stable iff 1 + L has no encirclement
(K_d stable, the filters stable, the structure passive and the actuator strictly
passive, so the open loop is stable). Only the products q_n enter: the certificate
does not depend on where the filters sit.

**The structure class.** If Re Z_s(j w) >= d(w) at every w, then Re Z_n >= e_n :=
d(|w_n|) + Re Z_0(j w_n) > 0 and 1/Z_n lies in the disk of centre 1/(2 e_n) and radius
1/(2 e_n); so L lies in the Minkowski sum of the disks p_n D(1/(2 e_n), 1/(2 e_n)), one
disk. If that disk avoids -1 at every w (a convex set containing 0 that avoids -1
avoids the whole ray (-inf, -1]), adding damping to the structure moves L inside the
disk to 0 without crossing -1: no encirclement for any structure of the class
(homotopy), for every actuator in the box.

**Which d.** The disks couple the harmonics, so d is not unique; this module takes,
per fold w in (0, fs/2]:

* *aliases* n != 0 (|w_n| >= fs/2): an alias radius eps is shared in proportion to
  sqrt(|p_n|) (the share that minimizes the total damping asked for); harmonic n
  needs e_n >= max|p_n| / eps_n, i.e. a deficit
  d_n = max(0, max|p_n| / eps_n - min Re Z_0(j w_n)), with the max and min over the box
  in closed form (``_box_bounds``); eps (at most :data:`ALIAS_BUDGET`, tried on a
  log grid) is chosen per fold to ask the least total damping d_0 + sum d_n of the
  fold's harmonics;
* *with a floor* (the damping the structure is assumed to bring): a fold whose
  least-total choice asks more than the floor somewhere is re-allocated with every
  alias harmonic, and the tail, given at most its floor (a capped water-filling per
  radius, any radius below 1: :func:`_capped_fill`), keeping the choice with the least
  excess over the floor, then the least total. Both choices are valid curves; the
  capped one is the row a design for the chain imposes (:func:`alias_coefficients`);
* the *tail* |n| > N: bounded analytically with d = 0 (only passivity; its floor in
  the capped choice), using
  |F S(j w)| <= prod (w_c / |w|)^order and |H_0 j w| = (2/T)|sin(w T/2)|; the sum
  converges only if the filters have relative degree >= 2 (the one-port sees
  s F v); N grows until the tail takes at most half the budget;
* the *fundamental* n = 0: with a = sum_{n != 0} max|p_n| / e_n <= eps (all aliases in
  a disk of radius a around 0), -1 is avoided iff |1 + p_0 x| - |p_0| x > a,
  x = 1/(2 e_0), which gives exactly

      d(w) = max(0, (-Re Z_a,impl + a |p_0| + a^2 Re Z_0) / (1 - a^2))

  maximized over the box (the -Re Z_a,impl part exactly, by the closed form of
  :func:`hinf_casadi.robust.passivity.added_damping_bounds`; the a-terms by the closed
  form bounds of |H| and Re Z_0, so an upper bound).
  At a = 0 this is the fundamental deficit max(0, -min over the box Re Z_a,impl).

What is *bounded*: every harmonic (explicitly up to N, analytically beyond). What is
*neglected*: the ADC's and DAC's non-idealities (quantization, jitter, slew), the
coefficient rounding of K_d, and behaviour between the grid frequencies (a dense
grid: :data:`PER_DECADE` per decade from ``f_lo_hz`` (default 0.1 Hz; below it the
deficit is taken as 0: it vanishes like f^4 as f -> 0 for a stable K_d) to fs/2, a
linear grid near fs/2, and a refinement around the largest local maxima).

The statement is: K_d stable (|z| < 1), the chain strictly proper with relative
degree >= 2 (so the implemented controller has no feed-through: the DSP adds no
instantaneous mass and the s -> infinity condition D_K >= 0 of the continuous theory
holds by construction), the structure LTI and passive, Re Z_s(j w) >= d(w) at every w
up to infinity (d = 0 beyond the computed harmonics; where a capped fold gave the tail
its floor, the curve carries that floor to :data:`TAIL_FLOOR_TO_HZ`), every actuator in
the box
(k > 0, c > 0). "Stable" means no closed-loop pole with |z| >= 1 at the sampling
instants (the strict inequality gives asymptotic stability).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .. import _validate as v
from .._result import Result
from ..exceptions import ParameterError
from ..lft import controller_matrices
from ..models import ProofMassActuator
from ..sampling import Sampled, structure_damping_floor, zoh_response
from ..structures import Structure, as_structure
from ..uncertainty import ActuatorUncertainty
from .passivity import _worst_on_box, box_limit
from .report import readonly

__all__ = ["SampledPassivityReport", "DeficitCheck", "sampled_passivity", "alias_coefficients",
           "ALIAS_BUDGET", "DEFICIT_TOL"]

#: largest alias radius eps (of the unit distance from 0 to -1) a fold may leave to its
#: alias harmonics; the radius asking the least total damping is chosen below it
ALIAS_BUDGET = 0.5
#: a deficit at or below this (N s/m) counts as none; floors are met within it
DEFICIT_TOL = 1e-6
#: points per decade of the fold grid
PER_DECADE = 300
#: points of the linear grid near fs/2
_N_LINEAR = 400
#: explicit alias harmonics: start, cap
_N_HARM, _N_HARM_MAX = 6, 200
#: alias radii tried per fold (the one asking least total damping is kept)
_RADII = np.geomspace(1e-4, 0.9, 60)
#: where the capped allocation gave the tail its floor, the curve carries it up to here (Hz)
TAIL_FLOOR_TO_HZ = 1e9
#: with a floor, radii tried as multiples of the radius with every alias at its floor
_CAP_SCALES = np.concatenate([[1.0], np.geomspace(1.0 + 1e-3, 4.0, 20)])
#: local maxima of the deficit refined, and the points between each one's neighbours
_N_REFINE, _REFINE_POINTS = 8, 41
#: a discrete controller pole with |z| >= 1 - this is unstable
_DISCRETE_TOL = 1e-12


@dataclass(frozen=True, eq=False)
class DeficitCheck(Result):
    """Does a structure's own driving-point damping meet a deficit curve?

    Attributes
    ----------
    status : str
        ``"meets"`` (Re Z_s >= d wherever d > 0, with the stated phase error),
        ``"fails"`` (Re Z_s < d somewhere even at the most favourable phase) or
        ``"inconclusive"`` (the phase error decides, or d > 0 outside the measured
        band).
    margin_ns_per_m : float
        min over the checked frequencies of (worst-case Re Z_s - d), N s/m.
    worst_frequency_hz : float
        Where that minimum is.
    checked_band_hz : (float, float)
        Frequencies where Re Z_s is known (a model: (0, inf)).
    uncovered_hz : (float, float) or None
        Range of the frequencies with d > 0 outside the known band (None: none).
    phase_error_deg : float
        The phase error accounted for.
    structure : str
        What was checked.
    """

    status: str
    margin_ns_per_m: float
    worst_frequency_hz: float
    checked_band_hz: tuple
    uncovered_hz: tuple | None
    phase_error_deg: float
    structure: str

    @property
    def meets(self) -> bool:
        """True when the certificate covers this structure."""
        return self.status == "meets"

    def summary(self) -> str:
        """One line: status, margin and where."""
        text = (f"{self.structure}: {self.status}; min (Re Z_s - d) = "
                f"{self.margin_ns_per_m:.4g} N s/m at {self.worst_frequency_hz:.4g} Hz")
        if self.phase_error_deg:
            text += f" (phase error +-{self.phase_error_deg:g} deg)"
        if self.uncovered_hz is not None:
            text += (f"; d > 0 outside the measured band at {self.uncovered_hz[0]:.4g}-"
                     f"{self.uncovered_hz[1]:.4g} Hz")
        return text


@dataclass(frozen=True, eq=False)
class SampledPassivityReport(Result):
    """Certificate of the implemented driving-point impedance (module docstring).

    Attributes
    ----------
    margin : float
        beta*_s: the largest scaling of the actuator box at which the certified
        deficit stays at or below the floor at every frequency (``inf`` without
        uncertainty when it does, 0 when the nominal actuator already exceeds it).
    frequency_hz : numpy.ndarray
        Frequencies of the deficit curve, increasing (Hz; up to (N + 1/2) fs).
    deficit_ns_per_m : numpy.ndarray
        d(f) at box scaling 1 (N s/m): the driving-point damping the structure must
        have for the certificate to hold. Below fs/2 the fundamental term with the
        alias budget, above fs/2 the alias terms' share.
    fundamental_deficit_ns_per_m : numpy.ndarray
        max(0, -min over the box of Re Z_a,impl(f)) at the same frequencies (no
        alias budget), N s/m.
    critical_frequency_hz : float
        Where d is largest (nan when d = 0 everywhere).
    critical_point : tuple of float
        (Delta_k, Delta_c) of the box point of the fundamental minimum there.
    floor_ns_per_m : float
        The damping the structure is assumed to bring, N s/m (0: none).
    floor_above_hz : float or None
        The floor applies above this frequency (None: at every frequency).
    floor_below_ns_per_m : float
        The damping assumed below ``floor_above_hz`` (N s/m; 0 unless stated, e.g. the
        0.5 N s/m tolerance of a design's floor rows).
    alias_budget : float
        The largest alias radius eps allowed (module docstring).
    alias_harmonics : int
        N: harmonics |n| <= N computed explicitly, the tail bounded beyond.
    tail_bound : float
        Largest analytic bound of the tail's share of the distance to -1.
    controller_stable : bool
        K_d has every pole strictly inside the unit circle.
    relative_degree : int
        Total order of the chain's analog low-pass filters.
    dsp : Sampled
        The chain.
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    controller : control.StateSpace
        The discrete controller K_d (dt = 1/fs) certified.
    method : str
    timings : dict
    """

    margin: float
    frequency_hz: np.ndarray
    deficit_ns_per_m: np.ndarray
    fundamental_deficit_ns_per_m: np.ndarray
    critical_frequency_hz: float
    critical_point: tuple
    floor_ns_per_m: float
    floor_above_hz: float | None
    alias_budget: float
    alias_harmonics: int
    tail_bound: float
    controller_stable: bool
    relative_degree: int
    dsp: Sampled
    actuator: ProofMassActuator
    uncertainty: ActuatorUncertainty
    controller: object = None
    method: str = ""
    timings: dict = field(default_factory=dict)
    floor_below_ns_per_m: float = 0.0

    _plotter = "plot_deficit"

    # ------------------------------------------------------------------ figures
    @property
    def certifiable(self) -> bool:
        """K_d stable and the aliases bounded (filters of relative degree >= 2)."""
        return bool(self.controller_stable and np.all(np.isfinite(self.deficit_ns_per_m)))

    @property
    def passive(self) -> bool:
        """d = 0 at every frequency: stable on every passive structure."""
        return bool(self.certifiable and self.max_deficit_ns_per_m() <= DEFICIT_TOL)

    @property
    def certified(self) -> bool:
        """beta*_s >= 1: the deficit over the whole box stays at or below the floor."""
        return bool(self.margin >= 1.0)

    def floor(self, frequency_hz) -> np.ndarray:
        """The assumed floor at ``frequency_hz`` (Hz), N s/m."""
        return structure_damping_floor(frequency_hz, self.floor_ns_per_m, self.floor_above_hz,
                                       self.floor_below_ns_per_m)

    def max_deficit_ns_per_m(self, band_hz=None) -> float:
        """Largest deficit d(f) (N s/m), over ``band_hz`` (Hz) or every frequency.

        Parameters
        ----------
        band_hz : (float, float), optional
            Band in Hz; default every computed frequency.

        Returns
        -------
        float
        """
        d, f = self.deficit_ns_per_m, self.frequency_hz
        if band_hz is not None:
            lo, hi = v.band_hz(band_hz)
            sel = (f >= lo) & (f <= hi)
            if not np.any(sel):
                return 0.0
            d = d[sel]
        return float(np.max(d)) if d.size else 0.0

    def deficit_at(self, frequency_hz) -> np.ndarray:
        """d at ``frequency_hz`` (Hz), interpolated in log frequency (0 beyond the curve).

        Parameters
        ----------
        frequency_hz : array_like

        Returns
        -------
        numpy.ndarray
        """
        f = np.asarray(frequency_hz, dtype=float)
        fx = self.frequency_hz
        out = np.interp(np.log(np.maximum(f, fx[0])), np.log(fx), self.deficit_ns_per_m,
                        right=0.0)
        # between two grid points the larger neighbour (no under-estimate at a peak)
        i = np.clip(np.searchsorted(fx, f), 1, fx.size - 1)
        nb = np.maximum(self.deficit_ns_per_m[i - 1], self.deficit_ns_per_m[i])
        return np.where(f > fx[-1], 0.0, np.maximum(out, np.where(f >= fx[0], nb, out)))

    # ------------------------------------------------------------------ structures
    def check(self, structure, *, phase_error_deg=None) -> DeficitCheck:
        """Does this structure's own driving-point damping Re Z_s(j w) meet d(f)?

        Parameters
        ----------
        structure : object
            Any form :func:`hinf_casadi.structures.as_structure` accepts: a model
            (exact Re Z_s) or a measured FRF (:class:`MeasuredStructure`,
            ``control.FrequencyResponseData``).
        phase_error_deg : float, optional
            Phase uncertainty of the data in degrees (>= 0); default the
            structure's own (``MeasuredStructure.phase_error_deg``) or 0. Re Z_s =
            |Z_s| cos(arg Z_s) is then taken at its worst (for "meets") and best
            (for "fails") within +-phase_error_deg: 1 deg at a 0.3 kg point at
            1.5 kHz moves it by about +-49 N s/m.

        Returns
        -------
        DeficitCheck
            ``"inconclusive"`` when d > 0 outside the measured band or when the
            phase error decides.

        Raises
        ------
        ParameterError
            ``structure`` is None (the design model is not a structure to check).
        """
        st = as_structure(structure)
        if st is None:
            raise ParameterError("structure = None; allowed: a structure model or a measured "
                                 "FRF (the design model has no driving-point damping to "
                                 "check)")
        if phase_error_deg is None:
            phase_error_deg = getattr(st, "phase_error_deg", 0.0)
        phi = math.radians(v.in_range("phase_error_deg", phase_error_deg, 0.0, 90.0))
        lo, hi = st.frequency_range_hz
        f, d = self.frequency_hz, self.deficit_ns_per_m
        inside = (f >= lo) & (f <= hi)
        need = d > DEFICIT_TOL
        outside = need & ~inside
        fc = f[inside]
        dc = d[inside]
        if st.has_model:
            # also the structure's own resonances, where Re Z_s dips
            poles = np.linalg.eigvals(np.asarray(st.state_space().A, dtype=float)) \
                if st.state_space().nstates else np.zeros(0)
            fp = np.abs(poles.imag) / (2 * math.pi)
            fp = fp[(fp > f[0]) & (fp < f[-1])]
            fc = np.concatenate([fc, fp])
            dc = np.concatenate([dc, self.deficit_at(fp)])
            order = np.argsort(fc)
            fc, dc = fc[order], dc[order]
        if fc.size:
            z = _impedance(st, fc)
            mag, ang = np.abs(z), np.abs(np.angle(z))
            worst = mag * np.cos(np.minimum(math.pi, ang + phi))
            best = mag * np.cos(np.maximum(0.0, ang - phi))
            gap = worst - dc
            i = int(np.argmin(gap))
            margin, f_worst = float(gap[i]), float(fc[i])
            fails = bool(np.any((best < dc - DEFICIT_TOL) & (dc > DEFICIT_TOL)))
            short = bool(np.any((gap < -DEFICIT_TOL) & (dc > DEFICIT_TOL)))
        else:
            margin, f_worst, fails, short = math.nan, math.nan, False, False
        uncovered = None
        if np.any(outside):
            uncovered = (float(f[outside].min()), float(f[outside].max()))
        if fails:
            status = "fails"
        elif short or uncovered is not None or not self.certifiable:
            status = "inconclusive"
        else:
            status = "meets"
        return DeficitCheck(status=status, margin_ns_per_m=margin,
                            worst_frequency_hz=f_worst,
                            checked_band_hz=(float(lo), float(hi)), uncovered_hz=uncovered,
                            phase_error_deg=math.degrees(phi), structure=st.describe())

    def structure_damping(self, structure, *, phase_error_deg=None, n_points: int = 2000):
        """A structure's own driving-point damping Re Z_s on this report's frequency range.

        Parameters
        ----------
        structure : object
            Any form :func:`hinf_casadi.structures.as_structure` accepts.
        phase_error_deg : float, optional
            Phase uncertainty (deg); default the structure's own or 0.
        n_points : int
            Log-spaced frequencies (the structure's resonances are added).

        Returns
        -------
        frequency_hz, low, high : numpy.ndarray
            Re Z_s (N s/m) at its worst and best within the phase error, where the
            structure is known.
        """
        st = as_structure(structure)
        if st is None:
            raise ParameterError("structure = None; allowed: a structure model or a measured FRF")
        if phase_error_deg is None:
            phase_error_deg = getattr(st, "phase_error_deg", 0.0)
        phi = math.radians(v.in_range("phase_error_deg", phase_error_deg, 0.0, 90.0))
        lo, hi = st.frequency_range_hz
        f0, f1 = max(self.frequency_hz[0], lo), min(self.frequency_hz[-1], hi)
        if not f1 > f0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        f = np.geomspace(f0, f1, v.integer("n_points", n_points, 2, None))
        if st.has_model and st.state_space().nstates:
            fp = np.abs(np.linalg.eigvals(np.asarray(st.state_space().A, dtype=float)).imag)
            fp = fp / (2 * math.pi)
            f = np.unique(np.concatenate([f, fp[(fp > f0) & (fp < f1)]]))
        z = _impedance(st, f)
        mag, ang = np.abs(z), np.abs(np.angle(z))
        return (f, mag * np.cos(np.minimum(math.pi, ang + phi)),
                mag * np.cos(np.maximum(0.0, ang - phi)))

    # ------------------------------------------------------------------ words
    def assumptions(self) -> str:
        """What the verdict rests on, in one sentence."""
        return ("assumes K_d stable, the chain strictly proper (analog filters of relative "
                f"degree {self.relative_degree} >= 2, so no feed-through: D_K >= 0 holds), "
                "the structure LTI and passive, its driving-point damping Re Z_s(j w) >= "
                "d(f) at every frequency up to infinity, and the actuator inside the box; "
                "stable means no sampled-loop pole with |z| >= 1")

    def verdict(self) -> str:
        """For which structures the implemented loop is proven stable, in one sentence."""
        chain = self.dsp.describe()
        if not self.controller_stable:
            return (f"no structure-independent guarantee on {chain}: the discrete controller "
                    "is unstable")
        if not self.certifiable:
            return (f"no structure-independent guarantee on {chain}: the analog filters "
                    f"have relative degree {self.relative_degree} < 2, so the alias terms "
                    "(the one-port sees s F v) are not bounded")
        dmax = self.max_deficit_ns_per_m()
        if dmax <= DEFICIT_TOL:
            return (f"as implemented on {chain}: stable on every passive structure over the "
                    f"whole actuator box ({self.assumptions()})")
        f_lo = float(self.frequency_hz[self.deficit_ns_per_m > DEFICIT_TOL].min())
        f_hi = float(self.frequency_hz[self.deficit_ns_per_m > DEFICIT_TOL].max())
        floor = (f"; the assumed floor {self.floor_ns_per_m:g} N s/m"
                 + (f" above {self.floor_above_hz:g} Hz" if self.floor_above_hz else "")
                 + (f" ({self.floor_below_ns_per_m:g} below)"
                    if self.floor_above_hz and self.floor_below_ns_per_m else "")
                 + (" covers it (beta*_s = " if self.certified else " does not cover it "
                    "(beta*_s = ") + f"{_fmt(self.margin)})")
        return (f"as implemented on {chain}: stable on every passive structure whose "
                f"driving-point damping is at least d(f), up to {dmax:.4g} N s/m at "
                f"{self.critical_frequency_hz:.4g} Hz (d > 0 over {f_lo:.4g}-{f_hi:.4g} Hz)"
                f"{floor} ({self.assumptions()})")

    def summary(self) -> str:
        """One line: beta*_s, the largest deficit and where."""
        return (f"beta*_s = {_fmt(self.margin)}; max deficit {self.max_deficit_ns_per_m():.4g}"
                f" N s/m at {self.critical_frequency_hz:.4g} Hz (fundamental "
                f"{float(np.max(self.fundamental_deficit_ns_per_m)):.4g}); "
                f"floor {self.floor_ns_per_m:g} N s/m; {self.dsp.describe()}")


def _impedance(st, f: np.ndarray) -> np.ndarray:
    """Z_s(j w) = j w / G(j w) of a structure, batched for a model (many frequencies)."""
    G = st.state_space() if type(st).impedance is Structure.impedance else None
    if G is None or not G.nstates:
        return st.impedance(f)
    A, B, C, D = controller_matrices(G)
    n = A.shape[0]
    out = np.empty(f.shape, dtype=complex)
    for i in range(0, f.size, 4096):
        s = 2j * math.pi * f[i:i + 4096]
        x = np.linalg.solve(s.reshape(-1, 1, 1) * np.eye(n) - A,
                            np.broadcast_to(B.astype(complex), (s.size, n, 1)))
        g = (C @ x)[:, 0, 0] + D[0, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[i:i + 4096] = s / g
    return out


def _fmt(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.4g}"


# --------------------------------------------------------------------------- computation


def _discrete_frf(K: ct.StateSpace, dsp: Sampled, f: np.ndarray) -> np.ndarray:
    """K_d(e^{j w T}) at ``f`` (Hz): a discrete K directly, a continuous one by Tustin's warp."""
    A, B, C, D = controller_matrices(K)
    if K.isctime():
        s = 1j * dsp.warp(f)
    else:
        s = np.exp(2j * math.pi * f / dsp.fs)
    n = A.shape[0]
    if n == 0:
        return np.full(f.shape, complex(D[0, 0]))
    M = s.reshape(-1, 1, 1) * np.eye(n) - A
    x = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (f.size, n, 1)))
    return ((C @ x)[:, 0, 0] + D[0, 0]).reshape(f.shape)


def _signed_response(fn, w):
    """fn at |w| (Hz), conjugated where w < 0 (real-coefficient systems)."""
    r = fn(np.abs(w) / (2 * math.pi))
    return np.where(w < 0, np.conj(r), r)


def _actuator_terms(w, m0, k, c):
    """(h, Z_0) = (m0 s^2 / P, m0 s (c s + k) / P) at s = j w, broadcast over k, c."""
    s = 1j * w
    P = m0 * s * s + c * s + k
    return m0 * s * s / P, m0 * s * (c * s + k) / P


def _box_bounds(w, actuator, uncertainty, box: float):
    """Exact max |H(j w)|, min and max Re Z_0(j w) over the box (any w, elementwise).

    With a = (k - m0 w^2)^2: |H| = m0 w^2 / sqrt(a + c^2 w^2) and
    Re Z_0 = m0^2 w^4 c / (a + c^2 w^2). Both fall as a grows, so the extreme k is the
    one closest to (max) or farthest from (min) m0 w^2; in c, |H| falls and
    c / (a + c^2 w^2) rises up to c = sqrt(a) / w and falls beyond it.
    """
    m0 = actuator.mass
    k_lo = actuator.stiffness - box * uncertainty.stiffness
    k_hi = actuator.stiffness + box * uncertainty.stiffness
    c_lo = actuator.damping - box * uncertainty.damping
    c_hi = actuator.damping + box * uncertainty.damping
    w = np.abs(np.asarray(w, dtype=float))
    w2 = w * w
    mw2 = m0 * w2
    a_min = (np.clip(mw2, k_lo, k_hi) - mw2) ** 2
    a_max = np.maximum((k_lo - mw2) ** 2, (k_hi - mw2) ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        hmax = mw2 / np.sqrt(a_min + c_lo * c_lo * w2)

        def re_z0(a, c):
            return m0 * m0 * w2 * w2 * c / (a + c * c * w2)

        c_opt = np.clip(np.sqrt(a_min) / np.where(w > 0, w, 1.0), c_lo, c_hi)
        z0max = re_z0(a_min, c_opt)
        z0min = np.minimum(re_z0(a_max, c_lo), re_z0(a_max, c_hi))
    return hmax, z0min, z0max


def _fold_grid(fs: float, f_lo: float) -> np.ndarray:
    nyq = fs / 2
    n = int(max(64, PER_DECADE * math.log10(nyq / f_lo)))
    f = np.concatenate([np.geomspace(f_lo, nyq, n), np.linspace(nyq / 4, nyq, _N_LINEAR)])
    f = np.unique(f)
    return f[(f > 0) & (f <= nyq)]


def _tail_sum(dsp: Sampled, N: int) -> float:
    """Upper bound of sum_{|n| >= N} |F S(j w_n)| for every fold w in [0, w_s/2] (N >= 2)."""
    r = dsp.relative_degree()
    if r < 2:
        return math.inf
    logrho = sum(f.order * math.log(2 * math.pi * f.cutoff_hz) for f in dsp.filters())
    ws = 2 * math.pi * dsp.fs
    # |F(j w)| <= (rho/|w|)^r; |w + n w_s| >= (|n| - 1/2) w_s for |n| >= N; g(x) = x^-r is
    # convex, so g(k - 1/2) <= integral_{k-1}^{k} g (midpoint rule) and
    # sum_{k >= N} g(k - 1/2) <= integral_{N-1}^inf g = (N - 1)^(1 - r) / (r - 1); both signs
    return 2.0 * math.exp(r * (logrho / r - math.log(ws))) * (N - 1.0) ** (1 - r) / (r - 1)


class _Lifted:
    """The harmonic data of one controller on one chain (box independent parts)."""

    def __init__(self, K, dsp, actuator, uncertainty, f_fold):
        self.dsp, self.actuator, self.uncertainty = dsp, actuator, uncertainty
        fs = dsp.fs
        T = 1.0 / fs
        self.f = f_fold
        self.w = 2 * math.pi * f_fold
        kd = _discrete_frf(K, dsp, f_fold)
        self.beta = kd * np.exp(-2j * math.pi * f_fold * dsp.delay_samples * T)
        # the fundamental K_eff = K_d x ZOH x delay x filters
        self.k_eff = kd * dsp.multiplier(f_fold)
        self.sin = np.abs(np.sin(math.pi * f_fold * T)) * 2.0 / T   # |H_0(j w_n) w_n|
        # q_0 = F S(j w) H_0(j w) j w at the fold itself
        self.q0 = (zoh_response(f_fold, fs) * dsp.filter_response(f_fold)
                   * 2j * math.pi * f_fold)

    def harmonic_q(self, n: np.ndarray) -> tuple:
        """(w_n, q_n) for harmonics n (shape (nf, nn))."""
        ws = 2 * math.pi * self.dsp.fs
        wn = self.w[:, None] + n[None, :] * ws
        T = 1.0 / self.dsp.fs
        h0 = (1 - np.exp(-1j * wn * T)) / (1j * wn * T)
        filt = _signed_response(self.dsp.filter_response, wn)
        return wn, filt * h0 * 1j * wn


def _harmonics(N: int) -> np.ndarray:
    return np.array([j for j in range(-N, N + 1) if j != 0], dtype=float)


def _tail_per_beta(lift: _Lifted, box: float, N: int, floor: float = 0.0) -> np.ndarray:
    """The tail's share of the distance to -1 per unit |beta| (module docstring): |p_n| <=
    |beta| (2/T)|sin| |F| |h| with e_n >= floor + min Re Z_0 (far above the suspension
    mode |H| falls and Re Z_0 rises with w, so w_tail bounds every |w_n| >= w_tail);
    ``floor`` (N s/m) is the damping the tail harmonics are given (0: none)."""
    act, unc = lift.actuator, lift.uncertainty
    w_tail = (N + 0.5) * 2 * math.pi * lift.dsp.fs
    ht, zt, _ = _box_bounds(np.array([w_tail]), act, unc, box)
    with np.errstate(divide="ignore", invalid="ignore"):
        tail = (lift.sin * _tail_sum(lift.dsp, N + 1) * float(ht[0])
                / (float(zt[0]) + float(floor)))
    return np.where(np.isnan(tail), np.inf, tail)


def _tail_floor(dsp: Sampled, N: int, floor: float, above_hz, below: float) -> float:
    """The least floor over the tail harmonics |f| >= (N + 1/2) fs (N s/m)."""
    tf = float(structure_damping_floor((N + 0.5) * dsp.fs, floor, above_hz, below))
    return tf if above_hz is None else min(tf, float(floor))


def _capped_fill(pmax, zmin, cap, target):
    """Least total alias damping with each d_n in [0, cap_n] and sum p_n / (d_n + zmin_n) <=
    target (per fold; rows where even the caps do not reach the target give inf).

    By the KKT conditions d_n = clip(sqrt(p_n / mu) - zmin_n, 0, cap_n); the sum falls as
    mu falls, so mu is found by bisection in log space.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        at_cap = (pmax / (zmin + cap)).sum(axis=1)
    ok = at_cap <= target * (1 + 1e-12)
    d = np.where(ok[:, None], cap, np.inf)
    rows = np.flatnonzero(ok & ((pmax / zmin).sum(axis=1) > target))
    d[ok & ~np.isin(np.arange(ok.size), rows)] = 0.0
    if rows.size:
        p, z, c, t = pmax[rows], zmin[rows], cap[rows], target[rows]
        lo = np.full(rows.size, -80.0)      # log mu: small mu -> d at the caps
        hi = np.full(rows.size, 80.0)
        for _ in range(48):
            mid = 0.5 * (lo + hi)
            dn = np.clip(np.sqrt(p * np.exp(-mid)[:, None]) - z, 0.0, c)
            good = (p / (dn + z)).sum(axis=1) <= t
            lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
        d[rows] = np.clip(np.sqrt(p * np.exp(-lo)[:, None]) - z, 0.0, c)
    return d


def _deficit(lift: _Lifted, box: float, budget: float, N: int, caps=None):
    """(d_fold, d_alias (nf, nn), fund_fold, worst point, n, tail, re-allocated folds) at
    box scaling ``box``.

    ``caps`` = (floor at the folds (nf,), floor at the aliases (nf, nn), floor of the tail
    |n| > N): folds whose least-total allocation exceeds the floor are re-allocated with
    every alias capped at its floor and the tail given its floor (:func:`_capped_fill`,
    any radius below 1), when that lowers the excess.
    """
    act, unc = lift.actuator, lift.uncertainty
    # fundamental: exact worst over the box of Re Z_a,impl
    if box > 0:
        worst, arg = _worst_on_box(lift.k_eff, lift.w, act, unc, box)
    else:
        worst, arg = _worst_on_box(lift.k_eff, lift.w, act, ActuatorUncertainty(0.0, 0.0),
                                   1.0)
    fund = -worst
    # alias harmonics: exact box bounds of |h_n| and Re Z_0(j w_n)
    n = _harmonics(N)
    wn, qn = lift.harmonic_q(n)
    hmax, zmin, _ = _box_bounds(wn, act, unc, box)
    pmax = np.abs(lift.beta)[:, None] * np.abs(qn) * hmax
    tail = np.abs(lift.beta) * _tail_per_beta(lift, box, N)
    tail = np.where(np.isnan(tail), np.inf, tail)
    # fundamental with the alias disk of radius a
    h0max, _, z0max = _box_bounds(lift.w, act, unc, box)
    p0 = np.abs(lift.beta * lift.q0) * h0max

    def fundamental(a, rows=slice(None)):
        """d_0 of the folds ``rows`` with an alias disk of radius a (one per fold)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            df = np.where(a < 1, (fund[rows] + a * p0[rows] + a * a * z0max[rows])
                          / (1 - a * a), np.inf)
        return np.where(np.isnan(df), np.inf, np.maximum(df, 0.0))

    root = np.sqrt(pmax)
    tot = root.sum(axis=1)
    best = None
    for a_target in _RADII[_RADII <= budget]:
        share = np.maximum(a_target - tail, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            eps_n = share[:, None] * root / np.where(tot > 0, tot, 1.0)[:, None]
            need = np.where(pmax > 0, pmax / eps_n, 0.0)
            da = np.maximum(0.0, need - zmin)
            da = np.where(np.isfinite(da), da, np.inf)
            a = (pmax / (zmin + da)).sum(axis=1) + tail
            a = np.where(np.isfinite(a) & (share > 0) | (tot == 0), a, np.inf)
        df = fundamental(a)
        total = df + da.sum(axis=1)
        if best is None:
            best = (total, df, da)
        else:
            better = total < best[0]
            best = (np.where(better, total, best[0]), np.where(better, df, best[1]),
                    np.where(better[:, None], da, best[2]))
    _, d_fold, d_alias = best
    moved = np.zeros(d_fold.shape, dtype=bool)
    if caps is not None:
        tail_cap = np.abs(lift.beta) * _tail_per_beta(lift, box, N, caps[2])
        tail_cap = np.where(np.isnan(tail_cap), np.inf, tail_cap)
        new_fold, new_alias = _reallocate(d_fold, d_alias, caps[:2], pmax, zmin, tail_cap,
                                          fundamental)
        moved = (new_fold != d_fold) | np.any(new_alias != d_alias, axis=1)
        d_fold, d_alias = new_fold, new_alias
    return d_fold, d_alias, np.maximum(fund, 0.0), arg, n, tail, moved


def _reallocate(d_fold, d_alias, caps, pmax, zmin, tail, fundamental):
    """Folds over the floor: the capped allocation with the least excess, then total
    (``tail``: the tail's share with its harmonics given their floor)."""
    cap0, cap = caps

    def excess(df, da):
        return np.maximum(np.maximum(df - cap0, 0.0), np.max(da - cap, axis=1, initial=0.0))

    ex = excess(d_fold, d_alias)
    rows = np.flatnonzero(ex > DEFICIT_TOL)
    if not rows.size:
        return d_fold, d_alias
    p, z, c, t = pmax[rows], zmin[rows], cap[rows], tail[rows]
    with np.errstate(divide="ignore", invalid="ignore"):
        a_cap = (p / (z + c)).sum(axis=1) + t        # every alias at its floor
    best_ex, best_tot = ex[rows], d_fold[rows] + d_alias[rows].sum(axis=1)
    best_df, best_da = d_fold[rows].copy(), d_alias[rows].copy()
    for scale in _CAP_SCALES:
        a_t = np.minimum(a_cap * scale, 1.0 - 1e-9)
        feasible = np.isfinite(a_cap) & (a_cap < 1.0)
        da = _capped_fill(p, z, c, np.where(feasible, a_t - t, 0.0))
        da = np.where(feasible[:, None], da, np.inf)
        with np.errstate(invalid="ignore"):
            a = (p / (z + da)).sum(axis=1) + t
        df = fundamental(np.where(np.isfinite(da).all(axis=1), a, np.inf), rows)
        e = np.maximum(np.maximum(df - cap0[rows], 0.0),
                       np.max(np.where(np.isfinite(da), da - c, np.inf), axis=1, initial=0.0))
        tot = df + da.sum(axis=1)
        better = (e < best_ex - DEFICIT_TOL) | ((e <= best_ex + DEFICIT_TOL) & (tot < best_tot))
        better &= np.isfinite(e)
        best_ex = np.where(better, e, best_ex)
        best_tot = np.where(better, tot, best_tot)
        best_df = np.where(better, df, best_df)
        best_da = np.where(better[:, None], da, best_da)
    d_fold, d_alias = d_fold.copy(), d_alias.copy()
    d_fold[rows], d_alias[rows] = best_df, best_da
    return d_fold, d_alias


def alias_coefficients(frequency_hz, dsp: Sampled, actuator: ProofMassActuator,
                       uncertainty: ActuatorUncertainty, box: float = 1.0,
                       structure_damping_ns_per_m: float = 0.0, above_hz=None,
                       harmonics: int = _N_HARM) -> tuple:
    """Per unit |K_d|: the alias radius S, |p_0| bound P and max Re Z_0 at fold frequencies.

    With every alias harmonic given exactly its floor (e_n = floor(|f_n|) + min Re Z_0),
    the alias disk has radius a = |K_d(e^{j w T})| S(f) and the fold is certified
    (module docstring) iff a < 1 and

        -min Re Z_a,impl(f) + |K_d|^2 (S P + S^2 (Z + floor(f))) <= floor(f),

    the row a design for the chain imposes (``alias = S P + S^2 (Z + floor)``, s^2/kg
    times N s/m units: N s/m per kg^2). The tail beyond ``harmonics`` is bounded as in
    the certificate, so S here is at least the certificate's for any N >= harmonics.

    Parameters
    ----------
    frequency_hz : array_like
        Fold frequencies in (0, fs/2] (Hz).
    dsp : Sampled
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    box : float
        Box scaling.
    structure_damping_ns_per_m, above_hz : float, float or None
        The floor (as :func:`sampled_passivity`).
    harmonics : int
        Alias harmonics |n| <= harmonics taken explicitly (>= 1).

    Returns
    -------
    S, P, Z, alias : numpy.ndarray
        S in 1/kg, P in N s/m per kg, Z in N s/m, alias = S P + S^2 (Z + floor) in
        N s/m per kg^2 (inf where the filters do not bound the tail).
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    nyq = dsp.fs / 2
    if np.any((f <= 0) | (f > nyq * (1 + 1e-12))):
        raise ParameterError(f"frequency_hz spans {f.min():g}-{f.max():g} Hz; allowed: fold "
                             f"frequencies in (0, fs/2 = {nyq:g}] Hz")
    lift = _Lifted(ct.ss([], [], [], [[1.0]], dsp.dt), dsp, actuator, uncertainty, f)
    N = v.integer("harmonics", harmonics, 1, _N_HARM_MAX)
    n = _harmonics(N)
    wn, qn = lift.harmonic_q(n)
    hmax, zmin, _ = _box_bounds(wn, actuator, uncertainty, box)
    cap = structure_damping_floor(np.abs(wn) / (2 * math.pi), structure_damping_ns_per_m,
                                  above_hz)
    tail_floor = _tail_floor(dsp, N, structure_damping_ns_per_m, above_hz, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        S = ((np.abs(qn) * hmax / (cap + zmin)).sum(axis=1)
             + _tail_per_beta(lift, box, N, tail_floor))
    h0max, _, z0max = _box_bounds(lift.w, actuator, uncertainty, box)
    P = np.abs(lift.q0) * h0max
    floor0 = structure_damping_floor(f, structure_damping_ns_per_m, above_hz)
    return S, P, z0max, S * P + S * S * (z0max + floor0)


def sampled_passivity(controller, dsp: Sampled, *, actuator: ProofMassActuator,
                      uncertainty: ActuatorUncertainty | None = None,
                      structure_damping_ns_per_m: float = 0.0, above_hz: float | None = None,
                      alias_budget: float = ALIAS_BUDGET,
                      f_lo_hz: float = 0.1,
                      floor_below_ns_per_m: float = 0.0) -> SampledPassivityReport:
    """Certificate of a controller's implemented driving-point impedance on a DSP chain.

    Parameters
    ----------
    controller : control.StateSpace or control.TransferFunction
        SISO u [N] = K a [m/s^2] (positive feedback): discrete with ``dt = 1/fs``
        (K_d, as :attr:`hinf_casadi.dsp.Implementation.controller`) or continuous
        (discretized by Tustin through :meth:`Sampled.warp`; poles above fs/2 are
        then kept, as ``fast_modes='keep'``).
    dsp : Sampled
        The chain (rate, delay, filters).
    actuator : ProofMassActuator
        Nominal actuator.
    uncertainty : ActuatorUncertainty, optional
        The box of eq (10) (default: none).
    structure_damping_ns_per_m : float
        The floor: damping (N s/m, >= 0) the structure is assumed to bring; beta*_s is
        the largest box scaling whose deficit stays at or below it.
    above_hz : float, optional
        The floor applies above this frequency only (below it the deficit must be 0);
        default at every frequency.
    alias_budget : float
        In (0, 1): the largest alias radius eps a fold may leave to its alias
        harmonics (module docstring); default :data:`ALIAS_BUDGET`.
    f_lo_hz : float
        Lowest fold frequency of the grid (Hz, > 0; default 0.1). Below it the deficit
        is taken as 0 (it vanishes like f^4 as f -> 0).
    floor_below_ns_per_m : float
        Damping (N s/m, >= 0) the structure is assumed to bring below ``above_hz``
        (default 0; a design's floor rows allow 0.5 N s/m there).

    Returns
    -------
    SampledPassivityReport

    Raises
    ------
    ParameterError
        A controller that is not SISO, a discrete one with another sample time, bad
        parameters.

    Examples
    --------
    >>> import control as ct, hinf_casadi as hc
    >>> from hinf_casadi.robust import sampled_passivity
    >>> act = hc.ProofMassActuator.paper()
    >>> rep = sampled_passivity(ct.ss([], [], [], [[0.0]], 1e-4), hc.Sampled(10e3),
    ...                         actuator=act)
    >>> rep.passive, rep.max_deficit_ns_per_m()
    (True, 0.0)
    """
    t0 = time.perf_counter()
    if not isinstance(dsp, Sampled):
        raise ParameterError(f"dsp is a {type(dsp).__name__}; allowed: a hinf_casadi.Sampled")
    if not isinstance(actuator, ProofMassActuator):
        raise ParameterError(f"actuator = {actuator!r}; allowed: a ProofMassActuator")
    if uncertainty is None:
        uncertainty = ActuatorUncertainty(0.0, 0.0)
    if not isinstance(uncertainty, ActuatorUncertainty):
        raise ParameterError(f"uncertainty = {uncertainty!r}; allowed: an ActuatorUncertainty")
    K = controller
    if isinstance(K, ct.TransferFunction):
        K = ct.ss(K)
    if not isinstance(K, ct.StateSpace):
        raise TypeError(f"controller must be a control.StateSpace or TransferFunction, got "
                        f"{type(controller).__name__}")
    if K.ninputs != 1 or K.noutputs != 1:
        raise ParameterError(f"controller has {K.ninputs} input(s) and {K.noutputs} "
                             "output(s); allowed: SISO")
    if not K.isctime():
        dt = K.dt
        if dt is True or not math.isclose(float(dt), dsp.dt, rel_tol=1e-9):
            raise ParameterError(f"controller.dt = {dt!r} s; allowed: 0 (continuous, Tustin) "
                                 f"or the chain's sample period 1/fs = {dsp.dt!r} s")
    elif dsp.method != "tustin":
        raise ParameterError(f"a continuous controller with method = {dsp.method!r}; allowed: "
                             "method='tustin' (or pass the discrete K_d)")
    floor = v.nonnegative("structure_damping_ns_per_m", structure_damping_ns_per_m, "N s/m")
    below = v.nonnegative("floor_below_ns_per_m", floor_below_ns_per_m, "N s/m")
    if above_hz is not None:
        above_hz = v.positive("above_hz", above_hz, "Hz")
    budget = v.in_range("alias_budget", alias_budget, 0.0, 1.0, lo_open=True, hi_open=True)
    f_lo = v.in_range("f_lo_hz", f_lo_hz, 0.0, dsp.nyquist_hz, lo_open=True, hi_open=True)
    A = controller_matrices(K)[0]
    if K.isctime():
        lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
        k_stable = bool(np.all(lam.real < 0))
    else:
        lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
        k_stable = bool(np.all(np.abs(lam) < 1 - _DISCRETE_TOL))
    limit = box_limit(actuator, uncertainty)
    f_fold = _fold_grid(dsp.fs, f_lo)
    lift = _Lifted(K, dsp, actuator, uncertainty, f_fold)
    # harmonics: grow N until the tail takes at most half the budget
    N = _N_HARM
    if dsp.relative_degree() >= 2:
        top = float(np.max(np.abs(lift.beta) * lift.sin)) / max(
            actuator.damping - uncertainty.damping, 1e-300)
        while N < _N_HARM_MAX and top * _tail_sum(dsp, N + 1) > budget / 2:
            N *= 2
    else:
        N = 1
    # refine the grid around the largest local maxima of the fold's deficit
    with np.errstate(divide="ignore", invalid="ignore"):
        d0 = _deficit(lift, 1.0, budget, N)[0]
    d0 = np.where(np.isfinite(d0), d0, -1.0)
    peaks = [i for i in range(1, d0.size - 1)
             if d0[i] > DEFICIT_TOL and d0[i] >= d0[i - 1] and d0[i] >= d0[i + 1]]
    peaks = sorted(peaks, key=lambda i: -d0[i])[:_N_REFINE]
    if peaks:
        f_fold = np.unique(np.concatenate(
            [f_fold] + [np.linspace(f_fold[i - 1], f_fold[i + 1], _REFINE_POINTS)
                        for i in peaks]))
        lift = _Lifted(K, dsp, actuator, uncertainty, f_fold)

    caps = None
    if floor > 0 or below > 0:
        fa = np.abs(f_fold[:, None] + _harmonics(N)[None, :] * dsp.fs)
        caps = (structure_damping_floor(f_fold, floor, above_hz, below),
                structure_damping_floor(fa, floor, above_hz, below),
                _tail_floor(dsp, N, floor, above_hz, below))

    def curve(box):
        return _deficit(lift, box, budget, N, caps)

    d_fold, d_alias, fund, arg, n, tail, moved = curve(1.0)
    # the curve at absolute frequencies: the fold's own term, then every alias
    fs = dsp.fs
    f_all = np.concatenate([f_fold] + [np.abs(f_fold + j * fs) for j in n])
    d_all = np.concatenate([d_fold] + [d_alias[:, i] for i in range(n.size)])
    # fundamental deficit at the alias frequencies: the fold's K_eff at f_n
    fund_alias = []
    for j in n:
        fa = np.abs(f_fold + j * fs)
        ke = _discrete_frf(K, dsp, fa) * dsp.multiplier(fa)
        wst, _ = _worst_on_box(ke, 2 * math.pi * fa, actuator, uncertainty, 1.0)
        fund_alias.append(np.maximum(-wst, 0.0))
    fund_all = np.concatenate([fund] + fund_alias)
    if np.any(moved):
        # the capped folds gave the tail |n| > N its floor: the structure must bring it
        # there too, so the curve carries the tail's floor beyond the computed harmonics
        f_tail = np.array([(N + 0.5) * fs * (1 + 1e-9), TAIL_FLOOR_TO_HZ])
        f_all = np.concatenate([f_all, f_tail])
        d_all = np.concatenate([d_all, np.full(2, caps[2])])
        fund_all = np.concatenate([fund_all, np.zeros(2)])
    order = np.argsort(f_all, kind="stable")
    f_all, d_all, fund_all = f_all[order], d_all[order], fund_all[order]
    keep = np.concatenate([[True], np.diff(f_all) > 0])
    f_all, d_all, fund_all = f_all[keep], d_all[keep], fund_all[keep]

    if np.any(d_all > DEFICIT_TOL):
        i = int(np.argmax(np.where(np.isfinite(d_all), d_all, np.inf)))
        f_crit = float(f_all[i])
        j = int(np.argmin(np.abs(f_fold - f_crit))) if f_crit <= fs / 2 else None
        crit = (tuple(float(x) for x in arg[j]) if j is not None else (math.nan, math.nan))
    else:
        f_crit, crit = math.nan, (math.nan, math.nan)

    # beta*_s: the largest box scaling whose deficit stays at or below the floor
    def meets(box):
        with np.errstate(divide="ignore", invalid="ignore"):
            df, da, *_ = curve(box)
        ok_f = np.all(df <= structure_damping_floor(f_fold, floor, above_hz, below)
                      + DEFICIT_TOL)
        fa = np.abs(f_fold[:, None] + n[None, :] * fs)
        ok_a = np.all(da <= structure_damping_floor(fa, floor, above_hz, below) + DEFICIT_TOL)
        return bool(ok_f and ok_a)

    if not k_stable or not np.all(np.isfinite(d_all)) or not meets(0.0):
        margin = 0.0
    elif uncertainty.stiffness == 0 and uncertainty.damping == 0:
        margin = math.inf
    else:
        hi = limit * (1 - 1e-9) if math.isfinite(limit) else 1e3
        if meets(hi):
            margin = hi
        else:
            # the unit box decides "certified": bisect from it when it meets the floor
            lo = 1.0 if hi > 1.0 and meets(1.0) else 0.0
            hi = hi if lo < hi else 1.0
            while hi - lo > 1e-3 * max(1.0, hi):
                mid = 0.5 * (lo + hi)
                if meets(mid):
                    lo = mid
                else:
                    hi = mid
            margin = lo
    method = (f"harmonic (lifted) frequency response on {f_fold.size} fold frequencies in "
              f"(0, fs/2]: fundamental exact over the box, {2 * N} alias harmonics with at "
              f"most {budget:g} of the distance to -1 (box bounds in closed form), the tail "
              "|n| > N bounded by the filters' roll-off")
    return SampledPassivityReport(
        margin=float(margin), frequency_hz=readonly(f_all), deficit_ns_per_m=readonly(d_all),
        fundamental_deficit_ns_per_m=readonly(fund_all), critical_frequency_hz=f_crit,
        critical_point=crit, floor_ns_per_m=float(floor),
        floor_above_hz=None if above_hz is None else float(above_hz),
        alias_budget=float(budget), alias_harmonics=int(N),
        tail_bound=float(np.max(tail)) if np.size(tail) else 0.0,
        controller_stable=k_stable, relative_degree=int(dsp.relative_degree()), dsp=dsp,
        actuator=actuator, uncertainty=uncertainty, controller=K, method=method,
        floor_below_ns_per_m=float(below) if above_hz is not None else 0.0,
        timings={"total": time.perf_counter() - t0})
