"""Structures: what the actuator is mounted on, in every form a user holds.

One concept, :class:`Structure`: the driving-point accelerance G(j w) = a_1 / f at the
actuator point ((m/s^2)/N), an optional state space, the driving-point impedance
Z_s = j w / G (N s/m; Re Z_s is the structure's own damping), a name and units.
:func:`as_structure` turns every accepted form into one:

* :class:`SDOFStructure` -- the simulation object of Section 4.1 (Fig. 5);
* :class:`PlateStructure` -- the Rayleigh-Ritz twin of the Section 5 plate;
* :class:`ModelStructure` -- any SISO python-control LTI model (``StateSpace``,
  ``TransferFunction``; :func:`chain_structure` builds passive N-DOF chains);
* :class:`MeasuredStructure` -- a measured FRF (``control.FrequencyResponseData``);
* ``None`` -- the design model (actuator + virtual structure, eqs 6-8).

Every ``structure=`` parameter of the package goes through :func:`as_structure`, so
the same structure in any of its forms gives the same results.
"""

from ._base import STRUCTURE_FORMS, ModelStructure, Structure
from .coerce import as_structure, describe_structure
from .generate import (
                       chain_structure,
                       damped_chain,
                       random_chain_structures,
                       sample_frd,
                       single_mode_structures,
)
from .kind import FRF_KINDS, frf_kind, frf_slopes
from .measured import MeasuredStructure, validate_frd
from .plate import PlateStructure
from .sdof import SDOFStructure

__all__ = [
    "Structure",
    "ModelStructure",
    "MeasuredStructure",
    "SDOFStructure",
    "PlateStructure",
    "as_structure",
    "describe_structure",
    "chain_structure",
    "damped_chain",
    "random_chain_structures",
    "single_mode_structures",
    "sample_frd",
    "validate_frd",
    "frf_kind",
    "frf_slopes",
    "FRF_KINDS",
    "STRUCTURE_FORMS",
]
