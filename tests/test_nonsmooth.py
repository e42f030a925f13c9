"""The static-gain polish: BFGS on the true closed-loop norm (synthesis.fixed_order.nonsmooth).

Invariants: its inner norm agrees with the certified ``hinf_norm``, its gradient with
central differences where the peak is simple, BFGS never returns a point worse than its
start, and the polished design is never worse than IPOPT's alone (seeded random plants and
COMPleib problems; tolerances explicit).
"""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest
from _designs import compleib_data

import hinf_casadi as hc
from hinf_casadi.plant import GeneralizedPlant
from hinf_casadi.synthesis.fixed_order.nonsmooth import (
    LoopAbscissa,
    LoopNorm,
    bfgs_static,
    stabilize_static,
)
from hinf_casadi.synthesis.fixed_order.search import fixed_order_synthesis
from hinf_casadi.synthesis.fixed_order.solve import NONSMOOTH_STATUS


def _random_plant(rng, n=5, nw=2, nz=2, nu=2, ny=2):
    """A stable random generalized plant (D22 = 0), so K = 0 is a stabilizing start."""
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    B = rng.standard_normal((n, nw + nu))
    C = rng.standard_normal((nz + ny, n))
    D = np.zeros((nz + ny, nw + nu))
    D[:nz, :nw] = 0.1 * rng.standard_normal((nz, nw))
    D[:nz, nw:] = rng.standard_normal((nz, nu))
    D[nz:, :nw] = rng.standard_normal((ny, nw))
    return GeneralizedPlant(ct.ss(A, B, C, D), nmeas=ny, ncon=nu, name="random")


def _norm(plant):
    return LoopNorm(plant.blocks())


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_inner_norm_and_gradient_match_the_certificate_and_differences(seed):
    rng = np.random.default_rng(seed)
    plant = _random_plant(rng)
    norm = _norm(plant)
    K = 0.1 * rng.standard_normal((plant.ncon, plant.nmeas))
    f, g = norm(K.ravel())
    assert math.isfinite(f)
    g_cert, _w = hc.hinf_norm(plant.closed_loop(ct.ss([], [], [], K)), rtol=1e-9)
    assert f == pytest.approx(g_cert, rel=1e-6)
    h = 1e-6
    fd = np.array([(norm(K.ravel() + h * e)[0] - norm(K.ravel() - h * e)[0]) / (2 * h)
                   for e in np.eye(K.size)])
    assert np.allclose(g, fd, rtol=1e-4, atol=1e-6 * max(1.0, np.abs(fd).max()))


def test_unstable_loop_is_infinite_and_bfgs_does_not_move_from_it():
    rng = np.random.default_rng(7)
    plant = _random_plant(rng)
    norm = _norm(plant)
    A, B2, C2 = plant.blocks()[0], plant.blocks()[2], plant.blocks()[4]
    # a large positive-feedback gain along the dominant direction destabilizes the loop
    K = 1e3 * np.linalg.pinv(B2) @ np.eye(A.shape[0]) @ np.linalg.pinv(C2)
    assert np.linalg.eigvals(A + B2 @ K @ C2).real.max() > 0
    f, g = norm(K.ravel())
    assert f == math.inf and g is None
    r = bfgs_static(norm, K)
    assert r.iterations == 0 and r.gamma == math.inf and r.reason == "unstable start"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bfgs_never_returns_a_point_worse_than_its_start(seed):
    rng = np.random.default_rng(10 + seed)
    plant = _random_plant(rng)
    norm = _norm(plant)
    K0 = 0.05 * rng.standard_normal((plant.ncon, plant.nmeas))
    f0, _ = norm(K0.ravel())
    r = bfgs_static(norm, K0, max_iter=60)
    assert r.gamma <= f0
    g_cert, _w = hc.hinf_norm(plant.closed_loop(ct.ss([], [], [], r.K)), rtol=1e-9)
    assert r.gamma == pytest.approx(g_cert, rel=1e-6)
    assert r.iterations >= 1 and r.evaluations > r.iterations


