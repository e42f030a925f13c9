"""Full-order synthesis: Riccati and LMI paths, assumption checks, dispatcher."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from _designs import designed

import hinf_casadi as hc
from hinf_casadi.exceptions import AssumptionError, ParameterError
from hinf_casadi.scaling import scale_plant
from hinf_casadi.synthesis.riccati import riccati_gamma_test


@pytest.fixture(scope="module")
def paper():
    act = hc.ProofMassActuator.paper()
    vs = hc.VirtualStructure.paper()
    g2 = hc.generalized_plant(act, vs, hc.ActuatorUncertainty.fraction(act, 0.5, 0.5))
    g1 = hc.generalized_plant(act, vs)
    return g1, g2


@pytest.fixture(scope="module")
def c2(paper):
    _, g2 = paper
    return hc.synthesis.riccati_synthesis(g2), hc.synthesis.lmi_synthesis(g2)


def _random_regular(seed):
    rng = np.random.default_rng(seed)
    n = 4
    A = rng.standard_normal((n, n)) - 2.5 * np.eye(n)
    B = rng.standard_normal((n, 3))
    C = rng.standard_normal((3, n))
    D = np.zeros((3, 3))
    D[0, 0] = 0.3
    D[1, 2] = 1.0
    D[2, 1] = 1.0
    D[2, 2] = 0.2  # D22 != 0 exercises the loop shift
    return hc.GeneralizedPlant(ct.ss(A, B, C, D), 1, 1, name=f"random{seed}")


def _check_design(d, plant):
    cl = plant.closed_loop(d.controller)
    g, _ = hc.hinf_norm(cl)
    assert d.stable and d.success
    assert np.max(np.linalg.eigvals(np.asarray(cl.A)).real) < 0
    np.testing.assert_allclose(d.gamma, g, rtol=1e-6)
    assert d.order == plant.nstates


def test_controller2_riccati_and_lmi_agree(c2, paper):
    ric, lmi = c2
    _, g2 = paper
    _check_design(ric, g2)
    _check_design(lmi, g2)
    assert abs(ric.gamma - lmi.gamma) <= 1e-3 * ric.gamma
    # gamma* bracket: Riccati infeasible level < SDP optimum <= every certified gamma
    lo = ric.settings["bisection"]["gamma_lo"]
    g_lmi = lmi.settings["gamma_lmi"]
    assert lo < g_lmi * (1 + 1e-5)
    assert g_lmi <= min(ric.gamma, lmi.gamma) * (1 + 1e-5)
    assert 13920 < lo < 13926 and 13920 < g_lmi < 13926
    # the Riccati controller meets its own claim
    assert ric.gamma <= ric.gamma_claimed * (1 + 1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_regular_plants_agree(seed):
    p = _random_regular(seed)
    assert hc.synthesis.check_assumptions(p).regular
    ric = designed(hc.synthesis.riccati_synthesis, p)
    lmi = designed(hc.synthesis.lmi_synthesis, p)
    _check_design(ric, p)
    _check_design(lmi, p)
    assert abs(ric.gamma - lmi.gamma) <= 1e-3 * ric.gamma
    assert ric.settings["bisection"]["gamma_lo"] <= lmi.settings["gamma_lmi"] * (1 + 1e-6)


def test_riccati_test_brackets(paper):
    _, g2 = paper
    gs, _ = scale_plant(g2)
    b = gs.blocks()
    assert not riccati_gamma_test(b, 13900.0).feasible
    assert riccati_gamma_test(b, 13930.0).feasible
    assert not riccati_gamma_test(b, 12000.0).feasible  # below gamma_d = 12826
    assert "gamma_d" in riccati_gamma_test(b, 12000.0).reason


@pytest.mark.parametrize("gamma", [13925.7, 13930.0, 2e4, 1e5])
def test_hamiltonian_schur_riccati_solves_the_equation(paper, gamma):
    """The Schur-form solver (one dgees of the symplectically balanced Hamiltonian) against
    the Riccati equation itself and SciPy's extended-pencil solver (the fallback)."""
    from hinf_casadi.synthesis import riccati as R

    _, g2 = paper
    A, B1, B2, C1, C2, D11, D12, D21, D22 = scale_plant(g2)[0].blocks()
    B, D1 = np.hstack([B1, B2]), np.hstack([D11, D12])
    Q, S = C1.T @ C1, C1.T @ D1
    Rx = D1.T @ D1
    Rx[:B1.shape[1], :B1.shape[1]] -= gamma**2 * np.eye(B1.shape[1])
    tol = R.axis_tol(A)
    X, why = R._are(A, B, Q, Rx, S, tol)
    Xp, why_p = R._are_pencil(A, B, Q, Rx, S, tol)
    assert why == why_p == ""
    np.testing.assert_array_equal(X, X.T)
    XB = X @ B + S
    quad = XB @ np.linalg.solve(Rx, XB.T)
    res = A.T @ X + X @ A + Q - quad
    scale = np.abs(A.T @ X).max() + np.abs(Q).max() + np.abs(quad).max()
    assert np.abs(res).max() <= 1e-11 * scale                 # SciPy's: ~1e-10
    F = -np.linalg.solve(Rx, XB.T)
    assert np.linalg.eigvals(A + B @ F).real.max() < 0
    assert np.abs(X - Xp).max() <= 1e-5 * np.abs(X).max()


