"""Requirements of a fixed-order design: what to optimize and what must hold.

In the spirit of MATLAB's ``systune`` tuning goals, each requirement object can
be the objective of :func:`hinf_casadi.synthesize` or one of its hard
constraints::

    hc.synthesize(plant, order=2, objective=hc.AddedDamping((100, 1000)),
                  constraints=[hc.Passivity()])

====================================  ==============================  ===========================
requirement                           as the objective                as a constraint
====================================  ==============================  ===========================
:class:`Hinf` ``(at_most=None)``      minimize gamma (the default)    gamma <= at_most
:class:`RobustStability` ``(margin)`` maximize alpha*                 alpha* >= margin
:class:`Passivity` ``(margin)``       maximize beta*                  beta* >= margin
:class:`AddedDamping` ``(band_hz)``   maximize the worst-case         worst-case damping
                                      added damping in the band       >= at_least (N s/m)
:class:`MaxPoleFrequency` ``(hz)``    --                              every |p_K| / 2 pi <= hz
:class:`StrictlyProper` ``()``        --                              D_K = 0
====================================  ==============================  ===========================

alpha* is the exact robust stability margin over the actuator box
(:func:`hinf_casadi.robustness`, on the design model or on a structure the user
has), beta* the exact passivity margin (:func:`hinf_casadi.passivity`: beta* >= 1
means stable on every passive structure), the added damping Re Z_a(j w) in N s/m.
The box is the plant's actuator uncertainty unless a requirement is given its own.

**Floors and DSP chains.** ``Passivity(structure_damping_ns_per_m=d, above_hz=f_a)``
demands Re Z_a >= -0.5 N s/m below f_a and >= -d above (the structure brings d of its
own damping there); with ``synthesize(..., dsp=hc.Sampled(...))`` AddedDamping and
Passivity are evaluated on the implemented loop, K_eff = K_d(e^{j w T}) x ZOH x delay x
filters (fundamental harmonic), and the value of Passivity is the floor margin beta*_s
(:mod:`hinf_casadi.synthesis.implemented` states the formulation and what it covers).

After every solve each requirement is re-checked by its independent exact (or
dense) computation, :meth:`Requirement.check`, and the results are
``Design.requirements``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..exceptions import ParameterError
from ..lft import as_controller, controller_matrices
from ..models import DAMPING_BAND_HZ, ProofMassActuator, actual_system, valid_band
from ..norms import certify
from ..robust import passivity, robustness
from ..robust.passivity import _band_minimum
from ..structures import as_structure, describe_structure
from ..uncertainty import ActuatorUncertainty

__all__ = [
    "Requirement",
    "RequirementResult",
    "Hinf",
    "RobustStability",
    "Passivity",
    "AddedDamping",
    "MaxPoleFrequency",
    "StrictlyProper",
    "check_requirements",
]

#: a hard requirement counts as met when its value is within this relative tolerance
MET_RTOL = 1e-6


@dataclass(frozen=True)
class RequirementResult:
    """The independent re-check of one requirement on a design.

    Attributes
    ----------
    name : str
        E.g. ``"Passivity(margin=1)"``.
    role : str
        ``"objective"`` or ``"constraint"``.
    value : float
        The re-checked value (gamma, alpha*, beta*, N s/m, Hz, or |D_K|).
    bound : float or None
        The bound of a constraint (``None`` for an objective without one).
    met : bool
        The bound holds (within :data:`MET_RTOL`); always True for an objective
        without a bound (an objective with one, e.g. ``AddedDamping(at_least=...)``,
        is optimized and must also reach its bound).
    sense : str
        ``">="`` or ``"<="`` (how value is compared with bound).
    unit : str
    method : str
        How the value was recomputed.
    """

    name: str
    role: str
    value: float
    bound: float | None
    met: bool
    sense: str
    unit: str
    method: str

    def summary(self) -> str:
        """One line, e.g. ``Passivity(margin=1): beta* = 1.02 >= 1 (met)``."""
        b = "" if self.bound is None else f" {self.sense} {self.bound:.6g}"
        state = "met" if self.met else "MISSED"
        if self.role == "objective":
            state = "objective" if self.bound is None else f"objective, {state}"
        return f"{self.name}: {self.value:.6g} {self.unit}{b} ({state})".replace("  ", " ")

    @property
    def shortfall(self) -> float:
        """By how much a constraint is missed (0 when met), in its unit."""
        if self.met or self.bound is None:
            return 0.0
        return abs(self.value - self.bound)


class Requirement:
    """Base class of the requirement objects (see the module docstring)."""

    #: unit of the requirement's value
    unit = ""
    #: ">=" (larger is better) or "<=" (smaller is better)
    sense = ">="
    #: whether it can be the objective
    can_be_objective = True
    #: absolute slack of the bound check (None: MET_RTOL relative to max(1, |bound|))
    met_atol = None
    #: the field holding the bound of a constraint (None: no bound)
    _bound_field = None
    #: as the objective, the bound must be reached too (an optional bound the user sets)
    objective_keeps_bound = False

    @property
    def bound(self) -> float | None:
        """The bound when used as a constraint (``None``: no bound)."""
        return None if self._bound_field is None else getattr(self, self._bound_field)

    @property
    def name(self) -> str:
        """Short label with the arguments."""
        return type(self).__name__ + "()"

    def validate(self, plant, role: str) -> None:
        """Raise ParameterError when the requirement does not apply to the plant or role."""
        if role == "objective" and not self.can_be_objective:
            raise ParameterError(f"objective = {self.name}: it can only be a constraint; "
                                 "allowed objectives: Hinf, RobustStability, Passivity, "
                                 "AddedDamping")
        if role == "constraint" and self.bound is None:
            raise ParameterError(f"constraints contain {self.name} without a bound; allowed: "
                                 "give the bound (e.g. at_least=...) or use it as the objective")

    def value(self, controller, plant) -> tuple[float, str]:
        """(re-checked value, method) for a controller on a plant (original units)."""
        raise NotImplementedError

    def check(self, controller, plant, role: str = "constraint") -> RequirementResult:
        """Re-check the requirement independently on a controller.

        Parameters
        ----------
        controller : control.StateSpace or Design
        plant : GeneralizedPlant
            The plant the controller was designed for (supplies the actuator and box).
        role : {"objective", "constraint"}

        Returns
        -------
        RequirementResult
        """
        val, method = self.value(as_controller(controller), plant)
        # an objective keeps only an optional bound the user gave (Hinf(at_most=...),
        # AddedDamping(at_least=...)); a margin's default does not bind its maximization
        keep = role == "constraint" or self.objective_keeps_bound
        bound = self.bound if keep else None
        slack = (MET_RTOL * max(1.0, abs(bound)) if self.met_atol is None and bound is not None
                 else self.met_atol)
        if bound is None:
            met = True
        elif self.sense == ">=":
            met = val >= bound - slack
        else:
            met = val <= bound + slack
        return RequirementResult(self.name, role, float(val), bound, bool(met), self.sense,
                                 self.unit, method)


def _box(plant, own: ActuatorUncertainty | None, who: str) -> ActuatorUncertainty:
    unc = own if own is not None else getattr(plant, "uncertainty", None)
    if unc is None:
        raise ParameterError(f"{who} needs an actuator-error box: the plant has no uncertainty "
                             "(a Controller 1 plant) and none was given; allowed: pass "
                             "uncertainty=hc.ActuatorUncertainty.fraction(actuator, 0.5, 0.5)")
    if not isinstance(unc, ActuatorUncertainty):
        raise TypeError(f"uncertainty must be an ActuatorUncertainty, got {type(unc).__name__}")
    return unc


def _actuator(plant, who: str):
    act = getattr(plant, "actuator", None)
    if act is None:
        raise ParameterError(f"{who} needs the actuator: the plant {plant.name!r} carries none "
                             "(a user plant); allowed: a plant from hc.generalized_plant")
    if plant.nmeas != 1 or plant.ncon != 1:
        raise ParameterError(f"{who} needs a SISO controller (1 measurement, 1 control); the "
                             f"plant has nmeas = {plant.nmeas}, ncon = {plant.ncon}")
    return act


class _BoxRequirement(Requirement):
    """A requirement over the actuator box (eq 10), with its own ``uncertainty`` field."""

    def validate(self, plant, role):
        """Needs an actuator, a box and a SISO plant."""
        super().validate(plant, role)
        _actuator(plant, self.name)
        self._box_of(plant)

    def _box_of(self, plant) -> ActuatorUncertainty:
        """The box: ``uncertainty`` when given, else the plant's."""
        return _box(plant, self.uncertainty, self.name)