def test_polished_compleib_static_gain_is_never_worse_than_ipopt_alone():
    """EB1 (10 states, SISO loop): IPOPT alone 4.788, polished 3.1225 (2026-12-18)."""
    plant = compleib_data().plant("EB1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)
        alone = fixed_order_synthesis(plant, 0, seed=0, nonsmooth=False)
        d = fixed_order_synthesis(plant, 0, seed=0)
    assert d.stable and alone.stable
    assert d.gamma <= alone.gamma * (1 + 1e-9)
    assert d.gamma < 0.9 * alone.gamma        # the polish leaves IPOPT's basin here
    assert d.solver_status.startswith(NONSMOOTH_STATUS)
    cl = plant.closed_loop(d.controller)
    assert np.linalg.eigvals(np.asarray(cl.A)).real.max() < 0
    assert hc.hinf_norm(cl)[0] == pytest.approx(d.gamma, rel=1e-6)


def test_nonsmooth_option_is_validated():
    plant = _random_plant(np.random.default_rng(0))
    with pytest.raises(hc.ParameterError,
                       match="nonsmooth = .yes.; allowed: True, False or .only."):
        fixed_order_synthesis(plant, 0, nonsmooth="yes")


def _decouplable_plant():
    """z = x + u, y = x, x' = -x + w + u: K = -I makes z identically 0 (gamma* = 0)."""
    eye, zero = np.eye(2), np.zeros((2, 2))
    sys_ = ct.ss(-eye, np.hstack([eye, eye]), np.vstack([eye, eye]),
                 np.block([[zero, eye], [zero, zero]]))
    return GeneralizedPlant(sys_, nmeas=2, ncon=2, name="decouplable")


def test_bfgs_stops_at_zero_and_at_a_given_lower_bound():
    plant = _decouplable_plant()
    f0 = _norm(plant)(np.zeros(4))[0]
    assert f0 == pytest.approx(1.0, rel=1e-6)            # ||1 / (s + 1)||_inf
    r = bfgs_static(_norm(plant), np.zeros((2, 2)), max_iter=500)
    assert r.reason == "at zero" and r.gamma <= 1e-6 * f0
    g_cert, _w = hc.hinf_norm(plant.closed_loop(ct.ss([], [], [], r.K)), rtol=1e-9)
    assert g_cert <= 1.0001e-6 * f0
    r = bfgs_static(_norm(plant), np.zeros((2, 2)), max_iter=500, floor=0.5)
    assert r.reason == "at the lower bound" and r.gamma <= 0.5
    assert r.iterations < bfgs_static(_norm(plant), np.zeros((2, 2)), max_iter=500).iterations


@pytest.mark.parametrize("how", ["option", "gain count"])
def test_bfgs_alone_runs_no_ipopt_and_certifies_its_result(how, monkeypatch):
    """nonsmooth="only", or the default for gains above NONSMOOTH_ONLY_GAINS entries."""
    from hinf_casadi.synthesis.fixed_order import search

    plant = compleib_data().plant("AC15")                # 2 x 3 gain
    kw = {"nonsmooth": "only"}
    if how == "gain count":
        monkeypatch.setattr(search, "NONSMOOTH_ONLY_GAINS", 5)
        kw = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)
        d = fixed_order_synthesis(plant, 0, seed=0, **kw)
    assert d.settings["solves"] == 0 and d.iterations == 0
    assert d.settings["nonsmooth_mode"] == "only"
    assert d.settings["nonsmooth_iterations"] >= 1
    assert d.solver_status.startswith(NONSMOOTH_STATUS)
    starts = d.settings["starts"]
    assert all(s["start"].startswith("nonsmooth BFGS") for s in starts)
    assert d.gamma <= min(s["start_gamma"] for s in starts) * (1 + 1e-6)
    cl = plant.closed_loop(d.controller)
    assert np.linalg.eigvals(np.asarray(cl.A)).real.max() < 0
    assert hc.hinf_norm(cl, rtol=1e-9)[0] == pytest.approx(d.gamma, rel=1e-6)
    # AC15's published static value is 15.2 (hinfstruct); IPOPT + polish reach 15.169
    assert d.gamma < 15.2 * 1.01


