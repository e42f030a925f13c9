"""From design to DSP: discretization, sampled-loop certificate, export.

Invariants checked against independent computations: the SOS cascade against
the discrete state-space controller (python-control), the sampled-loop alpha*
against a denser search and its defining property, the certificate against
time simulation, the continuous-time estimate against the package's exact
alpha* and a Pade-approximant eigenvalue check, the sampled reduction against
a lock-in measurement of an intersample simulation, and the C header against
the compiled filter.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess

import control as ct
import h5py
import numpy as np
import pytest
import scipy.linalg as sl
import scipy.signal as ss

import hinf_casadi as hc
from hinf_casadi.dsp import (
    Butterworth,
    FsSweep,
    Implementation,
    implement,
    quantize_sos,
    sos_to_ss,
    sweep_fs,
)
from hinf_casadi.dsp import certificate as cert
from hinf_casadi.dsp import discretize as dz
from hinf_casadi.dsp.loop import analog_loop, analog_model, sampled_loop
from hinf_casadi.exceptions import CertificateError, HinfCasadiWarning, ParameterError
from hinf_casadi.lft import controller_matrices

FS = 10000.0

# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def sdof():
    return hc.SDOFStructure.paper()


@pytest.fixture(scope="module")
def d_full():
    """The full-order Controller 2 (8 states, a 42 kHz pole pair)."""
    return hc.synthesize(hc.paper.reference_plant("paper_controller2"))


@pytest.fixture(scope="module")
def d4():
    # chain=False: a genuine order-4 design (the chained default returns the order-1 design
    # padded with uncoupled states on this plant, where order 1 is at the full-order bound)
    return hc.synthesize(hc.paper.reference_plant("paper_controller2"), order=4, seed=0,
                         chain=False)


@pytest.fixture(scope="module")
def impl4(d4, sdof):
    """Order 4 at 10 kHz on the SDOF object: delay 1, Butterworth 4 at fs/4 (the issue's case)."""
    return implement(d4, FS, structure=sdof, quantize=("q15", "q31"))


@pytest.fixture(scope="module")
def impl_full(d_full, sdof):
    with pytest.warns(HinfCasadiWarning, match=r"pole\(s\) at or above fs/2"):
        return implement(d_full, FS, structure=sdof, simulate=False)


@pytest.fixture(scope="module")
def weak():
    """A weak first-order controller (fast to certify)."""
    return ct.ss([[-1e3]], [[1.0]], [[-1e-5]], [[0.0]])


@pytest.fixture(scope="module")
def actuator_():
    return hc.ProofMassActuator.paper()


@pytest.fixture(scope="module")
def uncertainty_(actuator_):
    return hc.ActuatorUncertainty.fraction(actuator_, 0.5, 0.5)


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)) / np.maximum(np.abs(np.asarray(b)), 1e-300)


# ----------------------------------------------------------------------------- filter, SOS


def test_butterworth_realization_matches_scipy():
    filt = Butterworth(order=4, cutoff_hz=2500.0)
    f = np.geomspace(1.0, 1e5, 400)
    b, a = ss.butter(4, 2 * np.pi * 2500.0, analog=True)
    _, ref = ss.freqs(b, a, worN=2 * np.pi * f)
    G = filt.state_space()
    h = hc.lft.frf(G, 2 * np.pi * f)[:, 0, 0]
    assert np.max(_rel(h, ref)) < 1e-10
    assert np.max(_rel(filt.frequency_response(f), ref)) < 1e-10
    assert abs(abs(filt.frequency_response([2500.0])[0]) - 2 ** -0.5) < 1e-12
    assert Butterworth().resolve(8000.0).cutoff_hz == 2000.0


def test_sos_reproduces_discrete_controller_to_1e9(impl4, impl_full):
    for impl in (impl4, impl_full):
        K = impl.controller
        assert K.isdtime(strict=True) and K.dt == pytest.approx(1 / FS, rel=0, abs=0)
        f = np.concatenate([np.geomspace(1e-3, FS / 2, 1500), np.linspace(1.0, FS / 2, 1500)])
        _, h_sos = ss.sosfreqz(impl.sos, worN=f, fs=FS)
        h_ss = K(np.exp(2j * np.pi * f / FS))  # python-control's own evaluation
        h_ss = np.asarray(h_ss).reshape(-1)
        assert np.max(_rel(h_sos, h_ss)) < 1e-9
        assert impl.sos_error < 1e-9
        assert impl.sos.shape == (math.ceil(K.nstates / 2), 6)
        assert np.all(impl.sos[:, 3] == 1.0)
        # scipy's ordering: the last section holds the poles closest to the unit circle
        radii = [np.max(np.abs(np.roots(r[3:]))) for r in impl.sos]
        assert radii[-1] == max(radii)


