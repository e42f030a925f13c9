"""Robustness over the actuator box (eq 10): exact margin, grid, performance map, errors."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import slycot
from scipy import optimize

import hinf_casadi as hc
from hinf_casadi.lft import as_controller, controller_matrices
from hinf_casadi.plant import GeneralizedPlant
from hinf_casadi.robust import check as rob
from hinf_casadi.robust.loop import build_affine_loop, loop_arrays
from hinf_casadi.robust.performance import perf_direct
from hinf_casadi.scaling import scale_plant

# ----------------------------------------------------------------------------- helpers


def _sb10ad(plant, job, gamma0):
    """Riccati controller of the scaled plant, mapped back (as the brief prescribes)."""
    gs, sc = scale_plant(plant, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
    s = gs.system
    A, B, C, D = (np.asarray(M, dtype=float) for M in (s.A, s.B, s.C, s.D))
    out = slycot.sb10ad(A.shape[0], B.shape[1], C.shape[0], 1, 1, gamma0, A, B, C, D, job=job)
    return sc.controller_to_original(ct.ss(*out[1:5]))


@pytest.fixture(scope="session")
def k2(plant2):
    """Controller 2 (Riccati, gamma = 2e4): robustly stable for +-50 % (paper Table 2)."""
    return _sb10ad(plant2, job=4, gamma0=2e4)


@pytest.fixture(scope="session")
def k1(plant1):
    """Controller 1 designed without uncertainty (regularized by 0.1 measurement noise)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (plant1.system.A, plant1.system.B,
                                                         plant1.system.C, plant1.system.D))
    B = np.hstack([B[:, :1], np.zeros((4, 1)), B[:, 1:]])
    D = np.hstack([D[:, :1], np.array([[0.0], [0.0], [0.1]]), D[:, 1:]])
    g = GeneralizedPlant(ct.ss(A, B, C, D), 1, 1)
    return _sb10ad(g, job=1, gamma0=1e5)


def _direct_poles(K, act, unc, dk, dc, vs=None, structure=None):
    """Closed-loop poles from the models and lft.lower_lft (independent of robustness.py)."""
    a = hc.ProofMassActuator(act.mass, act.stiffness + dk * unc.stiffness,
                             act.damping + dc * unc.damping)
    if structure is None:
        G = hc.models.vco_state_space(a, vs)
        A, B, C, D = G.A, G.B, np.asarray(G.C)[4:5], np.asarray(G.D)[4:5]
    else:
        G = hc.actual_system(structure, a)
        A, B, C, D = G.A, G.B, G.C, G.D
    P = GeneralizedPlant(ct.ss(A, B, np.vstack([C, C]), np.vstack([D, D])), 1, 1)
    return np.linalg.eigvals(np.asarray(P.closed_loop(K).A, dtype=float))


def _loop(K, act, unc, vs=None, structure=None, box=1.0):
    """The verified rank-one loop robustness() builds internally (private API)."""
    Km = controller_matrices(as_controller(K))

    def model(dk, dc):
        a = rob._actuator_at(act, unc, dk, dc)
        if structure is None:
            G = hc.models.vco_state_space(a, vs)
            return loop_arrays(G.A, G.B, np.asarray(G.C)[4:5], np.asarray(G.D)[4:5], Km)
        G = hc.actual_system(structure, a)
        return loop_arrays(G.A, G.B, G.C, G.D, Km)

    return build_affine_loop(model, box)


def _maxre(loop, dk, dc):
    return np.linalg.eigvals(loop.matrices(dk, dc)).real.max(axis=-1)


def _perimeter(u):
    """Point on the boundary of [-1, 1]^2 for u in [0, 8) (counter-clockwise from (1, -1))."""
    u = np.mod(u, 8.0)
    side = np.floor(u / 2).astype(int)
    t = u - 2 * side - 1.0
    x = np.choose(side, [np.ones_like(t), -t, -np.ones_like(t), t])
    y = np.choose(side, [t, np.ones_like(t), -t, -np.ones_like(t)])
    return np.stack([x, y], axis=-1)


