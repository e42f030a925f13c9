"""Fixed-order H-infinity synthesis as a CasADi NLP solved by IPOPT.

Problem: for the generalized plant G of eqs (15)-(18) (Fig. 4(b)) and a
controller order k in [0, n], find u = K y' with k states minimizing
gamma = ||F_l(G, K)||_inf, the quantity whose value below 1 on the
w_e -> z_e channel is the small-gain robust-stability condition for the
actuator errors of eq (10) (Section 3.2).

Formulation (details in :mod:`.nlp` and :mod:`.params`):

* the plant is scaled (:func:`~hinf_casadi.scale_plant`), which makes the
  21 Hz ... 42 kHz dynamics of the paper's plant O(1);
* K is a parallel bank of normalized second-order sections (plus one first
  order section for odd k), a well-conditioned, DSP-ready parametrization in
  which an upper bound on the pole frequencies is linear;
* performance: sigma_max(T(j w_i))^2 <= t at sampled frequencies (plus
  w = inf), written as principal minors of t I - T^H T >= 0, with T(j w) =
  G11 + G12 K (I - G22 K)^-1 G21 computed from the plant's *numerically
  precomputed* frequency response (cheap, accurate even when the plant is
  stiff);
* stability is part of the NLP without any eigenvalue callback: an exact test
  (Cayley transform of the closed loop in coordinates normalized at the solve's
  start, repeated squaring) is part of the objective, 0 on the stable set and NaN
  outside it, so IPOPT cuts back every step to an unstable point and never
  accepts an unstable iterate (a frequency-only formulation can converge to an
  unstable loop); an unstable start is first stabilized by minimizing the
  spectral abscissa (BFGS, outside IPOPT);
* MIMO plants: the same section bank with *full* B_K, C_K and D_K (one entry of
  each section's B normalized; :mod:`.params`), i.e. a real block-diagonal
  (modal-like, one 2x2 companion block per pole pair) A_K: each block's poles
  are well conditioned in its two coefficients, the similarity freedom of a full
  (A, B, C) is removed, and real/complex pairs share one chart. For a channel
  w -> z with min(m1, p1) > 2 the principal minors (2^m - 1 determinants) are
  replaced by sampled directions t - |T(j w_i) v_i|^2 >= 0 (v_i the leading
  singular vector at the solve's start, re-aimed by the refinement);
* **compiled**: every row, the objective and their derivatives are CasADi
  expressions, code-generated and compiled once per problem structure into a
  disk cache (:mod:`.compiled`; CasADi's virtual machine while a compile runs, or
  when no C compiler exists, with a warning), so no Python runs inside IPOPT's
  iterations;
* **monotone in the order** (``chain``, default): order k has the order-(k-1)
  design, padded with an exactly uncoupled state, among its candidates, so its
  certified gamma (or requirement value) is never worse;
* singular plants (D12 or D21 rank deficient, e.g. most of COMPleib): no Riccati
  bisection (there is no solution at any level), starts from SB10AD on
  regularizations (the levels multiply the regularized plant's Riccati
  optimum), gamma normalized by the best start; a plant that fails A1
  (not stabilizable/detectable) raises AssumptionError before any solver runs;
* the sample set is refined adaptively: after each IPOPT solve the closed loop
  is evaluated on a dense grid (for MIMO controllers also on local grids at the
  closed loop's least damped poles, whose peaks can be narrower than the grid's
  spacing), its local maxima are polished, and every peak above the NLP's level
  is added; IPOPT is re-run warm-started until the
  sampled level and the true peak agree, and finally
  :func:`~hinf_casadi.hinf_norm` certifies the result (its peak frequency is
  added and the NLP re-solved if they disagree).

Initial points are balanced truncations of full-order central controllers at
several levels (:mod:`.starts`), plus seeded random perturbations, plus the
user's ``init`` (a lower-order controller padded with negligible-gain states).
The result is never worse than ``init``: when no start beats it, the init is
returned padded with exactly uncoupled states (zero output matrix), whose
transfer function, hence certified gamma, is the init's; so a design of order k
started from the order k-1 design is never worse than it, up to the
certificate's rtol (``benchmarks/compleib.py``). A start that the BFGS
minimization of the spectral abscissa cannot stabilize gets seeded restarts of
it (from the zero controller and random points, as HIFOO's stabilization
phase; :data:`~.solve.STAB_RESTARTS`). When no start can be stabilized the
error says "no stabilizing controller of order k found" with the best
closed-loop spectral abscissa.

Modules: :mod:`.search` (options, per-plant cache, starts, entry point),
:mod:`.solve` (one start: IPOPT, refinement, certificate), :mod:`.nlp` (the
CasADi NLP), :mod:`.compiled` (code generation, disk cache, fallback), :mod:`.params` (section
parametrization), :mod:`.freq` (plant frequency data), :mod:`.starts`
(full-order controllers and their truncations).

Fallbacks that may degrade a design (no full-order lower bound, only the zero
controller as a start, a start that cannot be stabilized, the ``time_limit``
cutting the search, a certificate above the NLP's bound) are reported in
``Design.warnings`` and as :class:`~hinf_casadi.HinfCasadiWarning`.

Speed (each design well under 1 s on the paper's plant; see
``benchmarks/bench_fixed_order.py``):

* **early exit at the full-order bound.** The full-order optimum gamma_opt
  (Riccati gamma-iteration, :func:`~hinf_casadi.synthesis.riccati.riccati_gamma_opt`,
  its infeasible end) is a lower bound on the closed-loop norm of a controller
  of *any* order. Once a certified gamma is within ``exit_rtol`` (2e-5) of it,
  no refinement or restart can improve it meaningfully, so the search stops.
  The bisection's feasible end also sets the levels of the full-order
  controllers that are truncated (SB10AD's own estimate is off by percents);
* **per-plant cache**: scaling, frequency data, full-order controllers, the
  bound and the starts of each (order, seed) are computed once per plant
  object; the compiled CasADi solvers once per problem shape (:mod:`.nlp`);
* **warm-started re-solves**: after a refinement IPOPT restarts from the
  previous primal-dual point with a small barrier parameter (5-10 iterations
  instead of 20-30); IPOPT uses ``mu_strategy = adaptive`` and a small base
  grid (16 samples; the refinement adds the peaks);
* the refinement stops when the dense-grid peak has not decreased by 1e-4 for
  3 re-solves (static gains chase a moving sharp peak) and keeps the best
  round; a re-solve whose true peak jumped far above the best one restarts
  from the best point; starts whose own gamma is twice a converged design's
  are skipped, identical starts run once.

.. warning::
   On the paper's plant gamma is set by the actuator (~21 Hz) and the
   virtual-structure (~42 kHz) dynamics, not by the 50-1000 Hz control band,
   so a lower gamma is *not* a better vibration controller: always compare the
   in-band reduction (:func:`~hinf_casadi.peak_reduction`) as well.

References
----------
J.V. Burke, D. Henrion, A.S. Lewis, M.L. Overton, "HIFOO - a MATLAB package for
fixed-order controller design and H-infinity optimization", IFAC ROCOND 2006
(spectral abscissa, then H-infinity, from stabilizing starts).
P. Apkarian, D. Noll, "Nonsmooth H-infinity synthesis", IEEE TAC 51(1) 2006
(fixed-order H-infinity as a nonsmooth program; frequency sampling with
peak refinement).
A. Waechter, L.T. Biegler, "On the implementation of an interior-point filter
line-search algorithm for large-scale nonlinear programming", Math. Prog. 106
(2006) (IPOPT).
J.A.E. Andersson et al., "CasADi: a software framework for nonlinear
optimization and optimal control", Math. Prog. Comp. 11 (2019).
"""

from .nlp import IPOPT_DEFAULTS
from .search import FixedOrderOptions, fixed_order_synthesis

__all__ = ["FixedOrderOptions", "fixed_order_synthesis", "IPOPT_DEFAULTS"]
