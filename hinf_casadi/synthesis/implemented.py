"""The implemented loop's driving-point impedance, for designs made for a DSP chain.

Formulation (``hc.synthesize(..., dsp=hc.Sampled(...))``)
---------------------------------------------------------
The NLP optimizes the **continuous Tustin prototype** K, not K_d directly. For the
Tustin transform (with the chain's prewarping), K_d(e^{j w T}) = K(j warp(f)) exactly,
warp(f) = c tan(pi f T) (c = 2/T, or w_p cot(w_p T/2) prewarped at w_p;
:meth:`~hinf_casadi.Sampled.warp`), periodic in f with period fs and negative on
(fs/2, fs) mod fs, where K(-j x) = conj K(j x). The fundamental harmonic of the
controller as it acts on the actuator is then

    K_eff(j w) = K_d(e^{j w T}) H0(j w) e^{-j w d T} F(j w) S(j w)
               = K(j warp(f)) multiplier(f)

(ZOH H0, d samples of delay, analog filters F and S: :meth:`~hinf_casadi.Sampled.multiplier`),
and the implemented driving-point impedance is the actuator's with K_eff in place of
K, Z_a,impl(j w) = m0 s (K_eff s^2 + q) / (m0 s^2 + q), q = k + c s. Every row of the
NLP that uses K(j w) -- added damping and the passivity floor -- uses K_eff instead,
so the rows are exactly K_d(e^{j w T}) times the chain. The exactness needs every pole
of the prototype to be discretized as it is: a design made for the chain uses
``fast_modes="keep"`` (:meth:`~hinf_casadi.Sampled.for_design`; residualizing or
truncating poles above fs/2 would change K_d after the design), and
:func:`hinf_casadi.implement` of such a design applies the stored chain.

What is covered: the fundamental harmonic of the sampled loop, at every frequency
(also above fs/2: K_d is periodic and the multiplier decays with the filters, so the
rows and the dense checks run to :data:`CHECK_FS_MULTIPLE` fs, at least 100 kHz), and
the alias (harmonic) terms at every fold frequency f <= fs/2. Giving every alias
harmonic exactly its floor, the sampled certificate
(:func:`hinf_casadi.robust.sampled.alias_coefficients`) holds at a fold iff

    Re Z_a,impl(j w) + floor(f) - alias(f) |K_d(e^{j w T})|^2 >= 0   at every box point,

alias(f) = S P + S^2 (Z + floor) >= 0 from closed-form box bounds of the actuator at the
harmonics (N s/m per kg^2; S the alias radius per unit |K_d|). The floor rows and checks
below carry this term (:func:`alias_weight`; the tail beyond 6 harmonics is bounded as
in the certificate, so a design that meets the rows meets the certificate's capped
allocation). A chain whose filters have relative degree < 2 has no bounded alias terms:
the rows keep the fundamental only and the certificate reports it not certifiable.

The passivity floor
-------------------
``Passivity(margin, structure_damping_ns_per_m=d, above_hz=f_a)`` demands, on the
actuator box scaled by ``margin``,

    Re Z_a,impl(j w) >= -floor(f),   floor(f) = max(allowed(f), FLOOR_TOL_NS_PER_M),

allowed(f) = d at f >= f_a (at every f when f_a is None) and 0 below f_a. The tolerance
:data:`FLOOR_TOL_NS_PER_M` = 0.5 N s/m stands for "passive" where no structure damping
is assumed: a sampled controller cannot be exactly passive near the suspension modes
with a fixed number of samples, and 0.5 N s/m is below the damping of any mounted
actuator's suspension (c0 of Table 1: 1.2 N s/m). The margin beta*_s is the largest box
scaling with the floor met at every frequency (bisection on the dense grid and its
refined local minima). The worst case over a box at one frequency is exact: Z_a is a
Moebius map of q = k + j w c, so Re Z_a is harmonic in (k, c) and its minimum over the
rectangle lies on an edge (closed form per edge,
:func:`hinf_casadi.robust.passivity.added_damping_bounds`).
"""

from __future__ import annotations

import math

import numpy as np

from ..lft import as_controller, controller_matrices
from ..robust.passivity import _kjw, _worst_on_box, box_limit
from ..robust.sampled import alias_coefficients
from ..sampling import structure_damping_floor

