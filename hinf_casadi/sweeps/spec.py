"""The sweep specification: axes, their validation, the points, their keys and seeds (private).

A sweep is the Cartesian product of its axes (the last axis varies fastest,
like nested loops), each point completed by ``base`` and by the paper's
defaults. :class:`SweepSpec` validates everything before any design runs:
an unknown axis, an empty axis, a repeated value, a value out of range, and
combinations that do not make a plant (e.g. a virtual structure too close to
the actuator) or a requirement that does not apply raise
:class:`~hinf_casadi.ParameterError` naming the axis.

Zipped axes: a name joining several axis names with commas
(``"vs_mass,vs_stiffness"``) takes a list of tuples, one value per name, so
that values that belong together vary together.

Every point has a ``key`` (a hash of its coordinates) and, unless ``seed`` is
an axis or in ``base``, a synthesis seed derived from the sweep seed and its
coordinates: the same point gets the same seed whichever executor runs it and
in whatever order.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from .._version import __version__
from ..exceptions import AssumptionError, ParameterError

__all__ = ["SweepSpec", "DesignInputs", "AXES", "canon", "digest"]

#: the plant order with actuator uncertainty (8) bounds every order up front; without
#: uncertainty (the Controller 1 plant, 4 states) the per-plant check narrows it
_MAX_ORDER = 8

#: the paper's design (Table 1, Section 3.2): what an input not given takes
PAPER_DEFAULTS = {
    "order": None,
    "method": "auto",
    "Q": 0.32,
    "R": 1.4e4,
    "actuator_mass": 0.2013,
    "actuator_stiffness": 3518.0,
    "actuator_damping": 1.186,
    "vs_mass": 1e-5,
    "vs_stiffness": 7.0e5,
    "vs_damping": 0.0,
    "uncertainty_stiffness": 0.5,
    "uncertainty_damping": 0.5,
}

#: requirement levels and what they become (a constraint of synthesize)
REQUIREMENT_AXES = ("hinf_at_most", "robust_margin", "passivity_margin", "damping_at_least",
                    "max_pole_hz", "strictly_proper")

_METHODS = ("auto", "riccati", "lmi", "casadi")
_OBJECTIVES = ("Hinf", "RobustStability", "Passivity", "AddedDamping")


# --------------------------------------------------------------------------- canonical form


def canon(x):
    """A JSON-able canonical form of a value (exact floats; used for keys, hashes, seeds)."""
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else repr(x)
    if isinstance(x, Mapping):
        return {str(k): canon(x[k]) for k in sorted(x, key=str)}
    if isinstance(x, (list, tuple)):
        return [canon(i) for i in x]
    if isinstance(x, np.ndarray):
        return {"ndarray": hashlib.blake2b(np.ascontiguousarray(x, dtype=float).tobytes(),
                                           digest_size=16).hexdigest(), "shape": list(x.shape)}
    if hasattr(x, "system") and type(x).__name__ == "ModelStructure":
        return canon(x.system)   # a wrapped model hashes as the model itself
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {"type": type(x).__qualname__,
                **{f.name: canon(getattr(x, f.name)) for f in dataclasses.fields(x)}}
    try:
        import control as ct

        if isinstance(x, ct.StateSpace):
            return {"StateSpace": [canon(np.asarray(M, dtype=float))
                                   for M in (x.A, x.B, x.C, x.D)]}
    except ImportError:  # pragma: no cover - control is a dependency
        pass
    if callable(x):
        return {"callable": f"{getattr(x, '__module__', '?')}.{getattr(x, '__qualname__', x)}"}
    return {"repr": repr(x)}


def digest(obj, size: int = 16) -> str:
    """Hex blake2b digest of the canonical JSON of ``obj``."""
    text = json.dumps(canon(obj), sort_keys=True, separators=(",", ":"))
    return hashlib.blake2b(text.encode("utf-8"), digest_size=size).hexdigest()


# --------------------------------------------------------------------------- axis checks


def _order(name, x):
    if x is None or (isinstance(x, str) and x.strip().lower() == "full"):
        return None
    return v.integer(name, x, 0, _MAX_ORDER)


def _method(name, x):
    if x not in _METHODS:
        raise ParameterError(f"{name} = {x!r}; allowed: {', '.join(map(repr, _METHODS))}")
    return x


def _pos(unit):
    return lambda name, x: v.positive(name, x, unit)


def _nonneg(unit):
    return lambda name, x: v.nonnegative(name, x, unit)


def _fraction(name, x):
    return v.in_range(name, x, 0.0, 1.0, hi_open=True)


def _seed(name, x):
    return v.integer(name, x, 0, None)


def _bool(name, x):
    if not isinstance(x, (bool, np.bool_)):
        raise ParameterError(f"{name} = {x!r}; allowed: true or false")
    return bool(x)


def _band(name, x):
    try:
        return v.band_hz(x)
    except ParameterError as exc:
        raise ParameterError(f"{name}: {exc}") from None


def _objective(name, x):
    from ..synthesis.requirements import Requirement

    if x is None:
        return None
    if isinstance(x, str):
        for cand in _OBJECTIVES:
            if x.strip().lower() == cand.lower():
                return cand
        raise ParameterError(f"{name} = {x!r}; allowed: None or one of "
                             f"{', '.join(_OBJECTIVES)} (or a requirement object)")
    if isinstance(x, Requirement):
        if not x.can_be_objective:
            raise ParameterError(f"{name} = {x.name}; it can only be a constraint; allowed "
                                 f"objectives: {', '.join(_OBJECTIVES)}")
        return x
    raise ParameterError(f"{name} = {x!r}; allowed: None, a name ({', '.join(_OBJECTIVES)}) "
                         "or a requirement object such as hc.AddedDamping((100, 1000))")


@dataclass(frozen=True)
class _Axis:
    """One sweepable input: its column type, its check and what it means."""

    kind: str                        # column type: "int", "float", "str", "bool"
    check: Callable                  # check(name, value) -> canonical value
    doc: str


#: every input a sweep can vary (axes) or fix (base)
AXES: dict[str, _Axis] = {
    "order": _Axis("int", _order, "controller order: an integer (fixed order, CasADi) or "
                   "None/'full' (full order)"),
    "method": _Axis("str", _method, "synthesis method: 'auto', 'riccati', 'lmi', 'casadi'"),
    "Q": _Axis("float", _pos("s^2/m"), "weight on the virtual-structure acceleration, > 0"),
    "R": _Axis("float", _pos("1/N"), "weight on the control force, > 0"),
    "actuator_mass": _Axis("float", _pos("kg"), "m_0 of the nominal actuator"),
    "actuator_stiffness": _Axis("float", _pos("N/m"), "k_0 of the nominal actuator"),
    "actuator_damping": _Axis("float", _nonneg("N s/m"), "c_0 of the nominal actuator"),
    "vs_mass": _Axis("float", _pos("kg"), "m_v of the virtual structure"),
    "vs_stiffness": _Axis("float", _pos("N/m"), "k_v of the virtual structure"),
    "vs_damping": _Axis("float", _nonneg("N s/m"), "c_v (0 for the Controller 2 plant)"),
    "uncertainty": _Axis("float", _fraction, "k_e / k_0 = c_e / c_0 designed for, in [0, 1); "
                         "0 = the Controller 1 plant (no uncertainty channels)"),
    "uncertainty_stiffness": _Axis("float", _fraction, "k_e / k_0 designed for, in [0, 1)"),
    "uncertainty_damping": _Axis("float", _fraction, "c_e / c_0 designed for, in [0, 1)"),
    "seed": _Axis("int", _seed, "synthesis seed (default: derived from the point)"),
    "objective": _Axis("str", _objective, "objective of synthesize (None: gamma)"),
    "band": _Axis("str", _band, "band (Hz) of AddedDamping objectives and of damping_at_least"),
    "hinf_at_most": _Axis("float", _pos(""), "constraint Hinf(at_most=...)"),
    "robust_margin": _Axis("float", _pos(""), "constraint RobustStability(margin=...)"),
    "passivity_margin": _Axis("float", _pos(""), "constraint Passivity(margin=...)"),
    "damping_at_least": _Axis("float", lambda n, x: v.finite(n, x),
                              "constraint AddedDamping(band, at_least=...) in N s/m"),
    "max_pole_hz": _Axis("float", _pos("Hz"), "constraint MaxPoleFrequency(hz)"),
    "strictly_proper": _Axis("bool", _bool, "constraint StrictlyProper() when true"),
}

#: ``base`` only (not an axis): keyword options passed to synthesize
BASE_ONLY = ("options",)

#: the input columns every row has, in this order (then the other axes and base names)
INPUT_COLUMNS = ("order", "method", "Q", "R", "actuator_mass", "actuator_stiffness",
                 "actuator_damping", "vs_mass", "vs_stiffness", "vs_damping",
                 "uncertainty_stiffness", "uncertainty_damping", "seed", "objective",
                 "constraints")

_PLANT_INPUTS = ("Q", "R", "actuator_mass", "actuator_stiffness", "actuator_damping",
                 "vs_mass", "vs_stiffness", "vs_damping", "uncertainty", "uncertainty_stiffness",
                 "uncertainty_damping")


def _check_value(where: str, name: str, x):
    try:
        return AXES[name].check(name, x)
    except ParameterError as exc:
        raise ParameterError(f"{where} {name!r}: {exc}") from None


def _label(x) -> str | None:
    """Row value of an object-valued input (band, requirement)."""
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, tuple) and len(x) == 2 and all(isinstance(i, float) for i in x):
        return f"{x[0]:g}-{x[1]:g} Hz"
    return getattr(x, "name", repr(x))


# --------------------------------------------------------------------------- one design


@dataclass(frozen=True)
class DesignInputs:
    """Everything one design needs (picklable; built by :meth:`SweepSpec.design`)."""

    order: int | None
    method: str
    Q: float
    R: float
    actuator: tuple            # (m_0, k_0, c_0)
    vs: tuple                  # (m_v, k_v, c_v)
    uncertainty: tuple | None  # (k_e / k_0, c_e / c_0), None: Controller 1 plant
    seed: int
    objective: object          # Requirement or None
    constraints: tuple         # of Requirement
    options: tuple             # sorted (name, value) items for synthesize

    @property
    def plant_key(self) -> tuple:
        """What the generalized plant depends on (designs sharing it share its cache)."""
        return (self.actuator, self.vs, self.uncertainty, self.Q, self.R)

    def build_plant(self):
        """The generalized plant of eqs (15)-(18)."""
        from ..models import ProofMassActuator, VirtualStructure
        from ..plant import generalized_plant
        from ..uncertainty import ActuatorUncertainty

        act = ProofMassActuator(*self.actuator)
        vs = VirtualStructure(*self.vs)
        unc = None if self.uncertainty is None else ActuatorUncertainty.fraction(
            act, *self.uncertainty)
        return generalized_plant(act, vs, unc, Q=self.Q, R=self.R)

    def synthesize_kwargs(self) -> dict:
        """Keyword arguments of :func:`hinf_casadi.synthesize` besides the plant."""
        kw = dict(self.options)
        kw.update(order=self.order, method=self.method, seed=self.seed)
        if self.objective is not None:
            kw["objective"] = self.objective
        if self.constraints:
            kw["constraints"] = list(self.constraints)
        return kw


def synthesize_takes_requirements() -> bool:
    """Whether this hinf_casadi's synthesize accepts ``objective=`` and ``constraints=``."""
    from ..synthesis import synthesize

    params = inspect.signature(synthesize).parameters
    return "objective" in params and "constraints" in params


