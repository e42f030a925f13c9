"""Eqs (10)-(14): actuator uncertainty as a feedback-type fluctuation P/(1 + Delta W)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hinf_casadi as hc
from hinf_casadi.uncertainty import vco_state_space_u_to_av, weight_state_space

TWO_PI = 2 * math.pi


def _poly_eval(tf, s):
    return complex(tf(s))


def test_fraction_and_validation(actuator):
    u = hc.ActuatorUncertainty.fraction(actuator, 0.5, 0.5)
    assert u.stiffness == pytest.approx(1759.0) and u.damping == pytest.approx(0.593)
    assert u.fractions_of(actuator) == pytest.approx((0.5, 0.5))
    msg = r"stiffness fraction = 1.0; allowed range: \[0.0, 1.0\)"
    with pytest.raises(hc.ParameterError, match=msg):
        hc.ActuatorUncertainty.fraction(actuator, 1.0, 0.5)
    with pytest.raises(hc.ParameterError, match="damping fraction = -0.1"):
        hc.ActuatorUncertainty.fraction(actuator, 0.5, -0.1)
    with pytest.raises(hc.ParameterError, match="uncertainty stiffness k_e = -1.0 N/m"):
        hc.ActuatorUncertainty(-1.0, 0.1)
    with pytest.raises(hc.ParameterError, match=r"k_e = 3518.0 N/m; allowed range: \[0, 3518.0\)"):
        hc.ActuatorUncertainty(3518.0, 0.1).validate_for(actuator)
    with pytest.raises(hc.ParameterError, match="c_e = 2.0 N s/m"):
        hc.ActuatorUncertainty(10.0, 2.0).validate_for(actuator)


def test_actual_actuator_eq10(actuator, uncertainty):
    a = uncertainty.actual(actuator, 1.0, -1.0)
    assert a.stiffness == pytest.approx(3518 * 1.5) and a.damping == pytest.approx(1.186 * 0.5)
    assert a.mass == actuator.mass


def _direct(actuator, vs, s):
    """u -> a_v straight from eqs (1)-(2) (x_1 = 0): a 2x2 impedance solve at s."""
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    mv, kv = vs.mass, vs.stiffness
    za = c0 * s + k0
    M = np.array([[mv * s**2 + za + kv, -za], [-za, m0 * s**2 + za]])
    xv, _ = np.linalg.solve(M, [-1.0, 1.0])
    return s**2 * xv


def test_nominal_tf_eq12_matches_equations_of_motion(actuator, vs, rng):
    P = hc.uncertainty.nominal_tf(actuator, vs)
    w = TWO_PI * 10 ** rng.uniform(0, 5, 25)
    Pt = np.array([_poly_eval(P, 1j * x) for x in w])
    Pd = np.array([_direct(actuator, vs, 1j * x) for x in w])
    np.testing.assert_allclose(Pt, Pd, rtol=1e-10)


def test_state_space_matches_eq12_above_20hz(actuator, vs, rng):
    """The realization (6)-(8) with output a_v has D = -1/m_v = -1e5, so below ~20 Hz its
    response (~1e-7) is lost to cancellation; above it agrees with eq (12)."""
    P = hc.uncertainty.nominal_tf(actuator, vs)
    G = vco_state_space_u_to_av(actuator, vs)
    w = TWO_PI * 10 ** rng.uniform(np.log10(20), 5, 25)
    Pt = np.array([_poly_eval(P, 1j * x) for x in w])
    np.testing.assert_allclose(hc.lft.frf(G, w)[:, 0, 0], Pt, rtol=1e-7)


def test_weight_tf_eq13_matches_physical_realization(actuator, vs, uncertainty, rng):
    W = hc.uncertainty.weight_tf(actuator, vs, uncertainty)
    Ws = weight_state_space(actuator, vs, uncertainty)
    w = TWO_PI * 10 ** rng.uniform(0, 5, 25)
    Wg = hc.lft.frf(Ws, w)[:, :, 0]
    Wt = np.array([[complex(W[i, 0](1j * x)) for i in range(2)] for x in w])
    np.testing.assert_allclose(Wt, Wg, rtol=1e-6, atol=1e-12)


def test_eq11_identity_random(actuator, vs, uncertainty, rng):
    """P~ = P / (1 + Delta W) (eqs 11-13) against the directly perturbed equations of motion,
    at 200 random (Delta_c, Delta_k) in [-1, 1]^2 and frequencies in 1 Hz - 100 kHz: <= 1e-9."""
    P = hc.uncertainty.nominal_tf(actuator, vs)
    W = hc.uncertainty.weight_tf(actuator, vs, uncertainty)
    worst = 0.0
    for _ in range(200):
        dk, dc = rng.uniform(-1, 1, 2)
        s = 1j * TWO_PI * 10 ** rng.uniform(0, 5)
        direct = _direct(uncertainty.actual(actuator, dk, dc), vs, s)
        rhs = _poly_eval(P, s) / (1 + dc * _poly_eval(W[0, 0], s) + dk * _poly_eval(W[1, 0], s))
        worst = max(worst, abs(direct - rhs) / abs(direct))
    assert worst <= 1e-9


def test_weight_realization_gives_eq11_above_20hz(actuator, vs, uncertainty, rng):
    """The same identity through the state-space realizations used in the generalized plant."""
    P = vco_state_space_u_to_av(actuator, vs)
    Ws = weight_state_space(actuator, vs, uncertainty)
    for _ in range(20):
        dk, dc = rng.uniform(-1, 1, 2)
        w = TWO_PI * 10 ** rng.uniform(np.log10(20), 5, 5)
        Pn = hc.lft.frf(P, w)[:, 0, 0]
        Wv = hc.lft.frf(Ws, w)[:, :, 0]
        rhs = Pn / (1 + dc * Wv[:, 0] + dk * Wv[:, 1])
        direct = np.array([_direct(uncertainty.actual(actuator, dk, dc), vs, 1j * x) for x in w])
        np.testing.assert_allclose(rhs, direct, rtol=1e-7)


def test_eq11_polynomial_form(actuator, vs, uncertainty, rng):
    """The same identity through the closed forms (12)-(13): P~ = -m0 s^4 / (D + Dc Nc + Dk Nk)."""
    P = hc.uncertainty.nominal_tf(actuator, vs)
    W = hc.uncertainty.weight_tf(actuator, vs, uncertainty)
    for _ in range(10):
        dk, dc = rng.uniform(-1, 1, 2)
        Pt = hc.uncertainty.perturbed_tf(actuator, vs, uncertainty, dk, dc)
        s = 1j * TWO_PI * 10 ** rng.uniform(1, 4)
        lhs = complex(Pt(s))
        rhs = complex(P(s)) / (1 + dc * complex(W[0, 0](s)) + dk * complex(W[1, 0](s)))
        assert abs(lhs - rhs) <= 1e-6 * abs(lhs)


def test_cv_must_be_zero(actuator):
    with pytest.raises(hc.ParameterError, match="c_v = 0"):
        hc.uncertainty.nominal_tf(actuator, hc.VirtualStructure(1e-5, 7e5, 1.0))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(dk=st.floats(-1, 1), dc=st.floats(-1, 1), log_f=st.floats(0, 5),
       frac_k=st.floats(0.01, 0.95), frac_c=st.floats(0.01, 0.95))
def test_eq11_identity_property(dk, dc, log_f, frac_k, frac_c):
    """Property form of eq (11) over every error box size up to 95 % (hypothesis, derandomized)."""
    actuator, vs = hc.ProofMassActuator.paper(), hc.VirtualStructure.paper()
    unc = hc.ActuatorUncertainty.fraction(actuator, frac_k, frac_c)
    P, W = hc.uncertainty.nominal_tf(actuator, vs), hc.uncertainty.weight_tf(actuator, vs, unc)
    s = 1j * TWO_PI * 10**log_f
    direct = _direct(unc.actual(actuator, dk, dc), vs, s)
    rhs = _poly_eval(P, s) / (1 + dc * _poly_eval(W[0, 0], s) + dk * _poly_eval(W[1, 0], s))
    assert abs(direct - rhs) <= 1e-9 * abs(direct)
