"""The independent H-infinity norm certificate (hinf_casadi.norms).

References used below, all independent of the code under test:

* closed forms (second-order resonance peak 1 / (2 zeta sqrt(1 - zeta^2)) at
  w_n sqrt(1 - 2 zeta^2); all-pass; high-pass gain at infinity),
* SLICOT AB13DD through ``control.norm(sys, "inf")``,
* a dense log-frequency sweep with ``hinf_casadi.freqresp`` plus a local
  golden-section refinement written here,
* exact rational arithmetic (``fractions.Fraction``) on the given float
  matrices, for the paper's closed loop.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import control as ct
import numpy as np
import pytest
import slycot
from scipy.linalg import block_diag

import hinf_casadi as hc
from hinf_casadi.lft import balance_states
from hinf_casadi.norms import hinf_norm_certificate

RTOL = 1e-6


# --------------------------------------------------------------------------- helpers


def _sigma(sys, w):
    return np.linalg.svd(hc.lft.frf(sys, w), compute_uv=False)[:, 0]


def _golden_max(fun, a, b, iters=64):
    """Maximize a unimodal fun on [a, b] by golden-section search (test's own)."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = fun(c), fun(d)
    for _ in range(iters):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = fun(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = fun(d)
    return max(fc, fd)


def sweep_norm(sys, points=1200):
    """Dense log sweep over the pole range +-3 decades, refined at the top local maxima.

    The grid uses ``hinf_casadi.freqresp``; the refinement evaluates a copy
    balanced once by ``hinf_casadi.lft.balance_states`` (not the code under test).
    """
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    p = np.linalg.eigvals(A)
    mags = np.abs(p[np.abs(p) > 0])
    w = np.logspace(np.log10(mags.min()) - 3, np.log10(mags.max()) + 3, points)
    w = np.unique(np.concatenate([[0.0], w, np.abs(p), np.abs(p.imag)]))
    s = _sigma(sys, w)
    best = max(float(s.max()), float(np.linalg.norm(D, 2)))
    Ab, Bb, Cb, _ = balance_states(A, B, C)
    eye = np.eye(A.shape[0])

    def sig(t):
        G = Cb @ np.linalg.solve(1j * math.exp(t) * eye - Ab, Bb) + D
        return float(np.linalg.svd(G, compute_uv=False)[0])

    inner = np.flatnonzero((s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:])) + 1
    for i in inner[np.argsort(s[inner])[::-1][:6]]:
        lo, hi = max(w[i - 1], 1e-300), w[i + 1]
        best = max(best, _golden_max(sig, math.log(lo), math.log(hi)))
    return best


def modal_system(rng, freqs, zetas, m, p, d_scale=0.0, mix=0.0):
    """Stable modal realization (one 2x2 block per mode), optionally mixed by a similarity."""
    A = block_diag(*[np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
                     for w, z in zip(freqs, zetas, strict=True)])
    n = A.shape[0]
    B = rng.standard_normal((n, m))
    B[1::2] *= np.asarray(freqs)[:, None] ** 2  # unit-order static gain per mode
    C = rng.standard_normal((p, n))
    D = d_scale * rng.standard_normal((p, m))
    if mix:
        T = np.diag(10.0 ** rng.uniform(-mix, mix, n)) @ (np.eye(n) + 0.3 * rng.standard_normal(
            (n, n)))
        Ti = np.linalg.inv(T)
        A, B, C = Ti @ A @ T, Ti @ B, C @ T
    return ct.ss(A, B, C, D)


def random_stable(rng, n, m, p, with_d=True):
    """Seeded random stable system: random real and complex poles, random similarity."""
    blocks, k = [], 0
    while k < n:
        if n - k >= 2 and rng.random() < 0.6:
            wn = 10.0 ** rng.uniform(-1, 1)
            z = 10.0 ** rng.uniform(-2, 0)
            blocks.append(np.array([[-z * wn, wn * math.sqrt(max(1 - z * z, 0.0))],
                                    [-wn * math.sqrt(max(1 - z * z, 0.0)), -z * wn]]))
            k += 2
        else:
            blocks.append(np.array([[-(10.0 ** rng.uniform(-1, 1))]]))
            k += 1
    A = block_diag(*blocks)
    T = np.eye(n) + 0.4 * rng.standard_normal((n, n)) / math.sqrt(n)
    A = np.linalg.solve(T, A @ T)
    B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
    D = rng.standard_normal((p, m)) if with_d else np.zeros((p, m))
    return ct.ss(A, B, C, D)


def exact_sigma(sys, w):
    """sigma_max(G(j w)) with G formed in exact rational arithmetic from the float matrices."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    N = 2 * n
    # real form [[-A, -w I], [w I, -A]] [Xr; Xi] = [B; 0]
    M = [[Fraction(0)] * (N + m) for _ in range(N)]
    fw = Fraction(float(w))
    for i in range(n):
        for j in range(n):
            a = Fraction(float(A[i, j]))
            M[i][j] = -a
            M[n + i][n + j] = -a
        M[i][n + i] = -fw
        M[n + i][i] = fw
        for k in range(m):
            M[i][N + k] = Fraction(float(B[i, k]))
    for c in range(N):
        piv = next(r for r in range(c, N) if M[r][c] != 0)
        M[c], M[piv] = M[piv], M[c]
        pc = M[c][c]
        M[c] = [x / pc for x in M[c]]
        for r in range(N):
            if r != c and M[r][c] != 0:
                fac = M[r][c]
                M[r] = [a - fac * b for a, b in zip(M[r], M[c], strict=True)]
    G = np.empty((p, m), dtype=complex)
    for i in range(p):
        for k in range(m):
            re = sum(Fraction(float(C[i, j])) * M[j][N + k] for j in range(n))
            im = sum(Fraction(float(C[i, j])) * M[n + j][N + k] for j in range(n))
            G[i, k] = complex(float(re + Fraction(float(D[i, k]))), float(im))
    return float(np.linalg.svd(G, compute_uv=False)[0])


def check_certificate(sys, cert, rtol=RTOL):
    """Invariants every certified result must satisfy."""
    assert cert.certified, cert.message
    assert cert.stable
    assert cert.lower <= cert.value <= cert.upper <= (1.0 + rtol) * cert.value
    # the value is attained at omega_peak (independent evaluator)
    if math.isfinite(cert.omega_peak):
        attained = float(_sigma(sys, [cert.omega_peak])[0])
        assert attained == pytest.approx(cert.value, rel=1e-9)
    else:
        sd = float(np.linalg.norm(np.asarray(sys.D, dtype=float), 2))
        assert cert.value == pytest.approx(sd, rel=1e-12)


# --------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("zeta", [0.3, 1e-2, 1e-4, 1e-6])
@pytest.mark.parametrize("wn", [1e-3, 1.0, 2.0 * math.pi * 146.0, 1e5])
def test_second_order_peak_matches_closed_form(zeta, wn):
    sys = ct.ss([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]], [[0.0], [wn * wn]], [[1.0, 0.0]],
                [[0.0]])
    cert = hinf_norm_certificate(sys)
    exact = 1.0 / (2.0 * zeta * math.sqrt(1.0 - zeta * zeta))
    assert cert.value == pytest.approx(exact, rel=RTOL)
    assert exact <= cert.upper * (1 + 1e-12)
    # the peak is narrow (relative width ~ zeta): locate it well inside it
    w_r = wn * math.sqrt(1.0 - 2.0 * zeta * zeta)
    assert abs(cert.omega_peak - w_r) <= 1e-3 * zeta * wn
    check_certificate(sys, cert)


def test_overdamped_peak_at_dc():
    sys = ct.ss([[0.0, 1.0], [-1.0, -1.8]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    gamma, w = hc.hinf_norm(sys)
    assert gamma == pytest.approx(1.0, rel=1e-12)
    assert w == pytest.approx(0.0, abs=1e-6)


def test_peak_at_infinity_high_pass():
    sys = ct.ss(ct.tf([2.0, 1.0], [1.0, 1.0]))  # |G| rises monotonically to 2
    gamma, w = hc.hinf_norm(sys)
    assert gamma == pytest.approx(2.0, rel=1e-12)
    assert w == math.inf


def test_all_pass_has_unit_norm():
    sys = ct.ss(ct.tf([1.0, -3.0], [1.0, 3.0]) * ct.tf([1.0, -0.5, 2.0], [1.0, 0.5, 2.0]))
    cert = hinf_norm_certificate(sys)
    assert cert.value == pytest.approx(1.0, rel=1e-12)
    check_certificate(sys, cert)


def test_static_gain():
    D = np.array([[1.0, 2.0], [0.5, -1.0], [3.0, 0.0]])
    sys = ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((3, 0)), D)
    gamma, w = hc.hinf_norm(sys)
    assert gamma == pytest.approx(np.linalg.svd(D, compute_uv=False)[0], rel=1e-14)
    assert w == 0.0


def test_zero_system():
    sys = ct.ss([[-1.0, 0.0], [0.0, -2.0]], np.zeros((2, 1)), [[1.0, 1.0]], [[0.0]])
    assert hc.hinf_norm(sys) == (0.0, 0.0)


# --------------------------------------------------------------------------- stability


@pytest.mark.parametrize(
    "A",
    [
        [[0.5]],  # unstable real pole
        [[0.0]],  # integrator: marginal
        [[0.0, 1.0], [-4.0, 0.0]],  # undamped oscillator: marginal
        [[-1.0, 0.0], [0.0, 1e-3]],  # slow unstable pole next to a fast stable one
    ],
)
def test_unstable_or_marginal_is_infinite(A):
    n = len(A)
    sys = ct.ss(A, np.ones((n, 1)), np.ones((1, n)), [[0.0]])
    gamma, w = hc.hinf_norm(sys)
    assert gamma == math.inf
    assert math.isnan(w)
    cert = hinf_norm_certificate(sys)
    assert not cert.stable and cert.spectral_abscissa >= 0.0


def test_hidden_unstable_mode_counts():
    # unstable mode uncontrollable from the input: internal instability -> inf (documented)
    sys = ct.ss([[-1.0, 0.0], [0.0, 2.0]], [[1.0], [0.0]], [[1.0, 1.0]], [[0.0]])
    assert hc.hinf_norm(sys)[0] == math.inf


def test_lightly_damped_stable_is_finite():
    # damping ratio 1e-9: Re p / |p| = -1e-9, far above the 1e-12 relative tolerance
    z, wn = 1e-9, 1.0
    sys = ct.ss([[0.0, 1.0], [-wn * wn, -2 * z * wn]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    gamma, _ = hc.hinf_norm(sys)
    assert gamma == pytest.approx(1.0 / (2 * z), rel=1e-6)


# --------------------------------------------------------------------------- random systems


@pytest.mark.parametrize("seed", range(24))
def test_random_systems_match_ab13dd_and_sweep(seed):
    rng = np.random.default_rng(1000 + seed)
    n, m, p = int(rng.integers(1, 11)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
    sys = random_stable(rng, n, m, p, with_d=bool(seed % 2))
    cert = hinf_norm_certificate(sys)
    check_certificate(sys, cert)
    ref = ct.norm(sys, "inf", tol=1e-10)
    assert cert.value == pytest.approx(ref, rel=RTOL)
    sw = sweep_norm(sys)
    # nothing the sweep finds may exceed the certified upper bound; it finds the peak
    assert sw <= cert.upper * (1.0 + 1e-10)
    assert cert.value == pytest.approx(sw, rel=1e-5)


# Seeds (found by search) for which sigma_max at the pole frequencies, polished by a
# local search, misses the true norm by 2.4-9.7 %: only the level test gets these right.
@pytest.mark.parametrize("seed", [121, 1795, 671, 631, 2663, 591])
def test_level_test_is_decisive(seed):
    rng = np.random.default_rng(seed)
    n, m, p = int(rng.integers(2, 11)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
    sys = random_stable(rng, n, m, p, with_d=bool(seed % 2))
    cert = hinf_norm_certificate(sys)
    check_certificate(sys, cert)
    assert cert.value == pytest.approx(ct.norm(sys, "inf", tol=1e-10), rel=RTOL)
    assert cert.value == pytest.approx(sweep_norm(sys), rel=1e-5)


def test_hamiltonian_crossings_closed_form():
    """Imaginary eigenvalues of H(g) are exactly where |G(jw)| = g (second-order system)."""
    from hinf_casadi.norms import _hamiltonian_eigs

    zeta, g = 0.05, 4.0  # peak ~10.01 > g > |G(0)| = 1: two crossings
    A = np.array([[0.0, 1.0], [-1.0, -2 * zeta]])
    B, C, D = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    lam = _hamiltonian_eigs(A, B, C, D, g)
    on_axis = np.sort(np.abs(lam[np.abs(lam.real) <= 1e-9 * np.abs(lam)].imag))
    # (1 - x)^2 + 4 zeta^2 x = 1 / g^2 with x = w^2
    b = 1 - 2 * zeta**2
    x = b + np.array([-1.0, 1.0]) * math.sqrt(b * b - 1 + 1 / g**2)
    expected = np.sqrt(x)
    assert np.allclose(np.unique(np.round(on_axis, 12)), expected, rtol=1e-10)


@pytest.mark.parametrize("seed", range(3))
def test_hamiltonian_crossings_mimo_with_feedthrough(seed):
    """For sigma_max(D) < g < ||G||, every imaginary eigenvalue j w of H(g) has sigma(jw) = g."""
    from hinf_casadi.norms import _hamiltonian_eigs

    rng = np.random.default_rng(300 + seed)
    sys = random_stable(rng, 6, 2, 3)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    norm = ct.norm(sys, "inf", tol=1e-12)
    sd = np.linalg.norm(D, 2)
    g = sd + 0.7 * (norm - sd)
    lam = _hamiltonian_eigs(A, B, C, D, g)
    w = np.abs(lam[np.abs(lam.real) <= 1e-8 * np.maximum(np.abs(lam), 1.0)].imag)
    assert w.size >= 2
    # at a crossing some singular value (not necessarily the largest) equals g
    sv = np.linalg.svd(hc.lft.frf(sys, w), compute_uv=False)
    assert np.all(np.min(np.abs(sv - g), axis=1) <= 1e-7 * g)


@pytest.mark.parametrize("seed", range(4))
def test_lightly_damped_mimo(seed):
    rng = np.random.default_rng(2000 + seed)
    freqs = [1.0, 3.7, 12.0, 60.0]
    zetas = [1e-4, 3e-3, 1e-5, 2e-2]
    sys = modal_system(rng, freqs, zetas, m=2, p=3, d_scale=0.5)
    cert = hinf_norm_certificate(sys)
    check_certificate(sys, cert)
    assert cert.value == pytest.approx(ct.norm(sys, "inf", tol=1e-12), rel=RTOL)


@pytest.mark.parametrize(("seed", "mix"), [(0, 0.5), (1, 1.0)])
def test_zeta_1e8_where_ab13dd_fails(seed, mix):
    """A mode with damping ratio 1e-8 in a mixed (non-modal) MIMO realization with D != 0.

    AB13DD (``control.linfnorm``, tol 1e-10) returns values that differ from the exact
    sigma_max at its own peak frequency by 4e-5 (seed 0) and 2e-4 (seed 1) on this machine
    (slycot 0.6); it is not asserted, only recorded in ``benchmarks/bench_norm.py``.
    hinf_norm must stay certified here: its value is the exact (rational arithmetic)
    sigma_max at its peak to 1e-7, and nothing AB13DD found lies above its upper bound.
    """
    rng = np.random.default_rng(seed)
    sys = modal_system(rng, [1.0, 3.7, 12.0, 60.0], [1e-4, 1e-8, 1e-5, 2e-2], m=2, p=3,
                       d_scale=0.5, mix=mix)
    cert = hinf_norm_certificate(sys)
    assert cert.certified, cert.message
    assert cert.lower <= cert.value <= cert.upper <= (1.0 + RTOL) * cert.value
    assert abs(cert.omega_peak - 3.7) <= 1e-3 * 1e-8 * 3.7        # inside the 1e-8 wide peak
    assert exact_sigma(sys, cert.omega_peak) == pytest.approx(cert.value, rel=1e-7)
    _, w_ab = ct.linfnorm(sys)
    assert exact_sigma(sys, float(w_ab)) <= cert.upper * (1.0 + 1e-12)
    # the peak of a 1e-8 damped mode, by the test's own golden-section search on the exact
    # value around the resonance, stays within the certified bracket
    peak = _golden_max(lambda w: exact_sigma(sys, w), 3.7 * (1 - 3e-8), 3.7 * (1 + 3e-8),
                       iters=30)
    assert peak <= cert.upper * (1.0 + 1e-12)
    assert peak <= cert.value * (1.0 + RTOL)


def test_stiff_six_decades():
    rng = np.random.default_rng(7)
    freqs = np.logspace(-1, 5, 6)
    sys = modal_system(rng, freqs, [0.05, 1e-3, 0.2, 1e-4, 0.01, 0.3], m=2, p=3)
    cert = hinf_norm_certificate(sys)
    check_certificate(sys, cert)
    assert cert.value == pytest.approx(ct.norm(sys, "inf", tol=1e-12), rel=RTOL)


@pytest.mark.parametrize("eps", [1e-4, 1e-7, 1e-10])
def test_near_pole_zero_cancellation(eps):
    # (s + 1 + eps)/(s + 1) times a zeta = 0.005 resonance: tends to the resonance alone
    zeta = 0.005
    res = ct.ss([[0.0, 1.0], [-1.0, -2 * zeta]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    near = ct.ss([[-1.0]], [[1.0]], [[eps]], [[1.0]])
    sys = ct.series(near, res)
    cert = hinf_norm_certificate(sys)
    check_certificate(sys, cert)
    assert cert.value == pytest.approx(ct.norm(sys, "inf", tol=1e-12), rel=RTOL)
    peak = 1.0 / (2 * zeta * math.sqrt(1 - zeta * zeta))
    assert cert.value == pytest.approx(peak, rel=2 * eps + RTOL)


def test_mimo_with_dominant_feedthrough():
    rng = np.random.default_rng(11)
    sys = modal_system(rng, [2.0, 30.0], [0.2, 0.3], m=3, p=2, d_scale=1e5)
    cert = hinf_norm_certificate(sys)
    check_certificate(sys, cert)
    assert cert.value == pytest.approx(ct.norm(sys, "inf", tol=1e-12), rel=RTOL)


# --------------------------------------------------------------------------- invariances


@pytest.mark.parametrize("a", [1e-4, 0.37, 1.0, 1e4])
def test_time_scaling_invariance(a):
    """G(s / a) has the same norm, with the peak frequency multiplied by a."""
    rng = np.random.default_rng(3)
    sys = random_stable(rng, 6, 2, 2)
    g0, w0 = hc.hinf_norm(sys)
    scaled = ct.ss(a * np.asarray(sys.A), a * np.asarray(sys.B), sys.C, sys.D)
    g1, w1 = hc.hinf_norm(scaled)
    assert g1 == pytest.approx(g0, rel=RTOL)
    if math.isfinite(w0) and w0 > 0:
        assert w1 == pytest.approx(a * w0, rel=1e-4)


def test_gain_homogeneity_and_submultiplicativity():
    rng = np.random.default_rng(5)
    G1, G2 = random_stable(rng, 4, 2, 2), random_stable(rng, 5, 2, 2)
    g1, g2 = hc.hinf_norm(G1)[0], hc.hinf_norm(G2)[0]
    assert hc.hinf_norm(-3.5 * G1)[0] == pytest.approx(3.5 * g1, rel=RTOL)
    assert hc.hinf_norm(ct.series(G1, G2))[0] <= g1 * g2 * (1 + RTOL)
    assert hc.hinf_norm(ct.parallel(G1, G2))[0] <= (g1 + g2) * (1 + RTOL)


def test_rtol_controls_the_bracket():
    rng = np.random.default_rng(9)
    sys = random_stable(rng, 8, 2, 3)
    ref = ct.norm(sys, "inf", tol=1e-12)
    for rtol in (1e-2, 1e-4, 1e-9):
        cert = hinf_norm_certificate(sys, rtol=rtol)
        assert cert.certified
        assert cert.lower <= ref * (1 + 1e-9)
        assert ref <= cert.upper * (1 + 1e-9)
        assert cert.upper <= (1 + rtol) * cert.value


# --------------------------------------------------------------------------- the paper's loops


@pytest.fixture(scope="module")
def paper_loop(plant2):
    """Controller 2 plant, scaled, SB10AD (job=1) controller mapped back, closed loop."""
    scaled, scaling = hc.scaling.scale_plant(plant2, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
    S = scaled.system
    out = slycot.sb10ad(S.nstates, S.ninputs, S.noutputs, 1, 1, 1e5, np.asarray(S.A),
                        np.asarray(S.B), np.asarray(S.C), np.asarray(S.D), job=1)
    K_scaled = ct.ss(*out[1:5])
    K = scaling.controller_to_original(K_scaled)
    return plant2.closed_loop(K), scaled.closed_loop(K_scaled)


def test_paper_closed_loop(paper_loop):
    cl, _ = paper_loop
    assert cl.nstates == 16
    cert = hinf_norm_certificate(cl)
    check_certificate(cl, cert)
    assert 1e4 < cert.value < 1e5
    assert cert.value == pytest.approx(ct.norm(cl, "inf", tol=1e-12), rel=RTOL)
    # attained value confirmed in exact rational arithmetic on the given matrices
    assert exact_sigma(cl, cert.omega_peak) == pytest.approx(cert.value, rel=1e-10)
    # nothing above the certified bound on a dense sweep
    assert sweep_norm(cl) <= cert.upper * (1 + 1e-10)


def test_paper_loop_scaling_invariance(paper_loop):
    """||F_l(G, K)|| = ||F_l(G~, K~)|| (the scaled loop is G's loop with time scaled)."""
    cl, cl_scaled = paper_loop
    g, w = hc.hinf_norm(cl)
    gs, ws = hc.hinf_norm(cl_scaled)
    assert gs == pytest.approx(g, rel=RTOL)


def test_paper_open_loop_plant_channel(plant2):
    """The stable w -> z_1 channel of the Controller 2 plant against AB13DD."""
    S = plant2.system
    sub = ct.ss(S.A, np.asarray(S.B)[:, :-1], np.asarray(S.C)[:-1], np.asarray(S.D)[:-1, :-1])
    if np.max(np.linalg.eigvals(np.asarray(S.A)).real) >= 0:
        pytest.skip("plant not stable")
    cert = hinf_norm_certificate(sub)
    check_certificate(sub, cert)
    assert cert.value == pytest.approx(ct.norm(sub, "inf", tol=1e-12), rel=RTOL)


# --------------------------------------------------------------------------- ill-conditioned


@pytest.mark.skipif(np.finfo(np.longdouble).eps >= np.finfo(float).eps,
                    reason="needs extended-precision longdouble for the accuracy check")
def test_ill_conditioned_realization_is_not_certified():
    """A realization mixed by a similarity with cond ~1e8: doubles cannot evaluate G(jw)."""
    rng = np.random.default_rng(4)
    sys = modal_system(rng, [131.9, 838.8, 2.65e5, 2.75e5], [0.01, 0.02, 0.05, 0.1], m=2, p=4,
                       d_scale=1e4, mix=2)
    cert = hinf_norm_certificate(sys)
    assert cert.stable
    assert not cert.certified
    assert cert.evaluation_error > 0.25 * RTOL or cert.plain_error > 1e-3
    with pytest.raises(hc.CertificateError, match="NOT certified"):
        hc.hinf_norm(sys)
    # the reported estimate is still close to the exact value at its frequency
    assert exact_sigma(sys, cert.omega_peak) == pytest.approx(cert.value, rel=1e-3)


# --------------------------------------------------------------------------- input checks


def test_transfer_function_accepted():
    gamma, _ = hc.hinf_norm(ct.tf([1.0], [1.0, 0.2, 1.0]))
    assert gamma == pytest.approx(1.0 / (0.2 * math.sqrt(0.99)), rel=RTOL)


def test_discrete_time_rejected():
    with pytest.raises(hc.ParameterError, match="continuous-time"):
        hc.hinf_norm(ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], dt=0.1))