@dataclass(frozen=True)
class Hinf(Requirement):
    """The paper's H-infinity level gamma = ||F_l(G, K)||_inf (eqs 15-18).

    Parameters
    ----------
    at_most : float, optional
        As a constraint: gamma <= at_most.
    """

    at_most: float | None = None
    unit = ""
    sense = "<="
    _bound_field = "at_most"
    objective_keeps_bound = True

    def __post_init__(self):
        if self.at_most is not None:
            object.__setattr__(self, "at_most", v.positive("Hinf at_most", self.at_most))

    @property
    def name(self):
        """Label."""
        return "Hinf()" if self.at_most is None else f"Hinf(at_most={self.at_most:g})"

    def value(self, controller, plant):
        """Certified gamma (:func:`hinf_casadi.certify`)."""
        return certify(plant, controller).gamma, "hinf_norm of the closed loop (certified)"


@dataclass(frozen=True)
class RobustStability(_BoxRequirement):
    """Exact robust stability margin alpha* over the actuator box (eq 10).

    Parameters
    ----------
    margin : float
        As a constraint: alpha* >= margin (1: the whole box).
    structure : optional
        Check on this structure (any form with a model that
        :func:`hinf_casadi.structures.as_structure` accepts) instead of the design
        model (actuator + virtual structure).
    uncertainty : ActuatorUncertainty, optional
        The box; default the plant's.
    """

    margin: float = 1.0
    structure: object = None
    uncertainty: ActuatorUncertainty | None = None
    unit = ""
    _bound_field = "margin"

    def __post_init__(self):
        object.__setattr__(self, "margin", v.positive("RobustStability margin", self.margin))
        if self.structure is not None:
            st = as_structure(self.structure)
            actual_system(st, ProofMassActuator.paper())  # validates: a model, SISO
            object.__setattr__(self, "structure", st)

    @property
    def name(self):
        """Label naming the model."""
        on = "" if self.structure is None else f", on the {describe_structure(self.structure)}"
        return f"RobustStability(margin={self.margin:g}{on})"

    def value(self, controller, plant):
        """alpha* by zero exclusion (:func:`hinf_casadi.robustness`)."""
        rep = robustness(controller, actuator=plant.actuator, uncertainty=self._box_of(plant),
                         structure=self.structure, grid=(3, 3), vs=plant.vs, refine=False,
                         progress=False)
        return rep.margin, f"robustness(): {rep.margin_method}, on the {rep.model}"


