"""Requirement objects: validation, and their independent re-checks on known controllers."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from _designs import paper_design

import hinf_casadi as hc


@pytest.fixture(scope="module")
def d2():
    return paper_design()


def test_rechecks_agree_with_the_certificates(d2):
    p = d2.plant
    assert hc.Hinf().check(d2, p, "objective").value == pytest.approx(d2.gamma, rel=1e-9)
    rs = hc.RobustStability().check(d2, p)
    assert rs.met and rs.value == pytest.approx(hc.robustness(d2, grid=3).margin, rel=1e-12)
    sdof = hc.RobustStability(structure=hc.SDOFStructure.paper()).check(d2, p)
    assert "SDOF object" in sdof.name and sdof.value == pytest.approx(1.5858, abs=1e-3)
    pas = hc.Passivity().check(d2, p)
    assert not pas.met and pas.value == 0.0 and pas.shortfall == pytest.approx(1.0)
    dmp = hc.AddedDamping((100.0, 1000.0), at_least=10.0).check(d2, p)
    dense = hc.robust.added_damping_bounds(
        d2,
        actuator=p.actuator,
        uncertainty=p.uncertainty,
        frequency_hz=np.geomspace(100.0, 1000.0, 4001),
    )[1].min()
    assert dmp.met and dmp.value <= dense + 1e-9 and dmp.value == pytest.approx(dense, rel=1e-4)
    mp = hc.MaxPoleFrequency(1000.0).check(d2, p)
    assert not mp.met and mp.value == pytest.approx(
        np.abs(np.linalg.eigvals(d2.controller.A)).max() / (2 * np.pi), rel=1e-12)
    sp = hc.StrictlyProper().check(d2, p)
    assert sp.met == (float(np.abs(d2.controller.D).max()) == 0.0)
    assert "MISSED" in pas.summary() and "met" in rs.summary()


def test_a_static_gain_is_strictly_proper_only_when_zero(d2):
    p = d2.plant
    assert hc.StrictlyProper().check(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), p).met
    assert not hc.StrictlyProper().check(ct.ss([], [], [], [[1e-6]]), p).met


def test_requirements_that_do_not_apply_are_rejected(d2):
    p2 = d2.plant
    p1 = paper_design(uncertainty=False).plant
    with pytest.raises(hc.ParameterError, match="actuator-error box"):
        hc.Passivity().validate(p1, "constraint")
    hc.Passivity(uncertainty=hc.ActuatorUncertainty.fraction(p1.actuator)).validate(
        p1, "constraint")
    with pytest.raises(hc.ParameterError, match="valid band of eq"):
        hc.AddedDamping((10.0, 1000.0)).validate(p2, "objective")    # below 20.99 Hz
    with pytest.raises(hc.ParameterError, match="without a bound"):
        hc.AddedDamping((100.0, 1000.0)).validate(p2, "constraint")
    with pytest.raises(hc.ParameterError, match="only be a constraint"):
        hc.MaxPoleFrequency(500.0).validate(p2, "objective")
    user = hc.paper.reference_plant("ncf_unstable")
    with pytest.raises(hc.ParameterError, match="carries none"):
        hc.RobustStability().validate(user, "constraint")
    with pytest.raises(hc.ParameterError, match="margin"):
        hc.Passivity(margin=-1.0)
    with pytest.raises(hc.ParameterError, match="band"):
        hc.AddedDamping((1000.0, 100.0))


def test_an_objective_keeps_only_a_bound_the_user_set(d2):
    p = d2.plant
    # maximizing beta*: the margin's default is not a bound of the objective
    obj = hc.Passivity().check(d2, p, "objective")
    assert obj.met and obj.bound is None and obj.value == 0.0
    # an explicit at_least / at_most is optimized and must be reached as well
    far = hc.AddedDamping((100.0, 1000.0), at_least=1e6).check(d2, p, "objective")
    assert not far.met and far.bound == 1e6 and "objective, MISSED" in far.summary()
    assert far.shortfall == pytest.approx(1e6 - far.value)
    cap = hc.Hinf(at_most=2 * d2.gamma).check(d2, p, "objective")
    assert cap.met and "objective, met" in cap.summary()
