"""Deprecated module path (removed in 0.3): measured structures moved.

The data forms live in :mod:`hinf_casadi.structures` (:class:`MeasuredStructure`,
:func:`validate_frd`, :func:`sample_frd`, :func:`frf_kind`), the measured loop in
:mod:`hinf_casadi.analysis.measured` and the data-based margin in
:mod:`hinf_casadi.robust.measured`.
"""

from ._deprecation import moved_attribute

_S, _A, _R = (
    "hinf_casadi.structures",
    "hinf_casadi.analysis.measured",
    "hinf_casadi.robust.measured",
)
_MOVED = {"FRF_KINDS": _S, "as_structure": _S, "frf_kind": _S, "frf_slopes": _S,
          "sample_frd": _S, "validate_frd": _S, "FRDNyquist": _A, "FRDPeakReduction": _A,
          "frd_closed_loop": _A, "frd_open_loop": _A, "frd_peak_reduction": _A,
          "FRDRobustnessReport": _R, "frd_robustness": _R}


def __getattr__(name):
    return moved_attribute(__name__, name, _MOVED)
