"""H-infinity controller synthesis for the generalized plants of eqs (15)-(18).

Modules (one stage each):

* :mod:`.assumptions` -- A1-A4 and the D11 bound;
* :mod:`.riccati` -- full order by Riccati gamma-iteration (regular plants);
* :mod:`.lmi` -- full order by the Scherer LMIs (singular plants too);
* :mod:`.regularize` -- regular approximations of singular plants;
* :mod:`.reduction` -- balanced truncation of a controller;
* :mod:`.fixed_order` -- fixed order k by a CasADi NLP solved with IPOPT;
* :mod:`.limit` -- :func:`damping_limit`, the best worst-case added damping found by an
  LP over a rich stable basis (passive, or above a structure's damping floor).

Every path returns a :class:`~hinf_casadi.Design` whose ``gamma`` is the
closed-loop H-infinity norm recomputed by :func:`hinf_casadi.certify`.
"""

from __future__ import annotations

import dataclasses
import time

from .. import _validate as v
from ..design import Design
from ..exceptions import ParameterError
from ..plant import as_plant
from .assumptions import (
    AssumptionReport,
    _check_scaled,
    _require,
    check_assumptions,
    require_regular,
)
from .limit import DampingLimit, LimitBasis, damping_limit
from .lmi import lmi_synthesis
from .reduction import BalancedTruncation, balanced_truncation, balanced_truncation_report
from .regularize import regularize
from .requirements import (
    AddedDamping,
    Hinf,
    MaxPoleFrequency,
    Passivity,
    Requirement,
    RequirementResult,
    RobustStability,
    StrictlyProper,
)
from .riccati import _riccati, riccati_synthesis

__all__ = [
    "AssumptionReport",
    "check_assumptions",
    "full_order_synthesis",
    "lmi_synthesis",
    "regularize",
    "riccati_synthesis",
    "synthesize",
    "BalancedTruncation",
    "balanced_truncation",
    "balanced_truncation_report",
    "Requirement",
    "RequirementResult",
    "Hinf",
    "RobustStability",
    "Passivity",
    "AddedDamping",
    "MaxPoleFrequency",
    "StrictlyProper",
    "damping_limit",
    "DampingLimit",
    "LimitBasis",
]

#: keyword options of each full-order path
FULL_ORDER_OPTIONS = {
    "riccati": frozenset({"rtol", "backoff", "scaling", "gamma"}),
    "lmi": frozenset({"rtol", "backoff", "scaling", "gamma", "solver", "solver_opts", "margin",
                      "kappa_factor"}),
}


def full_order_synthesis(plant, method: str = "auto", **options) -> Design:
    """Full-order H-infinity synthesis (order = number of plant states).

    Parameters
    ----------
    plant : GeneralizedPlant
    method : {"auto", "riccati", "lmi"}
        ``"auto"``: Riccati when A1-A4 hold (the plant is regular), else LMI;
        ``Design.settings["auto"]`` records the choice and why.
    **options
        Keyword options of :func:`riccati_synthesis` or :func:`lmi_synthesis`.
        With ``"auto"``, an option that the chosen path does not take is an
        error (it is never dropped silently).

    Returns
    -------
    Design
        Of the plant's order; ``gamma`` recomputed by :func:`hinf_casadi.certify`.

    Raises
    ------
    ParameterError
        Unknown method or options.
    AssumptionError
        A required assumption fails.
    SynthesisError
        The solver fails or no stabilizing controller is found.
    """
    t0 = time.perf_counter()
    plant = as_plant(plant)
    if method not in ("auto", "riccati", "lmi"):
        raise ParameterError(f"method = {method!r}; allowed: 'auto', 'riccati', 'lmi' "
                             "(full order), or an integer order for the fixed-order 'casadi'")
    known = FULL_ORDER_OPTIONS["riccati"] | FULL_ORDER_OPTIONS["lmi"]
    unknown = sorted(set(options) - known)
    if unknown:
        raise ParameterError(f"unknown option(s) {unknown} for full-order synthesis; "
                             f"allowed: {sorted(known)}")
    auto_note = None
    if method == "auto":
        rep, gs, sc = _check_scaled(plant)
        if not rep.a1:
            require_regular(plant, "lmi")  # raises naming A1
        method = "riccati" if rep.regular else "lmi"
        auto_note = {"chosen": method, "reason": "plant is regular (A1-A4 hold)"
                     if rep.regular else "; ".join(rep.failed())}
    misplaced = sorted(set(options) - FULL_ORDER_OPTIONS[method])
    if misplaced:
        why = (f"method='auto' chose {method!r} for this plant" if auto_note
               else f"method={method!r}")
        raise ParameterError(f"option(s) {misplaced} do not apply: {why}, which takes "
                             f"{sorted(FULL_ORDER_OPTIONS[method])}")
    if auto_note is not None and method == "riccati" and options.get("scaling") is None:
        # the assumptions were checked on scale_plant(plant), the plant riccati works on
        rtol = v.in_range("rtol", options.get("rtol", 1e-4), 0.0, 0.5, lo_open=True)
        d = _riccati(plant, _require(plant, rep, "riccati"), (gs, sc), rtol,
                     options.get("backoff"), options.get("gamma"), time.perf_counter(),
                     report_is_of_scaled=True)
    else:
        fn = riccati_synthesis if method == "riccati" else lmi_synthesis
        d = fn(plant, **options)
    if auto_note is None:
        return d
    return dataclasses.replace(d, settings={**d.settings, "auto": auto_note},
                               wall_time=time.perf_counter() - t0)