def _first_unstable(loop, d, tmax, nt=80, iters=45):
    """Smallest t with A(t d) unstable along each ray d (scan, then bisection)."""
    d = np.atleast_2d(d)
    ts = np.linspace(0.0, tmax, nt + 1)[1:]
    un = _maxre(loop, d[:, :1] * ts, d[:, 1:] * ts) > 0
    has = un.any(axis=1)
    first = np.argmax(un, axis=1)
    lo = np.where(first > 0, ts[np.maximum(first - 1, 0)], 0.0)
    hi = ts[first]
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        u = _maxre(loop, d[:, 0] * mid, d[:, 1] * mid) > 0
        hi = np.where(u, mid, hi)
        lo = np.where(u, lo, mid)
    return np.where(has, hi, np.inf)


def _brute_margin(loop, tmax, n_dirs=400):
    """alpha* by brute force: first instability along rays, densest ray refined by Brent."""
    u = np.arange(n_dirs) * 8.0 / n_dirs
    t = _first_unstable(loop, _perimeter(u), tmax)
    i = int(np.argmin(t))
    if not np.isfinite(t[i]):
        return math.inf
    h = 8.0 / n_dirs
    r = optimize.minimize_scalar(lambda x: _first_unstable(loop, _perimeter(np.array([x])),
                                                           tmax)[0],
                                 bounds=(u[i] - h, u[i] + h), method="bounded",
                                 options={"xatol": 1e-9})
    return float(min(t[i], r.fun))


def _random_controller(rng):
    order = int(rng.integers(0, 4))
    poles = -(10.0 ** rng.uniform(1.5, 4.0, order))
    zeros = -(10.0 ** rng.uniform(1.0, 4.0, max(order - 1, 0)))
    tf = ct.tf(np.poly(zeros) if zeros.size else [1.0], np.poly(poles) if poles.size else [1.0])
    K = ct.ss(tf) if order else ct.ss([], [], [], [[1.0]])
    # scale the gain so that |K(j w)| ~ 10^U(-6, -4) near 100 Hz (loop gain ~ 1e5 |K|)
    g0 = abs(np.asarray(ct.frequency_response(K, [2 * np.pi * 100]).complex).ravel()[0])
    g = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-6.0, -4.0) / g0
    return ct.ss(K.A, K.B, g * np.asarray(K.C), g * np.asarray(K.D))


def _random_structure(rng):
    if rng.random() < 0.5:
        m = rng.uniform(0.5, 3.0)
        k = 10.0 ** rng.uniform(5.0, 7.0)
        c = 2 * rng.uniform(0.002, 0.05) * math.sqrt(k * m)
        return hc.SDOFStructure(m, k, c)
    # two modes seen at the actuator point: a/f = sum_i s^2 / (m_i (s^2 + 2 z_i w_i s + w_i^2))
    G = None
    for _ in range(2):
        m = rng.uniform(0.5, 3.0)
        w = 2 * np.pi * 10.0 ** rng.uniform(1.8, 3.0)
        z = rng.uniform(0.002, 0.05)
        Gi = ct.tf([1.0 / m, 0.0, 0.0], [1.0, 2 * z * w, w * w])
        G = Gi if G is None else G + Gi
    return ct.ss(G)


def _random_case(rng, with_structure):
    """A random actuator/uncertainty/controller (/structure) with a stable nominal loop."""
    vs = hc.VirtualStructure.paper()
    for _ in range(200):
        base = hc.ProofMassActuator.paper()
        act = hc.ProofMassActuator(base.mass * rng.uniform(0.7, 1.4),
                                   base.stiffness * rng.uniform(0.7, 1.4),
                                   base.damping * rng.uniform(0.5, 2.0))
        unc = hc.ActuatorUncertainty.fraction(act, rng.uniform(0.2, 0.6), rng.uniform(0.2, 0.6))
        K = _random_controller(rng)
        st = _random_structure(rng) if with_structure else None
        loop = _loop(K, act, unc, vs=vs, structure=st)
        if loop.nominal_stable:
            return K, act, unc, vs, st, loop
    raise RuntimeError("no stable random case found")  # pragma: no cover


