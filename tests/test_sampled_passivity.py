"""The certificate of the implemented driving-point impedance (hinf_casadi.robust.sampled).

Oracles: the exact ZOH discretization of the sampled loop (hinf_casadi.dsp.loop: its
transition-matrix eigenvalues and its discrete frequency response G_d), and a brute-force
box grid for the fundamental impedance.
"""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest
import scipy.linalg as sl

import hinf_casadi as hc
from hinf_casadi.dsp import discretize as dz
from hinf_casadi.dsp.loop import analog_loop, analog_model, sampled_loop
from hinf_casadi.exceptions import HinfCasadiWarning, ParameterError
from hinf_casadi.robust import SampledPassivityReport, sampled_passivity
from hinf_casadi.robust import sampled as S

FS = 10e3
#: the 3 x 3 box points of the goals
BOX9 = np.array([(dk, dc) for dk in (-1.0, 0.0, 1.0) for dc in (-1.0, 0.0, 1.0)])


@pytest.fixture(scope="module")
def passive2():
    """The continuous passive order-2 design of the README (beta* = 1.0002, 122.6 N s/m),
    from ``hc.synthesize(hc.generalized_plant(act, VirtualStructure.paper(), unc), order=2,
    objective=hc.AddedDamping((100, 1000)), constraints=[hc.Passivity()])`` (2026-12-22)."""
    return ct.ss([[0.0, 596.9026041820607], [-691.3213670539981, -613.8512321276027]],
                 [[0.0], [183.88252214881436]], [[0.7039878724875855, 0.6559543972575808]],
                 [[1.948093401874423e-14]])


@pytest.fixture(scope="module")
def kd(passive2):
    return dz.discretize(passive2, FS, "tustin", None)


@pytest.fixture(scope="module")
def rep(kd, chain, act, unc):
    return sampled_passivity(kd, chain, actuator=act, uncertainty=unc)


def _radius(structure, kd, chain, act, unc, points=BOX9):
    loop = analog_loop(structure, act, unc, None, chain.antialias)
    return sampled_loop(loop, kd, chain.delay_samples).spectral_radius(points[:, 0],
                                                                      points[:, 1])


# ----------------------------------------------------------------------------- the method


def test_harmonic_sum_is_the_exact_discrete_loop(kd, chain, act):
    """sum_n p_n / Z_n = -K_d z^-d G_d(e^{jwT}) with G_d the exact ZOH equivalent."""
    st = hc.SDOFStructure(0.3, 0.3 * (2 * math.pi * 1200.0) ** 2, 20.0)
    A, B, C, _ = analog_model(st, act, None, chain.antialias)
    n, T = A.shape[0], 1.0 / FS
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A * T, B[:, 0] * T
    E = sl.expm(M)
    f = np.array([30.0, 700.0, 1500.0, 4000.0])
    z = np.exp(2j * math.pi * f * T)
    gd = np.array([(C @ np.linalg.solve(zi * np.eye(n) - E[:n, :n], E[:n, n]))[0] for zi in z])
    lift = S._Lifted(kd, chain, act, None, f)
    harm = np.arange(-20000, 20001).astype(float)
    wn, qn = lift.harmonic_q(harm)
    h, z0 = S._actuator_terms(wn, act.mass, act.stiffness, act.damping)
    zs = 1j * wn * st.mass + st.damping + st.stiffness / (1j * wn)
    loop = (lift.beta[:, None] * h * qn / (zs + z0)).sum(axis=1)
    np.testing.assert_allclose(loop, -lift.beta * gd, rtol=1e-9, atol=0)
    # the diagonal term is the fundamental impedance: Z_0 + p_0 = Z_a with K_eff
    k_eff = S._discrete_frf(kd, chain, f) * chain.multiplier(f)
    za = hc.actuator_impedance(ct.ss([], [], [], [[0.0]]), actuator=act, frequency_hz=f)
    p0 = lift.beta * lift.q0 * (act.mass * (2j * math.pi * f) ** 2) / (
        act.mass * (2j * math.pi * f) ** 2 + act.damping * 2j * math.pi * f + act.stiffness)
    s = 2j * math.pi * f
    za_impl = act.mass * s * (k_eff * s * s + act.damping * s + act.stiffness) / (
        act.mass * s * s + act.damping * s + act.stiffness)
    np.testing.assert_allclose(za + p0, za_impl, rtol=1e-12)


