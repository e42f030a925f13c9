"""Paper designs shared by the archive, CLI and plotting tests (test helper, not collected)."""

from __future__ import annotations

import functools

import hinf_casadi as hc
from hinf_casadi.synthesis import synthesize


@functools.cache
def paper_design(uncertainty: bool = True) -> hc.Design:
    """Full-order design for the paper's Controller 2 (or 1) plant, paper defaults.

    Cached: Design is frozen, so sharing one instance between tests is safe.
    """
    act = hc.ProofMassActuator.paper()
    vs = hc.VirtualStructure.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5) if uncertainty else None
    return synthesize(hc.generalized_plant(act, vs, unc))
