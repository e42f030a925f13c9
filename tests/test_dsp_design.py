"""Design for the implementation (issue 20, part 4): invariants of the implemented rows.

The rows use K(j warp(f)) x multiplier(f) of the continuous Tustin prototype K; the
invariant is that this *is* the DSP's K_d(e^{j w T}) times the chain (checked against
an independent Tustin discretization), that the NLP's CasADi rows equal the numpy
checker at the same (frequency, box point), and that the chain travels with the design
(archive, implement, CLI).
"""

from __future__ import annotations

import math
import warnings

import casadi as ca
import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.synthesis import implemented as im

CHAIN = hc.Sampled(10e3, 1, antialias=hc.Butterworth(4, cutoff_hz=2500.0))


def _random_k(rng, order=4):
    """A stable SISO controller with poles from 50 Hz to 20 kHz (some above fs/2)."""
    poles = []
    for f in np.geomspace(50.0, 20e3, order // 2):
        w = 2 * math.pi * f
        z = rng.uniform(0.05, 0.9)
        wd = w * math.sqrt(1 - z * z)
        poles += [complex(-z * w, wd), complex(-z * w, -wd)]
    den = np.real(np.poly(poles))
    num = rng.normal(size=order) * den[-1] * 1e-3
    return ct.ss(ct.tf(num, den))


@pytest.mark.parametrize("prewarp", [None, 800.0])
def test_rows_are_the_tustin_controller_times_the_chain(prewarp):
    rng = np.random.default_rng(3)
    K = _random_k(rng)
    chain = hc.Sampled(10e3, 1, antialias=hc.Butterworth(4, cutoff_hz=2500.0),
                       prewarp_hz=prewarp).for_design()
    opts = {"prewarp_frequency": 2 * math.pi * prewarp} if prewarp else {}
    Kd = ct.sample_system(K, chain.dt, method="bilinear", **opts)
    f = np.concatenate([np.geomspace(1.0, 4.9e3, 40), np.linspace(5.1e3, 60e3, 80)])
    z = np.exp(2j * math.pi * f * chain.dt)
    kd = np.array([complex(Kd(zi)) for zi in z])
    got = im.effective_response(K, f, chain)
    want = kd * chain.multiplier(f)
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-12 * np.abs(want).max())


def test_design_chain_keeps_every_pole():
    chain = hc.Sampled(10e3).for_design()
    assert chain.fast_modes == "keep" and chain.method == "tustin"
    with pytest.raises(hc.ParameterError, match="tustin"):
        hc.Sampled(10e3, method="zoh").for_design()


def test_floor_semantics():
    f = np.array([10.0, 999.0, 1000.0, 5e4])
    np.testing.assert_allclose(im.floor_ns_per_m(f), [0.5] * 4)
    np.testing.assert_allclose(im.floor_ns_per_m(f, 50.0, 1000.0), [0.5, 0.5, 50.0, 50.0])
    np.testing.assert_allclose(im.floor_ns_per_m(f, 50.0), [50.0] * 4)
    # what a certificate assumes the structure brings: below above_hz the stated value
    sdf = hc.sampling.structure_damping_floor
    np.testing.assert_allclose(sdf(f, 50.0, 1000.0), [0.0, 0.0, 50.0, 50.0])
    np.testing.assert_allclose(sdf(f, 50.0, 1000.0, 0.5), [0.5, 0.5, 50.0, 50.0])
    np.testing.assert_allclose(sdf(f, 50.0, None, 0.5), [50.0] * 4)
    p = hc.Passivity(structure_damping_ns_per_m=50.0, above_hz=1000.0)
    assert p.floor and not hc.Passivity().floor
    assert "floor 50 N s/m above 1000 Hz" in p.name


