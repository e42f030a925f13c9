"""The frequency responses of the paper's Fig. 6 (Section 4, Table 2's setting)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from .._deprecation import keywords_after_controller
from .._result import Result
from ..analysis import closed_loop, open_loop
from ..analysis.loops import loop_stable
from ..design import design_inputs
from ..exceptions import ParameterError
from ..lft import frf
from ..models import ProofMassActuator
from ..structures import SDOFStructure, as_structure

__all__ = ["PaperFRF", "paper_frf"]


@dataclass(frozen=True, eq=False)
class PaperFRF(Result):
    """Frequency responses of the paper's Fig. 6 for one controller.

    Disturbance force f on the actual structure (N) to its acceleration at the
    actuator point a_1 (m/s^2), without control (``open_loop``) and with the
    controller (``closed_loop``, u = K a_1 as in Section 2.2), for actual
    actuators with stiffness and damping errors ``errors[i] = (ErK, ErC)``
    (fractions; the paper's Table 2 uses (0, 0) and (0.5, -0.5)).

    Attributes
    ----------
    frequency_hz : numpy.ndarray
        Frequencies in Hz, shape (nf,).
    errors : numpy.ndarray
        (ErK, ErC) fractions, shape (ncase, 2).
    open_loop, closed_loop : numpy.ndarray
        Complex FRFs in (m/s^2)/N, shape (ncase, nf).
    closed_loop_stable : numpy.ndarray
        Boolean, shape (ncase,): whether each closed loop is stable (the FRF of
        an unstable loop is not a steady-state response).
    structure : SDOFStructure or control.StateSpace
        The controlled object (Section 4.1 by default).
    actuator : ProofMassActuator
        The nominal actuator (Table 1); case i uses ``actuator.with_errors(*errors[i])``.
    """

    frequency_hz: np.ndarray
    errors: np.ndarray
    open_loop: np.ndarray
    closed_loop: np.ndarray
    closed_loop_stable: np.ndarray
    structure: object
    actuator: ProofMassActuator

    _plotter = "plot_paper_frf"

    def summary(self) -> str:
        """One line: the cases and whether each closed loop is stable."""
        cases = ", ".join(f"(ErK, ErC) = ({100 * k:+.0f} %, {100 * c:+.0f} %): "
                          + ("stable" if s else "UNSTABLE")
                          for (k, c), s in zip(self.errors, self.closed_loop_stable, strict=True))
        return (f"Fig. 6 FRFs on the {as_structure(self.structure).describe()}, "
                f"{self.frequency_hz[0]:.4g}-{self.frequency_hz[-1]:.4g} Hz: {cases}")



@keywords_after_controller(("actuator", "structure", "errors", "frequency_hz"))
def paper_frf(
    controller,
    *,
    actuator: ProofMassActuator | None = None,
    structure=None,
    errors=((0.0, 0.0), (0.5, -0.5)),
    frequency_hz=None,
) -> PaperFRF:
    """Frequency responses of the paper's Fig. 6 for one controller (Section 4).

    For each actuator error case (ErK, ErC) the actual actuator of eq (10) is
    ``actuator.with_errors(ErK, ErC)`` mounted on ``structure`` without the
    virtual structure (Fig. 2(a), Fig. 5), and the loop is closed with
    u = K a_1 (Section 2.2: the structure's acceleration replaces the virtual
    structure's, eq (4)).

    Parameters
    ----------
    controller : control.StateSpace, control.TransferFunction or Design
        SISO controller, input acceleration (m/s^2), output force (N).
    actuator : ProofMassActuator, optional
        Nominal actuator (Table 1); default: a Design's.
    structure : optional
        Controlled object with a model (any form
        :func:`hinf_casadi.structures.as_structure` accepts); default
        :meth:`SDOFStructure.paper` (Section 4.1).
    errors : sequence of (float, float)
        (ErK, ErC) fractions; default the paper's (0, 0) and (+0.5, -0.5).
    frequency_hz : array_like, optional
        Frequencies in Hz (> 0); default 2001 log-spaced points 10 Hz - 10 kHz.

    Returns
    -------
    PaperFRF
    """
    _, actuator, _, _ = design_inputs(controller, actuator)
    if not isinstance(actuator, ProofMassActuator):
        raise ParameterError(f"actuator = {actuator!r}; allowed: a ProofMassActuator (pass "
                             "actuator=..., or a Design whose plant carries it)")
    structure = SDOFStructure.paper() if structure is None else as_structure(structure)
    if frequency_hz is None:
        frequency_hz = np.logspace(1.0, 4.0, 2001)
    freq = np.asarray(frequency_hz, dtype=float).ravel()
    if freq.size == 0 or not np.all(np.isfinite(freq)) or np.any(freq <= 0):
        raise ParameterError(f"frequency_hz has {freq.size} values; allowed: a non-empty array "
                             "of finite frequencies > 0 Hz")
    errs = np.asarray(errors, dtype=float).reshape(-1, 2)
    omega = 2 * math.pi * freq
    ol = np.empty((errs.shape[0], freq.size), dtype=complex)
    cl = np.empty_like(ol)
    stable = np.empty(errs.shape[0], dtype=bool)
    for i, (erk, erc) in enumerate(errs):
        act = actuator.with_errors(float(erk), float(erc))
        sys_ol = open_loop(structure, act)
        sys_cl = closed_loop(controller, structure=structure, actuator=act)
        with warnings.catch_warnings():
            # near a lightly damped pole the solves are ill-conditioned but accurate enough
            warnings.simplefilter("ignore", category=sl.LinAlgWarning)
            ol[i] = frf(sys_ol, omega)[:, 0, 0]
            cl[i] = frf(sys_cl, omega)[:, 0, 0]
        stable[i] = loop_stable(sys_cl)
    return PaperFRF(freq, errs, ol, cl, stable, structure, actuator)
