"""Eqs (1)-(9): actuator, virtual structure, transmissibility, valid band, actual system."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.models import _eq9_margin

TWO_PI = 2 * math.pi


def test_paper_parameters(actuator, vs):
    assert (actuator.mass, actuator.stiffness, actuator.damping) == (0.2013, 3518.0, 1.186)
    assert (vs.mass, vs.stiffness, vs.damping) == (1e-5, 7.0e5, 0.0)
    s = hc.SDOFStructure.paper()
    assert (s.mass, s.stiffness, s.damping) == (1.2, 1.0e6, 10.95)


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: hc.ProofMassActuator(0.0, 1.0, 1.0), "actuator mass = 0.0 kg; allowed range: > 0"),
        (lambda: hc.ProofMassActuator(-1, 1.0, 1.0), "actuator mass"),
        (lambda: hc.ProofMassActuator(1, 0.0, 1.0), "actuator stiffness = 0.0 N/m"),
        (lambda: hc.ProofMassActuator(1, 1.0, -1e-3), "actuator damping = -0.001 N s/m; allowed"),
        (lambda: hc.ProofMassActuator(1, math.inf, 1.0), "actuator stiffness must be finite"),
        (lambda: hc.ProofMassActuator(1, math.nan, 1.0), "actuator stiffness must be finite"),
        (lambda: hc.ProofMassActuator("a", 1.0, 1.0), "actuator mass must be a real number"),
        (lambda: hc.VirtualStructure(0.0, 1.0), "virtual structure mass"),
        (lambda: hc.VirtualStructure(1e-5, -7e5), "virtual structure stiffness"),
        (lambda: hc.VirtualStructure(1e-5, 7e5, -1.0), "virtual structure damping"),
        (lambda: hc.SDOFStructure(1.2, 0.0, 1.0), "structure stiffness"),
        (lambda: hc.SDOFStructure(1.2, 1e6, math.nan), "structure damping must be finite"),
    ],
)
def test_constructor_validation(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()


def test_virtual_structure_must_be_light_and_stiff(actuator):
    with pytest.raises(hc.ParameterError, match=r"virtual structure mass = 0.1 kg; allowed range"):
        hc.models.vco_state_space(actuator, hc.VirtualStructure(0.1, 7e5))
    with pytest.raises(hc.ParameterError, match=r"virtual structure stiffness = 5000.0 N/m"):
        hc.valid_band(actuator, hc.VirtualStructure(1e-5, 5e3))


def _den(actuator, vs):
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    mv, kv = vs.mass, vs.stiffness
    return [m0 * mv, (m0 + mv) * c0, (m0 + mv) * k0 + m0 * kv, c0 * kv, k0 * kv]


def test_vco_poles_are_roots_of_eq12_denominator(actuator, vs):
    G = hc.models.vco_state_space(actuator, vs)
    assert G.input_labels == ["w", "u"]
    assert G.state_labels == ["x_v", "x_0", "xd_v", "xd_0"]
    poles = np.sort_complex(np.linalg.eigvals(G.A))
    roots = np.sort_complex(np.roots(_den(actuator, vs)))
    np.testing.assert_allclose(poles, roots, rtol=1e-9)


def test_vco_equations_of_motion(actuator, vs, rng):
    """Residual of eqs (1)-(2) for a random state and input is zero."""
    G = hc.models.vco_state_space(actuator, vs)
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    mv, kv, cv = vs.mass, vs.stiffness, vs.damping
    for _ in range(5):
        x = rng.standard_normal(4) * [1e-6, 1e-4, 1e-3, 1e-2]
        w, u = rng.standard_normal(2)
        xd = np.asarray(G.A) @ x + np.asarray(G.B) @ [w, u]
        xv, x0, vv, v0 = x
        av, a0 = xd[2], xd[3]
        r1 = m0 * a0 + c0 * (v0 - vv) + k0 * (x0 - xv) - u
        # eq (2) with x_1 replaced by the disturbance force w = c_v xd_1 + k_v x_1 (eq 5)
        r2 = mv * av + cv * vv + kv * xv + c0 * (vv - v0) + k0 * (xv - x0) - w + u
        assert abs(r1) <= 1e-9 * (abs(u) + k0 * np.abs(x).max() + 1)
        assert abs(r2) <= 1e-9 * (abs(u) + kv * np.abs(x).max() + 1)
        y = np.asarray(G.C) @ x + np.asarray(G.D) @ [w, u]
        assert y[4] == pytest.approx(av, rel=1e-12, abs=1e-9)


def test_transmissibility_matches_state_space(actuator, vs):
    """Eq (3) equals (c_v s + k_v) * (X_v / W) from eqs (6)-(8)."""
    T = hc.models.transmissibility(actuator, vs)
    G = hc.models.vco_state_space(actuator, vs)[0, 0]  # w -> x_v
    w = TWO_PI * np.logspace(0, 5, 41)
    Tg = hc.lft.frf(G, w)[:, 0, 0] * (vs.stiffness + 1j * w * vs.damping)
    Tt = np.array([complex(T(1j * wi)) for wi in w])
    np.testing.assert_allclose(Tt, Tg, rtol=1e-6)


def test_transmissibility_is_one_in_control_band(actuator, vs):
    """Eq (4): T_xv x1 ~ 1 in the 50-1000 Hz control band (gain within 1 %, phase within 1 deg)."""
    G = hc.models.vco_state_space(actuator, vs)[0, 0]
    w = TWO_PI * np.logspace(np.log10(50), 3, 30)
    T = hc.lft.frf(G, w)[:, 0, 0] * vs.stiffness
    assert np.max(np.abs(np.abs(T) - 1)) < 0.01
    assert np.max(np.abs(np.angle(T, deg=True))) < 1.0


def test_valid_band_roots_of_eq9(actuator, vs):
    lo, hi = hc.valid_band(actuator, vs)
    assert lo == pytest.approx(20.99, abs=0.01)
    assert hi == pytest.approx(42.2e3, rel=1e-3)
    # the edges are the undamped natural frequencies of the 2DOF system
    M = np.diag([vs.mass, actuator.mass])
    k0, kv = actuator.stiffness, vs.stiffness
    K = np.array([[k0 + kv, -k0], [-k0, k0]])
    wn = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / TWO_PI
    np.testing.assert_allclose([lo, hi], wn, rtol=1e-10)
    # (9) holds strictly inside, fails just outside
    for f, sign in [(lo * 0.999, -1), (lo * 1.001, 1), (1e3, 1), (hi * 0.999, 1), (hi * 1.001, -1)]:
        assert np.sign(_eq9_margin(actuator, vs, TWO_PI * f)) == sign


def test_check_design_condition(actuator, vs):
    hc.models.check_design_condition(actuator, vs, 50.0, 1000.0)
    with pytest.raises(hc.ParameterError, match=r"lower edge f_low = 10 Hz violates eq \(9\)"):
        hc.models.check_design_condition(actuator, vs, 10.0, 1000.0)
    with pytest.raises(hc.ParameterError, match=r"upper edge f_high = 50000 Hz .* above"):
        hc.models.check_design_condition(actuator, vs, 50.0, 5e4)
    with pytest.raises(hc.ParameterError, match="f_high = 40.0 Hz must be greater"):
        hc.models.check_design_condition(actuator, vs, 50.0, 40.0)


def test_propose_virtual_structure(actuator):
    vs = hc.propose_virtual_structure(actuator, 50.0, 5000.0, margin=10)
    lo, hi = hc.valid_band(actuator, vs)
    assert lo < 50.0
    assert hi == pytest.approx(5e4, rel=1e-6)
    with pytest.raises(hc.ParameterError, match="actuator's natural frequency"):
        hc.propose_virtual_structure(actuator, 10.0, 1000.0)


def test_sdof_open_loop_peak(actuator):
    """The paper's SDOF object with the actuator attached peaks near 146 Hz (Fig. 6)."""
    G = hc.actual_system(hc.SDOFStructure.paper(), actuator)[0, 0]
    f = np.linspace(100, 200, 20001)
    mag = np.abs(hc.lft.frf(G, TWO_PI * f)[:, 0, 0])
    assert 145.0 <= f[np.argmax(mag)] <= 146.5