@pytest.mark.parametrize("kwargs, match", [
    ({"structure_damping_ns_per_m": -1.0}, "structure_damping_ns_per_m = -1.0"),
    ({"above_hz": 0.0}, "above_hz"),
    ({"dsp": 10e3}, "allowed: hc.Sampled"),
])
def test_passivity_arguments_are_validated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        hc.Passivity(**kwargs)


def test_nlp_rows_equal_the_checker(actuator, uncertainty):
    """The CasADi floor and damping rows at a sample = Re Z_a,impl of the numpy checker.

    The rows see K only through K(j w_proto) times the multiplier; with a static unit gain
    K = 1 and the multiplier set to the checker's K_eff, the row is Re Z_a,impl itself.
    """
    from hinf_casadi.synthesis.fixed_order.goals import ACT_FIELDS, floor_row, impl_damping_row
    from hinf_casadi.synthesis.fixed_order.params import SectionStructure

    K = _random_k(np.random.default_rng(5), order=2)
    chain = CHAIN.for_design()
    f = np.array([150.0, 900.0, 3000.0, 7300.0, 14e3])
    ke = im.effective_response(K, f, chain)
    w = 2 * math.pi * f
    st = SectionStructure(1, 1, (), (), False)
    theta = ca.SX.sym("th", st.ntheta)
    act = {name: 1.0 for name in ACT_FIELDS}
    act.update(m0=actuator.mass, k0=actuator.stiffness, c0=actuator.damping,
               ke_pas=uncertainty.stiffness, ce_pas=uncertainty.damping,
               ke_dmp=uncertainty.stiffness, ce_dmp=uncertainty.damping)
    for dk, dc in ((1.0, -1.0), (-0.3, 0.7)):
        k = actuator.stiffness + dk * uncertainty.stiffness
        c = actuator.damping + dc * uncertainty.damping
        s = 1j * w
        want = (actuator.mass * s * (ke * s * s + c * s + k)
                / (actuator.mass * s * s + c * s + k)).real
        for i in range(f.size):
            slot = [w[i], 1.0, ke[i].real, ke[i].imag, dk, dc, 0.25, 0.0]
            row = ca.Function("r", [theta], [floor_row(st, theta, [], [], slot, 1.0, act)])
            # the alias term: alias / dref times |K(j w_proto)|^2 (K = 1 here)
            arow = ca.Function("a", [theta], [floor_row(st, theta, [], [], slot[:7] + [0.1],
                                                        1.0, act)])
            assert float(arow(1.0)) == pytest.approx(want[i] + 0.25 - 0.1, rel=1e-9, abs=1e-9)
            drow = ca.Function("d", [theta], [impl_damping_row(st, theta, [], [], slot[:6],
                                                               2.0, act)])
            assert float(row(1.0)) == pytest.approx(want[i] + 0.25, rel=1e-9, abs=1e-9)
            assert float(drow(1.0)) == pytest.approx(want[i] - 2.0, rel=1e-9, abs=1e-9)


def test_worst_case_is_the_box_minimum(actuator, uncertainty):
    """The closed-form worst case over the box is the minimum of a dense box grid."""
    rng = np.random.default_rng(7)
    K = _random_k(rng)
    chain = CHAIN.for_design()
    f = np.array([30.0, 400.0, 1480.0, 6200.0])
    worst = im.worst_impedance(K, actuator, uncertainty, f, chain)[1]
    g = np.linspace(-1, 1, 41)
    ke = im.effective_response(K, f, chain)
    w = 2 * math.pi * f
    s = 1j * w
    dense = np.full(f.shape, np.inf)
    for dk in g:
        for dc in g:
            k = actuator.stiffness + dk * uncertainty.stiffness
            c = actuator.damping + dc * uncertainty.damping
            z = (actuator.mass * s * (ke * s * s + c * s + k)
                 / (actuator.mass * s * s + c * s + k)).real
            dense = np.minimum(dense, z)
    assert np.all(worst <= dense + 1e-9 * np.maximum(1.0, np.abs(dense)))
    assert np.all(worst >= dense - 0.02 * np.maximum(1.0, np.abs(dense)))