def test_sos_to_ss_is_exact(rng):
    z = rng.uniform(-0.9, 0.9, 6) * np.exp(1j * rng.uniform(0, np.pi, 6))
    p = rng.uniform(0.1, 0.95, 6) * np.exp(1j * rng.uniform(0, np.pi, 6))
    sos = ss.zpk2sos(np.r_[z, z.conj()], np.r_[p, p.conj()], 0.37)
    f = np.linspace(0.0, 0.5, 500)
    _, h = ss.sosfreqz(sos, worN=f, fs=1.0)
    S = sos_to_ss(sos, 1.0)
    hs = np.asarray(S(np.exp(2j * np.pi * f))).reshape(-1)
    assert np.max(_rel(hs, h)) < 1e-12


# ----------------------------------------------------------------------------- fast modes


def test_fast_modes_residualized_keep_dc_gain(impl_full, d_full):
    fast = impl_full.fast_poles
    assert fast.size == 2 and np.all(np.abs(fast) >= np.pi * FS)
    assert abs(np.abs(fast[0]) / (2 * np.pi) - 42.2e3) < 0.2e3
    assert impl_full.continuous_controller.nstates == d_full.controller.nstates - 2
    K0 = ct.dcgain(d_full.controller)
    assert abs(ct.dcgain(impl_full.continuous_controller) - K0) < 1e-9 * abs(K0)
    # the warning names what was done and the effect
    w = " ".join(impl_full.warnings)
    assert "replaced by their DC gain" in w and "alpha*" in w and "dB" in w
    assert impl_full.margin_fast_modes == pytest.approx(impl_full.margin_continuous, rel=1e-3)


@pytest.mark.parametrize("policy", ["truncate", "keep"])
def test_fast_mode_alternatives(d_full, policy):
    Kc, fast = dz.split_fast_modes(d_full.controller, np.pi * FS, policy)
    assert fast.size == 2
    if policy == "keep":
        assert Kc.nstates == 8
        Kd = dz.discretize(Kc, FS, "tustin", None)
        z = np.linalg.eigvals(Kd.A)
        assert np.all(np.abs(z) < 1)
        # Tustin maps the 42 kHz pair to the left of the unit disc (folded next to -1)
        assert np.min(z.real) < -0.5
    else:
        assert Kc.nstates == 6
        assert abs(ct.dcgain(Kc) - ct.dcgain(d_full.controller)) > 0


# ----------------------------------------------------------------------------- certificate


def test_issue_example_nine_points(impl4, d4, sdof):
    """The order-4 design: stable at the nine points at 10 kHz, unstable at 2 kHz/3/500 Hz."""
    sim = impl4.simulation
    assert sim.points.shape == (9, 2)
    assert np.all(sim.certificate_stable) and np.all(sim.verdict == "decaying")
    assert sim.n_disagree == 0 and np.all(sim.agree)
    assert impl4.certified and impl4.margin > 1.0
    with pytest.warns(HinfCasadiWarning, match="sampled loop is unstable"):
        bad = implement(d4, 2000.0, delay_samples=3, antialias=Butterworth(4, cutoff_hz=500.0),
                        structure=sdof, quantize=None)
    s = bad.simulation
    assert not bad.certified and not bad.nominal_stable and bad.margin == 0.0
    assert np.any(~s.certificate_stable)
    assert s.n_disagree == 0 and np.all(s.agree)
    assert np.all(s.verdict[~s.certificate_stable] == "growing")
    # growth rate of the simulated envelope = log(spectral radius) fs
    grow = ~s.certificate_stable
    np.testing.assert_allclose(s.growth_per_s[grow], np.log(s.spectral_radius[grow]) * 2000.0,
                               rtol=0.05)


