"""The scaling step: closed-loop frequency responses and H-infinity norms are invariant."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc

TWO_PI = 2 * math.pi


def _random_controller(rng, order, scale):
    """A stable random controller with gains of magnitude ``scale``."""
    if order == 0:
        return ct.ss([], [], [], [[scale * rng.standard_normal()]])
    poles = -TWO_PI * 10 ** rng.uniform(1, 4, order)
    A = np.diag(poles)
    B = rng.standard_normal((order, 1)) * np.abs(poles)[:, None]
    C = rng.standard_normal((1, order)) * scale
    return ct.ss(A, B, C, [[scale * rng.standard_normal()]])


@pytest.mark.parametrize("which", ["plant1", "plant2"])
@pytest.mark.parametrize("kwargs", [{}, {"time_scale": 1e4, "u_scale": 1e-3, "y_scale": 1e5},
                                    {"balance": False}])
def test_closed_loop_frf_invariant(request, which, kwargs, rng):
    plant = request.getfixturevalue(which)
    scaled, sc = hc.scaling.scale_plant(plant, **kwargs)
    assert scaled.system.input_labels == plant.system.input_labels
    assert scaled.system.output_labels == plant.system.output_labels
    for order in (0, 2, 3):
        K = _random_controller(rng, order, 1e-4)
        Ks = sc.controller_to_scaled(K)
        w = TWO_PI * 10 ** rng.uniform(np.log10(20), 5, 15)
        H = hc.lft.frf(plant.closed_loop(K), w)
        Hs = hc.lft.frf(scaled.closed_loop(Ks), w / sc.time_scale)
        np.testing.assert_allclose(Hs, H, rtol=1e-6, atol=1e-9 * np.abs(H).max())
        # the two maps are inverse to each other
        K2 = sc.controller_to_original(Ks)
        np.testing.assert_allclose(hc.lft.frf(K2, w), hc.lft.frf(K, w), rtol=1e-12)


def test_scaled_plant_is_well_conditioned(plant2):
    """Default scaling brings the poles near |s~| = 1 and D12, D21 to unit norm."""
    scaled, sc = hc.scaling.scale_plant(plant2)
    p = np.abs(np.linalg.eigvals(scaled.system.A))
    assert 1e-2 < p.min() and p.max() < 1e2
    _, _, _, _, _, _, D12, D21, _ = scaled.blocks()
    assert np.linalg.norm(D12) == pytest.approx(1.0)
    assert np.linalg.norm(D21) == pytest.approx(1.0)
    # balancing shrinks the spread of entries by many decades
    A0 = np.abs(np.asarray(plant2.system.A))
    A1 = np.abs(np.asarray(scaled.system.A))
    spread = lambda M: np.log10(M[M > 0].max() / M[M > 0].min())  # noqa: E731
    assert spread(A0) > 15 and spread(A1) < 7


def test_scaling_validation(plant2):
    with pytest.raises(hc.ParameterError, match="time_scale = -1.0 rad/s; allowed range: > 0"):
        hc.scaling.scale_plant(plant2, time_scale=-1.0)
    with pytest.raises(hc.ParameterError, match="u_scale"):
        hc.scaling.scale_plant(plant2, u_scale=0.0)
    with pytest.raises(TypeError, match="GeneralizedPlant"):
        hc.scaling.scale_plant(plant2.system)


def test_hinf_norm_invariant(plant2, rng):
    """||F_l(G, K)||_inf = ||F_l(G~, K~)||_inf for a stabilizing controller."""
    from slycot import sb10ad

    scaled, sc = hc.scaling.scale_plant(plant2, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
    S = scaled.system
    out = sb10ad(8, 3, 5, 1, 1, 1e5, S.A, S.B, S.C, S.D, job=4)
    Ks = ct.ss(*out[1:5])
    K = sc.controller_to_original(Ks)
    g1, w1 = hc.hinf_norm(plant2.closed_loop(K))
    g2, w2 = hc.hinf_norm(scaled.closed_loop(Ks))
    assert math.isfinite(g1)
    assert g1 == pytest.approx(g2, rel=1e-5)
    assert w1 == pytest.approx(w2 * sc.time_scale, rel=1e-3)
    # and under the default scaling too
    scaled2, sc2 = hc.scaling.scale_plant(plant2)
    g3, _ = hc.hinf_norm(scaled2.closed_loop(sc2.controller_to_scaled(K)))
    assert g3 == pytest.approx(g1, rel=1e-5)