def test_fundamental_deficit_is_the_box_minimum(rep, kd, chain, act, unc):
    """max(0, -min over the box Re Z_a,impl) against a 41 x 41 grid of the box."""
    f = np.array([25.6, 300.0, 1484.0, 3000.0])
    k_eff = S._discrete_frf(kd, chain, f) * chain.multiplier(f)
    s = 2j * math.pi * f
    g = np.linspace(-1.0, 1.0, 41)
    brute = np.full(f.shape, np.inf)
    for dk in g:
        for dc in g:
            k, c = act.stiffness + dk * unc.stiffness, act.damping + dc * unc.damping
            za = act.mass * s * (k_eff * s * s + c * s + k) / (act.mass * s * s + c * s + k)
            brute = np.minimum(brute, za.real)
    lift = S._Lifted(kd, chain, act, unc, f)
    d_fold, _, fund, *_ = S._deficit(lift, 1.0, S.ALIAS_BUDGET, 6)
    want = np.maximum(-brute, 0.0)
    assert np.all(fund >= want - 1e-9)                        # exact minimum <= grid minimum
    np.testing.assert_allclose(fund, want, rtol=2e-3, atol=1e-9)
    assert np.all(d_fold >= fund - 1e-9)
    # the certified deficit is never below the fundamental one
    assert np.all(rep.deficit_ns_per_m >= rep.fundamental_deficit_ns_per_m - 1e-9)


def test_passive2_figures_against_the_issue(rep):
    """Fundamental minimum -106 N s/m near 1.48 kHz; the certified maximum 0.8-1.3 x it."""
    fund = float(np.max(rep.fundamental_deficit_ns_per_m))
    assert fund == pytest.approx(106.4, abs=0.5)
    f_fund = float(rep.frequency_hz[np.argmax(rep.fundamental_deficit_ns_per_m)])
    assert 1400.0 < f_fund < 1550.0
    dmax = rep.max_deficit_ns_per_m()
    assert 0.8 * 106.0 <= dmax <= 1.3 * 106.0
    assert 1300.0 <= rep.critical_frequency_hz <= 1700.0
    assert rep.margin == 0.0 and not rep.certified and not rep.passive
    assert rep.max_deficit_ns_per_m((100.0, 1000.0)) < dmax
    v = rep.verdict()
    assert "driving-point damping is at least d(f)" in v
    for word in ("K_d stable", "LTI and passive", "up to infinity", "D_K >= 0"):
        assert word in v
    assert rep.alias_harmonics >= 6 and rep.tail_bound < rep.alias_budget


# ----------------------------------------------------------------------------- exact loops


@pytest.mark.parametrize("f_mode", [22.0, 30.0, 300.0, 900.0, 1480.0, 2500.0, 8500.0])
@pytest.mark.parametrize("mass", [0.05, 1.0])
def test_structures_meeting_the_deficit_are_stable(rep, kd, chain, act, unc, f_mode, mass):
    """An SDOF structure has Re Z_s = c at every f: c >= max d must be stable, at the box."""
    c = rep.max_deficit_ns_per_m() * 1.001
    st = hc.SDOFStructure(mass, mass * (2 * math.pi * f_mode) ** 2, c)
    assert rep.check(st).meets
    assert np.all(_radius(st, kd, chain, act, unc) < 1 - 1e-12)


def test_multi_mode_structures_meeting_the_deficit_are_stable(rep, kd, chain, act, unc):
    """Random passive chains behind a grounded damper c >= max d: Re Z_s >= c everywhere."""
    c = rep.max_deficit_ns_per_m() * 1.001
    rng = np.random.default_rng(3)
    for G in hc.structures.random_chain_structures(8, seed=5):
        # attachment mass m_a on k_a || c to ground, the chain hung from it by a spring
        m_a = float(np.exp(rng.uniform(np.log(0.05), np.log(0.5))))
        k_a = m_a * (2 * math.pi * float(np.exp(rng.uniform(np.log(300), np.log(3000))))) ** 2
        k_c = float(np.exp(rng.uniform(np.log(1e4), np.log(1e7))))
        Z = hc.structures.damped_chain(G, m_a, k_a, c, k_c)
        st = hc.structures.ModelStructure(Z, label="damped chain")
        f = np.geomspace(1.0, 1e5, 2000)
        assert np.all(st.impedance(f).real >= c * (1 - 1e-6))
        assert rep.check(st).meets
        assert np.all(_radius(st, kd, chain, act, unc) < 1 - 1e-12)


