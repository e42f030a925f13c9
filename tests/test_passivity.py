"""Driving-point impedance, added damping and the passivity margin beta* (exact)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from _designs import paper_design

import hinf_casadi as hc
from hinf_casadi.analysis import closed_loop
from hinf_casadi.lft import frf


def _bandpass():
    """A 2-state velocity band-pass found by a seeded search: passive over the +-50 % box."""
    w1 = 2 * np.pi * 20.2475
    return ct.ss(ct.tf([15.6, 0.0], [1.0, 2 * 0.9006 * w1, w1 * w1]))


def test_impedance_is_the_closed_loop_of_eqs_1_2(act):
    """v = Y f / (1 + Y Z_a) for the SDOF object: Z_a derived from eqs (1)-(2) is right."""
    K = paper_design().controller
    st = hc.SDOFStructure.paper()
    f = np.array([5.0, 21.0, 25.0, 146.0, 1000.0, 3e4])
    s = 2j * np.pi * f
    za = hc.actuator_impedance(K, actuator=act, frequency_hz=f)
    Y = s / (st.mass * s * s + st.damping * s + st.stiffness)
    T = frf(closed_loop(K, structure=st, actuator=act), 2 * np.pi * f)[:, 0, 0]  # f -> a_1 = s v
    np.testing.assert_allclose(T, s * Y / (1 + Y * za), rtol=1e-9)


def test_bare_actuator_is_passive_and_adds_its_damping(act, unc):
    z = hc.actuator_impedance(ct.ss([], [], [], [[0.0]]), actuator=act, frequency_hz=[1e3, 1e4])
    np.testing.assert_allclose(z.real, act.damping, rtol=2e-3)     # c0 above the mode
    rep = hc.passivity(ct.ss([], [], [], [[0.0]]), actuator=act, uncertainty=unc)
    assert rep.certified and rep.margin == pytest.approx(2.0)      # up to the box limit
    assert rep.margin == rep.box_limit and rep.destabilizing_structure() is None


def test_worst_case_damping_is_the_minimum_over_a_dense_box(act, unc):
    K = _bandpass()
    f = np.geomspace(10.0, 2e3, 40)
    nominal, worst, where = hc.robust.added_damping_bounds(
        K, actuator=act, uncertainty=unc, frequency_hz=f
    )
    g = np.linspace(-1.0, 1.0, 41)
    dense = np.full(f.shape, np.inf)
    for dk in g:
        for dc in g:
            z = hc.actuator_impedance(K, actuator=unc.actual(act, dk, dc), frequency_hz=f).real
            dense = np.minimum(dense, z)
    # exact minimum is below every grid value and within the grid's resolution of it
    assert np.all(worst <= dense + 1e-9 * np.abs(dense))
    np.testing.assert_allclose(worst, dense, rtol=2e-3, atol=1e-6)
    assert np.all(np.max(np.abs(where), axis=1) == pytest.approx(1.0))  # on the boundary
    np.testing.assert_allclose(
        nominal, hc.actuator_impedance(K, actuator=act, frequency_hz=f).real, rtol=1e-12
    )


def _beta_bisection(K, act, unc, f):
    """Reference beta*: bisection on the box scaling, Re Z_a evaluated directly on a dense
    boundary grid of the scaled box at frequencies f (independent of the affine formula)."""
    edge = np.linspace(-1.0, 1.0, 21)
    one = np.ones_like(edge)
    pts = np.unique(np.concatenate([np.c_[edge, -one], np.c_[edge, one], np.c_[-one, edge],
                                    np.c_[one, edge]]), axis=0)

    def passive(beta):
        for dk, dc in beta * pts:
            if (
                np.min(
                    hc.actuator_impedance(K, actuator=unc.actual(act, dk, dc), frequency_hz=f).real
                )
                < 0
            ):
                return False
        return True

    lo, hi = 0.0, 1.9
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if passive(mid) else (lo, mid)
    return lo


def test_beta_is_exact_against_a_direct_bisection(act, unc):
    K = _bandpass()
    rep = hc.passivity(K, actuator=act, uncertainty=unc)
    assert 1.0 < rep.margin < rep.box_limit
    fc = rep.critical_frequency_hz
    f = np.concatenate([np.geomspace(0.1, 1e4, 3000), fc * np.linspace(0.99, 1.01, 2001)])
    ref = _beta_bisection(K, act, unc, f)
    assert rep.margin == pytest.approx(ref, rel=1e-6)
    # at beta* the critical actuator has Re Z_a = 0 at the critical frequency
    crit = unc.actual(act, *rep.critical_point)
    z = hc.actuator_impedance(K, actuator=crit, frequency_hz=fc)[0]
    assert abs(z.real) <= 1e-6 * abs(z)


def test_paper_controller2_is_not_passive_and_a_structure_proves_it(act, unc):
    d = paper_design()
    rep = hc.passivity(d)
    assert rep.controller_stable and rep.margin == 0.0 and not rep.certified
    assert 15.0 < rep.critical_frequency_hz < 30.0       # near the 21 Hz suspension mode
    assert np.min(rep.worst_added_damping) < -500.0
    st = rep.destabilizing_structure()
    assert isinstance(st, hc.SDOFStructure)
    i = int(np.argmin(rep.worst_added_damping))
    crit = unc.actual(act, *rep.worst_point[i])
    lam = np.linalg.eigvals(np.asarray(closed_loop(d, structure=st, actuator=crit).A))
    assert lam.real.max() > 0                            # the passive structure is destabilized
    # ... while the same loop is stable on the design's own SDOF object
    rs = hc.robustness(d, structure=hc.SDOFStructure.paper(), grid=3)
    assert rs.certified and "NOT proven on every structure" in rs.verdict()


def test_unstable_controller_has_zero_margin(act, unc):
    rep = hc.passivity(ct.ss([[1.0]], [[1.0]], [[1e-3]], [[0.0]]), actuator=act, uncertainty=unc)
    assert rep.margin == 0.0 and not rep.controller_stable and "unstable" in rep.verdict()


def test_passivity_certificate_holds_on_random_passive_structures(act, unc):
    K = _bandpass()
    assert hc.passivity(K, actuator=act, uncertainty=unc).certified
    survey = hc.stability_survey(
        K,
        actuator=act,
        uncertainty=unc,
        structures=hc.structures.random_chain_structures(40, seed=3),
    )
    assert survey.n_loops == 40 * 9 and survey.n_unstable == 0
    # the paper's Controller 2 is not passive: some of the same loops are unstable
    bad = hc.stability_survey(
        paper_design(),
        actuator=act,
        uncertainty=unc,
        structures=hc.structures.random_chain_structures(40, seed=3),
    )
    assert bad.n_unstable > 0


def test_bad_input(act, unc):
    with pytest.raises(hc.ParameterError, match="actuator"):
        hc.passivity(_bandpass())
    with pytest.raises(hc.ParameterError, match="frequency_hz"):
        hc.actuator_impedance(_bandpass(), actuator=act, frequency_hz=[-1.0])
    with pytest.raises(hc.ParameterError, match="input"):
        hc.passivity(ct.ss([], [], [], [[0.0, 1.0]]), actuator=act, uncertainty=unc)
    with pytest.raises(hc.ParameterError, match="damping_scale"):
        hc.passivity(paper_design()).destabilizing_structure(1.5)
    assert math.isnan(
        hc.passivity(
            ct.ss([], [], [], [[0.0]]), actuator=act, uncertainty=unc
        ).critical_frequency_hz
    )
