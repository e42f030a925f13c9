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
:mod:`hinf_casadi._robust_margin`. The rank-one/affine structure is *verified
numerically* for each call; if the check fails the margin is reported as a
clearly labelled grid upper bound (``margin_exact=False``) and is never
certified.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import control as ct
import numpy as np

from . import _validate as v
from ._robust_loop import AffineLoop, build_affine_loop, loop_arrays
from ._robust_margin import zero_exclusion_margin
from ._robust_perf import band_peak_direct, band_peaks
from .exceptions import CertificateError, ParameterError
from .models import ProofMassActuator, SDOFStructure, actual_system, vco_state_space
from .uncertainty import ActuatorUncertainty

__all__ = ["RobustnessReport", "robustness"]

#: Grid points per chunk (bounds memory; one progress-bar step per chunk).
_CHUNK = 2048
#: Grids with more points than this show a progress bar by default (on a TTY).
_PROGRESS_MIN_POINTS = 20000
#: Grid points with ||Delta||_inf below (1 - this) alpha* must be stable.
_CONSISTENCY_RTOL = 1e-3


def _readonly(a):
    if a is None:
        return None
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class RobustnessReport:
    """Robust stability margin and grid maps over the actuator-error box (eq 10).

    Grid arrays have shape ``(len(delta_k), len(delta_c))``: index ``[i, j]`` is
    the point ``(delta_k[i], delta_c[j])``.

    Attributes
    ----------
    margin : float
        alpha*, the exact robust stability margin: every actuator with
        ``max(|Delta_k|, |Delta_c|) < alpha*`` is stabilized and one with
        ``max(|Delta_k|, |Delta_c|) = alpha*`` (``critical_point``) has a
        closed-loop pole on the imaginary axis. 0 if the nominal loop is
        unstable, ``inf`` if no actuator error destabilizes it. When
        ``margin_exact`` is ``False`` it is only a grid *upper* bound.
    critical_frequency : float
        Frequency (Hz) of the imaginary-axis pole at ``critical_point``
        (0 for a crossing at s = 0; nan when there is none).
    critical_point : tuple of float
        Critical normalized errors ``(Delta_k, Delta_c)``.
    margin_exact : bool
        True when the rank-one structure was verified and alpha* comes from
        zero exclusion; False for the labelled grid bound.
    margin_method : str
        How ``margin`` was obtained (human-readable label).
    nominal_stable : bool
        The loop with the nominal actuator is stable.
    delta_k, delta_c : numpy.ndarray
        Grid axes in normalized units, from ``-box`` to ``box`` (endpoints
        included, so the corners and edges are always in the grid).
    stable : numpy.ndarray of bool
        Closed-loop stability at each grid point.
    max_real_part : numpy.ndarray
        Largest real part of the closed-loop poles (rad/s).
    min_damping : numpy.ndarray
        Smallest damping ratio -Re(p)/|p| of the closed-loop poles.
    reduction_db : numpy.ndarray or None
        With an actual structure: the paper's Table 2 metric,
        20 log10(|T_cl(j w_pk)| / |T_ol(j w_pk)|) for the f -> a_1 responses
        with and without control (same actual actuator; u = 0 open loop) at
        the open-loop peak w_pk in ``band`` -- the definition of
        :func:`hinf_casadi.analysis.peak_reduction`. nan where the loop is
        unstable; ``None`` for the design model.
    peak_frequency : numpy.ndarray or None
        The open-loop peak frequency w_pk (Hz) at each grid point.
    peak_ratio_db : numpy.ndarray or None
        20 log10 of the controlled in-band peak over the uncontrolled
        in-band peak (each at its own frequency); unlike ``reduction_db`` it
        also sees a closed-loop resonance away from the open-loop peak.
    closed_loop_peak_frequency : numpy.ndarray or None
        Frequency (Hz) of the controlled in-band peak.
    worst_reduction_db : float or None
        Largest (least negative) ``reduction_db`` over the box after local
        refinement; ``inf`` when the box contains an unstable actuator.
    worst_point : tuple of float or None
        ``(Delta_k, Delta_c)`` of the worst case.
    worst_frequency : float or None
        Open-loop peak frequency (Hz) at the worst case (the critical
        frequency when the box contains an unstable actuator).
    nominal_reduction_db : float or None
        Reduction (dB) with the nominal actuator.
    box : float
        Half-width of the gridded box in normalized units (1 = the
        uncertainty's full range).
    band : tuple of float or None
        Band (Hz) used for the peaks.
    actuator : ProofMassActuator
        Nominal actuator (k_0n, c_0n).
    uncertainty : ActuatorUncertainty
        Maximum errors (k_e, c_e).
    structure : SDOFStructure or control.StateSpace or None
        Actual structure, or ``None`` for the design model (actuator +
        virtual structure, u = K a_v).
    affine_residual : float
        Largest relative deviation found when verifying the rank-one model.
    crossing_residual : float
        Distance of the closest eigenvalue of A(critical_point) to
        j 2 pi critical_frequency, relative to max(1, w) (a few 1e-10 or less
        confirms the crossing).
    timings : dict
        Wall times in seconds: ``margin``, ``grid``, ``worst_case``, ``total``.
    """

    margin: float
    critical_frequency: float
    critical_point: tuple
    margin_exact: bool
    margin_method: str
    nominal_stable: bool
    delta_k: np.ndarray
    delta_c: np.ndarray
    stable: np.ndarray
    max_real_part: np.ndarray
    min_damping: np.ndarray
    reduction_db: np.ndarray | None
    peak_frequency: np.ndarray | None
    peak_ratio_db: np.ndarray | None
    closed_loop_peak_frequency: np.ndarray | None
    worst_reduction_db: float | None
    worst_point: tuple | None
    worst_frequency: float | None
    nominal_reduction_db: float | None
    box: float
    band: tuple | None
    actuator: ProofMassActuator
    uncertainty: ActuatorUncertainty
    structure: object = None
    affine_residual: float = 0.0
    crossing_residual: float = math.nan
    timings: dict = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        """True when the exact margin is >= 1: the whole +-(k_e, c_e) box is stabilized."""
        return bool(self.margin_exact and self.margin >= 1.0)

    @property
    def erk_percent(self) -> np.ndarray:
        """Grid axis ``delta_k`` as stiffness error ErK in % of k_0n (Table 2's ErK)."""
        fk, _ = self.uncertainty.fractions_of(self.actuator)
        return 100.0 * fk * self.delta_k

    @property
    def erc_percent(self) -> np.ndarray:
        """Grid axis ``delta_c`` as damping error ErC in % of c_0n (Table 2's ErC)."""
        _, fc = self.uncertainty.fractions_of(self.actuator)
        return 100.0 * fc * self.delta_c

    @property
    def critical_percent(self) -> tuple:
        """``critical_point`` as (ErK %, ErC %)."""
        fk, fc = self.uncertainty.fractions_of(self.actuator)
        return (100.0 * fk * self.critical_point[0], 100.0 * fc * self.critical_point[1])

    @property
    def n_unstable(self) -> int:
        """Number of unstable grid points."""
        return int(np.count_nonzero(~self.stable))

    def summary(self) -> str:
        """One-line human-readable summary."""
        kind = "exact" if self.margin_exact else "grid upper bound"
        cert = "certified" if self.certified else "NOT certified"
        s = (f"alpha* = {self.margin:.6g} ({kind}; {cert} for the +-box), critical "
             f"{self.critical_frequency:.4g} Hz at "
             f"(dk, dc) = ({self.critical_point[0]:.4g}, {self.critical_point[1]:.4g}); "
             f"{self.n_unstable}/{self.stable.size} grid points unstable")
        if self.worst_reduction_db is not None:
            s += (f"; worst in-band reduction {self.worst_reduction_db:.4g} dB at "
                  f"({self.worst_point[0]:.4g}, {self.worst_point[1]:.4g})")
        return s

    def plot(self, ax=None, quantity=None):
        """Heat-map over (ErK %, ErC %) with the unstable region and the certified box.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw into; a new figure is created if omitted.
        quantity : {"reduction", "peak_ratio", "damping", "max_real_part"}, optional
            Colour map (``reduction_db``, ``peak_ratio_db``, ``min_damping``,
            ``max_real_part``). Default: ``"reduction"`` when an actual structure was
            given, else ``"damping"``.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib.pyplot as plt
        from matplotlib.patches import Patch, Rectangle

        if quantity is None:
            quantity = "reduction" if self.reduction_db is not None else "damping"
        if quantity == "reduction":
            if self.reduction_db is None:
                raise ParameterError(
                    "quantity = 'reduction' needs an actual structure; this report is for the "
                    "design model (allowed: 'damping', 'max_real_part')")
            Z, cmap = self.reduction_db, "viridis_r"
            clabel = "reduction at the open-loop peak [dB] (lower = better)"
        elif quantity == "peak_ratio":
            if self.peak_ratio_db is None:
                raise ParameterError(
                    "quantity = 'peak_ratio' needs an actual structure; this report is for the "
                    "design model (allowed: 'damping', 'max_real_part')")
            Z, cmap = self.peak_ratio_db, "viridis_r"
            clabel = "in-band peak ratio, controlled / uncontrolled [dB]"
        elif quantity == "damping":
            Z, cmap, clabel = self.min_damping, "magma", "minimum closed-loop damping ratio [-]"
        elif quantity == "max_real_part":
            Z, cmap, clabel = self.max_real_part, "coolwarm", "max Re(closed-loop pole) [rad/s]"
        else:
            raise ParameterError(
                f"quantity = {quantity!r}; allowed: 'reduction', 'peak_ratio', 'damping', "
                "'max_real_part'")
        fk, fc = self.uncertainty.fractions_of(self.actuator)
        xs, xlabel = ((self.erk_percent, "ErK: actuator stiffness error [%]") if fk > 0 else
                      (self.delta_k, "Delta_k (normalized; k_e = 0)"))
        ys, ylabel = ((self.erc_percent, "ErC: actuator damping error [%]") if fc > 0 else
                      (self.delta_c, "Delta_c (normalized; c_e = 0)"))
        sx = 100.0 * fk if fk > 0 else 1.0
        sy = 100.0 * fc if fc > 0 else 1.0
        if ax is None:
            fig, ax = plt.subplots(figsize=(6.4, 5.2), layout="constrained")
        else:
            fig = ax.figure
        Zm = np.ma.masked_invalid(np.where(self.stable, Z, np.nan) if quantity != "max_real_part"
                                  else Z)
        vals = Zm.compressed()
        vmin = vmax = None
        if vals.size and quantity in ("reduction", "peak_ratio"):
            # robust colour range: a few near-marginal points must not wash out the map
            vmin, vmax = np.percentile(vals, [1.0, 99.0])
            if vmax <= vmin:
                vmin, vmax = None, None
        mesh = ax.pcolormesh(xs, ys, Zm.T, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax)
        fig.colorbar(mesh, ax=ax, label=clabel, extend="neither" if vmin is None else "both")
        handles = []
        if not np.all(self.stable):
            ax.contourf(xs, ys, (~self.stable).T.astype(float), levels=[0.5, 1.5],
                        colors="0.6", hatches=["//"], alpha=0.85)
            handles.append(Patch(facecolor="0.6", hatch="//", label="unstable (grid)"))
        if self.margin_exact and math.isfinite(self.margin) and self.margin > 0:
            a = self.margin
            ax.add_patch(Rectangle((-a * sx, -a * sy), 2 * a * sx, 2 * a * sy, fill=False,
                                   ec="tab:green", lw=2.0))
            handles.append(Patch(fill=False, ec="tab:green", lw=2.0,
                                 label=f"certified box, alpha* = {a:.4g}"))
        ax.add_patch(Rectangle((-sx, -sy), 2 * sx, 2 * sy, fill=False, ec="k", ls="--", lw=1.2))
        handles.append(Patch(fill=False, ec="k", ls="--", label="uncertainty box (eq 10)"))
        if math.isfinite(self.critical_point[0]):
            px, py = self.critical_point[0] * sx, self.critical_point[1] * sy
            ax.plot([px], [py], marker="x", color="red", ms=10, mew=2, ls="none")
            handles.append(plt.Line2D([], [], marker="x", color="red", ls="none", mew=2,
                                      label=f"critical point ({self.critical_frequency:.3g} Hz)"))
        # show the certified box and the critical point too when they lie just outside the grid
        ext = self.box
        if self.margin_exact and math.isfinite(self.margin) and self.margin <= 3 * self.box:
            ext = max(ext, self.margin)
        xlo, xhi = min(xs[0], -ext * sx), max(xs[-1], ext * sx)
        ylo, yhi = min(ys[0], -ext * sy), max(ys[-1], ext * sy)
        pad_x = 0.04 * (xhi - xlo) if xhi > xlo else 1.0
        pad_y = 0.04 * (yhi - ylo) if yhi > ylo else 1.0
        ax.set_xlim(xlo - pad_x, xhi + pad_x)
        ax.set_ylim(ylo - pad_y, yhi + pad_y)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        model = "design model" if self.structure is None else "actual structure"
        ax.set_title(f"Robustness over the actuator box ({model})\n"
                     f"alpha* = {self.margin:.4g}" + ("" if self.margin_exact else " (grid bound)")
                     + (", certified" if self.certified else ", not certified"))
        ax.legend(handles=handles, loc="upper right", fontsize="small", framealpha=0.85)
        return fig


# ---------------------------------------------------------------------------------------------
def _controller_arrays(controller):
    """Validate a SISO continuous-time controller; return (Ak, Bk, Ck, Dk) float arrays."""
    from .design import Design

    if isinstance(controller, Design):
        controller = controller.controller
    if isinstance(controller, ct.TransferFunction):
        controller = ct.ss(controller)
    if not isinstance(controller, ct.StateSpace):
        raise TypeError(
            "controller must be a control.StateSpace, control.TransferFunction or Design, got "
            f"{type(controller).__name__}")
    if controller.ninputs != 1 or controller.noutputs != 1:
        raise ParameterError(
            f"controller has {controller.ninputs} input(s) and {controller.noutputs} output(s); "
            "allowed: exactly 1 input (the measured acceleration a_v or a_1) and 1 output "
            "(the control force u)")
    if not controller.isctime():
        raise ParameterError(f"controller must be continuous-time (dt = 0), got dt = "
                             f"{controller.dt!r}")
    nk = controller.nstates
    mats = tuple(np.asarray(M, dtype=float).reshape(s) for M, s in (
        (controller.A, (nk, nk)), (controller.B, (nk, 1)), (controller.C, (1, nk)),
        (controller.D, (1, 1))))
    for name, M in zip("ABCD", mats, strict=True):
        if not np.all(np.isfinite(M)):
            raise ParameterError(f"controller.{name} contains non-finite entries")
    return mats


def _grid_sizes(grid) -> tuple[int, int]:
    if isinstance(grid, (int, np.integer)):
        grid = (grid, grid)
    try:
        nk, nc = grid
    except (TypeError, ValueError):
        raise ParameterError(
            f"grid = {grid!r}; allowed: an int or a pair (n_k, n_c) of ints >= 2") from None
    out = []
    for name, n in (("grid[0] (points along Delta_k)", nk), ("grid[1] (points along Delta_c)", nc)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ParameterError(f"{name} = {n!r}; allowed: an int >= 2")
        if n < 2:
            raise ParameterError(
                f"{name} = {n!r}; allowed range: >= 2 (the grid always includes both edges "
                "and the corners of the box; an empty grid has nothing to check)")
        out.append(int(n))
    return out[0], out[1]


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


def robustness(
    controller,
    actuator: ProofMassActuator | None = None,
    uncertainty: ActuatorUncertainty | None = None,
    structure=None,
    grid=(41, 41),
    *,
    vs=None,
    box: float = 1.0,
    band=(50.0, 1000.0),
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
    structure : SDOFStructure or control.StateSpace, optional
        Actual structure (SISO force -> acceleration at the actuator point);
        ``None`` checks the design model, actuator + virtual structure
        (eqs 6-8) with u = K a_v.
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
    >>> rep = hc.robustness(K, act, unc, vs=hc.VirtualStructure.paper(), grid=5)
    >>> rep.certified, rep.stable.shape
    (True, (5, 5))
    """
    t_start = time.perf_counter()
    from .design import Design

    if isinstance(controller, Design) and controller.plant is not None:
        p = controller.plant
        actuator = p.actuator if actuator is None else actuator
        uncertainty = p.uncertainty if uncertainty is None else uncertainty
        vs = p.vs if vs is None else vs
    K = _controller_arrays(controller)
    if not isinstance(actuator, ProofMassActuator):
        raise TypeError(f"actuator must be a ProofMassActuator, got {type(actuator).__name__}")
    if not isinstance(uncertainty, ActuatorUncertainty):
        raise TypeError(
            f"uncertainty must be an ActuatorUncertainty, got {type(uncertainty).__name__}")
    nk, nc = _grid_sizes(grid)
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
        if not isinstance(structure, (SDOFStructure, ct.StateSpace)):
            raise TypeError("structure must be an SDOFStructure, a control.StateSpace or None, "
                            f"got {type(structure).__name__}")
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
    dks = np.linspace(-box, box, nk)
    dcs = np.linspace(-box, box, nc)
    DK, DC = np.meshgrid(dks, dcs, indexing="ij")
    fk, fc = DK.ravel(), DC.ravel()
    P = fk.size
    maxre = np.empty(P)
    zeta = np.empty(P)
    perf = {k: np.full(P, np.nan) for k in _PERF_KEYS} if ol is not None else None
    band_rad = None if band_hz is None else (2 * math.pi * band_hz[0], 2 * math.pi * band_hz[1])
    # the per-point fallback (unverified rank-one model) is slow: always offer a bar there
    show = progress if progress is not None else (P > _PROGRESS_MIN_POINTS or not exact)
    with _progress(P, bool(show), "robustness grid") as bar:
        if exact:
            for i in range(0, P, _CHUNK):
                sl = slice(i, min(i + _CHUNK, P))
                lam = np.linalg.eigvals(loop.matrices(fk[sl], fc[sl]))
                maxre[sl], zeta[sl] = _poles_stats(lam)
                if ol is not None:
                    vals = _perf_points(loop, ol, fk[sl], fc[sl], lam, band_rad)
                    for k in _PERF_KEYS:
                        perf[k][sl] = vals[k]
                bar.update(sl.stop - sl.start)
        else:
            for i in range(P):
                A, B, C, D = model(fk[i], fc[i])
                lam = np.linalg.eigvals(A)
                maxre[i], zeta[i] = _poles_stats(lam)
                if ol is not None and np.all(lam.real < 0):
                    vals = _perf_direct(model, model_ol, fk[i], fc[i], band_rad)
                    for k in _PERF_KEYS:
                        perf[k][i] = vals[k]
                bar.update(1)
    stable = maxre < 0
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
        nominal_db = _point_perf(loop, ol, 0.0, 0.0, band_rad, exact, model, model_ol)["db"]
        if margin < box or not np.all(stable):
            worst = math.inf
            if margin < box and math.isfinite(point[0]):
                worst_pt, worst_w = point, omega_c / (2 * math.pi)
            else:
                j = int(np.flatnonzero(~stable)[0])
                worst_pt, worst_w = (float(fk[j]), float(fc[j])), math.nan
        else:
            worst, worst_pt, worst_w = _worst_case(loop, ol, fk, fc, perf, box, band_rad,
                                                   exact and refine, model, model_ol)
    t_worst = time.perf_counter() - t0

    shape = (nk, nc)
    return RobustnessReport(
        margin=float(margin),
        critical_frequency=float(omega_c / (2 * math.pi)) if math.isfinite(omega_c) else math.nan,
        critical_point=(float(point[0]), float(point[1])),
        margin_exact=bool(exact),
        margin_method=method,
        nominal_stable=bool(loop.nominal_stable),
        delta_k=_readonly(dks),
        delta_c=_readonly(dcs),
        stable=_readonly(stable.reshape(shape)),
        max_real_part=_readonly(maxre.reshape(shape)),
        min_damping=_readonly(zeta.reshape(shape)),
        reduction_db=_grid_field(perf, "db", shape),
        peak_frequency=_grid_field(perf, "w_ol", shape, 0.5 / math.pi),
        peak_ratio_db=_grid_field(perf, "ratio", shape),
        closed_loop_peak_frequency=_grid_field(perf, "w_cl", shape, 0.5 / math.pi),
        worst_reduction_db=None if worst is None else float(worst),
        worst_point=worst_pt,
        worst_frequency=None if worst_w is None else float(worst_w),
        nominal_reduction_db=None if nominal_db is None else float(nominal_db),
        box=float(box),
        band=band_hz,
        actuator=actuator,
        uncertainty=uncertainty,
        structure=structure,
        affine_residual=float(max(loop.residual, ol.residual if ol is not None else 0.0)),
        crossing_residual=float(resid),
        timings={"margin": t_margin, "grid": t_grid, "worst_case": t_worst,
                 "total": time.perf_counter() - t_start},
    )