def test_structures_hugging_the_deficit_are_stable(rep, kd, chain, act, unc):
    """Re Z_s shaped by Maxwell elements (k_i in series with c_i), a resonance at 0.8-12 kHz,
    scaled until min (Re Z_s - d) is just above 0: stable at the 3 x 3 box."""
    rng = np.random.default_rng(11)
    f, d = rep.frequency_hz, rep.deficit_ns_per_m
    w = 2 * math.pi * f
    for _ in range(6):
        m_a = float(np.exp(rng.uniform(math.log(0.05), math.log(1.0))))
        k_a = m_a * (2 * math.pi * float(np.exp(rng.uniform(math.log(800), math.log(12e3))))) ** 2
        c0 = float(np.exp(rng.uniform(math.log(0.5), math.log(20.0))))
        els = [(c * 2 * math.pi * fc, c) for fc, c in
               zip(np.exp(rng.uniform(math.log(300), math.log(2e4), 2)),
                   np.exp(rng.uniform(math.log(20), math.log(300), 2)), strict=True)]
        re = c0 + sum(c * k * k / (k * k + c * c * w * w) for k, c in els)
        lam = 1.001 * float(np.max(d / re))
        M = len(els)
        A = np.zeros((2 + M, 2 + M))
        A[0, 1] = 1.0
        A[1, 0] = -(k_a + sum(lam * k for k, _ in els)) / m_a
        A[1, 1] = -lam * c0 / m_a
        for i, (k, c) in enumerate(els):
            A[1, 2 + i] = lam * k / m_a
            A[2 + i, 0], A[2 + i, 2 + i] = k / c, -k / c
        B = np.zeros((2 + M, 1))
        B[1, 0] = 1.0 / m_a
        st = hc.structures.ModelStructure(ct.ss(A, B, A[1:2, :].copy(), [[1.0 / m_a]]))
        np.testing.assert_allclose(st.impedance(f[::97]).real, lam * re[::97], rtol=1e-4)
        chk = rep.check(st)
        assert chk.meets and chk.margin_ns_per_m < 0.01 * rep.max_deficit_ns_per_m()
        assert np.all(_radius(st, kd, chain, act, unc) < 1 - 1e-12)


def test_the_deficit_is_needed(rep, kd, chain, act, unc):
    """Below the fundamental deficit an SDOF tuned to -Z_a,impl at the critical frequency and
    box point is unstable in the exact loop: d is not far above what is needed."""
    i = int(np.argmax(rep.fundamental_deficit_ns_per_m))
    f0 = float(rep.frequency_hz[i])
    pt = np.array([rep.critical_point])
    k_eff = S._discrete_frf(kd, chain, np.array([f0])) * chain.multiplier(np.array([f0]))
    k = act.stiffness + pt[0, 0] * unc.stiffness
    c0 = act.damping + pt[0, 1] * unc.damping
    s = 2j * math.pi * f0
    za = (act.mass * s * (k_eff * s * s + c0 * s + k) / (act.mass * s * s + c0 * s + k))[0]
    assert -za.real == pytest.approx(rep.fundamental_deficit_ns_per_m[i], rel=1e-9)
    w0 = 2 * math.pi * f0
    m = 0.3
    st = hc.SDOFStructure(m, m * w0 * w0 + w0 * za.imag, -za.real * 0.97)
    assert _radius(st, kd, chain, act, unc, pt)[0] > 1.0
    assert rep.check(st).status == "fails"


# ----------------------------------------------------------------------------- check()


def test_check_measured_data_and_phase_error(rep):
    st = hc.SDOFStructure(0.3, 0.3 * (2 * math.pi * 1500.0) ** 2, 1.1 * rep.max_deficit_ns_per_m())
    assert rep.check(st).meets
    # measured over 10 Hz - 5 kHz only: d > 0 above it, so inconclusive
    frd = hc.structures.sample_frd(st, np.geomspace(10.0, 5000.0, 400))
    chk = rep.check(frd)
    assert chk.status == "inconclusive" and chk.uncovered_hz[1] > 5000.0
    # measured far enough: meets without phase error, inconclusive with +-1 deg at 0.3 kg
    frd = hc.structures.sample_frd(st, np.geomspace(rep.frequency_hz[0],
                                                    rep.frequency_hz[-1] * 1.01, 4000))
    assert rep.check(frd).meets
    chk = rep.check(frd, phase_error_deg=1.0)
    assert chk.status == "inconclusive" and chk.margin_ns_per_m < 0
    low = hc.SDOFStructure(0.3, 0.3 * (2 * math.pi * 1500.0) ** 2, 50.0)
    assert rep.check(low).status == "fails"
    assert "fails" in rep.check(low).summary()
    with pytest.raises(ParameterError, match="structure = None"):
        rep.check(None)
    with pytest.raises(ParameterError, match="phase_error_deg"):
        rep.check(st, phase_error_deg=-1.0)


