"""SDOF models: the mass-spring-damper base and the structure of Section 4.1 (Fig. 5).

Units are SI throughout: kg, N/m, N s/m, Hz for anything named ``*_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from .. import _validate as v
from ..exceptions import ParameterError
from ._base import Structure

__all__ = ["MassSpringDamper", "SDOFStructure"]


@dataclass(frozen=True)
class MassSpringDamper:
    """Common part of the SDOF models: validated mass (kg), stiffness (N/m), damping (N s/m).

    Shared by the structure of Section 4.1 and by the actuator and the virtual structure
    of :mod:`hinf_casadi.models`.
    """

    mass: float
    stiffness: float
    damping: float

    #: how the model is named in error messages
    _label = "model"

    def __post_init__(self):
        label = self._label
        object.__setattr__(self, "mass", v.positive(f"{label} mass", self.mass, "kg"))
        object.__setattr__(self, "stiffness",
                           v.positive(f"{label} stiffness", self.stiffness, "N/m"))
        object.__setattr__(self, "damping",
                           v.nonnegative(f"{label} damping", self.damping, "N s/m"))

    @property
    def natural_frequency_hz(self) -> float:
        """Undamped natural frequency sqrt(k/m)/(2 pi) in Hz."""
        return math.sqrt(self.stiffness / self.mass) / (2 * math.pi)


@dataclass(frozen=True)
class SDOFStructure(MassSpringDamper, Structure):
    """SDOF controlled object of the simulation study (paper Section 4.1, Fig. 5).

    Parameters
    ----------
    mass, stiffness, damping : float
        m_1 in kg (> 0), k_1 in N/m (> 0), c_1 in N s/m (>= 0).
    """

    _label = "structure"

    @classmethod
    def paper(cls) -> SDOFStructure:
        """Section 4.1: m_1 = 1.2 kg, k_1 = 1.0e6 N/m, c_1 = 10.95 N s/m (145.3 Hz)."""
        return cls(1.2, 1.0e6, 10.95)

    def state_space(self) -> ct.StateSpace:
        """Force (N) to acceleration (m/s^2) model, states [x_1, xd_1]."""
        m, k, c = self.mass, self.stiffness, self.damping
        A = np.array([[0.0, 1.0], [-k / m, -c / m]])
        B = np.array([[0.0], [1.0 / m]])
        C = np.array([[-k / m, -c / m]])
        D = np.array([[1.0 / m]])
        return ct.ss(A, B, C, D, inputs=["f"], outputs=["a_1"], states=["x_1", "xd_1"],
                     name="sdof_structure")

    def impedance(self, frequency_hz) -> np.ndarray:
        """Z_s(j w) = m_1 j w + c_1 + k_1 / (j w) in N s/m (so Re Z_s = c_1 at every w)."""
        w = 2 * math.pi * np.asarray(frequency_hz, dtype=float)
        if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ParameterError(f"frequency_hz = {frequency_hz!r}; allowed: finite values "
                                 "> 0 Hz")
        return 1j * w * self.mass + self.damping + self.stiffness / (1j * w)

    @property
    def name(self) -> str:
        """``"SDOF object"`` for the paper's, else ``"SDOF structure"``."""
        return "SDOF object" if self == SDOFStructure.paper() else "SDOF structure"

    def describe(self) -> str:
        """``"SDOF object"`` (Section 4.1) or ``"SDOF structure (m1 = ..., ...)"``."""
        if self == SDOFStructure.paper():
            return "SDOF object"
        return (f"SDOF structure (m1 = {self.mass:.4g} kg, k1 = {self.stiffness:.4g} N/m, "
                f"c1 = {self.damping:.4g} N s/m)")
