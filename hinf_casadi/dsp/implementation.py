"""From a design to a DSP: :func:`implement`, :class:`Implementation`, :func:`sweep_fs`.

See :mod:`hinf_casadi.dsp` for the loop that is certified and the decisions
it takes (filter position, delay, fast modes).
"""

from __future__ import annotations

import math
import time
import warnings as _warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .. import _validate as v
from .._result import Result
from .._version import __version__
from ..design import Design
from ..exceptions import HinfCasadiWarning, ParameterError, warn
from ..lft import as_controller, controller_matrices, is_stable, lft_matrices
from ..models import CONTROL_BAND_HZ, ProofMassActuator, VirtualStructure, actual_system
from ..robust.sampled import sampled_passivity
from ..sampling import FILTER_POSITIONS, Butterworth, Sampled
from ..structures import SDOFStructure, as_structure, describe_structure
from ..uncertainty import ActuatorUncertainty
from . import certificate as cert
from . import discretize as dz
from ._freq import evaluate, evaluate_siso
from .export import write_c_header, write_json
from .loop import DISCRETE_TOL, analog_loop, nominal_frequency_data, sampled_loop
from .simulate import simulate_points

__all__ = ["Implementation", "QuantizationReport", "BoxSimulation", "FsSweep", "implement",
           "sweep_fs", "BOX_POINTS_3X3", "FILTER_POSITIONS"]

#: the nine box points of the time-simulation cross-check, {-1, 0, 1}^2
BOX_POINTS_3X3 = tuple((dk, dc) for dk in (-1.0, 0.0, 1.0) for dc in (-1.0, 0.0, 1.0))
#: the default filter: 4th-order Butterworth at fs/4
DEFAULT_ANTIALIAS = Butterworth(order=4, cutoff_fraction=0.25)
_DEFAULT = object()


@dataclass(frozen=True, eq=False)
class QuantizationReport:
    """The controller with its coefficients rounded as a DSP stores them, and its loop.

    Attributes
    ----------
    format : str
        ``"float32"``, ``"q15"`` or ``"q31"`` (see :func:`hinf_casadi.dsp.quantize_sos`).
    sos : numpy.ndarray
        The quantized cascade in scipy's layout (the stored numbers, as float64;
        for Q formats the output gain is folded back into the first section).
    shift : int or None
        Q formats: the common post-shift (coefficients in Q(bits - shift)).
    frac_bits : int or None
        Q formats: fractional bits of the stored coefficients.
    gain : float
        Q formats: the output gain kept outside the normalized sections; 1 for float32.
    max_coefficient_error : float
        Largest absolute change of a (normalized) coefficient.
    frf_error : float
        max |H_q - H| / |H| over 0 < f <= fs/2 against the float64 cascade.
    controller_stable : bool
        Every pole of the quantized cascade strictly inside the unit circle.
    controller_pole_radius : float
        Largest pole modulus of the quantized cascade.
    margin : float
        alpha* of the sampled loop with the quantized controller (same method).
    nominal_stable : bool
        The sampled loop with the nominal actuator is stable.
    reduction_db : float
        Sampled-loop reduction at the open-loop peak (nan when unstable).
    certified : bool
        ``margin >= 1``.
    lost_stability : bool
        Quantization made a stable controller unstable, or a certified loop
        uncertified, or a stable nominal loop unstable.
    note : str
        One line.
    """

    format: str
    sos: np.ndarray
    shift: int | None
    frac_bits: int | None
    gain: float
    max_coefficient_error: float
    frf_error: float
    controller_stable: bool
    controller_pole_radius: float
    margin: float
    nominal_stable: bool
    reduction_db: float
    certified: bool
    lost_stability: bool
    note: str


@dataclass(frozen=True, eq=False)
class BoxSimulation:
    """Time simulation of the sampled loop at box points against the certificate.

    Attributes
    ----------
    points : numpy.ndarray
        (P, 2) normalized actuator errors (Delta_k, Delta_c).
    spectral_radius : numpy.ndarray
        Closed-loop spectral radius at each point (the certificate's eigenvalues).
    certificate_stable : numpy.ndarray of bool
        The certificate's verdict: spectral radius < 1 - DISCRETE_TOL.
    growth_per_s : numpy.ndarray
        Growth rate of the simulated state envelope (1/s; negative = decaying).
    log_change : numpy.ndarray
        Change of log(envelope) over the fitted second half of the run.
    verdict : numpy.ndarray of str
        ``"decaying"``, ``"growing"`` or ``"undecided"`` (|log_change| <= 0.5).
    agree : numpy.ndarray of bool
        The simulation's verdict matches the certificate (undecided: False).
    n_samples : int
        Simulated samples.
    substeps : int
        Runge-Kutta substeps per sample.
    stride : int
        Samples per recorded step (1: every sample stepped and recorded; B > 1: the
        exact B-sample map, for runs longer than 50000 samples).
    seed : int
        Seed of the random initial state.
    """

    points: np.ndarray
    spectral_radius: np.ndarray
    certificate_stable: np.ndarray
    growth_per_s: np.ndarray
    log_change: np.ndarray
    verdict: np.ndarray
    agree: np.ndarray
    n_samples: int
    substeps: int
    seed: int
    stride: int = 1

    @property
    def n_disagree(self) -> int:
        """Points where the simulation contradicts the certificate."""
        contra = ((self.verdict == "growing") & self.certificate_stable) | (
            (self.verdict == "decaying") & ~self.certificate_stable)
        return int(np.sum(contra))

    @property
    def n_undecided(self) -> int:
        """Points whose run was too short to see growth or decay."""
        return int(np.sum(self.verdict == "undecided"))

    def summary(self) -> str:
        """One line: agreement count and the run length."""
        st = f", recorded every {self.stride}" if self.stride > 1 else ""
        return (f"time simulation at {len(self.points)} box points ({self.n_samples} samples"
                f"{st}, {self.substeps} RK4 substeps/sample): {int(np.sum(self.agree))} agree, "
                f"{self.n_disagree} disagree, {self.n_undecided} undecided")