def synthesize(plant, order=None, method: str = "auto", seed: int | None = 0, *,
               objective=None, constraints=(), dsp=None, nmeas=None, ncon=None,
               **options) -> Design:
    """Synthesize an H-infinity controller u = K y' for a generalized plant (Fig. 4(b)).

    Minimizes ||F_l(G, K)||_inf, the norm from [w_e, w] to [z_e, z_1, z_2] of
    eqs (15)-(18); ||F_l|| < 1 on the w_e -> z_e channel is the small-gain
    robust-stability condition for the actuator errors of eq (10).

    Parameters
    ----------
    plant : GeneralizedPlant or control.StateSpace
        E.g. :func:`~hinf_casadi.generalized_plant` (Controller 1 or 2 plant).
        A plain StateSpace needs ``nmeas`` and ``ncon``.
    order : int or None
        ``None``: full order (Riccati or LMI, see ``method``). An integer
        (``2`` or ``2.0``) in [0, n]: fixed-order CasADi/IPOPT synthesis.
    method : str
        Full order: ``"auto"`` (Riccati when A1-A4 hold, else LMI),
        ``"riccati"`` or ``"lmi"``. Fixed order: ``"auto"`` or ``"casadi"``.
    seed : int or None
        Seed of the fixed-order restarts (full order is deterministic).
    objective : Requirement, optional
        What to optimize (fixed order only): :class:`~hinf_casadi.Hinf` (the
        default), :class:`~hinf_casadi.AddedDamping` or :class:`~hinf_casadi.Passivity`.
    constraints : sequence of Requirement
        Hard requirements (fixed order only), e.g. ``[hc.Passivity()]`` or
        ``[hc.RobustStability(margin=1.0)]``; see :mod:`hinf_casadi.synthesis.requirements`.
        Each is re-checked exactly after the solve (``Design.requirements``); a
        missed one raises SynthesisError.
    dsp : Sampled, optional
        Design for the implementation on this DSP chain (fixed order only):
        AddedDamping and Passivity are evaluated on the implemented loop, whose
        controller is K_eff(j w) = K_d(e^{j w T}) x ZOH x delay x filters (fundamental
        harmonic, and the alias terms at every fold frequency). The NLP optimizes the
        continuous Tustin prototype K with rows K(j warp(f)) x multiplier(f), exactly
        K_d times the chain (:mod:`hinf_casadi.synthesis.implemented`), on the design
        model; when an ``init=`` controller's continuous loop with it is unstable (a
        reduced damping limit, whose prototype is not meant to run in continuous time),
        the init is designed on the model with its measurement decoupled (only K's own
        stability is constrained:
        :func:`~hinf_casadi.synthesis.implemented.decoupled_design_model`), the engine's
        own starts on the design model, and the better design is returned
        (``Design.plant`` is the model it was made on, and gamma refers to it); the chain
        is stored as
        ``dsp.for_design()`` (Tustin, ``fast_modes="keep"``: every pole of K is part of
        K_d) in ``Design.dsp``, which :func:`hinf_casadi.implement` applies. Allowed
        with it: objectives AddedDamping and Passivity; constraints Passivity,
        AddedDamping, MaxPoleFrequency, StrictlyProper (Hinf and RobustStability
        describe the continuous loop and raise ParameterError).
    nmeas, ncon : int, optional
        Partition of a plain StateSpace plant.
    **options
        Keyword options of the chosen path; unknown ones raise.

    Returns
    -------
    Design

    Raises
    ------
    ParameterError
        Bad order, method or options.
    AssumptionError
        The plant fails an assumption the chosen path needs: A1-A4 at full
        order; at fixed order, (A, B2) not stabilizable or (C2, A) not
        detectable (named "A1"), checked before any solver runs.
    SynthesisError
        The solver fails (``.status`` carries its status), no stabilizing
        controller of the order is found (the message gives the best
        closed-loop spectral abscissa), or a hard requirement is missed (named,
        with its shortfall; the best point is ``.best``).

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> act, vs = hc.ProofMassActuator.paper(), hc.VirtualStructure.paper()
    >>> plant = hc.generalized_plant(act, vs, hc.ActuatorUncertainty.fraction(act))
    >>> d = hc.synthesize(plant)
    >>> round(d.gamma), d.method, d.order
    (13927, 'riccati', 8)
    """
    plant = as_plant(plant, nmeas, ncon)
    if dsp is not None:
        if order is None:
            raise ParameterError("dsp = a chain needs a fixed order (order = an integer); "
                                 "allowed: dsp=None at full order")
        objective, constraints, dsp = _on_chain(dsp, objective, constraints)
    if order is None:
        if objective is not None or tuple(constraints):
            raise ParameterError("objective/constraints need a fixed order (order = an "
                                 "integer); full-order synthesis minimizes gamma only")
        return full_order_synthesis(plant, method=method, **options)
    order = v.integer("order", order, 0, plant.nstates)
    from .fixed_order import fixed_order_synthesis  # lazy: CasADi is imported only here

    if method not in ("auto", "casadi"):
        raise ParameterError(f"method = {method!r}; allowed with an integer order: 'auto' or "
                             "'casadi' (the fixed-order NLP)")
    if dsp is None:
        return fixed_order_synthesis(plant, order, seed=seed, objective=objective,
                                     constraints=constraints, **options)
    from ..exceptions import SynthesisError
    from .implemented import decoupled_design_model, prototype_loop_stable

    init = options.get("init")
    runs = [(plant, options)]
    if init is not None and not prototype_loop_stable(plant, init):
        # the rows see the actuator only, and the continuous prototype loop is not the
        # implemented one: an init outside it (a reduced damping limit) is designed on the
        # measurement-decoupled model, where only K's own stability is constrained; the
        # engine's own starts still run on the design model, and the better design wins
        runs = [(decoupled_design_model(plant), options),
                (plant, {k: val for k, val in options.items() if k != "init"})]
    best, error = None, None
    for p_run, opts in runs:
        try:
            d = fixed_order_synthesis(p_run, order, seed=seed, objective=objective,
                                      constraints=constraints, **opts)
        except SynthesisError as exc:
            error = exc if error is None else error
            continue
        if best is None or d.requirements[0].value > best.requirements[0].value:
            best = d
    if best is None:
        if getattr(error, "best", None) is not None:
            error.best = dataclasses.replace(error.best, dsp=dsp, structure_damping=_floor(
                objective, constraints))
        raise error
    return dataclasses.replace(best, dsp=dsp, structure_damping=_floor(objective, constraints))