__all__ = ["FLOOR_TOL_NS_PER_M", "CHECK_FS_MULTIPLE", "CHECK_MIN_HZ", "prototype_rad_s",
           "decoupled_design_model", "prototype_loop_stable",
           "effective_response", "worst_impedance", "floor_ns_per_m", "alias_weight",
           "check_grid",
           "floor_minima", "floor_margin", "band_minima", "deficit_curve"]

#: Re Z_a >= -FLOOR_TOL_NS_PER_M where no structure damping is assumed (module docstring)
FLOOR_TOL_NS_PER_M = 0.5
#: the dense checks of a sampled design run to this multiple of fs (and at least CHECK_MIN_HZ)
CHECK_FS_MULTIPLE = 10.0
CHECK_MIN_HZ = 1e5
#: |warp| is capped at this multiple of 2/T (the prototype's s -> infinity at fs/2 mod fs)
WARP_CAP = 1e4
#: bisection steps of beta*_s
N_BISECT = 30


def decoupled_design_model(plant):
    """The design model a design for a DSP chain is made on: the measurement decoupled.

    The rows of such a design (added damping and the passivity floor of the implemented
    loop, module docstring) see only the actuator; the continuous loop of the Tustin
    prototype K closed with the virtual structure is *not* the implemented loop (K acts
    through K_d, the ZOH, the delay and the filters), and keeping it stable rejects good
    sampled starts: the order-6 reduced damping limit at 10 kHz has a pole at +5.7e4
    rad/s there, from its gain near fs/2 through the virtual structure's 1e5
    feed-through. With such an ``init=``, :func:`hinf_casadi.synthesize` closes K with
    the plant whose measurement sees neither the states nor the control (C2 = 0,
    D22 = 0; y = D21 w): the closed loop is block triangular, its poles are the plant's
    and K's, so only K's own stability is constrained, and gamma refers to this
    decoupled loop (no performance figure). The implemented loop's guarantee is the
    sampled certificate (:attr:`hinf_casadi.dsp.Implementation.passivity`). (The engine's
    own starts are scaled for the coupled model: from them this model gives poorer
    designs, so it is not the default.)

    Parameters
    ----------
    plant : GeneralizedPlant

    Returns
    -------
    GeneralizedPlant
        Same inputs, outputs, actuator, virtual structure and uncertainty; ``meta``
        gains ``"decoupled_for_dsp": True``.
    """
    import dataclasses

    import control as ct

    sys = plant.system
    C = np.array(sys.C, dtype=float)
    D = np.array(sys.D, dtype=float)
    C[sys.noutputs - plant.nmeas:, :] = 0.0
    D[sys.noutputs - plant.nmeas:, sys.ninputs - plant.ncon:] = 0.0
    dec = ct.ss(sys.A, sys.B, C, D, inputs=list(sys.input_labels),
                outputs=list(sys.output_labels), states=list(sys.state_labels),
                name=sys.name)
    return dataclasses.replace(plant, system=dec,
                               name=f"{plant.name} (measurement decoupled for a DSP design)",
                               meta=dict(plant.meta, decoupled_for_dsp=True))


def prototype_loop_stable(plant, K) -> bool:
    """Whether the continuous loop of the design model closed with K (a Tustin prototype,
    original units) is stable: every closed-loop pole with Re < 0."""
    from ..lft import lower_lft

    try:
        A = np.asarray(lower_lft(plant, as_controller(K, ninputs=plant.nmeas,
                                                       noutputs=plant.ncon)).A, dtype=float)
    except (ValueError, np.linalg.LinAlgError):
        return False
    return bool(A.size == 0 or np.max(np.linalg.eigvals(A).real) < 0)


def prototype_rad_s(frequency_hz, dsp=None) -> np.ndarray:
    """Prototype frequency (rad/s, signed) of each absolute frequency: warp(f) or 2 pi f.

    Capped at +-WARP_CAP 2/T next to fs/2 mod fs, where it is infinite.
    """
    f = np.asarray(frequency_hz, dtype=float)
    if dsp is None:
        return 2 * math.pi * f
    x = dsp.warp(f)
    cap = WARP_CAP * 2.0 * dsp.fs
    return np.clip(np.where(np.isfinite(x), x, cap), -cap, cap)


