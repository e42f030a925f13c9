"""Certificates over the actuator-error box of eq (10): alpha*, beta*, measured data.

* :mod:`.loop` -- closed loops affine (rank-one) in the actuator errors;
* :mod:`.margin` -- the exact robust stability margin alpha* by zero exclusion;
* :mod:`.performance` -- in-band peaks and reductions at many box points;
* :mod:`.check` -- :func:`robustness`, the grid and the worst case;
* :mod:`.passivity` -- the exact passivity margin beta* and the added damping Re Z_a;
* :mod:`.sampled` -- the certificate of the impedance as implemented on a DSP chain
  (:func:`sampled_passivity`, the deficit curve d(f));
* :mod:`.measured` -- the data-based margin on a measured FRF;
* :mod:`.report` -- :class:`RobustnessReport`, the result.
"""

from .check import robustness
from .measured import FRDRobustnessReport, frd_robustness
from .passivity import (
    PassivityReport,
    actuator_impedance,
    added_damping_bounds,
    passivity,
    point_mass,
)
from .report import RobustnessReport
from .sampled import DeficitCheck, SampledPassivityReport, sampled_passivity

__all__ = ["RobustnessReport", "FRDRobustnessReport", "PassivityReport", "robustness",
           "passivity", "frd_robustness", "actuator_impedance", "added_damping_bounds",
           "point_mass", "SampledPassivityReport", "DeficitCheck", "sampled_passivity"]
