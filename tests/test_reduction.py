"""Balanced truncation of possibly unstable controllers (hinf_casadi.reduction).

Invariants checked: the full order reproduces the frequency response; the
unstable poles survive every truncation; Enns/Glover's bound
sigma_{k+1} <= ||G_s - G_sr||_inf <= 2 sum_{i>k} sigma_i on the stable part; the
Hankel singular values against sqrt(eig(P Q)) and under a change of state
coordinates and of time scale; the plant scaling round trip.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import scipy.linalg as sl

import hinf_casadi as hc
from hinf_casadi.lft import frf
from hinf_casadi.scaling import PlantScaling, scale_plant
from hinf_casadi.synthesis.reduction import (
    balanced_truncation,
    balanced_truncation_report,
    hankel_singular_values,
    stable_unstable_split,
)

W = np.geomspace(1e-3, 1e3, 400)  # rad/s, covers every pole of the random systems


def _random_system(rng, n_stable, n_unstable, m=1, p=1):
    """Seeded random system with n_stable stable and n_unstable unstable poles."""
    blocks, k = [], 0
    while k < n_stable:
        if n_stable - k >= 2 and rng.random() < 0.5:
            wn, z = 10.0 ** rng.uniform(-1, 1), 10.0 ** rng.uniform(-1.5, -0.1)
            q = wn * math.sqrt(1 - z * z)
            blocks.append(np.array([[-z * wn, q], [-q, -z * wn]]))
            k += 2
        else:
            blocks.append(np.array([[-(10.0 ** rng.uniform(-1, 1))]]))
            k += 1
    for _ in range(n_unstable):
        blocks.append(np.array([[10.0 ** rng.uniform(-1, 0.5)]]))
    n = n_stable + n_unstable
    T = np.eye(n) + 0.3 * rng.standard_normal((n, n)) / math.sqrt(n)
    A = np.linalg.solve(T, sl.block_diag(*blocks) @ T)
    return ct.ss(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)),
                 rng.standard_normal((p, m)))


def _frf(sys, w=W):
    return frf(sys, w)


def _rel_frf_error(a, b, w=W):
    Ga, Gb = _frf(a, w), _frf(b, w)
    return float(np.max(np.abs(Ga - Gb)) / np.max(np.abs(Ga)))


@pytest.fixture(scope="module")
def paper_design():
    plant = hc.paper.reference_plant("paper_controller2")
    return plant, hc.synthesize(plant)


# ----------------------------------------------------------------------------- full order


@pytest.mark.parametrize(("ns", "nu"), [(5, 0), (4, 2), (0, 3)])
def test_full_order_reproduces_frf(rng, ns, nu):
    K = _random_system(rng, ns, nu, m=2, p=2)
    Kr = balanced_truncation(K, ns + nu)
    assert Kr.nstates == ns + nu
    assert _rel_frf_error(K, Kr) < 1e-9
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Kr.A)),
                               np.sort_complex(np.linalg.eigvals(K.A)), rtol=1e-8, atol=1e-10)


def test_full_order_reproduces_frf_with_plant_scaling(paper_design):
    plant, d = paper_design
    Kr = balanced_truncation(d.controller, d.order, scaling=plant)
    w = 2 * np.pi * np.geomspace(1.0, 1e5, 300)
    assert _rel_frf_error(d.controller, Kr, w) < 1e-8
    # same closed loop, same certified norm
    g, _ = hc.hinf_norm(plant.closed_loop(Kr))
    assert g == pytest.approx(d.gamma, rel=1e-6)


# ----------------------------------------------------------------------------- unstable part


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_unstable_part_kept(seed):
    rng = np.random.default_rng(seed)
    ns, nu = 6, 2
    K = _random_system(rng, ns, nu)
    unstable = np.sort_complex(np.linalg.eigvals(K.A)[np.linalg.eigvals(K.A).real > 0])
    for k in range(nu, ns + nu + 1):
        r = balanced_truncation_report(K, k)
        assert r.n_unstable == nu and r.order == k and r.controller.nstates == k
        p = np.linalg.eigvals(r.controller.A)
        assert np.sum(p.real > 0) == nu
        np.testing.assert_allclose(np.sort_complex(p[p.real > 0]), unstable, rtol=1e-9)
        # the rest of the reduced controller is stable
        assert np.all(p[p.real <= 0].real < 0)
        # the stable part is what was truncated: unstable part identical in FRF
        assert r.unstable_part.nstates == nu
    with pytest.raises(hc.ParameterError, match=r"allowed range: \[2, 8\]"):
        balanced_truncation(K, 1)


def test_imaginary_axis_pole_is_kept(rng):
    K0 = _random_system(rng, 4, 0)
    integ = ct.ss([[0.0]], [[1.0]], [[2.0]], [[0.0]])
    K = ct.parallel(K0, integ)
    r = balanced_truncation_report(K, 2)
    assert r.n_unstable == 1
    p = np.linalg.eigvals(r.controller.A)
    assert np.min(np.abs(p)) < 1e-12
    with pytest.raises(hc.ParameterError, match="unstable or imaginary-axis"):
        balanced_truncation(K, 0)


@pytest.mark.parametrize("seed", [4, 5])
def test_split_is_exact(seed):
    rng = np.random.default_rng(seed)
    K = _random_system(rng, 5, 3, m=2, p=3)
    A, B, C, D = (np.asarray(M) for M in (K.A, K.B, K.C, K.D))
    (As, Bs, Cs), (Au, Bu, Cu) = stable_unstable_split(A, B, C)
    assert As.shape == (5, 5) and Au.shape == (3, 3)
    assert np.all(np.linalg.eigvals(As).real < 0) and np.all(np.linalg.eigvals(Au).real > 0)
    Ksum = ct.parallel(ct.ss(As, Bs, Cs, D), ct.ss(Au, Bu, Cu, np.zeros_like(D)))
    assert _rel_frf_error(K, Ksum) < 1e-10


# ----------------------------------------------------------------------------- error bound


@pytest.mark.parametrize("seed", [11, 12, 13, 14])
def test_hankel_error_bound_stable(seed):
    rng = np.random.default_rng(seed)
    n = 8
    K = _random_system(rng, n, 0, m=2, p=2)
    for k in range(0, n):
        r = balanced_truncation_report(K, k)
        s = r.hankel_singular_values
        assert r.error_bound == pytest.approx(2 * s[k:].sum(), rel=1e-12)
        E = ct.parallel(K, ct.negate(r.controller))
        err, _ = hc.hinf_norm(E, rtol=1e-8)
        # Glover 1984: sigma_{k+1} <= ||G - G_k|| <= 2 sum_{i>k} sigma_i
        assert err <= r.error_bound * (1 + 1e-6) + 1e-12
        assert err >= s[k] * (1 - 1e-6)
        assert np.all(np.linalg.eigvals(r.controller.A).real < 0) if k else True


@pytest.mark.parametrize("seed", [21, 22])
def test_hankel_error_bound_unstable_part_frf(seed):
    """K - K_r = K_s - K_sr: sampled error below the bound of the stable part."""
    rng = np.random.default_rng(seed)
    K = _random_system(rng, 6, 2)
    for k in range(2, 8):
        r = balanced_truncation_report(K, k)
        err = np.max(np.abs(_frf(K) - _frf(r.controller)))
        assert err <= r.error_bound * (1 + 1e-6) + 1e-12
        # and the stable part alone satisfies the exact (two-sided) bound
        Es = ct.parallel(r.stable_part, ct.negate(ct.ss(*_minus_unstable(r))))
        e_s, _ = hc.hinf_norm(Es, rtol=1e-8)
        assert r.hankel_singular_values[k - 2] * (1 - 1e-6) <= e_s
        assert e_s <= r.error_bound * (1 + 1e-6)


def _minus_unstable(r):
    """Stable reduced part of r.controller (drop the n_unstable trailing states)."""
    K = r.controller
    ks = K.nstates - r.n_unstable
    A, B, C, D = (np.asarray(M) for M in (K.A, K.B, K.C, K.D))
    return A[:ks, :ks], B[:ks], C[:, :ks], D


def test_error_bound_in_original_units(paper_design):
    plant, d = paper_design
    sc = scale_plant(plant)[1]
    for k in (2, 4, 5):
        r = balanced_truncation_report(d.controller, k, scaling=sc)
        assert r.scaled and r.n_unstable == 0
        err, _ = hc.hinf_norm(ct.parallel(d.controller, ct.negate(r.controller)), rtol=1e-8)
        assert err <= r.error_bound_original * (1 + 1e-6)
        # the scaled-coordinate bound holds for the scaled controllers
        Ks, Krs = sc.controller_to_scaled(d.controller), sc.controller_to_scaled(r.controller)
        errs, _ = hc.hinf_norm(ct.parallel(Ks, ct.negate(Krs)), rtol=1e-8)
        assert r.hankel_singular_values[k] * (1 - 1e-6) <= errs <= r.error_bound * (1 + 1e-6)


# ----------------------------------------------------------------------------- HSVs


def test_hsv_match_gramian_product_and_are_invariant(rng):
    K = _random_system(rng, 6, 0, m=2, p=1)
    A, B, C = (np.asarray(M) for M in (K.A, K.B, K.C))
    P = sl.solve_continuous_lyapunov(A, -B @ B.T)
    Q = sl.solve_continuous_lyapunov(A.T, -C.T @ C)
    ref = np.sort(np.sqrt(np.abs(np.linalg.eigvals(P @ Q))))[::-1]
    s = hankel_singular_values(A, B, C)
    np.testing.assert_allclose(s, ref, rtol=1e-7)
    T = rng.standard_normal((6, 6)) + 3 * np.eye(6)
    Ti = np.linalg.inv(T)
    np.testing.assert_allclose(hankel_singular_values(Ti @ A @ T, Ti @ B, C @ T), s, rtol=1e-7)
    # time scaling s -> w0 s leaves the Hankel singular values unchanged
    w0 = 37.0
    np.testing.assert_allclose(hankel_singular_values(w0 * A, w0 * B, C), s, rtol=1e-7)
    assert np.all(np.diff(s) <= 0)


def test_design_input_uses_its_plant_scaling(paper_design):
    plant, d = paper_design
    K_design = balanced_truncation(d, 3)
    K_plant = balanced_truncation(d.controller, 3, scaling=plant)
    assert _rel_frf_error(K_plant, K_design, 2 * np.pi * np.geomspace(1, 1e5, 200)) < 1e-9
    r = balanced_truncation_report(d, 3)
    assert r.scaled
    assert not balanced_truncation_report(d.controller, 3).scaled
    assert not balanced_truncation_report(d, 3, scaling=False).scaled


def test_reduced_paper_controllers_are_certified(paper_design):
    """Orders 4 and 5 stay stabilizing and near gamma*; order 0 is the feed-through D."""
    plant, d = paper_design
    for k in (4, 5):
        K = balanced_truncation(d, k)
        g, _ = hc.hinf_norm(plant.closed_loop(K))
        assert math.isfinite(g) and 1 - 1e-6 <= g / d.gamma < 1.01
    K0 = balanced_truncation(d, 0)
    assert K0.nstates == 0
    np.testing.assert_allclose(np.asarray(K0.D), np.asarray(d.controller.D), rtol=1e-12)


# ----------------------------------------------------------------------------- bad input


def test_bad_input(rng):
    K = _random_system(rng, 3, 0)
    for bad in (4, -1):
        with pytest.raises(hc.ParameterError, match=r"order = .*allowed range: \[0, 3\]"):
            balanced_truncation(K, bad)
    for bad in (1.5, True, "2"):
        with pytest.raises(hc.ParameterError, match="order"):
            balanced_truncation(K, bad)
    with pytest.raises(TypeError, match="controller must be"):
        balanced_truncation(np.eye(2), 1)
    with pytest.raises(TypeError, match="scaling must be"):
        balanced_truncation(K, 1, scaling="plant")
    with pytest.raises(hc.ParameterError, match="continuous-time"):
        balanced_truncation(ct.c2d(K, 0.1), 1)
    Kbad = ct.ss(np.array([[np.nan]]), [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(hc.ParameterError, match="non-finite"):
        balanced_truncation(Kbad, 1)


def test_scaling_object_accepted(paper_design):
    plant, d = paper_design
    sc = scale_plant(plant)[1]
    assert isinstance(sc, PlantScaling)
    a = balanced_truncation(d.controller, 2, scaling=sc)
    b = balanced_truncation(d.controller, 2, scaling=plant)
    assert _rel_frf_error(a, b, 2 * np.pi * np.geomspace(1, 1e5, 200)) < 1e-12


# ----------------------------------------------------------------------------- residualization


@pytest.mark.parametrize("seed", [31, 32, 33])
def test_residualization_keeps_dc_gain_stability_and_the_hankel_bound(seed):
    """Balanced residualization (fixed-order starts): K_r(0) = K(0), a stable K gives a
    stable K_r, ||K - K_r||_inf <= 2 sum of the discarded Hankel singular values (the
    same bound as truncation; Liu and Anderson 1989), and k = n returns K itself."""
    from hinf_casadi.synthesis.fixed_order.starts import balanced_residualization

    rng = np.random.default_rng(seed)
    n = 7
    K = _random_system(rng, n, 0, m=2, p=2)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
    s = hankel_singular_values(A, B, C)
    dc = D - C @ np.linalg.solve(A, B)
    for k in range(0, n + 1):
        Ar, Br, Cr, Dr = balanced_residualization(A, B, C, D, k)
        assert Ar.shape == (k, k)
        dc_r = Dr - (Cr @ np.linalg.solve(Ar, Br) if k else 0.0)
        np.testing.assert_allclose(dc_r, dc, rtol=1e-8, atol=1e-10 * np.abs(dc).max())
        if k:
            assert np.linalg.eigvals(Ar).real.max() < 0
        # sampled sigma_max of K - K_r (a lower bound of its norm) within the bound
        E = _frf(K) - _frf(ct.ss(Ar, Br, Cr, Dr))
        err = max(np.linalg.norm(Ei, 2) for Ei in E)          # frf: (frequency, p, m)
        assert err <= 2 * s[k:].sum() * (1 + 1e-6) + 1e-10


def test_residualization_keeps_the_unstable_part():
    from hinf_casadi.synthesis.fixed_order.starts import balanced_residualization

    rng = np.random.default_rng(34)
    K = _random_system(rng, 5, 2)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
    unstable = np.sort_complex(np.linalg.eigvals(A)[np.linalg.eigvals(A).real > 0])
    assert balanced_residualization(A, B, C, D, 1) is None      # below the 2 unstable poles
    Ar = balanced_residualization(A, B, C, D, 3)[0]
    lam = np.linalg.eigvals(Ar)
    np.testing.assert_allclose(np.sort_complex(lam[lam.real > 0]), unstable, rtol=1e-9)
    assert np.sum(lam.real < 0) == 1
