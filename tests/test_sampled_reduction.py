"""Sampled damping limits reduced to fixed-order starts of a design made for the chain.

``DampingLimit.reduced_controller(k)`` on a sampled limit returns the continuous Tustin
prototype of an order-k K_d whose poles come from a weighted fit of the limit's K_d and
whose residues the limit's LP refits; ``hinf_casadi.sampling.tustin_prototype`` is the
exact inverse of the Tustin map that ``hc.implement`` applies. The figures at orders
2-6 are measured by ``benchmarks/dsp_design.py``.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.dsp.discretize import discrete_frf, discretize
from hinf_casadi.sampling import tustin_prototype
from hinf_casadi.synthesis import LimitBasis
from hinf_casadi.synthesis import implemented as im
from hinf_casadi.synthesis import limit as lm

BAND = (100.0, 1000.0)
FLOOR, ABOVE = 50.0, 1000.0


def _random_discrete(seed, n, dt):
    """A stable discrete SISO system with poles of radius 0.2-0.95 (a real negative one)."""
    rng = np.random.default_rng(seed)
    poles = [-0.6]
    while len(poles) < n:
        r, th = rng.uniform(0.2, 0.95), rng.uniform(0.05, 3.0)
        poles += [r * np.exp(1j * th), r * np.exp(-1j * th)]
    den = np.real(np.poly(poles[:n]))
    num = rng.normal(size=n + 1)
    return ct.ss(ct.tf(num, den, dt))


@pytest.mark.parametrize("prewarp_hz", [None, 800.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_prototype_discretizes_back_to_the_same_kd(seed, prewarp_hz):
    chain = hc.Sampled(10e3, 1, prewarp_hz=prewarp_hz)
    Kd = _random_discrete(seed, 5, chain.dt)
    K = tustin_prototype(Kd, chain)
    assert K.isctime() and K.nstates == Kd.nstates
    f = np.geomspace(1.0, 0.49 * chain.fs, 300)
    ref = discrete_frf(Kd, f)
    # the Tustin map hc.implement applies (prewarped as the chain) gives K_d back
    back = discrete_frf(discretize(K, chain.fs, "tustin", prewarp_hz), f)
    assert np.max(np.abs(back - ref) / np.abs(ref)) <= 1e-9
    # and the prototype at warp(f) is K_d(e^{j w T}): the rows of a design for the chain
    x = chain.warp(f)
    kj = np.array([complex(K(1j * xi)) for xi in x])
    assert np.max(np.abs(kj - ref) / np.abs(ref)) <= 1e-9


def test_prototype_bad_inputs():
    chain = hc.Sampled(10e3, 1)
    with pytest.raises(hc.ParameterError, match="dt"):
        tustin_prototype(ct.ss(ct.tf([1.0], [1.0, 1.0])), chain)
    with pytest.raises(hc.ParameterError, match="dt"):
        tustin_prototype(ct.ss(ct.tf([1.0], [1.0, 0.5], 1e-3)), chain)
    with pytest.raises(hc.ParameterError, match="z = -1"):
        tustin_prototype(ct.ss(ct.tf([1.0], [1.0, 1.0], chain.dt)), chain)
    with pytest.raises(hc.ParameterError, match="tustin"):
        tustin_prototype(ct.ss(ct.tf([1.0], [1.0, 0.5], chain.dt)), hc.Sampled(10e3, method="zoh"))


def test_discrete_pole_basis_realizes_its_response(chain):
    poles = np.array([0.9 * np.exp(0.3j), 0.9 * np.exp(-0.3j), 0.5, -0.4])
    B = lm._Basis(LimitBasis(), chain, poles=poles)
    assert B.size == 1 + 2 + 2
    x = np.array([0.3, -1.2, 0.7, 2.0, -0.5])
    K = B.realize(x, np.ones(B.size, dtype=bool))
    assert K.isdtime() and K.nstates == 4
    assert np.allclose(np.sort_complex(np.linalg.eigvals(K.A)), np.sort_complex(poles),
                       atol=1e-12)
    f = np.geomspace(1.0, 3 * chain.fs, 400)
    want = B.response(f) @ x
    got = lm.controller_response(K, f, chain)
    assert np.max(np.abs(got - want) / np.abs(want)) <= 1e-10


@pytest.mark.parametrize("order", [2, 4])
def test_reduced_sampled_start_meets_the_floor(lim_d, actuator, uncertainty, chain, order):
    red = lim_d.reduced_limit(order)
    Kd = red.controller
    assert Kd.isdtime() and Kd.nstates <= order
    assert np.all(np.abs(np.linalg.eigvals(Kd.A)) < 1.0)
    assert red.floor_met and red.floor_slack_ns_per_m >= -1e-6
    K0 = lim_d.reduced_controller(order)
    assert K0.isctime() and K0.nstates == Kd.nstates
    f = np.geomspace(1.0, 0.49 * chain.fs, 300)
    ref = discrete_frf(Kd, f)
    back = discrete_frf(discretize(K0, chain.fs, "tustin", None), f)
    assert np.max(np.abs(back - ref) / np.abs(ref)) <= 1e-9
    # the Passivity re-check of a design for the chain (dense grid to 10 fs, refined
    # minima, exact box minimum per frequency) accepts the start: beta*_s >= 1
    beta, _ = im.floor_margin(K0, actuator, uncertainty, chain, FLOOR, ABOVE)
    assert beta >= 1.0
    # the in-band value the design's re-check sees is the reduction's
    band = im.band_minima(K0, actuator, uncertainty, BAND, chain)[0][1]
    assert band == pytest.approx(red.ns_per_m, rel=2e-3)
    assert band > 0.0
    # a reduction cannot beat the limit it comes from by more than grid effects
    assert red.ns_per_m <= lim_d.ns_per_m * (1 + 1e-3)


def test_reduced_sampled_order_range(lim_d):
    with pytest.raises(hc.ParameterError, match="order"):
        lim_d.reduced_controller(lim_d.controller.nstates + 1)
    K = lim_d.reduced_controller(0)
    assert K.nstates == 0 and math.isfinite(float(K.D[0, 0]))


def test_pole_search_never_loses_and_keeps_the_floor(lim_d):
    sets = lm._fit_pole_sets(lim_d, 2)
    start = max(sets, key=lambda z: lm._screen_value(lim_d, z))
    found = lm._search_poles(lim_d, start, 12)
    assert found.size == start.size
    assert np.all(np.abs(found) < 1.0)
    assert lm._screen_value(lim_d, found) >= lm._screen_value(lim_d, start) - 1e-9
    red = lim_d.reduced_limit(2, pole_search=12)
    assert red.floor_met and np.all(np.abs(np.linalg.eigvals(red.controller.A)) < 1.0)
    # on the rechecked value (with the alias rows) the search never loses to the fitted set
    assert red.ns_per_m >= lim_d.reduced_limit(2).ns_per_m * (1 - 1e-9)
    with pytest.raises(hc.ParameterError, match="pole_search"):
        lim_d.reduced_limit(2, pole_search=-1)
