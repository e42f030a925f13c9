"""Closed loops with an actual structure and the paper's reduction metric (Section 4).

* :mod:`.loops` -- :func:`closed_loop`, :func:`open_loop` (f -> a_1 with and without
  control) on every form of structure;
* :mod:`.reduction` -- :func:`peak_reduction` (Table 2's metric, every resonance in a
  band, the peak-to-peak figure);
* :mod:`.measured` -- the same on a measured FRF (eq F1, a Nyquist test);
* :mod:`.survey` -- :func:`stability_survey` over many structures (Monte Carlo).
"""

from .._deprecation import moved_attribute
from .loops import closed_loop, open_loop
from .measured import FRDNyquist, FRDPeakReduction, frd_closed_loop, frd_open_loop
from .reduction import PEAK_TO_PEAK_RANGE_HZ, peak_reduction
from .results import PeakReduction, Resonance
from .survey import BOX_POINTS_3X3, StabilitySurvey, stability_survey

__all__ = ["closed_loop", "open_loop", "peak_reduction", "stability_survey", "PeakReduction",
           "Resonance", "StabilitySurvey", "FRDPeakReduction", "FRDNyquist", "frd_closed_loop",
           "frd_open_loop", "PEAK_TO_PEAK_RANGE_HZ", "BOX_POINTS_3X3"]

_MOVED = {"PaperFRF": "hinf_casadi.paper", "paper_frf": "hinf_casadi.paper"}


def __getattr__(name):
    return moved_attribute(__name__, name, _MOVED)