def test_hamiltonian_schur_riccati_axis_decision_matches_the_pencil(paper):
    """Below gamma_opt both solvers report imaginary-axis eigenvalues (the same ones)."""
    from hinf_casadi.synthesis import riccati as R

    _, g2 = paper
    A, B1, B2, C1, C2, D11, D12, D21, D22 = scale_plant(g2)[0].blocks()
    B, D1 = np.hstack([B1, B2]), np.hstack([D11, D12])
    for gamma in (13000.0, 13900.0, 13924.4):
        Rx = D1.T @ D1
        Rx[:B1.shape[1], :B1.shape[1]] -= gamma**2 * np.eye(B1.shape[1])
        args = (A, B, C1.T @ C1, Rx, C1.T @ D1, R.axis_tol(A))
        X, why = R._are(*args)
        Xp, why_p = R._are_pencil(*args)
        assert X is None and Xp is None
        assert why.startswith("Hamiltonian has imaginary-axis eigenvalues")
        assert why_p.startswith("Hamiltonian has imaginary-axis eigenvalues")


def test_riccati_bracket_on_modes_damped_at_the_axis_tolerance():
    """COMPleib EB4: ten modes of damping ratio 1e-7 (the old fixed AXIS_TOL).

    With the fixed tolerance every level up to 400.7 tested infeasible (a "lower bound"
    200x above the LMI's certified 1.85); the tolerance now sits below the plant's own
    damping, so the bracket is consistent with every certified controller.
    """
    from _designs import compleib_data

    from hinf_casadi.synthesis.riccati import AXIS_TOL, axis_tol

    p = compleib_data().plant("EB4")
    assert axis_tol(np.asarray(p.system.A)) < 1e-2 * AXIS_TOL
    assert axis_tol(-np.eye(3)) == AXIS_TOL
    ric = designed(hc.synthesis.riccati_synthesis, p)
    lmi = designed(hc.synthesis.lmi_synthesis, p)
    _check_design(ric, p)
    lo, hi = ric.settings["bisection"]["gamma_lo"], ric.settings["bisection"]["gamma_hi"]
    assert lo <= min(lmi.gamma, ric.gamma) * (1 + 1e-6)
    assert ric.gamma <= hi * (1 + 1e-2)            # a near-optimal controller, meets its claim
    assert ric.gamma <= ric.gamma_claimed * (1 + 1e-6)


def test_controller1_singular_lmi(paper):
    g1, _ = paper
    rep = hc.synthesis.check_assumptions(g1)
    assert not rep.regular and rep.a1 and rep.a2
    assert len(rep.p21_jw_zeros) == 2 and all(abs(z) < 1e-6 for z in rep.p21_jw_zeros)
    d = designed(hc.synthesize, g1)  # auto -> LMI
    assert d.method == "lmi" and d.settings["auto"]["chosen"] == "lmi"
    assert "A4" in d.settings["auto"]["reason"]
    _check_design(d, g1)
    assert d.settings["gamma_lmi"] <= d.gamma * (1 + 1e-6)
    assert d.gamma <= d.settings["gamma_lmi"] * (1 + 2e-4)


