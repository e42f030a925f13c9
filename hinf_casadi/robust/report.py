"""The result of :func:`hinf_casadi.robustness`: a frozen :class:`RobustnessReport`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._deprecation import deprecated_alias
from .._result import Result
from ..models import ProofMassActuator
from ..structures import describe_structure
from ..uncertainty import ActuatorUncertainty

__all__ = ["RobustnessReport"]


def readonly(a):
    """A read-only copy of an array (None stays None)."""
    if a is None:
        return None
    a = np.array(a)
    a.setflags(write=False)
    return a


class BoxReportMixin(Result):
    """Shared part of the reports over the actuator-error box (eq 10).

    For frozen report dataclasses with the fields ``actuator``, ``uncertainty``,
    ``delta_k``, ``delta_c``, ``critical_point``, ``stable``, ``worst_reduction_db``,
    ``worst_point`` and ``passivity``.
    """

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

    def _summary_tail(self, with_worst: bool) -> str:
        """The end of :meth:`summary`: the worst in-band reduction (if asked) and beta*."""
        s = ""
        if with_worst:
            s += (f"; worst in-band reduction {self.worst_reduction_db:.4g} dB at "
                  f"({self.worst_point[0]:.4g}, {self.worst_point[1]:.4g})")
        if self.passivity is not None:
            s += f"; beta* = {self.passivity.margin:.6g}"
        return s

    def _with_passivity(self, head: str) -> str:
        """``head`` of :meth:`verdict` and what beta* adds: stability on every passive structure."""
        p = self.passivity
        if p is None:
            return head + "; passivity not checked"
        if p.certified:
            return head + ("; and on every passive structure (passive, beta* = "
                           f"{p.margin:.4g} >= 1)")
        return head + "; NOT proven on every structure (" + p.verdict() + ")"


@dataclass(frozen=True, eq=False)
class RobustnessReport(BoxReportMixin):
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
    critical_frequency_hz : float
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
    peak_frequency_hz : numpy.ndarray or None
        The open-loop peak frequency w_pk (Hz) at each grid point.
    peak_ratio_db : numpy.ndarray or None
        20 log10 of the controlled in-band peak over the uncontrolled
        in-band peak (each at its own frequency); unlike ``reduction_db`` it
        also sees a closed-loop resonance away from the open-loop peak.
    closed_loop_peak_frequency_hz : numpy.ndarray or None
        Frequency (Hz) of the controlled in-band peak.
    worst_reduction_db : float or None
        Largest (least negative) ``reduction_db`` over the box after local
        refinement; ``inf`` when the box contains an unstable actuator.
    worst_point : tuple of float or None
        ``(Delta_k, Delta_c)`` of the worst case.
    worst_frequency_hz : float or None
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
    structure : Structure or None
        Actual structure (:func:`hinf_casadi.structures.as_structure` of what was
        given), or ``None`` for the design model (actuator + virtual structure,
        u = K a_v).
    affine_residual : float
        Largest relative deviation found when verifying the rank-one model.
    crossing_residual : float
        Distance of the closest eigenvalue of A(critical_point) to
        j 2 pi critical_frequency_hz, relative to max(1, w) (a few 1e-10 or less
        confirms the crossing).
    timings : dict
        Wall times in seconds: ``margin``, ``grid``, ``worst_case``, ``total``.
    passivity : PassivityReport or None
        The passivity margin beta* over the same box
        (:func:`hinf_casadi.passivity`): beta* >= 1 extends the guarantee from the
        model checked here to every passive structure.
    """

    margin: float
    critical_frequency_hz: float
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
    peak_frequency_hz: np.ndarray | None
    peak_ratio_db: np.ndarray | None
    closed_loop_peak_frequency_hz: np.ndarray | None
    worst_reduction_db: float | None
    worst_point: tuple | None
    worst_frequency_hz: float | None
    nominal_reduction_db: float | None
    box: float
    band: tuple | None
    actuator: ProofMassActuator
    uncertainty: ActuatorUncertainty
    structure: object = None
    affine_residual: float = 0.0
    crossing_residual: float = math.nan
    timings: dict = field(default_factory=dict)
    passivity: object = None

    @property
    def certified(self) -> bool:
        """True when the exact margin is >= 1: the whole +-(k_e, c_e) box is stabilized."""
        return bool(self.margin_exact and self.margin >= 1.0)

    critical_frequency = deprecated_alias("critical_frequency", "critical_frequency_hz")
    peak_frequency = deprecated_alias("peak_frequency", "peak_frequency_hz")
    closed_loop_peak_frequency = deprecated_alias("closed_loop_peak_frequency",
                                                  "closed_loop_peak_frequency_hz")
    worst_frequency = deprecated_alias("worst_frequency", "worst_frequency_hz")

    @property
    def model(self) -> str:
        """What the loop was closed around: the design model or which structure."""
        return describe_structure(self.structure)

    def summary(self) -> str:
        """One-line human-readable summary; the margin is labelled with its model."""
        kind = "exact" if self.margin_exact else "grid upper bound"
        cert = "certified" if self.certified else "NOT certified"
        s = (f"alpha* on the {self.model} = {self.margin:.6g} ({kind}; {cert} for the +-box), "
             "critical "
             f"{self.critical_frequency_hz:.4g} Hz at "
             f"(dk, dc) = ({self.critical_point[0]:.4g}, {self.critical_point[1]:.4g}); "
             f"{self.n_unstable}/{self.stable.size} grid points unstable")
        return s + self._summary_tail(self.worst_reduction_db is not None)

    def verdict(self) -> str:
        """For which structures stability is proven: the model checked, and every passive one.

        Returns
        -------
        str
            E.g. "robustly stable over the actuator box on the SDOF object; NOT proven
            on every structure (not passive: ...)".
        """
        box = "over the actuator box (eq 10)"
        if not self.certified:
            head = (f"NOT robustly stable {box} on the {self.model} (alpha* = "
                    f"{self.margin:.4g} < 1)" if self.margin_exact else
                    f"not certified {box} on the {self.model} (grid bound only)")
        else:
            head = f"robustly stable {box} on the {self.model}"
        return self._with_passivity(head)

    _plotter = "plot_robustness"
