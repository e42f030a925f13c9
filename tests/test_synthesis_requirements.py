"""Requirement-based fixed-order synthesis: objectives, hard constraints, exact re-checks."""

from __future__ import annotations

import numpy as np
import pytest
from _designs import designed

import hinf_casadi as hc


@pytest.fixture(scope="module")
def setup():
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    return act, unc, hc.generalized_plant(act, hc.VirtualStructure.paper(), unc)


@pytest.fixture(scope="module")
def passive2(setup):
    """Order 2, most worst-case added damping in 100-1000 Hz with beta* >= 1."""
    _, _, p = setup
    return designed(hc.synthesize, p, order=2, objective=hc.AddedDamping((100.0, 1000.0)),
                    constraints=[hc.Passivity()])


def test_passive_design_is_certified_by_independent_checks(setup, passive2):
    act, unc, _ = setup
    d = passive2
    obj, pas = d.requirements
    assert obj.role == "objective" and pas.met and "Passivity" in pas.name
    rep = hc.passivity(d)
    assert rep.certified and rep.margin == pytest.approx(pas.value, rel=1e-9)
    # the objective is the exact worst case over the box, minimum over the band
    f = np.geomspace(100.0, 1000.0, 3001)
    worst = hc.robust.added_damping_bounds(d, actuator=act, uncertainty=unc, frequency_hz=f)[1]
    assert obj.value <= worst.min() + 1e-9 and obj.value == pytest.approx(worst.min(), rel=1e-3)
    # far more than the bare actuator (c0 = 1.19 N s/m at most) and the band-pass start (15)
    assert obj.value > 30.0
    # passive: no random passive structure x box point is destabilized
    survey = hc.stability_survey(
        d,
        actuator=act,
        uncertainty=unc,
        structures=hc.structures.random_chain_structures(40, seed=11),
    )
    assert survey.n_unstable == 0 and survey.n_loops == 360
    assert d.stable and np.isfinite(d.gamma) and "Passivity(margin=1)" in d.summary()


def test_robust_stability_constraint_holds_exactly(setup):
    act, unc, p = setup
    d = designed(hc.synthesize, p, order=1, objective=hc.AddedDamping((100.0, 1000.0)),
                 constraints=[hc.RobustStability()], max_refinements=3)
    obj, rs = d.requirements
    assert rs.met
    rep = hc.robustness(d, grid=3)
    assert rep.certified and rep.margin == pytest.approx(rs.value, rel=1e-9)
    assert obj.value > 100.0      # robust on the design model, far from passive


def test_pole_bound_and_strict_properness_become_engine_options(setup):
    _, _, p = setup
    d = designed(hc.synthesize, p, order=2, constraints=[hc.MaxPoleFrequency(500.0)])
    (obj, mp) = d.requirements
    assert mp.met and mp.value <= 500.0 * (1 + 1e-9)
    assert np.abs(np.linalg.eigvals(d.controller.A)).max() / (2 * np.pi) <= 500.0 * (1 + 1e-9)
    assert obj.name == "Hinf()" and obj.value == pytest.approx(d.gamma, rel=1e-9)


def test_impossible_requirement_names_what_was_missed(setup):
    _, _, p = setup
    with pytest.raises(hc.SynthesisError, match=r"AddedDamping.*missed.*short by") as exc:
        hc.synthesize(p, order=1, objective=hc.Passivity(),
                      constraints=[hc.AddedDamping((100.0, 1000.0), at_least=1e5)],
                      max_refinements=0)
    assert isinstance(exc.value.best, hc.Design)
    assert not all(r.met for r in exc.value.best.requirements)


def test_requirements_are_validated_before_any_solve(setup):
    act, _, p = setup
    p1 = hc.generalized_plant(act, hc.VirtualStructure.paper())
    with pytest.raises(hc.ParameterError, match="fixed order"):
        hc.synthesize(p, objective=hc.AddedDamping())
    with pytest.raises(hc.ParameterError, match="actuator-error box"):
        hc.synthesize(p1, order=1, constraints=[hc.Passivity()])
    with pytest.raises(hc.ParameterError, match="more than once"):
        hc.synthesize(p, order=1, constraints=[hc.Passivity(), hc.Passivity(margin=0.5)])
    with pytest.raises(hc.ParameterError, match="objective"):
        hc.synthesize(p, order=1, objective="damping")
    with pytest.raises(hc.ParameterError, match="only be a constraint"):
        hc.synthesize(p, order=1, objective=hc.MaxPoleFrequency(100.0))
    with pytest.raises(hc.ParameterError, match="contradicts"):
        hc.synthesize(p, order=1, constraints=[hc.MaxPoleFrequency(100.0)], max_pole_hz=50.0)


def test_requirement_results_round_trip_in_the_archive(tmp_path, passive2):
    path = hc.save_design(tmp_path / "p.h5", passive2, frf=False)
    back = hc.load_design(path)
    assert [r.summary() for r in back.requirements] == \
        [r.summary() for r in passive2.requirements]


def test_chained_requirement_design_is_never_worse_than_its_init(setup, passive2):
    """Order 3 contains order 2 exactly (zero-output padding): with IPOPT cut to one
    iteration, no start can improve, and the padded init itself must come back."""
    act, unc, p = setup
    d = designed(hc.synthesize, p, order=3, init=passive2.controller,
                 objective=hc.AddedDamping((100.0, 1000.0)), constraints=[hc.Passivity()],
                 ipopt={"max_iter": 1}, restarts=0)
    assert d.order == 3
    obj, pas = d.requirements
    assert pas.met and obj.value >= passive2.requirements[0].value * (1 - 1e-9)
    # the same one-port as the order-2 design: Z_a agrees to rounding over the band
    f = np.geomspace(1.0, 1e4, 400)
    za3 = hc.actuator_impedance(d, actuator=act, frequency_hz=f)
    za2 = hc.actuator_impedance(passive2, actuator=act, frequency_hz=f)
    np.testing.assert_allclose(za3, za2, rtol=1e-7)
    assert any("init controller" in w for w in d.warnings)
