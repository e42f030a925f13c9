"""Closed loops with an actual structure (Fig. 2(a), Section 4).

The controller is designed on the virtual structure (eqs 6-8) but runs on the
real system of Fig. 2(a): the actuator mounted on the actual structure, with
the structure's acceleration a_1 fed back in place of y' (eq 4: x_v ~ x_1).
All loops use the design convention u = K a_1 (positive feedback, as
u = K y' in Fig. 4(b)); with python-control write ``ct.feedback(G, K, sign=+1)``.

:func:`closed_loop` and :func:`open_loop` take every form of structure: a model gives
a ``control.StateSpace``, measured data (:class:`~hinf_casadi.structures.MeasuredStructure`)
give the predicted ``control.FrequencyResponseData`` at the measured frequencies
(eq F1 of :mod:`hinf_casadi.analysis.measured`).
"""

from __future__ import annotations

import control as ct
import numpy as np

from .._deprecation import keywords_after_controller
from ..design import design_inputs
from ..exceptions import ParameterError
from ..lft import as_controller, is_stable, lower_lft
from ..models import ProofMassActuator, actual_system
from ..plant import GeneralizedPlant
from ..structures import as_structure
from . import measured as _measured

__all__ = ["closed_loop", "open_loop", "loop_stable", "legacy_structure_first"]


def legacy_structure_first(names):
    """A ``legacy`` recognizer of the pre-0.2.1 order ``(structure, actuator, controller, ...)``.

    Parameters
    ----------
    names : tuple of str
        Names of the positional arguments after the controller in the old form.

    Returns
    -------
    callable
        For :func:`hinf_casadi._deprecation.keywords_after_controller`.
    """

    def legacy(args):
        if len(args) >= 3 and isinstance(args[1], ProofMassActuator):
            out = {"structure": args[0], "actuator": args[1], "controller": args[2]}
            out.update(zip(names, args[3:], strict=False))
            return out
        return None

    return legacy


def _actuator(controller, actuator):
    _, actuator, _, _ = design_inputs(controller, actuator)
    if not isinstance(actuator, ProofMassActuator):
        raise ParameterError(f"actuator = {actuator!r}; allowed: a ProofMassActuator (pass "
                             "actuator=..., or a Design whose plant carries it)")
    return actuator


def _loop_plant(structure, actuator: ProofMassActuator) -> GeneralizedPlant:
    """actual_system with a_1 both as performance output and as measurement."""
    G = actual_system(structure, actuator)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    sys = ct.ss(A, B, np.vstack([C, C]), np.vstack([D, D]), inputs=["f", "u"],
                outputs=["a_1", "a_1_meas"], states=list(G.state_labels),
                name="actual_loop_plant")
    return GeneralizedPlant(sys, 1, 1, actuator=actuator, name="actual_system")


@keywords_after_controller((), legacy=legacy_structure_first(()))
def closed_loop(controller, *, structure, actuator: ProofMassActuator | None = None):
    """Disturbance force f (N) to structure acceleration a_1 (m/s^2) with u = K a_1.

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        K designed on the virtual structure (u = K y', Fig. 4(b)), SISO.
    structure : any form :func:`hinf_casadi.structures.as_structure` accepts
        The actual controlled object (Fig. 5 for the paper's simulation).
    actuator : ProofMassActuator, optional
        The *actual* actuator, e.g. ``act.with_errors(0.5, -0.5)`` for the paper's
        (ErK, ErC) = (+50 %, -50 %) (eq 10); default: a Design's nominal actuator.

    Returns
    -------
    control.StateSpace or control.FrequencyResponseData
        Input ``f``, output ``a_1``. A model gives the state space (states of the
        structure, the actuator stroke and the controller); measured data give the
        predicted FRF at the measured frequencies (only meaningful when the loop is
        stable: :func:`hinf_casadi.peak_reduction` tells).
    """
    actuator = _actuator(controller, actuator)
    st = as_structure(structure)
    if st is not None and not st.has_model:
        return _measured.frd_closed_loop(controller, structure=st, actuator=actuator)
    K = as_controller(controller, ninputs=1, noutputs=1)
    return lower_lft(_loop_plant(st, actuator), K)


def open_loop(structure, actuator: ProofMassActuator):
    """f -> a_1 without control (K = 0; the passive actuator stays mounted).

    Parameters
    ----------
    structure : any form :func:`hinf_casadi.structures.as_structure` accepts
        The controlled object (force -> acceleration at the actuator point).
    actuator : ProofMassActuator
        The actual actuator.

    Returns
    -------
    control.StateSpace or control.FrequencyResponseData
        Disturbance force f (N) to structure acceleration a_1 (m/s^2): the state space
        of a model, the FRF at the measured frequencies of data.
    """
    st = as_structure(structure)
    if st is not None and not st.has_model:
        return _measured.frd_open_loop(st, actuator)
    G = actual_system(st, actuator)
    return G[0, 0]


def loop_stable(sys) -> bool:
    """All poles of a state-space loop in the open left half-plane (the package's test)."""
    A = np.asarray(sys.A, dtype=float)
    return bool(is_stable(np.linalg.eigvals(A) if A.size else np.zeros(0)))
