"""COMPleib data (tests/data/compleib) and small fixed-order designs on it.

The data are checked against their sha256 and the library's stated
dimensions, and a few open-loop spectra are checked against values known
independently of the file (closed forms of the small matrices, and the VTOL
helicopter HE1 of Keel, Bhattacharyya & Howze 1988, eigenvalues
0.2758 +- 0.2576 j, -0.2325, -2.0727). The designs are small problems at
orders 0 and 1 (each well under a second); the whole library is run by
``benchmarks/compleib.py``.
"""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest
from _designs import compleib_data

import hinf_casadi as hc

cd = compleib_data()


def _design(plant, order, **kw):
    """A fixed-order design with the notes of singular plants silenced (they are expected)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)
        return hc.synthesize(plant, order=order, seed=0, **kw)


def _certified(d, plant):
    cl = plant.closed_loop(d.controller)
    assert d.stable and np.linalg.eigvals(np.asarray(cl.A)).real.max() < 0
    g, _ = hc.hinf_norm(cl)
    assert g == pytest.approx(d.gamma, rel=1e-6)
    return g


# --------------------------------------------------------------------------- the data


def test_checksum_and_count():
    import hashlib

    assert hashlib.sha256(cd.DATA.read_bytes()).hexdigest() == cd.SHA256
    assert len(cd.names()) == 73
    assert {"AC15", "HE4", "HF2D11", "DLR2", "REA4", "NN2"} <= set(cd.names())


def test_stated_dimensions_and_finite_entries():
    """Every problem's blocks have the sizes (nx, nw, nu, nz, ny) the library states."""
    for name in cd.names():
        p = cd.problem(name)
        nx, nw, nu, nz, ny = (p[k] for k in ("nx", "nw", "nu", "nz", "ny"))
        shapes = {"A": (nx, nx), "B1": (nx, nw), "B": (nx, nu), "C1": (nz, nx),
                  "C": (ny, nx), "D11": (nz, nw), "D12": (nz, nu), "D21": (ny, nw)}
        for k, shape in shapes.items():
            assert p[k].shape == shape, (name, k)
            assert np.all(np.isfinite(p[k])), (name, k)
        g = cd.plant(name)
        assert (g.nstates, g.nexo, g.ncon, g.nperf, g.nmeas) == (nx, nw, nu, nz, ny)
        assert np.all(g.blocks()[8] == 0.0)          # D22 = 0, as the library defines


def test_known_dimensions():
    """A few sizes as printed in the library's problem descriptions."""
    sizes = {name: tuple(cd.problem(name)[k] for k in ("nx", "nu", "ny"))
             for name in ("AC10", "HF1", "HE4", "AC15", "IH", "DLR2")}
    assert sizes == {"AC10": (55, 2, 2), "HF1": (130, 1, 2), "HE4": (8, 4, 6),
                     "AC15": (4, 2, 3), "IH": (21, 11, 10), "DLR2": (40, 2, 2)}


@pytest.mark.parametrize(("name", "eigs"), [
    ("NN1", [-math.sqrt(13.0), 0.0, math.sqrt(13.0)]),          # A = companion of s^3 - 13 s
    ("NN2", [-1j, 1j]),                                          # A = [[0, 1], [-1, 0]]
    ("HE1", [-2.0727, -0.2325, 0.2758 - 0.2576j, 0.2758 + 0.2576j]),
])
def test_open_loop_spectra(name, eigs):
    lam = np.sort_complex(np.linalg.eigvals(cd.problem(name)["A"]))
    np.testing.assert_allclose(lam, np.sort_complex(np.asarray(eigs, dtype=complex)),
                               atol=2e-4)


def test_changed_copy_is_rejected(tmp_path, monkeypatch):
    bad = tmp_path / "problems.json"
    bad.write_bytes(cd.DATA.read_bytes() + b" ")
    mod = compleib_data.__wrapped__()   # a fresh module: its DATA is patched below
    monkeypatch.setattr(mod, "DATA", bad)
    mod.load_all.cache_clear()
    with pytest.raises(RuntimeError, match="sha256"):
        mod.load_all()


# --------------------------------------------------------------------------- bad input


def test_unstabilizable_plant_is_rejected_before_any_solver(monkeypatch):
    """REA4 (README: not stabilizable as a continuous-time plant): AssumptionError naming A1."""
    from hinf_casadi.synthesis.fixed_order import solve

    def never(*a, **k):
        raise AssertionError("a solver ran")

    monkeypatch.setattr(solve.StartSolver, "run", never)
    with pytest.raises(hc.AssumptionError, match=r"A1: \(A, B2\) is not stabilizable"):
        hc.synthesize(cd.plant("REA4"), order=0)


