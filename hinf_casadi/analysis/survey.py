"""Stability of one controller on many structures: a Monte-Carlo check, not a proof."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._deprecation import keywords_after_controller
from .._result import Result
from ..design import design_inputs
from ..exceptions import ParameterError
from ..lft import as_controller, is_stable
from ..models import ProofMassActuator
from ..structures import as_structure
from .loops import closed_loop

__all__ = ["StabilitySurvey", "stability_survey", "BOX_POINTS_3X3"]


@dataclass(frozen=True, eq=False)
class StabilitySurvey(Result):
    """Closed-loop stability of one controller on many structures and actuators.

    Attributes
    ----------
    n_structures : int
        Number of structures.
    points : tuple of (float, float)
        The (Delta_k, Delta_c) actuator-error points used with every structure.
    n_loops : int
        Structures x points.
    n_unstable : int
        Unstable closed loops (:func:`hinf_casadi.lft.is_stable`).
    unstable : tuple
        (structure index, (Delta_k, Delta_c), max Re pole in rad/s) of each unstable loop.
    n_unstable_nominal : int
        Structures whose loop with the nominal actuator is unstable.
    """

    n_structures: int
    points: tuple
    n_loops: int
    n_unstable: int
    unstable: tuple
    n_unstable_nominal: int

    def summary(self) -> str:
        """One line: unstable loops out of all, and with the nominal actuator."""
        return (f"{self.n_unstable} of {self.n_loops} loops unstable ({self.n_structures} "
                f"structures x {len(self.points)} actuators); nominal actuator: "
                f"{self.n_unstable_nominal} of {self.n_structures}")


#: the 3 x 3 actuator-error points (corners, edge midpoints, nominal) of a survey
BOX_POINTS_3X3 = tuple((dk, dc) for dk in (-1.0, 0.0, 1.0) for dc in (-1.0, 0.0, 1.0))


@keywords_after_controller(("actuator", "uncertainty", "structures", "points"))
def stability_survey(controller, *, structures, actuator: ProofMassActuator | None = None,
                     uncertainty=None, points=BOX_POINTS_3X3) -> StabilitySurvey:
    """Close the loop u = K a_1 around every structure x actuator and count the unstable ones.

    The model-free user has no structure model; this is how a design is tried on
    many (e.g. :func:`hinf_casadi.random_chain_structures`). Each loop is built
    by :func:`closed_loop` (state space) and judged by its eigenvalues.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO, u = K a_1 (positive feedback).
    structures : sequence of structures with a model
        Any form :func:`hinf_casadi.structures.as_structure` accepts (force ->
        acceleration at the actuator point); each needs a state space.
    actuator : ProofMassActuator, optional
        Nominal actuator (default: a Design's).
    uncertainty : ActuatorUncertainty, optional
        Maximum errors (k_e, c_e) of eq (10) (default: a Design's).
    points : sequence of (float, float)
        Normalized errors (Delta_k, Delta_c); default the 3 x 3 grid {-1, 0, 1}^2.

    Returns
    -------
    StabilitySurvey
    """
    _, actuator, uncertainty, _ = design_inputs(controller, actuator, uncertainty)
    if not isinstance(actuator, ProofMassActuator) or uncertainty is None:
        raise ParameterError("actuator and uncertainty are needed (pass them, or a Design "
                             "whose plant carries them)")
    K = as_controller(controller, ninputs=1, noutputs=1)
    pts = tuple((float(a), float(b)) for a, b in points)
    if not pts:
        raise ParameterError("points is empty; allowed: at least one (Delta_k, Delta_c)")
    structures = [as_structure(s) for s in structures]
    if not structures:
        raise ParameterError("structures is empty; allowed: at least one structure")
    acts = [uncertainty.actual(actuator, dk, dc) for dk, dc in pts]
    bad, nominal_bad = [], set()
    for i, st in enumerate(structures):
        for (dk, dc), act in zip(pts, acts, strict=True):
            A = np.asarray(closed_loop(K, structure=st, actuator=act).A, dtype=float)
            lam = np.linalg.eigvals(A)
            if not is_stable(lam):
                bad.append((i, (dk, dc), float(lam.real.max())))
                if dk == 0.0 and dc == 0.0:
                    nominal_bad.add(i)
    if (0.0, 0.0) not in pts:
        for i, st in enumerate(structures):
            A = np.asarray(closed_loop(K, structure=st, actuator=actuator).A, dtype=float)
            if not is_stable(np.linalg.eigvals(A)):
                nominal_bad.add(i)
    return StabilitySurvey(len(structures), pts, len(structures) * len(pts), len(bad),
                           tuple(bad), len(nominal_bad))
