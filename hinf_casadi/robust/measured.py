"""Data-based robust stability over the actuator box on a measured FRF (eqs F1-F3).

The measured loop, its Nyquist test and the out-of-band coverage are
:mod:`hinf_casadi.analysis.measured`. Here the closed-loop characteristic function,
divided by its nominal part, is affine in the actuator errors,

    phi(s; Delta) = F_0(s) + Delta_k F_k(s) + Delta_c F_c(s),                    (F2)
    F_0 = 1 + G m0 (K s^2 + c_0 s + k_0) / P_0,
    F_k = k_e (1 + m0 G) / P_0,        F_c = c_e s (1 + m0 G) / P_0,

as in :mod:`hinf_casadi.robust.margin`, so zero exclusion per measured frequency gives
alpha(w) from a 2x2 real linear system, and alpha* = inf_w alpha(w); at w = 0,
phi = (1 + m0 G(0)) k / k_0 vanishes only at k = 0 (alpha = k_0 / k_e). The reported
alpha* is min(alpha*_data, coverage margin, k_0/k_e) and is never a certificate
(``certified`` is always False): the data are one realization with noise, and the
assumptions are stated in every report.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from .. import _validate as v
from ..analysis.measured import (
    FRDNyquist,
    MeasuredLoop,
    controller_rhp,
    frd_out,
    loop_inputs,
    nyquist_from,
    out_of_band,
    peak_refine,
    refined_grid,
    winding_points,
)
from ..design import design_inputs
from ..exceptions import ParameterError, warn
from ..models import CONTROL_BAND_HZ, ProofMassActuator
from ..structures import MeasuredStructure, as_structure
from ..uncertainty import ActuatorUncertainty
from ._grid import box_grid, grid_sizes
from .margin import affine_crossing_alpha, refine_local_minima
from .passivity import box_limit, passivity
from .report import BoxReportMixin, readonly

__all__ = ["FRDRobustnessReport", "frd_robustness"]

#: Local minima of alpha(w) refined by Brent with the interpolated FRF.
_N_REFINE = 12
#: Frequencies per chunk of the (grid point x frequency) evaluation.
_CHUNK = 256


def _data_margin(loop: MeasuredLoop):
    """alpha per measured frequency, and alpha*_data over the data (refined) with w = 0."""
    w = loop.w
    F0, Fk, Fc = loop.terms(w, G=loop.G, Kj=loop.Kdata)
    has_k, has_c = loop.ke > 0, loop.ce > 0
    # w = 0: phi(0) = (1 + m0 G(0)) k / k_0: zero only at k = 0
    best = (loop.k0 / loop.ke, 0.0, (-loop.k0 / loop.ke, 0.0)) if has_k else \
        (math.inf, math.nan, (math.nan, math.nan))
    if not (has_k or has_c):
        return np.full(w.shape, np.inf), best
    if has_k and has_c:
        alpha, dk, dc = affine_crossing_alpha(F0, Fk, Fc)

        def f(x):
            ww = np.array([math.exp(x)])
            a, _, _ = affine_crossing_alpha(*loop.terms(ww))
            return min(float(a[0]), 1e300)

        for i, a, om, improved in refine_local_minima(alpha, w, f, n_refine=_N_REFINE,
                                                      xatol=1e-12):
            if improved:
                _, pk, pc = affine_crossing_alpha(*loop.terms(np.array([om])))
                pt = (float(pk[0]), float(pc[0]))
            else:
                pt = (float(dk[i]), float(dc[i]))
            if a < best[0]:
                best = (a, om, pt)
        return alpha, best
    # one uncertain parameter: Delta F = -F_0 needs Im(F_0 / F) = 0
    col = Fk if has_k else Fc

    def ratio(ww, G=None, Kj=None):
        t = loop.terms(ww, G=G, Kj=Kj)
        return t[0] / (t[1] if has_k else t[2])

    r0 = F0 / col
    alpha = np.full(w.shape, np.inf)
    im = r0.imag
    sgn = np.sign(im)
    roots = [(float(w[i]), -float(r0[i].real)) for i in np.flatnonzero(sgn == 0)]
    for i in np.flatnonzero(sgn[:-1] * sgn[1:] < 0):
        def fim(x):
            return float(ratio(np.array([math.exp(x)]))[0].imag)
        x = optimize.brentq(fim, math.log(w[i]), math.log(w[i + 1]), xtol=1e-13)
        wr = math.exp(x)
        roots.append((wr, -float(ratio(np.array([wr]))[0].real)))
        alpha[i] = abs(-r0[i].real)
    for wr, delta in roots:
        if abs(delta) < best[0]:
            pt = (delta, 0.0) if has_k else (0.0, delta)
            best = (abs(delta), wr, pt)
    return alpha, best


@dataclass(frozen=True, eq=False)
class FRDRobustnessReport(BoxReportMixin):
    """Data-based robust stability margin over the actuator box (eq 10) on a measured FRF.

    Grid arrays have shape ``(len(delta_k), len(delta_c))`` as in
    :class:`~hinf_casadi.RobustnessReport`; the module docstring gives the method.

    Attributes
    ----------
    margin : float
        Data-based alpha* = min(alpha*_data, coverage_margin, k_0/k_e): every actuator
        with max(|Delta_k|, |Delta_c|) < alpha* keeps the measured loop stable under the
        stated assumptions. 0 when the nominal loop is unstable, ``nan`` when its
        stability cannot be decided from the data.
    margin_data : float
        min over the measured frequencies (refined between them) and w = 0 of alpha(w).
    coverage_margin : float
        Largest box for which the out-of-band arguments hold at every frequency outside
        the data (capped at the physical limit k > 0, c > 0).
    critical_frequency_hz : float
        Where alpha(w) attains ``margin_data``.
    critical_point : tuple of float
        (Delta_k, Delta_c) there.
    margin_method : str
        How ``margin`` was obtained, in words.
    nominal_stable : bool
        Nyquist test of the measured loop with the nominal actuator (and coverage).
    nyquist : FRDNyquist
        Its details.
    frequency_range_hz : tuple of float
        (f1, f2) of the data.
    frequency_hz : numpy.ndarray
        The measured frequencies (Hz).
    alpha_per_frequency : numpy.ndarray
        alpha(w) at each measured frequency (``inf`` where no actuator makes phi vanish).
    coverage : dict
        Per region (``"below"``, ``"above"`` the data): (margin, where in Hz, from Hz,
        to Hz).
    delta_k, delta_c : numpy.ndarray
        Grid axes (normalized, endpoints +-box included).
    stable : numpy.ndarray of bool
        Nyquist test at each grid point.
    reduction_db, peak_ratio_db : numpy.ndarray
        As in RobustnessReport, from the data (dB): at the open-loop peak in ``band``,
        located between the measured points by local quadratics of 1/T (eq F1).
    peak_frequency_hz, closed_loop_peak_frequency_hz : numpy.ndarray
        Open-loop peak and controlled in-band peak frequencies (Hz).
    worst_reduction_db : float
        Largest reduction_db over the grid (``inf`` if an unstable point lies in the box).
    worst_point : tuple of float
        Its (Delta_k, Delta_c).
    worst_frequency_hz : float
        Its open-loop peak frequency.
    nominal_reduction_db : float
        With the nominal actuator.
    box : float
        Half-width of the grid (normalized).
    band : tuple of float
        Band of the peaks (Hz).
    actuator : ProofMassActuator
    uncertainty : ActuatorUncertainty
    structure : MeasuredStructure
        The measured FRF.
    controller : control.StateSpace
    passivity : PassivityReport
        beta*, structure-independent (:func:`hinf_casadi.passivity`).
    assumptions : tuple of str
        What the data-based result rests on.
    timings : dict
        Wall times (s).
    """

    margin: float
    margin_data: float
    coverage_margin: float
    critical_frequency_hz: float
    critical_point: tuple
    margin_method: str
    nominal_stable: bool
    nyquist: FRDNyquist
    frequency_range_hz: tuple
    frequency_hz: np.ndarray
    alpha_per_frequency: np.ndarray
    coverage: dict
    delta_k: np.ndarray
    delta_c: np.ndarray
    stable: np.ndarray
    reduction_db: np.ndarray
    peak_frequency_hz: np.ndarray
    peak_ratio_db: np.ndarray
    closed_loop_peak_frequency_hz: np.ndarray
    worst_reduction_db: float
    worst_point: tuple
    worst_frequency_hz: float
    nominal_reduction_db: float
    box: float
    band: tuple
    actuator: ProofMassActuator
    uncertainty: ActuatorUncertainty
    structure: object
    controller: object
    passivity: object = None
    assumptions: tuple = ()
    timings: dict = field(default_factory=dict)

    #: a data-based report is never a certificate
    margin_exact = False

    @property
    def certified(self) -> bool:
        """Always False: a margin from measured data is not a proof (see ``robust_on_data``)."""
        return False

    @property
    def data_based(self) -> bool:
        """Always True."""
        return True

    @property
    def limited_by_coverage(self) -> bool:
        """The data do not reach every frequency where the loop could cross (margin < data's)."""
        return bool(self.coverage_margin < min(self.margin_data, self._limit))

    @property
    def _limit(self) -> float:
        return box_limit(self.actuator, self.uncertainty)

    @property
    def robust_on_data(self) -> bool:
        """alpha* >= 1 on the data: the whole box keeps the measured loop stable (not a proof)."""
        return bool(self.nominal_stable and self.margin >= 1.0)

    @property
    def model(self) -> str:
        """The measured FRF the loop was closed around, with its range."""
        return self.structure.describe()

    def _qualifier(self) -> str:
        f1, f2 = self.frequency_range_hz
        return (f"data-based, over {f1:.4g}-{f2:.4g} Hz, assuming the structure is stable and "
                f"passive, has no resonance below {f1:.4g} Hz and is resolved by the data "
                "between the measured points; not a certificate")

    def summary(self) -> str:
        """One line: alpha* (data-based, over which range), the Nyquist result, beta*."""
        if math.isnan(self.margin):
            s = (f"alpha* on the {self.model}: undetermined ({self.margin_method}); "
                 f"{self._qualifier()}")
        else:
            s = (f"alpha* on the {self.model} = {self.margin:.6g} ({self._qualifier()}), "
                 f"critical {self.critical_frequency_hz:.4g} Hz at (dk, dc) = "
                 f"({self.critical_point[0]:.4g}, {self.critical_point[1]:.4g}); "
                 f"{self.n_unstable}/{self.stable.size} grid points unstable")
        if self.limited_by_coverage:
            s += (f"; limited by the data coverage (margin on the data "
                  f"{self.margin_data:.4g}, coverage {self.coverage_margin:.4g})")
        return s + self._summary_tail(self.worst_reduction_db is not None
                                      and math.isfinite(self.nominal_reduction_db))

    def verdict(self) -> str:
        """For which structures stability is supported: the data, and every passive one."""
        box = "over the actuator box (eq 10)"
        if math.isnan(self.margin):
            head = f"stability undetermined on the {self.model}: {self.margin_method}"
        elif self.robust_on_data:
            head = f"robustly stable {box} on the {self.model} ({self._qualifier()})"
        else:
            head = (f"NOT robustly stable {box} on the {self.model} (alpha* = "
                    f"{self.margin:.4g} < 1; {self._qualifier()})")
        return self._with_passivity(head)

    def _predicted(self, delta_k, delta_c, controlled: bool, name: str):
        """FRF f -> a_1 of eq F1 at a box point, with or without control, at the data's points."""
        self.uncertainty.actual(self.actuator, delta_k, delta_c)  # validates k > 0, c >= 0
        loop = MeasuredLoop(self.structure, self.controller, self.actuator, self.uncertainty)
        Kj = loop.Kdata if controlled else None
        return frd_out(self.structure.frd, loop.response(loop.w, delta_k, delta_c, G=loop.G, Kj=Kj,
                                                      controlled=controlled), name)

    def closed_loop(self, delta_k: float = 0.0, delta_c: float = 0.0):
        """Predicted closed-loop FRF f -> a_1 at a box point (eq F1), at the measured frequencies.

        Parameters
        ----------
        delta_k, delta_c : float
            Normalized actuator errors (eq 10).

        Returns
        -------
        control.FrequencyResponseData
        """
        return self._predicted(delta_k, delta_c, True, "closed_loop_frd")

    def open_loop(self, delta_k: float = 0.0, delta_c: float = 0.0):
        """Uncontrolled FRF f -> a_1 with the actuator at a box point mounted (eq F1, K = 0).

        Parameters
        ----------
        delta_k, delta_c : float
            Normalized actuator errors (eq 10), as in :meth:`closed_loop`.

        Returns
        -------
        control.FrequencyResponseData
            At the measured frequencies.
        """
        return self._predicted(delta_k, delta_c, False, "open_loop_frd")

    _plotter = "plot_frd_robustness"


def frd_robustness(controller, *, actuator: ProofMassActuator | None = None,
                   uncertainty: ActuatorUncertainty | None = None, structure=None,
                   grid=(41, 41), box: float = 1.0, band=CONTROL_BAND_HZ,
                   refine: bool = True) -> FRDRobustnessReport:
    """Data-based robust stability margin and reduction maps on a measured FRF (eqs F1-F3).

    Reached through :func:`hinf_casadi.robustness` with ``structure=`` a
    :class:`control.FrequencyResponseData`; see the module docstring for the method and
    its assumptions.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u = K a_1 (positive feedback); a Design supplies ``actuator`` and
        ``uncertainty`` from its plant when they are omitted.
    actuator : ProofMassActuator
        Nominal actuator (k_0n, c_0n).
    uncertainty : ActuatorUncertainty
        Maximum errors (k_e, c_e) of eq (10).
    structure : MeasuredStructure or control.FrequencyResponseData
        Driving-point accelerance (m/s^2)/N at the actuator point.
    grid : int or (int, int)
        Grid points along Delta_k and Delta_c (>= 2 each, +-box included).
    box : float
        Half-width of the grid (normalized; must keep k_0m > 0 and c_0m > 0).
    band : (float, float)
        Band (Hz) of the peaks for the reduction maps.
    refine : bool
        Refine the worst-case reduction from the grid by a bounded local search.

    Returns
    -------
    FRDRobustnessReport

    Raises
    ------
    ParameterError
        Bad data (:func:`validate_frd`), a controller with imaginary-axis poles, a box
        that reaches k_0m <= 0 or c_0m <= 0, a band outside the data.
    """
    t_start = time.perf_counter()
    _, actuator, uncertainty, _ = design_inputs(controller, actuator, uncertainty)
    st = as_structure(structure)
    if not isinstance(st, MeasuredStructure):
        raise ParameterError(f"structure = {structure!r}; allowed: measured data "
                             "(control.FrequencyResponseData or MeasuredStructure)")
    frd = st.frd
    K = loop_inputs(controller, actuator, uncertainty)
    nk, nc = grid_sizes(grid)
    box = v.positive("box", box)
    if actuator.stiffness - box * uncertainty.stiffness <= 0 or \
            actuator.damping - box * uncertainty.damping <= 0:
        raise ParameterError(
            f"box = {box!r} with k_e = {uncertainty.stiffness!r} N/m, c_e = "
            f"{uncertainty.damping!r} N s/m reaches k_0m <= 0 or c_0m <= 0; allowed: "
            "box k_e < k_0n and box c_e < c_0n (the measured-loop Nyquist test needs c > 0)")
    f1, f2 = v.band_hz(band)
    loop = MeasuredLoop(frd, K, actuator, uncertainty)
    f = loop.w / (2 * math.pi)
    inband = (f >= f1) & (f <= f2)
    if np.count_nonzero(inband) < 3:
        raise ParameterError(
            f"band = ({f1!r}, {f2!r}) Hz holds {np.count_nonzero(inband)} of the data's "
            f"frequencies ({f[0]:.4g}-{f[-1]:.4g} Hz); allowed: a band inside the data")
    P_K = controller_rhp(K)
    lim = box_limit(actuator, uncertainty)

    # --- nominal Nyquist and coverage -------------------------------------------------------
    t0 = time.perf_counter()
    oob = out_of_band(loop, lim)
    cov_margin = min(oob["below"][0], oob["above"][0])
    w_ev, p_ev = refined_grid(loop)
    nyq = nyquist_from(p_ev, w_ev, P_K)
    alpha_f, (a_data, w_c, pt) = _data_margin(loop)
    assumptions = (
        "the structure is linear, time-invariant and stable (no right-half-plane poles)",
        "the structure is passive (its driving-point mobility is positive real)",
        f"below {f[0]:.4g} Hz the structure has no resonance (|G| <= |G({f[0]:.4g} Hz)| = "
        f"{abs(loop.G[0]):.3g} (m/s^2)/N)",
        "between measured points the FRF is resolved by the data (cubic interpolation in "
        "log frequency is used only to refine minima and phase steps)",
        "the measured G(0)-limit is >= 0 (grounded: 0, free: 1/mass)",
    )
    if cov_margin < 0:
        region = "below" if oob["below"][0] < 0 else "above"
        where = oob[region][1] / (2 * math.pi)
        margin, nominal = math.nan, False
        method = (f"the data ({f[0]:.4g}-{f[-1]:.4g} Hz) do not cover {where:.4g} Hz, where "
                  "even the nominal actuator + controller is not passive and the small-gain "
                  "bound fails: measure the FRF there")
        warn(f"robustness on measured data: stability undetermined; {method}")
    elif not nyq.resolved:
        margin, nominal = math.nan, False
        method = (f"the Nyquist phase is not resolved by the data (largest phase step "
                  f"{nyq.max_phase_step:.3g} rad after refinement): use a finer frequency grid")
        warn(f"robustness on measured data: stability undetermined; {method}")
    elif not nyq.stable:
        margin, nominal = 0.0, False
        method = (f"nominal loop unstable by the Nyquist test on the data (Z = "
                  f"{nyq.closed_loop_unstable} closed-loop poles in the right half-plane)")
    else:
        nominal = True
        margin = min(a_data, cov_margin) if cov_margin < min(a_data, lim) else a_data
        method = ("zero exclusion per measured frequency on phi = F_0 + Delta_k F_k + "
                  "Delta_c F_c (affine, eq F2), minima refined with the interpolated FRF; "
                  "nominal stability by the Nyquist test of the measured loop (eq F3)")
        if cov_margin < min(a_data, lim):
            region = "below" if oob["below"][0] <= oob["above"][0] else "above"
            where = oob[region][1] / (2 * math.pi)
            method += (f"; LIMITED by the data coverage at {where:.4g} Hz ({region} the data), "
                       f"where the out-of-band arguments hold only up to {cov_margin:.4g}")
    t_margin = time.perf_counter() - t0

    # --- grid -----------------------------------------------------------------------------
    t0 = time.perf_counter()
    dks, dcs, fk, fc = box_grid(box, nk, nc)
    if nominal:
        Z = winding_points(loop, w_ev, fk, fc, P_K)
        stable = Z == 0
        # consistency with the margin: points well inside the alpha* box must be stable
        norms = np.maximum(np.abs(fk), np.abs(fc))
        bad = (norms < margin * (1 - 1e-3)) & ~stable
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            warn(f"robustness on measured data: the grid point ({fk[j]:.4g}, {fc[j]:.4g}) "
                 f"inside the alpha* = {margin:.4g} box fails the Nyquist test; the data "
                 "resolve the loop poorly")
    else:
        stable = np.zeros(fk.size, dtype=bool)
    G_b, K_b, w_b = loop.G[inband], loop.Kdata[inband], loop.w[inband]
    red = np.full(fk.size, np.nan)
    pkf = np.full(fk.size, np.nan)
    ratio = np.full(fk.size, np.nan)
    clpk = np.full(fk.size, np.nan)

    def perf(dk, dc):
        tol = G_b / loop.psi(w_b, dk, dc, G=G_b, controlled=False)
        tcl = G_b / loop.psi(w_b, dk, dc, G=G_b, Kj=K_b)
        a_cl = np.abs(tcl)
        i = np.argmax(np.abs(tol), axis=-1)
        j = np.argmax(a_cl, axis=-1)
        wp, g_ol, g_cl = peak_refine(w_b, tol, tcl, i)  # the peak between the samples
        r = 20 * np.log10(g_cl / g_ol)
        q = 20 * np.log10(np.take_along_axis(a_cl, j[..., None], -1)[..., 0] / g_ol)
        return r, wp / (2 * math.pi), q, w_b[j] / (2 * math.pi)

    for i in range(0, fk.size, _CHUNK):
        sl = slice(i, min(i + _CHUNK, fk.size))
        r, pk, q, cp = perf(fk[sl], fc[sl])
        st_ = stable[sl]
        red[sl] = np.where(st_, r, np.nan)
        pkf[sl] = pk
        ratio[sl] = np.where(st_, q, np.nan)
        clpk[sl] = np.where(st_, cp, np.nan)
    nominal_db = float(perf(np.array([0.0]), np.array([0.0]))[0][0]) if nominal else math.nan
    t_grid = time.perf_counter() - t0

    # --- worst case --------------------------------------------------------------------------
    t0 = time.perf_counter()
    if not nominal or not np.all(stable):
        worst = math.inf
        if nominal and math.isfinite(pt[0]) and margin < box:
            worst_pt, worst_f = pt, w_c / (2 * math.pi)
        else:
            j = int(np.flatnonzero(~stable)[0]) if np.any(~stable) else 0
            worst_pt, worst_f = (float(fk[j]), float(fc[j])), math.nan
    else:
        j = int(np.nanargmax(red))
        worst, worst_pt, worst_f = float(red[j]), (float(fk[j]), float(fc[j])), float(pkf[j])
        if refine and margin > box:
            def obj(x):
                dk, dc = np.clip(x, -box, box)
                return -float(perf(np.array([dk]), np.array([dc]))[0][0])

            r = optimize.minimize(obj, np.array(worst_pt), method="Nelder-Mead",
                                  options={"xatol": 1e-4, "fatol": 1e-6, "maxiter": 200})
            x = np.clip(r.x, -box, box)
            if -r.fun > worst:
                worst, worst_pt = -float(r.fun), (float(x[0]), float(x[1]))
                worst_f = float(perf(np.array([x[0]]), np.array([x[1]]))[1][0])
    t_worst = time.perf_counter() - t0

    t0 = time.perf_counter()
    passive = passivity(K, actuator=actuator, uncertainty=uncertainty)
    t_passive = time.perf_counter() - t0
    shape = (nk, nc)
    return FRDRobustnessReport(
        margin=float(margin), margin_data=float(a_data), coverage_margin=float(cov_margin),
        critical_frequency_hz=float(w_c / (2 * math.pi)) if math.isfinite(w_c) else math.nan,
        critical_point=(float(pt[0]), float(pt[1])), margin_method=method,
        nominal_stable=bool(nominal), nyquist=nyq,
        frequency_range_hz=(float(f[0]), float(f[-1])), frequency_hz=readonly(f),
        alpha_per_frequency=readonly(alpha_f),
        coverage={k: (c[0], c[1] / (2 * math.pi), c[2] / (2 * math.pi), c[3] / (2 * math.pi))
                  for k, c in oob.items()},
        delta_k=readonly(dks), delta_c=readonly(dcs), stable=readonly(stable.reshape(shape)),
        reduction_db=readonly(red.reshape(shape)), peak_frequency_hz=readonly(pkf.reshape(shape)),
        peak_ratio_db=readonly(ratio.reshape(shape)),
        closed_loop_peak_frequency_hz=readonly(clpk.reshape(shape)),
        worst_reduction_db=float(worst), worst_point=worst_pt, worst_frequency_hz=float(worst_f),
        nominal_reduction_db=nominal_db, box=float(box), band=(f1, f2), actuator=actuator,
        uncertainty=uncertainty, structure=st, controller=K, passivity=passive,
        assumptions=assumptions,
        timings={"margin": t_margin, "grid": t_grid, "worst_case": t_worst,
                 "passivity": t_passive, "total": time.perf_counter() - t_start},
    )