# ----------------------------------------------------------------------------- affine property


@pytest.mark.parametrize("with_structure", [False, True])
def test_characteristic_polynomial_is_affine(with_structure, rng, k2, actuator, vs, uncertainty):
    """det(sI - A(D)) from independently built loops is affine in D (eq 10) and equals
    det(sI - A_0)(1 - dk G_k - dc G_c)."""
    st = hc.SDOFStructure.paper() if with_structure else None
    loop = _loop(k2, actuator, uncertainty, vs=vs, structure=st)
    assert loop.verified
    assert loop.residual < 1e-12
    s = np.array([1j * 2 * np.pi * 28.0, 1j * 2 * np.pi * 146.0, -50.0 + 1j * 2e3, 3e3 + 0j])

    def closed_A(dk, dc):
        a = rob._actuator_at(actuator, uncertainty, dk, dc)
        if st is None:
            G = hc.models.vco_state_space(a, vs)
            A, B, C, D = G.A, G.B, np.asarray(G.C)[4:5], np.asarray(G.D)[4:5]
        else:
            G = hc.actual_system(st, a)
            A, B, C, D = G.A, G.B, G.C, G.D
        P = GeneralizedPlant(ct.ss(A, B, np.vstack([C, C]), np.vstack([D, D])), 1, 1)
        return np.asarray(P.closed_loop(k2).A, dtype=float)

    A0 = closed_A(0.0, 0.0)
    eye = np.eye(A0.shape[0])

    def ratio(dk, dc):
        """det(sI - A(D)) / det(sI - A_0) by slogdet of the direct loops (no coefficients)."""
        A = closed_A(dk, dc)
        out = []
        for si in s:
            s1, l1 = np.linalg.slogdet(si * eye - A)
            s0, l0 = np.linalg.slogdet(si * eye - A0)
            out.append(s1 / s0 * np.exp(l1 - l0))
        return np.array(out)

    # slogdet of the unbalanced stiff direct matrices is good to ~1e-8 relative here
    pts = rng.uniform(-1, 1, (3, 2))
    rs = [ratio(dk, dc) for dk, dc in pts]
    for (dk, dc), r in zip(pts, rs, strict=True):
        np.testing.assert_allclose(r, loop.char_ratio(dk, dc, s), rtol=1e-6)
    # affinity: p(D1 + t (D2 - D1)) = p(D1) + t (p(D2) - p(D1)) (shared nominal factor)
    for t in (0.5, -0.7, 1.9):
        np.testing.assert_allclose(ratio(*(pts[0] + t * (pts[1] - pts[0]))),
                                   rs[0] + t * (rs[1] - rs[0]), rtol=1e-6)


