"""The one coercion of every ``structure=`` argument: :func:`as_structure`.

See :mod:`hinf_casadi.structures` for the forms and what each becomes.
"""

from __future__ import annotations

import control as ct

from ._base import STRUCTURE_FORMS, ModelStructure, Structure
from .measured import MeasuredStructure

__all__ = ["as_structure", "describe_structure"]


def as_structure(structure, *, name: str | None = None) -> Structure | None:
    """The one coercion of every ``structure=`` argument.

    Parameters
    ----------
    structure : None, Structure, control.StateSpace, control.TransferFunction or
        control.FrequencyResponseData
        See the module docstring's table. ``None`` (the design model) passes through.
    name : str, optional
        Name of a model or data set that carries none.

    Returns
    -------
    Structure or None

    Raises
    ------
    TypeError
        Another type (the message lists the accepted forms).
    ParameterError
        A model or FRF that is not a SISO accelerance (shape, time domain, units by
        its end slopes, bad frequencies).

    Examples
    --------
    >>> import control as ct
    >>> from hinf_casadi.structures import as_structure
    >>> st = as_structure(ct.tf([1.0, 0.0, 0.0], [1.2, 10.95, 1e6]))  # the SDOF object
    >>> type(st).__name__, round(float(st.impedance(145.3).real), 6)   # Re Z_s = c_1
    ('ModelStructure', 10.95)
    """
    if structure is None or isinstance(structure, Structure):
        return structure
    if isinstance(structure, ct.FrequencyResponseData):
        return MeasuredStructure(structure, label=name or "")
    if isinstance(structure, (ct.StateSpace, ct.TransferFunction)):
        return ModelStructure(structure, label=name or "")
    raise TypeError(f"structure is a {type(structure).__name__}; allowed: "
                    + "; ".join(STRUCTURE_FORMS))


def describe_structure(structure) -> str:
    """What a loop is closed around, for reports: the design model or which structure.

    Parameters
    ----------
    structure : None or any form :func:`as_structure` accepts
        ``None`` is the design model (actuator + virtual structure, eqs 6-8).

    Returns
    -------
    str
        E.g. ``"design model"``, ``"SDOF object"`` (the paper's, Section 4.1),
        ``"SDOF structure (m1 = 2 kg, ...)"`` or ``"given structure (6 states)"``.

    Examples
    --------
    >>> from hinf_casadi.structures import SDOFStructure, describe_structure
    >>> describe_structure(None), describe_structure(SDOFStructure.paper())
    ('design model', 'SDOF object')
    """
    st = as_structure(structure)
    return "design model" if st is None else st.describe()