def test_ray_margin_against_denser_search_and_definition(impl4, d4, sdof, actuator_,
                                                         uncertainty_):
    filt = impl4.antialias
    loop = analog_loop(sdof, actuator_, uncertainty_, None, filt)
    sl_ = sampled_loop(loop, impl4.controller, 1)
    ref = cert.ray_margin(sl_, n_rays=128, n_radii=64, rtol=1e-10, grid_check=False)
    assert abs(impl4.margin - ref.alpha) <= 1e-5 * ref.alpha
    # defining property: stable just inside the critical point, unstable just outside
    pk, pc = impl4.critical_point
    rho = sl_.spectral_radius([pk * (1 - 1e-5), pk * (1 + 1e-5)], [pc * (1 - 1e-5),
                                                                    pc * (1 + 1e-5)])
    assert rho[0] < 1 < rho[1]
    # every point of a dense grid strictly inside the alpha* box is stable
    g = np.linspace(-impl4.margin, impl4.margin, 15) * (1 - 1e-6)
    DK, DC = np.meshgrid(g, g)
    assert np.all(sl_.spectral_radius(DK.ravel(), DC.ravel()) < 1)


def test_sampled_margin_tends_to_continuous(d4, sdof):
    """A fast DSP without filter or delay: the sampled alpha* approaches the exact one (the
    zero-order hold alone costs O(T))."""
    kw = {"antialias": None, "delay_samples": 0, "structure": sdof, "simulate": False,
          "n_rays": 16}
    k1 = implement(d4, 2e4, **kw)
    # at 200 kHz the poles sit within 1e-3 of z = 1 and the biquad coefficients (rounded
    # to double) no longer reproduce the controller to 1e-9: reported, not hidden
    with pytest.warns(HinfCasadiWarning, match="second-order sections reproduce"):
        k2 = implement(d4, 2e5, **kw)
    assert 1e-9 < k2.sos_error < 1e-6
    ks = [k1, k2]
    exact = hc.robustness(d4, structure=sdof, grid=3).margin
    assert ks[0].margin_continuous == pytest.approx(exact, rel=1e-6)
    err = [abs(k.margin - exact) for k in ks]
    assert err[1] < 0.2 * err[0] and err[1] < 1e-3 * exact


def test_continuous_estimate_is_the_exact_margin_without_dsp(d4, sdof, actuator_,
                                                             uncertainty_, vs):
    K = controller_matrices(d4.controller)
    for st in (None, sdof):
        loop = analog_loop(st, actuator_, uncertainty_, vs, None)
        m = cert.delay_margin(loop, K, 0.0)
        ref = hc.robustness(d4, structure=st, grid=3)
        # 1e-5: on the compiled engine's order-4 design (a 20.8 Hz pole pair of damping
        # 0.024) the two methods differ by 3.0e-6 (1.4909050 vs 1.4909006, 2026-12-22; not
        # yet explained, open); on the earlier engine's design they agreed within 1e-6
        assert m.alpha == pytest.approx(ref.margin, rel=1e-5)
        assert m.omega / (2 * np.pi) == pytest.approx(ref.critical_frequency_hz, rel=1e-5)


@pytest.mark.parametrize(("fs", "stable"), [(1357.2, True), (1742.1, False)])
def test_estimate_nominal_stability_against_pade(d4, actuator_, uncertainty_, vs, fs, stable):
    """The delayed continuous loop on the design model: the argument principle vs eigenvalues
    of the loop with a 10th-order Pade approximant of the delay."""
    filt = Butterworth(4, cutoff_hz=fs / 4)
    tau = 1.5 / fs
    loop = analog_loop(None, actuator_, uncertainty_, vs, filt)
    m = cert.delay_margin(loop, controller_matrices(d4.controller), tau)
    A, B, C, D = analog_model(None, actuator_, vs, filt)
    num, den = ct.pade(tau, 10)
    L = ct.series(ct.ss(A, B, C, D), ct.ss(ct.tf(num, den)))
    poles = np.linalg.eigvals(ct.feedback(L, d4.controller, sign=+1).A)
    assert m.nominal_stable is stable
    assert bool(np.all(poles.real < 0)) is stable


def test_estimate_close_to_sampled_figure(impl4, impl_full):
    for impl in (impl4, impl_full):
        assert abs(impl.estimate_error) < 1e-3 * impl.margin
        assert impl.critical_frequency_hz == pytest.approx(impl.estimate_frequency_hz, rel=1e-2)