def test_a_wrong_full_order_bound_is_dropped_not_trusted(monkeypatch):
    """A full-order "lower bound" above what a static gain reaches (as the Riccati
    bisection gave on COMPleib EB4, 400.7, before its axis tolerance followed the plant's
    damping) is disproved by the first certified candidate: a note, no early exit from
    it, ``gamma_lower_bound`` 0, and the design is the one the search finds without it.
    """
    from hinf_casadi.synthesis.fixed_order import search

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)
        ref = fixed_order_synthesis(compleib_data().plant("EB1"), 0, seed=0)
        good = search._gamma_bounds
        monkeypatch.setattr(search, "_gamma_bounds",
                            lambda gs: (400.0, 400.0 * (1 + 1e-6), good(gs)[2]))
        plant = compleib_data().plant("EB1")        # a new object: a new per-plant setup
        d = fixed_order_synthesis(plant, 0, seed=0)
    assert ref.settings["gamma_lower_bound"] > 0 and not ref.warnings
    assert d.settings["gamma_lower_bound"] == 0.0
    assert any("lower bound 400" in w and "is wrong" in w for w in d.warnings)
    assert hc.hinf_norm(plant.closed_loop(d.controller), rtol=1e-9)[0] == \
        pytest.approx(d.gamma, rel=1e-6)
    assert d.gamma <= ref.gamma * (1 + 1e-2)


def _plant_from(A, B2, C2, D22=None):
    """A generalized plant with one performance channel around the loop (A, B2, C2, D22)."""
    A, B2, C2 = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B2, C2))
    n, nu, ny = A.shape[0], B2.shape[1], C2.shape[0]
    D22 = np.zeros((ny, nu)) if D22 is None else np.asarray(D22, dtype=float)
    B = np.hstack([np.ones((n, 1)), B2])
    C = np.vstack([np.ones((1, n)), C2])
    D = np.zeros((1 + ny, 1 + nu))
    D[0, 1:] = 1.0
    D[1:, 1:] = D22
    D[1:, 0] = 1.0
    return GeneralizedPlant(ct.ss(A, B, C, D), nmeas=ny, ncon=nu, name="loop")


def test_spectral_abscissa_gradient_matches_central_differences():
    """LoopAbscissa's gradient (simple eigenvalue, D22 != 0) against central differences."""
    rng = np.random.default_rng(11)
    n, nu, ny = 5, 2, 3
    plant = _plant_from(rng.standard_normal((n, n)) + 0.5 * np.eye(n),
                        rng.standard_normal((n, nu)), rng.standard_normal((ny, n)),
                        0.3 * rng.standard_normal((ny, nu)))
    f = LoopAbscissa(_norm(plant), margin=0.0)
    for _ in range(3):
        k = 0.1 * rng.standard_normal(nu * ny)
        a, g = f(k)
        loops = _norm(plant).loops(k.reshape(nu, ny))
        assert a == pytest.approx(np.linalg.eigvals(loops[0]).real.max(), rel=1e-12)
        h = 1e-6
        fd = np.array([(f(k + h * e)[0] - f(k - h * e)[0]) / (2 * h) for e in np.eye(k.size)])
        np.testing.assert_allclose(g, fd, rtol=0, atol=1e-6 * max(1.0, np.abs(g).max()))


def test_stabilize_static_finds_a_stabilizing_gain_or_says_none():
    """From an unstable K0 = 0: a gain whose loop is strictly stable (exact eigenvalues);
    None for a loop no static gain stabilizes (y = x1 of x'' = x + u: poles +-sqrt(1 + K))."""
    # G22 = 1/(s - 1) and a stable mode: stable for K < -1
    plant = _plant_from(np.diag([1.0, -2.0]), [[1.0], [1.0]], [[1.0, 0.0]])
    norm = _norm(plant)
    assert not math.isfinite(norm(np.zeros(1))[0])          # K0 = 0: unstable loop
    K = stabilize_static(norm, np.zeros((1, 1)))
    assert K is not None and K.shape == (1, 1)
    assert np.linalg.eigvals(norm.loops(K)[0]).real.max() < 0
    assert math.isfinite(norm(K.ravel())[0])
    # a MIMO loop, unstable at K0 = 0 (seeded), state feedback through C2 = I
    rng = np.random.default_rng(5)
    A = rng.standard_normal((4, 4)) + 1.0 * np.eye(4)
    plant = _plant_from(A, rng.standard_normal((4, 2)), np.eye(4))
    norm = _norm(plant)
    assert np.linalg.eigvals(A).real.max() > 0
    K = stabilize_static(norm, np.zeros((2, 4)))
    assert K is not None and np.linalg.eigvals(norm.loops(K)[0]).real.max() < 0
    # not stabilizable by a static output gain: None, never an unstable gain
    plant = _plant_from([[0.0, 1.0], [1.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]])
    assert stabilize_static(_norm(plant), np.zeros((1, 1))) is None