@pytest.mark.parametrize("rtol", [0.0, -1e-6, 0.5, 1e-13, math.nan, "1e-6"])
def test_bad_rtol(rtol):
    with pytest.raises(hc.ParameterError, match="rtol"):
        hc.hinf_norm(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), rtol=rtol)


@pytest.mark.parametrize("max_iter", [0, -2, 1.5, True])
def test_bad_max_iter(max_iter):
    with pytest.raises(hc.ParameterError, match="max_iter"):
        hinf_norm_certificate(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), max_iter=max_iter)


def test_wrong_type():
    with pytest.raises(TypeError, match="StateSpace"):
        hc.hinf_norm(np.eye(2))


def test_certificate_is_frozen():
    cert = hinf_norm_certificate(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]))
    with pytest.raises(dataclasses.FrozenInstanceError):
        cert.value = 0.0  # type: ignore[misc]
    assert cert.value == pytest.approx(1.0, rel=1e-12)


def test_interior_peak_just_above_the_feedthrough_is_not_missed():
    """A loop (found by the static-gain polish) whose peak, 4e-4 above sigma_max(D), sat
    between the pole magnitudes: the first level test, 5e-10 above sigma_max(D), met an
    ill-conditioned Hamiltonian that lost the crossings, and 'certified' sigma_max(D)."""
    A = [
        [-2.204234328538642, 0.6654972734196074, 0.2168777709661387, 0.5091256807360437,
         1.117881954972638],
        [-0.9196787914240778, -1.9723813906319336, -1.328120939455477, 0.5543600344503337,
         2.217554644641637],
        [-0.1819066926581243, 0.3992980221930444, -3.6544948586858865, 0.12260443716062099,
         -0.9826215482301454],
        [1.733926678637684, 0.7335666860955529, 1.4050082831440025, -2.745575292287505,
         -1.3177131255977916],
        [0.24345503061733192, -0.6295493530261008, -0.7588595671175664, -0.47505215559818254,
         -2.9125132821111865],
    ]
    B = [
        [-0.8745716524041565, -0.8322282851708838],
        [-1.5475497719853657, 0.826225387695263],
        [-1.4295301599502988, -0.30365017727101207],
        [-0.39176376261402246, 0.5501882466762544],
        [-0.7333361250191772, 0.6756073190259847],
    ]
    C = [
        [0.5838318584912014, -0.2833538546289165, -2.4413675180356718, 0.7123854778750033,
         2.402891024613723],
        [-0.3711796881675819, 0.4581050568751045, 0.9350018133198984, -0.42587281064413757,
         1.4403617998570484],
    ]
    D = [
        [-0.2609340460526073, -0.4773706465424806],
        [0.0342943535504449, -0.1980766928312108],
    ]
    sys = ct.ss(np.array(A), np.array(B), np.array(C), np.array(D))
    w = np.logspace(-2, 2, 4001)
    grid_max = float(_sigma(sys, w).max())
    assert grid_max > 1.0003 * np.linalg.norm(np.array(D), 2)       # the interior peak
    for rtol in (1e-9, 1e-6, 1e-3):
        cert = hinf_norm_certificate(sys, rtol)
        assert cert.certified
        assert cert.upper >= grid_max * (1 - 1e-12)          # the bracket holds the peak
        assert cert.upper <= cert.value * (1 + rtol)
        if rtol < 1e-4:                                      # fine enough to see the peak
            assert cert.value >= grid_max * (1 - 1e-6)
            assert float(_sigma(sys, [cert.omega_peak])[0]) == pytest.approx(cert.value,
                                                                              rel=1e-9)


