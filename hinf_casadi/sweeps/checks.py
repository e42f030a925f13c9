"""What a sweep computes for each design: :class:`SweepChecks` and custom :class:`SweepCheck`.

Every figure is computed by the package's own public functions on the
design's controller, for the design's nominal actuator and a fixed *check
box* (default the paper's +-50 %, eq 10) that does not depend on the
uncertainty the design assumed, so rows of a sweep over ``uncertainty`` are
comparable:

=====================================  ===================================================
column                                 computed by
=====================================  ===================================================
``alpha_<structure>``                  ``robustness(d, act, box, structure, grid=(3, 3),
                                       refine=False).margin`` (exact alpha*)
``alpha_design``                       ``robustness(d, act, box, grid=3, vs=vs).margin``
                                       (the design model, actuator + virtual structure)
``beta``                               ``passivity(d, act, box).margin`` (exact beta*)
``min_added_damping``                  ``passivity(d, act, box).min_added_damping(band_hz)``
``<structure>_reduction_db_<err>``     ``peak_reduction(structure, act.with_errors(erk,
                                       erc), d).reduction_db`` (at the open-loop peak)
``<structure>_p2p_db_<err>``           the same call's ``peak_to_peak_db`` (honest figure)
``n_unstable``, ``n_loops``            ``stability_survey(d, act, box,
                                       random_chain_structures(survey, seed))``
=====================================  ===================================================

``<err>`` names the actuator error, e.g. ``k0_c0`` and ``k+50_c-50`` for
(ErK, ErC) = (0, 0) and (+50 %, -50 %), the paper's Table 2. The default
structures are the paper's SDOF object (``sdof``); the plate twin of Section
5 (``plate``) joins them with ``SweepChecks(plate=True)`` (:func:`default_structures`
is the hook). The survey's random passive structures are the same for every point
of a sweep (drawn from the sweep seed): designs are compared on common
random structures.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field

from .. import _validate as v
from ..analysis import peak_reduction, stability_survey
from ..exceptions import ParameterError
from ..models import CONTROL_BAND_HZ, DAMPING_BAND_HZ
from ..robust import passivity, robustness
from ..structures import PlateStructure, SDOFStructure, as_structure, random_chain_structures
from ..uncertainty import ActuatorUncertainty

__all__ = ["SweepChecks", "SweepCheck", "CheckContext", "default_structures", "error_tag"]

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def _plate_twin():
    """The plate twin of Section 5 (:meth:`PlateStructure.paper`).

    :data:`PLATE_BY_DEFAULT` makes it a default structure (``plate``) of every sweep;
    ``SweepChecks(plate=True)`` adds it to one.
    """
    return PlateStructure.paper()


#: check the plate twin by default too (it doubles the time of the checks)
PLATE_BY_DEFAULT = False


def default_structures(plate: bool | None = None) -> tuple:
    """The checked structures: ``("sdof", SDOFStructure.paper())`` (+ ``("plate", twin)``).

    Parameters
    ----------
    plate : bool or None
        Add the plate twin (:func:`_plate_twin`); ``None``: :data:`PLATE_BY_DEFAULT`.

    Returns
    -------
    tuple of (str, structure)

    """
    out = [("sdof", SDOFStructure.paper())]
    if PLATE_BY_DEFAULT if plate is None else plate:
        out.append(("plate", _plate_twin()))
    return tuple(out)


def error_tag(erk: float, erc: float) -> str:
    """Column suffix of an actuator error: ``k0_c0``, ``k+50_c-50``.

    Parameters
    ----------
    erk, erc : float
        Stiffness and damping error fractions (ErK, ErC).

    Returns
    -------
    str
    """
    def pct(x):
        p = 100.0 * x
        s = f"{p:+.6g}" if p else "0"
        return s.replace(".", "p")

    return f"k{pct(erk)}_c{pct(erc)}"


@dataclass(frozen=True)
class CheckContext:
    """What a custom check receives besides the design.

    Attributes
    ----------
    actuator : ProofMassActuator
        The design's nominal actuator.
    vs : VirtualStructure
        Its virtual structure.
    uncertainty : ActuatorUncertainty
        The check box.
    plant : GeneralizedPlant
        The plant the design was synthesized for.
    inputs : dict
        The row's input columns.
    """

    actuator: object
    vs: object
    uncertainty: object
    plant: object
    inputs: dict


@dataclass(frozen=True)
class SweepCheck:
    """A custom per-design check: ``func(design, context) -> {column: float}``.

    Parameters
    ----------
    name : str
        Short name (lower case, digits, ``_``).
    func : callable
        ``func(design, context)`` with a :class:`~hinf_casadi.Design` and a
        :class:`CheckContext`; returns a dict whose keys are among ``columns``
        (missing ones are NaN). It must be picklable (a module-level function)
        to run on processes or a Dask cluster.
    columns : tuple of str
        The float columns it fills.
    """

    name: str
    func: Callable
    columns: tuple = ()

    def __post_init__(self):
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ParameterError(f"SweepCheck name = {self.name!r}; allowed: lower-case "
                                 "letters, digits and '_', starting with a letter")
        if not callable(self.func):
            raise ParameterError(f"SweepCheck {self.name!r}: func = {self.func!r}; allowed: "
                                 "a callable func(design, context) -> dict")
        cols = (self.columns,) if isinstance(self.columns, str) else tuple(self.columns)
        if not cols or not all(isinstance(c, str) and _NAME.match(c) for c in cols):
            raise ParameterError(f"SweepCheck {self.name!r}: columns = {self.columns!r}; "
                                 "allowed: a non-empty tuple of lower-case names")
        object.__setattr__(self, "columns", cols)


@dataclass(frozen=True)
class SweepChecks:
    """Which figures a sweep computes for each design (see the module docstring).

    Parameters
    ----------
    robustness : bool
        alpha* on each structure and on the design model (exact, zero exclusion).
    passivity : bool
        beta* and the minimum worst-case added damping in ``band_hz``.
    reductions : bool
        Peak reductions on each structure at each actuator error of ``errors``.
    survey : int
        Number of random passive chain structures of the Monte-Carlo stability
        survey (each with the 3 x 3 corners/edges/centre of the check box); 0 = off.
    band_hz : (float, float)
        Band of the minimum added damping (default 100-1000 Hz).
    box : (float, float)
        The check box as fractions (k_e / k_0, c_e / c_0) of the design's
        nominal actuator (default the paper's +-50 %).
    errors : tuple of (float, float)
        Actuator errors (ErK, ErC) of the reductions (default (0, 0) and
        (+0.5, -0.5), the paper's Table 2).
    reduction_band_hz : (float, float)
        Band of :func:`~hinf_casadi.peak_reduction` (default 50-1000 Hz).
    structures : tuple of (str, structure) or None
        Named structures, any form :func:`hinf_casadi.structures.as_structure`
        accepts (force -> acceleration at the actuator point; measured data give the
        data-based figures); ``None``: :func:`default_structures`.
    plate : bool
        With ``structures=None``: add the plate twin (``plate``) to the SDOF object.
    extra : tuple of SweepCheck
        Custom checks.
    """

    robustness: bool = True
    passivity: bool = True
    reductions: bool = True
    survey: int = 20
    band_hz: tuple = DAMPING_BAND_HZ
    box: tuple = (0.5, 0.5)
    errors: tuple = ((0.0, 0.0), (0.5, -0.5))
    reduction_band_hz: tuple = CONTROL_BAND_HZ
    structures: tuple | None = None
    plate: bool = False
    extra: tuple = field(default_factory=tuple)

    def __post_init__(self):
        for name in ("robustness", "passivity", "reductions", "plate"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"checks {name} = {getattr(self, name)!r}; allowed: "
                                     "True or False")
        object.__setattr__(self, "survey", v.integer("checks survey", self.survey, 0, None))
        object.__setattr__(self, "band_hz", v.band_hz(self.band_hz))
        object.__setattr__(self, "reduction_band_hz", v.band_hz(self.reduction_band_hz))
        try:
            fk, fc = self.box
        except (TypeError, ValueError):
            raise ParameterError(f"checks box = {self.box!r}; allowed: (k_e / k_0, c_e / c_0)") \
                from None
        object.__setattr__(self, "box", (
            v.in_range("checks box[0] (k_e / k_0)", fk, 0.0, 1.0, hi_open=True),
            v.in_range("checks box[1] (c_e / c_0)", fc, 0.0, 1.0, hi_open=True)))
        if self.box == (0.0, 0.0) and (self.robustness or self.passivity or self.survey):
            raise ParameterError("checks box = (0, 0); allowed: a box with some error")
        errs = []
        for e in self.errors:
            try:
                erk, erc = e
            except (TypeError, ValueError):
                raise ParameterError(f"checks errors contain {e!r}; allowed: (ErK, ErC) "
                                     "fractions") from None
            errs.append((v.in_range("checks errors ErK", erk, -1.0, math.inf, lo_open=True),
                         v.in_range("checks errors ErC", erc, -1.0, math.inf)))
        if len({error_tag(*e) for e in errs}) != len(errs):
            raise ParameterError(f"checks errors = {self.errors!r} repeat an error")
        object.__setattr__(self, "errors", tuple(errs))
        sts = default_structures(self.plate or None) if self.structures is None \
            else tuple(self.structures)
        names, checked = [], []
        for item in sts:
            try:
                name, st = item
            except (TypeError, ValueError):
                raise ParameterError(f"checks structures contain {item!r}; allowed: "
                                     "(name, structure) pairs") from None
            if not isinstance(name, str) or not _NAME.match(name) or name == "design":
                raise ParameterError(f"checks structure name {name!r}; allowed: lower-case "
                                     "letters, digits, '_' (not 'design')")
            try:
                st = as_structure(st)
            except (TypeError, ParameterError) as exc:
                raise ParameterError(f"checks structure {name!r}: {exc}") from None
            if st is None:
                raise ParameterError(f"checks structure {name!r} is None; allowed: a structure "
                                     "(the design model is always checked, as 'design')")
            names.append(name)
            checked.append((name, st))
        if len(set(names)) != len(names):
            raise ParameterError(f"checks structures repeat a name: {names}")
        object.__setattr__(self, "structures", tuple(checked))
        extra = (self.extra,) if isinstance(self.extra, SweepCheck) else tuple(self.extra)
        for e in extra:
            if not isinstance(e, SweepCheck):
                raise ParameterError(f"checks extra contain {e!r}; allowed: SweepCheck objects")
        object.__setattr__(self, "extra", extra)
        cols = [c for c, _ in self.columns()]
        if len(set(cols)) != len(cols):
            raise ParameterError(f"checks give a column twice: {sorted(cols)}")

    @classmethod
    def none(cls) -> SweepChecks:
        """No checks: synthesis only (gamma, stability, order, status, timing).

        Returns
        -------
        SweepChecks
        """
        return cls(robustness=False, passivity=False, reductions=False, survey=0)

    @classmethod
    def coerce(cls, checks) -> SweepChecks:
        """``None`` (defaults), ``()`` (none), names (those on), or a SweepChecks.

        Parameters
        ----------
        checks : None, SweepChecks or sequence of str / SweepCheck
            Names among ``"robustness"``, ``"passivity"``, ``"reductions"``,
            ``"survey"`` switch those on (the survey with 20 structures), ``"plate"``
            adds the plate twin to the structures;
            SweepCheck objects are added as custom checks.

        Returns
        -------
        SweepChecks
        """
        if checks is None:
            return cls()
        if isinstance(checks, cls):
            return checks
        if isinstance(checks, (str, SweepCheck)):
            checks = (checks,)
        try:
            items = list(checks)
        except TypeError:
            raise ParameterError(f"checks = {checks!r}; allowed: None, a SweepChecks, or a "
                                 "sequence of check names / SweepCheck objects") from None
        known = ("robustness", "passivity", "reductions", "survey", "plate")
        flags = dict.fromkeys(known, False)
        extra = []
        for it in items:
            if isinstance(it, SweepCheck):
                extra.append(it)
            elif it in known:
                flags[it] = True
            else:
                raise ParameterError(f"checks contain {it!r}; allowed: {', '.join(known)} or "
                                     "SweepCheck objects")
        return cls(robustness=flags["robustness"], passivity=flags["passivity"],
                   reductions=flags["reductions"], survey=20 if flags["survey"] else 0,
                   plate=flags["plate"], extra=tuple(extra))

    def columns(self) -> list:
        """``[(column, type)]`` of the figures these checks add to each row."""
        out = []
        if self.robustness:
            out += [(f"alpha_{name}", "float") for name, _ in self.structures]
            out.append(("alpha_design", "float"))
        if self.passivity:
            out += [("beta", "float"), ("min_added_damping", "float")]
        if self.reductions:
            for name, _ in self.structures:
                for e in self.errors:
                    tag = error_tag(*e)
                    out += [(f"{name}_reduction_db_{tag}", "float"),
                            (f"{name}_p2p_db_{tag}", "float")]
        if self.survey:
            out += [("n_unstable", "int"), ("n_loops", "int")]
        for e in self.extra:
            out += [(c, "float") for c in e.columns]
        return out


# --------------------------------------------------------------------------- running them

_SURVEY_CACHE: dict = {}


def _survey_structures(n: int, seed: int) -> list:
    key = (n, seed)
    if key not in _SURVEY_CACHE:
        _SURVEY_CACHE.clear()
        _SURVEY_CACHE[key] = random_chain_structures(n, seed)
    return _SURVEY_CACHE[key]


def run_checks(design, plant, inputs: dict, checks: SweepChecks, survey_seed: int) -> tuple:
    """Compute the checks' columns for one design: ``(values, first error text or "")``."""
    act, vs = plant.actuator, plant.vs
    box = ActuatorUncertainty.fraction(act, *checks.box)
    out = {c: (None if t == "int" else math.nan) for c, t in checks.columns()}
    errors = []

    def guarded(what, fn):
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 -- a failed check is a row's status
            errors.append(f"{what}: {type(exc).__name__}: {' '.join(str(exc).split())}")

    reports = {}
    if checks.robustness:
        def rob():
            for name, st in checks.structures:
                rep = robustness(design, actuator=act, uncertainty=box, structure=st,
                                 grid=(3, 3), refine=False, progress=False)
                reports.setdefault("passivity", rep.passivity)
                out[f"alpha_{name}"] = float(rep.margin)
            rep = robustness(design, actuator=act, uncertainty=box, grid=3, vs=vs,
                             progress=False)
            out["alpha_design"] = float(rep.margin)

        guarded("robustness", rob)
    if checks.passivity:
        def pas():
            rep = reports.get("passivity") or passivity(design, actuator=act, uncertainty=box)
            out["beta"] = float(rep.margin)
            out["min_added_damping"] = float(rep.min_added_damping(checks.band_hz))

        guarded("passivity", pas)
    if checks.reductions:
        def red():
            for name, st in checks.structures:
                for erk, erc in checks.errors:
                    r = peak_reduction(design, structure=st, actuator=act.with_errors(erk, erc),
                                       band=checks.reduction_band_hz)
                    tag = error_tag(erk, erc)
                    out[f"{name}_reduction_db_{tag}"] = float(r.reduction_db)
                    out[f"{name}_p2p_db_{tag}"] = float(r.peak_to_peak_db)

        guarded("reductions", red)
    if checks.survey:
        def sur():
            s = stability_survey(design, actuator=act, uncertainty=box,
                                 structures=_survey_structures(checks.survey, survey_seed))
            out["n_unstable"], out["n_loops"] = int(s.n_unstable), int(s.n_loops)

        guarded("survey", sur)
    if checks.extra:
        ctx = CheckContext(act, vs, box, plant, dict(inputs))
        for e in checks.extra:
            def ext(e=e):
                got = e.func(design, ctx) or {}
                unknown = sorted(set(got) - set(e.columns))
                if unknown:
                    raise ParameterError(f"returned columns {unknown} it did not declare")
                for c, val in got.items():
                    out[c] = float(val)

            guarded(e.name, ext)
    return out, "; ".join(errors)