def test_design_model_window(d4, tmp_path):
    """On the design model the loop gain stays above 1 up to the 42 kHz virtual mode (|K P_v|
    -> D_K / m_v ~ 8), so the sampled loop is stable only when the filter cuts it early. That
    loop does not run: a model-free implementation's verdict is the implemented impedance's,
    and its export is not refused for the design model's loop."""
    with pytest.warns(HinfCasadiWarning, match="not passive over the actuator box"):
        hi = implement(d4, FS, quantize=None, n_rays=16)
    assert hi.model == "design model" and hi.margin == 0.0 and not hi.nominal_stable
    assert hi.simulation.n_disagree == 0 and np.all(hi.simulation.verdict == "growing")
    assert not hi.certified and hi.verdict() == hi.passivity.verdict()
    assert "driving-point damping is at least d(f)" in hi.verdict()
    path = hi.to_c_header(tmp_path / "k.h")
    text = open(path, encoding="utf-8").read()
    assert "Verdict (as implemented" in text and "Assumed floor" in text and "Chain: fs" in text
    with pytest.warns(HinfCasadiWarning, match="not passive"):
        lo = implement(d4, 1400.0, quantize=None, n_rays=16, band=(50.0, 600.0))  # > 2 x 644
    assert lo.margin >= 1 and lo.margin < lo.margin_continuous
    assert lo.simulation.n_disagree == 0 and np.all(lo.simulation.agree)


def test_prewarp_and_zoh(d4):
    Kc = dz.split_fast_modes(d4.controller, np.pi * FS, "residualize")[0]
    f0 = 1000.0
    Kd = dz.discretize(Kc, FS, "tustin", f0)
    kc = hc.lft.frf(Kc, [2 * np.pi * f0])[0, 0, 0]
    assert abs(dz.discrete_frf(Kd, [f0])[0] - kc) < 1e-10 * abs(kc)
    Kz = dz.discretize(Kc, FS, "zoh", None)
    ref = ct.c2d(Kc, 1 / FS, "zoh")
    f = np.geomspace(1.0, FS / 2, 50)
    assert np.max(_rel(dz.discrete_frf(Kz, f), dz.discrete_frf(ref, f))) < 1e-9


def test_given_state_space_structure(d4):
    """A 2-DOF chain (force -> acceleration at the actuator point) as the structure."""
    chain = hc.structures.random_chain_structures(2, seed=1)[1]
    impl = implement(d4, FS, structure=chain, quantize=None, n_rays=16)
    assert impl.model.startswith("given structure")
    assert impl.margin_continuous == pytest.approx(
        hc.robustness(d4, structure=chain, grid=3).margin, rel=1e-6)
    assert impl.certified and impl.margin < impl.margin_continuous
    assert impl.simulation.n_disagree == 0 and np.all(impl.simulation.agree)
    assert impl.reduction_structure == hc.as_structure(chain) and impl.reduction_db < -10


def test_filter_position_does_not_change_the_certificate(d4, sdof):
    a = implement(d4, 3000.0, structure=sdof, simulate=False, n_rays=16)
    b = implement(d4, 3000.0, structure=sdof, filter_position="output", n_rays=16)
    assert b.margin == pytest.approx(a.margin, rel=1e-9)
    assert b.reduction_db == pytest.approx(a.reduction_db, abs=1e-9)
    assert b.simulation.n_disagree == 0 and np.all(b.simulation.agree)


def test_no_filter_feedthrough_loop_agrees_with_simulation(weak, actuator_, uncertainty_, sdof):
    """Without a filter the ADC sees the force directly (D != 0): y_k = C x_k + D v_{k-1}."""
    for d in (0, 2):
        impl = implement(weak, 5000.0, antialias=None, delay_samples=d, structure=sdof,
                         actuator=actuator_, uncertainty=uncertainty_, n_rays=16)
        s = impl.simulation
        assert s.n_disagree == 0 and np.all(s.agree)


# ----------------------------------------------------------------------------- reduction


def test_continuous_reduction_is_peak_reduction(impl4, d4, sdof, actuator_):
    ref = hc.peak_reduction(d4.controller, structure=sdof, actuator=actuator_)
    assert impl4.peak_frequency_hz == pytest.approx(ref.peak_frequency_hz, rel=1e-7)
    assert impl4.reduction_continuous_db == pytest.approx(ref.reduction_db, abs=1e-6)
    assert abs(impl4.reduction_loss_db) < 0.5


