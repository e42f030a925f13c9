"""hinf_casadi: model-free robust H-infinity vibration control with a virtual controlled object.

Pipeline (one module per stage):

* :mod:`~hinf_casadi.models` -- actuator, virtual structure, actual structures (eqs 1-9)
* :mod:`~hinf_casadi.uncertainty` -- actuator errors as P/(1 + Delta W) (eqs 10-14)
* :mod:`~hinf_casadi.plant` -- generalized plants (eqs 15-18, Fig. 4(b))
* :mod:`~hinf_casadi.scaling` -- well-conditioned equivalent plants
* synthesis -- full order (Riccati, LMI) and fixed order (CasADi/IPOPT)
* certificate -- independent H-infinity norm, robustness over the actuator box
* analysis -- closed loops with actual structures, peak reduction (Section 4)
* archive / CLI -- HDF5 designs, ``hinf-casadi`` command
"""

from .design import Design
from .exceptions import (
    ArchiveError,
    AssumptionError,
    CertificateError,
    HinfCasadiWarning,
    ParameterError,
    SynthesisError,
)
from .lft import freqresp, lower_lft
from .models import (
    ProofMassActuator,
    SDOFStructure,
    VirtualStructure,
    actual_system,
    check_design_condition,
    propose_virtual_structure,
    transmissibility,
    valid_band,
    vco_state_space,
)
from .plant import GeneralizedPlant, generalized_plant
from .scaling import PlantScaling, scale_plant
from .uncertainty import ActuatorUncertainty, nominal_tf, perturbed_tf, weight_tf

# isort: split
# --- certificate: H-infinity norm (norms.py) ---
from .norms import NormCertificate, hinf_norm, hinf_norm_certificate

# isort: split
# --- synthesis (synthesis/) ---
from .reduction import BalancedTruncation, balanced_truncation, balanced_truncation_report
from .synthesis import (
    AssumptionReport,
    check_assumptions,
    lmi_synthesis,
    regularize,
    riccati_synthesis,
    synthesize,
)

# isort: split
# --- analysis (analysis.py) ---
from .analysis import PeakReduction, closed_loop, open_loop, peak_reduction
from .reference import REFERENCE_PLANTS, ReferencePlant, reference_plant

# isort: split
# --- robustness (robustness.py) ---
from .robustness import RobustnessReport, robustness

# isort: split
# --- archive / plots (archive.py, plotting.py) ---
from .archive import (
    DesignArchive,
    PaperFRF,
    load_archive,
    load_design,
    paper_frf,
    register_dataclass,
    save_design,
)
from .plotting import (
    plot_controller_bode,
    plot_fig6,
    plot_paper_frf,
    plot_robustness,
    plot_transmissibility,
    save_figure,
)

__version__ = "0.1.0"

__all__ = [
    "AssumptionReport",
    "PeakReduction",
    "REFERENCE_PLANTS",
    "ReferencePlant",
    "check_assumptions",
    "closed_loop",
    "lmi_synthesis",
    "open_loop",
    "peak_reduction",
    "reference_plant",
    "regularize",
    "riccati_synthesis",
    "BalancedTruncation",
    "balanced_truncation",
    "balanced_truncation_report",
    "synthesize",
    "ActuatorUncertainty",
    "ArchiveError",
    "AssumptionError",
    "CertificateError",
    "Design",
    "GeneralizedPlant",
    "HinfCasadiWarning",
    "NormCertificate",
    "ParameterError",
    "PlantScaling",
    "ProofMassActuator",
    "SDOFStructure",
    "SynthesisError",
    "VirtualStructure",
    "actual_system",
    "check_design_condition",
    "freqresp",
    "generalized_plant",
    "hinf_norm",
    "hinf_norm_certificate",
    "lower_lft",
    "nominal_tf",
    "perturbed_tf",
    "propose_virtual_structure",
    "scale_plant",
    "transmissibility",
    "valid_band",
    "vco_state_space",
    "weight_tf",
    "RobustnessReport",
    "robustness",
    "DesignArchive",
    "PaperFRF",
    "load_archive",
    "load_design",
    "paper_frf",
    "register_dataclass",
    "save_design",
    "plot_controller_bode",
    "plot_fig6",
    "plot_paper_frf",
    "plot_robustness",
    "plot_transmissibility",
    "save_figure",
]
