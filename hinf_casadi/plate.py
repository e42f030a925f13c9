"""Deprecated module path (removed in 0.3): the plate twin moved.

:class:`PlateStructure` is in :mod:`hinf_casadi.structures`; the paper's calibration and
Table 3 (:func:`calibrate_plate`, :func:`table3_analog`) are in :mod:`hinf_casadi.paper`.
"""

from ._deprecation import moved_attribute

_P = "hinf_casadi.paper"
_MOVED = {"PlateStructure": "hinf_casadi.structures", "calibrate_plate": _P,
          "butterworth_lowpass": _P, "table3_analog": _P, "PAPER_PLATE_PEAKS_HZ": _P,
          "PAPER_TABLE3": _P, "TABLE3_CUTOFF_HZ": _P}


def __getattr__(name):
    return moved_attribute(__name__, name, _MOVED)