def test_non_finite_and_inconsistent_plants_are_rejected():
    p = cd.problem("NN2")
    A = p["A"].copy()
    A[0, 0] = np.nan
    sys = ct.ss(A, np.hstack([p["B1"], p["B"]]), np.vstack([p["C1"], p["C"]]),
                np.zeros((3, 3)))
    with pytest.raises(hc.ParameterError, match="non-finite"):
        hc.GeneralizedPlant(sys, 1, 1)
    with pytest.raises(ValueError):
        ct.ss(p["A"], p["B"], np.ones((1, 3)), 0.0)    # C has 3 columns, A is 2 x 2
    with pytest.raises(hc.ParameterError, match="nmeas"):
        hc.GeneralizedPlant(cd.plant("NN2").system, 3, 1)


# --------------------------------------------------------------------------- designs


def test_static_gain_on_an_undamped_plant():
    """NN2 (poles +-j, singular D21): once a crash (a sample at the pole); now certified."""
    plant = cd.plant("NN2")
    d = _design(plant, 0)
    assert d.order == 0
    assert _certified(d, plant) < 2.3


def test_unstable_mimo_static_gain_and_order_one_never_worse():
    """HE1 (unstable open loop, 2 inputs): order 1 from the padded order-0 design is never
    worse than it (order 1 contains order 0)."""
    plant = cd.plant("HE1")
    d0 = _design(plant, 0)
    g0 = _certified(d0, plant)
    assert g0 < 0.16
    d1 = _design(plant, 1, init=d0.controller)
    assert d1.controller.nstates == 1
    assert _certified(d1, plant) <= g0 * (1 + 1e-6)


def test_no_static_gain_stabilizes_nn10():
    """NN10 (README: no stabilizing static gain known): the error says so, with the abscissa.

    (TF2, the problem this test used before, is stabilized since the seeded restarts of the
    spectral-abscissa phase: closed-loop abscissa -1.3e-6 rad/s, certified gamma 5200.)"""
    with pytest.raises(hc.SynthesisError,
                       match=r"no stabilizing controller of order 0 found; best closed-loop "
                             r"spectral abscissa"):
        _design(cd.plant("NN10"), 0)


def test_static_gain_stabilized_by_abscissa_restarts():
    """NN1 (unstable, 1 input, 2 outputs): no truncated or DC-gain start can be stabilized by
    the spectral-abscissa minimization; its seeded restarts find a stabilizing gain."""
    plant = cd.plant("NN1")
    d = _design(plant, 0)
    assert math.isfinite(_certified(d, plant))


def test_order_one_keeps_the_init_exactly_when_nothing_improves():
    """A kept init is padded with exactly uncoupled states (zero output matrix): the
    controller's transfer function, so its certified gamma, is the init's."""
    plant = cd.plant("HE1")
    d0 = _design(plant, 0)
    d1 = _design(plant, 1, init=d0.controller, starts=1, restarts=0, max_refinements=0,
                 ipopt={"max_iter": 1}, chain=False)
    assert d1.settings["chosen"].startswith("init") and d1.controller.nstates == 1
    for s in 1j * np.logspace(-3, 3, 13):
        assert np.allclose(d1.controller(s), d0.controller(s), rtol=1e-12, atol=0.0)
    assert _certified(d1, plant) <= _certified(d0, plant) * (1 + 1e-6)


def test_order_two_reaches_the_full_order_level_from_a_residualization():
    """DIS2 (3 states, 2 x 2): every order-2 truncation of the full-order controllers starts
    >= 44 % above the LMI level, so the residualizations run too; one ends within 1 % of
    it (2026-12-18: 0.94852 against 0.94808; truncations alone gave 1.0354)."""
    plant = cd.plant("DIS2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)
        d = hc.synthesize(plant, order=2, seed=0)
        full = hc.synthesize(plant, method="lmi")
    assert d.order == 2 and d.stable
    assert d.settings["chosen"].startswith("residualization")
    cl = plant.closed_loop(d.controller)
    assert np.linalg.eigvals(np.asarray(cl.A)).real.max() < 0
    assert hc.hinf_norm(cl, rtol=1e-9)[0] == pytest.approx(d.gamma, rel=1e-6)
    assert d.gamma <= full.gamma * 1.01
