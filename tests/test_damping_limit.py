"""damping_limit: the LP's controller is re-checked, passive, and a richer basis never loses.

Coarse bases keep every test fast; the goals of issue 20 are measured by
``benchmarks/damping_limit.py``.
"""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest
import scipy.linalg

import hinf_casadi as hc
from hinf_casadi.synthesis import DampingLimit, LimitBasis

BAND = (100.0, 1000.0)
#: a coarse continuous basis: 1 + 2 x 10 functions
COARSE = LimitBasis(n_sections=10, points_per_decade=40)


@pytest.fixture(scope="module")
def lim(act, unc):
    return hc.damping_limit(act, unc, BAND, basis=COARSE)


def _re_za(act, unc, kj, f, dk, dc):
    """Re Z_a from eqs (1)-(2) at a box point, written out independently of the package."""
    s = 2j * np.pi * f
    k = act.stiffness + dk * unc.stiffness
    c = act.damping + dc * unc.damping
    return (act.mass * s * (kj * s * s + c * s + k) / (act.mass * s * s + c * s + k)).real


def test_continuous_recheck_equals_reported_value(lim, act, unc):
    assert isinstance(lim, DampingLimit)
    rep = hc.passivity(lim.controller, actuator=act, uncertainty=unc)
    assert math.isclose(rep.min_added_damping(BAND), lim.ns_per_m, rel_tol=1e-9)
    assert lim.ns_per_m > 50.0
    # the LP's own value is an upper estimate of the rechecked one up to grid effects
    assert lim.ns_per_m <= lim.lp_value * (1 + 1e-3)


def test_continuous_limit_is_passive_with_nonnegative_feedthrough(lim, act, unc):
    rep = hc.passivity(lim.controller, actuator=act, uncertainty=unc)
    assert rep.controller_stable
    assert rep.margin >= 1.0
    assert lim.passivity_margin == pytest.approx(rep.margin, rel=1e-12)
    assert lim.feedthrough_kg >= 0.0
    assert lim.controller.D[0, 0] >= 0.0
    assert lim.success and lim.floor_met
    assert lim.controller.isctime()


def test_richer_basis_never_lowers_the_value(act, unc):
    # geomspace(1, 5e4, 6) is a subset of geomspace(1, 5e4, 11): every coarse function is in
    # the rich basis, and the grid does not depend on the basis
    coarse = hc.damping_limit(act, unc, BAND, basis=LimitBasis(n_sections=6,
                                                                points_per_decade=40))
    rich = hc.damping_limit(act, unc, BAND, basis=LimitBasis(n_sections=11,
                                                              points_per_decade=40))
    assert rich.n_basis > coarse.n_basis
    assert rich.lp_value >= coarse.lp_value * (1 - 1e-4)
    assert rich.ns_per_m >= coarse.ns_per_m * (1 - 1e-2)


def test_fraction_and_reduction(lim, act, unc):
    assert lim.fraction(lim.ns_per_m / 2) == pytest.approx(0.5, rel=1e-12)
    assert lim.fraction(lim.controller) == pytest.approx(1.0, rel=1e-9)
    k4 = lim.reduced_controller(4, refit=False)
    assert k4.nstates == 4
    assert np.all(np.linalg.eigvals(k4.A).real < 0)
    # the refit keeps the truncation's poles and is passive again
    k4p = lim.reduced_controller(4)
    assert k4p.nstates <= 4
    p4 = np.linalg.eigvals(k4.A)
    for p in np.linalg.eigvals(k4p.A):
        assert np.min(np.abs(p4 - p)) <= 1e-6 * abs(p)
    assert hc.passivity(k4p, actuator=act, uncertainty=unc).margin >= 1.0
    assert k4p.D[0, 0] >= 0.0
    assert lim.reduced_controller(lim.controller.nstates) is lim.controller
    with pytest.raises(hc.ParameterError, match="order"):
        lim.reduced_controller(lim.controller.nstates + 1)
    assert "not a bound" in lim.summary()
    rec = json.loads(json.dumps(lim.to_dict(arrays=False)))
    assert rec["kind"] == "DampingLimit" and rec["ns_per_m"] == pytest.approx(lim.ns_per_m)


