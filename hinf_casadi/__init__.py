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

# --- certificate: H-infinity norm (norms.py) ---
# --- synthesis (synthesis/) ---
# --- analysis (analysis.py) ---
# --- robustness (robustness.py) ---
# --- archive / plots (archive.py, plotting.py) ---

__version__ = "0.1.0"

__all__ = [
    "ActuatorUncertainty",
    "ArchiveError",
    "AssumptionError",
    "CertificateError",
    "Design",
    "GeneralizedPlant",
    "HinfCasadiWarning",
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
    "lower_lft",
    "nominal_tf",
    "perturbed_tf",
    "propose_virtual_structure",
    "scale_plant",
    "transmissibility",
    "valid_band",
    "vco_state_space",
    "weight_tf",
]