def test_continuous_passive_design_has_the_issue_deficit(actuator, uncertainty):
    """A strictly passive continuous K is passive on the floor check without a chain, and the
    implemented deficit of a velocity band-pass on the 10 kHz chain is > 0 above 1 kHz."""
    K = ct.ss(ct.tf([15.6, 0.0], [1.0, 2 * 0.9 * 126.0, 126.0 ** 2]))
    b, _ = im.floor_margin(K, actuator, uncertainty, None)
    assert b >= 1.0
    assert hc.passivity(K, actuator=actuator, uncertainty=uncertainty).margin >= 1.0
    f, d = im.deficit_curve(K, actuator, uncertainty, CHAIN.for_design())
    assert f.max() >= 1e5 - 1e-6
    assert np.all(d >= 0)


def test_dsp_rejects_continuous_requirements(plant2):
    with pytest.raises(hc.ParameterError, match="continuous loop"):
        hc.synthesize(plant2, order=2, dsp=CHAIN)
    with pytest.raises(hc.ParameterError, match="continuous loop"):
        hc.synthesize(plant2, order=2, objective=hc.AddedDamping((100, 1000)),
                      constraints=[hc.RobustStability()], dsp=CHAIN)
    with pytest.raises(hc.ParameterError, match="fixed order"):
        hc.synthesize(plant2, dsp=CHAIN)
    with pytest.raises(hc.ParameterError, match="allowed: hc.Sampled"):
        hc.synthesize(plant2, order=2, objective=hc.AddedDamping((100, 1000)), dsp=1e4)


def _with_chain():
    import dataclasses

    from _designs import paper_design

    return dataclasses.replace(paper_design(), dsp=CHAIN.for_design())


def test_archive_round_trips_the_chain(tmp_path):
    d = _with_chain()
    path = tmp_path / "d.h5"
    hc.save_design(path, d, frf=False)
    back = hc.load_design(path)
    assert back.dsp == d.dsp
    assert isinstance(back.dsp.antialias, hc.Butterworth)


def test_implement_takes_the_chain_from_the_design(actuator, uncertainty):
    K = ct.ss([[-2e3]], [[1.0]], [[-1e-4]], [[0.0]])
    d = _with_chain()
    import dataclasses

    d = dataclasses.replace(d, controller=K)
    sdof = hc.SDOFStructure.paper()
    impl = hc.implement(d, structure=sdof, simulate=False)
    assert impl.fs == CHAIN.fs
    with pytest.warns(hc.HinfCasadiWarning, match="overrides the design's chain"):
        impl2 = hc.implement(d, 20e3, structure=sdof, simulate=False)
    assert impl2.fs == 20e3
    with warnings.catch_warnings():
        warnings.simplefilter("error", hc.HinfCasadiWarning)
        hc.implement(d, 10e3, antialias=hc.Butterworth(4, cutoff_hz=2500.0), structure=sdof,
                     simulate=False)      # the same chain given explicitly: no warning
    with pytest.raises(hc.ParameterError, match="fs = None"):
        hc.implement(K, actuator=actuator, uncertainty=uncertainty, structure=sdof)


def test_example_toml_builds_the_chain_and_the_floor():
    import argparse
    from pathlib import Path

    from hinf_casadi.cli import config

    path = Path(__file__).resolve().parent.parent / "examples" / "dsp_design.toml"
    args = argparse.Namespace(config=str(path))
    cfg = config.resolve(args)
    inp = config.build_inputs(cfg)
    assert inp.dsp == hc.Sampled(10e3, 1, antialias=hc.Butterworth(4, cutoff_hz=2500.0),
                                 filter_position="output")
    pas = [c for c in inp.constraints if isinstance(c, hc.Passivity)][0]
    assert pas.structure_damping_ns_per_m == 50.0 and pas.above_hz == 1000.0
    assert isinstance(inp.objective, hc.AddedDamping) and inp.order == 4


