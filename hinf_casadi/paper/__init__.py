"""The paper's own data and experiments: Tables 2 and 3, Fig. 6, the plate, reference rows.

* :mod:`.reference` -- Table 2 (:data:`PAPER_TABLE2`), Table 3 (:data:`PAPER_TABLE3`),
  the plate's measured peaks, and reference generalized plants with their known gamma
  (:data:`REFERENCE_PLANTS`, :func:`reference_plant`);
* :mod:`.fig6` -- the frequency responses of Fig. 6 (:func:`paper_frf`);
* :mod:`.figures` -- Fig. 3 and Fig. 6 computed and drawn;
* :mod:`.plate` -- the twin's clamp calibration (:func:`calibrate_plate`) and Table 3
  on the twin (:func:`table3_analog`);
* :mod:`.controller2` -- Controller 2 as a sweep row (:func:`reference_row`);
* :mod:`.benchmark` -- full order vs balanced truncation vs direct fixed order on the
  paper's plant (``hinf-casadi bench``).
"""

from .controller2 import reference_row
from .fig6 import PaperFRF, paper_frf
from .figures import plot_fig6, plot_transmissibility
from .plate import TABLE3_CUTOFF_HZ, butterworth_lowpass, calibrate_plate, table3_analog
from .reference import (
    PAPER_PLATE_PEAKS_HZ,
    PAPER_TABLE2,
    PAPER_TABLE3,
    REFERENCE_PLANTS,
    ReferencePlant,
    ncf_plant,
    reference_plant,
)

__all__ = ["PAPER_TABLE2", "PAPER_TABLE3", "PAPER_PLATE_PEAKS_HZ", "REFERENCE_PLANTS",
           "ReferencePlant", "reference_plant", "ncf_plant", "PaperFRF", "paper_frf",
           "calibrate_plate", "table3_analog", "butterworth_lowpass", "TABLE3_CUTOFF_HZ",
           "reference_row", "plot_fig6", "plot_transmissibility"]
