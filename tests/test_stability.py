"""One stability test (hinf_casadi.lft.is_stable) decides for every stage alike."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.lft import STABILITY_ATOL_EPS, STABILITY_RTOL, is_stable, stability_margin


def _pair(re, im):
    """A lightly damped pole pair re +- j im as a 2-state system with a nonzero response."""
    A = np.array([[re, im], [-im, re]])
    return ct.ss(A, [[1.0], [0.0]], [[1.0, 0.0]], [[0.0]])


def test_tolerance_is_the_documented_one():
    im = 1e4
    edge = -(STABILITY_RTOL * math.hypot(0.0, im) + STABILITY_ATOL_EPS
             * np.finfo(float).eps * im)
    assert is_stable([edge * 1.01 + 1j * im, edge * 1.01 - 1j * im])
    assert not is_stable([edge * 0.99 + 1j * im, edge * 0.99 - 1j * im])
    assert is_stable([]) and not is_stable([0.0]) and not is_stable([1e-300])
    stacked = np.array([[-1.0, -2.0], [-1.0, 1e-3]])
    np.testing.assert_array_equal(is_stable(stacked), [True, False])
    assert stability_margin(stacked)[1] > 0 > stability_margin(stacked)[0]


@pytest.mark.parametrize("zeta", [1e-6, 1e-9, 1e-11, 1e-13, 1e-15, 0.0, -1e-12])
def test_norm_and_certify_agree_on_marginal_loops(zeta):
    """hinf_norm's and certify's verdicts are the is_stable verdict."""
    w = 2 * np.pi * 150.0
    sys_ = _pair(-zeta * w, w)
    poles = np.linalg.eigvals(np.asarray(sys_.A))
    verdict = is_stable(poles)
    assert (hc.norms.hinf_norm_certificate(sys_).stable) == verdict
    # a generalized plant whose closed loop with K = 0 is exactly this system
    A, B, C = (np.asarray(M) for M in (sys_.A, sys_.B, sys_.C))
    G = ct.ss(A, np.hstack([B, np.zeros((2, 1))]), np.vstack([C, np.zeros((1, 2))]),
              np.zeros((2, 2)))
    plant = hc.GeneralizedPlant(G, 1, 1)
    cert = hc.certify(plant, ct.ss([], [], [], [[0.0]]))
    assert cert.stable == verdict
    assert math.isfinite(cert.gamma) == verdict


def test_feedback_sign_one_liners_of_the_readme():
    """u = +K y': python-control's feedback needs sign=+1; the README's forms agree."""
    from _designs import paper_design

    d = paper_design()
    act, K = d.plant.actuator, d.controller
    sdof = hc.SDOFStructure.paper()
    G = hc.actual_system(sdof, act)
    T = G[0, 0] * ct.feedback(1, G[0, 1] * K, sign=+1)
    assert is_stable(T.poles())
    assert not is_stable((G[0, 0] * ct.feedback(1, G[0, 1] * K)).poles())
    assert is_stable(ct.feedback(G[0, 1], K, sign=+1).poles())
    # same f -> a_1 response as the package's own closed loop (peak-to-peak figure)
    w = 2 * np.pi * np.logspace(0, 5, 4000)
    ratio = np.abs(T(1j * w)).ravel().max() / np.abs(G[0, 0](1j * w)).ravel().max()
    assert 20 * np.log10(ratio) == pytest.approx(
        hc.peak_reduction(d, structure=sdof, actuator=act).peak_to_peak_db, abs=0.05)
    # by signal names: works for a strictly proper K (no algebraic loop)
    Ks = ct.ss(K.A, K.B, K.C, 0 * K.D, inputs="a_1", outputs="u")
    Ti = ct.interconnect([G, Ks], inputs="f", outputs="a_1")
    Tf = G[0, 0] * ct.feedback(1, G[0, 1] * Ks, sign=+1)
    np.testing.assert_allclose(Ti(1j * w[::100]).ravel(), Tf(1j * w[::100]).ravel(),
                               rtol=1e-6)
