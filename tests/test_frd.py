"""Measured structures (FRD) in the robustness check and the reduction: hinf_casadi.frd.

The FRD path is checked against the exact state-space path on models sampled as FRD:
alpha*, the Nyquist count, the grid maps, the predicted closed loop and the reduction.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.analysis.measured import FRDPeakReduction, frd_closed_loop, frd_open_loop
from hinf_casadi.lft import frf
from hinf_casadi.robust.measured import FRDRobustnessReport
from hinf_casadi.structures import frf_kind, sample_frd, validate_frd

F = np.geomspace(1.0, 1e4, 600)


@pytest.fixture(scope="module")
def k2():
    return hc.synthesize(hc.paper.reference_plant("paper_controller2")).controller


@pytest.fixture(scope="module")
def sdof():
    return hc.SDOFStructure.paper()


@pytest.fixture(scope="module")
def two_mode():
    """A grounded 2-DOF chain: two modes in the control band."""
    return hc.chain_structure([1.2, 0.4], [1.0e6, 1.5e6], [0.005, 0.01], at=1)


@pytest.fixture(scope="module")
def data(sdof):
    return sample_frd(sdof, F)


def _scaled(K, g):
    return ct.ss(K.A, K.B, g * np.asarray(K.C), g * np.asarray(K.D))


# ------------------------------------------------------------------------- against the model


@pytest.mark.parametrize("which", ["sdof", "two_mode"])
def test_margin_matches_state_space(which, k2, actuator, uncertainty, request):
    st = request.getfixturevalue(which)
    ref = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=st, grid=3)
    rep = hc.robustness(
        k2, actuator=actuator, uncertainty=uncertainty, structure=sample_frd(st, F), grid=3
    )
    assert isinstance(rep, FRDRobustnessReport)
    assert rep.nominal_stable and ref.nominal_stable
    # minima refined between the samples with the interpolated FRF (smooth near 28 Hz)
    assert abs(rep.margin - ref.margin) <= 1e-4 * ref.margin
    assert abs(rep.critical_frequency_hz - ref.critical_frequency_hz) <= \
        1e-3 * ref.critical_frequency_hz
    assert not rep.certified and rep.data_based and not rep.limited_by_coverage
    assert "data-based, over 1-1e+04 Hz" in rep.summary()
    assert "not a certificate" in rep.verdict()


@pytest.mark.parametrize(("gain", "unstable"), [(1.0, 0), (10.0, 0), (30.0, 2)])
def test_nyquist_count_matches_eigenvalues(gain, unstable, k2, actuator, uncertainty, sdof,
                                           data):
    K = _scaled(k2, gain)
    lam = np.linalg.eigvals(np.asarray(hc.closed_loop(K, structure=sdof, actuator=actuator).A))
    assert int(np.count_nonzero(lam.real > 0)) == unstable  # the premise of the case
    rep = hc.robustness(K, actuator=actuator, uncertainty=uncertainty, structure=data, grid=2)
    assert rep.nyquist.resolved
    assert rep.nyquist.closed_loop_unstable == unstable
    assert rep.nominal_stable == (unstable == 0)
    if unstable:
        assert rep.margin == 0.0 and not rep.robust_on_data
        red = hc.peak_reduction(K, structure=data, actuator=actuator)
        assert not red.stable and math.isnan(red.reduction_db)
        assert "UNSTABLE by the Nyquist test (Z = 2)" in red.summary()


def test_grid_maps_match_state_space(k2, actuator, uncertainty, sdof, data):
    ref = hc.robustness(
        k2, actuator=actuator, uncertainty=uncertainty, structure=sdof, grid=5, refine=False
    )
    rep = hc.robustness(
        k2, actuator=actuator, uncertainty=uncertainty, structure=data, grid=5, refine=False
    )
    assert np.array_equal(rep.stable, ref.stable)
    assert np.allclose(rep.delta_k, ref.delta_k) and np.allclose(rep.delta_c, ref.delta_c)
    # peaks located between the samples (0.67 % spacing, half-power width 1 %) by local
    # quadratics of 1/T: 0.005 dB and 2e-4 relative at this resolution
    assert np.nanmax(np.abs(rep.reduction_db - ref.reduction_db)) < 0.05
    assert abs(rep.nominal_reduction_db - ref.nominal_reduction_db) < 0.05
    assert np.nanmax(np.abs(rep.peak_frequency_hz / ref.peak_frequency_hz - 1)) < 1e-3


def test_predicted_closed_loop_at_box_points(k2, actuator, uncertainty, sdof, data):
    rep = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=data, grid=2)
    w = 2 * np.pi * F
    for dk, dc in ((0.0, 0.0), (1.0, -1.0), (-0.7, 0.4)):
        act = uncertainty.actual(actuator, dk, dc)
        ref_cl = frf(hc.closed_loop(k2, structure=sdof, actuator=act), w)[:, 0, 0]
        ref_ol = frf(hc.analysis.open_loop(sdof, act), w)[:, 0, 0]
        got_cl = np.asarray(rep.closed_loop(dk, dc).frdata)[0, 0]
        got_ol = np.asarray(rep.open_loop(dk, dc).frdata)[0, 0]
        assert np.max(np.abs(got_cl / ref_cl - 1)) < 1e-8
        assert np.max(np.abs(got_ol / ref_ol - 1)) < 1e-8
    direct = np.asarray(frd_closed_loop(k2, structure=data, actuator=actuator).frdata)[0, 0]
    assert np.allclose(direct, np.asarray(rep.closed_loop().frdata)[0, 0], rtol=1e-12)
    assert np.allclose(np.asarray(frd_open_loop(data, actuator).frdata)[0, 0],
                       np.asarray(rep.open_loop().frdata)[0, 0], rtol=1e-12)


def test_peak_reduction_matches_state_space(k2, actuator, two_mode):
    ref = hc.peak_reduction(k2, structure=two_mode, actuator=actuator)
    got = hc.peak_reduction(k2, structure=sample_frd(two_mode, F), actuator=actuator)
    assert isinstance(got, FRDPeakReduction) and got.data_based and got.stable
    assert len(got.resonances) == len(ref.resonances) == 2
    for a, b in zip(got.resonances, ref.resonances, strict=True):
        assert abs(a.frequency_hz / b.frequency_hz - 1) < 1e-3  # a sixth of a grid step
        assert abs(a.reduction_db - b.reduction_db) < 0.05
    assert abs(got.peak_to_peak_db - ref.peak_to_peak_db) < 0.5  # 1-1e4 Hz vs 1-1e5 Hz
    assert math.isnan(got.max_pole_real)
    assert got.summary().startswith("data-based over 1-1e+04 Hz")


@pytest.mark.parametrize("component", ["k", "c"])
def test_one_uncertain_parameter(component, k2, actuator, sdof, data):
    unc = (hc.ActuatorUncertainty(0.5 * actuator.stiffness, 0.0) if component == "k" else
           hc.ActuatorUncertainty(0.0, 0.5 * actuator.damping))
    ref = hc.robustness(k2, actuator=actuator, uncertainty=unc, structure=sdof, grid=2)
    rep = hc.robustness(k2, actuator=actuator, uncertainty=unc, structure=data, grid=2)
    assert abs(rep.margin - ref.margin) <= 1e-6 * ref.margin


def test_transfer_function_structure_is_accepted(k2, actuator, uncertainty, sdof):
    m, k, c = sdof.mass, sdof.stiffness, sdof.damping
    G = ct.tf([1.0, 0.0, 0.0], [m, c, k])
    ref = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=sdof, grid=2)
    rep = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=G, grid=2)
    assert abs(rep.margin - ref.margin) <= 1e-9 * ref.margin
    assert hc.actual_system(G, actuator).nstates == 4


# --------------------------------------------------------------------------- noise, coverage


@pytest.mark.parametrize("seed", [0, 1])
def test_noisy_data_widen_the_report_not_crash(seed, k2, actuator, uncertainty, sdof):
    ref = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=sdof, grid=2)
    rep = hc.robustness(
        k2,
        actuator=actuator,
        uncertainty=uncertainty,
        structure=sample_frd(sdof, np.geomspace(1, 1e4, 2000), noise=0.01, seed=seed),
        grid=2,
    )
    assert rep.nominal_stable and rep.nyquist.resolved
    assert abs(rep.margin / ref.margin - 1) < 0.05


def test_data_starting_too_high_limit_the_margin(k2, actuator, uncertainty, sdof):
    """Controller 2 is not passive below ~22 Hz; data from 30 Hz miss its critical 28 Hz."""
    ref = hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=sdof, grid=2)
    rep = hc.robustness(
        k2,
        actuator=actuator,
        uncertainty=uncertainty,
        structure=sample_frd(sdof, np.geomspace(30, 1e4, 500)),
        grid=2,
    )
    assert rep.limited_by_coverage and "LIMITED by the data coverage" in rep.margin_method
    assert rep.margin == rep.coverage_margin < rep.margin_data
    assert 0 < rep.margin <= ref.margin  # a lower bound under the stated assumptions
    with pytest.warns(hc.HinfCasadiWarning, match="stability undetermined"):
        rep = hc.robustness(
            k2,
            actuator=actuator,
            uncertainty=uncertainty,
            structure=sample_frd(sdof, np.geomspace(50, 1e4, 500)),
            grid=2,
        )
    assert math.isnan(rep.margin) and not rep.nominal_stable and not rep.robust_on_data
    assert "undetermined" in rep.summary()


# ------------------------------------------------------------------------------- bad input


def _frd(h, f):
    return ct.frd(np.asarray(h).reshape(1, 1, -1), 2 * np.pi * np.asarray(f))


def test_bad_frequencies_and_values(data):
    h = np.asarray(data.frdata)[0, 0]
    f = F.copy()
    f[10] = f[9]
    with pytest.raises(hc.ParameterError, match=r"duplicate frequencies: \[9\]"):
        validate_frd(_frd(h, f))
    f = F.copy()
    f[20], f[21] = f[21], f[20]
    with pytest.raises(hc.ParameterError, match=r"non-increasing frequencies: \[20\]"):
        validate_frd(_frd(h, f))
    hn = h.copy()
    hn[5] = np.nan
    with pytest.raises(hc.ParameterError, match=r"response \[5\]"):
        validate_frd(_frd(hn, F))
    f = F.copy()
    f[0] = 0.0
    with pytest.raises(hc.ParameterError, match="drop a DC bin"):
        validate_frd(_frd(h, f))
    with pytest.raises(hc.ParameterError, match="SISO"):
        validate_frd(ct.frd(np.ones((2, 1, F.size)), 2 * np.pi * F))
    with pytest.raises(hc.ParameterError, match=">= 8"):
        validate_frd(_frd(h[:5], F[:5]))


@pytest.mark.parametrize(("power", "name"), [(2, "receptance"), (1, "mobility")])
def test_wrong_units_are_named(power, name, k2, actuator, uncertainty, data):
    """A receptance (or mobility) passed as a structure is rejected, data and model alike."""
    h = np.asarray(data.frdata)[0, 0] / (2j * np.pi * F) ** power
    with pytest.raises(hc.ParameterError, match=f"looks like a {name}"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=_frd(h, F))
    with pytest.raises(hc.ParameterError, match=f"looks like a {name}"):
        hc.peak_reduction(k2, structure=_frd(h, F), actuator=actuator)
    sdof = hc.SDOFStructure.paper()
    num = {2: [1.0], 1: [1.0, 0.0]}[power]
    G = ct.tf(num, [sdof.mass, sdof.damping, sdof.stiffness])
    assert frf_kind(ct.ss(G))[0].startswith(name)
    with pytest.raises(hc.ParameterError, match=f"looks like a {name}"):
        hc.actual_system(G, actuator)
    with pytest.raises(hc.ParameterError, match=f"looks like a {name}"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=G, grid=2)


def test_free_structure_accelerance_is_accepted(actuator):
    """A free mass on a flexible one (accelerance flat at both ends) is an accelerance."""
    k, m1, m2 = 1e6, 0.5, 1.0  # states x1, x2, v1, v2; force and acceleration at mass 1
    A = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                  [-k / m1, k / m1, 0.0, 0.0], [k / m2, -k / m2, 0.0, 0.0]])
    sys = ct.ss(A, [[0.0], [0.0], [1 / m1], [0.0]], A[2:3], [[1 / m1]])
    kind = frf_kind(sys)[0]
    assert kind == "accelerance (force -> acceleration), free"
    assert hc.actual_system(sys, actuator).nstates == 6


def test_frd_cannot_make_a_state_space_loop(actuator, data):
    with pytest.raises(hc.ParameterError, match="measured data have no state space"):
        hc.actual_system(data, actuator)


def test_band_outside_data_and_bad_box(k2, actuator, uncertainty, data):
    with pytest.raises(hc.ParameterError, match="band"):
        hc.robustness(
            k2,
            actuator=actuator,
            uncertainty=uncertainty,
            structure=sample_frd(hc.SDOFStructure.paper(), np.geomspace(1, 40, 50)),
        )
    with pytest.raises(hc.ParameterError, match="c_0m <= 0"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=data, box=2.0)
    with pytest.raises(hc.ParameterError, match="grid"):
        hc.robustness(k2, actuator=actuator, uncertainty=uncertainty, structure=data, grid=1)


def test_sample_frd_noise_is_seeded(sdof):
    a = sample_frd(sdof, F, noise=0.01, seed=3)
    b = sample_frd(sdof, F, noise=0.01, seed=3)
    c = sample_frd(sdof, F)
    assert np.array_equal(a.frdata, b.frdata)
    rel = np.abs(np.asarray(a.frdata) / np.asarray(c.frdata) - 1).ravel()
    assert 0.005 < np.sqrt(np.mean(rel**2)) < 0.015  # E|e|^2 = noise^2
    with pytest.raises(hc.ParameterError, match="seed"):
        sample_frd(sdof, F, noise=0.01)


def test_report_plot_has_units(k2, actuator, uncertainty, data):
    fig = hc.robustness(
        k2, actuator=actuator, uncertainty=uncertainty, structure=data, grid=2
    ).plot()
    ax = fig.axes[0]
    assert "[Hz]" in ax.get_xlabel() and "[1]" in ax.get_ylabel()