# ----------------------------------------------------------------------------- edge cases


def test_zero_controller_is_passive_on_every_chain(act, unc, chain):
    r = sampled_passivity(ct.ss([], [], [], [[0.0]], 1.0 / FS), chain, actuator=act,
                          uncertainty=unc)
    assert r.passive and r.max_deficit_ns_per_m() == 0.0
    assert r.margin == pytest.approx(2.0, rel=1e-6)       # the box's validity limit k, c > 0
    assert "on every passive structure" in r.verdict() and "at least d(f)" not in r.verdict()


def test_floor_and_margin(kd, chain, act, unc, rep):
    """beta*_s grows with the floor; a floor above the largest deficit gives beta*_s >= 1."""
    hi = sampled_passivity(kd, chain, actuator=act, uncertainty=unc,
                           structure_damping_ns_per_m=1.01 * rep.max_deficit_ns_per_m())
    assert hi.certified and hi.margin >= 1.0
    assert "covers it" in hi.verdict()
    lo = sampled_passivity(kd, chain, actuator=act, uncertainty=unc,
                           structure_damping_ns_per_m=0.5 * rep.max_deficit_ns_per_m())
    assert lo.margin < 1.0 and not lo.certified
    above = sampled_passivity(kd, chain, actuator=act, uncertainty=unc,
                              structure_damping_ns_per_m=1e4, above_hz=1000.0)
    assert above.margin == 0.0          # the in-band deficit (~60 N s/m) is not covered
    np.testing.assert_array_equal(above.floor([500.0, 2000.0]), [0.0, 1e4])


def test_a_floor_lets_the_aliases_take_their_share(kd, chain, act, unc, rep):
    """With a floor of 120 N s/m at every frequency, the least-total allocation asks 126.9 at
    the fundamental; capping every alias at the floor certifies the same controller. The
    exact loop agrees: SDOF structures with c = 120 N s/m are stable at the 3 x 3 box."""
    floor = 120.0
    r = sampled_passivity(kd, chain, actuator=act, uncertainty=unc,
                          structure_damping_ns_per_m=floor)
    assert rep.max_deficit_ns_per_m() > floor           # the allocation without the floor
    assert r.certified and r.margin > 1.0
    assert r.max_deficit_ns_per_m() <= floor + S.DEFICIT_TOL
    assert r.max_deficit_ns_per_m() >= float(np.max(rep.fundamental_deficit_ns_per_m))
    # the re-allocated folds: their alias disk and the fundamental condition, recomputed
    lift = S._Lifted(kd, chain, act, unc, S._fold_grid(chain.fs, 0.1))
    N = r.alias_harmonics
    n = S._harmonics(N)
    d_fold, d_alias, *_ = S._deficit(
        lift, 1.0, S.ALIAS_BUDGET, N,
        (np.full(lift.f.size, floor), np.full((lift.f.size, n.size), floor), floor))
    wn, qn = lift.harmonic_q(n)
    hmax, zmin, _ = S._box_bounds(wn, act, unc, 1.0)
    pmax = np.abs(lift.beta)[:, None] * np.abs(qn) * hmax
    a = (pmax / (zmin + d_alias)).sum(axis=1) + np.abs(lift.beta) * S._tail_per_beta(
        lift, 1.0, N, floor)
    h0, _, z0 = S._box_bounds(lift.w, act, unc, 1.0)
    p0 = np.abs(lift.beta * lift.q0) * h0
    fund = -S._worst_on_box(lift.k_eff, lift.w, act, unc, 1.0)[0]
    assert np.all(a < 1.0)
    assert np.all(fund + a * p0 + a * a * z0 <= d_fold * (1 - a * a) + 1e-9 * (1 + d_fold))
    for f_mode in (22.0, 300.0, 1480.0, 4900.0, 5100.0, 9000.0):
        for mass in (0.05, 1.0):
            st = hc.SDOFStructure(mass, mass * (2 * math.pi * f_mode) ** 2, floor)
            assert r.check(st).meets
            assert np.all(_radius(st, kd, chain, act, unc) < 1 - 1e-12)