def multiplier(frequency_hz, dsp=None) -> np.ndarray:
    """The chain's multiplier (1 without a chain)."""
    f = np.asarray(frequency_hz, dtype=float)
    if dsp is None:
        return np.ones(f.shape, dtype=complex)
    return dsp.multiplier(f)


class _Impedance:
    """Fast evaluation of K_eff and of the worst case over the box for one controller.

    K(j x) from its poles and residues (checked against a direct solve; the direct
    solve is used when the modal form is inaccurate), the chain's multiplier from its
    filters' poles: the refinements evaluate thousands of single frequencies.
    """

    def __init__(self, K, actuator, uncertainty, dsp):
        self.K = as_controller(K, ninputs=1, noutputs=1)
        self.actuator, self.uncertainty, self.dsp = actuator, uncertainty, dsp
        A, B, C, D = controller_matrices(self.K)
        self.d = complex(D[0, 0])
        self.modal = None
        if A.shape[0]:
            lam, V = np.linalg.eig(A)
            try:
                left = np.linalg.solve(V, B[:, 0].astype(complex))
                res = (C[0].astype(complex) @ V) * left
                probe = np.geomspace(1.0, 1e6, 7) * max(1.0, float(np.abs(lam).max()) / 1e3)
                modal = self.d + (res[None, :] / (1j * probe[:, None] - lam[None, :])).sum(1)
                direct = _kjw(self.K, probe)
                if np.all(np.abs(modal - direct) <= 1e-9 * (np.abs(direct) + abs(self.d)
                                                            + 1e-300)):
                    self.modal = (lam, res)
            except np.linalg.LinAlgError:
                self.modal = None
        else:
            self.modal = (np.zeros(0), np.zeros(0))
        if dsp is not None:
            self.fpoles = [flt.poles() for flt in dsp.filters()]

    def k_jx(self, x):
        """K(j x) for signed x (K(-j x) = conj K(j x))."""
        ax = np.abs(x)
        if self.modal is not None:
            lam, res = self.modal
            Kj = self.d + (res[None, :] / (1j * ax.reshape(-1, 1) - lam[None, :])).sum(1)
            Kj = Kj.reshape(ax.shape)
        else:
            Kj = _kjw(self.K, ax)
        return np.where(x < 0, np.conj(Kj), Kj)

    def multiplier(self, f):
        """ZOH x delay x filters (1 without a chain)."""
        if self.dsp is None:
            return np.ones(f.shape, dtype=complex)
        dsp = self.dsp
        x = np.pi * f / dsp.fs
        m = np.sinc(f / dsp.fs) * np.exp(-1j * x * (1 + 2 * dsp.delay_samples))
        s = 2j * np.pi * f
        for poles in self.fpoles:
            for p in poles:
                m = m * (-p / (s - p))
        return m

    def k_abs2(self, f):
        """|K_d(e^{j w T})|^2 = |K(j warp(f))|^2."""
        return np.abs(self.k_jx(prototype_rad_s(np.asarray(f, dtype=float), self.dsp))) ** 2

    def k_eff(self, f):
        """K_eff(j w) = K(j warp(f)) multiplier(f)."""
        f = np.asarray(f, dtype=float)
        return self.k_jx(prototype_rad_s(f, self.dsp)) * self.multiplier(f)

    def nominal(self, f):
        """Re Z_a,impl for the nominal actuator."""
        f = np.asarray(f, dtype=float)
        s = 2j * math.pi * f
        a = self.actuator
        Ke = self.k_eff(f)
        return (a.mass * s * (Ke * s * s + a.damping * s + a.stiffness)
                / (a.mass * s * s + a.damping * s + a.stiffness)).real

    def worst(self, f, box: float = 1.0):
        """(min over the box scaled by ``box`` of Re Z_a,impl, its (dk, dc))."""
        f = np.atleast_1d(np.asarray(f, dtype=float))
        if box <= 0:
            return self.nominal(f), np.zeros(f.shape + (2,))
        return _worst_on_box(self.k_eff(f), 2 * math.pi * f, self.actuator, self.uncertainty,
                             box)


