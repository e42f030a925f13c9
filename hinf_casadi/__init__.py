"""hinf_casadi: model-free robust H-infinity vibration control with a virtual controlled object.

The package is layered; a module imports only from its own layer or below (a test
keeps it so, function-level imports included)::

    0  _version, exceptions, _validate, _deprecation, _lru, _atomic, _jsonfmt, _tables
    1  lft, norms, _result, plotting/          LTI helpers, the H-infinity certificate, figures
    2  structures/, sampling                   what the actuator is mounted on; the DSP chain
    3  models, uncertainty                     actuator, virtual structure (eqs 1-14)
    4  plant, scaling, design, analysis/, identify   generalized plant (eqs 15-18), closed loops
    5  robust/                                 certificates: alpha*, beta*, measured data
    6  synthesis/                              full order (Riccati, LMI), fixed order (CasADi)
    7  dsp/                                    the controller on a DSP
    8  sweeps/                                 design-space sweeps
    9  paper/                                  Tables 2/3, Fig. 3/6, the plate, the benchmark
    10 io/, cli/                               archive, FRF files, the hinf-casadi command

The top level holds the workflow, from models to the DSP; everything else is in the
submodules (``hc.structures``, ``hc.synthesis``, ``hc.robust``, ``hc.analysis``,
``hc.dsp``, ``hc.io``, ``hc.plotting``, ``hc.paper``). Names that lived at the top level
before 0.2.1 still work there until 0.3, with a DeprecationWarning naming their place.

Sign convention: u = K y (positive feedback, the paper's Fig. 4(b)). With
python-control, close a loop with ``ct.feedback(G, K, sign=+1)``.
"""

import importlib as _importlib

from ._deprecation import moved_attribute as _moved
from ._version import __version__ as __version__
from .analysis import closed_loop, peak_reduction, stability_survey
from .design import Design
from .dsp import Implementation, implement
from .exceptions import (
    ArchiveError,
    AssumptionError,
    CertificateError,
    HinfCasadiWarning,
    ParameterError,
    SynthesisError,
)
from .identify import identify_actuator, uncertainty_from_fits
from .io import load_design, save_design
from .models import (
    ProofMassActuator,
    VirtualStructure,
    actual_system,
    propose_virtual_structure,
    valid_band,
)
from .norms import certify, hinf_norm
from .plant import GeneralizedPlant, generalized_plant
from .robust import (
    PassivityReport,
    RobustnessReport,
    SampledPassivityReport,
    actuator_impedance,
    passivity,
    robustness,
)
from .sampling import Butterworth, Sampled
from .structures import PlateStructure, SDOFStructure, Structure, as_structure, chain_structure
from .sweeps import pareto, sweep
from .synthesis import (
    AddedDamping,
    Hinf,
    MaxPoleFrequency,
    Passivity,
    RobustStability,
    StrictlyProper,
    damping_limit,
    synthesize,
)
from .uncertainty import ActuatorUncertainty

__all__ = [
    # models, structures, the generalized plant
    "ProofMassActuator",
    "VirtualStructure",
    "ActuatorUncertainty",
    "valid_band",
    "propose_virtual_structure",
    "Structure",
    "as_structure",
    "SDOFStructure",
    "PlateStructure",
    "chain_structure",
    "actual_system",
    "GeneralizedPlant",
    "generalized_plant",
    # synthesis and its requirements
    "synthesize",
    "Design",
    "Hinf",
    "RobustStability",
    "Passivity",
    "AddedDamping",
    "MaxPoleFrequency",
    "StrictlyProper",
    "damping_limit",
    # certificates and closed loops
    "hinf_norm",
    "certify",
    "robustness",
    "RobustnessReport",
    "passivity",
    "PassivityReport",
    "SampledPassivityReport",
    "actuator_impedance",
    "closed_loop",
    "peak_reduction",
    "stability_survey",
    # the DSP
    "Sampled",
    "Butterworth",
    "implement",
    "Implementation",
    # sweeps, measured data, files
    "sweep",
    "pareto",
    "identify_actuator",
    "uncertainty_from_fits",
    "save_design",
    "load_design",
    # exceptions and warnings
    "ParameterError",
    "SynthesisError",
    "CertificateError",
    "AssumptionError",
    "ArchiveError",
    "HinfCasadiWarning",
]

#: submodules loaded on first attribute access (matplotlib, dask, ... stay unimported)
_LAZY_MODULES = ("plotting", "paper", "cli")

#: names of the top level before 0.2.1 and where they are now (DeprecationWarning, until 0.3)
_MOVED = {}
for _mod, _names in {
    "hinf_casadi.models": ("check_design_condition", "transmissibility", "vco_state_space"),
    "hinf_casadi.structures": ("random_chain_structures", "sample_frd", "validate_frd",
                               "frf_kind"),
    "hinf_casadi.uncertainty": ("nominal_tf", "perturbed_tf", "weight_tf"),
    "hinf_casadi.scaling": ("PlantScaling", "scale_plant"),
    "hinf_casadi.lft": ("frf", "lower_lft"),
    "hinf_casadi.synthesis": ("AssumptionReport", "BalancedTruncation", "RequirementResult",
                              "balanced_truncation", "balanced_truncation_report",
                              "check_assumptions", "lmi_synthesis", "regularize",
                              "riccati_synthesis"),
    "hinf_casadi.norms": ("LoopCertificate", "NormCertificate", "hinf_norm_certificate"),
    "hinf_casadi.robust": ("added_damping_bounds", "FRDRobustnessReport"),
    "hinf_casadi.analysis": ("PeakReduction", "Resonance", "StabilitySurvey", "open_loop",
                             "FRDNyquist", "FRDPeakReduction", "frd_closed_loop",
                             "frd_open_loop"),
    "hinf_casadi.identify": ("ActuatorFit", "actuator_from_fits", "actuator_frf"),
    "hinf_casadi.dsp": ("BoxSimulation", "FsSweep", "QuantizationReport", "sweep_fs"),
    "hinf_casadi.sweeps": ("SweepCheck", "SweepChecks", "SweepResult", "load_sweep"),
    "hinf_casadi.io": ("DesignArchive", "load_archive", "register_dataclass", "load_structure",
                       "read_frf_csv", "read_frf_h5", "read_uff58", "save_frf_h5",
                       "write_frf_csv", "write_uff58"),
    "hinf_casadi.plotting": ("design_color", "plot_controller_bode", "plot_margin_vs_fs",
                             "plot_paper_frf", "plot_pareto", "plot_robustness", "save_figure"),
    "hinf_casadi.paper": ("PAPER_TABLE2", "PAPER_TABLE3", "PAPER_PLATE_PEAKS_HZ",
                          "REFERENCE_PLANTS", "ReferencePlant", "reference_plant", "PaperFRF",
                          "paper_frf", "calibrate_plate", "butterworth_lowpass",
                          "table3_analog", "reference_row", "plot_fig6",
                          "plot_transmissibility"),
}.items():
    _MOVED.update(dict.fromkeys(_names, _mod))
_MOVED["freqresp"] = ("hinf_casadi.lft", "frf")


def __getattr__(name):
    if name in _LAZY_MODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    return _moved(__name__, name, _MOVED)


def __dir__():
    return sorted(set(globals()) | set(_LAZY_MODULES))