@dataclass(frozen=True, eq=False)
class Implementation(Result):
    """A controller ready for a DSP at ``fs``, with its sampled-loop certificate.

    Units: fs and every ``*_hz`` in Hz, delays in samples, the controller's
    input in m/s^2 (y), output in N (u), u = +K y (positive feedback, Fig. 4(b)).

    Attributes
    ----------
    controller : control.StateSpace
        The discrete controller, ``dt = 1/fs``.
    sos : numpy.ndarray
        Its second-order sections, (n_sections, 6), scipy.signal layout
        ``[b0, b1, b2, 1, a1, a2]`` (gain in the first section; use with
        :func:`scipy.signal.sosfilt`).
    fs : float
        Sample rate (Hz).
    method : str
        ``"tustin"``, ``"zoh"`` or ``"foh"``.
    prewarp_hz : float or None
        Tustin prewarping frequency (Hz).
    delay_samples : int
        Samples between the ADC sample and the DAC update that uses it.
    antialias : Butterworth or None
        The analog low-pass (cutoff in Hz), or None.
    filter_position : str
        ``"input"`` (before the ADC) or ``"output"`` (after the DAC, the paper's).
    structure : None, SDOFStructure or control.StateSpace
        What the certificate closes the loop around (None: the design model).
    actuator : ProofMassActuator
        Nominal actuator.
    uncertainty : ActuatorUncertainty
        The box of eq (10).
    vs : VirtualStructure or None
        Virtual structure of the design model.
    continuous_controller : control.StateSpace
        The continuous controller that was discretized (after ``fast_modes``).
    original_controller : control.StateSpace
        The controller as given.
    fast_modes : str
        What was done with poles at or above fs/2: ``"residualize"`` (replaced by
        their DC gain), ``"truncate"`` (removed) or ``"keep"`` (mapped, folded).
    fast_poles : numpy.ndarray
        Those poles (rad/s), empty when there were none.
    margin : float
        alpha* of the sampled loop (see ``margin_method``); 0 when the nominal
        sampled loop is unstable, inf when nothing up to ||Delta|| = 4 is.
    margin_method : str
        How ``margin`` was computed.
    critical_point : tuple of float
        (Delta_k, Delta_c) where the spectral radius reaches 1.
    critical_frequency_hz : float
        Frequency of the critical discrete pole, in [0, fs/2].
    nominal_stable : bool
        The sampled loop with the nominal actuator is stable.
    nominal_spectral_radius : float
        Its spectral radius.
    margin_grid_lowered : bool
        The box-grid cross-check found an unstable point inside the ray margin
        and lowered alpha* to it.
    margin_continuous : float
        Exact alpha* of the original controller in continuous time (no DSP).
    margin_fast_modes : float
        The same for ``continuous_controller`` (the effect of ``fast_modes``).
    margin_estimate : float
        Continuous-time estimate: ZOH as half a sample, computation delay as
        e^{-s d T}, the filter exact, exact zero exclusion.
    estimate_frequency_hz : float
        Critical frequency of the estimate.
    reduction_structure : SDOFStructure or control.StateSpace
        Where the reduction is evaluated.
    band : tuple of float
        Band of the open-loop peak (Hz).
    peak_frequency_hz : float
        The open-loop peak.
    reduction_db : float
        Sampled loop: 20 log10 |T(j w_pk) / T_ol(j w_pk)| (fundamental), nominal actuator.
    reduction_continuous_db : float
        The same with the original continuous controller.
    reduction_fast_modes_db : float
        The same with ``continuous_controller`` (continuous time).
    peak_to_peak_db : float
        Sampled loop: in-band closed-loop maximum over open-loop maximum (band
        below fs/2).
    peak_to_peak_continuous_db : float
        The same, continuous time, original controller.
    sos_error : float
        max |H_sos - K_d| / |K_d| over 0 < f <= fs/2.
    quantization : dict
        Format name -> :class:`QuantizationReport` (always ``"float32"``).
    simulation : BoxSimulation or None
        The time-simulation cross-check at the nine box points.
    passivity_report : SampledPassivityReport or None
        The certificate of the implemented driving-point impedance
        (:attr:`passivity`); None only inside :func:`sweep_fs`.
    provenance : str
        Where the controller came from (design summary, package version).
    warnings : tuple of str
        What does not survive implementation; each was issued as a
        HinfCasadiWarning.
    timings : dict
        Seconds per stage.
    """

    controller: ct.StateSpace
    sos: np.ndarray
    fs: float
    method: str
    prewarp_hz: float | None
    delay_samples: int
    antialias: Butterworth | None
    filter_position: str
    structure: object
    actuator: ProofMassActuator
    uncertainty: ActuatorUncertainty
    vs: VirtualStructure | None
    continuous_controller: ct.StateSpace
    original_controller: ct.StateSpace
    fast_modes: str
    fast_poles: np.ndarray
    margin: float
    margin_method: str
    critical_point: tuple
    critical_frequency_hz: float
    nominal_stable: bool
    nominal_spectral_radius: float
    margin_grid_lowered: bool
    margin_continuous: float
    margin_fast_modes: float
    margin_estimate: float
    estimate_frequency_hz: float
    reduction_structure: object
    band: tuple
    peak_frequency_hz: float
    reduction_db: float
    reduction_continuous_db: float
    reduction_fast_modes_db: float
    peak_to_peak_db: float
    peak_to_peak_continuous_db: float
    sos_error: float
    quantization: dict = field(default_factory=dict)
    simulation: BoxSimulation | None = None
    passivity_report: object = None
    provenance: str = ""
    warnings: tuple = ()
    timings: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ derived figures
    @property
    def dt(self) -> float:
        """Sample period 1/fs in s."""
        return 1.0 / self.fs

    @property
    def certified(self) -> bool:
        """The main verdict holds over the whole actuator box.

        With a structure: alpha* >= 1 on its sampled loop (by the ray search) with a
        stable nominal loop. Without one (a model-free design): beta*_s >= 1, i.e. the
        implemented impedance's deficit stays at or below the assumed floor
        (:attr:`passivity`).
        """
        if self.structure is None:
            return bool(self.passivity_report is not None and self.passivity_report.certified)
        return bool(self.nominal_stable and self.margin >= 1.0)

    @property
    def passivity(self):
        """The certificate of the implemented driving-point impedance on this chain.

        A :class:`~hinf_casadi.robust.SampledPassivityReport`: the deficit curve d(f)
        (the damping a structure must have of its own for the loop to be stable),
        beta*_s against the assumed floor, ``check(structure)`` and ``verdict()``.
        It needs no structure model: it is the verdict of a model-free design.
        """
        if self.passivity_report is None:
            raise ParameterError("this Implementation was made without the sampled-passivity "
                                 "certificate (inside sweep_fs); allowed: one from implement()")
        return self.passivity_report

    @property
    def dsp(self) -> Sampled:
        """The chain as a :class:`~hinf_casadi.Sampled` (rate, delay, filter, method)."""
        return Sampled(self.fs, delay_samples=self.delay_samples, antialias=self.antialias,
                       filter_position=self.filter_position, method=self.method,
                       prewarp_hz=self.prewarp_hz, fast_modes=self.fast_modes)

    def verdict(self) -> str:
        """The main verdict in one sentence.

        Without a structure, the implemented impedance's verdict
        (:meth:`SampledPassivityReport.verdict`); with one, alpha* of its sampled loop
        and whether its own damping meets the deficit curve.

        Returns
        -------
        str
        """
        if self.structure is None:
            return self.passivity.verdict() if self.passivity_report is not None else \
                "no sampled-passivity certificate"
        text = (f"on the {self.model}: alpha* = {_fmt_margin(self.margin)} on the sampled loop"
                f" ({'certified' if self.certified else 'NOT certified'} over the box)")
        if self.passivity_report is not None:
            chk = self.passivity_report.check(self.structure)
            text += {"meets": "; its own damping meets the deficit curve d(f) (the model-free "
                              "certificate covers it too)",
                     "fails": "; its own damping is below the deficit curve d(f) (the "
                              "model-free certificate does not cover it)",
                     }.get(chk.status, "; its own damping against the deficit curve d(f): "
                                       "inconclusive")
        return text

    @property
    def margin_loss(self) -> float:
        """alpha* in continuous time minus alpha* of the sampled loop."""
        return self.margin_continuous - self.margin

    @property
    def estimate_error(self) -> float:
        """Continuous-time estimate minus the sampled-loop alpha*."""
        return self.margin_estimate - self.margin

    @property
    def reduction_loss_db(self) -> float:
        """Sampled minus continuous reduction at the open-loop peak, dB (> 0: less reduction)."""
        return self.reduction_db - self.reduction_continuous_db

    @property
    def model(self) -> str:
        """What the certificate's loop is closed around."""
        return describe_structure(self.structure)

    @property
    def n_sections(self) -> int:
        """Number of biquad sections."""
        return int(self.sos.shape[0])

    def summary(self) -> str:
        """A few lines: the loop, alpha* (sampled, estimate, continuous), reduction, checks.

        Returns
        -------
        str
        """
        where = "before the ADC" if self.filter_position == "input" else "after the DAC"
        filt = ("no analog filter" if self.antialias is None
                else f"{self.antialias.describe()} ({where})")
        pw = f", prewarped at {self.prewarp_hz:g} Hz" if self.prewarp_hz else ""
        lines = [
            f"fs = {self.fs:g} Hz, {self.method}{pw}, delay {self.delay_samples} sample(s), "
            f"{filt}; controller order {self.controller.nstates} in {self.n_sections} "
            f"biquad(s) (SOS error {self.sos_error:.2g})",
            *([f"verdict: {self.verdict()}"] if self.passivity_report is not None else []),
            *([f"  {self.passivity_report.summary()}"] if self.passivity_report is not None
              else []),
            ("  for information, not the loop that runs: " if self.structure is None else "")
            + f"alpha* (sampled loop, {self.model}) = {_fmt_margin(self.margin)}"
            + (f" at {self.critical_frequency_hz:.4g} Hz, (dk, dc) = "
               f"({self.critical_point[0]:.4g}, {self.critical_point[1]:.4g})"
               if math.isfinite(self.margin) and self.margin > 0 else "")
            + ("" if self.nominal_stable else " (nominal sampled loop UNSTABLE, spectral "
               f"radius {self.nominal_spectral_radius:.6g})")
            + (f"; {'certified' if self.certified else 'NOT certified'} (ray search)"
               if self.structure is not None else " (ray search)"),
            f"  continuous time: alpha* = {_fmt_margin(self.margin_continuous)} (exact, no "
            f"DSP; loss {self.margin_loss:+.4g}); estimate with delays "
            f"{_fmt_margin(self.margin_estimate)} ({self.estimate_error:+.4g} vs sampled)",
            f"  reduction at {self.peak_frequency_hz:.1f} Hz "
            f"({describe_structure(self.reduction_structure)}, nominal actuator): "
            f"{_fmt_db(self.reduction_db)} sampled vs "
            f"{_fmt_db(self.reduction_continuous_db)} continuous (loss "
            f"{self.reduction_loss_db:+.2f} dB)",
        ]
        if self.fast_poles.size:
            lines.append(f"  {self.fast_poles.size} controller pole(s) at or above fs/2: "
                         f"{self.fast_modes}")
        for q in self.quantization.values():
            lines.append(f"  {q.note}")
        if self.simulation is not None:
            lines.append("  " + self.simulation.summary())
        return "\n".join(lines)

    # ------------------------------------------------------------------ export
    def to_c_header(self, path, *, name: str = "hc_controller", overwrite: bool = False,
                    force: bool = False) -> str:
        """Write a C header: DF2T biquad cascade with double and float coefficients.

        Parameters
        ----------
        path : str or os.PathLike
            Target file (its folder must exist). Written atomically.
        name : str
            Prefix of every C identifier (a valid C identifier).
        overwrite : bool
            Replace an existing file.
        force : bool
            Write even when the float32 coefficients lose stability or, with a
            structure, its nominal sampled loop is unstable (the header then carries a
            warning comment); otherwise those raise. A model-free implementation
            (``structure=None``) is never refused for its design model's loop: the
            header carries the sampled-passivity verdict, the assumed floor and the
            chain. A loop that is stable but not certified
            (alpha* < 1) is written, marked NOT CERTIFIED.

        Returns
        -------
        str
            Absolute path of the C header.

        Raises
        ------
        CertificateError
            The float32 realization loses stability, or the nominal sampled loop is
            unstable, and ``force`` is False.
        """
        return write_c_header(self, path, name=name, overwrite=overwrite, force=force)

    def to_json(self, path, *, overwrite: bool = False) -> str:
        """Write the implementation as strict JSON (coefficients, loop, certificate), atomically.

        Parameters
        ----------
        path : str or os.PathLike
            Target file.
        overwrite : bool
            Replace an existing file.

        Returns
        -------
        str
            Absolute path of the JSON file.
        """
        return write_json(self, path, overwrite=overwrite)

    def step_response(self, n: int = 200, *, dtype=np.float64) -> np.ndarray:
        """Output of the SOS cascade (DF2T) for a unit step input, ``n`` samples.

        Parameters
        ----------
        n : int
            Number of samples.
        dtype : numpy dtype
            ``np.float64`` (coefficients and arithmetic in double) or
            ``np.float32`` (as the C header's float filter).

        Returns
        -------
        numpy.ndarray
        """
        n = v.integer("n", n, 1, None)
        dt = np.dtype(dtype)
        sos = self.sos.astype(dt)
        state = np.zeros((sos.shape[0], 2), dtype=dt)
        out = np.empty(n, dtype=dt)
        one = dt.type(1.0)
        for k in range(n):
            x = one
            for i in range(sos.shape[0]):
                b0, b1, b2, _, a1, a2 = sos[i]
                y = b0 * x + state[i, 0]
                state[i, 0] = b1 * x - a1 * y + state[i, 1]
                state[i, 1] = b2 * x - a2 * y
                x = y
            out[k] = x
        return out