# --------------------------------------------------------------------------- AB13DD's start


@pytest.mark.parametrize("seed", range(6))
def test_ab13dd_start_agrees_with_the_search(seed):
    """Both starts certify, and the two certified brackets overlap (they bound one norm)."""
    rng = np.random.default_rng(4200 + seed)
    n, m, p = (3, 8, 13, 6, 10, 16)[seed], 1 + seed % 3, 1 + (seed + 1) % 3
    sys = random_stable(rng, n, m, p, with_d=seed % 2 == 0)
    a = hinf_norm_certificate(sys, ab13dd_start=True)
    b = hinf_norm_certificate(sys)
    assert a.certified and b.certified, (a.message, b.message)
    assert b.path == "search"
    assert a.path in ("ab13dd", "ab13dd+tests", "search")
    assert a.value <= b.upper and b.value <= a.upper
    assert a.value == pytest.approx(b.value, rel=RTOL)
    check_certificate(sys, a)
    # the value is attained where it is reported
    assert float(_sigma(sys, [a.omega_peak])[0]) == pytest.approx(a.value, rel=1e-9)


def test_ab13dd_start_is_used_on_a_regular_system():
    sys = random_stable(np.random.default_rng(4300), 8, 2, 3)
    cert = hinf_norm_certificate(sys, ab13dd_start=True)
    assert cert.certified and cert.path == "ab13dd" and cert.iterations == 1