def effective_response(K, frequency_hz, dsp=None) -> np.ndarray:
    """K_eff(j w) = K(j warp(f)) multiplier(f) of a continuous prototype (K(j w) if no chain).

    Parameters
    ----------
    K : control.StateSpace
        SISO continuous controller (the Tustin prototype).
    frequency_hz : array_like
        Absolute frequencies (Hz, > 0).
    dsp : Sampled, optional

    Returns
    -------
    numpy.ndarray of complex
    """
    K = as_controller(K, ninputs=1, noutputs=1)
    f = np.asarray(frequency_hz, dtype=float)
    x = prototype_rad_s(f, dsp)
    Kj = _kjw(K, np.abs(x))
    Kj = np.where(x < 0, np.conj(Kj), Kj)
    return Kj * multiplier(f, dsp)


def worst_impedance(K, actuator, uncertainty, frequency_hz, dsp=None, box: float = 1.0):
    """(nominal, worst over the box, worst point) of Re Z_a,impl in N s/m (exact per f).

    Parameters
    ----------
    K : control.StateSpace
        The continuous prototype (SISO).
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    frequency_hz : array_like
        Absolute frequencies (Hz, > 0).
    dsp : Sampled, optional
        The chain (None: the continuous impedance).
    box : float
        Box scaling (0: the nominal actuator only).

    Returns
    -------
    nominal, worst : numpy.ndarray
    worst_point : numpy.ndarray
        (Delta_k, Delta_c) of the minimum, shape (nf, 2).
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    ev = _Impedance(K, actuator, uncertainty, dsp)
    nominal = ev.nominal(f)
    if box > 0:
        worst, arg = ev.worst(f, box)
    else:
        worst, arg = nominal.copy(), np.zeros(f.shape + (2,))
    return nominal, worst, arg


def floor_ns_per_m(frequency_hz, structure_damping_ns_per_m: float = 0.0,
                   above_hz: float | None = None) -> np.ndarray:
    """floor(f) = max(allowed(f), FLOOR_TOL_NS_PER_M) (module docstring), N s/m.

    Parameters
    ----------
    frequency_hz : array_like
    structure_damping_ns_per_m : float
        Allowed deficit at f >= ``above_hz``.
    above_hz : float or None
        None: the allowed deficit applies at every frequency.

    Returns
    -------
    numpy.ndarray
    """
    allowed = structure_damping_floor(frequency_hz, structure_damping_ns_per_m, above_hz)
    return np.maximum(allowed, FLOOR_TOL_NS_PER_M)


def alias_weight(frequency_hz, actuator, uncertainty, dsp=None,
                 structure_damping_ns_per_m: float = 0.0, above_hz: float | None = None,
                 box: float = 1.0) -> np.ndarray:
    """alias(f) of the floor rows (module docstring), N s/m per kg^2: 0 above fs/2, without
    a chain, and for filters of relative degree < 2.

    Parameters
    ----------
    frequency_hz : array_like
        Absolute frequencies (Hz, > 0).
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    dsp : Sampled, optional
    structure_damping_ns_per_m, above_hz : float, float or None
        The floor the structure brings (the alias harmonics are given exactly it).
    box : float
        Box scaling.

    Returns
    -------
    numpy.ndarray
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    out = np.zeros(f.shape)
    if dsp is None or dsp.relative_degree() < 2:
        return out
    sel = (f > 0) & (f <= dsp.fs / 2)
    if np.any(sel):
        out[sel] = alias_coefficients(f[sel], dsp, actuator, uncertainty, box,
                                      structure_damping_ns_per_m, above_hz)[3]
    return out


def _pole_hz(K) -> np.ndarray:
    A = controller_matrices(K)[0]
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
    return np.abs(lam[np.abs(lam) > 0]) / (2 * math.pi)


