"""The structure concept: one base class, one coercion (:func:`as_structure`).

A *structure* is whatever the actuator is mounted on. The toolkit never needs more
of it than its driving-point accelerance at the actuator point,

    G(j w) = a_1 / f    [(m/s^2)/N],

the force applied at that point to the acceleration measured there, and the
driving-point impedance derived from it (force per velocity, a damper positive),

    Z_s(j w) = j w / G(j w)    [N s/m],       Re Z_s = the structure's own damping.

Every form a user holds goes through :func:`as_structure` and comes out as a
:class:`Structure`:

==========================================  =========================================
given                                       becomes
==========================================  =========================================
``None``                                    ``None`` (the design model, eqs 6-8)
:class:`~hinf_casadi.SDOFStructure`         itself (m_1, k_1, c_1 of Section 4.1)
:class:`~hinf_casadi.PlateStructure`        itself (the Section 5 twin)
``control.StateSpace`` / ``TransferFunction``  :class:`ModelStructure` (SISO, continuous)
``control.FrequencyResponseData``           :class:`MeasuredStructure` (measured FRF)
any :class:`Structure`                      itself
==========================================  =========================================

A model has a state space (:meth:`Structure.state_space`), so every analysis is
exact on it; measured data have none, and the analyses that need poles either use a
data-based method (and say so) or refuse with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from ..exceptions import ParameterError
from ..lft import frf
from .kind import reject_kind

__all__ = ["Structure", "ModelStructure", "STRUCTURE_FORMS"]

#: the forms every ``structure=`` parameter accepts, for error messages
STRUCTURE_FORMS = ("None (the design model)", "SDOFStructure", "PlateStructure",
                   "a SISO control.StateSpace or control.TransferFunction (force -> "
                   "acceleration)", "control.FrequencyResponseData (a measured FRF)",
                   "any hinf_casadi.structures.Structure")


def _frequencies(frequency_hz) -> np.ndarray:
    f = np.asarray(frequency_hz, dtype=float)
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(f"frequency_hz = {frequency_hz!r}; allowed: finite values > 0 Hz")
    return f


class Structure:
    """What the actuator is mounted on: a driving-point accelerance at the actuator point.

    Subclasses provide :meth:`accelerance` and :meth:`state_space` (``None`` when only
    data exist) and a :attr:`name`; everything else follows from those. Units: force
    in N, acceleration in m/s^2, frequencies in Hz, impedance in N s/m.
    """

    #: units of :meth:`accelerance`
    units = "(m/s^2)/N"

    @property
    def name(self) -> str:
        """How reports name the structure."""
        return type(self).__name__

    @property
    def frequency_range_hz(self) -> tuple[float, float]:
        """Where :meth:`accelerance` is known: ``(0, inf)`` for a model, the data's range
        for a measurement."""
        return (0.0, math.inf)

    @property
    def has_model(self) -> bool:
        """True when a state space exists (exact poles, exact sampled loops)."""
        return self.state_space() is not None

    def state_space(self) -> ct.StateSpace | None:
        """Force (N) -> acceleration (m/s^2) at the actuator point, or ``None`` (data only)."""
        raise NotImplementedError

    def accelerance(self, frequency_hz) -> np.ndarray:
        """G(j w) in (m/s^2)/N at ``frequency_hz`` (Hz, > 0), same shape.

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies in Hz.

        Returns
        -------
        numpy.ndarray of complex
        """
        f = _frequencies(frequency_hz)
        g = frf(self.state_space(), 2 * math.pi * f.ravel())[:, 0, 0]
        return g.reshape(f.shape)

    def impedance(self, frequency_hz) -> np.ndarray:
        """Driving-point impedance Z_s(j w) = j w / G(j w) in N s/m (a damper positive).

        ``Re Z_s`` is the damping the structure itself has at the actuator point: the
        floor a sampled controller may rely on (see ``Implementation.passivity``).

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies in Hz (> 0).

        Returns
        -------
        numpy.ndarray of complex
        """
        f = _frequencies(frequency_hz)
        g = self.accelerance(f)
        with np.errstate(divide="ignore", invalid="ignore"):
            return 2j * math.pi * f / g

    def describe(self) -> str:
        """One phrase for reports, e.g. ``"SDOF object"`` or ``"given structure (6 states)"``."""
        return self.name

    def summary(self) -> str:
        """One line: what the structure is and where it is known."""
        lo, hi = self.frequency_range_hz
        where = "a model (state space)" if self.has_model else \
            f"measured data over {lo:.4g}-{hi:.4g} Hz"
        return f"{self.describe()}: {where}"

    def to_dict(self) -> dict:
        """Plain data: the kind, name, units and known frequency range."""
        lo, hi = self.frequency_range_hz
        return {"kind": type(self).__name__, "name": self.name, "units": self.units,
                "frequency_range_hz": [lo, hi], "has_model": self.has_model}


def _label(system) -> str:
    name = getattr(system, "name", "") or ""
    return name if name and not name.startswith("sys[") else ""


@dataclass(frozen=True, eq=False)
class ModelStructure(Structure):
    """Any SISO continuous-time LTI model of the driving-point accelerance.

    Parameters
    ----------
    system : control.StateSpace or control.TransferFunction
        Force (N) at the actuator point -> acceleration (m/s^2) there. A model that
        clearly looks like a receptance, a mobility or another quantity is rejected
        (end slopes, :func:`~hinf_casadi.structures.frf_kind`).
    label : str, optional
        Name for reports (default: the system's own name).

    Raises
    ------
    ParameterError
        Not SISO, not continuous time, non-finite matrices, or not an accelerance.
    """

    system: ct.StateSpace
    label: str = ""

    def __post_init__(self):
        system = self.system
        if isinstance(system, ct.TransferFunction):
            system = ct.ss(system)
        if not isinstance(system, ct.StateSpace):
            raise TypeError(f"system must be a control.StateSpace or TransferFunction, got "
                            f"{type(system).__name__}")
        if system.ninputs != 1 or system.noutputs != 1:
            raise ParameterError(
                f"structure must have 1 input (force) and 1 output (acceleration), got "
                f"{system.ninputs} inputs and {system.noutputs} outputs")
        if not system.isctime():
            raise ParameterError(f"structure.dt = {system.dt!r}; allowed: a continuous-time "
                                 "system (dt = 0)")
        mats = [np.asarray(M, dtype=float) for M in (system.A, system.B, system.C, system.D)]
        if not all(np.all(np.isfinite(M)) for M in mats):
            raise ParameterError("structure has non-finite matrix entries; allowed: finite")
        reject_kind(system, "structure (state-space model)")
        object.__setattr__(self, "system", system)
        object.__setattr__(self, "label", str(self.label or _label(system)))

    @property
    def name(self) -> str:
        """The label, else ``"given structure"``."""
        return self.label or "given structure"

    def state_space(self) -> ct.StateSpace:
        """The model itself."""
        return self.system

    def describe(self) -> str:
        """``"given structure (<label>: n states)"``."""
        label = f"{self.label}: " if self.label else ""
        return f"given structure ({label}{self.system.nstates} states)"

    def __eq__(self, other):
        if not isinstance(other, ModelStructure):
            return NotImplemented
        return all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(
            (self.system.A, self.system.B, self.system.C, self.system.D),
            (other.system.A, other.system.B, other.system.C, other.system.D), strict=True))

    def __hash__(self):
        return hash((type(self), self.system.nstates, self.label))