def _fake_ab13dd(factor):
    """The real slycot AB13DD with its peak frequency multiplied by ``factor``."""
    real = hc.norms._slicot

    class Fake:
        @staticmethod
        def ab13dd(*args):
            fpeak, gpeak, info = real.ab13dd(*args)
            return np.array([fpeak[0] * factor, fpeak[1]]), gpeak, info

    return Fake


def test_a_wrong_ab13dd_peak_still_gives_the_certified_norm(monkeypatch):
    """AB13DD's peak moved to where sigma_max is ~1 % low: the level tests find it out."""
    sys = ct.tf([1.0], [1.0, 0.2, 1.0])          # peak 1 / (2 zeta sqrt(1 - zeta^2)) at w_r
    zeta = 0.1
    exact = 1.0 / (2 * zeta * math.sqrt(1 - zeta * zeta))
    w_r = math.sqrt(1 - 2 * zeta * zeta)
    factor = 1.011                               # sigma_max there: 1 % below the peak
    low = float(_sigma(ct.ss(sys), [w_r * factor])[0])
    assert 0.985 * exact < low < 0.995 * exact
    monkeypatch.setattr(hc.norms, "_slicot", _fake_ab13dd(factor))
    cert = hinf_norm_certificate(sys, ab13dd_start=True)
    assert cert.certified, cert.message
    assert cert.path in ("ab13dd+tests", "search")
    assert cert.iterations >= 2                  # the first test found the crossing
    assert cert.value == pytest.approx(exact, rel=RTOL)
    assert cert.value <= exact * (1 + 1e-12) <= cert.upper * (1 + 1e-12)


