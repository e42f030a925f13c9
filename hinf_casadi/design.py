"""The result of every synthesis path: a frozen :class:`Design`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ._deprecation import deprecated_alias
from ._result import Result
from .plant import GeneralizedPlant

__all__ = ["Design", "design_inputs"]


@dataclass(frozen=True, eq=False)
class Design(Result):
    """A synthesized controller with its independent certificate.

    A :class:`~hinf_casadi._result.Result`: ``summary()``, ``to_dict()`` and ``plot()``
    (the controller's Bode plot).

    Attributes
    ----------
    controller : control.StateSpace
        K in the plant's original units, u = K y' (positive feedback, Fig. 4(b)).
    gamma : float
        Closed-loop H-infinity norm ||F_l(G, K)||_inf recomputed independently
        by :func:`hinf_casadi.hinf_norm` (``inf`` if the loop is unstable).
        Never the solver's own claim.
    gamma_claimed : float or None
        What the solver claimed, if anything: the level SB10AD was asked for
        (Riccati), the SDP level (LMI), the NLP's sampled level (fixed order, a
        lower bound that the certificate must confirm).
    peak_frequency_hz : float
        Frequency (Hz) where the certified closed-loop norm peaks.
    closed_loop_poles : numpy.ndarray
        Eigenvalues (rad/s) of the closed-loop A matrix.
    stable : bool
        All closed-loop poles strictly in the open left half-plane.
    method : str
        ``"riccati"``, ``"lmi"`` or ``"casadi"`` (fixed order).
    order : int
        Controller order (number of states).
    solver_status : str
        The solver's own return status.
    iterations : int or None
        Solver iterations (gamma-iteration steps, IPOPT iterations, ...).
    wall_time : float
        Wall time in seconds, including the certificate.
    seed : int or None
        Random seed used (fixed-order restarts), else ``None``.
    plant : GeneralizedPlant
        The plant it was designed for (original, unscaled).
    settings : dict
        Options that produced it (method options, IPOPT options, scaling, ...).
    warnings : tuple of str
        What went wrong without making the design fail (e.g. the certified
        gamma disagrees with the solver's claim); each was also issued as a
        :class:`~hinf_casadi.HinfCasadiWarning`. Empty for a clean design.
    requirements : tuple of RequirementResult
        For a requirement-based design (``synthesize(..., objective=...,
        constraints=...)``): each requirement re-checked by its independent
        exact computation (name, value, bound, met); the objective first.
    dsp : Sampled or None
        The DSP chain the design was made for (``synthesize(..., dsp=...)``), as
        ``Sampled.for_design()``: the controller is the continuous Tustin prototype of
        the DSP's K_d, and :func:`hinf_casadi.implement` applies this chain. ``None``:
        a continuous-time design.
    structure_damping : tuple or None
        With a chain: the floor of its ``Passivity`` requirement, ``(N s/m, above Hz or
        None)`` -- the driving-point damping the structure is assumed to bring, which
        :func:`hinf_casadi.implement` certifies against by default. ``None``: no floor.
    """

    controller: ct.StateSpace
    gamma: float
    gamma_claimed: float | None
    peak_frequency_hz: float
    closed_loop_poles: np.ndarray
    stable: bool
    method: str
    order: int
    solver_status: str
    iterations: int | None
    wall_time: float
    seed: int | None
    plant: GeneralizedPlant
    settings: dict = field(default_factory=dict)
    warnings: tuple = ()
    requirements: tuple = ()
    dsp: object = None
    structure_damping: tuple | None = None

    _plotter = "plot_controller_bode"

    def __post_init__(self):
        # name the controller's signals after the plant's measurements and controls
        K, sys = self.controller, self.plant.system
        ins = list(sys.output_labels[sys.noutputs - self.plant.nmeas:])
        outs = list(sys.input_labels[sys.ninputs - self.plant.ncon:])
        if list(K.input_labels) != ins or list(K.output_labels) != outs:
            K = ct.ss(K.A, K.B, K.C, K.D, inputs=ins, outputs=outs,
                      states=[f"xk{i}" for i in range(K.nstates)], name="controller")
            object.__setattr__(self, "controller", K)

    gamma_bound = deprecated_alias("gamma_bound", "gamma_claimed")

    @property
    def success(self) -> bool:
        """True when the closed loop is stable and gamma is finite."""
        return bool(self.stable and math.isfinite(self.gamma))

    def gamma_phrases(self) -> tuple[str, str]:
        """What the solver claimed and where the certified peak lies, as two phrases.

        Returns
        -------
        claim : str
            ``"solver claimed 13925"``, or ``"not the objective"`` when the
            design optimized another requirement (no claim on gamma).
        peak : str
            ``"peak at 4.3e+04 Hz"``, or the limit f -> infinity (feed-through).
        """
        g = self.gamma_claimed
        claim = ("not the objective" if g is None or not math.isfinite(g)
                 else f"solver claimed {g:.6g}")
        f = self.peak_frequency_hz
        peak = (f"peak at {f:.4g} Hz" if math.isfinite(f) else
                "peak as f -> infinity (feed-through)" if math.isinf(f) else "no peak")
        return claim, peak

    def summary(self) -> str:
        """One-line human-readable summary."""
        claim, peak = self.gamma_phrases()
        s = (f"{self.method} order {self.order}: gamma = {self.gamma:.6g} "
             f"(certified; {claim}), {peak}, "
             f"{'stable' if self.stable else 'UNSTABLE'}, {self.wall_time:.3f} s, "
             f"status {self.solver_status!r}")
        if self.requirements:
            s += "; " + "; ".join(r.summary() for r in self.requirements)
        if self.warnings:
            s += "; WARNING: " + "; ".join(self.warnings)
        return s


def design_inputs(controller, actuator=None, uncertainty=None, vs=None) -> tuple:
    """What an analysis needs from a controller argument: a Design fills in its plant's.

    Parameters
    ----------
    controller : Design, control.StateSpace or control.TransferFunction
        A :class:`Design` supplies ``actuator``, ``uncertainty`` and ``vs`` from its
        plant wherever they are ``None``.
    actuator, uncertainty, vs : optional
        Explicit values win over the Design's.

    Returns
    -------
    (controller, actuator, uncertainty, vs) : tuple
        ``controller`` unchanged (coerce it with :func:`hinf_casadi.lft.as_controller`).
    """
    plant = getattr(controller, "plant", None) if isinstance(controller, Design) else None
    if plant is not None:
        actuator = plant.actuator if actuator is None else actuator
        uncertainty = plant.uncertainty if uncertainty is None else uncertainty
        vs = plant.vs if vs is None else vs
    return controller, actuator, uncertainty, vs