def _grid_field(perf, key, shape, factor=1.0):
    if perf is None:
        return None
    return _readonly(perf[key].reshape(shape) * factor)


def _band(band):
    return v.band_hz(band)


#: db: Table 2 reduction at the open-loop peak; w_ol: that peak (rad/s); ratio: in-band
#: peak ratio; w_cl: closed-loop peak (rad/s)
_PERF_KEYS = ("db", "w_ol", "ratio", "w_cl")


def _perf_points(loop: AffineLoop, ol: AffineLoop, dk, dc, lam, band_rad):
    """Performance figures for points whose closed-loop poles are ``lam`` (vectorized)."""
    lam_ol = np.linalg.eigvals(ol.matrices(dk, dc))
    # the open-loop peak frequency is where the Table 2 metric is read: locate it tightly
    po, wo = band_peaks(ol, dk, dc, lam_ol, band_rad, n_golden=36)
    at = np.abs(loop.response(dk, dc, loop.tf_direct(1j * wo)))
    pc, wc = band_peaks(loop, dk, dc, lam, band_rad)
    stable = np.all(lam.real < 0, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        db = 20.0 * np.log10(at / po)
        ratio = 20.0 * np.log10(pc / po)
    nan = np.nan
    return {"db": np.where(stable, db, nan), "w_ol": wo,
            "ratio": np.where(stable, ratio, nan), "w_cl": np.where(stable, wc, nan)}


def _perf_direct(model, model_ol, dk, dc, band_rad):
    """Same figures for one point from the directly built models (reference / fallback)."""
    A, B, C, D = model(dk, dc)
    Ao, Bo, Co, Do = model_ol(dk, dc)
    po, wo = band_peak_direct(Ao, Bo, Co, Do, band_rad, n=1000)
    x = np.linalg.solve(1j * wo * np.eye(A.shape[0]) - A, B.astype(complex))
    at = abs(C @ x + D)
    pc, wc = band_peak_direct(A, B, C, D, band_rad, n=1000)
    return {"db": 20 * math.log10(at / po), "w_ol": wo, "ratio": 20 * math.log10(pc / po),
            "w_cl": wc}


def _point_perf(loop, ol, dk, dc, band_rad, exact, model, model_ol):
    if not exact:
        A = model(dk, dc)[0]
        if not np.all(np.linalg.eigvals(A).real < 0):
            return dict.fromkeys(_PERF_KEYS, math.nan)
        return _perf_direct(model, model_ol, dk, dc, band_rad)
    dk_a = np.array([float(dk)])
    dc_a = np.array([float(dc)])
    lam = np.linalg.eigvals(loop.matrices(dk_a, dc_a))
    vals = _perf_points(loop, ol, dk_a, dc_a, lam, band_rad)
    return {k: float(x[0]) for k, x in vals.items()}


def _worst_case(loop, ol, fk, fc, perf, box, band_rad, refine, model, model_ol):
    """Largest Table 2 reduction (dB) over the box: grid maximum, then local refinement."""
    from scipy import optimize

    red = perf["db"]
    finite = np.isfinite(red)
    if not np.any(finite):
        return math.nan, (math.nan, math.nan), math.nan
    order = np.argsort(np.where(finite, -red, np.inf))
    j = int(order[0])
    best = (float(red[j]), (float(fk[j]), float(fc[j])), float(perf["w_ol"][j]) / (2 * math.pi))
    if not refine:
        return best

    def f(x):
        r = _point_perf(loop, ol, x[0], x[1], band_rad, True, model, model_ol)["db"]
        return -r if math.isfinite(r) else 1e6

    h = 2 * box / max(2, int(math.sqrt(fk.size)))
    for j in order[:3]:
        if not finite[j]:
            break
        x0 = np.array([fk[j], fc[j]])
        res = optimize.minimize(f, x0, method="L-BFGS-B", bounds=[(-box, box)] * 2,
                                options={"maxiter": 30, "eps": 1e-4 * h})
        if np.isfinite(res.fun) and -res.fun > best[0]:
            vals = _point_perf(loop, ol, res.x[0], res.x[1], band_rad, True, model, model_ol)
            if vals["db"] > best[0]:
                best = (float(vals["db"]), (float(res.x[0]), float(res.x[1])),
                        vals["w_ol"] / (2 * math.pi))
    return best