def test_rank_one_matrices_match_direct_models(rng, k2, actuator, vs, uncertainty):
    """The batched A(D) = A_0 + b g(D)^T has the spectrum of the directly built loop."""
    st = hc.SDOFStructure.paper()
    loop = _loop(k2, actuator, uncertainty, structure=st)
    for dk, dc in rng.uniform(-1.5, 1.5, (4, 2)):
        lam = np.sort_complex(np.linalg.eigvals(loop.matrices(dk, dc)))
        ref = np.sort_complex(_direct_poles(k2, actuator, uncertainty, dk, dc, structure=st))
        np.testing.assert_allclose(lam, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


# ----------------------------------------------------------------------------- exact margin


@pytest.mark.parametrize("case", range(4))
@pytest.mark.parametrize("with_structure", [False, True])
def test_margin_matches_brute_force(case, with_structure):
    """alpha* (zero exclusion) equals the first instability found along rays (eigenvalues)."""
    rng = np.random.default_rng(1000 * case + 7 * with_structure + 3)
    K, act, unc, vs, st, loop = _random_case(rng, with_structure)
    rep = hc.robustness(K, actuator=act, uncertainty=unc, structure=st, grid=5, vs=vs)
    assert rep.margin_exact
    tmax = min(2.5 * max(rep.margin, 0.05), 0.999 * act.stiffness / unc.stiffness)
    brute = _brute_margin(loop, tmax)
    if not math.isfinite(brute):
        # nothing destabilizes it within reach of the physical range: alpha* must exceed it
        assert rep.margin >= tmax * (1 - 1e-9)
        return
    assert rep.margin == pytest.approx(brute, rel=1e-4)
    # the critical point is on the boundary of the alpha* box and is a crossing
    assert max(abs(rep.critical_point[0]), abs(rep.critical_point[1])) == pytest.approx(
        rep.margin, rel=1e-9)
    assert rep.crossing_residual < 1e-6


@pytest.mark.parametrize("seed", [11, 12])
@pytest.mark.parametrize("with_structure", [False, True])
def test_margin_matches_brute_force_near_critical(seed, with_structure, k2, actuator, vs,
                                                  uncertainty):
    """Randomly re-scaled H-infinity controllers (near-critical loops, crossings at w > 0)."""
    rng = np.random.default_rng(seed)
    g = 10.0 ** rng.uniform(-0.4, 0.4)
    K = ct.ss(k2.A, k2.B, g * np.asarray(k2.C), g * np.asarray(k2.D))
    st = _random_structure(rng) if with_structure else None
    loop = _loop(K, actuator, uncertainty, vs=vs, structure=st)
    rep = hc.robustness(K, actuator=actuator, uncertainty=uncertainty, structure=st, grid=3, vs=vs)
    if not loop.nominal_stable:
        assert rep.margin == 0.0
        return
    brute = _brute_margin(loop, min(2.5 * rep.margin, 1.999))
    assert rep.margin == pytest.approx(brute, rel=1e-4)


@pytest.mark.parametrize("which", ["stiffness", "damping"])
def test_margin_one_parameter_box(which, k2, actuator, vs):
    """With c_e = 0 (or k_e = 0) only one parameter varies: alpha* equals the 1-D brute force."""
    if which == "stiffness":
        unc = hc.ActuatorUncertainty(stiffness=0.5 * actuator.stiffness, damping=0.0)
        d = np.array([[1.0, 0.0], [-1.0, 0.0]])
    else:
        unc = hc.ActuatorUncertainty(stiffness=0.0, damping=0.5 * actuator.damping)
        d = np.array([[0.0, 1.0], [0.0, -1.0]])
    rep = hc.robustness(k2, actuator=actuator, uncertainty=unc, grid=3, vs=vs)
    assert rep.margin_exact
    loop = _loop(k2, actuator, unc, vs=vs)
    # rays beyond the physical range (k_0m < 0 past 2): the matrices stay well defined
    t = _first_unstable(loop, d, 4.0, nt=800)
    assert math.isfinite(t.min())
    assert rep.margin == pytest.approx(float(t.min()), rel=1e-6)
    assert rep.crossing_residual < 1e-6


def test_sanity_controllers_1_and_2(k1, k2, actuator, vs, uncertainty):
    """Table 2's qualitative claim for the whole box: C2 certified, C1 not."""
    r2 = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=5)
    r1 = hc.robustness(k1, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=5)
    assert r2.certified and r2.margin > 1.2
    assert not r1.certified and 0 < r1.margin < 0.5
    for r, K in ((r2, k2), (r1, k1)):
        # just inside the alpha* box stable, just outside unstable (independently built loops)
        pk, pc = r.critical_point
        inside = _direct_poles(K, actuator, uncertainty, 0.999 * pk, 0.999 * pc, vs=vs)
        outside = _direct_poles(K, actuator, uncertainty, 1.001 * pk, 1.001 * pc, vs=vs)
        assert inside.real.max() < 0 < outside.real.max()
        crit = _direct_poles(K, actuator, uncertainty, pk, pc, vs=vs)
        w = 2 * np.pi * r.critical_frequency_hz
        assert np.min(np.abs(crit - 1j * w)) < 1e-6 * max(w, 1.0)
    # the certified box: all four corners of the +-50 % box are stable
    for sk in (-1, 1):
        for sc in (-1, 1):
            assert _direct_poles(k2, actuator, uncertainty, sk, sc, vs=vs).real.max() < 0