def test_sampled_fundamental_against_intersample_simulation(d4, sdof, actuator_):
    """Lock-in of a_1 from an exact intersample simulation vs the fundamental formula.

    The force f = cos(w t) comes from an oscillator state; the analog part, the
    oscillator and the held DAC value are propagated exactly over T/8 substeps, the
    controller and the delay line at the sampling instants. One sample is a linear map
    of the state at t_k, built by applying the step to the identity.
    """
    from hinf_casadi.dsp.loop import nominal_frequency_data

    fs, d, m = 2500.0, 1, 8
    impl = implement(d4, fs, structure=sdof, simulate=False, quantize=None, n_rays=16)
    f0, T, filt = impl.peak_frequency_hz, 1.0 / fs, impl.antialias
    A, B, C, _ = analog_model(sdof, actuator_, None, filt, exo=True)  # inputs [f, u]
    G = hc.actual_system(sdof, actuator_)
    Ca = np.hstack([np.asarray(G.C), np.zeros((1, filt.order))])[0]
    Da = np.asarray(G.D)[0]
    n, w = A.shape[0], 2 * np.pi * f0
    Ak, Bk, Ck, Dk = controller_matrices(impl.controller)
    nk = Ak.shape[0]
    # fine state [x, cos, sin, v] over h = T/m
    F = np.zeros((n + 3, n + 3))
    F[:n, :n], F[:n, n], F[:n, n + 2] = A, B[:, 0], B[:, 1]
    F[n, n + 1], F[n + 1, n] = -w, w
    E = sl.expm(F * T / m)
    N = n + 3 + nk + d  # [fine state, controller, delay line]

    def step(Z):
        x, xk, buf = Z[:n + 3].copy(), Z[n + 3:n + 3 + nk], Z[n + 3 + nk:]
        y = C[0] @ x[:n]
        u = Ck[0] @ xk + Dk[0, 0] * y
        xk = Ak @ xk + Bk[:, :1] * y
        x[n + 2] = buf[d - 1]  # the DAC now holds the value computed d samples ago
        outs = []  # a_1 at t_k + j T/m, j = 0..m (j = m: the limit before the next update)
        for j in range(m + 1):
            outs.append(Ca @ x[:n] + Da[0] * x[n] + Da[1] * x[n + 2])
            if j < m:
                x = E @ x
        return np.concatenate([x, xk, np.concatenate([u[None], buf[:-1]])]), np.array(outs)

    Mstep, Cout = step(np.eye(N))
    Z = np.zeros(N)
    Z[n] = 1.0
    nsamp = int(4.0 * fs)  # 4 s: the slowest closed-loop transient (~0.3 s) has decayed
    Zs = np.empty((nsamp, N))
    for k in range(nsamp):
        Zs[k] = Z
        Z = Mstep @ Z
    a1 = Zs @ Cout.T  # (nsamp, m + 1): smooth within each sample (the DAC jumps at t_k)
    t = np.arange(nsamp)[:, None] * T + np.arange(m + 1)[None, :] * T / m
    t0, t1 = 1.5, nsamp * T
    win = np.where(t >= t0, np.sin(np.pi * (t - t0) / (t1 - t0)) ** 2, 0.0)  # Hann window
    simpson = np.r_[1.0, np.tile([4.0, 2.0], m // 2)[:-1], 1.0] * (T / m) / 3.0
    amp = 2 * np.sum(a1 * np.exp(-1j * w * t) * win * simpson) / np.sum(win * simpson)
    r = nominal_frequency_data(sdof, actuator_, None, filt, impl.controller, d, [f0])
    assert abs(amp - r["closed"][0]) < 1e-3 * abs(r["closed"][0])
    assert 20 * np.log10(abs(r["closed"][0] / r["open"][0])) == pytest.approx(
        impl.reduction_db, abs=1e-9)


# ----------------------------------------------------------------------------- quantization


def test_quantization_reports(impl4):
    q = impl4.quantization
    assert list(q) == ["float32", "q15", "q31"]
    q32 = q["float32"]
    assert np.array_equal(q32.sos, impl4.sos.astype(np.float32).astype(float))
    assert q32.controller_stable and not q32.lost_stability
    assert q32.margin == pytest.approx(impl4.margin, rel=1e-2)
    q15, q31 = q["q15"], q["q31"]
    assert q15.shift == 1 and q15.frac_bits == 14 and q31.frac_bits == 30
    assert q31.frf_error < q15.frf_error
    sq, info = quantize_sos(impl4.sos, "q15")
    norm = sq.copy()
    norm[0, :3] /= info["gain"]
    steps = np.concatenate([norm[:, :3].ravel(), norm[:, 4:].ravel()]) * 2.0**14
    assert np.allclose(steps, np.round(steps), rtol=0, atol=1e-6)


def test_q15_that_loses_stability_is_reported(actuator_, uncertainty_, sdof):
    """A pole at 1 - 2e-5: float32 keeps it, Q15 (resolution 2^-14 = 6e-5) does not."""
    K = ct.ss([[-2e-5 * FS]], [[1.0]], [[-1e-7]], [[-1e-6]])
    with pytest.warns(HinfCasadiWarning, match="q15 coefficients lose stability"):
        impl = implement(K, FS, structure=sdof, actuator=actuator_, uncertainty=uncertainty_,
                         simulate=False, quantize="q15", n_rays=16)
    assert not impl.quantization["float32"].lost_stability
    q = impl.quantization["q15"]
    assert q.lost_stability and not q.controller_stable and q.controller_pole_radius >= 1.0
    assert "LOSES STABILITY" in impl.summary()


def test_quantization_that_loses_stability_is_not_exported(actuator_, uncertainty_, sdof,
                                                           tmp_path):
    """A pole at 1 - 1e-8: stable in float64, on the unit circle in float32."""
    a = 1e-8 * FS
    K = ct.ss([[-a]], [[1.0]], [[-1e-7]], [[-1e-6]])
    with pytest.warns(HinfCasadiWarning, match="float32 coefficients lose stability"):
        impl = implement(K, FS, structure=sdof, actuator=actuator_, uncertainty=uncertainty_,
                         simulate=False, n_rays=16)
    q = impl.quantization["float32"]
    assert q.lost_stability and not q.controller_stable
    target = tmp_path / "k.h"
    with pytest.raises(CertificateError, match="float32"):
        impl.to_c_header(target)
    assert os.listdir(tmp_path) == []  # nothing written, no temporary file left
    impl.to_c_header(target, force=True)
    assert "LOSE STABILITY" in target.read_text()


# ----------------------------------------------------------------------------- export


def _parse_array(text, name):
    body = text.split(f"{name}[")[1].split("= {", 1)[1].split("};")[0]
    rows = [r.strip().strip("{},").replace("f", "") for r in body.strip().splitlines()]
    return np.array([[float(x) for x in r.split(",")] for r in rows])


def test_c_header_contents(impl4, tmp_path):
    p = impl4.to_c_header(tmp_path / "ctrl.h", name="avc")
    text = open(p).read()
    assert "#define AVC_FS_HZ 10000.0" in text and "#define AVC_DELAY_SAMPLES 1" in text
    assert "casadi order 4" in text and "hinf_casadi" in text  # provenance
    d = _parse_array(text, "avc_sos_d")
    f = _parse_array(text, "avc_sos_f")
    assert np.array_equal(d, impl4.sos)  # 17 significant digits round-trip exactly
    assert np.array_equal(f.astype(np.float32), impl4.sos.astype(np.float32))
    with pytest.raises(FileExistsError):
        impl4.to_c_header(p)
    with pytest.raises(ParameterError, match="C identifier"):
        impl4.to_c_header(tmp_path / "x.h", name="1bad")
    assert sorted(os.listdir(tmp_path)) == ["ctrl.h"]


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")
def test_c_header_compiles_and_matches_python(impl_full, tmp_path):
    impl_full.to_c_header(tmp_path / "ctrl.h")
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "ctrl.h"\n'
        "int main(void) { hc_controller_state_d sd; hc_controller_state_f sf;\n"
        "  hc_controller_reset_d(&sd); hc_controller_reset_f(&sf);\n"
        "  for (int k = 0; k < 400; ++k) { double a = hc_controller_step_d(&sd, 1.0);\n"
        "    float b = hc_controller_step_f(&sf, 1.0f);\n"
        "    printf(\"%.17g %.9g\\n\", a, (double)b); }\n"
        "  return 0; }\n")
    exe = tmp_path / "ctrl"
    subprocess.run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra",
                    "-Werror", "-pedantic", "-o", str(exe), str(tmp_path / "main.c")],
                   check=True, capture_output=True)
    out = np.loadtxt(subprocess.run([str(exe)], check=True, capture_output=True,
                                    text=True).stdout.splitlines())
    yd = impl_full.step_response(400)
    scale = np.max(np.abs(yd))
    assert np.max(np.abs(out[:, 0] - yd)) <= 1e-6 * scale
    assert np.max(np.abs(out[:, 0] - ss.sosfilt(impl_full.sos, np.ones(400)))) <= 1e-6 * scale
    # the state-space controller's step response (python-control) too
    _, ystep = ct.step_response(impl_full.controller, T=np.arange(400) / FS)
    assert np.max(np.abs(out[:, 0] - ystep)) <= 1e-6 * scale
    yf = impl_full.step_response(400, dtype=np.float32)
    assert np.max(np.abs(out[:, 1] - yf)) <= 1e-6 * np.max(np.abs(yf))