def test_actual_system_general_structure_matches_sdof(actuator, rng):
    """A structure given as a StateSpace gives the same loop as the SDOFStructure path."""
    s = hc.SDOFStructure.paper()
    G1 = hc.actual_system(s, actuator)
    G2 = hc.actual_system(s.state_space(), actuator)
    w = TWO_PI * rng.uniform(1, 5000, 20)
    np.testing.assert_allclose(hc.lft.frf(G1, w), hc.lft.frf(G2, w), rtol=1e-9)
    # a 2-mode structure in modal form: residues give a force -> acceleration model
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.diag([1e6, 4e6]), -np.diag([5.0, 9.0])]])
    B = np.array([[0], [0], [1.0], [0.5]])
    C = np.hstack([-np.array([[1e6, 2e6]]), -np.array([[5.0, 4.5]])])
    D = np.array([[1.25]])
    G3 = hc.actual_system(ct.ss(A, B, C, D), actuator)
    assert G3.nstates == 6 and G3.input_labels == ["f", "u"]
    assert np.all(np.linalg.eigvals(G3.A).real < 0)


def test_actual_system_physics(actuator):
    """SDOF case: u -> a_1 equals -(m0 s^2) u / (m0 s^2 + c0 s + k0) / (structure + actuator)."""
    s = hc.SDOFStructure.paper()
    G = hc.actual_system(s, actuator)
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    m1, k1, c1 = s.mass, s.stiffness, s.damping
    for f in [10.0, 146.0, 700.0]:
        jw = 1j * TWO_PI * f
        za = c0 * jw + k0  # actuator spring/damper impedance
        # x0, x1 from [m0 s^2 + za, -za; -za, m1 s^2 + c1 s + k1 + za] [x0; x1] = [u; f - u]
        M = np.array([[m0 * jw**2 + za, -za], [-za, m1 * jw**2 + c1 * jw + k1 + za]])
        x_u = np.linalg.solve(M, [1.0, -1.0])
        x_f = np.linalg.solve(M, [0.0, 1.0])
        H = hc.lft.frf(G, TWO_PI * f)[0, 0]
        np.testing.assert_allclose(H, [jw**2 * x_f[1], jw**2 * x_u[1]], rtol=1e-9)


def test_actual_system_bad_input(actuator):
    with pytest.raises(ValueError, match="1 input"):
        hc.actual_system(ct.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2))), actuator)
    with pytest.raises(TypeError, match="structure is a str; allowed"):
        hc.actual_system("plate", actuator)


def test_with_errors(actuator):
    a = actuator.with_errors(0.5, -0.5)
    assert a.stiffness == pytest.approx(1.5 * 3518) and a.damping == pytest.approx(0.5 * 1.186)
    with pytest.raises(hc.ParameterError, match="erk"):
        actuator.with_errors(-1.0, 0.0)