def test_unstable_controller_reported_with_confirming_grid_point(k1, actuator, vs, uncertainty):
    st = hc.SDOFStructure.paper()
    rep = hc.robustness(k1, actuator=actuator, uncertainty=uncertainty, structure=st, grid=(15, 13))
    assert rep.margin < 1 and not rep.certified
    assert rep.n_unstable > 0
    assert rep.worst_reduction_db == math.inf
    i, j = np.argwhere(~rep.stable)[0]
    dk, dc = rep.delta_k[i], rep.delta_c[j]
    assert _direct_poles(k1, actuator, uncertainty, dk, dc, structure=st).real.max() > 0
    # every unstable grid point lies outside the certified box
    DK, DC = np.meshgrid(rep.delta_k, rep.delta_c, indexing="ij")
    norms = np.maximum(np.abs(DK), np.abs(DC))
    assert np.all(norms[~rep.stable] >= rep.margin)
    assert np.all(np.isnan(rep.reduction_db[~rep.stable]))


def test_nominally_unstable_loop_has_zero_margin(actuator, vs, uncertainty):
    K = ct.ss([], [], [], [[-1e-4]])  # a large static gain destabilizes the design model
    loop = _loop(K, actuator, uncertainty, vs=vs)
    assert not loop.nominal_stable
    rep = hc.robustness(K, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=3)
    assert rep.margin == 0.0 and not rep.nominal_stable and not rep.certified
    assert not rep.stable[1, 1]


# ----------------------------------------------------------------------------- grid


@pytest.mark.parametrize(("grid", "box"), [(2, 1.0), (3, 0.5), ((4, 7), 1.3)])
def test_grid_contains_corners_and_matches_direct_eigenvalues(grid, box, k2, actuator, vs,
                                                              uncertainty):
    rep = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=grid, box=box)
    nk, nc = (grid, grid) if isinstance(grid, int) else grid
    assert rep.stable.shape == rep.max_real_part.shape == rep.min_damping.shape == (nk, nc)
    assert rep.delta_k[0] == -box and rep.delta_k[-1] == box
    assert rep.delta_c[0] == -box and rep.delta_c[-1] == box
    for i in (0, -1):
        for j in (0, -1):
            lam = _direct_poles(k2, actuator, uncertainty, rep.delta_k[i], rep.delta_c[j], vs=vs)
            assert rep.max_real_part[i, j] == pytest.approx(lam.real.max(),
                                                            abs=1e-9 * np.abs(lam).max())
            zeta = np.min(-lam.real / np.abs(lam))
            assert rep.min_damping[i, j] == pytest.approx(zeta, abs=1e-7)  # eig: ~eps ||A||
            assert rep.stable[i, j] == (lam.real.max() < 0)
    assert rep.erk_percent[-1] == pytest.approx(50.0 * box)
    assert rep.erc_percent[0] == pytest.approx(-50.0 * box)


def test_performance_map_matches_peak_reduction(k2, actuator, uncertainty):
    from hinf_casadi.analysis import peak_reduction

    st = hc.SDOFStructure.paper()
    rep = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=st, grid=(9, 7))
    assert rep.reduction_db.shape == (9, 7)
    for i, j in ((4, 3), (0, 0), (8, 6), (2, 5), (7, 1)):
        a = uncertainty.actual(actuator, rep.delta_k[i], rep.delta_c[j])
        pr = peak_reduction(k2, structure=st, actuator=a, band=rep.band)
        assert pr.stable == rep.stable[i, j]
        assert rep.reduction_db[i, j] == pytest.approx(pr.reduction_db, abs=1e-6)
        assert rep.peak_frequency_hz[i, j] == pytest.approx(pr.peak_frequency_hz, rel=1e-6)
    # the in-band peak ratio against a dense direct sweep of the independently built loops
    band_rad = tuple(2 * np.pi * np.array(rep.band))
    for i, j in ((4, 3), (8, 0)):
        vals = perf_direct(*_models(k2, actuator, uncertainty, st), rep.delta_k[i],
                                rep.delta_c[j], band_rad)
        assert rep.peak_ratio_db[i, j] == pytest.approx(vals["ratio"], abs=1e-6)
    nominal = peak_reduction(k2, structure=st, actuator=actuator, band=rep.band)
    assert rep.nominal_reduction_db == pytest.approx(nominal.reduction_db, abs=1e-6)