def test_sampled_limit_recheck_and_floor(lim, lim_d, act, unc, chain):
    K = lim_d.controller
    assert K.isdtime() and math.isclose(K.dt, 1 / chain.fs)
    assert np.all(np.abs(np.linalg.eigvals(K.A)) < 1.0)
    # independent evaluation: python-control's K_d(z) at z = e^{j w T}, times the chain
    f = np.geomspace(BAND[0], BAND[1], 1500)
    kj = np.array([complex(K(np.exp(2j * np.pi * fi / chain.fs))) for fi in f])
    kj = kj * chain.multiplier(f)
    box = np.linspace(-1.0, 1.0, 9)
    worst = np.min([_re_za(act, unc, kj, f, dk, dc) for dk in box for dc in box], axis=0)
    # a 9 x 9 box grid and a grid in f can only find more than the exact minimum
    assert worst.min() >= lim_d.ns_per_m - 1e-6
    assert worst.min() <= lim_d.ns_per_m * (1 + 2e-3)
    # the floor: Re Z_a >= -50 above 1 kHz, >= 0 below, for every actuator of the box
    fa = np.geomspace(1.0, 30e3, 1500)
    ka = np.array([complex(K(np.exp(2j * np.pi * fi / chain.fs))) for fi in fa])
    ka = ka * chain.multiplier(fa)
    floor = np.where(fa > 1000.0, 50.0, 0.0)
    wa = np.min([_re_za(act, unc, ka, fa, dk, dc) for dk in box for dc in box], axis=0)
    assert np.all(wa + floor >= -1e-6)
    assert lim_d.floor_met and math.isnan(lim_d.passivity_margin)
    # the LP's value on its grid and the rechecked value of the realized controller agree
    assert lim_d.lp_value * (1 - 2e-2) <= lim_d.ns_per_m <= lim_d.lp_value * (1 + 1e-3)
    assert 0.99 <= lim_d.repair_scale <= 1.0
    assert lim_d.floor_slack_ns_per_m >= -1e-6
    # the alias terms: the harmonic certificate keeps the deficit within the floor (every
    # alias given its floor; below 1 kHz a rounding-level 1e-4 N s/m)
    rep = hc.robust.sampled_passivity(K, chain, actuator=act, uncertainty=unc,
                                      structure_damping_ns_per_m=50.0, above_hz=1000.0)
    assert rep.certifiable
    assert rep.max_deficit_ns_per_m((1000.0, 1e7)) <= 50.0 + 1e-6
    assert rep.max_deficit_ns_per_m((1e-3, 999.0)) <= 1e-4
    with pytest.raises(hc.ParameterError, match="reduced_limit"):
        lim.reduced_limit(2)


