"""Closed loops with actual structures and the reduction metric (Section 4)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.exceptions import ParameterError
from hinf_casadi.lft import frf


@pytest.fixture(scope="module")
def setup():
    return hc.SDOFStructure.paper(), hc.ProofMassActuator.paper()


def _gain(k):
    return ct.ss([], [], [], [[k]])


def test_open_loop_peak_at_146_hz(setup):
    st, act = setup
    r = hc.peak_reduction(_gain(0.0), structure=st, actuator=act, band=(50.0, 1000.0))
    assert 145.0 <= r.peak_frequency_hz <= 146.0
    assert r.stable and r.reduction_db == pytest.approx(0.0, abs=1e-12)
    # the peak is a local maximum of |T_ol|
    w = 2 * np.pi * r.peak_frequency_hz * np.array([0.999, 1.0, 1.001])
    g = np.abs(frf(hc.analysis.open_loop(st, act), w)[:, 0, 0])
    assert g[1] > g[0] and g[1] > g[2]


def test_closed_loop_matches_feedback_identity(setup):
    st, act = setup
    k = 2e-3
    G = hc.actual_system(st, act)
    w = 2 * np.pi * np.array([30.0, 146.0, 500.0])
    H = frf(G, w)[:, 0, :]
    expected = H[:, 0] / (1 - k * H[:, 1])  # u = k a_1, a_1 = G_f f + G_u u
    got = frf(hc.closed_loop(_gain(k), structure=st, actuator=act), w)[:, 0, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    # K = 0 closed loop is the open loop
    np.testing.assert_allclose(frf(hc.closed_loop(_gain(0.0), structure=st, actuator=act), w),
                               frf(hc.analysis.open_loop(st, act), w), rtol=1e-12)


def test_efficiency_identity(setup):
    st, act = setup
    r = hc.peak_reduction(_gain(2e-3), structure=st, actuator=act)
    assert r.stable
    assert r.efficiency_percent == pytest.approx(100 * (1 - 10 ** (r.reduction_db / 20)),
                                                 rel=1e-12)
    assert r.reduction_db == pytest.approx(20 * math.log10(r.closed_loop_gain
                                                           / r.open_loop_gain), rel=1e-12)


def test_unstable_loop_is_reported_not_raised(setup):
    st, act = setup
    r = hc.peak_reduction(
        _gain(10.0), structure=st, actuator=act
    )  # u = 10 a_1 destabilizes (pole at +4.6 rad/s)
    assert not r.stable
    assert math.isnan(r.reduction_db) and math.isnan(r.efficiency_percent)
    assert r.max_pole_real >= 0
    assert "UNSTABLE" in r.summary()


def test_band_validation(setup):
    st, act = setup
    with pytest.raises(ParameterError, match="band"):
        hc.peak_reduction(_gain(0.0), structure=st, actuator=act, band=(500.0, 100.0))
    with pytest.raises(ParameterError, match="band"):
        hc.peak_reduction(_gain(0.0), structure=st, actuator=act, band=50.0)


def test_table2_controller2_target(setup):
    st, act = setup
    g2 = hc.generalized_plant(act, hc.VirtualStructure.paper(),
                              hc.ActuatorUncertainty.fraction(act, 0.5, 0.5))
    d = hc.synthesis.riccati_synthesis(g2)
    for erk, erc in ((0.0, 0.0), (0.5, -0.5)):
        r = hc.peak_reduction(
            d, structure=st, actuator=act.with_errors(erk, erc)
        )  # a Design is accepted
        assert r.stable
        assert r.reduction_db <= -30.5
        assert 145.0 <= r.peak_frequency_hz <= 146.5


def _two_dof_chain(m=(1.0, 0.5), k=(4e5, 2e5), zeta=0.01):
    """Force at mass 1 -> acceleration of mass 1 of a grounded 2-DOF chain (modes in band)."""
    m1, m2 = m
    k1, k2 = k
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    w = np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    C = 2 * zeta * np.sqrt(k1 * m1) / w.min() * K / np.sqrt(k1 / m1)  # light stiffness-prop.
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((2, 1)), Minv[:, :1]])
    Cy = (-Minv @ K)[:1]
    Cv = (-Minv @ C)[:1]
    return ct.ss(A, B, np.hstack([Cy, Cv]), Minv[:1, :1]), w / (2 * np.pi)


def test_every_resonance_in_band_is_reported(setup):
    """A 2-mode structure: both modes are listed with their own reduction."""
    _, act = setup
    G, fn = _two_dof_chain()
    assert np.all((fn > 50) & (fn < 1000))
    K = _gain(2e-3)
    r = hc.peak_reduction(K, structure=G, actuator=act)
    assert r.stable and len(r.resonances) == 2
    ol, cl = hc.analysis.open_loop(G, act), hc.closed_loop(K, structure=G, actuator=act)
    for res in r.resonances:
        w = 2 * np.pi * res.frequency_hz
        g_ol = abs(frf(ol, w)[0, 0, 0])
        assert res.open_loop_gain == pytest.approx(g_ol, rel=1e-9)
        # a local maximum of the open loop
        assert g_ol > abs(frf(ol, w * 0.999)[0, 0, 0]) and g_ol > abs(frf(ol, w * 1.001)[0, 0, 0])
        assert res.reduction_db == pytest.approx(
            20 * math.log10(abs(frf(cl, w)[0, 0, 0]) / g_ol), rel=1e-9)
    # the headline figure is the highest resonance's
    top = max(r.resonances, key=lambda x: x.open_loop_gain)
    assert r.peak_frequency_hz == top.frequency_hz and r.reduction_db == top.reduction_db
    assert "other resonances" in r.summary()