# --------------------------------------------------------------------------- the spec


class SweepSpec:
    """A validated sweep: axes, base, requirements, checks and seed (see the module docstring).

    Parameters
    ----------
    axes : dict
        ``{name: [values]}``; names from :data:`AXES` or comma-joined names (zipped).
    base : dict or None
        Fixed inputs (names from :data:`AXES`, plus ``options``: a dict of synthesize
        keyword options).
    objective : Requirement, str or None
        Objective of every design (unless ``objective`` is an axis).
    constraints : sequence of Requirement
        Constraints of every design (axis requirement levels are added to them).
    checks : SweepChecks
        What is computed for each design.
    seed : int
        Sweep seed: derives the points' synthesis seeds and the survey's structures.
    """

    def __init__(self, axes, base=None, objective=None, constraints=(), checks=None, seed=0):
        from .checks import SweepChecks

        self.seed = v.integer("seed", seed, 0, None)
        self.checks = checks if checks is not None else SweepChecks()
        if not isinstance(self.checks, SweepChecks):
            raise TypeError(f"checks must be a SweepChecks, got {type(self.checks).__name__}")
        self.axes = self._axes(axes)               # {label: (names, [values as tuples])}
        self.base = self._base(base)
        self.objective = _objective("objective", objective) if objective is not None else None
        self.constraints = self._constraints(constraints)
        self._conflicts()
        names = [n for label in self.axes for n in self.axes[label][0]]
        self.axis_names = tuple(names)
        self.sizes = tuple(len(vals) for _, vals in self.axes.values())
        self.n_points = int(np.prod(self.sizes, dtype=np.int64)) if self.sizes else 1
        extra = [n for n in (*names, *self.base) if n not in INPUT_COLUMNS
                 and n not in BASE_ONLY and n not in ("uncertainty",)]
        if "uncertainty" in names or "uncertainty" in self.base:
            extra.insert(0, "uncertainty")
        self.input_columns = (*INPUT_COLUMNS, *dict.fromkeys(extra))
        self._validate_requirements_supported()
        self._validate_plants()

    # -- construction ------------------------------------------------------------------------

    @staticmethod
    def _axes(axes) -> dict:
        if not isinstance(axes, Mapping):
            raise ParameterError(f"axes = {axes!r}; allowed: a dict {{name: [values]}} with "
                                 f"names from {sorted(AXES)}")
        out, seen = {}, set()
        for label, values in axes.items():
            if not isinstance(label, str):
                raise ParameterError(f"axis name {label!r}; allowed: a string, one of "
                                     f"{sorted(AXES)}")
            names = tuple(n.strip() for n in label.split(","))
            for n in names:
                if n in BASE_ONLY:
                    raise ParameterError(f"axis {label!r}: {n!r} can only be given in base")
                if n not in AXES:
                    raise ParameterError(f"unknown axis {n!r}; allowed: {sorted(AXES)} (or "
                                         "several joined by commas, zipped)")
                if n in seen:
                    raise ParameterError(f"axis {n!r} is given twice")
                seen.add(n)
            if isinstance(values, (str, bytes, Mapping)) or not hasattr(values, "__iter__"):
                raise ParameterError(f"axis {label!r} = {values!r}; allowed: a list of values")
            values = list(values)
            if not values:
                raise ParameterError(f"axis {label!r} is empty; allowed: a non-empty list")
            checked = []
            for x in values:
                if len(names) > 1:
                    if isinstance(x, (str, bytes)) or not hasattr(x, "__len__") \
                            or len(x) != len(names):
                        raise ParameterError(f"axis {label!r}: value {x!r}; allowed: a "
                                             f"sequence of {len(names)} values ({label})")
                    checked.append(tuple(_check_value("axis", n, xi)
                                         for n, xi in zip(names, x, strict=True)))
                else:
                    checked.append((_check_value("axis", names[0], x),))
            keys = [digest(c) for c in checked]
            if len(set(keys)) != len(keys):
                dup = next(checked[i] for i, k in enumerate(keys) if keys.index(k) != i)
                shown = dup[0] if len(names) == 1 else dup
                text = repr(shown) if shown is None or isinstance(shown, (int, float, tuple)) \
                    else _label(shown)
                raise ParameterError(f"axis {label!r} has the value {text} more than once "
                                     "(each point would be computed twice)")
            out[label] = (names, checked)
        return out

    def _base(self, base) -> dict:
        if base is None:
            return {}
        if not isinstance(base, Mapping):
            raise ParameterError(f"base = {base!r}; allowed: a dict {{name: value}}")
        out = {}
        axis_names = {n for names, _ in self.axes.values() for n in names}
        for name, x in base.items():
            if name == "options":
                if not isinstance(x, Mapping) or not all(isinstance(k, str) for k in x):
                    raise ParameterError(f"base 'options' = {x!r}; allowed: a dict of "
                                         "synthesize keyword options")
                reserved = {"order", "method", "seed", "objective", "constraints", "plant"}
                bad = sorted(reserved & set(x))
                if bad:
                    raise ParameterError(f"base 'options' contains {bad}; allowed: other "
                                         "synthesize options (give these as axes or base)")
                out[name] = dict(x)
                continue
            if name not in AXES:
                raise ParameterError(f"unknown base input {name!r}; allowed: "
                                     f"{sorted(AXES) + list(BASE_ONLY)}")
            if name in axis_names:
                raise ParameterError(f"{name!r} is both an axis and in base; allowed: one")
            out[name] = _check_value("base", name, x)
        return out

    def _constraints(self, constraints) -> tuple:
        from ..synthesis.requirements import Requirement

        if constraints is None:
            return ()
        if isinstance(constraints, Requirement):
            constraints = (constraints,)
        out = tuple(constraints)
        for c in out:
            if not isinstance(c, Requirement):
                raise ParameterError(f"constraints contain {c!r}; allowed: requirement objects "
                                     "(hc.Passivity(), hc.RobustStability(1.0), ...)")
        return out

    def _conflicts(self) -> None:
        given = set(self.base) | {n for names, _ in self.axes.values() for n in names}
        both = given & {"uncertainty_stiffness", "uncertainty_damping"}
        if "uncertainty" in given and both:
            raise ParameterError(f"'uncertainty' sets both fractions; it cannot be combined "
                                 f"with {sorted(both)}")
        if "objective" in given and self.objective is not None:
            raise ParameterError("objective is given both to sweep() and as an axis/base input")

    # -- points ------------------------------------------------------------------------------

    def coordinates(self, index: int) -> dict:
        """``{name: value}`` of the axes at point ``index`` (product order, last axis fastest)."""
        if not 0 <= index < self.n_points:
            raise IndexError(index)
        out = {}
        rest = int(index)
        for (names, values), size in zip(reversed(self.axes.values()), reversed(self.sizes),
                                         strict=True):
            rest, r = divmod(rest, size)
            out.update(zip(names, values[r], strict=True))
        return {n: out[n] for n in self.axis_names}

    def key(self, coords: dict) -> str:
        """The point's identity: a hash of its coordinates."""
        return digest([[n, coords[n]] for n in self.axis_names])

    def derived_seed(self, coords: dict) -> int:
        """Synthesis seed from the sweep seed and the coordinates (not the execution order)."""
        h = digest([self.seed, [[n, coords[n]] for n in self.axis_names]], size=8)
        return int(h, 16) % (2 ** 32)

    def inputs(self, coords: dict) -> dict:
        """Every input of the point: the axes, then base, then the paper's defaults."""
        x = dict(PAPER_DEFAULTS)
        x.update({k: val for k, val in self.base.items() if k != "options"})
        x.update(coords)
        if "uncertainty" in x:
            x["uncertainty_stiffness"] = x["uncertainty_damping"] = x["uncertainty"]
        if "seed" not in x:
            x["seed"] = self.derived_seed(coords)
        if x.get("objective") is None and self.objective is not None:
            x["objective"] = self.objective
        return x

    def _requirements(self, x: dict) -> tuple:
        """(objective, constraints) of a point's inputs."""
        from ..synthesis import requirements as rq

        band = x.get("band", (100.0, 1000.0))
        obj = x.get("objective")
        if isinstance(obj, str):
            obj = rq.AddedDamping(band) if obj == "AddedDamping" else getattr(rq, obj)()
        cons = list(self.constraints)
        if x.get("hinf_at_most") is not None:
            cons.append(rq.Hinf(at_most=x["hinf_at_most"]))
        if x.get("robust_margin") is not None:
            cons.append(rq.RobustStability(margin=x["robust_margin"]))
        if x.get("passivity_margin") is not None:
            cons.append(rq.Passivity(margin=x["passivity_margin"]))
        if x.get("damping_at_least") is not None:
            cons.append(rq.AddedDamping(band, at_least=x["damping_at_least"]))
        if x.get("max_pole_hz") is not None:
            cons.append(rq.MaxPoleFrequency(x["max_pole_hz"]))
        if x.get("strictly_proper"):
            cons.append(rq.StrictlyProper())
        return obj, tuple(cons)

    def design(self, x: dict) -> DesignInputs:
        """The :class:`DesignInputs` of a point's inputs (see :meth:`inputs`)."""
        obj, cons = self._requirements(x)
        fk, fc = x["uncertainty_stiffness"], x["uncertainty_damping"]
        opts = self.base.get("options", {})
        return DesignInputs(
            order=x["order"], method=x["method"], Q=x["Q"], R=x["R"],
            actuator=(x["actuator_mass"], x["actuator_stiffness"], x["actuator_damping"]),
            vs=(x["vs_mass"], x["vs_stiffness"], x["vs_damping"]),
            uncertainty=None if fk == 0 and fc == 0 else (fk, fc), seed=int(x["seed"]),
            objective=obj, constraints=cons,
            options=tuple(sorted(opts.items())))

    def row_inputs(self, x: dict, d: DesignInputs) -> dict:
        """The input columns of a point's row (plain values; objects by their label)."""
        out = {}
        for c in self.input_columns:
            if c == "objective":
                out[c] = _label(d.objective)
            elif c == "constraints":
                out[c] = "; ".join(r.name for r in d.constraints)
            else:
                out[c] = _label(x.get(c)) if c in ("band",) else x.get(c)
        return out

    # -- validation of combinations ----------------------------------------------------------

    def _validate_requirements_supported(self) -> None:
        given = set(self.base) | set(self.axis_names)
        uses = bool(self.constraints) or self.objective is not None or bool(
            given & {"objective", *REQUIREMENT_AXES})
        if uses and not synthesize_takes_requirements():
            what = sorted(given & {"objective", *REQUIREMENT_AXES}) or ["objective/constraints"]
            raise ParameterError(f"{', '.join(what)}: this hinf_casadi's synthesize does not "
                                 "take objective= and constraints= yet (requirement-based "
                                 "synthesis); allowed: the default objective only")

    def _validate_plants(self) -> None:
        """Build every distinct plant once (and check order and requirements on it)."""
        from ..synthesis.requirements import Requirement

        plant_axes = [label for label, (names, _) in self.axes.items()
                      if set(names) & set(_PLANT_INPUTS)]
        other = [label for label in self.axes if label not in plant_axes]
        sub = [len(self.axes[label][1]) for label in plant_axes]
        seen_req = set()
        for flat in range(int(np.prod(sub, dtype=np.int64)) if sub else 1):
            coords, rest = {}, flat
            for label, size in zip(reversed(plant_axes), reversed(sub), strict=True):
                rest, r = divmod(rest, size)
                coords.update(zip(self.axes[label][0], self.axes[label][1][r], strict=True))
            first = {}
            for label in other:
                first.update(zip(self.axes[label][0], self.axes[label][1][0], strict=True))
            x = self.inputs({**first, **coords})
            d = self.design(x)
            where = ", ".join(f"{n} = {coords[n]!r}" for n in coords) or "the base design"
            try:
                plant = d.build_plant()
            except (ParameterError, AssumptionError, TypeError) as exc:
                named = [label for label in plant_axes] or ["base"]
                raise ParameterError(f"axes {named}: at {where}: {exc}") from None
            self._validate_orders(plant, where)
            # requirements: every distinct one that occurs, on this plant
            for label in other or [None]:
                vals = self.axes[label][1] if label is not None else [None]
                for val in vals:
                    xx = dict(x)
                    if label is not None:
                        xx.update(zip(self.axes[label][0], val, strict=True))
                    obj, cons = self._requirements(xx)
                    for role, req in [("objective", obj)] + [("constraint", c) for c in cons]:
                        if not isinstance(req, Requirement):
                            continue
                        rk = (id(plant), role, digest(req))
                        if rk in seen_req:
                            continue
                        seen_req.add(rk)
                        try:
                            req.validate(plant, role)
                        except (ParameterError, TypeError) as exc:
                            name = label or "requirements"
                            raise ParameterError(f"axis {name!r}: at {where}: {exc}") from None

    def _validate_orders(self, plant, where: str) -> None:
        orders = [self.base["order"]] if "order" in self.base else [PAPER_DEFAULTS["order"]]
        label = next((lb for lb, (names, _) in self.axes.items() if "order" in names), None)
        if label is not None:
            i = self.axes[label][0].index("order")
            orders = [val[i] for val in self.axes[label][1]]
        given = set(self.base) | set(self.axis_names)
        if None in orders and (self.constraints or self.objective is not None
                               or given & {"objective", *REQUIREMENT_AXES}):
            raise ParameterError(f"{'axis' if label else 'base'} 'order': full order (None) "
                                 "with an objective or constraints; allowed: integer orders "
                                 "(requirement-based synthesis is fixed-order)")
        for k in orders:
            if k is not None and k > plant.nstates:
                raise ParameterError(f"axis 'order': order = {k} at {where}; allowed range: "
                                     f"[0, {plant.nstates}] (the plant order)")

    def columns(self) -> list:
        """``[(column, type)]`` of the rows: point, key, inputs, figures, checks, timing."""
        from .worker import OUTPUT_COLUMNS, RUN_COLUMNS

        cols = [("point", "int"), ("key", "str")]
        for c in self.input_columns:
            cols.append((c, "str" if c in ("objective", "constraints", "band")
                         else AXES[c].kind))
        cols += list(OUTPUT_COLUMNS) + list(self.checks.columns())
        cols += list(RUN_COLUMNS)
        names = [c for c, _ in cols]
        if len(set(names)) != len(names):  # pragma: no cover - names are disjoint by design
            raise ParameterError(f"columns repeat a name: {names}")
        return cols

    # -- identity ----------------------------------------------------------------------------

    def describe(self) -> dict:
        """JSON-able description (stored in a checkpoint's manifest)."""
        return {
            "axes": {label: [list(c) for c in canon(vals)]
                     for label, (_, vals) in self.axes.items()},
            "base": canon(self.base),
            "objective": canon(self.objective),
            "constraints": canon(self.constraints),
            "checks": canon(self.checks),
            "seed": self.seed,
        }

    def fingerprint(self) -> str:
        """Hash of everything that fixes the rows (a checkpoint belongs to one fingerprint)."""
        return digest(self.describe())

    @property
    def version(self) -> str:
        """The hinf_casadi version computing the rows."""
        return __version__