def _chain(dsp, who: str):
    """Validate a requirement's DSP chain (a Sampled with Tustin; stored as for_design())."""
    if dsp is None:
        return None
    from ..sampling import Sampled

    if not isinstance(dsp, Sampled):
        raise ParameterError(f"{who} dsp is a {type(dsp).__name__}; allowed: hc.Sampled(...) "
                             "or None")
    return dsp.for_design()


def _on_chain(dsp) -> str:
    return "" if dsp is None else f", on the implemented loop at fs = {dsp.fs:g} Hz"


@dataclass(frozen=True)
class Passivity(_BoxRequirement):
    """Passivity margin: beta* >= 1 means stable on every passive structure.

    Without a floor and a chain it is the exact beta* of :func:`hinf_casadi.passivity`
    (Re Z_a >= 0 at every frequency and D_K >= 0). With ``structure_damping_ns_per_m``
    > 0 or a DSP chain (``dsp``, set by ``hc.synthesize(..., dsp=...)``) it is the
    *floor* margin beta*_s: the largest box scaling at which, at every frequency,

        Re Z_a,impl(j w) >= -floor(f),   floor(f) = max(allowed(f), 0.5 N s/m),

    allowed(f) = ``structure_damping_ns_per_m`` at f >= ``above_hz`` (at every f when
    ``above_hz`` is None) and 0 below. 0.5 N s/m is
    :data:`~hinf_casadi.synthesis.implemented.FLOOR_TOL_NS_PER_M`, the tolerance of "passive"
    where the structure is assumed to bring no damping. Z_a,impl is the implemented
    loop's driving-point impedance (fundamental harmonic, K_eff = K_d(e^{j w T}) times
    the chain; :mod:`hinf_casadi.synthesis.implemented`); without a chain it is Z_a.
    The claim it supports: stable on every passive structure whose own driving-point
    damping Re Z_s(j w) is at least allowed(f) (the floor).

    Parameters
    ----------
    margin : float
        As a constraint: beta* (or beta*_s) >= margin.
    structure_damping_ns_per_m : float
        Driving-point damping (N s/m, >= 0) the structure is assumed to bring at
        f >= ``above_hz``: the deficit the implementation may have there.
    above_hz : float or None
        Where the structure damping is assumed (Hz, > 0); None: at every frequency.
    uncertainty : ActuatorUncertainty, optional
        The box; default the plant's.
    dsp : Sampled, optional
        Evaluate on the implemented loop of this chain (set by ``synthesize``'s ``dsp``).
    """

    margin: float = 1.0
    structure_damping_ns_per_m: float = 0.0
    above_hz: float | None = None
    uncertainty: ActuatorUncertainty | None = None
    dsp: object = None
    unit = ""
    _bound_field = "margin"

    def __post_init__(self):
        object.__setattr__(self, "margin", v.positive("Passivity margin", self.margin))
        d = v.finite("Passivity structure_damping_ns_per_m", self.structure_damping_ns_per_m)
        if d < 0:
            raise ParameterError(f"Passivity structure_damping_ns_per_m = {d!r} N s/m; allowed "
                                 "range: >= 0")
        object.__setattr__(self, "structure_damping_ns_per_m", float(d))
        if self.above_hz is not None:
            object.__setattr__(self, "above_hz",
                               v.positive("Passivity above_hz", self.above_hz, "Hz"))
        object.__setattr__(self, "dsp", _chain(self.dsp, "Passivity"))

    @property
    def floor(self) -> bool:
        """Whether the floor margin beta*_s applies (a floor or a chain)."""
        return self.dsp is not None or self.structure_damping_ns_per_m > 0

    @property
    def name(self):
        """Label."""
        extra = ""
        if self.structure_damping_ns_per_m > 0:
            where = "" if self.above_hz is None else f" above {self.above_hz:g} Hz"
            extra = f", floor {self.structure_damping_ns_per_m:g} N s/m{where}"
        return f"Passivity(margin={self.margin:g}{extra}{_on_chain(self.dsp)})"

    def floor_ns_per_m(self, frequency_hz) -> np.ndarray:
        """floor(f) in N s/m (class docstring)."""
        from .implemented import floor_ns_per_m

        return floor_ns_per_m(frequency_hz, self.structure_damping_ns_per_m, self.above_hz)

    def value(self, controller, plant):
        """beta* (:func:`hinf_casadi.passivity`), or beta*_s with a floor or a chain."""
        if not self.floor:
            rep = passivity(controller, actuator=plant.actuator, uncertainty=self._box_of(plant))
            return rep.margin, f"passivity(): {rep.method}"
        from .implemented import floor_margin

        A = controller_matrices(controller)[0]
        re_max = float(np.max(np.linalg.eigvals(A).real)) if A.size else -math.inf
        if re_max >= 0.0:
            # an unstable K (Tustin keeps the sign: K_d unstable too) is active whatever
            # Re Z_a says on the axis; the floor margin is 0
            return 0.0, ("floor margin beta*_s = 0: the controller is unstable (max Re pole "
                         f"{re_max:.4g} rad/s)")
        b, _ = floor_margin(controller, plant.actuator, self._box_of(plant), self.dsp,
                            self.structure_damping_ns_per_m, self.above_hz)
        if self.dsp is None:
            D = controller_matrices(controller)[3]
            if float(D[0, 0]) < -1e-9:
                b = 0.0        # an active negative mass at s -> infinity
        what = "implemented impedance (fundamental harmonic)" if self.dsp is not None \
            else "impedance"
        return b, (f"floor margin beta*_s: bisection on the box scaling, exact worst case over "
                   f"the box of the {what} on a dense grid with refined minima")