def _fmt_margin(x: float) -> str:
    if math.isinf(x):
        return "> 4 (no crossing up to ||Delta|| = 4)"
    return f"{x:.6g}"


def _fmt_db(x: float) -> str:
    return "unstable" if not math.isfinite(x) else f"{x:.2f} dB"


# --------------------------------------------------------------------------- helpers


def _resolve_inputs(design_or_controller, actuator, uncertainty, vs, structure):
    provenance = ""
    if isinstance(design_or_controller, Design):
        d = design_or_controller
        p = d.plant
        actuator = p.actuator if actuator is None else actuator
        uncertainty = p.uncertainty if uncertainty is None else uncertainty
        vs = p.vs if vs is None else vs
        provenance = (f"hinf_casadi {__version__}: {d.summary()}; plant {p.name!r} "
                      f"({p.nstates} states, Q = {p.Q}, R = {p.R})")
    K = as_controller(design_or_controller, ninputs=1, noutputs=1, name="controller")
    if not provenance:
        provenance = (f"hinf_casadi {__version__}: controller given directly "
                      f"({K.nstates} states)")
    if not isinstance(actuator, ProofMassActuator):
        raise ParameterError(
            f"actuator = {actuator!r}; allowed: a ProofMassActuator (pass actuator=..., or a "
            "Design whose plant carries it)")
    if not isinstance(uncertainty, ActuatorUncertainty):
        raise ParameterError(
            f"uncertainty = {uncertainty!r}; allowed: an ActuatorUncertainty (the box of eq "
            "10; pass uncertainty=ActuatorUncertainty.fraction(actuator, 0.5, 0.5) for "
            "+-50 %)")
    uncertainty.validate_for(actuator)
    if structure is None:
        if not isinstance(vs, VirtualStructure):
            raise ParameterError(
                "vs = None; the design model (structure=None) needs the VirtualStructure "
                "(pass vs=..., or a Design whose plant carries it)")
    else:
        actual_system(structure, actuator)  # validates SISO, continuous time
    return K, actuator, uncertainty, vs, provenance


