"""One structure concept: every form of the same structure gives the same answers.

The paper's SDOF object and the plate twin are given as their Structure objects, as
python-control StateSpace and TransferFunction models and (the SDOF object) as a
one-DOF chain; ``robustness`` and ``implement`` must agree across the forms to 1e-6
(relative), and a data-based check on a measured FRF round-trips through the archive
with its design.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.structures import PlateStructure, sample_frd

RTOL = 1e-6


@pytest.fixture(scope="module")
def k2(plant2):
    return hc.synthesize(plant2, order=2)


def _sdof_forms():
    sd = hc.SDOFStructure.paper()
    zeta = sd.damping / (2.0 * math.sqrt(sd.stiffness * sd.mass))
    return {"SDOFStructure": sd,
            "TransferFunction": ct.tf([1.0, 0.0, 0.0], [sd.mass, sd.damping, sd.stiffness]),
            "StateSpace": sd.state_space(),
            "chain": hc.chain_structure([sd.mass], [sd.stiffness], [zeta])}


def _plate_forms():
    plate = PlateStructure.paper(n_modes=3)
    return {"PlateStructure": plate, "StateSpace": plate.system,
            "TransferFunction": ct.ss2tf(plate.system)}


@pytest.mark.parametrize("forms", [_sdof_forms, _plate_forms], ids=["sdof", "plate"])
def test_implement_gives_equal_margins_for_equal_structures(k2, forms):
    margins = {name: hc.implement(k2, fs=10e3, structure=st, simulate=False).margin
               for name, st in forms().items()}
    ref = next(iter(margins.values()))
    assert 0.5 < ref < 3.0, margins          # a real margin, not a degenerate 0 or inf
    for name, m in margins.items():
        assert m == pytest.approx(ref, rel=RTOL), (name, margins)


@pytest.mark.parametrize("forms", [_sdof_forms, _plate_forms], ids=["sdof", "plate"])
def test_robustness_gives_equal_margins_for_equal_structures(k2, forms):
    margins = {name: hc.robustness(k2, structure=st, grid=3, refine=False).margin
               for name, st in forms().items()}
    ref = next(iter(margins.values()))
    for name, m in margins.items():
        assert m == pytest.approx(ref, rel=RTOL), (name, margins)


def test_every_form_has_the_same_driving_point_impedance():
    """Re Z_s = c_1 for the SDOF object in every form (the floor of a sampled check)."""
    f = np.geomspace(1.0, 1e4, 50)
    sd = hc.SDOFStructure.paper()
    for name, st in _sdof_forms().items():
        z = hc.as_structure(st).impedance(f)
        np.testing.assert_allclose(z.real, sd.damping, rtol=1e-8, err_msg=name)


def test_a_measured_frf_check_is_archived_with_its_design(k2, tmp_path):
    sd = hc.SDOFStructure.paper()
    frd = sample_frd(sd, np.geomspace(1.0, 1e4, 1500))
    rep = hc.robustness(k2, structure=frd, grid=5)
    ref = hc.robustness(k2, structure=sd, grid=5)
    assert rep.margin == pytest.approx(ref.margin, rel=1e-5)     # data vs model
    path = hc.save_design(tmp_path / "k2.h5", k2, robustness=rep)
    back = hc.io.load_archive(path)
    assert type(back.robustness) is type(rep)
    assert back.robustness.margin == rep.margin
    assert back.robustness.verdict() == rep.verdict()
    np.testing.assert_array_equal(back.robustness.stable, rep.stable)
    np.testing.assert_allclose(hc.lft.frf(back.design.controller, [1e3]),
                               hc.lft.frf(k2.controller, [1e3]), rtol=0)