@pytest.fixture(scope="module")
def dsp_design(plant2):
    chain = hc.Sampled(20e3, 1, antialias=hc.Butterworth(4, cutoff_hz=5000.0),
                       filter_position="output")
    return hc.synthesize(plant2, order=2, objective=hc.AddedDamping((100, 1000)),
                         constraints=[hc.Passivity(structure_damping_ns_per_m=50.0,
                                                   above_hz=1000.0)], dsp=chain)


def _independent_worst(d, f, act, unc, n=101):
    """Worst Re Z_a,impl over the box's edges with K_d from python-control's Tustin."""
    chain = d.dsp
    Kd = ct.sample_system(d.controller, chain.dt, method="bilinear")
    z = np.exp(2j * math.pi * f * chain.dt)
    kd = np.array([complex(Kd(zi)) for zi in z])
    ke = kd * chain.multiplier(f)
    s = 2j * math.pi * f
    t = np.linspace(-1, 1, n)
    pts = [(x, y) for x in t for y in (-1.0, 1.0)] + [(y, x) for x in t for y in (-1.0, 1.0)]
    out = np.full(f.shape, np.inf)
    for dk, dc in pts:
        k = act.stiffness + dk * unc.stiffness
        c = act.damping + dc * unc.damping
        out = np.minimum(out, (act.mass * s * (ke * s * s + c * s + k)
                               / (act.mass * s * s + c * s + k)).real)
    return out


def test_dsp_design_meets_its_floor_independently(dsp_design, actuator, uncertainty):
    d = dsp_design
    assert d.dsp == hc.Sampled(20e3, 1, antialias=hc.Butterworth(4, cutoff_hz=5000.0),
                               filter_position="output").for_design()
    assert all(r.met for r in d.requirements)
    assert "implemented loop" in d.requirements[0].name
    f = np.unique(np.concatenate([np.geomspace(1.0, 1e4, 1500), np.arange(1e4, 1e5, 50.0)]))
    worst = _independent_worst(d, f, actuator, uncertainty)
    # the floor: >= -0.5 N s/m below 1 kHz, >= -50 above (a grid independent of the NLP's)
    assert worst[f < 1000].min() >= -0.5 - 1e-6
    assert worst[f >= 1000].min() >= -50.0 - 1e-6
    fb = np.geomspace(100.0, 1000.0, 400)
    band = _independent_worst(d, fb, actuator, uncertainty).min()
    # the reported in-band damping is the refined minimum: at most the grid's, and close
    assert d.requirements[0].value <= band + 1e-6
    assert d.requirements[0].value == pytest.approx(band, rel=1e-3)
    assert d.requirements[0].value > 10.0     # a useful design, not the bare actuator


def test_dsp_design_is_certified_with_its_alias_terms(dsp_design, actuator, uncertainty):
    """The floor rows carry the alias term: the harmonic certificate of the implemented loop
    (every alias bounded) keeps the deficit within the floor: at most 0.5 N s/m (the rows'
    tolerance) below 1 kHz and 50 above: the design's own floor covers it."""
    rep = hc.implement(dsp_design).passivity
    assert (rep.floor_ns_per_m, rep.floor_above_hz, rep.floor_below_ns_per_m) == (50.0, 1000.0,
                                                                                   0.5)
    assert rep.certified and rep.margin >= 1.0
    assert "(0.5 below)" in rep.verdict()
    assert rep.max_deficit_ns_per_m((1000.0, 1e7)) <= 50.0 + 1e-6
    assert rep.max_deficit_ns_per_m((0.01, 999.0)) <= 0.5 + 1e-6
    # the alias term at the folds, per unit |K_d|^2, against the certificate's own pieces
    f = np.array([300.0, 4000.0, 9990.0])
    S_, P, Z, alias = hc.robust.sampled.alias_coefficients(
        f, dsp_design.dsp, actuator, uncertainty, 1.0, 50.0, 1000.0)
    np.testing.assert_allclose(alias, S_ * P + S_ ** 2 * (Z + np.array([0.0, 50.0, 50.0])),
                               rtol=1e-12)
    assert np.all(np.diff(S_) > 0)          # the aliases close in as f -> fs/2
    with pytest.raises(hc.ParameterError, match="frequency_hz"):
        hc.robust.sampled.alias_coefficients([11e3], dsp_design.dsp, actuator, uncertainty)


