"""Actuator parameter uncertainty as a feedback-type plant fluctuation (Section 3.1).

Eq (10): k_0m = k_0n + Delta_k k_e, c_0m = c_0n + Delta_c c_e with
|Delta_k|, |Delta_c| <= 1.  Eq (11): P~ = P / (1 + Delta W) with P of eq (12)
and W = [W_1; W_2] of eq (13), Delta = [Delta_c, Delta_k] (eq 14).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from . import _validate as v
from .exceptions import ParameterError, warn
from .models import ProofMassActuator, VirtualStructure, _check_pair, vco_state_space

__all__ = [
    "ActuatorUncertainty",
    "nominal_tf",
    "weight_tf",
    "perturbed_tf",
    "weight_state_space",
    "fit_list",
    "nominal_from_fits",
]


@dataclass(frozen=True)
class ActuatorUncertainty:
    """Maximum actuator parameter errors k_e (N/m) and c_e (N s/m) of eq (10).

    Parameters
    ----------
    stiffness : float
        k_e in N/m, >= 0.
    damping : float
        c_e in N s/m, >= 0.
    """

    stiffness: float
    damping: float

    def __post_init__(self):
        object.__setattr__(
            self, "stiffness", v.nonnegative("uncertainty stiffness k_e", self.stiffness, "N/m")
        )
        object.__setattr__(
            self, "damping", v.nonnegative("uncertainty damping c_e", self.damping, "N s/m")
        )

    @classmethod
    def fraction(
        cls, actuator: ProofMassActuator, stiffness: float = 0.5, damping: float = 0.5
    ) -> ActuatorUncertainty:
        """Errors as fractions of the nominal k_0, c_0 (0.5 = the paper's +-50 %).

        Fractions must lie in [0, 1): at 1 the actual actuator could have zero
        stiffness or damping.
        """
        fk = v.in_range("stiffness fraction", stiffness, 0.0, 1.0, hi_open=True)
        fc = v.in_range("damping fraction", damping, 0.0, 1.0, hi_open=True)
        return cls(fk * actuator.stiffness, fc * actuator.damping)

    @classmethod
    def from_fit(cls, fits, nominal=None, *, inflate: float = 1.0) -> ActuatorUncertainty:
        """The error box that covers one or several actuator identifications.

        See :func:`hinf_casadi.uncertainty_from_fits` (fits at different
        temperatures or amplitudes give one box containing every fit's interval).

        Parameters
        ----------
        fits : ActuatorFit or sequence of ActuatorFit
            From :func:`hinf_casadi.identify_actuator` (anything with the
            ``parameters`` and ``intervals`` dicts of an ActuatorFit).
        nominal : ProofMassActuator, optional
            The nominal actuator the box is centred on (default: the midpoint of the
            union of the fits' intervals).
        inflate : float
            Factor (>= 1) on the half-widths.

        Returns
        -------
        ActuatorUncertainty
        """
        fl = fit_list(fits)
        nominal = nominal_from_fits(fl) if nominal is None else nominal
        if not isinstance(nominal, ProofMassActuator):
            raise TypeError(f"nominal must be a ProofMassActuator, got {type(nominal).__name__}")
        inflate = v.in_range("inflate", inflate, 1.0, math.inf)
        ke = inflate * max(max(f.intervals["stiffness"][1] - nominal.stiffness,
                               nominal.stiffness - f.intervals["stiffness"][0]) for f in fl)
        ce = inflate * max(max(f.intervals["damping"][1] - nominal.damping,
                               nominal.damping - f.intervals["damping"][0]) for f in fl)
        unc = cls(max(ke, 0.0), max(ce, 0.0))
        unc.validate_for(nominal)
        return unc

    def validate_for(self, actuator: ProofMassActuator) -> None:
        """Raise ParameterError if some actuator in the box has k_0m <= 0 or c_0m < 0."""
        if self.stiffness >= actuator.stiffness:
            raise ParameterError(
                f"uncertainty stiffness k_e = {self.stiffness!r} N/m; allowed range: "
                f"[0, {actuator.stiffness!r}) N/m (k_e >= k_0 gives a non-positive actual "
                "stiffness inside the box)"
            )
        if self.damping > actuator.damping or (
            actuator.damping > 0 and self.damping >= actuator.damping
        ):
            raise ParameterError(
                f"uncertainty damping c_e = {self.damping!r} N s/m; allowed range: "
                f"[0, {actuator.damping!r}) N s/m (c_e >= c_0 gives zero or negative actual "
                "damping inside the box)"
            )

    def actual(
        self, actuator: ProofMassActuator, delta_k: float, delta_c: float
    ) -> ProofMassActuator:
        """The actual actuator of eq (10) for normalized errors in [-1, 1]."""
        dk = v.in_range("delta_k", delta_k, -math.inf, math.inf)
        dc = v.in_range("delta_c", delta_c, -math.inf, math.inf)
        k = actuator.stiffness + dk * self.stiffness
        c = actuator.damping + dc * self.damping
        if k <= 0 or c < 0:
            raise ParameterError(
                f"delta_k = {dk!r}, delta_c = {dc!r} give k_0m = {k!r} N/m, c_0m = {c!r} N s/m; "
                "allowed: k_0m > 0 and c_0m >= 0"
            )
        return ProofMassActuator(actuator.mass, k, c)

    def fractions_of(self, actuator: ProofMassActuator) -> tuple[float, float]:
        """(k_e/k_0, c_e/c_0); c_e/c_0 is 0 when c_0 = 0 and c_e = 0."""
        fc = self.damping / actuator.damping if actuator.damping > 0 else 0.0
        return self.stiffness / actuator.stiffness, fc


def _den(actuator: ProofMassActuator, vs: VirtualStructure) -> np.ndarray:
    """Common denominator of eqs (12)-(13) (c_v = 0 as in the paper)."""
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    mv, kv = vs.mass, vs.stiffness
    return np.array(
        [m0 * mv, (m0 + mv) * c0, (m0 + mv) * k0 + m0 * kv, c0 * kv, k0 * kv]
    )


def _require_cv_zero(vs: VirtualStructure) -> None:
    if vs.damping != 0.0:
        raise ParameterError(
            f"virtual structure damping = {vs.damping!r} N s/m; eqs (11)-(13) assume c_v = 0 "
            "(allowed range: 0)"
        )


def nominal_tf(actuator: ProofMassActuator, vs: VirtualStructure) -> ct.TransferFunction:
    """P(s) of eq (12): control force u (N) to virtual-structure acceleration (m/s^2).

    Parameters
    ----------
    actuator : ProofMassActuator
        Nominal actuator (k_0n, c_0n).
    vs : VirtualStructure
        Virtual structure with c_v = 0.
    """
    _check_pair(actuator, vs)
    _require_cv_zero(vs)
    return ct.tf([-actuator.mass, 0, 0, 0, 0], _den(actuator, vs), inputs="u", outputs="a_v")


def weight_tf(
    actuator: ProofMassActuator, vs: VirtualStructure, uncertainty: ActuatorUncertainty
) -> ct.TransferFunction:
    """W(s) = [W_1(s); W_2(s)] of eq (13) (input y' in m/s^2, outputs z_e1, z_e2).

    Parameters
    ----------
    actuator : ProofMassActuator
        Nominal actuator.
    vs : VirtualStructure
        Virtual structure with c_v = 0.
    uncertainty : ActuatorUncertainty
        Maximum errors (k_e, c_e).
    """
    _check_pair(actuator, vs)
    _require_cv_zero(vs)
    m0, mv, kv = actuator.mass, vs.mass, vs.stiffness
    ce, ke = uncertainty.damping, uncertainty.stiffness
    den = _den(actuator, vs)
    n1 = [(m0 + mv) * ce, 0.0, kv * ce, 0.0]
    n2 = [(m0 + mv) * ke, 0.0, kv * ke]
    return ct.tf([[n1], [n2]], [[den], [den]], inputs="y'", outputs=["z_e1", "z_e2"])


def perturbed_tf(
    actuator: ProofMassActuator,
    vs: VirtualStructure,
    uncertainty: ActuatorUncertainty,
    delta_k: float,
    delta_c: float,
) -> ct.TransferFunction:
    """P~(s) directly from the perturbed equations of motion (not through eq 11).

    u -> a_v of eqs (6)-(8) with k_0m, c_0m of eq (10) substituted.

    Parameters
    ----------
    actuator : ProofMassActuator
        Nominal actuator.
    vs : VirtualStructure
    uncertainty : ActuatorUncertainty
    delta_k, delta_c : float
        Normalized errors of eq (10), usually in [-1, 1].
    """
    act = uncertainty.actual(actuator, delta_k, delta_c)
    G = vco_state_space_u_to_av(act, vs)
    return ct.ss2tf(G)


def vco_state_space_u_to_av(actuator, vs) -> ct.StateSpace:
    """u -> a_v channel of :func:`~hinf_casadi.models.vco_state_space` (private helper)."""
    G = vco_state_space(actuator, vs)
    return G[4, 1]


def weight_state_space(
    actuator: ProofMassActuator, vs: VirtualStructure, uncertainty: ActuatorUncertainty
) -> ct.StateSpace:
    """Physical 4-state realization of W(s), eqs (16)-(17) sharing one state vector.

    Parameters
    ----------
    actuator : ProofMassActuator
    vs : VirtualStructure
    uncertainty : ActuatorUncertainty

    Writing the spring/damper error as an extra force f_e = Delta_k k_e r +
    Delta_c c_e r' on the stroke r = x_v - x_0 (it acts in the same direction
    as u), one finds W = -[c_e s; k_e] H_r with H_r the nominal u -> r
    transfer. So W is the nominal 2DOF model driven at the control input with
    outputs -c_e r' and -k_e r. This shares the well-scaled physical
    coordinates of eqs (6)-(8) instead of a companion form with coefficients
    spanning 20 decades.
    """
    G = vco_state_space(actuator, vs)
    A = np.asarray(G.A)
    B = np.asarray(G.B)[:, 1:2]
    ce, ke = uncertainty.damping, uncertainty.stiffness
    C = np.array([[0.0, 0.0, -ce, ce], [-ke, ke, 0.0, 0.0]])
    D = np.zeros((2, 1))
    return ct.ss(A, B, C, D, inputs=["y'"], outputs=["z_e1", "z_e2"],
                 states=["e_x_v", "e_x_0", "e_xd_v", "e_xd_0"], name="W")


def fit_list(fits) -> list:
    """One fit or a sequence of fits as a non-empty list (fits: objects with the
    ``parameters`` and ``intervals`` dicts of :class:`hinf_casadi.identify.ActuatorFit`)."""
    out = [fits] if hasattr(fits, "intervals") else list(fits)
    if not out:
        raise ParameterError("fits is empty; allowed: one ActuatorFit or a sequence of them")
    for i, f in enumerate(out):
        if not (hasattr(f, "intervals") and hasattr(f, "parameters")):
            raise TypeError(f"fits[{i}] must be an ActuatorFit, got {type(f).__name__}")
    return out


def nominal_from_fits(fits) -> ProofMassActuator:
    """Nominal actuator of fits: mid-range of the union of their k and c intervals.

    The mass is the mean of the fitted masses (eq (10) has no mass error; a warning is
    issued when the fits' mass intervals do not overlap).

    Parameters
    ----------
    fits : ActuatorFit or sequence of ActuatorFit

    Returns
    -------
    ProofMassActuator
    """
    fl = fit_list(fits)
    lo_m = max(f.intervals["mass"][0] for f in fl)
    hi_m = min(f.intervals["mass"][1] for f in fl)
    if lo_m > hi_m:
        masses = ", ".join(f"{f.parameters['mass']:.4g} kg" for f in fl)
        warn(f"the fits' proof-mass intervals do not overlap ({masses}); eq (10) has no mass "
             "error, the nominal uses their mean")
    m = float(np.mean([f.parameters["mass"] for f in fl]))
    k_lo = min(f.intervals["stiffness"][0] for f in fl)
    k_hi = max(f.intervals["stiffness"][1] for f in fl)
    c_lo = min(f.intervals["damping"][0] for f in fl)
    c_hi = max(f.intervals["damping"][1] for f in fl)
    return ProofMassActuator(m, 0.5 * (k_lo + k_hi), 0.5 * (c_lo + c_hi))