def check_grid(actuator, uncertainty, dsp=None, K=None, above_hz=None,
               f_max_hz=None) -> np.ndarray:
    """Dense frequencies (Hz) of the checks: the suspension modes, the controller's poles,
    and with a chain every frequency to max(CHECK_FS_MULTIPLE fs, CHECK_MIN_HZ) (linear
    above fs/2, fs/400 apart, since K_d is periodic)."""
    fa = math.sqrt(actuator.stiffness / actuator.mass) / (2 * math.pi)
    modes = [math.sqrt(max(actuator.stiffness + s * uncertainty.stiffness, 1e-300)
                       / actuator.mass) / (2 * math.pi) for s in (-1.0, 0.0, 1.0)]
    poles = _pole_hz(K) if K is not None else np.zeros(0)
    lo = min(fa / 100.0, *(poles / 100.0)) if poles.size else fa / 100.0
    if dsp is None:
        hi = f_max_hz or max([fa * 1e4] + list(poles * 1e3))
        parts = [np.geomspace(lo, hi, int(200 * math.log10(hi / lo)))]
    else:
        nyq = dsp.fs / 2
        hi = f_max_hz or max(CHECK_FS_MULTIPLE * dsp.fs, CHECK_MIN_HZ)
        parts = [np.geomspace(lo, nyq, int(250 * math.log10(nyq / lo))),
                 np.arange(nyq, hi, dsp.fs / 400.0), [hi]]
    extra = [np.asarray(modes), poles]
    if above_hz is not None:
        extra.append(np.array([above_hz * (1 - 1e-9), above_hz]))
    f = np.unique(np.concatenate(parts + extra))
    return f[(f > 0) & (f <= hi)]


def _local_minima(y: np.ndarray, count: int) -> list:
    idx = [i for i in range(y.size) if (i == 0 or y[i] <= y[i - 1])
           and (i == y.size - 1 or y[i] <= y[i + 1])]
    return sorted(idx, key=lambda j: y[j])[:count]


def _refine(fun, f: np.ndarray, idx: list, iters: int = 48) -> list:
    """Golden-section minimization of fun (vectorized over points) in log f around each grid
    point of ``idx`` (between its neighbours); [(f, value)] per index."""
    if not idx:
        return []
    i = np.asarray(idx)
    lo = np.log(f[np.maximum(i - 1, 0)])
    hi = np.log(f[np.minimum(i + 1, f.size - 1)])
    best_x, best_y = np.log(f[i]), fun(f[i])
    g = (math.sqrt(5) - 1) / 2
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    y1, y2 = fun(np.exp(x1)), fun(np.exp(x2))
    for _ in range(iters):
        left = y1 <= y2                       # the minimum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        nx1 = np.where(left, hi - g * (hi - lo), x2)
        nx2 = np.where(left, x1, lo + g * (hi - lo))
        ny = fun(np.exp(np.where(left, nx1, nx2)))
        y1, y2 = np.where(left, ny, y2), np.where(left, y1, ny)
        x1, x2 = nx1, nx2
    for x, y in ((x1, y1), (x2, y2)):
        better = y < best_y
        best_x, best_y = np.where(better, x, best_x), np.where(better, y, best_y)
    return [(float(math.exp(x)), float(y)) for x, y in zip(best_x, best_y, strict=True)]


def floor_minima(K, actuator, uncertainty, dsp, structure_damping_ns_per_m=0.0,
                 above_hz=None, box: float = 1.0, count: int = 8, grid=None, ev=None) -> list:
    """Refined local minima of slack(f) = worst Re Z_a,impl + floor(f) - alias(f) |K_d|^2 on
    the box scaled by ``box``, lowest first: a list of (f_hz, slack, (dk, dc) in units of
    the box)."""
    ev = _Impedance(K, actuator, uncertainty, dsp) if ev is None else ev
    f = check_grid(actuator, uncertainty, dsp, ev.K, above_hz) if grid is None else grid

    def slack(x):
        return (ev.worst(x, box)[0] + floor_ns_per_m(x, structure_damping_ns_per_m, above_hz)
                - alias_weight(x, actuator, uncertainty, dsp, structure_damping_ns_per_m,
                               above_hz, box) * ev.k_abs2(x))

    out = sorted(_refine(slack, f, _local_minima(slack(f), count)), key=lambda p: p[1])
    if not out:
        return []
    arg = ev.worst(np.array([p[0] for p in out]), box)[1]
    scale = box if box > 0 else 1.0
    return [(fi, yi, (float(a[0]) / scale, float(a[1]) / scale))
            for (fi, yi), a in zip(out, arg, strict=True)]