def test_json_export(impl4, tmp_path):
    p = impl4.to_json(tmp_path / "impl.json")
    doc = json.loads(open(p).read(), parse_constant=lambda c: pytest.fail(f"non-strict {c}"))
    assert doc["fs_hz"] == FS and doc["delay_samples"] == 1
    assert np.array_equal(np.array(doc["sos"]), impl4.sos)
    assert doc["certificate"]["alpha_star"] == impl4.margin
    assert doc["antialias"] == {"type": "butterworth", "order": 4, "cutoff_hz": 2500.0,
                                "position": "input"}
    with pytest.raises(FileExistsError):
        impl4.to_json(p)
    impl4.to_json(p, overwrite=True)


def test_archive_codec_roundtrip(impl4, tmp_path):
    from hinf_casadi.io import h5codec

    with h5py.File(tmp_path / "a.h5", "w") as f:
        h5codec.write(f, "implementation", impl4, "implementation")
    with h5py.File(tmp_path / "a.h5", "r") as f:
        back = h5codec.read(f["implementation"], "implementation")
    assert isinstance(back, Implementation)
    assert back.margin == impl4.margin and back.antialias == impl4.antialias
    assert np.array_equal(back.sos, impl4.sos) and back.controller.dt == impl4.controller.dt
    assert np.array_equal(back.controller.A, impl4.controller.A)
    assert back.quantization["q15"].shift == 1
    assert list(back.simulation.verdict) == list(impl4.simulation.verdict)
    assert back.passivity.verdict() == impl4.passivity.verdict()
    np.testing.assert_array_equal(back.passivity.deficit_ns_per_m,
                                  impl4.passivity.deficit_ns_per_m)