@dataclass(frozen=True)
class AddedDamping(_BoxRequirement):
    """Worst-case (over the box) damping Re Z_a(j w) the actuator adds in a band, N s/m.

    Parameters
    ----------
    band_hz : (float, float)
        Band in Hz; it must lie inside the design plant's valid band of eq (9).
    at_least : float, optional
        As a constraint: the minimum over the band is >= at_least (N s/m).
    uncertainty : ActuatorUncertainty, optional
        The box; default the plant's.
    dsp : Sampled, optional
        Evaluate on the implemented loop of this chain, Re Z_a,impl with
        K_eff = K_d(e^{j w T}) times the chain (set by ``synthesize``'s ``dsp``).
    """

    band_hz: tuple = DAMPING_BAND_HZ
    at_least: float | None = None
    uncertainty: ActuatorUncertainty | None = None
    dsp: object = None
    unit = "N s/m"
    _bound_field = "at_least"
    objective_keeps_bound = True

    def __post_init__(self):
        object.__setattr__(self, "band_hz", v.band_hz(self.band_hz))
        if self.at_least is not None:
            object.__setattr__(self, "at_least", v.finite("AddedDamping at_least",
                                                          self.at_least))
        object.__setattr__(self, "dsp", _chain(self.dsp, "AddedDamping"))

    @property
    def name(self):
        """Label."""
        f1, f2 = self.band_hz
        b = "" if self.at_least is None else f", at_least={self.at_least:g}"
        return f"AddedDamping(({f1:g}, {f2:g}) Hz{b}{_on_chain(self.dsp)})"

    def validate(self, plant, role):
        """Needs an actuator, a box, a SISO plant and a band inside eq (9)'s valid band."""
        super().validate(plant, role)
        if plant.vs is not None:
            lo, hi = valid_band(plant.actuator, plant.vs)
            f1, f2 = self.band_hz
            if f1 < lo or f2 > hi:
                raise ParameterError(
                    f"{self.name}: band_hz = ({f1:g}, {f2:g}) Hz; allowed: inside the valid "
                    f"band of eq (9) for this actuator and virtual structure, "
                    f"[{lo:.6g}, {hi:.6g}] Hz")

    def value(self, controller, plant):
        """Exact worst case over the box, minimum over the band with refinement."""
        if self.dsp is not None:
            from .implemented import band_minima

            val = band_minima(controller, plant.actuator, self._box_of(plant), self.band_hz,
                              self.dsp)[0][1]
            return val, ("implemented impedance (fundamental harmonic): closed-form minimum over "
                         "the box boundary, refined minimum over the band")
        val, _ = _band_minimum(controller, plant.actuator, self._box_of(plant), *self.band_hz)
        return val, "closed-form minimum over the box boundary, refined minimum over the band"


