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


@pytest.fixture(scope="session")
def act(actuator):
    """Short name of the paper's actuator (the tests of the certificates and the limit)."""
    return actuator


@pytest.fixture(scope="session")
def unc(uncertainty):
    """Short name of the +-50 % box on k0 and c0."""
    return uncertainty


@pytest.fixture(scope="session")
def chain():
    """10 kHz, one sample of delay, Butterworth(4) at 2.5 kHz after the DAC."""
    return hc.Sampled(10e3, delay_samples=1, antialias=hc.Butterworth(4, cutoff_hz=2500.0))


@pytest.fixture(scope="session")
def lim_d(actuator, uncertainty, chain):
    """A coarse sampled damping limit: floor 50 N s/m above 1 kHz, 16 basis functions."""
    basis = hc.synthesis.LimitBasis(n_sections=6, n_taps=4, points_per_decade=25, n_images=6)
    return hc.damping_limit(actuator, uncertainty, (100.0, 1000.0), dsp=chain,
                            structure_damping_ns_per_m=50.0, above_hz=1000.0, basis=basis)
