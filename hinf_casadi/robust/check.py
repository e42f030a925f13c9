"""Robust stability and performance over the actuator-error box (eq 10).

The paper (Section 4, Table 2) shows two actuator-error points. This module
checks the whole plane: for actual actuator parameters

    k_0m = k_0n + Delta_k k_e,   c_0m = c_0n + Delta_c c_e,   (Delta_k, Delta_c) in [-1, 1]^2

(eq 10) it computes, for a given controller u = K y (positive feedback, as
Fig. 4(b)),

* the **exact robust stability margin** alpha*: the largest alpha such that every
  actuator in alpha [-1, 1]^2 is stabilized (alpha* >= 1 certifies the whole
  box, not just grid points), the critical frequency and the critical
  (Delta_k, Delta_c);
* a grid over the box (corners and edges included): stability, maximum real
  part and minimum damping ratio of the closed-loop poles (batched
  eigenvalues);
* with an actual structure, the in-band peak reduction in dB at every grid point
  (Table 2 over the whole plane) and the worst case over the box (grid plus
  local refinement).

Why alpha* is exact
-------------------
The suspension force k_0m r + c_0m r' acts in the force direction of u (eqs
(1)-(2)), so the closed-loop matrix is a rank-one update
A(Delta) = A_0 + b (Delta_k g_k + Delta_c g_c)^T and, by
det(sI - A_0 - b g^T) = det(sI - A_0) (1 - g^T (sI - A_0)^-1 b), the
characteristic polynomial is affine in (Delta_k, Delta_c) with a degree that
never drops. Zero exclusion along the j w axis then gives alpha* by solving a 2x2
real system per frequency (plus the w = 0 line); see
:mod:`hinf_casadi.robust.margin`. The rank-one/affine structure is *verified
numerically* for each call; if the check fails the margin is reported as a
clearly labelled grid upper bound (``margin_exact=False``) and is never
certified.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from .. import _validate as v
from .._deprecation import keywords_after_controller
from ..design import design_inputs
from ..exceptions import CertificateError, ParameterError
from ..lft import as_controller, controller_matrices, stability_margin
from ..models import CONTROL_BAND_HZ, ProofMassActuator, actual_system, vco_state_space
from ..structures import as_structure
from ..uncertainty import ActuatorUncertainty
from ._grid import box_grid, grid_sizes
from .loop import build_affine_loop, loop_arrays
from .margin import zero_exclusion_margin
from .measured import frd_robustness
from .passivity import passivity
from .performance import PERF_KEYS, perf_direct, perf_points, point_perf, worst_case
from .report import RobustnessReport, readonly

__all__ = ["robustness", "grid_sizes", "box_grid"]

#: Grid points per chunk (bounds memory; one progress-bar step per chunk).
_CHUNK = 2048
#: Grids with more points than this show a progress bar by default (on a TTY).
_PROGRESS_MIN_POINTS = 20000
#: Grid points with ||Delta||_inf below (1 - this) alpha* must be stable.
_CONSISTENCY_RTOL = 1e-3


def _check_box(actuator: ProofMassActuator, uncertainty: ActuatorUncertainty, box: float):
    k_min = actuator.stiffness - box * uncertainty.stiffness
    if k_min <= 0:
        raise ParameterError(
            f"uncertainty stiffness k_e = {uncertainty.stiffness!r} N/m with box = {box!r} gives "
            f"k_0m = k_0n - box k_e = {k_min!r} N/m <= 0 inside the box; allowed: "
            f"box k_e < k_0n = {actuator.stiffness!r} N/m (eq 10)")
    c_min = actuator.damping - box * uncertainty.damping
    if c_min < 0:
        raise ParameterError(
            f"uncertainty damping c_e = {uncertainty.damping!r} N s/m with box = {box!r} gives "
            f"c_0m = c_0n - box c_e = {c_min!r} N s/m < 0 inside the box; allowed: "
            f"box c_e <= c_0n = {actuator.damping!r} N s/m (eq 10)")


def _actuator_at(actuator, uncertainty, dk, dc) -> ProofMassActuator:
    return ProofMassActuator(actuator.mass, actuator.stiffness + dk * uncertainty.stiffness,
                             actuator.damping + dc * uncertainty.damping)


def _progress(total, enabled, desc):
    from tqdm.auto import tqdm

    # disable=None lets tqdm switch itself off when stderr is not a TTY
    return tqdm(total=total, desc=desc, unit="pt", disable=None if enabled else True,
                leave=False, file=sys.stderr)


def _poles_stats(lam):
    re = lam.real
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mag > 0, -re / np.where(mag > 0, mag, 1.0), 0.0)
    return re.max(axis=-1), zeta.min(axis=-1)


@keywords_after_controller(("actuator", "uncertainty", "structure", "grid"))
def robustness(
    controller,
    *,
    actuator: ProofMassActuator | None = None,
    uncertainty: ActuatorUncertainty | None = None,
    structure=None,
    grid=(41, 41),
    vs=None,
    box: float = 1.0,
    band=CONTROL_BAND_HZ,
    refine: bool = True,
    progress: bool | None = None,
) -> RobustnessReport:
    """Robust stability margin and performance map over the actuator-error box (eq 10).

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO controller u = K y (positive feedback, Fig. 4(b)) in SI units;
        y is a_v for the design model, a_1 for an actual structure. A
        :class:`~hinf_casadi.Design` also supplies ``actuator``,
        ``uncertainty`` and ``vs`` from its plant when they are omitted.
    actuator : ProofMassActuator
        Nominal actuator (k_0n, c_0n).
    uncertainty : ActuatorUncertainty
        Maximum errors (k_e, c_e) of eq (10); they define the unit box.
    structure : optional
        Actual structure, any form :func:`hinf_casadi.structures.as_structure`
        accepts (force -> acceleration at the actuator point); ``None`` checks the
        design model, actuator + virtual structure (eqs 6-8) with u = K a_v.
        Measured data (an FRD or a MeasuredStructure) give the data-based
        :class:`~hinf_casadi.robust.measured.FRDRobustnessReport` (no poles without a
        model: zero exclusion per measured frequency and a Nyquist test instead).
    grid : int or (int, int)
        Number of grid points along Delta_k and Delta_c (each >= 2; the
        endpoints +-box are always included).
    vs : VirtualStructure, optional
        Virtual structure; required for the design model (unused with an
        actual structure).
    box : float
        Half-width of the gridded box in normalized units (> 0; 1 = the
        uncertainty's range). alpha* is always relative to the unit box.
    band : (float, float)
        Frequency band in Hz for the peak reduction (actual structure only);
        default 50-1000 Hz, as :func:`hinf_casadi.analysis.peak_reduction`.
    refine : bool
        Refine the worst-case reduction from the grid with a bounded local
        search (actual structure only).
    progress : bool or None
        Show a tqdm progress bar: ``None`` (default) for large grids (more
        than 20000 points) and for the slow per-point fallback only, ``True``
        always, ``False`` never. It is suppressed when stderr is not a TTY.

    Returns
    -------
    RobustnessReport

    Raises
    ------
    ParameterError
        A controller that is not SISO or not continuous-time, a grid with
        fewer than two points per axis, an uncertainty that makes
        k_0m <= 0 (or c_0m < 0) inside the box, a missing virtual
        structure, a bad band.
    CertificateError
        A grid point strictly inside the certified box is unstable (the
        margin and the eigenvalues disagree).

    Examples
    --------
    >>> import control as ct
    >>> import hinf_casadi as hc
    >>> act = hc.ProofMassActuator.paper()
    >>> unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    >>> K = ct.ss([[-1e3]], [[1.0]], [[-1e-5]], [[0.0]])  # a weak stable controller
    >>> rep = hc.robustness(K, actuator=act, uncertainty=unc, vs=hc.VirtualStructure.paper(),
    ...                     grid=5)
    >>> rep.certified, rep.stable.shape
    (True, (5, 5))
    """
    t_start = time.perf_counter()
    structure = as_structure(structure)
    if structure is not None and not structure.has_model:   # measured FRF: data-based
        return frd_robustness(controller, actuator=actuator, uncertainty=uncertainty,
                              structure=structure, grid=grid, box=box, band=band, refine=refine)
    _, actuator, uncertainty, vs = design_inputs(controller, actuator, uncertainty, vs)
    K = controller_matrices(as_controller(controller, ninputs=1, noutputs=1))
    if not isinstance(actuator, ProofMassActuator):
        raise TypeError(f"actuator must be a ProofMassActuator, got {type(actuator).__name__}")
    if not isinstance(uncertainty, ActuatorUncertainty):
        raise TypeError(
            f"uncertainty must be an ActuatorUncertainty, got {type(uncertainty).__name__}")
    nk, nc = grid_sizes(grid)
    box = v.positive("box", box)
    _check_box(actuator, uncertainty, box)

    if structure is None:
        if vs is None:
            raise ParameterError(
                "vs = None; the design model (structure=None) needs the VirtualStructure "
                "(pass vs=..., or a Design whose plant carries it)")

        def model(dk, dc):
            G = vco_state_space(_actuator_at(actuator, uncertainty, dk, dc), vs)
            return loop_arrays(G.A, G.B, np.asarray(G.C)[4:5], np.asarray(G.D)[4:5], K)

        model_ol = None
        band_hz = None
    else:
        actual_system(structure, actuator)  # validates the structure (SISO, continuous)

        def model(dk, dc):
            G = actual_system(structure, _actuator_at(actuator, uncertainty, dk, dc))
            return loop_arrays(G.A, G.B, G.C, G.D, K)

        def model_ol(dk, dc):
            G = actual_system(structure, _actuator_at(actuator, uncertainty, dk, dc))
            return loop_arrays(G.A, G.B, G.C, G.D, None)

        band_hz = _band(band)

    # --- margin -----------------------------------------------------------------------------
    t0 = time.perf_counter()
    loop = build_affine_loop(model, box)
    ol = build_affine_loop(model_ol, box) if model_ol is not None else None
    exact = loop.verified and (ol is None or ol.verified)
    if exact:
        m = zero_exclusion_margin(loop)
        margin, omega_c, point, resid = m.alpha, m.omega, m.point, m.crossing_residual
        method = "zero exclusion on the affine characteristic polynomial (exact)"
    t_margin = time.perf_counter() - t0

    # --- grid -------------------------------------------------------------------------------
    t0 = time.perf_counter()
    dks, dcs, fk, fc = box_grid(box, nk, nc)
    P = fk.size
    maxre = np.empty(P)
    zeta = np.empty(P)
    smarg = np.empty(P)
    perf = {k: np.full(P, np.nan) for k in PERF_KEYS} if ol is not None else None
    band_rad = None if band_hz is None else (2 * math.pi * band_hz[0], 2 * math.pi * band_hz[1])
    # the per-point fallback (unverified rank-one model) is slow: always offer a bar there
    show = progress if progress is not None else (P > _PROGRESS_MIN_POINTS or not exact)
    with _progress(P, bool(show), "robustness grid") as bar:
        if exact:
            for i in range(0, P, _CHUNK):
                sl = slice(i, min(i + _CHUNK, P))
                lam = np.linalg.eigvals(loop.matrices(fk[sl], fc[sl]))
                maxre[sl], zeta[sl] = _poles_stats(lam)
                smarg[sl] = stability_margin(lam)
                if ol is not None:
                    vals = perf_points(loop, ol, fk[sl], fc[sl], lam, band_rad)
                    for k in PERF_KEYS:
                        perf[k][sl] = vals[k]
                bar.update(sl.stop - sl.start)
        else:
            for i in range(P):
                A, B, C, D = model(fk[i], fc[i])
                lam = np.linalg.eigvals(A)
                maxre[i], zeta[i] = _poles_stats(lam)
                smarg[i] = stability_margin(lam)
                if ol is not None and smarg[i] < 0:
                    vals = perf_direct(model, model_ol, fk[i], fc[i], band_rad)
                    for k in PERF_KEYS:
                        perf[k][i] = vals[k]
                bar.update(1)
    stable = smarg < 0
    t_grid = time.perf_counter() - t0

    if not exact:
        norms = np.maximum(np.abs(fk), np.abs(fc))
        unstable = ~stable
        if not loop.nominal_stable:
            margin, point = 0.0, (0.0, 0.0)
        elif np.any(unstable):
            j = int(np.argmin(np.where(unstable, norms, np.inf)))
            margin, point = float(norms[j]), (float(fk[j]), float(fc[j]))
        else:
            margin, point = math.inf, (math.nan, math.nan)
        omega_c, resid = math.nan, math.nan
        method = ("grid upper bound: the rank-one/affine check failed (residual "
                  f"{max(loop.residual, ol.residual if ol else 0.0):.3g}); smallest "
                  "||Delta||_inf of an unstable grid point (inf: none found). NOT a certificate")

    # --- consistency of the margin with the grid eigenvalues ---------------------------------
    if exact and margin > 0:
        norms = np.maximum(np.abs(fk), np.abs(fc))
        scale = np.linalg.norm(loop.A0, 2) * 1e-12
        bad = (norms < margin * (1 - _CONSISTENCY_RTOL)) & (maxre > scale)
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            raise CertificateError(
                f"zero exclusion gave alpha* = {margin:.6g}, but the grid point (dk, dc) = "
                f"({fk[j]:.6g}, {fc[j]:.6g}) inside that box has a closed-loop pole with real "
                f"part {maxre[j]:.6g} rad/s")

    # --- worst case -------------------------------------------------------------------------
    t0 = time.perf_counter()
    worst = worst_pt = worst_w = nominal_db = None
    if ol is not None:
        nominal_db = point_perf(loop, ol, 0.0, 0.0, band_rad, exact, model, model_ol)["db"]
        if margin < box or not np.all(stable):
            worst = math.inf
            if margin < box and math.isfinite(point[0]):
                worst_pt, worst_w = point, omega_c / (2 * math.pi)
            else:
                j = int(np.flatnonzero(~stable)[0])
                worst_pt, worst_w = (float(fk[j]), float(fc[j])), math.nan
        else:
            worst, worst_pt, worst_w = worst_case(loop, ol, fk, fc, perf, box, band_rad,
                                                   exact and refine, model, model_ol)
    t_worst = time.perf_counter() - t0

    shape = (nk, nc)
    t0 = time.perf_counter()
    passive = passivity(as_controller(controller, ninputs=1, noutputs=1), actuator=actuator,
                        uncertainty=uncertainty)
    t_passive = time.perf_counter() - t0

    return RobustnessReport(
        margin=float(margin),
        critical_frequency_hz=(float(omega_c / (2 * math.pi)) if math.isfinite(omega_c)
                               else math.nan),
        critical_point=(float(point[0]), float(point[1])),
        margin_exact=bool(exact),
        margin_method=method,
        nominal_stable=bool(loop.nominal_stable),
        delta_k=readonly(dks),
        delta_c=readonly(dcs),
        stable=readonly(stable.reshape(shape)),
        max_real_part=readonly(maxre.reshape(shape)),
        min_damping=readonly(zeta.reshape(shape)),
        reduction_db=_grid_field(perf, "db", shape),
        peak_frequency_hz=_grid_field(perf, "w_ol", shape, 0.5 / math.pi),
        peak_ratio_db=_grid_field(perf, "ratio", shape),
        closed_loop_peak_frequency_hz=_grid_field(perf, "w_cl", shape, 0.5 / math.pi),
        worst_reduction_db=None if worst is None else float(worst),
        worst_point=worst_pt,
        worst_frequency_hz=None if worst_w is None else float(worst_w),
        nominal_reduction_db=None if nominal_db is None else float(nominal_db),
        box=float(box),
        band=band_hz,
        actuator=actuator,
        uncertainty=uncertainty,
        structure=structure,
        affine_residual=float(max(loop.residual, ol.residual if ol is not None else 0.0)),
        crossing_residual=float(resid),
        timings={"margin": t_margin, "grid": t_grid, "worst_case": t_worst,
                 "passivity": t_passive, "total": time.perf_counter() - t_start},
        passivity=passive,
    )


def _grid_field(perf, key, shape, factor=1.0):
    if perf is None:
        return None
    return readonly(perf[key].reshape(shape) * factor)


def _band(band):
    return v.band_hz(band)