def test_continuous_controller_by_tustin_warp(passive2, kd, chain, act, unc, rep):
    r = sampled_passivity(passive2, chain, actuator=act, uncertainty=unc)
    np.testing.assert_allclose(r.deficit_ns_per_m, rep.deficit_ns_per_m, rtol=1e-6, atol=1e-9)


def test_without_filter_aliases_are_not_bounded(kd, act, unc):
    r = sampled_passivity(kd, hc.Sampled(FS, antialias=None), actuator=act, uncertainty=unc)
    assert not r.certifiable and r.margin == 0.0
    assert "relative degree 0 < 2" in r.verdict()
    first = sampled_passivity(kd, hc.Sampled(FS, antialias=hc.Butterworth(1, cutoff_hz=2500.0)),
                              actuator=act, uncertainty=unc)
    assert not first.certifiable


def test_unstable_discrete_controller(chain, act, unc):
    r = sampled_passivity(ct.ss([[1.01]], [[1.0]], [[1e-3]], [[0.0]], 1.0 / FS), chain,
                          actuator=act, uncertainty=unc)
    assert not r.controller_stable and r.margin == 0.0
    assert "discrete controller is unstable" in r.verdict()


def test_bad_input(kd, chain, act, unc):
    with pytest.raises(ParameterError, match="allowed: a hinf_casadi.Sampled"):
        sampled_passivity(kd, 10e3, actuator=act)
    with pytest.raises(ParameterError, match=r"controller.dt = 0.001 s; allowed"):
        sampled_passivity(ct.ss([], [], [], [[0.0]], 1e-3), chain, actuator=act)
    with pytest.raises(ParameterError, match="structure_damping_ns_per_m = -1"):
        sampled_passivity(kd, chain, actuator=act, structure_damping_ns_per_m=-1.0)
    with pytest.raises(ParameterError, match="alias_budget"):
        sampled_passivity(kd, chain, actuator=act, alias_budget=1.0)
    with pytest.raises(ParameterError, match="actuator"):
        sampled_passivity(kd, chain, actuator=None)


# ------------------------------------------------------------------ implement, export, plot


def test_implementation_carries_the_certificate(passive2, act, unc, tmp_path):
    with pytest.warns(HinfCasadiWarning, match="not passive over the actuator box"):
        impl = hc.implement(passive2, FS, actuator=act, uncertainty=unc,
                            vs=hc.VirtualStructure.paper(),
                            antialias=hc.Butterworth(order=4, cutoff_hz=2500.0), simulate=False,
                            quantize=None, n_rays=16, structure_damping_ns_per_m=20.0)
    pas = impl.passivity
    assert isinstance(pas, SampledPassivityReport) and pas.floor_ns_per_m == 20.0
    ref = sampled_passivity(impl.controller, impl.dsp, actuator=act, uncertainty=unc,
                            structure_damping_ns_per_m=20.0)
    np.testing.assert_array_equal(pas.deficit_ns_per_m, ref.deficit_ns_per_m)
    assert impl.verdict() == pas.verdict() and not impl.certified
    assert pas.timings["total"] > 0
    doc = json.loads(open(impl.to_json(tmp_path / "k.json"), encoding="utf-8").read())
    sp = doc["sampled_passivity"]
    assert sp["floor_ns_per_m"] == 20.0 and sp["chain"]["fs_hz"] == FS
    assert sp["chain"]["delay_samples"] == 1 and sp["chain"]["antialias"]["order"] == 4
    assert sp["chain"]["antialias"]["cutoff_hz"] == 2500.0
    assert doc["verdict"] == impl.verdict()
    text = open(impl.to_c_header(tmp_path / "k.h"), encoding="utf-8").read()
    assert "Assumed floor" in text and "20 N s/m" in text and "Chain: fs = 10000 Hz" in text
    d = pas.to_dict(arrays=False)
    assert d["kind"] == "SampledPassivityReport"
    assert "beta*_s" in pas.summary()