def test_auto_picks_riccati_for_regular(paper):
    _, g2 = paper
    d = hc.synthesize(g2, backoff=[1e-3])
    assert d.method == "riccati" and d.settings["auto"]["chosen"] == "riccati"
    assert d.wall_time > 0


def test_regularized_controller1_converges(paper):
    g1, _ = paper
    lmi = designed(hc.synthesis.lmi_synthesis, g1)
    d = hc.synthesis.riccati_synthesis(hc.synthesis.regularize(g1, 0.1))
    g_sing = hc.hinf_norm(g1.closed_loop(d.controller))[0]
    # the extra channel only adds: gamma(eps) >= singular infimum, and it is close
    assert d.gamma >= lmi.settings["gamma_lmi"] * (1 - 1e-6)
    assert g_sing <= d.gamma * (1 + 1e-6)
    assert abs(d.gamma - lmi.settings["gamma_lmi"]) <= 2e-4 * d.gamma


def test_riccati_rejects_singular_plant(paper):
    g1, _ = paper
    with pytest.raises(AssumptionError, match="A4"):
        hc.synthesis.riccati_synthesis(g1)


def _plant(A, B, C, D, nmeas=1, ncon=1):
    return hc.GeneralizedPlant(ct.ss(A, B, C, D), nmeas, ncon)


@pytest.mark.parametrize("method", ["auto", "riccati", "lmi"])
def test_unstabilizable_raises_a1(method):
    # mode 1 is unstable and not reachable from u
    A = np.diag([-1.0, 1.0])
    B = np.array([[1.0, 1.0], [1.0, 0.0]])
    C = np.array([[1.0, 1.0], [1.0, 1.0]])
    D = np.array([[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(AssumptionError, match="A1"):
        hc.synthesize(_plant(A, B, C, D), method=method)


def test_d12_rank_deficient_raises_a2():
    A = np.array([[-1.0]])
    B = np.array([[1.0, 1.0]])
    C = np.array([[1.0], [1.0]])
    D = np.array([[0.0, 0.0], [1.0, 0.0]])  # D12 = 0
    with pytest.raises(AssumptionError, match="A2: D12"):
        hc.synthesis.riccati_synthesis(_plant(A, B, C, D))


def test_bad_partition_and_options(paper):
    _, g2 = paper
    with pytest.raises(ParameterError, match="nmeas"):
        hc.synthesize(g2.system)  # plain StateSpace without a partition
    with pytest.raises(ParameterError, match="nmeas"):
        hc.synthesize(g2.system, nmeas=5, ncon=1)
    with pytest.raises(ParameterError, match="method"):
        hc.synthesize(g2, method="newton")
    with pytest.raises(ParameterError, match="do not apply"):
        hc.synthesize(g2, method="riccati", solver="CLARABEL")
    with pytest.raises(ParameterError, match="order"):
        hc.synthesize(g2, order="two")
    with pytest.raises(ParameterError, match=r"order = 2\.5; allowed: an integer, range \[0, 8\]"):
        hc.synthesize(g2, order=2.5)
    with pytest.raises(ParameterError, match=r"order = 9; allowed range: \[0, 8\]"):
        hc.synthesize(g2, order=9)
    # 'auto' picks Riccati for this regular plant: an LMI-only option is an error, not dropped
    with pytest.raises(ParameterError, match=r"\['solver'\] do not apply: method='auto' chose"):
        hc.synthesize(g2, solver="NO_SUCH_SOLVER")
    with pytest.raises(ParameterError, match="unknown option"):
        hc.synthesize(g2, bogus=1)
    with pytest.raises(ParameterError, match="rtol"):
        hc.synthesis.riccati_synthesis(g2, rtol=0.0)
