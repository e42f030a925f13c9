"""Deprecated module path (removed in 0.3): reference data moved to :mod:`hinf_casadi.paper`."""

from ._deprecation import moved_attribute

_MOVED = {name: "hinf_casadi.paper" for name in (
    "ReferencePlant", "REFERENCE_PLANTS", "reference_plant", "ncf_plant", "PAPER_TABLE2",
    "PAPER_TABLE3", "PAPER_PLATE_PEAKS_HZ")}


def __getattr__(name):
    return moved_attribute(__name__, name, _MOVED)