@dataclass(frozen=True)
class MaxPoleFrequency(Requirement):
    """Every controller pole has |p| / (2 pi) <= hz (e.g. a DSP's sample rate allows).

    Parameters
    ----------
    hz : float
        Bound in Hz (> 0).
    """

    hz: float = 1000.0
    unit = "Hz"
    sense = "<="
    can_be_objective = False
    _bound_field = "hz"

    def __post_init__(self):
        object.__setattr__(self, "hz", v.positive("MaxPoleFrequency hz", self.hz, "Hz"))

    @property
    def name(self):
        """Label."""
        return f"MaxPoleFrequency({self.hz:g} Hz)"

    def value(self, controller, plant):
        """Largest |p| / 2 pi over the controller's poles (0 for a static gain)."""
        A = controller_matrices(controller)[0]
        lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
        return float(np.max(np.abs(lam), initial=0.0)) / (2 * math.pi), "eigenvalues of A_K"


@dataclass(frozen=True)
class StrictlyProper(Requirement):
    """D_K = 0: no feed-through in the controller (value: max |D_K|, bound 0)."""

    unit = ""
    sense = "<="
    can_be_objective = False
    met_atol = 0.0

    @property
    def bound(self):
        """0."""
        return 0.0

    def value(self, controller, plant):
        """max |D_K|."""
        D = controller_matrices(controller)[3]
        return float(np.max(np.abs(D), initial=0.0)), "entries of D_K"


def check_requirements(controller, plant, objective=None, constraints=()) -> tuple:
    """Re-check an objective and constraints on a controller (tuple of RequirementResult).

    Parameters
    ----------
    controller : control.StateSpace or Design
    plant : GeneralizedPlant
    objective : Requirement, optional
    constraints : sequence of Requirement

    Returns
    -------
    tuple of RequirementResult
        The objective first (if any), then the constraints in order.
    """
    out = []
    if objective is not None:
        out.append(objective.check(controller, plant, "objective"))
    out += [c.check(controller, plant, "constraint") for c in constraints]
    return tuple(out)