def _with_model(structure, name):
    if structure is not None and not structure.has_model:
        raise ParameterError(
            f"{name} is {structure.describe()}: the sampled loop's exact poles need a state "
            "space; for measured data use the implemented impedance's certificate, "
            "Implementation.passivity.check(structure)")
    return structure


def _check_options(fs, method, prewarp_hz, delay_samples, antialias, filter_position,
                   fast_modes, quantize, band):
    fs = v.positive("fs", fs, "Hz")
    if method not in dz.METHODS:
        raise ParameterError(f"method = {method!r}; allowed: "
                             + ", ".join(repr(m) for m in dz.METHODS))
    if prewarp_hz is not None:
        if method != "tustin":
            raise ParameterError(f"prewarp_hz = {prewarp_hz!r} Hz with method = {method!r}; "
                                 "allowed: prewarp_hz only with method='tustin'")
        prewarp_hz = v.in_range("prewarp_hz (Hz)", prewarp_hz, 0.0, fs / 2, lo_open=True,
                                hi_open=True)
    delay = v.integer("delay_samples", delay_samples, 0, 10000)
    if antialias is not None:
        if not isinstance(antialias, Butterworth):
            raise ParameterError(f"antialias is a {type(antialias).__name__}; allowed: a "
                                 "Butterworth or None")
        antialias = antialias.resolve(fs)
    if filter_position not in FILTER_POSITIONS:
        raise ParameterError(f"filter_position = {filter_position!r}; allowed: 'input' "
                             "(before the ADC) or 'output' (after the DAC)")
    if fast_modes not in dz.FAST_MODE_POLICIES:
        raise ParameterError(f"fast_modes = {fast_modes!r}; allowed: "
                             + ", ".join(repr(p) for p in dz.FAST_MODE_POLICIES))
    if quantize is None:
        fmts = []
    elif isinstance(quantize, str):
        fmts = [quantize]
    else:
        fmts = list(quantize)
    for q in fmts:
        if q not in ("q15", "q31", "float32"):
            raise ParameterError(f"quantize = {q!r}; allowed: None, 'q15', 'q31' or a "
                                 "sequence of them (float32 is always reported)")
    fmts = ["float32"] + [q for q in ("q15", "q31") if q in fmts]
    band = v.band_hz(band)
    return fs, prewarp_hz, delay, antialias, fmts, band


def _open_loop_peak(structure, actuator, band, npts=4000):
    """The highest open-loop resonance in band: (f Hz, |T_ol|), as peak_reduction finds it.

    The same rule as :func:`hinf_casadi.analysis.peak_reduction`: local maxima of
    |T_ol| on a 4000-point log grid over the band (an edge counts only as the band's
    maximum), each polished by bounded Brent maximization between its neighbours.
    """
    from scipy.optimize import minimize_scalar

    G = actual_system(structure, actuator)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    B, D = B[:, :1], D[:, :1]

    def gain(f):
        return np.abs(evaluate_siso(A, B, C, D, 2j * math.pi * np.atleast_1d(f)))

    f = np.geomspace(band[0], band[1], npts)
    g = gain(f)
    idx = [i for i in range(1, npts - 1) if g[i] >= g[i - 1] and g[i] > g[i + 1]]
    top = int(np.argmax(g))
    if top not in idx:
        idx.append(top)
    best = (math.nan, -math.inf)
    for i in idx:
        lo, hi = f[max(i - 1, 0)], f[min(i + 1, npts - 1)]
        cand = (float(f[i]), float(g[i]))
        if hi > lo:
            r = minimize_scalar(lambda x: -gain(x)[0], bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-9 * hi})
            if -r.fun > g[i]:
                cand = (float(r.x), float(-r.fun))
        if cand[1] > best[1]:
            best = cand
    return best


def _continuous_reduction(structure, actuator, K, f_pk: float, f_grid) -> tuple:
    """(reduction dB at f_pk, peak-to-peak dB on f_grid, stable) of u = K a_1, continuous."""
    G = actual_system(structure, actuator)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    Ak, Bk, Ck, Dk = controller_matrices(K)
    Acl, _, _, _ = lft_matrices((A, B[:, :1], B[:, 1:], C, C, D[:, :1], D[:, 1:], D[:, :1],
                                 D[:, 1:]), (Ak, Bk, Ck, Dk))
    stable = bool(is_stable(np.linalg.eigvals(Acl)))
    if not stable:
        return math.nan, math.nan, False
    f = np.concatenate([[f_pk], f_grid])
    s = 2j * math.pi * f
    P = evaluate(A, B, C, D, s)[:, 0, :]
    Kj = evaluate(Ak, Bk, Ck, Dk, s)[:, 0, 0]
    Tcl = P[:, 0] / (1.0 - Kj * P[:, 1])
    red = 20 * math.log10(abs(Tcl[0]) / abs(P[0, 0]))
    p2p = 20 * math.log10(np.max(np.abs(Tcl[1:])) / np.max(np.abs(P[1:, 0])))
    return red, p2p, True


def _sampled_reduction(structure, actuator, vs, filt, Kd, delay, f_pk, f_grid, stable):
    if not stable:
        return math.nan, math.nan
    f = np.concatenate([[f_pk], f_grid])
    r = nominal_frequency_data(structure, actuator, vs, filt, Kd, delay, f)
    red = 20 * math.log10(abs(r["closed"][0]) / abs(r["open"][0]))
    p2p = 20 * math.log10(np.max(np.abs(r["closed"][1:])) / np.max(np.abs(r["open"][1:])))
    return red, p2p


def _band_grid(band, fs, n=600):
    hi = min(band[1], 0.499 * fs)
    lo = min(band[0], hi / 2)
    return np.geomspace(lo, hi, n)


def _pole_radius(sos: np.ndarray) -> float:
    r = 0.0
    for row in sos:
        roots = np.roots(row[3:]) if np.any(row[4:] != 0) else np.zeros(0)
        if roots.size:
            r = max(r, float(np.max(np.abs(roots))))
    return r


# --------------------------------------------------------------------------- implement


#: implement()'s chain arguments and their defaults (a design's chain replaces the defaults)
_CHAIN_DEFAULTS = {"method": "tustin", "prewarp_hz": None, "delay_samples": 1,
                   "antialias": DEFAULT_ANTIALIAS, "filter_position": "input",
                   "fast_modes": "residualize"}


