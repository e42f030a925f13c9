"""Reference plants: every registered gamma and every proven bracket is recomputed here."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sl
from _designs import designed

import hinf_casadi as hc
from hinf_casadi.exceptions import ParameterError
from hinf_casadi.paper import REFERENCE_PLANTS
from hinf_casadi.scaling import scale_plant
from hinf_casadi.synthesis.riccati import riccati_gamma_test


@pytest.mark.parametrize("name", sorted(REFERENCE_PLANTS))
def test_reference_gamma(name):
    ref = REFERENCE_PLANTS[name]
    p = ref.plant()
    assert ref.source and ref.proven
    assert hc.synthesis.check_assumptions(p).regular == ref.regular
    lmi = designed(hc.synthesis.lmi_synthesis, p)
    g_lmi = lmi.settings["gamma_lmi"]
    assert abs(g_lmi - ref.gamma_opt) <= max(ref.rtol, 1e-6) * ref.gamma_opt
    # certified controller: above the optimum, and close to it
    assert lmi.gamma >= ref.gamma_opt * (1 - max(ref.rtol, 1e-6))
    assert lmi.gamma <= ref.gamma_opt * (1 + 1e-3)
    if ref.regular:
        ric = hc.synthesis.riccati_synthesis(p)
        b = ric.settings["bisection"]
        assert b["gamma_lo"] <= ref.gamma_opt * (1 + ref.rtol)
        assert b["gamma_hi"] >= ref.gamma_opt * (1 - ref.rtol)
        assert abs(ric.gamma - lmi.gamma) <= 1e-3 * ric.gamma
    if ref.gamma_lower is not None:
        # the proven lower end: no controller exists at that level (Riccati test)
        assert not riccati_gamma_test(scale_plant(p)[0].blocks(), ref.gamma_lower).feasible
    if ref.gamma_upper is not None:
        # the proven upper end: a certified controller at or below it exists
        best = min(lmi.gamma, ric.gamma if ref.regular else math.inf)
        assert ref.gamma_upper <= best * (1 + 1e-6)


def test_controller2_upper_end_is_an_order2_design():
    """The registry's proven upper end for the paper's plant is a certified order-2 design."""
    ref = REFERENCE_PLANTS["paper_controller2"]
    d = hc.synthesize(ref.plant(), order=2, seed=0)
    g = hc.certify(ref.plant(), d.controller).gamma
    assert g == pytest.approx(ref.gamma_upper, rel=1e-6)
    assert ref.gamma_lower < g < d.settings["gamma_lower_bound"] * (1 + 1e-3)


@pytest.mark.parametrize("a", [0.0, 1.0])
def test_ncf_closed_form_from_riccati_solutions(a):
    """gamma_opt = sqrt(1 + rho(X Z)), X and Z solved here from the two Riccati equations."""
    A, B, C = np.array([[a]]), np.array([[1.0]]), np.array([[1.0]])
    X = sl.solve_continuous_are(A, B, C.T @ C, np.eye(1))      # control Riccati
    Z = sl.solve_continuous_are(A.T, C.T, B @ B.T, np.eye(1))  # filter Riccati
    expect = math.sqrt(1.0 + float(np.max(np.abs(np.linalg.eigvals(X @ Z)))))
    name = "ncf_integrator" if a == 0.0 else "ncf_unstable"
    assert REFERENCE_PLANTS[name].gamma_opt == pytest.approx(expect, rel=1e-12)
    assert hc.synthesize(REFERENCE_PLANTS[name].plant()).gamma == pytest.approx(expect,
                                                                                rel=1e-3)


def test_unknown_reference():
    with pytest.raises(ParameterError, match="allowed"):
        hc.paper.reference_plant("nope")
