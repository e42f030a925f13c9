"""Shared fixtures: the paper's models (Table 1, Section 4.1)."""

from __future__ import annotations

import numpy as np
import pytest

import hinf_casadi as hc


@pytest.fixture(scope="session")
def actuator():
    return hc.ProofMassActuator.paper()


@pytest.fixture(scope="session")
def vs():
    return hc.VirtualStructure.paper()


@pytest.fixture(scope="session")
def uncertainty(actuator):
    return hc.ActuatorUncertainty.fraction(actuator, 0.5, 0.5)


@pytest.fixture(scope="session")
def plant2(actuator, vs, uncertainty):
    """The paper's Controller 2 generalized plant (+-50 %, Q = 0.32, R = 1.4e4)."""
    return hc.generalized_plant(actuator, vs, uncertainty)


@pytest.fixture(scope="session")
def plant1(actuator, vs):
    """The paper's Controller 1 generalized plant (no uncertainty channels)."""
    return hc.generalized_plant(actuator, vs, None)


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)