def _models(K, act, unc, st):
    Km = controller_matrices(as_controller(K))

    def model(dk, dc):
        G = hc.actual_system(st, rob._actuator_at(act, unc, dk, dc))
        return loop_arrays(G.A, G.B, G.C, G.D, Km)

    def model_ol(dk, dc):
        G = hc.actual_system(st, rob._actuator_at(act, unc, dk, dc))
        return loop_arrays(G.A, G.B, G.C, G.D, None)

    return model, model_ol


def test_worst_case_refines_grid_and_is_attained(k2, actuator, uncertainty):
    from hinf_casadi.analysis import peak_reduction

    st = hc.SDOFStructure.paper()
    rep = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=st, grid=(6, 5))
    assert rep.worst_reduction_db >= np.nanmax(rep.reduction_db) - 1e-12
    dk, dc = rep.worst_point
    assert abs(dk) <= rep.box and abs(dc) <= rep.box
    pr = peak_reduction(
        k2, structure=st, actuator=uncertainty.actual(actuator, dk, dc), band=rep.band
    )
    assert rep.worst_reduction_db == pytest.approx(pr.reduction_db, abs=1e-6)
    dense = hc.robustness(
        k2, actuator=actuator, uncertainty=uncertainty, structure=st, grid=21, refine=False
    )
    assert rep.worst_reduction_db >= np.nanmax(dense.reduction_db) - 1e-6


def test_design_supplies_models(k2, plant2):
    design = hc.Design(controller=k2, gamma=math.nan, gamma_claimed=None, peak_frequency_hz=0.0,
                       closed_loop_poles=np.array([]), stable=True, method="riccati",
                       order=k2.nstates, solver_status="sb10ad", iterations=None,
                       wall_time=0.0, seed=None, plant=plant2)
    a = hc.robustness(design, grid=3)
    b = hc.robustness(
        k2, actuator=plant2.actuator, uncertainty=plant2.uncertainty, vs=plant2.vs, grid=3
    )
    assert a.margin == b.margin
    np.testing.assert_array_equal(a.max_real_part, b.max_real_part)


def test_fallback_is_a_labelled_upper_bound(monkeypatch, k1, actuator, vs, uncertainty):
    """If the rank-one check fails the margin is a grid bound, never a certificate."""
    exact = hc.robustness(k1, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=9)
    real_build = rob.build_affine_loop

    def failing(model, box, check_points=None):
        loop = real_build(model, box, check_points)
        object.__setattr__(loop, "verified", False)
        return loop

    monkeypatch.setattr(rob, "build_affine_loop", failing)
    rep = hc.robustness(k1, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=9)
    assert not rep.margin_exact and not rep.certified
    assert "upper bound" in rep.margin_method
    np.testing.assert_array_equal(rep.stable, exact.stable)
    assert rep.margin >= exact.margin
    # a certified-looking controller is still not certified by the fallback
    assert rep.margin < math.inf


def test_report_is_frozen_and_read_only(k2, actuator, vs, uncertainty):
    rep = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=3)
    with pytest.raises(AttributeError):
        rep.margin = 2.0
    with pytest.raises(ValueError):
        rep.stable[0, 0] = False
    assert "alpha*" in rep.summary()
    assert rep.reduction_db is None and rep.worst_reduction_db is None


