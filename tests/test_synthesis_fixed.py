"""Fixed-order H-infinity synthesis (CasADi/IPOPT): hinf_casadi.synthesis.fixed_order."""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.synthesis import synthesize
from hinf_casadi.synthesis.fixed_order import fixed_order_synthesis
from hinf_casadi.synthesis.fixed_order.nlp import psd_minors
from hinf_casadi.synthesis.fixed_order.params import (
    freq_response_grid,
    realization,
    theta_from_statespace,
)


def _double_integrator_plant():
    """x'' = u + w1, y = x, z = [x; u]: no static gain u = k y makes s^2 - k Hurwitz."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0, 0.0], [1.0, 1.0]])
    C = np.array([[1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    D = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    return hc.GeneralizedPlant(ct.ss(A, B, C, D), 1, 1, name="double_integrator")


def _check_design(d, plant, order):
    cl = plant.closed_loop(d.controller)
    poles = np.linalg.eigvals(cl.A) if cl.nstates else np.array([])
    assert d.stable and d.success
    assert d.order == order and d.controller.nstates == order
    assert poles.size == 0 or poles.real.max() < 0
    g, _ = hc.hinf_norm(cl)
    assert g == pytest.approx(d.gamma, rel=1e-6)
    assert d.method == "casadi"
    # the NLP's sampled level is a lower bound that the refinement made tight
    assert d.gamma_claimed <= d.gamma * (1 + 1e-6)
    assert d.gamma <= d.gamma_claimed * (1 + 1e-3)


# --------------------------------------------------------------------------- parametrization


def test_sections_reproduce_a_random_controller(rng):
    """State space -> parallel sections -> state space keeps K(j w) (k = 3, MIMO 2x2)."""
    k, nu, ny = 3, 2, 2
    A = rng.standard_normal((k, k)) - 2 * np.eye(k)
    B = rng.standard_normal((k, ny))
    C = rng.standard_normal((nu, k))
    D = rng.standard_normal((nu, ny))
    theta, om, be, st = theta_from_statespace(A, B, C, D, False)
    w = np.logspace(-2, 2, 25)
    ref = hc.lft.frf(ct.ss(A, B, C, D), w)
    got = freq_response_grid(st, theta, om, be, w)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    Ak, Bk, Ck, Dk = realization(st, theta, om, be)
    np.testing.assert_allclose(hc.lft.frf(ct.ss(Ak, Bk, Ck, Dk), w), ref, rtol=1e-9,
                               atol=1e-9 * np.abs(ref).max())


def test_principal_minors_characterize_psd(rng):
    """All principal minors >= 0 <=> PSD, on Hermitian 3x3 matrices with known spectra."""
    import casadi as ca

    for _ in range(20):
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)) + 1j * rng.standard_normal((3, 3)))
        lam = rng.uniform(-1, 2, 3)
        H = (Q * lam) @ Q.conj().T
        mins = [float(ca.DM(m)) for m in psd_minors(ca.DM(H.real), ca.DM(H.imag), 3)]
        assert (min(mins) >= -1e-12) == (lam.min() >= 0)


# --------------------------------------------------------------------------- optimality


@pytest.mark.parametrize(("name", "order"), [("ncf_integrator", 0), ("ncf_integrator", 1),
                                             ("ncf_unstable", 0), ("ncf_unstable", 1)])
def test_reaches_published_gamma(name, order):
    """Orders 0..n on plants with a closed-form gamma* (Glover-McFarlane): within 1e-3.

    For a first-order plant the optimal normalized-coprime-factor controller
    is a static gain, so every order reaches gamma*.
    """
    ref = hc.paper.REFERENCE_PLANTS[name]
    plant = ref.plant()
    d = fixed_order_synthesis(plant, order, seed=0)
    _check_design(d, plant, order)
    assert d.gamma >= ref.gamma_opt * (1 - 1e-6)     # nobody beats the optimum
    assert d.gamma <= ref.gamma_opt * (1 + 1e-3)


def test_paper_plant_order1_beats_balanced_truncation(plant2):
    """Controller 2 plant: order 1 below the best balanced truncation (1.0022 gamma*)."""
    gopt = hc.paper.REFERENCE_PLANTS["paper_controller2"].gamma_opt
    d = synthesize(plant2, order=1, seed=0)
    _check_design(d, plant2, 1)
    assert d.gamma <= 1.002 * gopt
    start = min(s["start_gamma"] for s in d.settings["starts"])
    assert d.gamma < start


def test_full_order_bound_stops_the_search(plant2):
    """The Riccati bound is below every order's certified gamma; at the bound the search stops.

    Order 4 on the Controller 2 plant reaches the full-order optimum within
    exit_rtol, so no further start (of the default 2 + 1) is run. With an
    exit_rtol of 0 the bound cannot stop it and more starts run.
    """
    d = fixed_order_synthesis(plant2, 4, seed=0)
    lb = d.settings["gamma_lower_bound"]
    _check_design(d, plant2, 4)
    assert 0.0 < lb <= d.gamma
    assert d.gamma <= lb * (1 + 2e-5)
    assert len(d.settings["starts"]) == 1
    d0 = fixed_order_synthesis(plant2, 4, seed=0, exit_rtol=0.0)
    assert len(d0.settings["starts"]) > 1 and d0.gamma >= lb


#: (certified gamma, gamma_claimed, IPOPT iterations) of the Controller 2 plant, seed 0,
#: default options but ``chain=False``, recorded before the refactoring of the fixed-order
#: internals: a change of these numbers is a change of the algorithm (or of the platform's
#: LAPACK).
#: Order 4's iterations: 23 with the spectral-abscissa callback, 12 with the compiled
#: engine's stability guard (2026-12-19; gamma and gamma_claimed equal to 1e-11)
PINNED_CONTROLLER2 = {
    1: (13925.033053864494, 13925.030439648572, 15),
    2: (13925.033070139294, 13925.03042644457, 20),
    4: (13925.113114234726, 13924.48019573407, 12),
}


@pytest.mark.parametrize("order", sorted(PINNED_CONTROLLER2))
def test_paper_plant_results_are_pinned(plant2, order):
    """Orders 1, 2, 4 on the Controller 2 plant reproduce the recorded designs, silently.

    The values were identical to the last bit before and after restructuring
    the engine; a relative 1e-9 leaves room for another BLAS, not for
    another algorithm. The iteration count is held to +-30 % (at least 5):
    it moves with the linear-algebra build even when gamma does not. No
    HinfCasadiWarning may be issued (pytest turns it into an error).
    """
    gamma, claimed, iterations = PINNED_CONTROLLER2[order]
    # chain=False: the pinned numbers are the search of one order (the chained default
    # returns the padded order-1 design at orders 2 and 4, test_order_chain_is_monotone)
    d = fixed_order_synthesis(plant2, order, seed=0, chain=False)
    assert d.gamma == pytest.approx(gamma, rel=1e-9)
    assert d.gamma_claimed == pytest.approx(claimed, rel=1e-9)
    # the IPOPT path depends on the BLAS/LAPACK build (a fresh install on 2026-12-17 took 19
    # iterations at order 4 where the recorded run took 23, with gamma equal to 1e-9)
    assert abs(d.iterations - iterations) <= max(5, 0.3 * iterations)
    assert d.warnings == () and d.solver_status == "Solve_Succeeded"


def _compleib(name):
    from _designs import compleib_data

    return compleib_data().plant(name)


@pytest.mark.parametrize("name", ["AC2", "HE1"])
def test_order_chain_is_monotone(name):
    """Certified gamma of order k <= order k-1 (k = 1, 2), by construction (``chain``).

    Each design is re-certified here by hinf_norm of its closed loop; the
    order-k design has exactly k states. The tolerance is the certificates'
    rtol (1e-6): order k may return the padded order-(k-1) controller, whose
    transfer function is the same.
    """
    plant = _compleib(name)
    gammas = []
    for k in (0, 1, 2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", hc.HinfCasadiWarning)   # singular-plant notes
            d = fixed_order_synthesis(plant, k, seed=0)
        assert d.controller.nstates == k and d.stable
        g, _ = hc.hinf_norm(plant.closed_loop(d.controller))
        assert g == pytest.approx(d.gamma, rel=1e-6)
        gammas.append(g)
    for k in (1, 2):
        assert gammas[k] <= gammas[k - 1] * (1 + 2e-6), gammas


def test_order_chain_at_the_bound_returns_the_padded_design(plant2):
    """Order 1 on the Controller 2 plant is at the full-order bound: order 2 (chained) returns
    it padded with an uncoupled state, without running a start of its own."""
    d1 = fixed_order_synthesis(plant2, 1, seed=0)
    d2 = fixed_order_synthesis(plant2, 2, seed=0)
    assert d2.controller.nstates == 2
    assert d2.gamma <= d1.gamma * (1 + 1e-6)
    assert d2.settings["chosen"].startswith("the order-1 design, padded")
    assert d2.iterations == 0
    f = np.geomspace(1.0, 1e5, 200) * 2 * np.pi
    r1 = ct.frequency_response(d1.controller, f).frdata
    r2 = ct.frequency_response(d2.controller, f).frdata
    np.testing.assert_allclose(r2, r1, rtol=1e-9)


def test_static_gain_on_paper_plant_warns_certificate_above_bound():
    """Order 0 on the Controller 2 plant, IPOPT alone: the certificate is far above its bound.

    The static gain's closed loop has a sharp peak that the samples keep
    missing (the refinement stalls), so the certified gamma exceeds the NLP's
    sampled level by much more than CLAIM_RTOL: a HinfCasadiWarning, the note
    in ``Design.warnings`` and the status suffix.
    """
    with pytest.warns(hc.HinfCasadiWarning,
                      match=r"certified gamma .* above the NLP's sampled bound"):
        d = fixed_order_synthesis(_paper_plant(), 0, seed=0, nonsmooth=False)
    assert d.stable and d.order == 0
    assert d.gamma > d.gamma_claimed * (1 + 1e-3)
    assert len(d.warnings) == 1 and "above the NLP's sampled bound" in d.warnings[0]
    assert "certificate above the NLP bound" in d.solver_status


def _paper_plant():
    act = hc.ProofMassActuator.paper()
    return hc.generalized_plant(act, hc.VirtualStructure.paper(),
                                hc.ActuatorUncertainty.fraction(act, 0.5, 0.5))


def test_nonsmooth_polish_of_the_static_gain_is_never_worse_and_agrees_with_its_claim():
    """The BFGS polish on the true norm (default): certified gamma <= IPOPT's alone, and the
    inner norm it minimized agrees with the certificate (no warning, no status suffix)."""
    from hinf_casadi.synthesis.fixed_order.search import CLAIM_RTOL
    from hinf_casadi.synthesis.fixed_order.solve import NONSMOOTH_STATUS

    plant = _paper_plant()
    with pytest.warns(hc.HinfCasadiWarning):
        ipopt_only = fixed_order_synthesis(plant, 0, seed=0, nonsmooth=False)
    d = fixed_order_synthesis(plant, 0, seed=0)
    assert d.stable and d.warnings == ()
    assert d.solver_status.startswith(NONSMOOTH_STATUS)
    assert d.gamma <= ipopt_only.gamma
    assert d.gamma_claimed <= d.gamma * (1 + 1e-6)
    assert d.gamma <= d.gamma_claimed * (1 + CLAIM_RTOL)
    assert d.settings["nonsmooth_iterations"] > 0
    assert d.settings["chosen"].startswith("nonsmooth BFGS")
    g, _w = hc.hinf_norm(plant.closed_loop(d.controller))
    assert g == pytest.approx(d.gamma, rel=1e-6)


def test_zero_controller_start_warns(monkeypatch):
    """No full-order controller: the zero controller is the only start, and that is reported.

    SB10AD is made to fail; the search still finds the stable optimum of the
    NCF plant from the (unstable) zero gain, after stabilizing it.
    """
    from hinf_casadi.synthesis.fixed_order import search
    from hinf_casadi.synthesis.fixed_order.starts import FullOrder

    monkeypatch.setattr(search, "full_order_controllers", lambda *a, **k: FullOrder(
        [], math.nan, "SB10AD failed on the plant and its regularizations"))
    ref = hc.paper.REFERENCE_PLANTS["ncf_unstable"]
    plant = ref.plant()     # a fresh object: the per-plant cache keeps the failed setup to it
    with pytest.warns(hc.HinfCasadiWarning, match="only start is the zero controller"):
        d = fixed_order_synthesis(plant, 0, seed=0)
    assert d.settings["chosen"].endswith("zero controller")   # polished by BFGS, or as is
    assert any("SB10AD failed" in w for w in d.warnings)
    assert d.gamma == pytest.approx(ref.gamma_opt, rel=1e-3)


def test_time_limit_cutting_the_search_warns():
    """A time_limit that stops the search before its planned starts is reported."""
    plant = hc.paper.reference_plant("ncf_unstable")
    with pytest.warns(hc.HinfCasadiWarning, match="time_limit"):
        d = fixed_order_synthesis(plant, 1, seed=0, exit_rtol=0.0, time_limit=1e-9,
                                  chain=False)
    assert len(d.settings["starts"]) == 1
    assert any("time_limit" in w for w in d.warnings)


# --------------------------------------------------------------------------- stability


def test_stability_is_enforced_where_the_sampled_optimum_is_unstable():
    """NCF of 1/(s - 1), static gain: the frequency-only optimum k = 0.414 is unstable.

    A dense scan shows sup_w sigma_max(T(j w)) is smallest (1.08) at an
    unstable gain; the stable optimum is k = -1 - sqrt(2) with gamma = 2.613.
    """
    plant = hc.paper.reference_plant("ncf_unstable")
    w = np.concatenate([[0.0], np.logspace(-3, 3, 600)])
    best = {}
    for k in np.linspace(-6, 6, 1201):
        if abs(1 + k) < 1e-3:
            continue
        cl = plant.closed_loop(ct.ss([], [], [], [[k]]))
        A, B, C, D = (np.asarray(M, dtype=float) for M in (cl.A, cl.B, cl.C, cl.D))
        # one closed-loop state: T(j w) = C B / (j w - A) + D, vectorized over w
        T = (C @ B)[None] / (1j * w - A[0, 0])[:, None, None] + D[None]
        s = max(np.linalg.svd(T, compute_uv=False)[:, 0].max(),
                np.linalg.svd(D, compute_uv=False)[0])
        stable = bool(A[0, 0] < 0)
        if stable not in best or s < best[stable][1]:
            best[stable] = (k, s)
    assert best[False][1] < 0.5 * best[True][1]   # the unconstrained optimum is unstable
    d = fixed_order_synthesis(plant, 0, seed=0)
    assert d.stable
    assert float(d.controller.D[0, 0]) == pytest.approx(-1 - math.sqrt(2), rel=1e-3)
    assert d.gamma > 2 * best[False][1]


def test_infeasible_static_gain_raises():
    """Double integrator: no static output feedback stabilizes -> SynthesisError."""
    plant = _double_integrator_plant()
    with pytest.raises(hc.SynthesisError) as exc:
        fixed_order_synthesis(plant, 0, seed=0, restarts=1)
    assert exc.value.status
    assert exc.value.best is None
    assert "could not be stabilized" in str(exc.value)   # the fallback is explained


def test_dynamic_controller_for_the_double_integrator():
    """Order 2 stabilizes the double integrator (the loop order-0 could not).

    The plant is singular (D21 = 0): there is no Riccati lower bound, which
    the design reports (no early exit, starts from SB10AD's own estimate).
    """
    plant = _double_integrator_plant()
    with pytest.warns(hc.HinfCasadiWarning, match="no full-order lower bound"):
        d = fixed_order_synthesis(plant, 2, seed=0)
    _check_design(d, plant, 2)
    assert d.settings["gamma_lower_bound"] == 0.0
    assert any("no full-order lower bound" in w for w in d.warnings)


# --------------------------------------------------------------------------- structure


def test_strictly_proper_and_pole_bound_are_honoured(plant2):
    """D_K = 0 exactly, every controller pole below max_pole_hz, gamma >= ||D11||.

    With D_K = 0 the closed loop's feed-through is D11, whose w -> z_1 entry
    is Q / m_v = 3.2e4 > gamma*: strict properness costs a factor 2.3 here.
    """
    fmax = 30.0
    d = fixed_order_synthesis(plant2, 2, seed=0, strictly_proper=True, max_pole_hz=fmax)
    _check_design(d, plant2, 2)
    assert np.all(np.asarray(d.controller.D) == 0.0)
    poles = np.linalg.eigvals(np.asarray(d.controller.A))
    assert np.all(np.abs(poles) <= 2 * np.pi * fmax * (1 + 1e-6))
    d11 = plant2.blocks()[5]
    assert d.gamma >= np.linalg.svd(d11, compute_uv=False)[0] * (1 - 1e-9)


# --------------------------------------------------------------------------- determinism


def test_same_seed_same_controller():
    plant = hc.paper.reference_plant("ncf_unstable")
    a = fixed_order_synthesis(plant, 1, seed=3, restarts=2, starts=1)
    b = fixed_order_synthesis(plant, 1, seed=3, restarts=2, starts=1)
    for M, N in zip(ct.ssdata(a.controller), ct.ssdata(b.controller), strict=True):
        np.testing.assert_array_equal(np.asarray(M), np.asarray(N))
    assert a.gamma == b.gamma and a.seed == 3


# --------------------------------------------------------------------------- options


def test_unknown_option_names_fail_loudly():
    plant = hc.paper.reference_plant("ncf_integrator")
    with pytest.raises(ValueError, match="bogus"):
        fixed_order_synthesis(plant, 1, bogus=1)
    with pytest.raises(ValueError, match="no_such_ipopt_option"):
        fixed_order_synthesis(plant, 1, ipopt={"no_such_ipopt_option": 1})
    with pytest.raises(ValueError, match="order"):
        fixed_order_synthesis(plant, 2)
    with pytest.raises(ValueError, match="max_pole_hz"):
        fixed_order_synthesis(plant, 1, max_pole_hz=-1.0)


def test_ipopt_is_silent(capfd):
    plant = hc.paper.reference_plant("ncf_integrator")
    fixed_order_synthesis(plant, 1, seed=0)
    out, err = capfd.readouterr()
    assert "Ipopt" not in out and "EXIT" not in out and "Ipopt" not in err


def test_ipopt_status_reported_on_failure():
    """max_iter = 1 cannot converge: SynthesisError carries IPOPT's status."""
    plant = hc.paper.reference_plant("ncf_unstable")
    with pytest.raises(hc.SynthesisError) as exc:
        fixed_order_synthesis(plant, 1, seed=0, restarts=0, starts=1,
                              ipopt={"max_iter": 1}, chain=False)
    assert "Maximum_Iterations_Exceeded" in exc.value.status
    best = exc.value.best
    assert best is None or (best.stable and math.isfinite(best.gamma))


def test_a_search_without_starts_raises_synthesis_error():
    """No start at all (every template failed) is a SynthesisError, not an IndexError."""
    from hinf_casadi.synthesis.fixed_order import search

    class _Prob:
        order = 3

    with pytest.raises(hc.SynthesisError, match="no start for the order-3 search"):
        search._plan(_Prob(), [], None)


def test_sigma_max_is_infinite_where_the_loop_response_is_not_finite():
    """A start whose closed loop has a pole on the grid (T not finite there) scores inf at
    that frequency instead of stopping the search (COMPleib NN13, order 2: LinAlgError)."""
    from hinf_casadi.synthesis.fixed_order.freq import PlantFreq

    rng = np.random.default_rng(3)
    T = rng.standard_normal((4, 3, 2)) + 1j * rng.standard_normal((4, 3, 2))
    ref = np.linalg.svd(T, compute_uv=False)[:, 0]
    T[1, 0, 1] = np.nan
    T[2, 2, 0] = np.inf
    got = PlantFreq.sigma_max(T)
    np.testing.assert_allclose(got[[0, 3]], ref[[0, 3]], rtol=1e-12)
    assert np.all(np.isinf(got[[1, 2]]))
    siso = T[:, :1, :1].copy()
    siso[0, 0, 0] = np.nan
    got1 = PlantFreq.sigma_max(siso)
    assert np.isinf(got1[0]) and np.allclose(got1[1:], np.abs(siso[1:, 0, 0]), rtol=1e-12)