def floor_margin(K, actuator, uncertainty, dsp, structure_damping_ns_per_m=0.0,
                 above_hz=None, cap: float = 4.0) -> tuple:
    """beta*_s: the largest box scaling with Re Z_a,impl - alias(f) |K_d|^2 >= -floor(f) at
    every f checked (the alias term only on a chain, module docstring).

    Bisection on the dense grid plus the refined local minima of the slack at the
    bracketing scalings. Returns (beta*_s, critical frequency in Hz).
    """
    ev = _Impedance(K, actuator, uncertainty, dsp)
    grid = full = check_grid(actuator, uncertainty, dsp, ev.K, above_hz)
    fl_grid = floor_ns_per_m(grid, structure_damping_ns_per_m, above_hz)
    cap = min(cap, box_limit(actuator, uncertainty) * (1 - 1e-9))
    Ke = ev.k_eff(grid)
    k2 = ev.k_abs2(grid)
    w = 2 * math.pi * grid

    def alias(x, b):
        return alias_weight(x, actuator, uncertainty, dsp, structure_damping_ns_per_m, above_hz,
                            b)

    extra = [np.zeros(0)]
    # the worst case falls and the alias term grows with the box scaling: only frequencies
    # that fail at the cap can decide the bisection
    if cap > 0:
        keep = (_worst_on_box(Ke, w, actuator, uncertainty, cap)[0] + fl_grid
                - alias(grid, cap) * k2 < 0)
        keep |= ev.nominal(grid) + fl_grid - alias(grid, 0.0) * k2 < 0
        if keep.any():
            grid, fl_grid, Ke, w, k2 = grid[keep], fl_grid[keep], Ke[keep], w[keep], k2[keep]
        else:
            grid, fl_grid, Ke, w, k2 = grid[:1], fl_grid[:1], Ke[:1], w[:1], k2[:1]

    def ok(b):
        y = (_worst_on_box(Ke, w, actuator, uncertainty, b)[0] if b > 0 else ev.nominal(grid)) \
            + fl_grid - alias(grid, b) * k2
        fmin, ymin = float(grid[int(np.argmin(y))]), float(y.min())
        if extra[0].size:
            ye = ev.worst(extra[0], b)[0] + floor_ns_per_m(extra[0], structure_damping_ns_per_m,
                                                          above_hz) \
                - alias(extra[0], b) * ev.k_abs2(extra[0])
            if ye.min() < ymin:
                fmin, ymin = float(extra[0][int(np.argmin(ye))]), float(ye.min())
        return ymin >= 0.0, fmin

    def search(lo, hi):
        for _ in range(N_BISECT):
            mid = 0.5 * (lo + hi)
            if ok(mid)[0]:
                lo = mid
            else:
                hi = mid
        return lo

    good0, f0 = ok(0.0)
    if not good0:
        return 0.0, f0
    b = cap if ok(cap)[0] else search(0.0, cap)
    # the refined minima at b: a dip between grid points lowers it (repeated at the lowered
    # scaling, whose minima can lie elsewhere)
    for _ in range(3):
        mins = floor_minima(K, actuator, uncertainty, dsp, structure_damping_ns_per_m,
                            above_hz, box=max(b, 1e-12), grid=full, ev=ev)
        extra[0] = np.unique(np.concatenate([extra[0], [m[0] for m in mins]]))
        if ok(b)[0]:
            break
        b = search(0.0, b) if ok(0.0)[0] else 0.0
    return b, ok(b * (1 + 1e-9) + 1e-12)[1]


def band_minima(K, actuator, uncertainty, band_hz, dsp=None, count: int = 6) -> list:
    """Refined local minima (f_hz, worst-case Re Z_a,impl) over a band, lowest first."""
    ev = _Impedance(K, actuator, uncertainty, dsp)
    f1, f2 = band_hz
    f = np.geomspace(f1, f2, max(64, int(200 * math.log10(f2 / f1))))
    fp = _pole_hz(ev.K)
    f = np.unique(np.concatenate([f, fp[(fp > f1) & (fp < f2)]]))

    def worst(x):
        return ev.worst(x)[0]

    return sorted(_refine(worst, f, _local_minima(worst(f), count)), key=lambda p: p[1])


def deficit_curve(K, actuator, uncertainty, dsp=None, frequency_hz=None) -> tuple:
    """(f_hz, d(f) = max(0, -min over the box of Re Z_a,impl)) at box scaling 1, N s/m."""
    K = as_controller(K, ninputs=1, noutputs=1)
    f = check_grid(actuator, uncertainty, dsp, K) if frequency_hz is None else \
        np.asarray(frequency_hz, dtype=float)
    worst = worst_impedance(K, actuator, uncertainty, f, dsp)[1]
    return f, np.maximum(0.0, -worst)