def test_an_unstable_controller_has_no_floor_margin(plant2):
    """K with a right-half-plane pole pair (here 508.7 Hz, the failure mode of an order-4
    design at 20 kHz that stopped at its iteration limit) is active whatever Re Z_a says on
    the axis: the Passivity re-check gives beta*_s = 0, so the design is refused."""
    chain = hc.Sampled(20e3, delay_samples=1,
                       antialias=hc.Butterworth(order=4, cutoff_fraction=0.25)).for_design()
    w = 2 * math.pi * 508.7
    unstable = ct.ss(ct.tf([1e-3, 0.0, 0.0], [1.0, -0.01 * w, w * w]))
    stable = ct.ss(ct.tf([1e-9, 0.0, 0.0], [1.0, 0.01 * w, w * w]))   # nearly the bare actuator
    req = hc.Passivity(structure_damping_ns_per_m=50.0, above_hz=1000.0, dsp=chain)
    value, method = req.value(unstable, plant2)
    assert value == 0.0 and "unstable" in method
    assert req.value(stable, plant2)[0] > 0.0


def test_decoupled_design_model_constrains_only_the_controller(plant2):
    """With the measurement decoupled (C2 = 0, D22 = 0) the closed loop is block triangular:
    its poles are the plant's and the controller's, whatever the controller."""
    dec = im.decoupled_design_model(plant2)
    assert dec.meta["decoupled_for_dsp"] and dec.system.ninputs == plant2.system.ninputs
    rng = np.random.default_rng(2)
    K = _random_k(rng, order=4)
    # a gain that destabilizes the coupled loop through the plant's 1e5 feed-through
    K = ct.parallel(K, ct.ss([], [], [], [[-1e-3]]))
    assert not im.prototype_loop_stable(plant2, K)
    cl = np.linalg.eigvals(dec.closed_loop(K).A)
    want = np.concatenate([np.linalg.eigvals(plant2.system.A), np.linalg.eigvals(K.A)])
    np.testing.assert_allclose(np.sort_complex(cl), np.sort_complex(want), rtol=1e-7,
                               atol=1e-7)
    assert im.prototype_loop_stable(dec, K)


def test_an_init_outside_the_prototype_loop_is_designed_decoupled(plant2, actuator,
                                                                  uncertainty, chain, lim_d,
                                                                  monkeypatch):
    """An init whose continuous prototype loop is unstable is not lost: it is designed on
    the decoupled model, the engine's starts on the design model, and the better design is
    returned, never worse than the init (here the check is forced, on a start that meets
    the floor)."""
    K0 = lim_d.reduced_controller(2)
    monkeypatch.setattr(im, "prototype_loop_stable", lambda plant, K: False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)     # "init kept" or not
        d = hc.synthesize(plant2, order=2, init=K0, objective=hc.AddedDamping((100, 1000)),
                          constraints=[hc.Passivity(structure_damping_ns_per_m=50.0,
                                                    above_hz=1000.0)], dsp=chain, chain=False)
    assert d.stable and math.isfinite(d.gamma)
    assert all(r.met for r in d.requirements)
    start = im.band_minima(K0, actuator, uncertainty, (100.0, 1000.0), chain.for_design())[0][1]
    assert d.requirements[0].value >= start * (1 - 1e-6)
    assert hc.implement(d).passivity.certified