def test_plot_deficit(rep):
    st = hc.SDOFStructure(0.3, 0.3 * (2 * math.pi * 1500.0) ** 2, 150.0)
    fig = rep.plot(structure=st)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert "Hz" in ax.get_xlabel() and "N s/m" in ax.get_ylabel()
    assert "meets" in ax.get_title(loc="left")
    fig = hc.plotting.plot_deficit(rep)
    assert len(fig.axes[0].lines) >= 2
    with pytest.raises(TypeError, match="SampledPassivityReport"):
        hc.plotting.plot_deficit(object())


def test_filter_position_does_not_matter(kd, act, unc, rep):
    """The loop sees the filters only through q_n = F S H_0 j w_n: the same certificate."""
    out = sampled_passivity(kd, hc.Sampled(FS, antialias=hc.Butterworth(4, cutoff_hz=2500.0),
                                           filter_position="output"),
                            actuator=act, uncertainty=unc)
    np.testing.assert_array_equal(out.deficit_ns_per_m, rep.deficit_ns_per_m)


@pytest.mark.parametrize(("fs", "delay", "filters"), [
    (20e3, 1, {"antialias": hc.Butterworth(4, cutoff_hz=5000.0)}),
    (10e3, 2, {"antialias": hc.Butterworth(2, cutoff_hz=2000.0)}),
    (10e3, 0, {"antialias": None, "sensor": hc.Butterworth(3, cutoff_hz=2500.0)}),
])
def test_other_chains_against_exact_loops(passive2, act, unc, fs, delay, filters):
    """On other rates, delays and filters: SDOF structures with c = max d are stable, and
    0.97 x the fundamental deficit tuned at the critical frequency is not."""
    ch = hc.Sampled(fs, delay_samples=delay, **filters)
    K = dz.discretize(passive2, fs, "tustin", None)
    r = sampled_passivity(K, ch, actuator=act, uncertainty=unc)
    assert r.certifiable and r.max_deficit_ns_per_m() >= np.max(r.fundamental_deficit_ns_per_m)
    filt = ch.antialias if ch.antialias is not None else ch.sensor
    c = 1.001 * r.max_deficit_ns_per_m()

    def radius(st, pts=BOX9):
        loop = analog_loop(st, act, unc, None, filt)
        return sampled_loop(loop, K, delay).spectral_radius(pts[:, 0], pts[:, 1])

    for f_mode in (25.0, 0.5 * r.critical_frequency_hz, r.critical_frequency_hz, 0.45 * fs):
        for m in (0.05, 1.0):
            st = hc.SDOFStructure(m, m * (2 * math.pi * f_mode) ** 2, c)
            assert np.all(radius(st) < 1 - 1e-12), (f_mode, m)
    i = int(np.argmax(r.fundamental_deficit_ns_per_m))
    f0 = float(r.frequency_hz[i])
    if f0 < fs / 2 and r.fundamental_deficit_ns_per_m[i] > 1.0:
        lift = S._Lifted(K, ch, act, unc, np.array([f0]))
        _, _, _, arg, *_ = S._deficit(lift, 1.0, S.ALIAS_BUDGET, 6)
        dk, dc = arg[0]
        k = act.stiffness + dk * unc.stiffness
        c0 = act.damping + dc * unc.damping
        s = 2j * math.pi * f0
        za = (act.mass * s * (lift.k_eff * s * s + c0 * s + k) / (act.mass * s * s + c0 * s + k))[0]
        w0 = 2 * math.pi * f0
        st = hc.SDOFStructure(0.3, 0.3 * w0 * w0 + w0 * za.imag, -za.real * 0.97)
        assert radius(st, np.array([[dk, dc]]))[0] > 1.0


def test_with_a_structure_alpha_stays_the_verdict(passive2, act, unc):
    """A given structure keeps alpha* of its exact loop as the verdict; the deficit check says
    whether the model-free certificate would cover it (the paper's SDOF object, 10.95 N s/m:
    no, yet alpha* >= 1 on its own model)."""
    impl = hc.implement(passive2, FS, actuator=act, uncertainty=unc,
                        structure=hc.SDOFStructure.paper(),
                        antialias=hc.Butterworth(order=4, cutoff_hz=2500.0), simulate=False,
                        quantize=None, n_rays=16)
    assert impl.certified and impl.margin >= 1.0
    assert "alpha*" in impl.verdict() and "below the deficit curve" in impl.verdict()
    assert impl.passivity.check(hc.SDOFStructure.paper()).status == "fails"
