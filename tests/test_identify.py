"""Actuator identification from FRFs and the eq (10) box from fits (hinf_casadi.identify)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.identify import (
    ActuatorFit,
    actuator_frf,
    actuator_from_fits,
    identify_actuator,
    uncertainty_from_fits,
)

F = np.geomspace(5.0, 500.0, 300)


def _data(act, kind, noise=0.0, seed=0, kappa=1.0, f=F):
    h = actuator_frf(act, kind, f, force_constant=kappa)
    if noise:
        rng = np.random.default_rng(seed)
        e = rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)
        h = h * (1 + noise * e / math.sqrt(2))
    return ct.frd(h, 2 * np.pi * f)


def _rel(fit, act):
    return {k: abs(fit.parameters[k] / getattr(act, k) - 1)
            for k in ("mass", "stiffness", "damping")}


@pytest.mark.parametrize("kind", ["free_mass_acceleration", "blocked_force"])
def test_exact_data_give_exact_parameters(kind, actuator):
    kw = {"mass": actuator.mass} if kind == "blocked_force" else {}
    fit = identify_actuator(_data(actuator, kind), kind, **kw)
    assert isinstance(fit, ActuatorFit) and fit.kind == kind
    assert max(_rel(fit, actuator).values()) < 1e-9
    assert fit.rms_residual < 1e-10


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_table1_data(seed, actuator):
    """1 % noise: within 1 %, 1 %, 5 % and the intervals behave (seeded)."""
    fit = identify_actuator(_data(actuator, "free_mass_acceleration", 0.01, seed),
                            "free_mass_acceleration")
    rel = _rel(fit, actuator)
    assert rel["mass"] < 0.01 and rel["stiffness"] < 0.01 and rel["damping"] < 0.05
    assert 0.007 < fit.rms_residual < 0.013  # the noise level
    for k, (lo, hi) in fit.intervals.items():
        assert hi / lo < 1.02 if k != "damping" else hi / lo < 1.1  # informative intervals
        # 95 % interval half-width = t * se: about 2 standard errors
        assert abs(math.log(hi / fit.parameters[k]) / fit.standard_errors[k] - 1.97) < 0.02


def test_intervals_cover_the_truth(actuator):
    """95 % intervals over 60 seeded trials: each parameter covered in >= 85 % (P < 0.5 %
    for a correct 95 % interval), and the standard errors are calibrated: the z-scores
    log(estimate / truth) / se have a standard deviation near 1 (not inflated, not narrow)."""
    n = 60
    hits = {"mass": 0, "stiffness": 0, "damping": 0}
    z = {k: [] for k in hits}
    for seed in range(100, 100 + n):
        fit = identify_actuator(_data(actuator, "free_mass_acceleration", 0.01, seed),
                                "free_mass_acceleration")
        for k, c in fit.covers(actuator).items():
            hits[k] += c
            z[k].append(math.log(fit.parameters[k] / getattr(actuator, k))
                        / fit.standard_errors[k])
    assert all(h >= 0.85 * n for h in hits.values()), hits
    for k, zs in z.items():
        assert 0.7 < np.std(zs) < 1.3, (k, np.std(zs))
        assert abs(np.mean(zs)) < 0.5, (k, np.mean(zs))  # no bias (0.13 = 1 / sqrt(60))


def test_intervals_scale_with_the_noise(actuator):
    widths = []
    for noise in (0.005, 0.02):
        fit = identify_actuator(_data(actuator, "free_mass_acceleration", noise, 7),
                                "free_mass_acceleration")
        widths.append(fit.standard_errors["damping"])
    assert 3.0 < widths[1] / widths[0] < 5.0  # proportional to the noise (x4)


def test_blocked_force_mass_uncertainty_widens_the_intervals(actuator):
    d = _data(actuator, "blocked_force", 0.01, 3)
    a = identify_actuator(d, "blocked_force", mass=actuator.mass)
    b = identify_actuator(d, "blocked_force", mass=actuator.mass, mass_std=0.002)
    assert a.mass_source == "given" and a.parameters["mass"] == actuator.mass
    assert a.intervals["mass"] == (actuator.mass, actuator.mass)
    assert b.standard_errors["stiffness"] > a.standard_errors["stiffness"]
    # log k = log(k/m) + log m: the variances add
    se = math.hypot(a.standard_errors["stiffness"], 0.002 / actuator.mass)
    assert abs(b.standard_errors["stiffness"] / se - 1) < 1e-9


@pytest.mark.parametrize("kind", ["free_mass_acceleration", "blocked_force"])
def test_force_constant(kind, actuator):
    fit = identify_actuator(_data(actuator, kind, 0.01, 5, kappa=2.5), kind,
                            mass=actuator.mass, force_constant=True)
    assert abs(fit.force_constant / 2.5 - 1) < 0.01
    assert abs(fit.parameters["stiffness"] / actuator.stiffness - 1) < 0.01


def test_band_selects_frequencies(actuator):
    fit = identify_actuator(_data(actuator, "free_mass_acceleration"), "free_mass_acceleration",
                            band=(10.0, 100.0))
    assert fit.frequency_hz[0] >= 10.0 and fit.frequency_hz[-1] <= 100.0


def test_bad_input(actuator):
    d = _data(actuator, "blocked_force")
    with pytest.raises(hc.ParameterError, match="pass mass="):
        identify_actuator(d, "blocked_force")
    with pytest.raises(hc.ParameterError, match="do not pass mass="):
        identify_actuator(d, "free_mass_acceleration", mass=0.2)
    with pytest.raises(hc.ParameterError, match="kind"):
        identify_actuator(d, "stiffness")
    h = np.asarray(d.frdata)[0, 0].copy()
    h[4] = np.nan
    with pytest.raises(hc.ParameterError, match=r"response \[4\]"):
        identify_actuator(ct.frd(h, 2 * np.pi * F), "blocked_force", mass=0.2)
    f = F.copy()
    f[8] = f[7]
    with pytest.raises(hc.ParameterError, match="duplicate"):
        identify_actuator(ct.frd(np.asarray(d.frdata)[0, 0], 2 * np.pi * f), "blocked_force",
                          mass=0.2)
    with pytest.raises(hc.ParameterError, match="SISO"):
        identify_actuator(ct.frd(np.ones((2, 1, F.size)), 2 * np.pi * F), "blocked_force")
    # u -> proof-mass displacement (falls at -40 dB/decade): not this kind
    disp = actuator_frf(actuator, "free_mass_acceleration", F) / (2j * np.pi * F) ** 2
    with pytest.raises(hc.ParameterError, match="check the kind and units"):
        identify_actuator(ct.frd(disp, 2 * np.pi * F), "free_mass_acceleration")


def test_box_from_several_fits(actuator):
    """Fits at two 'temperatures' (k0 -10 %, +10 %): the box contains both intervals."""
    cold = hc.ProofMassActuator(actuator.mass, 1.1 * actuator.stiffness, 0.9 * actuator.damping)
    warm = hc.ProofMassActuator(actuator.mass, 0.9 * actuator.stiffness, 1.2 * actuator.damping)
    fits = [identify_actuator(_data(a, "free_mass_acceleration", 0.01, i),
                              "free_mass_acceleration") for i, a in enumerate((cold, warm))]
    nominal = actuator_from_fits(fits)
    unc = uncertainty_from_fits(fits)
    for f in fits:
        for key, e in (("stiffness", unc.stiffness), ("damping", unc.damping)):
            lo, hi = f.intervals[key]
            c = getattr(nominal, key)
            assert c - e <= lo + 1e-9 * c and hi <= c + e + 1e-9 * c
    assert abs(unc.stiffness / (0.1 * actuator.stiffness) - 1) < 0.05
    big = uncertainty_from_fits(fits, inflate=1.5)
    assert np.isclose(big.stiffness, 1.5 * unc.stiffness)
    with pytest.raises(hc.ParameterError, match="allowed range"):
        uncertainty_from_fits(fits, hc.ProofMassActuator(actuator.mass, 200.0, 1.0))
    one = uncertainty_from_fits(fits[0])
    assert one.stiffness < unc.stiffness


def test_inconsistent_masses_warn(actuator):
    heavy = hc.ProofMassActuator(1.2 * actuator.mass, actuator.stiffness, actuator.damping)
    fits = [identify_actuator(_data(a, "free_mass_acceleration", 0.005, 9),
                              "free_mass_acceleration") for a in (actuator, heavy)]
    with pytest.warns(hc.HinfCasadiWarning, match="do not overlap"):
        actuator_from_fits(fits)


def test_fit_plot_and_summary(actuator):
    fit = identify_actuator(_data(actuator, "free_mass_acceleration", 0.01, 1),
                            "free_mass_acceleration")
    fig = fit.plot()
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert any("(m/s^2)/N" in s for s in labels) and any("[deg]" in s for s in labels)
    assert "[Hz]" in fig.axes[-1].get_xlabel()
    assert "95% intervals" in fit.summary()


def test_a_structure_frf_is_not_an_actuator_fit():
    """The plate twin's driving-point accelerance is refused by the residual check."""
    from hinf_casadi.structures import PlateStructure

    plate = PlateStructure.paper(n_modes=6)
    f = np.geomspace(20.0, 2e3, 400)
    data = ct.frd(plate.accelerance(f), 2 * np.pi * f)
    with pytest.raises(hc.ParameterError, match="rms relative residual"):
        identify_actuator(data, "free_mass_acceleration")
    with pytest.raises(hc.ParameterError, match="max_rms_residual"):
        identify_actuator(_data(hc.ProofMassActuator.paper(), "free_mass_acceleration"),
                          max_rms_residual=0.0)