def test_sampled_richer_basis_never_lowers_the_value(act, unc, chain):
    # the 2 section frequencies of the coarse basis are among the 3 of the rich one, and
    # so are its 2 taps among the 4: the coarse basis is in the rich one
    kw = {"dsp": chain, "structure_damping_ns_per_m": 50.0, "above_hz": 1000.0}
    coarse = hc.damping_limit(act, unc, BAND, basis=LimitBasis(
        n_sections=2, n_taps=2, points_per_decade=20, n_images=4), **kw)
    rich = hc.damping_limit(act, unc, BAND, basis=LimitBasis(
        n_sections=3, n_taps=4, points_per_decade=20, n_images=4), **kw)
    assert rich.n_basis > coarse.n_basis
    assert rich.ns_per_m >= coarse.ns_per_m * (1 - 1e-2)
    for lim in (coarse, rich):
        assert lim.floor_met
        assert np.all(np.abs(np.linalg.eigvals(lim.controller.A)) < 1.0)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"band_hz": (1000.0, 100.0)}, "band"),
    ({"band_hz": (0.0, 100.0)}, "band"),
    ({"structure_damping_ns_per_m": -1.0}, "structure_damping_ns_per_m"),
    ({"above_hz": 0.0}, "above_hz"),
    ({"dsp": "10 kHz"}, "dsp"),
    ({"basis": LimitBasis}, "basis"),
    ({"dsp": hc.Sampled(1e3), "band_hz": (100.0, 1000.0)}, "band_hz"),
])
def test_bad_inputs_name_the_parameter(act, unc, kwargs, name):
    kw = {"band_hz": BAND, **kwargs}
    band = kw.pop("band_hz")
    with pytest.raises(hc.ParameterError, match=name):
        hc.damping_limit(act, unc, band, **kw)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"n_sections": 0}, "n_sections"),
    ({"zetas": (1.5,)}, "zetas"),
    ({"zetas": ()}, "zetas"),
    ({"f_min_hz": 10.0, "f_max_hz": 5.0}, "f_max_hz"),
    ({"n_taps": 0}, "n_taps"),
    ({"coefficient_bound": -1.0}, "coefficient_bound"),
    ({"rcond": 1.0}, "rcond"),
])
def test_bad_basis_names_the_parameter(kwargs, name):
    with pytest.raises(hc.ParameterError, match=name):
        LimitBasis(**kwargs)


def test_wrong_types_and_box(act, unc):
    with pytest.raises(TypeError, match="actuator"):
        hc.damping_limit("act", unc, BAND)
    with pytest.raises(TypeError, match="uncertainty"):
        hc.damping_limit(act, 0.5, BAND)
    big = hc.ActuatorUncertainty.fraction(act, 0.995, 0.5)
    with pytest.raises(hc.ParameterError, match="uncertainty"):
        hc.damping_limit(act, big, BAND, basis=COARSE)


def test_controller_response_matches_python_control():
    # the Schur-form evaluation of the recheck against python-control's own, on a seeded
    # random stable controller, continuous and discrete (through the chain)
    from hinf_casadi.synthesis.limit import controller_response

    rng = np.random.default_rng(20)
    n = 9
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 1.0) * np.eye(n)
    B, C, D = rng.standard_normal((n, 1)), rng.standard_normal((1, n)), [[0.3]]
    f = np.geomspace(0.01, 10.0, 57)
    Kc = ct.ss(A, B, C, D)
    ref = np.array([complex(Kc(2j * np.pi * fi)) for fi in f])
    assert np.allclose(controller_response(Kc, f), ref, rtol=1e-10, atol=0.0)
    Ad = scipy.linalg.expm(A * 0.05)
    Kd = ct.ss(Ad, B, C, D, 0.05)
    dsp = hc.Sampled(20.0, delay_samples=1)
    fd = np.geomspace(0.01, 60.0, 57)
    refd = np.array([complex(Kd(np.exp(2j * np.pi * fi * 0.05))) for fi in fd])
    assert np.allclose(controller_response(Kd, fd, dsp), refd * dsp.multiplier(fd),
                       rtol=1e-10, atol=0.0)


def test_orthonormal_coordinates_solve_the_same_lp(act, unc):
    # unbounded continuous LP: orthonormal coordinates (default) and plain column-normalized
    # coefficients are the same LP, so the same optimum (up to HiGHS' tolerances)
    basis = LimitBasis(n_sections=6, points_per_decade=40)
    plain = hc.damping_limit(act, unc, BAND, basis=LimitBasis(n_sections=6,
                                                               points_per_decade=40,
                                                               rcond=None))
    ortho = hc.damping_limit(act, unc, BAND, basis=basis)
    assert ortho.lp_value == pytest.approx(plain.lp_value, rel=1e-5)
    assert ortho.ns_per_m == pytest.approx(plain.ns_per_m, rel=1e-3)
    assert ortho.success and plain.success
