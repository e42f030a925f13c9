"""Old names and call forms still work until 0.3, with a DeprecationWarning naming the new."""

from __future__ import annotations

import importlib
import sys

import control as ct
import numpy as np
import pytest
from _designs import paper_design

import hinf_casadi as hc


def test_freqresp_is_frf_with_a_warning():
    sys_ = ct.ss([[-1.0, 5.0], [-5.0, -1.0]], [[1.0], [0.0]], [[1.0, 0.0]], [[0.1]])
    w = np.array([0.0, 3.0, 7.0])
    with pytest.deprecated_call(match="hinf_casadi.lft.frf"):
        old = hc.freqresp(sys_, w)
    np.testing.assert_array_equal(old, hc.lft.frf(sys_, w))


@pytest.mark.parametrize("name", sorted(hc._MOVED))
def test_every_moved_top_level_name_warns_and_is_the_same_object(name):
    target = hc._MOVED[name]
    module, new = target if isinstance(target, tuple) else (target, name)
    with pytest.deprecated_call(match=f"use {module}.{new}"):
        old = getattr(hc, name)
    assert old is getattr(importlib.import_module(module), new)


def test_an_unknown_top_level_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        hc.no_such_name  # noqa: B018


def test_design_gamma_bound_is_gamma_claimed():
    d = paper_design()
    with pytest.deprecated_call(match="gamma_claimed"):
        assert d.gamma_bound == d.gamma_claimed


def test_report_frequencies_gained_hz_suffix():
    rep = hc.robustness(paper_design(), grid=3, structure=hc.SDOFStructure.paper())
    for old in ("critical_frequency", "worst_frequency", "peak_frequency",
                "closed_loop_peak_frequency"):
        with pytest.deprecated_call(match=f"{old}_hz"):
            val = getattr(rep, old)
        np.testing.assert_array_equal(val, getattr(rep, old + "_hz"))


@pytest.mark.parametrize(("module", "name", "new"), [
    ("hinf_casadi.archive", "save_design", "hinf_casadi.io"),
    ("hinf_casadi.reduction", "balanced_truncation", "hinf_casadi.synthesis")])
def test_old_module_paths_warn_and_still_import(module, name, new):
    sys.modules.pop(module, None)
    with pytest.deprecated_call(match="removed in hinf_casadi 0.3"):
        mod = importlib.import_module(module)
    assert getattr(mod, name) is getattr(importlib.import_module(new), name)


@pytest.mark.parametrize(("module", "name", "new"), [
    ("hinf_casadi.frd", "validate_frd", "hinf_casadi.structures"),
    ("hinf_casadi.frd", "frd_robustness", "hinf_casadi.robust.measured"),
    ("hinf_casadi.plate", "PlateStructure", "hinf_casadi.structures"),
    ("hinf_casadi.plate", "table3_analog", "hinf_casadi.paper"),
    ("hinf_casadi.reference", "PAPER_TABLE2", "hinf_casadi.paper"),
    ("hinf_casadi.benchmark", "run", "hinf_casadi.paper.benchmark"),
    ("hinf_casadi.models", "SDOFStructure", "hinf_casadi.structures"),
    ("hinf_casadi.analysis", "paper_frf", "hinf_casadi.paper")])
def test_moved_module_attributes_warn(module, name, new):
    mod = importlib.import_module(module)
    with pytest.deprecated_call(match=f"use {new}.{name}"):
        old = getattr(mod, name)
    assert old is getattr(importlib.import_module(new), name)


def test_old_positional_forms_warn_and_give_the_same_result():
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    K = ct.ss([[-1e3]], [[1.0]], [[-1e-5]], [[0.0]])
    sdof = hc.SDOFStructure.paper()
    with pytest.deprecated_call(match="keywords: actuator=, uncertainty="):
        old = hc.passivity(K, act, unc)
    assert old.margin == hc.passivity(K, actuator=act, uncertainty=unc).margin
    with pytest.deprecated_call(match=r"peak_reduction\(structure, actuator, controller\)"):
        old = hc.peak_reduction(sdof, act, K)
    new = hc.peak_reduction(K, structure=sdof, actuator=act)
    assert old.reduction_db == new.reduction_db
    with pytest.deprecated_call(match="closed_loop"):
        old = hc.closed_loop(sdof, act, K)
    np.testing.assert_array_equal(old.A, hc.closed_loop(K, structure=sdof, actuator=act).A)
    with pytest.raises(TypeError, match="multiple values for actuator"), \
            pytest.deprecated_call():
        hc.passivity(K, act, actuator=act)


def test_robustness_function_does_not_shadow_a_module():
    import hinf_casadi.robust as robust_pkg

    assert callable(hc.robustness) and hc.robustness is robust_pkg.robustness
    assert hc.robust is robust_pkg
