"""Reference plants: every registered gamma is recomputed here."""

from __future__ import annotations

import pytest

import hinf_casadi as hc
from hinf_casadi.exceptions import ParameterError
from hinf_casadi.reference import REFERENCE_PLANTS


@pytest.mark.parametrize("name", sorted(REFERENCE_PLANTS))
def test_reference_gamma(name):
    ref = REFERENCE_PLANTS[name]
    p = ref.plant()
    assert ref.source
    assert hc.check_assumptions(p).regular == ref.regular
    lmi = hc.lmi_synthesis(p)
    g_lmi = lmi.settings["gamma_lmi"]
    assert abs(g_lmi - ref.gamma_opt) <= max(ref.rtol, 1e-6) * ref.gamma_opt
    # certified controller: above the optimum, and close to it
    assert lmi.gamma >= ref.gamma_opt * (1 - max(ref.rtol, 1e-6))
    assert lmi.gamma <= ref.gamma_opt * (1 + 1e-3)
    if ref.regular:
        ric = hc.riccati_synthesis(p)
        b = ric.settings["bisection"]
        assert b["gamma_lo"] <= ref.gamma_opt * (1 + ref.rtol)
        assert b["gamma_hi"] >= ref.gamma_opt * (1 - ref.rtol)
        assert abs(ric.gamma - lmi.gamma) <= 1e-3 * ric.gamma


def test_textbook_value_is_the_closed_form():
    assert REFERENCE_PLANTS["ncf_integrator"].gamma_opt == pytest.approx(2**0.5, rel=1e-15)
    assert REFERENCE_PLANTS["ncf_unstable"].gamma_opt == pytest.approx(2.6131259297527, rel=1e-12)


def test_unknown_reference():
    with pytest.raises(ParameterError, match="allowed"):
        hc.reference_plant("nope")