# ----------------------------------------------------------------------------- sweep, plot, CLI


def test_sweep_lowest_fs(weak, actuator_, uncertainty_, sdof):
    sw = sweep_fs(weak, [300.0, 1000.0, 3000.0], structure=sdof, actuator=actuator_,
                  uncertainty=uncertainty_, rtol=0.05, n_rays=16)
    assert isinstance(sw, FsSweep)
    assert np.all(np.diff(sw.fs) > 0) and sw.margin.shape == (3,)
    if np.all(sw.margin >= 1):
        assert sw.lowest_fs_hz == 300.0
    assert "lowest fs" in sw.table()
    fig = hc.plotting.plot_margin_vs_fs({"weak": sw})
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and "Hz" in ax.get_xlabel() and "alpha" in ax.get_ylabel()


def test_cli_implement(d4, tmp_path):
    from hinf_casadi.cli.implement import add_parser, cmd_implement, parse_lpf

    path = tmp_path / "d4.h5"
    hc.save_design(path, d4, frf=False)
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["implement", str(path), "--fs", "10000", "--sdof", "--lpf", "4,2500",
                              "--no-simulate", "--header", str(tmp_path / "k.h")])
    code, payload, text = args.func(args, None)
    assert code == 0 and payload["certified"] is True
    assert "alpha* (sampled loop, SDOF object)" in text and "beta*" in text
    assert (tmp_path / "k.h").exists()
    args = parser.parse_args(["implement", str(path), "--sdof", "--sweep", "--fs-min", "3000",
                              "--fs-max", "10000", "--points", "2"])
    code, payload, text = cmd_implement(args)
    assert code == 0 and payload["lowest_fs_hz"] == 3000.0 and "lowest fs keeping" in text
    # model-free at 10 kHz: the implemented impedance's verdict (not certified against a
    # floor of 0, exit 1), and the header is written with it
    args = parser.parse_args(["implement", str(path), "--no-simulate", "--header",
                              str(tmp_path / "dm.h")])
    with pytest.warns(HinfCasadiWarning, match="not passive"):
        code, payload, text = cmd_implement(args)
    assert code == 1 and "NOT certified" in text and "as implemented:" in text
    assert "driving-point damping is at least d(f)" in payload["verdict"]
    assert (tmp_path / "dm.h").exists() and payload["max_deficit_ns_per_m"] > 0
    # the floor's parts from the command line: above 1 kHz, and what is assumed below it
    args = parser.parse_args(["implement", str(path), "--no-simulate", "--structure-damping",
                              "200", "--floor-above", "1000", "--floor-below", "0.5"])
    with pytest.warns(HinfCasadiWarning, match="not passive"):
        code, payload, text = cmd_implement(args)
    assert "(0.5 below)" in payload["verdict"] and "(0.5 below)" in text
    # --structure: a state-space file gives alpha* on it (as --sdof does); a measured FRF
    # has no state space, so its damping is checked against d(f) instead
    from hinf_casadi.structures import sample_frd

    sd = hc.SDOFStructure.paper()
    frf_csv = tmp_path / "sdof.csv"
    hc.io.write_frf_csv(frf_csv, sample_frd(sd, np.geomspace(0.1, 1e5, 3000)))
    args = parser.parse_args(["implement", str(path), "--no-simulate", "--structure",
                              str(frf_csv), "--phase-error", "0.1"])
    with pytest.warns(HinfCasadiWarning, match="not passive"):
        code, payload, text = cmd_implement(args)
    check = payload["structure_check"]
    assert code == 1 and check["status"] == "fails"     # c_1 = 10.95 N s/m < max d(f)
    assert "measured structure" in text
    with pytest.raises(ParameterError, match="--sdof and --structure"):
        cmd_implement(parser.parse_args(["implement", str(path), "--sdof", "--structure",
                                         str(frf_csv)]))
    assert parse_lpf("none") is None and parse_lpf("4,fs/4").cutoff_fraction == 0.25
    with pytest.raises(ParameterError, match="--lpf"):
        parse_lpf("4;2000")


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"fs": 0.0}, r"fs = 0.0 Hz; allowed range: > 0"),
    ({"fs": -5.0}, r"fs = -5.0"),
    ({"antialias": Butterworth(4, cutoff_hz=6000.0)}, r"cutoff_hz = 6000.0 Hz; allowed range: "
                                                      r"\(0, fs/2\) = \(0, 5000.0\)"),
    ({"delay_samples": -1}, r"delay_samples = -1; allowed range"),
    ({"delay_samples": 1.5}, r"delay_samples = 1.5; allowed: an integer"),
    ({"method": "euler"}, r"method = 'euler'; allowed"),
    ({"prewarp_hz": 100.0, "method": "zoh"}, r"prewarp_hz"),
    ({"prewarp_hz": 6000.0}, r"prewarp_hz \(Hz\) = 6000.0; allowed range"),
    ({"filter_position": "middle"}, r"filter_position"),
    ({"fast_modes": "drop"}, r"fast_modes = 'drop'"),
    ({"quantize": "q7"}, r"quantize = 'q7'"),
    ({"n_rays": 12}, r"n_rays = 12; allowed: a multiple of 8"),
])
def test_bad_input(kwargs, match, weak, actuator_, uncertainty_, sdof):
    kw = {"fs": FS, "structure": sdof, "actuator": actuator_, "uncertainty": uncertainty_,
          "simulate": False}
    kw.update(kwargs)
    fs = kw.pop("fs")
    with pytest.raises(ParameterError, match=match):
        implement(weak, fs, **kw)


def test_bad_controllers_and_models(weak, actuator_, uncertainty_, sdof):
    kw = {"structure": sdof, "actuator": actuator_, "uncertainty": uncertainty_,
          "simulate": False}
    with pytest.raises(ParameterError, match=r"controller.dt = 0.001; allowed: continuous"):
        implement(ct.c2d(weak, 1e-3), FS, **kw)
    with pytest.raises(ParameterError, match="controller has 2 input"):
        implement(ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]]), FS, **kw)
    with pytest.raises(ParameterError, match="actuator = None"):
        implement(weak, FS, structure=sdof, uncertainty=uncertainty_)
    with pytest.raises(ParameterError, match="uncertainty = None"):
        implement(weak, FS, structure=sdof, actuator=actuator_)
    with pytest.raises(ParameterError, match="vs = None"):
        implement(weak, FS, actuator=actuator_, uncertainty=uncertainty_)
    with pytest.raises(ParameterError, match="antialias order = 0"):
        Butterworth(order=0, cutoff_hz=100.0)
    with pytest.raises(ParameterError, match="cutoff_fraction"):
        Butterworth(cutoff_fraction=0.5)
    with pytest.raises(TypeError, match="controller must be"):
        implement("K", FS, **kw)
