"""The paper's Controller 2 as a reference row beside a sweep (Section 3.2 defaults)."""

from __future__ import annotations

from ..exceptions import ParameterError
from ..sweeps.checks import SweepChecks
from ..sweeps.spec import SweepSpec
from ..sweeps.worker import PointTask, run_point
from ..synthesis import synthesize
from .reference import reference_plant

__all__ = ["reference_row"]


def reference_row(design=None, checks=None, *, seed: int = 0) -> dict:
    """A design's row with a sweep's columns: by default the paper's Controller 2.

    Parameters
    ----------
    design : Design, optional
        Default: ``hc.synthesize(hc.paper.reference_plant("paper_controller2"))``
        (full order, the paper's Q, R, Table 1 and +-50 %). Its plant must carry
        the actuator and the virtual structure.
    checks : SweepChecks, sequence or None
        The same checks as the sweep it is compared with (see :func:`~hinf_casadi.sweep`).
    seed : int
        The sweep seed (the survey's structures).

    Returns
    -------
    dict
        Inputs (``order`` None for a full-order design), figures and checks, as a
        sweep row (``point`` = -1).
    """
    checks = SweepChecks.coerce(checks)
    if design is None:
        design = synthesize(reference_plant("paper_controller2"))
    plant = design.plant
    act, vs, unc = plant.actuator, plant.vs, plant.uncertainty
    if act is None or vs is None:
        raise ParameterError("reference_row needs a design whose plant carries the actuator "
                             "and the virtual structure (hc.generalized_plant)")
    fk, fc = (0.0, 0.0) if unc is None else unc.fractions_of(act)
    base = {"order": None if design.method != "casadi" else int(design.order),
            "method": design.method if design.method in ("riccati", "lmi") else "auto",
            "Q": plant.Q, "R": plant.R, "actuator_mass": act.mass,
            "actuator_stiffness": act.stiffness, "actuator_damping": act.damping,
            "vs_mass": vs.mass, "vs_stiffness": vs.stiffness, "vs_damping": vs.damping,
            "uncertainty_stiffness": fk, "uncertainty_damping": fc,
            "seed": 0 if design.seed is None else int(design.seed)}
    spec = SweepSpec({}, base=base, checks=checks, seed=seed)
    x = spec.inputs({})
    d_in = spec.design(x)
    task = PointTask(-1, spec.key({}), spec.row_inputs(x, d_in), d_in, checks, spec.seed,
                     tuple(checks.columns()))
    return run_point(task, design=design)
