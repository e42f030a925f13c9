"""Reference data: generalized plants with their known optimal gamma, and the paper's tables.

Every registry entry names where its gamma comes from and says what is proven.
The textbook entries have a closed-form optimum (published). The paper's plants
do not (the paper reports no gamma): for them the entry gives the bracket that
is proven here -- the Riccati existence test is infeasible at the lower end, and
a controller is certified (:func:`~hinf_casadi.certify`) at the upper end --
and the LMI solver's optimum only as a solver value with a tolerance (an order-2
design of the Controller 2 plant certifies below it). Tests recompute every
value (``tests/test_reference.py``).

:data:`PAPER_TABLE2` holds Table 2 of the paper (Section 4.2), :data:`PAPER_TABLE3` and
:data:`PAPER_PLATE_PEAKS_HZ` Table 3 and the plate's measured peaks (Section 5).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control as ct
import numpy as np

from ..exceptions import ParameterError
from ..models import ProofMassActuator, VirtualStructure
from ..plant import GeneralizedPlant, generalized_plant
from ..uncertainty import ActuatorUncertainty

__all__ = ["ReferencePlant", "REFERENCE_PLANTS", "reference_plant", "ncf_plant", "PAPER_TABLE2",
           "PAPER_TABLE3", "PAPER_PLATE_PEAKS_HZ"]

#: Table 2 of the paper: reduction at the 1st peak (146 Hz) of the SDOF object, in dB and
#: as efficiency in %, for (ErK, ErC) as fractions; ``None`` = "unstable" in the paper.
PAPER_TABLE2 = (
    {"erk": 0.0, "erc": 0.0, "controller1_db": -31.3, "controller2_db": -31.6,
     "controller1_eff": 97.3, "controller2_eff": 97.4},
    {"erk": 0.5, "erc": -0.5, "controller1_db": None, "controller2_db": -31.3,
     "controller1_eff": None, "controller2_eff": 97.3},
)

#: The paper's measured peaks with the actuator mounted (Table 3): 1st and "3rd" peak, Hz.
PAPER_PLATE_PEAKS_HZ = (114.0, 257.0)

#: Table 3 of the paper: reduction at the 1st (114 Hz) and 3rd (257 Hz) peak of the plate,
#: dB and efficiency %, for (ErK, ErC) as fractions (errors of the actual actuator with
#: respect to the model used for the controller design, Section 5.1).
PAPER_TABLE3 = (
    {"erk": 0.0, "erc": 0.0, "peak1_db": -12.8, "peak3_db": -14.1,
     "peak1_eff": 77.1, "peak3_eff": 80.3},
    {"erk": 0.5, "erc": 0.5, "peak1_db": -13.5, "peak3_db": -11.4,
     "peak1_eff": 78.9, "peak3_eff": 73.1},
    {"erk": -0.5, "erc": 0.5, "peak1_db": -14.0, "peak3_db": -14.8,
     "peak1_eff": 80.1, "peak3_eff": 81.8},
    {"erk": 0.5, "erc": -0.5, "peak1_db": -7.9, "peak3_db": -6.4,
     "peak1_eff": 59.7, "peak3_eff": 52.1},
    {"erk": -0.5, "erc": -0.5, "peak1_db": -7.5, "peak3_db": -6.9,
     "peak1_eff": 57.8, "peak3_eff": 54.8},
)


@dataclass(frozen=True)
class ReferencePlant:
    """One registry entry.

    Attributes
    ----------
    name : str
    description : str
    source : str
        Citation or measurement protocol for ``gamma_opt``.
    gamma_opt : float
        Optimal full-order H-infinity level (closed form), or for a measured
        entry the best estimate inside ``[gamma_lower, gamma_upper]``.
    rtol : float
        Relative accuracy with which ``gamma_opt`` is known.
    regular : bool
        Whether A1-A4 hold (Riccati path applicable).
    build : callable
        ``build() -> GeneralizedPlant``.
    gamma_lower, gamma_upper : float or None
        For a measured entry: the proven bracket (Riccati infeasible at the lower
        end; the best certified controller at the upper end). ``None`` for a
        closed form.
    """

    name: str
    description: str
    source: str
    gamma_opt: float
    rtol: float
    regular: bool
    build: Callable[[], GeneralizedPlant]
    gamma_lower: float | None = None
    gamma_upper: float | None = None

    @property
    def proven(self) -> str:
        """What is proven about the optimum, in words."""
        if self.gamma_lower is None and self.gamma_upper is None:
            return f"closed form: gamma_opt = {self.gamma_opt:.10g}"
        if self.gamma_lower is None:
            return (f"gamma_opt <= {self.gamma_upper:.10g} (a certified controller); the "
                    f"solver optimum {self.gamma_opt:.10g} is not a proven lower bound")
        return (f"gamma_opt in ({self.gamma_lower:.10g}, {self.gamma_upper:.10g}]: Riccati "
                "test infeasible below, a certified controller at the upper end")

    def plant(self) -> GeneralizedPlant:
        """Build the plant."""
        return self.build()


def ncf_plant(a: float) -> GeneralizedPlant:
    """Normalized-coprime-factor robust stabilization of P(s) = 1/(s - a).

    Generalized plant of || [I; K] (I - P K)^-1 [I, P] ||_inf with u = K y
    (positive feedback, the convention of McFarlane & Glover):
    x' = a x + w2 + u, z = [x + w1; u], y = x + w1.
    Its optimal level is gamma_opt = sqrt(1 + rho(X Z)) with X = Z =
    a + sqrt(a^2 + 1) the stabilizing solutions of the control and filter
    Riccati equations (Glover & McFarlane 1989); sqrt(2) for a = 0.
    """
    a = float(a)
    if not math.isfinite(a):
        raise ParameterError(f"a = {a!r}; allowed range: finite")
    A = np.array([[a]])
    B = np.array([[0.0, 1.0, 1.0]])
    C = np.array([[1.0], [0.0], [1.0]])
    D = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    sys = ct.ss(A, B, C, D, inputs=["w1", "w2", "u"], outputs=["z1", "z2", "y"],
                states=["x"], name=f"ncf_a{a:g}")
    return GeneralizedPlant(sys, 1, 1, name=f"ncf_a{a:g}")


def _ncf_gamma(a: float) -> float:
    x = a + math.sqrt(a * a + 1.0)
    return math.sqrt(1.0 + x * x)


def _paper2() -> GeneralizedPlant:
    act = ProofMassActuator.paper()
    return generalized_plant(act, VirtualStructure.paper(),
                             ActuatorUncertainty.fraction(act, 0.5, 0.5))


def _paper1() -> GeneralizedPlant:
    return generalized_plant(ProofMassActuator.paper(), VirtualStructure.paper())


def _other_pair() -> GeneralizedPlant:
    act = ProofMassActuator(0.1, 2000.0, 0.8)
    return generalized_plant(act, VirtualStructure(2e-5, 4.0e5, 0.0),
                             ActuatorUncertainty.fraction(act, 0.3, 0.3))


_MEASURED = ("measured with hinf_casadi: Riccati bisection bracket [{lo}, {hi}] (1e-4 rel.), "
             "LMI (Clarabel) optimum {lmi}, certified controller {cert} (hinf_norm)")

REFERENCE_PLANTS: dict[str, ReferencePlant] = {
    p.name: p
    for p in (
        ReferencePlant(
            "ncf_integrator",
            "Normalized coprime factor robust stabilization of P = 1/s",
            "Glover & McFarlane, IEEE TAC 34(8) 1989: gamma_opt = sqrt(1 + rho(XZ)); "
            "X = Z = 1 for P = 1/s, so gamma_opt = sqrt(2) = 1.41421356 "
            "(b_opt = 1/sqrt(2))",
            math.sqrt(2.0), 1e-9, True, lambda: ncf_plant(0.0)),
        ReferencePlant(
            "ncf_unstable",
            "Normalized coprime factor robust stabilization of P = 1/(s - 1)",
            "Glover & McFarlane, IEEE TAC 34(8) 1989: gamma_opt = sqrt(1 + (1 + sqrt 2)^2) "
            "= 2.61312593",
            _ncf_gamma(1.0), 1e-9, True, lambda: ncf_plant(1.0)),
        ReferencePlant(
            "paper_controller2",
            "Paper's Controller 2 plant: Table 1 actuator/virtual structure, +-50 % "
            "uncertainty, Q = 0.32, R = 1.4e4 (eqs 15-18)",
            _MEASURED.format(lo=13924.49, hi=13925.67, lmi=13925.30, cert=13926.53)
            + "; an order-2 CasADi design certifies 13925.033; the paper reports no gamma",
            13925.3, 2e-4, True, _paper2, gamma_lower=13924.49, gamma_upper=13925.033),
        ReferencePlant(
            "paper_controller1",
            "Paper's Controller 1 plant (no uncertainty channel); singular: w -> y' has a "
            "double zero at s = 0 (A4 fails)",
            "measured with hinf_casadi: LMI (Clarabel) optimum 13752.24, certified LMI "
            "controller 13753.26, eps-regularized Riccati 13753.37 (eps = 1 and 0.1)",
            13752.24, 2e-4, False, _paper1, gamma_upper=13753.258),
        ReferencePlant(
            "other_pair",
            "Another actuator/virtual-structure pair: m0 = 0.1 kg, k0 = 2000 N/m, c0 = 0.8 "
            "N s/m; mv = 2e-5 kg, kv = 4e5 N/m; +-30 % uncertainty",
            _MEASURED.format(lo=13780.87, hi=13782.03, lmi=13781.27, cert=13782.52),
            13781.3, 2e-4, True, _other_pair, gamma_lower=13780.87, gamma_upper=13782.52),
    )
}


def reference_plant(name: str) -> GeneralizedPlant:
    """Build a registered reference plant by name (see :data:`REFERENCE_PLANTS`).

    Parameters
    ----------
    name : str
        Registry key, e.g. ``"paper_controller2"``.

    Raises
    ------
    ParameterError
        Unknown name (the message lists the registered ones).
    """
    try:
        return REFERENCE_PLANTS[name].build()
    except KeyError:
        raise ParameterError(f"unknown reference plant {name!r}; allowed: "
                             f"{sorted(REFERENCE_PLANTS)}") from None