def _chain_arguments(design_or_controller, fs, given: dict) -> tuple:
    """(fs, chain arguments, notes): the design's chain (``Design.dsp``) where an argument
    is not given, the given ones overriding it (each override noted), the defaults where
    there is no chain."""
    chain = getattr(design_or_controller, "dsp", None)
    notes = []
    if chain is None:
        if fs is None:
            raise ParameterError("fs = None; allowed: a sample rate in Hz (> 0), or a Design "
                                 "made for a chain (synthesize(..., dsp=hc.Sampled(...)))")
        return fs, {k: (_CHAIN_DEFAULTS[k] if v is _DEFAULT else v) for k, v in given.items()},\
            notes
    stored = {"method": chain.method, "prewarp_hz": chain.prewarp_hz,
              "delay_samples": chain.delay_samples, "antialias": chain.antialias,
              "filter_position": chain.filter_position, "fast_modes": chain.fast_modes}
    out = {}
    if fs is not None and float(fs) != chain.fs:
        notes.append(f"fs = {fs!r} Hz overrides the design's chain (fs = {chain.fs:g} Hz): "
                     "the design's rows were evaluated on its own chain")
    fs = chain.fs if fs is None else fs
    for k, val in given.items():
        if val is _DEFAULT:
            out[k] = stored[k]
        else:
            out[k] = val
            same = val.resolve(fs) == stored[k] if isinstance(val, Butterworth) and \
                stored[k] is not None else val == stored[k]
            if not same:
                notes.append(f"{k} = {val!r} overrides the design's chain ({k} = "
                             f"{stored[k]!r}): the design's rows were evaluated on its own "
                             "chain")
    if chain.sensor is not None:
        notes.append(f"the design's chain has a sensor filter ({chain.sensor.describe()}), "
                     "which the sampled loop of implement() does not model")
    return fs, out, notes


def _floor_of(design, value, above_hz, below) -> tuple:
    """(N s/m, above Hz, below N s/m): the arguments, else the design's Passivity floor
    (and its rows' tolerance below above_hz), else (0, None, 0)."""
    from ..synthesis.implemented import FLOOR_TOL_NS_PER_M

    stored = getattr(design, "structure_damping", None)
    rows = stored is not None or getattr(design, "dsp", None) is not None
    if below is None:
        below = FLOOR_TOL_NS_PER_M if rows and value is None else 0.0
    if value is not None:
        return value, above_hz, below
    if stored is not None:
        return stored[0], stored[1] if above_hz is None else above_hz, below
    if rows:        # a chain design with no structure damping: its rows' tolerance everywhere
        return below, None, 0.0
    return 0.0, above_hz, below


def implement(design_or_controller, fs=None, *, method=_DEFAULT, prewarp_hz=_DEFAULT,
              delay_samples=_DEFAULT, antialias=_DEFAULT, filter_position=_DEFAULT,
              structure=None, actuator=None, uncertainty=None, vs=None,
              fast_modes=_DEFAULT, quantize=None, band=CONTROL_BAND_HZ,
              reduction_structure=None, simulate: bool = True, n_rays: int = cert.N_RAYS,
              seed: int = 0, structure_damping_ns_per_m: float | None = None,
              floor_above_hz: float | None = None,
              floor_below_ns_per_m: float | None = None) -> Implementation:
    """Discretize a controller for a DSP at ``fs`` and certify it as implemented.

    Without a structure (a model-free design) the verdict is the certificate of the
    implemented driving-point impedance (:attr:`Implementation.passivity`, see
    :mod:`hinf_casadi.robust.sampled`): "stable on every passive structure whose
    driving-point damping is at least d(f)". With a structure, alpha* of its exact
    sampled loop over the actuator box.

    Parameters
    ----------
    design_or_controller : Design, control.StateSpace or control.TransferFunction
        Continuous-time SISO controller u [N] = K y [m/s^2] (positive feedback). A
        Design also supplies ``actuator``, ``uncertainty`` and ``vs``, and a Design
        made for a chain (``synthesize(..., dsp=hc.Sampled(...))``, ``Design.dsp``)
        supplies every chain argument below that is not given (``fs``, ``method``,
        ``prewarp_hz``, ``delay_samples``, ``antialias``, ``filter_position``,
        ``fast_modes``); a given one that differs from the design's chain overrides it
        with a HinfCasadiWarning.
    fs : float, optional
        Sample rate in Hz (> 0); optional only for a Design that carries a chain.
    method : {"tustin", "zoh", "foh"}
        Discretization of the controller (default Tustin).
    prewarp_hz : float, optional
        Tustin only: frequency (Hz, in (0, fs/2)) where the discrete response equals
        the continuous one.
    delay_samples : int
        Samples (>= 0) between the ADC sample and the DAC update that uses it
        (default 1: the output computed from sample k is written at k + 1).
    antialias : Butterworth or None
        Analog low-pass in the loop; default ``Butterworth(order=4,
        cutoff_fraction=0.25)`` (fs/4). Its cutoff must lie below fs/2.
    filter_position : {"input", "output"}
        Where the filter sits: before the ADC (anti-aliasing, default) or between
        the DAC and the amplifier (the paper's Section 5.1). alpha* and the
        fundamental reduction do not depend on it (F commutes with the plant);
        the time simulation models it where it is.
    structure : None, SDOFStructure or control.StateSpace
        ``None`` (model-free): the verdict is the sampled-passivity certificate, and
        alpha* is computed on the design model (actuator + virtual structure, y = a_v)
        for information only (that loop does not run). Else the actuator on this
        structure (force -> acceleration at the actuator point, y = a_1): alpha* of
        its sampled loop is the verdict.
    actuator : ProofMassActuator, optional
        Nominal actuator (default: the Design's).
    uncertainty : ActuatorUncertainty, optional
        The box of eq (10) (default: the Design's).
    vs : VirtualStructure, optional
        Virtual structure for the design model (default: the Design's).
    fast_modes : {"residualize", "truncate", "keep"}
        Controller poles with |p| >= pi fs (at or above fs/2) cannot be represented:
        ``residualize`` (default) replaces their modal part by its DC gain,
        ``truncate`` removes it, ``keep`` discretizes them anyway (Tustin folds them
        next to z = -1). A HinfCasadiWarning says what was done and its effect on
        the continuous-time alpha* and reduction.
    quantize : None, str or sequence of str
        Fixed-point formats to report besides float32: ``"q15"``, ``"q31"``.
    band : (float, float)
        Band (Hz) of the open-loop peak for the reduction (default 50-1000 Hz).
    reduction_structure : SDOFStructure or control.StateSpace, optional
        Where the reduction is evaluated: default ``structure``, or the paper's
        SDOF object (Section 4.1) when certifying on the design model.
    simulate : bool
        Cross-check the certificate by time simulation at the nine box points
        {-1, 0, 1}^2 (default True).
    n_rays : int
        Rays of the alpha* search (a multiple of 8, >= 8; default 64).
    seed : int
        Seed of the simulation's random initial state.
    structure_damping_ns_per_m : float, optional
        The floor of the sampled-passivity certificate: the driving-point damping
        (N s/m, >= 0) the structure is assumed to bring. beta*_s is the largest box
        scaling whose deficit stays at or below it. Default: the floor of the design's
        ``Passivity`` requirement (``Design.structure_damping``), else 0 (none).
    floor_above_hz : float, optional
        The floor applies only above this frequency (Hz); default every frequency (or
        the design's ``above_hz`` when the floor comes from the design).
    floor_below_ns_per_m : float, optional
        Damping (N s/m, >= 0) assumed below ``floor_above_hz``. Default: when the floor
        comes from a design made with floor rows (a chain or a structure-damping floor),
        their tolerance :data:`hinf_casadi.synthesis.implemented.FLOOR_TOL_NS_PER_M`
        (0.5 N s/m: those rows allow Re Z_a,impl >= -0.5 there); else 0.

    Returns
    -------
    Implementation

    Raises
    ------
    ParameterError
        fs <= 0, a cutoff at or above fs/2, a non-integer or negative delay, a
        controller that is not continuous-time SISO, a missing actuator,
        uncertainty or virtual structure, an unknown option value.
    TypeError
        ``design_or_controller`` is not a Design, StateSpace or TransferFunction.

    Examples
    --------
    >>> import control as ct, hinf_casadi as hc
    >>> from hinf_casadi.dsp import implement
    >>> act = hc.ProofMassActuator.paper()
    >>> unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    >>> K = ct.ss([[-1e3]], [[1.0]], [[-1e-5]], [[0.0]])   # a weak controller
    >>> impl = implement(K, 10000.0, actuator=act, uncertainty=unc,
    ...                  structure=hc.SDOFStructure.paper(), simulate=False)
    >>> impl.controller.dt, impl.sos.shape, impl.certified
    (0.0001, (1, 6), True)
    """
    fs, chain, chain_notes = _chain_arguments(
        design_or_controller, fs,
        {"method": method, "prewarp_hz": prewarp_hz, "delay_samples": delay_samples,
         "antialias": antialias, "filter_position": filter_position, "fast_modes": fast_modes})
    for note in chain_notes:
        warn(note)
    method, prewarp_hz, delay_samples = chain["method"], chain["prewarp_hz"], \
        chain["delay_samples"]
    antialias, filter_position, fast_modes = chain["antialias"], chain["filter_position"], \
        chain["fast_modes"]
    impl, notes = _implement(design_or_controller, fs, method=method, prewarp_hz=prewarp_hz,
                             delay_samples=delay_samples, antialias=antialias,
                             filter_position=filter_position, structure=structure,
                             actuator=actuator, uncertainty=uncertainty, vs=vs,
                             fast_modes=fast_modes, quantize=quantize, band=band,
                             reduction_structure=reduction_structure, simulate=simulate,
                             n_rays=n_rays, seed=seed,
                             floor=_floor_of(design_or_controller, structure_damping_ns_per_m,
                                             floor_above_hz, floor_below_ns_per_m))
    for note in notes:
        warn(note)
    return impl


