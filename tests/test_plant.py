"""Eqs (15)-(18), Fig. 4(b): the generalized plants."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.uncertainty import vco_state_space_u_to_av

TWO_PI = 2 * math.pi


def _sub(sys, outs, ins):
    return sys[[sys.output_labels.index(o) for o in outs], [sys.input_labels.index(i) for i in ins]]


def test_signal_names_and_partition(plant1, plant2):
    assert plant2.system.input_labels == ["w_e", "w", "u"]
    assert plant2.system.output_labels == ["z_e1", "z_e2", "z_1", "z_2", "y'"]
    assert (plant2.nstates, plant2.nmeas, plant2.ncon) == (8, 1, 1)
    assert plant1.system.input_labels == ["w", "u"]
    assert plant1.system.output_labels == ["z_1", "z_2", "y'"]
    assert plant1.nstates == 4
    assert plant2.name == "controller2" and plant1.name == "controller1"


def test_channels_eq18(plant2, actuator, vs, uncertainty, rng):
    """y' = P u + P_w w - w_e, z_1 = Q y', z_2 = R u, z_e = W y'."""
    G = plant2.system
    # above 20 Hz: below it a_v (~1e-7) is lost to cancellation against D = -1e5
    w = TWO_PI * 10 ** rng.uniform(np.log10(20), 5, 12)
    H = hc.lft.frf(G, w)
    P = hc.lft.frf(vco_state_space_u_to_av(actuator, vs), w)[:, 0, 0]
    Pw = hc.lft.frf(hc.models.vco_state_space(actuator, vs)[4, 0], w)[:, 0, 0]
    Wt = hc.lft.frf(hc.uncertainty.weight_state_space(actuator, vs, uncertainty), w)[:, :, 0]
    iy = 4
    np.testing.assert_allclose(H[:, iy, 2], P, rtol=1e-6)
    np.testing.assert_allclose(H[:, iy, 1], Pw, rtol=1e-6)
    np.testing.assert_allclose(H[:, iy, 0], -1.0, rtol=1e-10)
    np.testing.assert_allclose(H[:, 2, :], 0.32 * H[:, iy, :], rtol=1e-8)
    np.testing.assert_allclose(H[:, 3, :], np.array([0, 0, 1.4e4])[None, :] + 0 * H[:, 3, :])
    for j in range(3):
        np.testing.assert_allclose(H[:, 0:2, j], Wt * H[:, iy, j][:, None], rtol=1e-6, atol=1e-14)


def test_small_gain_loop_gives_perturbed_plant(plant2, actuator, vs, uncertainty, rng):
    """Closing w_e = Delta z_e reproduces u -> y' = P~ (eq 11) of the perturbed actuator."""
    A, B, C, D = (np.asarray(M) for M in (plant2.system.A, plant2.system.B, plant2.system.C,
                                         plant2.system.D))
    for _ in range(5):
        dk, dc = rng.uniform(-1, 1, 2)
        Dl = np.array([[dc, dk]])  # w_e = Dl z_e ; z_e has no feed-through from w_e
        Acl = A + B[:, [0]] @ Dl @ C[0:2]
        Bcl = B[:, [2]] + B[:, [0]] @ Dl @ D[0:2, [2]]
        Ccl = C[[4]] + D[[4], [0]][:, None] * (Dl @ C[0:2])
        Dcl = D[[4]][:, [2]] + D[4, 0] * (Dl @ D[0:2, [2]])
        loop = ct.ss(Acl, Bcl, Ccl, Dcl)
        true = vco_state_space_u_to_av(uncertainty.actual(actuator, dk, dc), vs)
        w = TWO_PI * 10 ** rng.uniform(np.log10(20), 5, 10)
        np.testing.assert_allclose(hc.lft.frf(loop, w), hc.lft.frf(true, w), rtol=1e-6)


def test_controller1_plant_w_channel_double_zero(plant1):
    """The w -> y' channel of the nominal plant has a double zero at s = 0 (P21 loses rank)."""
    Gwy = _sub(plant1.system, ["y'"], ["w"])
    z = ct.zeros(Gwy) if hasattr(ct, "zeros") else ct.zero(Gwy)
    small = np.sort(np.abs(z))[:2]
    assert np.all(small < 1e-6 * np.max(np.abs(np.linalg.eigvals(plant1.system.A))))
    # and D21 = 1/m_v != 0 alone does not save A4: the pencil loses rank at s = 0
    A, B, C, D = (np.asarray(M) for M in (Gwy.A, Gwy.B, Gwy.C, Gwy.D))
    pencil = np.block([[A, B], [C, D]])
    sv = np.linalg.svd(pencil / np.abs(pencil).max(), compute_uv=False)
    assert sv[-1] < 1e-12


def test_weights_validated(actuator, vs, uncertainty):
    with pytest.raises(hc.ParameterError, match=r"Q = 0.0 s\^2/m; allowed range: > 0"):
        hc.generalized_plant(actuator, vs, uncertainty, Q=0.0)
    with pytest.raises(hc.ParameterError, match="R = -1.0"):
        hc.generalized_plant(actuator, vs, uncertainty, R=-1.0)
    with pytest.raises(hc.ParameterError, match="use uncertainty=None"):
        hc.generalized_plant(actuator, vs, hc.ActuatorUncertainty(0.0, 0.0))
    with pytest.raises(hc.ParameterError, match="k_e = 4000.0"):
        hc.generalized_plant(actuator, vs, hc.ActuatorUncertainty(4000.0, 0.1))
    with pytest.raises(TypeError, match="uncertainty must be"):
        hc.generalized_plant(actuator, vs, 0.5)


def test_generalized_plant_partition_validation(plant2):
    with pytest.raises(hc.ParameterError, match=r"nmeas = 5; allowed range: \[1, 4\]"):
        hc.GeneralizedPlant(plant2.system, 5, 1)
    with pytest.raises(hc.ParameterError, match=r"ncon = 0; allowed range: \[1, 2\]"):
        hc.GeneralizedPlant(plant2.system, 1, 0)


def test_lower_lft_static_gain(plant1):
    """F_l(G, K) for a static gain against the closed form."""
    k = -1e-3
    K = ct.ss([], [], [], [[k]])
    cl = plant1.closed_loop(K)
    G = plant1.system
    w = TWO_PI * np.array([50.0, 500.0, 5e3])
    H = hc.lft.frf(G, w)
    ref = H[:, :2, :1] + H[:, :2, 1:2] * k / (1 - k * H[:, 2:3, 1:2]) * H[:, 2:3, :1]
    np.testing.assert_allclose(hc.lft.frf(cl, w), ref, rtol=1e-9)