def test_progress_bar_does_not_change_results(k2, actuator, vs, uncertainty, capsys):
    a = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=4, progress=True)
    b = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=4, progress=False)
    np.testing.assert_array_equal(a.max_real_part, b.max_real_part)
    assert a.margin == b.margin
    assert capsys.readouterr().err == ""  # not a TTY under pytest: tqdm stays silent


# ----------------------------------------------------------------------------- plot


def test_plot_heat_map(tmp_path, k1, actuator, uncertainty):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    rep = hc.robustness(
        k1,
        actuator=actuator,
        uncertainty=uncertainty,
        structure=hc.SDOFStructure.paper(),
        grid=(21, 17),
    )
    fig = rep.plot()
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert "ErK" in ax.get_xlabel() and "%" in ax.get_xlabel()
    assert "ErC" in ax.get_ylabel() and "%" in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("unstable" in t for t in labels) and any("certified" in t for t in labels)
    out = tmp_path / "robustness.png"
    fig.savefig(out, dpi=60)
    assert out.stat().st_size > 1000
    plt.close(fig)
    fig2 = rep.plot(quantity="damping")
    plt.close(fig2)


def test_plot_rejects_reduction_for_design_model(k2, actuator, vs, uncertainty):
    rep = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=3)
    with pytest.raises(hc.ParameterError, match="actual structure"):
        rep.plot(quantity="reduction")
    with pytest.raises(hc.ParameterError, match="quantity"):
        rep.plot(quantity="nonsense")


# ----------------------------------------------------------------------------- bad input


def test_wrong_controller_io_size(actuator, vs, uncertainty):
    K = ct.ss([[-1.0]], [[1.0, 0.0]], [[1.0]], [[0.0, 0.0]])
    with pytest.raises(hc.ParameterError, match="2 input"):
        hc.robustness(K, actuator=actuator, uncertainty=uncertainty, vs=vs)
    with pytest.raises(TypeError, match="controller"):
        hc.robustness(np.eye(1), actuator=actuator, uncertainty=uncertainty, vs=vs)
    Kd = ct.ss([[0.5]], [[1.0]], [[1e-6]], [[0.0]], dt=1e-4)
    with pytest.raises(hc.ParameterError, match="continuous"):
        hc.robustness(Kd, actuator=actuator, uncertainty=uncertainty, vs=vs)


def test_nonpositive_stiffness_inside_box(k2, actuator, vs, uncertainty):
    with pytest.raises(hc.ParameterError, match=r"k_0m .*<= 0"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, box=2.0)
    unc = hc.ActuatorUncertainty(stiffness=actuator.stiffness, damping=0.0)
    with pytest.raises(hc.ParameterError, match="k_e"):
        hc.robustness(k2, actuator=actuator, uncertainty=unc, vs=vs)
    unc = hc.ActuatorUncertainty(stiffness=0.1 * actuator.stiffness,
                                 damping=0.8 * actuator.damping)
    with pytest.raises(hc.ParameterError, match="c_0m"):
        hc.robustness(k2, actuator=actuator, uncertainty=unc, vs=vs, box=1.5)


@pytest.mark.parametrize("grid", [0, (0, 5), (1, 5), (5, 1), (), "41", (3.0, 3), (True, 4)])
def test_empty_or_bad_grid(grid, k2, actuator, vs, uncertainty):
    with pytest.raises(hc.ParameterError, match="grid"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, grid=grid)


def test_missing_models_and_bad_band(k2, actuator, uncertainty, vs):
    with pytest.raises(hc.ParameterError, match="vs"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty)
    st = hc.SDOFStructure.paper()
    with pytest.raises(hc.ParameterError, match="band"):
        hc.robustness(
            k2, actuator=actuator, uncertainty=uncertainty, structure=st, band=(1000.0, 50.0)
        )
    with pytest.raises(hc.ParameterError, match="box"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, vs=vs, box=0.0)
    with pytest.raises(TypeError, match="structure"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure="sdof")
    with pytest.raises(hc.ParameterError, match="1 input"):
        hc.robustness(
            k2,
            actuator=actuator,
            uncertainty=uncertainty,
            structure=ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]]),
        )