def _implement(design_or_controller, fs, *, method, prewarp_hz, delay_samples, antialias,
               filter_position, structure, actuator, uncertainty, vs, fast_modes, quantize,
               band, reduction_structure, simulate, n_rays, seed, light=False, cache=None,
               floor=(0.0, None, 0.0)):
    t_all = time.perf_counter()
    timings = {}
    if antialias is _DEFAULT:
        antialias = DEFAULT_ANTIALIAS
    fs, prewarp_hz, delay, filt, fmts, band = _check_options(
        fs, method, prewarp_hz, delay_samples, antialias, filter_position, fast_modes,
        quantize, band)
    n_rays = v.integer("n_rays", n_rays, 8, 100000)
    if n_rays % 8:
        raise ParameterError(f"n_rays = {n_rays}; allowed: a multiple of 8 (corners and edge "
                             "midpoints of the box are rays)")
    structure = _with_model(as_structure(structure), "structure")
    notes = []
    K0, actuator, uncertainty, vs, provenance = _resolve_inputs(
        design_or_controller, actuator, uncertainty, vs, structure)
    red_struct = _with_model(as_structure(reduction_structure), "reduction_structure")
    if red_struct is None:
        red_struct = structure if structure is not None else SDOFStructure.paper()
    if band[0] >= fs / 2:
        raise ParameterError(
            f"band = ({band[0]:g}, {band[1]:g}) Hz lies at or above the Nyquist frequency "
            f"fs/2 = {fs / 2:g} Hz; allowed: a band below fs/2 (raise fs)")
    if band[1] > fs / 2:
        notes.append(
            f"the Nyquist frequency fs/2 = {fs / 2:g} Hz lies inside the band {band[0]:g}-"
            f"{band[1]:g} Hz: the DSP cannot act above {fs / 2:g} Hz, the sampled figures "
            f"cover {band[0]:g}-{0.499 * fs:g} Hz only; choose fs > {2 * band[1]:g} Hz")
    cache = {} if cache is None else cache
    T = 1.0 / fs

    # --- controller: fast modes, discretization, sections --------------------------------
    t0 = time.perf_counter()
    Kc, fast = dz.split_fast_modes(K0, math.pi * fs, fast_modes)
    Kd = dz.discretize(Kc, fs, method, prewarp_hz)
    sos = dz.to_sos(Kd)
    sos_err = dz.sos_error(sos, Kd, fs)
    if sos_err > 1e-9:
        notes.append(f"the second-order sections reproduce the discrete controller only to "
                     f"{sos_err:.3g} (relative, up to fs/2): with poles this close to z = 1 "
                     "(fs high against the controller's pole frequencies) the biquad "
                     "coefficients rounded to double lose digits; a lower fs or a "
                     "state-space realization is more accurate")
    timings["discretize"] = time.perf_counter() - t0

    # --- the implemented impedance: the model-free verdict ------------------------------
    t0 = time.perf_counter()
    chain = Sampled(fs, delay_samples=delay, antialias=filt, filter_position=filter_position,
                    method=method, prewarp_hz=prewarp_hz, fast_modes=fast_modes)
    pas = None
    if not light:
        pas = sampled_passivity(Kd, chain, actuator=actuator, uncertainty=uncertainty,
                                structure_damping_ns_per_m=floor[0], above_hz=floor[1],
                                floor_below_ns_per_m=floor[2])
        if structure is None and not pas.certified:
            notes.append("as implemented the controller is not passive over the actuator box: "
                         + pas.verdict())
    timings["passivity"] = time.perf_counter() - t0

    # --- continuous-time references (cached across a sweep) ------------------------------
    t0 = time.perf_counter()
    key_nf = ("loop_nofilter", id(structure))
    if key_nf not in cache:
        cache[key_nf] = analog_loop(structure, actuator, uncertainty, vs, None)
    loop_nf = cache[key_nf]
    if "margin_continuous" not in cache:
        cache["margin_continuous"] = cert.delay_margin(loop_nf, controller_matrices(K0),
                                                       0.0).alpha
    margin_ct = cache["margin_continuous"]
    key_fast = ("margin_fast", fast_modes, tuple(np.round(np.sort_complex(fast), 6)))
    if fast.size and fast_modes != "keep":
        if key_fast not in cache:
            cache[key_fast] = cert.delay_margin(loop_nf, controller_matrices(Kc), 0.0).alpha
        margin_fast = cache[key_fast]
    else:
        margin_fast = margin_ct
    timings["continuous"] = time.perf_counter() - t0

    # --- sampled loop: alpha* ------------------------------------------------------------
    t0 = time.perf_counter()
    loop_f = analog_loop(structure, actuator, uncertainty, vs, filt)
    sl = sampled_loop(loop_f, Kd, delay)
    rm = cert.ray_margin(sl, n_rays=n_rays)
    timings["sampled_margin"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    est = cert.delay_margin(loop_f, controller_matrices(Kc), (delay + 0.5) * T)
    timings["estimate"] = time.perf_counter() - t0

    # --- reduction -------------------------------------------------------------------------
    t0 = time.perf_counter()
    key_pk = ("peak", id(red_struct), band)
    if key_pk not in cache:
        cache[key_pk] = _open_loop_peak(red_struct, actuator, band)
    f_pk = cache[key_pk][0]
    grid = _band_grid(band, fs)
    key_red = ("red_ct", id(red_struct), band, fs)
    if key_red not in cache:
        cache[key_red] = _continuous_reduction(red_struct, actuator, K0, f_pk, grid)
    red_ct, p2p_ct, _ = cache[key_red]
    if fast.size and fast_modes != "keep":
        red_fast = _continuous_reduction(red_struct, actuator, Kc, f_pk, grid)[0]
    else:
        red_fast = red_ct
    if red_struct is structure:
        red_stable = rm.nominal_stable
        sl_red = sl
    else:
        sl_red = sampled_loop(analog_loop(red_struct, actuator, uncertainty, vs, filt), Kd,
                              delay)
        red_stable = bool(sl_red.spectral_radius([0.0], [0.0])[0] < 1 - DISCRETE_TOL)
    red, p2p = _sampled_reduction(red_struct, actuator, vs, filt, Kd, delay, f_pk, grid,
                                  red_stable)
    timings["reduction"] = time.perf_counter() - t0

    if fast.size:
        fhz = np.abs(fast) / (2 * math.pi)
        zeta = -fast.real / np.abs(fast)
        listing = ", ".join(f"{f / 1e3:.4g} kHz (damping {z:.2g})"
                            for f, z in sorted(set(zip(np.round(fhz, 3), np.round(zeta, 4),
                                                        strict=True))))
        what = {"residualize": "replaced by their DC gain (residualized; fast_modes="
                               "'residualize')",
                "truncate": "removed (truncated; fast_modes='truncate')",
                "keep": "kept: the discretization maps them inside the unit circle but "
                        "folds them next to z = -1 (fast_modes='keep')"}[fast_modes]
        notes.append(
            f"the controller has {fast.size} pole(s) at or above fs/2 = {fs / 2:g} Hz "
            f"({listing}); they cannot be represented at fs = {fs:g} Hz and were {what}; "
            f"continuous-time alpha* {margin_ct:.6g} -> {margin_fast:.6g}, reduction at "
            f"{f_pk:.1f} Hz {red_ct:.2f} -> {red_fast:.2f} dB")

    # --- quantization --------------------------------------------------------------------
    t0 = time.perf_counter()
    quant = {}
    base_ctrl_stable = _pole_radius(sos) < 1 - DISCRETE_TOL
    for fmt in (fmts if not light else []):
        sq, info = dz.quantize_sos(sos, fmt)
        Kq = dz.sos_to_ss(sq, T)
        fg = dz.error_grid(fs, 1000)
        f_err = dz.relative_error(dz.sos_frf(sq, fg, fs), dz.sos_frf(sos, fg, fs))
        prad = _pole_radius(sq)
        cstable = prad < 1 - DISCRETE_TOL
        slq = sampled_loop(loop_f, Kq, delay)
        rq = cert.ray_margin(slq, n_rays=n_rays, refine=True, grid_check=True, prior=rm)
        if red_struct is structure:
            rq_stable = rq.nominal_stable
        else:
            rq_stable = bool(sampled_loop(sl_red.loop, Kq, delay).spectral_radius(
                [0.0], [0.0])[0] < 1 - DISCRETE_TOL)
        red_q, _ = _sampled_reduction(red_struct, actuator, vs, filt, Kq, delay, f_pk, grid,
                                      rq_stable)
        lost = (base_ctrl_stable and not cstable) or (rm.nominal_stable and not rq.nominal_stable) \
            or (rm.alpha >= 1 > rq.alpha)
        note = (f"{fmt}: alpha* {_fmt_margin(rq.alpha)}, reduction {_fmt_db(red_q)}, "
                f"response error {f_err:.2g}, controller pole radius {prad:.9f}"
                + (" -- LOSES STABILITY" if lost else ""))
        quant[fmt] = QuantizationReport(
            format=fmt, sos=sq, shift=info["shift"], frac_bits=info["frac_bits"],
            gain=info["gain"], max_coefficient_error=info["max_coefficient_error"],
            frf_error=f_err, controller_stable=bool(cstable), controller_pole_radius=prad,
            margin=float(rq.alpha), nominal_stable=bool(rq.nominal_stable),
            reduction_db=float(red_q), certified=bool(rq.nominal_stable and rq.alpha >= 1),
            lost_stability=bool(lost), note=note)
        if lost:
            notes.append(f"the {fmt} coefficients lose stability: " + note
                         + " (to_c_header refuses float32 coefficients that do)")
    timings["quantization"] = time.perf_counter() - t0

    if structure is None:
        pass  # the design model's loop is reported for information, not as a verdict
    elif not rm.nominal_stable:
        notes.append(f"the sampled loop is unstable with the nominal actuator at fs = {fs:g} Hz "
                     f"(spectral radius {rm.nominal_radius:.6g} on the "
                     f"{describe_structure(structure)}): the design does not survive this DSP")
    elif rm.alpha < 1:
        notes.append(f"the sampled loop is not robustly stable over the actuator box: alpha* = "
                     f"{rm.alpha:.4g} < 1 at fs = {fs:g} Hz on the "
                     f"{describe_structure(structure)} (continuous time: {margin_ct:.4g})")
    if rm.grid_lowered:
        notes.append("the ray search missed an unstable box-grid point; alpha* was lowered "
                     "to that point's ||Delta||_inf")

    # --- simulation ------------------------------------------------------------------------
    t0 = time.perf_counter()
    sim = None
    if simulate and not light:
        sim = simulate_box(sl, structure, actuator, uncertainty, vs, filt, filter_position,
                           sos, fs, delay, seed=seed)
        if sim.n_disagree:
            notes.append(f"the time simulation disagrees with the certificate at "
                         f"{sim.n_disagree} box point(s): {sim.summary()}")
    timings["simulation"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_all

    impl = Implementation(
        controller=Kd, sos=sos, fs=fs, method=method, prewarp_hz=prewarp_hz,
        delay_samples=delay, antialias=filt, filter_position=filter_position,
        structure=structure, actuator=actuator, uncertainty=uncertainty, vs=vs,
        continuous_controller=Kc, original_controller=K0, fast_modes=fast_modes,
        fast_poles=fast, margin=float(rm.alpha), margin_method=rm.method,
        critical_point=tuple(float(x) for x in rm.point),
        critical_frequency_hz=float(rm.frequency_hz), nominal_stable=bool(rm.nominal_stable),
        nominal_spectral_radius=float(rm.nominal_radius),
        margin_grid_lowered=bool(rm.grid_lowered), margin_continuous=float(margin_ct),
        margin_fast_modes=float(margin_fast), margin_estimate=float(est.alpha),
        estimate_frequency_hz=float(est.omega / (2 * math.pi)) if math.isfinite(est.omega)
        else math.nan,
        reduction_structure=red_struct, band=band, peak_frequency_hz=float(f_pk),
        reduction_db=float(red), reduction_continuous_db=float(red_ct),
        reduction_fast_modes_db=float(red_fast), peak_to_peak_db=float(p2p),
        peak_to_peak_continuous_db=float(p2p_ct), sos_error=float(sos_err),
        quantization=quant, simulation=sim, passivity_report=pas, provenance=provenance,
        warnings=tuple(notes),
        timings=timings)
    return impl, notes


def simulate_box(sl, structure, actuator, uncertainty, vs, filt, position, sos, fs, delay, *,
                 points=BOX_POINTS_3X3, n_samples=None, seed=0) -> BoxSimulation:
    """Time simulation at box points against the sampled loop's eigenvalues (private)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    rho = sl.spectral_radius(pts[:, 0], pts[:, 1])
    cstable = rho < 1 - DISCRETE_TOL
    r = simulate_points(pts, structure, actuator, uncertainty, vs, filt, position, sos, fs,
                        delay, rho_hint=rho, n_samples=n_samples, seed=seed)
    verdict = np.asarray(r["verdict"], dtype=str)
    agree = ((verdict == "decaying") & cstable) | ((verdict == "growing") & ~cstable)
    return BoxSimulation(points=pts, spectral_radius=rho, certificate_stable=cstable,
                         growth_per_s=np.asarray(r["growth_per_s"]),
                         log_change=np.asarray(r["log_change"]), verdict=verdict, agree=agree,
                         n_samples=int(r["n_samples"]), substeps=int(r["substeps"]),
                         seed=int(seed), stride=int(r["stride"]))


# --------------------------------------------------------------------------- sweep


@dataclass(frozen=True, eq=False)
class FsSweep:
    """alpha* and reduction of the sampled loop over sample rates.

    Attributes
    ----------
    fs : numpy.ndarray
        Sample rates (Hz), increasing.
    margin : numpy.ndarray
        alpha* of the sampled loop at each fs.
    margin_estimate : numpy.ndarray
        The continuous-time estimate with delays at each fs.
    nominal_stable : numpy.ndarray of bool
        The nominal sampled loop is stable.
    reduction_db : numpy.ndarray
        Sampled-loop reduction at the open-loop peak (nan when unstable).
    margin_continuous : float
        alpha* without the DSP (exact).
    reduction_continuous_db : float
        Reduction without the DSP.
    lowest_fs_hz : float
        The lowest fs from which on every swept fs has alpha* >= 1 (refined by
        bisection to ``rtol`` between grid points); nan when the highest does not.
    delay_samples : int
    antialias : Butterworth or None
        The filter specification (a fraction of fs or fixed in Hz).
    model : str
        What the loop is closed around.
    """

    fs: np.ndarray
    margin: np.ndarray
    margin_estimate: np.ndarray
    nominal_stable: np.ndarray
    reduction_db: np.ndarray
    margin_continuous: float
    reduction_continuous_db: float
    lowest_fs_hz: float
    delay_samples: int
    antialias: Butterworth | None
    model: str

    @property
    def certified_ranges_hz(self) -> list:
        """[(fs_lo, fs_hi), ...]: runs of consecutive swept fs with alpha* >= 1 (grid values)."""
        out, start = [], None
        ok = self.margin >= 1.0
        for i, flag in enumerate(ok):
            if flag and start is None:
                start = i
            if start is not None and (not flag or i == ok.size - 1):
                end = i if flag else i - 1
                out.append((float(self.fs[start]), float(self.fs[end])))
                start = None
        return out

    def table(self) -> str:
        """The sweep as a text table.

        Returns
        -------
        str
        """
        head = f"{'fs [Hz]':>10} {'alpha*':>10} {'estimate':>10} {'reduction [dB]':>15}"
        rows = [f"{f:10.5g} {_short(m):>10} {_short(e):>10} {_fmt_db(r):>15}"
                for f, m, e, r in zip(self.fs, self.margin, self.margin_estimate,
                                      self.reduction_db, strict=True)]
        low = ("none in the sweep" if not math.isfinite(self.lowest_fs_hz)
               else f"{self.lowest_fs_hz:.5g} Hz")
        runs = ", ".join(f"{a:.5g}-{b:.5g} Hz" for a, b in self.certified_ranges_hz) or "none"
        return "\n".join([head, *rows, f"lowest fs keeping alpha* >= 1: {low}",
                          f"swept fs with alpha* >= 1: {runs}"])


def _short(x):
    return "inf" if math.isinf(x) else f"{x:.4g}"


def sweep_fs(design_or_controller, fs, *, delay_samples: int = 1, antialias=_DEFAULT,
             structure=None, actuator=None, uncertainty=None, vs=None, method="tustin",
             fast_modes="residualize", band=CONTROL_BAND_HZ, reduction_structure=None,
             refine: bool = True, rtol: float = 0.01, n_rays: int = cert.N_RAYS) -> FsSweep:
    """alpha* and reduction of the sampled loop over sample rates; the lowest fs with alpha* >= 1.

    Parameters
    ----------
    design_or_controller : Design, control.StateSpace or control.TransferFunction
        As :func:`implement`.
    fs : array_like
        Sample rates in Hz (> 0).
    delay_samples : int
        As :func:`implement`.
    antialias : Butterworth or None
        Default fs/4 at every fs (``cutoff_fraction``); a fixed ``cutoff_hz`` must lie
        below every fs/2.
    structure, actuator, uncertainty, vs, method, fast_modes, band, reduction_structure : object
        As :func:`implement`.
    refine : bool
        Bisect (in log fs) between the last grid fs with alpha* < 1 and the next one.
    rtol : float
        Relative resolution of that bisection.
    n_rays : int
        Rays of each alpha* search (as :func:`implement`).

    Returns
    -------
    FsSweep
    """
    fs_arr = np.unique(np.asarray(fs, dtype=float).ravel())
    if fs_arr.size == 0:
        raise ParameterError("fs is empty; allowed: one or more sample rates in Hz")
    for f in fs_arr:
        v.positive("fs", f, "Hz")
    rtol = v.in_range("rtol", rtol, 0.0, 1.0, lo_open=True, hi_open=True)
    cache: dict = {}
    kw = dict(method=method, prewarp_hz=None, delay_samples=delay_samples, antialias=antialias,
              filter_position="input", structure=structure, actuator=actuator,
              uncertainty=uncertainty, vs=vs, fast_modes=fast_modes, quantize=None, band=band,
              reduction_structure=reduction_structure, simulate=False, n_rays=n_rays,
              seed=0, light=True, cache=cache)

    def run(f):
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore", HinfCasadiWarning)
            return _implement(design_or_controller, float(f), **kw)[0]

    res = [run(f) for f in fs_arr]
    margin = np.array([r.margin for r in res])
    ok = margin >= 1.0
    lowest = math.nan
    if ok[-1]:
        j = fs_arr.size - 1
        while j > 0 and ok[j - 1]:
            j -= 1
        lowest = float(fs_arr[j])
        if refine and j > 0:
            lo, hi = float(fs_arr[j - 1]), float(fs_arr[j])
            while hi / lo > 1 + rtol:
                mid = math.sqrt(lo * hi)
                if run(mid).margin >= 1.0:
                    hi = mid
                else:
                    lo = mid
            lowest = hi
    first = res[0]
    return FsSweep(fs=fs_arr, margin=margin,
                   margin_estimate=np.array([r.margin_estimate for r in res]),
                   nominal_stable=np.array([r.nominal_stable for r in res]),
                   reduction_db=np.array([r.reduction_db for r in res]),
                   margin_continuous=first.margin_continuous,
                   reduction_continuous_db=first.reduction_continuous_db,
                   lowest_fs_hz=lowest, delay_samples=first.delay_samples,
                   antialias=DEFAULT_ANTIALIAS if antialias is _DEFAULT else antialias,
                   model=first.model)