@pytest.mark.parametrize("broken", ["raises", "info", "infinite"])
def test_a_failing_ab13dd_falls_back_to_the_search(monkeypatch, broken):
    class Fake:
        @staticmethod
        def ab13dd(*args):
            if broken == "raises":
                raise ValueError("AB13DD failed")
            return np.array([1.0, 0.0 if broken == "infinite" else 1.0]), np.ones(2), \
                (2 if broken == "info" else 0)

    sys = random_stable(np.random.default_rng(4400), 6, 2, 2)
    ref = hinf_norm_certificate(sys)
    monkeypatch.setattr(hc.norms, "_slicot", Fake)
    cert = hinf_norm_certificate(sys, ab13dd_start=True)
    assert cert.certified and cert.path == "search"
    assert cert.value == pytest.approx(ref.value, rel=1e-12)


def test_zeta_1e8_with_ab13dd_start():
    """Where AB13DD's own value is 2e-4 low (seed 1, see the test above), its start keeps
    the certified, exact value."""
    sys = modal_system(np.random.default_rng(1), [1.0, 3.7, 12.0, 60.0],
                       [1e-4, 1e-8, 1e-5, 2e-2], m=2, p=3, d_scale=0.5, mix=1.0)
    ref = hinf_norm_certificate(sys)
    cert = hinf_norm_certificate(sys, ab13dd_start=True)
    assert cert.certified, cert.message
    assert cert.value <= ref.upper and ref.value <= cert.upper
    assert abs(cert.omega_peak - 3.7) <= 1e-3 * 1e-8 * 3.7
    assert exact_sigma(sys, cert.omega_peak) == pytest.approx(cert.value, rel=1e-7)


