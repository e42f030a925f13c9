"""The plate twin of Section 5: Ritz model, modal system, calibration.

Modules: hinf_casadi.structures.plate and hinf_casadi.paper.plate.
"""

from __future__ import annotations

from dataclasses import replace

import control as ct
import numpy as np
import pytest
import scipy.linalg as sl

import hinf_casadi as hc
from hinf_casadi.lft import frf
from hinf_casadi.paper.plate import PAPER_PLATE_PEAKS_HZ, calibrate_plate
from hinf_casadi.structures import PlateStructure, frf_kind


@pytest.fixture(scope="module")
def plate():
    return PlateStructure.paper()


def test_bare_plate_matches_the_clamped_cantilever(plate):
    """139 / 413 / 860 Hz for the ideally clamped 190 x 248 x 10 mm aluminium plate."""
    f = plate.bare().natural_frequencies_hz[:3]
    assert np.allclose(f, [138.9, 413.2, 859.6], rtol=2e-3)
    # first bending against the Euler-Bernoulli strip with the plate modulus D:
    # f1 = 1.8751^2 / (2 pi b^2) sqrt(D / (rho h)); a plate's is within 2 % of it
    beam = 1.8751**2 / (2 * np.pi * plate.length**2) * np.sqrt(
        plate.flexural_rigidity / (plate.density * plate.thickness))
    assert abs(f[0] / beam - 1) < 0.02


def test_ritz_basis_is_converged(plate):
    finer = replace(plate, basis=(12, 14))
    assert np.allclose(finer.natural_frequencies_hz[:4], plate.natural_frequencies_hz[:4],
                       rtol=1e-3)


def test_uncontrolled_peaks_are_the_papers(plate, actuator):
    """With the Table 1 actuator mounted (actual_system): 114 Hz and 257 Hz within 2 %."""
    zero = ct.ss([], [], [], [[0.0]])
    res = hc.peak_reduction(
        zero, structure=plate, actuator=actuator, band=(50.0, 1000.0)
    ).resonances
    peaks = [r.frequency_hz for r in res]
    for target in PAPER_PLATE_PEAKS_HZ:
        nearest = min(peaks, key=lambda f, t=target: abs(f - t))
        assert abs(nearest / target - 1) < 0.02
    assert abs(peaks[0] / 114.0 - 1) < 2e-3 and abs(peaks[1] / 257.0 - 1) < 2e-3


def test_calibration_recovers_the_stored_clamp(plate, actuator):
    p, info = calibrate_plate(actuator=actuator)
    assert info["residual"] < 1e-4
    assert abs(info["k_t"] / plate.clamp_translational_stiffness - 1) < 0.01
    assert abs(info["k_r"] / plate.clamp_rotational_stiffness - 1) < 0.01
    with pytest.raises(hc.ParameterError, match="reaches only"):  # ratio 1.3: no clamp can
        calibrate_plate((114.0, 150.0), actuator, base=replace(plate, basis=(5, 5)))


def test_modal_system_equals_the_direct_ritz_response(plate):
    """All Ritz modes, no damping: the modal sum equals -w^2 N^T (K - w^2 M)^-1 N."""
    from hinf_casadi.structures.plate import _legendre_rows, _modes_cached

    p = replace(plate, damping_ratio=0.0, n_modes=plate.basis[0] * plate.basis[1])
    w_r, phi, V = _modes_cached(p)
    # rebuild M from the mass-normalized eigenvectors: V^T M V = I => M = V^-T V^-1
    Vi = np.linalg.inv(V)
    M = Vi.T @ Vi
    Kmat = M @ V @ np.diag(w_r**2) @ Vi
    nx, ny = p.basis
    xb, yb = p.actuator_point
    N = np.kron(_legendre_rows(nx, np.array([2 * xb / p.width - 1]), 1.0)[0][:, 0],
                _legendre_rows(ny, np.array([2 * yb / p.length - 1]), 1.0)[0][:, 0])
    w = 2 * np.pi * np.array([50.0, 180.0, 700.0, 3000.0])
    direct = np.array([-x * x * N @ sl.solve(Kmat - x * x * M, N) for x in w])
    modal = frf(p.system, w)[:, 0, 0]
    assert np.max(np.abs(modal / direct - 1)) < 1e-6
    assert np.isclose(float(p.system.D[0, 0]), float(np.sum(phi**2)), rtol=1e-12)


def test_plate_is_a_passive_accelerance(plate):
    assert frf_kind(plate.system)[0] == "accelerance (force -> acceleration), grounded"
    f = np.geomspace(5.0, 5e3, 400)
    Y = frf(plate.system, 2 * np.pi * f)[:, 0, 0] / (2j * np.pi * f)
    assert np.all(Y.real >= -1e-12 * np.abs(Y))  # mobility is positive real


def test_plate_is_accepted_wherever_a_structure_is(actuator, uncertainty):
    plate = PlateStructure.paper(n_modes=4)
    K = ct.ss([[-1e3]], [[1.0]], [[-1e-2]], [[0.0]])  # a weak stable controller
    a = hc.robustness(
        K, actuator=actuator, uncertainty=uncertainty, structure=plate, grid=3, refine=False
    )
    b = hc.robustness(
        K, actuator=actuator, uncertainty=uncertainty, structure=plate.system, grid=3, refine=False
    )
    assert a.margin == b.margin and "paper plate twin" in a.model
    assert hc.actual_system(plate, actuator).nstates == 2 * plate.n_modes + 2
    r = hc.peak_reduction(K, structure=plate, actuator=actuator)
    assert r.stable == bool(a.nominal_stable)


def test_mode_shape_is_mass_normalized(plate):
    """int rho h phi^2 dA + M_B phi(B)^2 = 1 (Gauss quadrature on the plate)."""
    t, wq = np.polynomial.legendre.leggauss(30)
    x = plate.width * (t + 1) / 2
    y = plate.length * (t + 1) / 2
    X, Y = np.meshgrid(x, y, indexing="ij")
    W = np.outer(wq, wq) * plate.width * plate.length / 4
    for mode in (0, 1):
        phi = plate.shape(mode, X, Y)
        m = plate.density * plate.thickness * np.sum(W * phi**2) + plate.fixed_mass * float(
            plate.shape(mode, *plate.actuator_point)) ** 2
        assert abs(m - 1) < 1e-8
        assert np.isclose(float(plate.shape(mode, *plate.actuator_point)),
                          plate.participation[mode], rtol=1e-10)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("thickness", -0.01, "thickness"), ("poisson", 0.5, "poisson"),
    ("actuator_point", (0.3, 0.1), "actuator_point x"), ("damping_ratio", -0.1, "damping"),
    ("n_modes", 0, "n_modes"), ("basis", (2, 12), "basis"),
])
def test_bad_parameters(field, value, match):
    with pytest.raises(hc.ParameterError, match=match):
        PlateStructure(**{field: value})
