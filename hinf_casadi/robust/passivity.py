"""Passivity of the actuator + controller at its attachment point, and the damping it adds.

With the package's convention (u = K(s) a, a the acceleration of the attachment
point, positive feedback; u pushes the proof mass and reacts on the structure),
eqs (1)-(2) give the force the actuator exerts on the structure,
F = -(m0 s^2 / P(s)) (c0 s + k0 + K s^2) X1 with P = m0 s^2 + c0 s + k0. The
actuator + controller is therefore a one-port with the driving-point
*impedance* (force per unit velocity, a damper counted positive)

    Z_a(s) = m0 s (K(s) s^2 + c0 s + k0) / (m0 s^2 + c0 s + k0),

and a structure with driving-point mobility Y(s) moves as v = Y / (1 + Y Z_a) f.

* **Added damping.** Re Z_a(j w) in N s/m is the damping the actuator adds at the
  attachment point at w, for *any* structure; no structure model is needed.
* **Safety on every structure.** Every passive structure has a positive-real
  mobility Y. If K is stable and Re Z_a(j w) >= 0 at every w for every actuator in
  the error box, Z_a is positive real and the loop is stable on every strictly
  passive structure (passivity theorem: the negative-feedback loop of a
  positive-real and a strictly positive-real system is stable), whatever its modes,
  mass or mounting point. If Re Z_a(j w0) < 0 for one actuator in the box, a
  passive structure exists that the loop destabilizes;
  :meth:`PassivityReport.destabilizing_structure` builds one.

Exactness. Writing k, c for the actual stiffness and damping (eq 10),

    Re Z_a(j w) = m0 w^4 L(w; k, c) / ((k - m0 w^2)^2 + w^2 c^2),
    L(w; k, c) = Im K(j w) (k - m0 w^2) / w + (m0 - Re K(j w)) c,

so the *sign* of Re Z_a is that of L, which is affine in (Delta_k, Delta_c). Per
frequency the largest box scaling with L >= 0 is therefore exact,
beta(w) = L0 / (|Lk| + |Lc|) (the inf-norm distance to a line), and the passivity
margin is beta* = inf_w beta(w), found on a dense grid with bounded Brent
refinement of every local minimum plus the exact limits w -> 0
(L -> K'(0) k + (m0 - K(0)) c) and w -> inf (L -> m0 C_K B_K + (m0 - D_K) c).

**Passivity at s -> infinity.** Re Z_a(j w) >= 0 on the axis is not enough: as
s -> infinity, Z_a(s) -> D_K s (the feed-through K(inf) = D_K acts as a mass of D_K kg
at the attachment point), and a positive-real Z_a needs a nonnegative residue there.
D_K < 0 is an *active negative mass*: on a point mass M < |D_K| the total mass of the
loop is negative and a real closed-loop pole lies in the right half-plane, whatever
the damping. So beta* = 0 whenever D_K < -:data:`FEEDTHROUGH_TOL` kg, and every
passivity statement of the package covers the whole frequency axis, infinity
included. The claim "stable on every passive structure" rests on: K stable and
D_K >= 0; the structure LTI and passive; Re Z_a(j w) >= 0 at every w (for the
sampled controller of a DSP, Re Z_s(j w) >= the deficit d(w) of
:mod:`hinf_casadi.robust.sampled`); "stable" meaning no pole in Re s > 0, with a
strict inequality somewhere giving asymptotic stability.
The *worst added damping* over the box at a frequency is the minimum of a
harmonic function of q = k + j w c over a rectangle: it lies on the boundary, and
on each edge Re Z_a is a ratio of a linear and a quadratic function of the edge
parameter, minimized in closed form (a quadratic equation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
from scipy import optimize

from .. import _validate as v
from .._deprecation import keywords_after_controller
from .._result import Result
from ..design import design_inputs
from ..exceptions import ParameterError
from ..lft import as_controller, balance_states, controller_matrices, is_stable
from ..models import DAMPING_BAND_HZ, ProofMassActuator
from ..structures import ModelStructure, SDOFStructure
from ..uncertainty import ActuatorUncertainty
from .margin import refine_local_minima
from .report import readonly


def point_mass(mass_kg: float) -> ModelStructure:
    """A free point mass as a structure: accelerance 1/M, impedance M s (N s/m).

    Parameters
    ----------
    mass_kg : float
        M in kg (> 0).

    Returns
    -------
    ModelStructure
    """
    M = v.positive("mass_kg", mass_kg, "kg")
    return ModelStructure(ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                                [[1.0 / M]], inputs=["f"], outputs=["a_1"]),
                          label=f"point mass {M:.3g} kg")

__all__ = ["PassivityReport", "passivity", "actuator_impedance", "added_damping_bounds",
           "FEEDTHROUGH_TOL", "point_mass"]

#: a feed-through below -FEEDTHROUGH_TOL kg is an active negative mass: not passive
FEEDTHROUGH_TOL = 1e-9

#: grid points per decade for the margin and the damping curve
_PER_DECADE = 200
#: local minima of beta(w) refined by Brent
_N_REFINE = 12


@keywords_after_controller(("actuator", "frequency_hz"))
def actuator_impedance(controller, *, actuator: ProofMassActuator | None = None,
                       frequency_hz) -> np.ndarray:
    """Driving-point impedance Z_a(j w) of the actuator + controller, in N s/m.

    Z_a = m0 s (K s^2 + c0 s + k0) / (m0 s^2 + c0 s + k0) (module docstring): the
    force the actuator exerts on the structure per unit velocity of the
    attachment point, counted positive for a damper. ``Re Z_a`` is the damping it
    adds there.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u [N] = K a [m/s^2] (positive feedback).
    actuator : ProofMassActuator, optional
        The actual actuator (default: a Design's nominal actuator).
    frequency_hz : float or array_like
        Frequencies in Hz (> 0).

    Returns
    -------
    numpy.ndarray of complex
        Z_a at each frequency, N s/m.

    Examples
    --------
    >>> import control as ct, hinf_casadi as hc
    >>> act = hc.ProofMassActuator.paper()
    >>> z = hc.actuator_impedance(ct.ss([], [], [], [[0.0]]), actuator=act, frequency_hz=1e4)
    >>> round(float(z.real[0]), 3)  # -> c0 well above the suspension mode
    1.186
    """
    _, actuator, _, _ = design_inputs(controller, actuator)
    if not isinstance(actuator, ProofMassActuator):
        raise ParameterError(f"actuator = {actuator!r}; allowed: a ProofMassActuator (pass "
                             "actuator=..., or a Design whose plant carries it)")
    K = as_controller(controller, ninputs=1, noutputs=1)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(f"frequency_hz = {frequency_hz!r}; allowed: finite values > 0 Hz")
    w = 2 * np.pi * f
    s = 1j * w
    Kj = _kjw(K, w)
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    return m0 * s * (Kj * s * s + c0 * s + k0) / (m0 * s * s + c0 * s + k0)


def _kjw(K, w) -> np.ndarray:
    """K(j w) of a small SISO controller at many frequencies (one batched solve)."""
    A, B, C, D = controller_matrices(K)
    w = np.asarray(w, dtype=float)
    if A.shape[0] == 0:
        return np.full(w.shape, complex(D[0, 0]))
    A, B, C, _ = balance_states(A, B, C)  # exact: the entries of a DSP-range K span decades
    n = A.shape[0]
    M = 1j * w.reshape(-1, 1, 1) * np.eye(n) - A
    x = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (w.size, n, 1)))
    return ((C @ x)[:, 0, 0] + D[0, 0]).reshape(w.shape)


def _check_actuator(actuator, uncertainty):
    if not isinstance(actuator, ProofMassActuator):
        raise TypeError(f"actuator must be a ProofMassActuator, got {type(actuator).__name__}")
    if not isinstance(uncertainty, ActuatorUncertainty):
        raise TypeError("uncertainty must be an ActuatorUncertainty, got "
                        f"{type(uncertainty).__name__}")


def box_limit(actuator, uncertainty) -> float:
    """Largest box scaling for which every actuator has k > 0 and c > 0 (inf if unbounded)."""
    lim = math.inf
    if uncertainty.stiffness > 0:
        lim = min(lim, actuator.stiffness / uncertainty.stiffness)
    if uncertainty.damping > 0:
        lim = min(lim, actuator.damping / uncertainty.damping)
    return lim


def _l_terms(Kj, w, actuator, uncertainty):
    """(L0, Lk, Lc): L = L0 + dk Lk + dc Lc at each w (module docstring)."""
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    im_over_w = Kj.imag / w
    L0 = im_over_w * (k0 - m0 * w * w) + (m0 - Kj.real) * c0
    Lk = im_over_w * uncertainty.stiffness
    Lc = (m0 - Kj.real) * uncertainty.damping
    return L0, Lk, Lc


def _beta(L0, Lk, Lc, signed=False):
    """Per-frequency passivity margin L0 / (|Lk| + |Lc|); 0 where the nominal fails.

    With ``signed`` the ratio is kept where L0 < 0 too (-inf without uncertainty):
    its minima are where the nominal actuator fails most.
    """
    den = np.abs(Lk) + np.abs(Lc)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(den > 0, L0 / np.where(den > 0, den, 1.0),
                     np.where(L0 < 0, -np.inf, np.inf))
    return b if signed else np.where(L0 < 0, 0.0, b)


def _limits(K, actuator, uncertainty):
    """(L0, Lk, Lc) of the limits w -> 0 and w -> inf (stable K with an invertible A)."""
    A, B, C, D = controller_matrices(K)
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    d = float(D[0, 0])
    if A.shape[0]:
        x = np.linalg.solve(A, B)
        k_dc = d - float((C @ x)[0, 0])                   # K(0)
        k_slope = -float((C @ np.linalg.solve(A, x))[0, 0])   # K'(0) = -C A^-2 B
        cb = float((C @ B)[0, 0])
    else:
        k_dc, k_slope, cb = d, 0.0, 0.0
    zero = (k_slope * k0 + (m0 - k_dc) * c0, k_slope * uncertainty.stiffness,
            (m0 - k_dc) * uncertainty.damping)
    inf = (m0 * cb + (m0 - d) * c0, 0.0, (m0 - d) * uncertainty.damping)
    return zero, inf


def _grid(K, actuator, uncertainty, f_lo=None, f_hi=None) -> np.ndarray:
    """Frequencies (rad/s) covering the actuator's box modes and the controller's poles."""
    lam = np.linalg.eigvals(controller_matrices(K)[0]) if K.nstates else np.zeros(0)
    w0 = math.sqrt(actuator.stiffness / actuator.mass)
    mags = np.concatenate([np.abs(lam[np.abs(lam) > 0]), [w0]])
    lo = mags.min() * 1e-3 if f_lo is None else 2 * math.pi * f_lo
    hi = mags.max() * 1e3 if f_hi is None else 2 * math.pi * f_hi
    n = int(max(2, _PER_DECADE * math.log10(hi / lo)))
    box_modes = [math.sqrt(max(actuator.stiffness + sgn * uncertainty.stiffness, 1e-300)
                           / actuator.mass) for sgn in (-1.0, 0.0, 1.0)]
    extra = [mags, np.abs(lam.imag), np.asarray(box_modes)]
    w = np.concatenate([np.geomspace(lo, hi, n)] + extra)
    return np.unique(w[(w >= lo) & (w <= hi) & (w > 0)])


def _edges(box: float):
    """The four edges of the box as (start, direction) in (dk, dc)."""
    b = box
    corners = [(-b, -b), (b, -b), (b, b), (-b, b)]
    out = []
    for i in range(4):
        a, e = np.array(corners[i]), np.array(corners[(i + 1) % 4])
        out.append((a, e - a))
    return out


def _worst_on_box(Kj, w, actuator, uncertainty, box):
    """min over the box of Re Z_a(j w) and its (dk, dc), exact (edges in closed form)."""
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    ke, ce = uncertainty.stiffness, uncertainty.damping
    L0, Lk, Lc = _l_terms(Kj, w, actuator, uncertainty)
    w2 = w * w
    best = np.full(w.shape, np.inf)
    arg = np.zeros(w.shape + (2,))

    def value(dk, dc):
        k = k0 + dk * ke
        c = c0 + dc * ce
        L = L0 + dk * Lk + dc * Lc
        return m0 * w2 * w2 * L / ((k - m0 * w2) ** 2 + w2 * c * c)

    for a, e in _edges(box):
        # along the edge: L = l0 + l1 t, Q = q0 + q1 t + q2 t^2, t in [0, 1]
        l0 = L0 + a[0] * Lk + a[1] * Lc
        l1 = e[0] * Lk + e[1] * Lc
        r0, r1 = k0 + a[0] * ke - m0 * w2, e[0] * ke
        s0, s1 = c0 + a[1] * ce, e[1] * ce
        q0 = r0 * r0 + w2 * s0 * s0
        q1 = 2 * (r0 * r1 + w2 * s0 * s1)
        q2 = r1 * r1 + w2 * s1 * s1
        # d/dt (L/Q) = 0  <=>  -l1 q2 t^2 - 2 l0 q2 t + (l1 q0 - l0 q1) = 0
        qa, qb, qc = -l1 * q2, -2 * l0 * q2, l1 * q0 - l0 * q1
        cands = [np.zeros_like(w), np.ones_like(w)]
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = qb * qb - 4 * qa * qc
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            for sgn in (1.0, -1.0):
                t = np.where(np.abs(qa) > 1e-300 * (np.abs(qb) + np.abs(qc) + 1e-300),
                             (-qb + sgn * sq) / (2 * qa), -qc / qb)
                cands.append(np.where((t >= 0) & (t <= 1), t, np.nan))
        for t in cands:
            dk, dc = a[0] + t * e[0], a[1] + t * e[1]
            val = value(dk, dc)
            better = np.isfinite(val) & (val < best)
            best = np.where(better, val, best)
            arg[better] = np.stack([dk, dc], axis=-1)[better]
    return best, arg


@keywords_after_controller(("actuator", "uncertainty", "frequency_hz", "box"))
def added_damping_bounds(controller, *, actuator=None, uncertainty=None, frequency_hz,
                         box: float = 1.0):
    """Nominal and worst-case (over the box) added damping Re Z_a(j w), in N s/m.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u = K a (positive feedback).
    actuator : ProofMassActuator, optional
        Nominal actuator (k_0n, c_0n); default: a Design's.
    uncertainty : ActuatorUncertainty, optional
        Maximum errors (k_e, c_e) of eq (10); default: a Design's.
    frequency_hz : array_like
        Frequencies in Hz (> 0).
    box : float
        Half-width of the box in normalized units (1 = the uncertainty's range).

    Returns
    -------
    nominal, worst : numpy.ndarray
        Re Z_a for the nominal actuator, and its exact minimum over the box.
    worst_point : numpy.ndarray
        (Delta_k, Delta_c) of the minimum, shape (nf, 2).
    """
    _, actuator, uncertainty, _ = design_inputs(controller, actuator, uncertainty)
    K = as_controller(controller, ninputs=1, noutputs=1)
    _check_actuator(actuator, uncertainty)
    box = v.positive("box", box)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(f"frequency_hz has {f.size} values; allowed: finite values > 0 Hz")
    w = 2 * np.pi * f
    Kj = _kjw(K, w)
    s = 1j * w
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    nominal = (m0 * s * (Kj * s * s + c0 * s + k0) / (m0 * s * s + c0 * s + k0)).real
    worst, arg = _worst_on_box(Kj, w, actuator, uncertainty, box)
    return nominal, worst, arg


@dataclass(frozen=True, eq=False)
class PassivityReport(Result):
    """Passivity margin beta* and the damping the actuator adds, over the actuator box.

    Attributes
    ----------
    margin : float
        beta*: the largest scaling of the error box (eq 10) for which K is stable
        and Re Z_a(j w) >= 0 at every w for every actuator in it. beta* >= 1
        certifies stability on every strictly passive structure over the whole
        box. 0 when K is unstable or the nominal actuator already fails. At most
        the box's validity limit ``box_limit`` (k > 0, c > 0).
    critical_frequency_hz : float
        Frequency where Re Z_a first reaches 0 as the box grows (nan when none);
        when the nominal actuator already fails, where its Re Z_a is most negative.
    critical_point : tuple of float
        (Delta_k, Delta_c) of that actuator.
    controller_stable : bool
        The controller itself is stable (required for passivity).
    frequency_hz : numpy.ndarray
        Frequencies of the damping curves (Hz).
    nominal_added_damping : numpy.ndarray
        Re Z_a(j w) with the nominal actuator, N s/m.
    worst_added_damping : numpy.ndarray
        Exact minimum over the unit box of Re Z_a(j w), N s/m.
    worst_point : numpy.ndarray
        (Delta_k, Delta_c) of that minimum at each frequency, shape (nf, 2).
    box_limit : float
        Largest box scaling with k > 0 and c > 0 (``inf`` without uncertainty).
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    controller : control.StateSpace
        The controller checked.
    method : str
        How ``margin`` was computed.
    timings : dict
        Wall time in seconds (``total``).
    local_minima : tuple of (float, float)
        Every refined local minimum (frequency in Hz, signed per-frequency margin
        L0 / (|Lk| + |Lc|), negative where the nominal actuator fails), lowest first:
        where a design is closest to losing passivity.
    """

    margin: float
    critical_frequency_hz: float
    critical_point: tuple
    controller_stable: bool
    frequency_hz: np.ndarray
    nominal_added_damping: np.ndarray
    worst_added_damping: np.ndarray
    worst_point: np.ndarray
    box_limit: float
    actuator: ProofMassActuator
    uncertainty: ActuatorUncertainty
    controller: object = None
    method: str = ""
    timings: dict = field(default_factory=dict)
    local_minima: tuple = ()

    _plotter = "plot_passivity"

    @property
    def certified(self) -> bool:
        """beta* >= 1: stable on every (strictly) passive structure for the whole box."""
        return bool(self.margin >= 1.0)

    @property
    def feedthrough_kg(self) -> float:
        """The controller's feed-through D_K = K(inf) in kg (an added mass where >= 0)."""
        return float(controller_matrices(self.controller)[3][0, 0])

    @property
    def negative_mass(self) -> bool:
        """D_K < -FEEDTHROUGH_TOL kg: an active negative mass, not passive at s -> inf."""
        return self.feedthrough_kg < -FEEDTHROUGH_TOL

    def min_added_damping(self, band_hz=DAMPING_BAND_HZ, worst: bool = True) -> float:
        """Minimum over a band of the (worst-case) added damping, N s/m, refined exactly.

        Parameters
        ----------
        band_hz : (float, float)
            Band in Hz.
        worst : bool
            The minimum over the box (default) or the nominal actuator's.

        Returns
        -------
        float
        """
        f1, f2 = v.band_hz(band_hz)
        return _band_minimum(self.controller, self.actuator, self.uncertainty, f1, f2,
                             worst)[0]

    def verdict(self) -> str:
        """For which structures the loop is proven stable, in words."""
        if not self.controller_stable:
            return "controller unstable: not passive (no structure-independent guarantee)"
        if self.negative_mass:
            return (f"not passive at high frequency: the feed-through D_K = "
                    f"{self.feedthrough_kg:.3g} kg is an active negative mass (Z_a -> D_K s as "
                    f"s -> inf), which destabilizes a point mass lighter than "
                    f"{-self.feedthrough_kg:.3g} kg")
        if self.certified:
            return ("passive over the whole actuator box: stable on every passive structure "
                    f"(beta* = {self.margin:.4g})")
        if self.margin <= 0:
            return ("not passive even with the nominal actuator: some passive structure is "
                    f"destabilized (Re Z_a < 0 at {self.critical_frequency_hz:.4g} Hz)")
        return (f"passive only inside {self.margin:.4g} x the box: some passive structure is "
                f"destabilized by the actuator at (dk, dc) = ({self.critical_point[0]:.3g}, "
                f"{self.critical_point[1]:.3g}) near {self.critical_frequency_hz:.4g} Hz")

    def summary(self) -> str:
        """One line: beta*, the verdict and the minimum worst-case damping in 100-1000 Hz."""
        return (f"beta* = {self.margin:.6g}: {self.verdict()}; worst-case added damping in "
                f"100-1000 Hz >= {self.min_added_damping(DAMPING_BAND_HZ):.4g} N s/m")

    def destabilizing_structure(self, damping_scale: float = 0.5):
        """A passive structure that the loop destabilizes, or None when passive.

        With a negative feed-through (D_K < 0) it is a free point mass of |D_K| / 2 kg
        (the loop's total mass at high frequency is negative). Otherwise, at the
        critical frequency w0 of the actuator at the box point where
        Re Z_a(j w0) is most negative, a grounded SDOF structure with mobility
        Y = s / (m s^2 + c s + k) and 1 / Y(j w0) = -Z_a(j w0) puts a closed-loop
        pole on the imaginary axis (v = Y f / (1 + Y Z_a)); with ``damping_scale``
        (< 1) times that damping the pole moves into the right half-plane.

        Parameters
        ----------
        damping_scale : float
            Fraction in (0, 1) of the marginal damping c = -Re Z_a(j w0).

        Returns
        -------
        SDOFStructure, ModelStructure (a point mass) or None
            SDOF mass chosen so that the structure's own natural frequency is w0.
        """
        scale = v.in_range("damping_scale", damping_scale, 0.0, 1.0, lo_open=True, hi_open=True)
        if self.negative_mass:
            return point_mass(-0.5 * self.feedthrough_kg)
        if self.certified and self.controller_stable:
            return None
        i = int(np.argmin(self.worst_added_damping))
        if self.worst_added_damping[i] >= 0:
            return None
        f0 = float(self.frequency_hz[i])
        dk, dc = (float(x) for x in self.worst_point[i])
        act = ProofMassActuator(self.actuator.mass,
                                self.actuator.stiffness + dk * self.uncertainty.stiffness,
                                self.actuator.damping + dc * self.uncertainty.damping)
        za = actuator_impedance(self.controller, actuator=act, frequency_hz=f0)[0]
        w0 = 2 * math.pi * f0
        # 1/Y = c + (k - m w0^2) / (j w0) = -Z_a: c = -Re Z_a, k - m w0^2 = w0 Im Z_a
        c = -za.real * scale
        m = max(1e-3, 2.0 * abs(za.imag) / w0)
        k = m * w0 * w0 + w0 * za.imag
        return SDOFStructure(m, k, c)


def _band_minimum(K, actuator, uncertainty, f1, f2, worst=True):
    """Minimum of the (worst-case or nominal) added damping over [f1, f2] Hz and where."""
    K = as_controller(K, ninputs=1, noutputs=1)

    def curve(f):
        nom, wst, _ = added_damping_bounds(
            K, actuator=actuator, uncertainty=uncertainty, frequency_hz=f
        )
        return wst if worst else nom

    f = np.geomspace(f1, f2, max(64, int(_PER_DECADE * math.log10(f2 / f1))))
    lam = np.linalg.eigvals(controller_matrices(K)[0]) if K.nstates else np.zeros(0)
    fp = np.abs(lam.imag) / (2 * math.pi)
    f = np.unique(np.concatenate([f, fp[(fp > f1) & (fp < f2)]]))
    y = curve(f)
    i = int(np.argmin(y))
    best_f, best_y = float(f[i]), float(y[i])
    lo, hi = f[max(i - 1, 0)], f[min(i + 1, f.size - 1)]
    if hi > lo:
        r = optimize.minimize_scalar(lambda x: float(curve(np.array([math.exp(x)]))[0]),
                                     bounds=(math.log(lo), math.log(hi)), method="bounded",
                                     options={"xatol": 1e-10})
        if r.fun < best_y:
            best_f, best_y = math.exp(float(r.x)), float(r.fun)
    return best_y, best_f


@keywords_after_controller(("actuator", "uncertainty"))
def passivity(controller, *, actuator: ProofMassActuator | None = None,
              uncertainty: ActuatorUncertainty | None = None,
              frequency_hz=None) -> PassivityReport:
    """Passivity margin beta* of the actuator + controller over the actuator box (exact).

    beta* >= 1 certifies that the loop is stable on every passive structure for every
    actuator with |Delta_k|, |Delta_c| <= 1 (eq 10), the limit s -> infinity included
    (D_K >= 0); see the module docstring for the physics and why the computation is
    exact.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u = K a (positive feedback). A :class:`~hinf_casadi.Design` also
        supplies ``actuator`` and ``uncertainty`` from its plant.
    actuator : ProofMassActuator
        Nominal actuator (k_0n, c_0n).
    uncertainty : ActuatorUncertainty
        Maximum errors (k_e, c_e). ``None`` with a Design whose plant has none (the
        Controller 1 plant) or without one: the nominal actuator only.
    frequency_hz : array_like, optional
        Frequencies (Hz) of the damping curves in the report; default 200 points
        per decade over 1 Hz - 100 kHz. The margin itself uses its own grid.

    Returns
    -------
    PassivityReport

    Raises
    ------
    ParameterError
        No actuator, a controller that is not SISO or not continuous-time, bad
        frequencies.

    Examples
    --------
    >>> import control as ct, hinf_casadi as hc
    >>> act = hc.ProofMassActuator.paper()
    >>> unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    >>> hc.passivity(ct.ss([], [], [], [[0.0]]), actuator=act, uncertainty=unc).margin
    2.0
    >>> hc.passivity(ct.ss([], [], [], [[-0.5]]), actuator=act, uncertainty=unc).margin
    0.0
    """
    import time

    t0 = time.perf_counter()
    _, actuator, uncertainty, _ = design_inputs(controller, actuator, uncertainty)
    if actuator is None:
        raise ParameterError("actuator = None; passivity needs the ProofMassActuator (pass "
                               "actuator=..., or a Design whose plant carries one)")
    if uncertainty is None:
        uncertainty = ActuatorUncertainty(0.0, 0.0)
    _check_actuator(actuator, uncertainty)
    K = as_controller(controller, ninputs=1, noutputs=1)
    A = controller_matrices(K)[0]
    k_stable = bool(is_stable(np.linalg.eigvals(A) if A.size else np.zeros(0)))
    limit = box_limit(actuator, uncertainty)
    f_out = (np.logspace(0.0, 5.0, 1001) if frequency_hz is None
             else np.atleast_1d(np.asarray(frequency_hz, dtype=float)))
    nominal, worst, arg = added_damping_bounds(
        K, actuator=actuator, uncertainty=uncertainty, frequency_hz=f_out
    )

    def beta_at(w):
        Kj = _kjw(K, w)
        return _beta(*_l_terms(Kj, w, actuator, uncertainty), signed=True)

    crit = (math.nan, math.nan)
    f_crit = math.nan
    minima = []
    d_k = float(controller_matrices(K)[3][0, 0])
    if not k_stable:
        beta, method = 0.0, "controller unstable: not passive"
    elif d_k < -FEEDTHROUGH_TOL:
        beta, f_crit, crit = 0.0, math.inf, (0.0, 0.0)
        method = (f"feed-through D_K = {d_k:.6g} kg < 0: Z_a -> D_K s as s -> inf, an active "
                  "negative mass; not passive at any box scaling")
    else:
        w = _grid(K, actuator, uncertainty)
        b = beta_at(w)
        zero, inf = _limits(K, actuator, uncertainty)
        cands = [(float(b[i]), float(w[i])) for i in range(w.size)]
        for lim, wl in ((zero, 0.0), (inf, math.inf)):
            cands.append((float(_beta(*(np.array([x]) for x in lim), signed=True)[0]), wl))
        # refine local minima of the signed beta(w) in log w
        for _, bi, wi, _ in refine_local_minima(
                b, w, lambda x: float(beta_at(np.array([math.exp(x)]))[0]),
                n_refine=_N_REFINE, xatol=1e-12):
            cands.append((bi, wi))
            minima.append((wi / (2 * math.pi), bi))
        minima.sort(key=lambda m: m[1])
        beta, wc = min(cands, key=lambda c: c[0])
        beta = max(beta, 0.0)
        if math.isfinite(beta) and beta < limit:
            if wc == 0.0 or math.isinf(wc):
                L0, Lk, Lc = zero if wc == 0.0 else inf
            else:
                L0, Lk, Lc = (float(x[0]) for x in _l_terms(
                    _kjw(K, np.array([wc])), np.array([wc]), actuator, uncertainty))
            f_crit = wc / (2 * math.pi)
            if beta > 0:
                crit = (-beta * math.copysign(1.0, Lk) if Lk else 0.0,
                        -beta * math.copysign(1.0, Lc) if Lc else 0.0)
            else:
                # the nominal actuator fails: report where its added damping is most negative
                crit = (0.0, 0.0)
                f_crit = float(f_out[int(np.argmin(nominal))])
        else:
            beta = limit
        method = ("exact: sign of Re Z_a affine in (Delta_k, Delta_c); dense frequency grid, "
                  "Brent refinement of each local minimum, limits w -> 0 and w -> inf")
    return PassivityReport(
        margin=float(beta), critical_frequency_hz=float(f_crit),
        critical_point=(float(crit[0]), float(crit[1])), controller_stable=k_stable,
        frequency_hz=readonly(f_out), nominal_added_damping=readonly(nominal),
        worst_added_damping=readonly(worst), worst_point=readonly(arg), box_limit=float(limit),
        actuator=actuator, uncertainty=uncertainty, controller=K, method=method,
        timings={"total": time.perf_counter() - t0}, local_minima=tuple(minima))