def _floor(objective, constraints):
    """(N s/m, above_hz) of the Passivity requirement with a floor, else None."""
    for req in (objective, *constraints):
        if isinstance(req, Passivity) and req.structure_damping_ns_per_m > 0:
            return (float(req.structure_damping_ns_per_m),
                    None if req.above_hz is None else float(req.above_hz))
    return None


def _on_chain(dsp, objective, constraints) -> tuple:
    """The requirements bound to the chain ``dsp.for_design()``: (objective, constraints, chain).

    AddedDamping and Passivity get the chain (a requirement given its own chain must
    agree); any other objective, and Hinf or RobustStability constraints, raise.
    """
    from ..sampling import Sampled

    if not isinstance(dsp, Sampled):
        raise ParameterError(f"dsp is a {type(dsp).__name__}; allowed: hc.Sampled(...) or None")
    chain = dsp.for_design()
    if isinstance(constraints, Requirement):
        constraints = [constraints]
    try:
        constraints = tuple(constraints)
    except TypeError:
        raise ParameterError(f"constraints = {constraints!r}; allowed: a sequence of "
                             "requirement objects") from None

    def bind(req, role):
        if isinstance(req, (AddedDamping, Passivity)):
            if req.dsp is not None and req.dsp != chain:
                raise ParameterError(f"{req.name} has its own chain, unlike dsp = "
                                     f"{chain.describe()}; allowed: the same chain or none")
            return dataclasses.replace(req, dsp=chain)
        if role == "objective" or isinstance(req, (Hinf, RobustStability)):
            name = "Hinf() (the default)" if req is None else req.name
            raise ParameterError(
                f"{role} {name} with dsp: it describes the continuous loop, not the "
                "implemented one; allowed with dsp: objective AddedDamping or Passivity, "
                "constraints Passivity, AddedDamping, MaxPoleFrequency, StrictlyProper")
        return req

    return bind(objective, "objective"), tuple(bind(c, "constraint") for c in constraints), chain