@pytest.mark.parametrize("bad", [1, None, "yes"])
def test_bad_ab13dd_start(bad):
    with pytest.raises(hc.ParameterError, match="ab13dd_start"):
        hinf_norm_certificate(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), ab13dd_start=bad)


def test_paths_of_trivial_systems():
    assert hinf_norm_certificate(ct.ss([], [], [], [[2.0]]), ab13dd_start=True).path == "none"
    unstable = ct.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]])
    assert hinf_norm_certificate(unstable, ab13dd_start=True).path == "none"
    assert hinf_norm_certificate(unstable, ab13dd_start=True).value == math.inf


def test_ab13dd_start_keeps_no_state_between_calls(monkeypatch):
    """AB13DD gets the same initial estimate (w = 0) on every call: its wrapper writes the
    peak into the FPEAK array it is given, which must not carry over to the next system."""
    real, seen = hc.norms._slicot, []

    class Spy:
        @staticmethod
        def ab13dd(*args):
            seen.append(np.array(args[7], dtype=float))
            return real.ab13dd(*args)

    monkeypatch.setattr(hc.norms, "_slicot", Spy)
    sys = random_stable(np.random.default_rng(4500), 7, 2, 2)
    first = hinf_norm_certificate(sys, ab13dd_start=True)
    hinf_norm_certificate(ct.tf([1.0], [1.0, 0.02, 1.0]), ab13dd_start=True)
    again = hinf_norm_certificate(sys, ab13dd_start=True)
    assert len(seen) == 3 and all(np.array_equal(f, [0.0, 1.0]) for f in seen)
    assert (again.value, again.omega_peak) == (first.value, first.omega_peak)
