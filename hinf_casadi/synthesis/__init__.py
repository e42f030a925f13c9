"""H-infinity controller synthesis for the generalized plants of eqs (15)-(18).

* full order (``order=None``): Riccati gamma-iteration or the Scherer LMIs
  (:mod:`~hinf_casadi.synthesis.full_order`);
* fixed order (``order=k``): CasADi/IPOPT
  (:mod:`~hinf_casadi.synthesis.fixed_order`).

Every path returns a :class:`~hinf_casadi.Design` whose ``gamma`` is the
closed-loop H-infinity norm recomputed by :func:`hinf_casadi.hinf_norm`.
"""

from __future__ import annotations

from ..design import Design
from ..exceptions import ParameterError
from .full_order import (
    AssumptionReport,
    check_assumptions,
    full_order_synthesis,
    lmi_synthesis,
    regularize,
    riccati_synthesis,
)

__all__ = [
    "AssumptionReport",
    "check_assumptions",
    "full_order_synthesis",
    "lmi_synthesis",
    "regularize",
    "riccati_synthesis",
    "synthesize",
]


def synthesize(plant, order: int | None = None, method: str = "auto", seed: int | None = 0,
               **options) -> Design:
    """Synthesize an H-infinity controller u = K y' for a generalized plant (Fig. 4(b)).

    Minimizes ||F_l(G, K)||_inf, the norm from [w_e, w] to [z_e, z_1, z_2] of
    eqs (15)-(18); ||F_l|| < 1 on the w_e -> z_e channel is the small-gain
    robust-stability condition for the actuator errors of eq (10).

    Parameters
    ----------
    plant : GeneralizedPlant
        E.g. :func:`~hinf_casadi.generalized_plant` (Controller 1 or 2 plant).
    order : int or None
        ``None``: full order (Riccati or LMI, see ``method``). ``k`` in
        [0, n]: fixed-order CasADi/IPOPT synthesis.
    method : str
        Full order: ``"auto"`` (Riccati when A1-A4 hold, else LMI),
        ``"riccati"`` or ``"lmi"``. Ignored for fixed order unless
        the fixed-order path accepts it.
    seed : int or None
        Seed of the fixed-order restarts (unused at full order).
    **options
        Passed to the chosen path.

    Returns
    -------
    Design

    Raises
    ------
    ParameterError
        Bad order, method or options.
    AssumptionError
        The plant fails an assumption the chosen path needs (A1-A4).
    SynthesisError
        The solver fails (``.status`` carries its status).

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> act, vs = hc.ProofMassActuator.paper(), hc.VirtualStructure.paper()
    >>> plant = hc.generalized_plant(act, vs, hc.ActuatorUncertainty.fraction(act))
    >>> d = hc.synthesize(plant)            # doctest: +SKIP
    >>> round(d.gamma), d.method            # doctest: +SKIP
    (13926, 'riccati')
    """
    if order is None:
        return full_order_synthesis(plant, method=method, seed=seed, **options)
    if isinstance(order, bool) or not isinstance(order, (int,)) and not (
        hasattr(order, "__index__")
    ):
        raise ParameterError(f"order = {order!r}; allowed: None or an integer in [0, n]")
    from .fixed_order import fixed_order_synthesis  # lazy: CasADi is imported only here

    if method != "auto":
        options["method"] = method
    return fixed_order_synthesis(plant, int(order), seed=seed, **options)
