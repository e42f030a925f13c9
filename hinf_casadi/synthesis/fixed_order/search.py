"""The fixed-order search: options, per-plant setup, starts, the plan, the result.

:func:`fixed_order_synthesis` validates its options, takes the per-plant
setup from a cache (:func:`_plant_setup`: scaling, frequency data, the
full-order controllers and lower bound), builds the starts (balanced
truncations, DC gains, ``init``; cached per order and seed), plans which ones
run (the best distinct ones plus seeded random restarts), runs each with
:class:`~.solve.StartSolver` and returns the best converged candidate as a
:class:`~hinf_casadi.Design`.

Every fallback that may degrade the result is recorded as a note: the notes
become ``Design.warnings`` and are issued as
:class:`~hinf_casadi.HinfCasadiWarning` (for the returned design), or are
appended to the SynthesisError's message.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import control as ct
import numpy as np

from ... import _validate as v
from ..._lru import LRUCache
from ...design import Design
from ...exceptions import AssumptionError, ParameterError, SynthesisError, warn
from ...plant import GeneralizedPlant
from ...scaling import PlantScaling, scale_plant
from .freq import PlantFreq, base_grid
from .nlp import IPOPT_DEFAULTS, SIGMA_IPOPT, uses_sigma_rows, validate_ipopt_options
from .params import SectionStructure, realization, structure_for, theta_from_statespace
from .solve import NONSMOOTH_STATUS, Candidate, PlanEntry, Problem, StartSolver
from .starts import (
    DEFAULT_LEVELS,
    FullOrder,
    balanced_residualization,
    balanced_truncation,
    full_order_controllers,
)
from .targets import RequirementSolver, Targets, split_requirements

__all__ = ["FixedOrderOptions", "fixed_order_synthesis", "IPOPT_DEFAULTS"]

#: the certified gamma may exceed the NLP's sampled level by this much before the design
#: reports the disagreement (status, ``Design.warnings``, HinfCasadiWarning)
CLAIM_RTOL = 1e-3


@dataclass(frozen=True)
class FixedOrderOptions:
    """Validated options of :func:`fixed_order_synthesis` (all keyword-only there).

    Attributes
    ----------
    strictly_proper : bool
        Fix D_K = 0 (default False). On the paper's plant this costs a lot:
        w -> z_1 has feed-through Q / m_v = 3.2e4 > gamma*, which only D_K
        can reduce.
    max_pole_hz : float or None
        Upper bound on every controller pole's magnitude |p| / (2 pi), in Hz
        (e.g. a fraction of a DSP's sample rate). ``None``: no bound.
    starts : int
        Number of balanced-truncation starts refined by IPOPT (the best ones by
        their own gamma), >= 1. Default 2.
    restarts : int or None
        Additional seeded random restarts (perturbations of the best start),
        >= 0. Default ``None``: 1, except 0 for a single-input single-output
        static gain, whose one coordinate is already started from every
        full-order controller's D_K and DC gain.
    levels : tuple of float
        Relative back-offs delta of the full-order controllers that are
        truncated (gamma = (1 + delta) gamma_est).
    init : control.StateSpace or None
        An extra initial controller of at most the requested order (original
        units, u = K y'; a lower order is padded with states of negligible
        gain). The result is never worse than it: if no start improves on it,
        it is returned (with a note).
    scaling : dict or None
        Keywords for :func:`~hinf_casadi.scale_plant` (``None``: its defaults).
    ipopt : dict
        IPOPT options merged onto :data:`IPOPT_DEFAULTS` (names with or without
        the ``"ipopt."`` prefix); unknown names raise ParameterError.
    nfreq : int
        Number of base frequency samples (log-spaced, plus w = 0), >= 8
        (default 16: the NLP's cost per iteration is proportional to the
        number of samples, and the adaptive refinement adds the peaks).
    nrefine : int
        Number of refinement sample slots, >= 2.
    refine_rtol : float
        Accept when the true peak exceeds the NLP's sampled level by at most
        this relative amount (default 1e-5).
    max_refinements : int
        Re-solves per start (default 12).
    rtol : float
        Relative accuracy of the :func:`~hinf_casadi.hinf_norm` certificate.
    exit_rtol : float
        Early exit: a start (and the whole search) stops as soon as its
        certified gamma is within this relative distance of the full-order
        lower bound (default 2e-5; see :func:`fixed_order_synthesis`).
    warm_start : bool
        Re-solve after a refinement of the samples with IPOPT warm-started
        from the previous primal-dual point (default True).
    time_limit : float or None
        Wall-time budget (s): no new start is begun after it. ``None`` (default)
        keeps the result deterministic for a seed; a limit makes it depend on
        the machine's speed.
    nonsmooth : bool or "only"
        Static gains (order 0, H-infinity objective). ``True`` (default):
        polish the best IPOPT points by BFGS on the true closed-loop norm
        (:mod:`.nonsmooth`); a polished point replaces its start only when its
        certified gamma is lower. ``"only"``: skip IPOPT and run BFGS from the
        best stable starts (HIFOO's method); when no start is stable, BFGS on
        the closed loop's spectral abscissa first stabilizes the first starts
        (HIFOO's first phase), and IPOPT runs only when that fails too. The
        default switches to ``"only"`` for gains with more than
        :data:`NONSMOOTH_ONLY_GAINS` entries. ``False``: IPOPT alone.
    chain : bool
        Monotone in the order by construction (default True): a design of order
        k > 0 first obtains the design of order k - 1 with the same seed, options
        and requirements (itself chained; cached per plant object, so a sweep of
        orders 0, 1, ..., k computes each order once) and has it, padded with one
        exactly uncoupled state (zero output matrix: the same transfer function,
        certified gamma and requirement values), among its candidates. So the
        certified gamma of order k is never above that of order k - 1 (up to the
        certificate's ``rtol``), and a requirement design of order k is never
        worse than that of order k - 1. When the padded design is already at the
        full-order lower bound, no start of order k runs. ``False``: order k
        alone (faster for a single high order; no such guarantee).
    """

    strictly_proper: bool = False
    max_pole_hz: float | None = None
    starts: int = 2
    restarts: int | None = None
    levels: tuple = DEFAULT_LEVELS
    init: object = None
    scaling: dict | None = None
    ipopt: dict = field(default_factory=dict)
    nfreq: int = 16
    nrefine: int = 12
    refine_rtol: float = 1e-5
    max_refinements: int = 12
    rtol: float = 1e-6
    exit_rtol: float = 2e-5
    warm_start: bool = True
    time_limit: float | None = None
    nonsmooth: bool | str = True
    chain: bool = True

    @classmethod
    def from_kwargs(cls, options: dict) -> FixedOrderOptions:
        """Validate keyword options; unknown names raise ParameterError naming them."""
        opts = dict(options)
        names = set(cls.__dataclass_fields__)
        unknown = sorted(set(opts) - names)
        if unknown:
            raise ParameterError(f"unknown option(s) {unknown} for fixed-order synthesis; "
                                 f"allowed: {sorted(names)}")
        o = cls(**opts)
        if not isinstance(o.strictly_proper, (bool, np.bool_)):
            raise ParameterError(f"strictly_proper = {o.strictly_proper!r}; allowed: True/False")
        if not isinstance(o.warm_start, (bool, np.bool_)):
            raise ParameterError(f"warm_start = {o.warm_start!r}; allowed: True/False")
        if not isinstance(o.chain, (bool, np.bool_)):
            raise ParameterError(f"chain = {o.chain!r}; allowed: True/False")
        if not (isinstance(o.nonsmooth, (bool, np.bool_)) or o.nonsmooth == "only"):
            raise ParameterError(f"nonsmooth = {o.nonsmooth!r}; allowed: True, False or "
                                 "'only'")
        if o.max_pole_hz is not None:
            v.positive("max_pole_hz", o.max_pole_hz, "Hz")
        for name, lo in (("starts", 1), ("restarts", 0), ("nfreq", 8), ("nrefine", 2),
                         ("max_refinements", 0)):
            val = getattr(o, name)
            if name == "restarts" and val is None:
                continue
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
                raise ParameterError(f"{name} = {val!r}; allowed: an integer >= {lo}")
        v.in_range("refine_rtol", o.refine_rtol, 0.0, 0.1, lo_open=True)
        v.in_range("rtol", o.rtol, 1e-12, 0.1)
        v.in_range("exit_rtol", o.exit_rtol, 0.0, 0.1)
        if o.time_limit is not None:
            v.positive("time_limit", o.time_limit, "s")
        try:
            lev = tuple(float(x) for x in o.levels)
        except TypeError:
            raise ParameterError(f"levels = {o.levels!r}; allowed: a sequence of floats > 0") \
                from None
        if not lev or any(not math.isfinite(x) or x <= 0 for x in lev):
            raise ParameterError(f"levels = {o.levels!r}; allowed: a non-empty sequence of "
                                 "finite floats > 0")
        if o.scaling is not None and not isinstance(o.scaling, dict):
            raise ParameterError(f"scaling = {o.scaling!r}; allowed: None or a dict of "
                                 "scale_plant keywords")
        object.__setattr__(o, "levels", lev)
        return o


# --------------------------------------------------------------------------- starts


class Start(NamedTuple):
    """A candidate initial controller in section coordinates, with its quality."""

    label: str
    st: SectionStructure
    theta: np.ndarray
    omegas: np.ndarray
    betas: np.ndarray
    stable: bool       # the start's closed loop is stable
    gamma: float       # its dense-grid gamma (inf for an ill-posed loop)


class _StartSet(NamedTuple):
    """The starts of one (order, seed, strictly_proper), cached per plant."""

    starts: list       # of Start, best first
    rng_state: dict    # the seeded generator after building them (restarts continue it)
    notes: tuple       # fallbacks taken while building them


def _perturb(rng, theta, sigma):
    """A random restart: relative perturbation plus a small absolute one (zero entries)."""
    return theta * (1.0 + sigma * rng.standard_normal(theta.size)) \
        + 1e-3 * sigma * rng.standard_normal(theta.size)


def _initial_controllers(prob: Problem) -> list:
    """[(label, (A, B, C, D))] of order k in scaled units: init, DC gains, truncations."""
    k, opts, gs = prob.order, prob.opts, prob.scaled
    ncon, nmeas = gs.ncon, gs.nmeas
    raw = []
    if opts.init is not None:
        from ...lft import as_controller

        K0 = as_controller(opts.init, ninputs=prob.plant.nmeas, noutputs=prob.plant.ncon,
                           name="init")
        if K0.nstates > k:
            raise ParameterError(f"init has {K0.nstates} states; allowed: at most the "
                                 f"requested order {k}")
        if K0.nstates < k:
            # order k contains every lower order: the exact embedding pads with sections whose
            # output matrix is zero (the transfer function, so the certified gamma, is the
            # init's: kept as the fallback); IPOPT starts from sections of negligible gain
            # (at C = 0 the sections' B and C have zero gradients: a saddle point)
            prob.init_exact = ct.parallel(K0, _small_sections(k - K0.nstates, prob, K0,
                                                              gain=0.0))
            K0 = ct.parallel(K0, _small_sections(k - K0.nstates, prob, K0))
        else:
            prob.init_exact = K0
        Ks = prob.scaling.controller_to_scaled(K0)
        raw.append(("init", tuple(np.asarray(M, dtype=float) for M in
                                  (Ks.A, Ks.B, Ks.C, Ks.D))))
    fulls = prob.fulls.controllers
    if k == 0:
        # the full-order controllers' DC gains are often better static gains than D_K
        for i, (A, B, C, D) in enumerate(fulls):
            if A.size and np.linalg.cond(A) < 1e12:
                raw.append((f"DC gain of full-order controller {i}",
                            (np.zeros((0, 0)), np.zeros((0, nmeas)), np.zeros((ncon, 0)),
                             D - C @ np.linalg.solve(A, B))))
    for i, K in enumerate(fulls):
        bt = balanced_truncation(*K, k)
        if bt is not None:
            raw.append((f"truncation of full-order controller at level {_level(prob, i)}", bt))
    return raw


def _level(prob: Problem, i: int) -> str:
    """The level of full-order controller i, for a start's label."""
    levels = prob.opts.levels
    return f"(1 + {levels[i] if i < len(levels) else '?'}) gamma_est"


#: residualizations are added as starts when no truncation start is stable within this
#: relative distance of the full-order gamma estimate (a truncation that close is as good a
#: start as any reduction; the paper's plant: 0.03 %)
RESIDUALIZE_RTOL = 0.01


#: ... and the best one runs as an extra start when stable and its gamma is at most this
#: times the best stable usual start's (COMPleib AC15 order 2: 19.9 against the order-1
#: design's 15.17, and it ends at 14.91 against 15.17; HE4 order 1: 42.8 against 22.84, and
#: it cost 8 s for nothing)
RESIDUAL_START_RATIO = 1.5


def _residualizations(prob: Problem) -> list:
    """[(label, (A, B, C, D))]: order-k balanced residualizations of the full-order
    controllers (k > 0; at k = 0 they are the DC-gain starts)."""
    k, raw = prob.order, []
    for i, K in enumerate(prob.fulls.controllers):
        if not 0 < k < K[0].shape[0]:
            continue
        br = balanced_residualization(*K, k)
        if br is not None:
            raw.append((f"residualization of full-order controller at level {_level(prob, i)}",
                        br))
    return raw


def _sections(prob: Problem, A, B, C, D, rng):
    """Section coordinates (theta, omegas, betas, st) of (A, B, C, D); ``None`` if none found.

    The parallel-section form needs distinct eigenvalues: on failure, a tiny
    seeded perturbation of A is tried (twice more).
    """
    for _attempt in range(3):
        try:
            theta, om, be, st = theta_from_statespace(A, B, C, D, prob.opts.strictly_proper)
            if not np.all(np.isfinite(theta)):
                raise np.linalg.LinAlgError("non-finite coordinates")
            return theta, om, be, st
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
            A = A + 1e-9 * (1 + np.abs(A).max()) * rng.standard_normal(A.shape)
    return None


def _zero_start(prob: Problem) -> Start:
    """The zero controller with unit sections at the plant's middle frequency."""
    gs = prob.scaled
    st = structure_for(prob.order, gs.ncon, gs.nmeas, prob.opts.strictly_proper)
    om = np.full(st.nsec, math.sqrt(prob.pf.wmin * prob.pf.wmax))
    be = np.ones(st.nsec)
    theta = np.zeros(st.ntheta)
    i = 0
    for s in st.sizes:
        # denominator s^2 + 1.4 s + 1 (damping 0.7) or s + 1; zero numerator and D_K
        theta[i:i + s] = [1.0, 1.4][:s] if s == 2 else [1.0]
        i += st.section_len(s)
    stable, g = prob.start_quality(st, theta, om, be)
    return Start("zero controller", st, theta, om, be, stable, g)


def _starts(prob: Problem, seed: int) -> tuple:
    """Candidate starts, best first (stable, then by gamma); (starts, rng, notes)."""
    rng = np.random.default_rng(seed)
    out, notes = [], []

    def add(raw):
        for label, (A, B, C, D) in raw:
            sec = _sections(prob, A, B, C, D, rng)
            if sec is None:
                notes.append(f"the start '{label}' has no parallel-section form (repeated "
                             "eigenvalues even after a perturbation), so it was dropped")
                continue
            theta, om, be, st = sec
            stable, g = prob.start_quality(st, theta, om, be)
            out.append(Start(label, st, theta, om, be, stable, g))

    add(_initial_controllers(prob))
    g_est = prob.fulls.gamma_est
    close = math.isfinite(g_est) and any(
        s.stable and s.label.startswith("truncation") and s.gamma <= g_est * (1 + RESIDUALIZE_RTOL)
        for s in out)
    if not close:
        add(_residualizations(prob))
    if not out:
        why = prob.fulls.note if not prob.fulls.controllers else \
            f"no balanced truncation of order {prob.order} exists"
        notes.append(f"no start from a full-order controller ({why}): the only start is the "
                     "zero controller, so the result is a local optimum from an arbitrary point")
        out.append(_zero_start(prob))
    out.sort(key=lambda s: (not s.stable, s.gamma))
    return out, rng, tuple(notes)


#: controller templates of requirement designs (Table 1 actuator, 100-1000 Hz band), found
#: by seeded searches and scaled with the actuator mass, its suspension frequency f_a and
#: the band's lower edge f1:
#: * velocity band-pass u = c s / (s^2 + 2 zeta w1 s + w1^2) a: passive over the +-50 % box,
#:   ~15 N s/m in band (w1 = 0.962 x 2 pi f_a, c = 15.6 N s/m, zeta = 0.9);
#: * low-pass mass feedback u = 0.9 m0 (1 + s / wz) wp^2 / (s^2 + 1.1 wp s + wp^2) a: ~110 N s/m
#:   in band with beta* = 0.43 (wz = 0.85 x 2 pi f1, wp = 0.95 x 2 pi f1); its first-order
#:   form 0.9 m0 wp / (s + wp).
_BANDPASS = {"gain_n_s_per_m": 15.6, "f1_over_fa": 0.962, "zeta": 0.9}
_LOWPASS = {"mass_fraction": 0.9, "fz_over_f1": 0.85, "fp_over_f1": 0.95, "zeta": 0.55}
#: IPOPT defaults of requirement designs (merged under the user's ``ipopt`` options): the
#: robust-stability rows are spectral abscissae (no second derivatives), and a
#: quasi-Newton Hessian costs 3-4x less per iteration than the exact one here
REQUIREMENT_IPOPT = {"hessian_approximation": "limited-memory"}


def _small_sections(n: int, prob: Problem, K0: ct.StateSpace,
                    gain: float = 1e-6) -> ct.StateSpace:
    """n states of sections with gains ``gain`` times K0's at 10x the plant's fastest pole
    (``gain = 0``: output matrix exactly zero, so K0 + sections has K0's transfer function).

    With ``max_pole_hz`` the sections' poles stay below half of that bound."""
    w_hi = 10.0 * prob.pf.wmax * prob.scaling.time_scale
    if prob.opts.max_pole_hz is not None:
        w_hi = min(w_hi, 0.5 * 2 * math.pi * prob.opts.max_pole_hz / 2.0 ** max(n // 2 - 1, 0))
    g = gain * max(float(np.max(np.abs(ct.frequency_response(K0, [w_hi]).magnitude))),
                   1e-300)
    ny, nu = K0.ninputs, K0.noutputs
    parts = []
    for i in range(n // 2):
        w = w_hi * 2.0 ** i
        parts.append(ct.ss([[0.0, w], [-w, -1.4 * w]], np.full((2, ny), w),
                           np.full((nu, 2), g), np.zeros((nu, ny))))
    if n % 2:
        parts.append(ct.ss([[-w_hi]], np.full((1, ny), w_hi), np.full((nu, 1), g),
                           np.zeros((nu, ny))))
    out = parts[0]
    for p in parts[1:]:
        out = ct.parallel(out, p)
    return out


def _template_starts(prob: Problem, rng) -> list:
    """Starts for the actuator requirements: low-pass mass feedback, band-pass, near zero.

    Extra states are sections with small gains, the first at 10x the band's upper edge and
    each next one an octave lower (away from the virtual structure's mode, 42 kHz for
    Table 1), plus a first-order part at 10x the edge for an odd count.
    """
    tg = prob.targets
    a = prob.plant.actuator
    wa = math.sqrt(a.stiffness / a.mass)
    f1, f2 = tg.dmp.band_hz if tg.dmp is not None else (100.0, 1000.0)
    k = prob.order

    def tf(num, den):
        return ct.ss(ct.tf(num, den))

    def extra(n):
        w_hi = 2 * math.pi * 10.0 * f2
        parts = [tf([1e-3, 0.0], [1.0, 1.4 * w_hi / 2.0 ** i, (w_hi / 2.0 ** i) ** 2])
                 for i in range(n // 2)]
        if n % 2:
            parts.append(tf([1e-3 * w_hi], [1.0, w_hi]))
        return parts

    wz = _LOWPASS["fz_over_f1"] * 2 * math.pi * f1
    wp = _LOWPASS["fp_over_f1"] * 2 * math.pi * f1
    g = _LOWPASS["mass_fraction"] * a.mass
    w1 = _BANDPASS["f1_over_fa"] * wa
    cands = []
    if k >= 2:
        cands.append(("low-pass mass feedback",
                      [tf([g * wp * wp / wz, g * wp * wp],
                          [1.0, 2 * _LOWPASS["zeta"] * wp, wp * wp])] + extra(k - 2)))
        cands.append(("velocity band-pass",
                      [tf([_BANDPASS["gain_n_s_per_m"], 0.0],
                          [1.0, 2 * _BANDPASS["zeta"] * w1, w1 * w1])] + extra(k - 2)))
    elif k == 1:
        cands.append(("low-pass mass feedback", [tf([g * wp], [1.0, wp])]))
    if tg.dsp is not None:
        # hook: a design for a DSP chain starts from the chain's own templates
        # (targets.Targets.chain_templates); the continuous ones violate its floor
        cands = [(label, [K]) for label, K in tg.chain_templates(k)]
    if k == 0 or tg.pas is not None and k == 1:
        # a start no optimizer leaves usefully, but feasible: only where nothing else is
        cands.append(("near-zero controller (the bare actuator)", extra(k)))
    out = []
    for label, parts in cands:
        K = parts[0] if parts else ct.ss([], [], [], [[0.0 if prob.opts.strictly_proper
                                                      else 1e-6]])
        for part in parts[1:]:
            K = ct.parallel(K, part)
        Ks = prob.scaling.controller_to_scaled(K)
        sec = _sections(prob, *(np.asarray(M, dtype=float) for M in (Ks.A, Ks.B, Ks.C, Ks.D)),
                        rng)
        if sec is None:
            continue
        theta, om, be, st = sec
        stable, gam = prob.start_quality(st, theta, om, be)
        if stable:
            out.append(Start(label, st, theta, om, be, stable, gam))
    return out


def _cached_starts(prob: Problem, su: _Setup, seed: int) -> tuple:
    """(starts, rng) of the call from the plant's cache (not with ``init``); notes recorded."""
    skey = (prob.order, seed, bool(prob.opts.strictly_proper))
    cached = su.starts.get(skey) if prob.opts.init is None else None
    if cached is not None:
        rng = np.random.default_rng()
        rng.bit_generator.state = cached.rng_state
    else:
        starts, rng, notes = _starts(prob, seed)
        cached = _StartSet(starts, rng.bit_generator.state, notes)
        if prob.opts.init is None:
            su.starts[skey] = cached
    for note in cached.notes:
        prob.note(note)
    return cached.starts, rng


#: labels of the starts reduced from full-order (gamma-optimal) controllers
GAMMA_START_LABELS = ("truncation", "residualization", "DC gain")


def _plan(prob: Problem, starts: list, rng) -> list:
    """The starts to run: the ``starts`` best distinct ones, the best residualization (an
    extra start, see RESIDUAL_START_RATIO), then the random restarts."""
    if not starts:
        raise SynthesisError(
            f"no start for the order-{prob.order} search: every start (truncations, "
            "templates, the given init) failed to build a stabilizing controller; pass "
            "init= a stabilizing controller of this order")
    plan = []
    n_starts = prob.opts.starts
    is_resid = [prob.targets is None and s.label.startswith("residualization") for s in starts]
    resid = [s for s, r in zip(starts, is_resid, strict=True) if r]
    others = [s for s, r in zip(starts, is_resid, strict=True) if not r]
    if prob.targets is not None:
        # the user's start and the templates, then one gamma start (robust, not passive)
        n_starts = sum(1 for s in starts if not s.label.startswith(GAMMA_START_LABELS))
        n_starts += any(s.label.startswith(GAMMA_START_LABELS) for s in starts)

    def add(s):
        # identical starts (e.g. equal DC gains of several full-order controllers) run once
        if any(p.st == s.st and np.allclose(p.theta, s.theta, rtol=1e-9, atol=1e-12)
               for p in plan):
            return False
        plan.append(PlanEntry(s.label, s.st, s.theta, s.omegas, s.betas, s.gamma))
        return True

    for s in others:
        if len(plan) >= n_starts:
            break
        add(s)
    # the best residualization runs too, unless it starts far above the usual starts
    best_usual = min((s.gamma for s in others if s.stable), default=math.inf)
    for s in resid:
        if s.stable and s.gamma <= RESIDUAL_START_RATIO * best_usual and add(s):
            break
    n_restarts = prob.opts.restarts
    if n_restarts is None:
        # a SISO static gain has one coordinate, already started from every DC gain; the
        # templates of requirement designs already give two or three different starts
        n_restarts = 0 if (prob.order == 0 and prob.scaled.ncon * prob.scaled.nmeas == 1) \
            or prob.targets is not None else 1
    best = (others or starts)[0]      # the restarts perturb the best of the usual starts
    for r in range(n_restarts):
        sigma = 0.1 * (r + 1)
        plan.append(PlanEntry(f"random restart {r + 1} (sigma = {sigma:g}) of: {best.label}",
                              best.st, _perturb(rng, best.theta, sigma), best.omegas,
                              best.betas, None))
    return plan


# --------------------------------------------------------------------------- per-plant cache


@dataclass
class _Setup:
    """Per-plant data shared by every order, seed and start (cached, see _plant_setup)."""

    plant: GeneralizedPlant
    scaled: GeneralizedPlant
    scaling: PlantScaling
    pf: PlantFreq
    fulls: FullOrder
    base: np.ndarray
    dense: np.ndarray
    Gdense: tuple
    gamma_lb: float         # full-order lower bound, 0 if none
    notes: tuple = ()       # per-plant fallbacks (recorded on every call)
    starts: dict = field(default_factory=dict)   # (order, seed, strictly_proper) -> _StartSet
    chained: dict = field(default_factory=dict)  # (order, seed, options, goals) -> Design/None


_SETUPS = LRUCache(8)


def _gamma_bounds(scaled: GeneralizedPlant) -> tuple:
    """Full-order optimum bracket (lo, hi, why) by Riccati bisection; (0, None, why) if none.

    No controller of *any* order reaches a closed-loop norm below the
    full-order optimum, so a certified fixed-order gamma within ``exit_rtol``
    of this bound cannot be improved by further starts or refinements. The
    bisection's infeasible end is used (a lower bound up to the Riccati test's
    own tolerance); singular plants (no Riccati solution) give 0: no early
    exit, and ``why`` says why.
    """
    from ..riccati import riccati_gamma_opt

    try:
        lo, hi, _it, _reason = riccati_gamma_opt(scaled.blocks(), rtol=1e-6)
    except Exception as exc:  # noqa: BLE001 -- any failure of the test: no bound, no early exit
        return 0.0, None, f"{type(exc).__name__}: {exc}"
    if not (math.isfinite(lo) and lo > 0 and math.isfinite(hi)):
        return 0.0, None, f"the bisection ended at [{lo:.6g}, {hi:.6g}]"
    return float(lo), float(hi), ""


def _plant_setup(plant: GeneralizedPlant, opts: FixedOrderOptions) -> _Setup:
    """Scaled plant, its frequency data, full-order controllers and the gamma lower bound.

    Cached per plant *object* (identity) and the options they depend on
    (``scaling``, ``levels``, ``nfreq``), so repeated designs on one plant (all
    orders, several seeds) pay for this once. Plants are frozen dataclasses;
    the cache holds a reference, so an id is never reused while cached.
    """
    key = (id(plant), repr(sorted((opts.scaling or {}).items())), opts.levels, opts.nfreq)
    return _SETUPS.get_or_build(key, lambda: _build_setup(plant, opts),
                                valid=lambda su: su.plant is plant)


def _build_setup(plant, opts) -> _Setup:
    rep = _check_plant(plant)
    gs, sc = scale_plant(plant, **(opts.scaling or {}))
    pf = PlantFreq.from_plant(gs)
    _check_fixed_modes(pf, sc)
    if rep.a2:
        lb, ub, why = _gamma_bounds(gs)
    else:
        # a singular plant has no Riccati solution at any level: do not bisect for one
        lb, ub, why = 0.0, None, "the plant is singular (" + "; ".join(
            f for f in rep.failed() if f.startswith("A2")) + ")"
    notes = ()
    if ub is None:
        notes = (f"no full-order lower bound on gamma (Riccati gamma-iteration: {why}): no "
                 "early exit, and the truncated full-order controllers use SB10AD's own "
                 "gamma estimate, which can be off by percents",)
    fulls = full_order_controllers(gs, opts.levels, ub)
    base, dense = _grids(pf, opts.nfreq)
    return _Setup(plant, gs, sc, pf, fulls, base, dense, pf.response(dense), lb, notes)


def _check_plant(plant: GeneralizedPlant):
    """Reject plants the engine cannot handle, before any solver runs; the A1-A4 report.

    D22 != 0 is supported (the paper's plant has D22 = -1 / m_v): the NLP, its
    stability constraint and SB10AD take it into account, and the Riccati bound
    is invariant under the loop shift y0 = y - D22 u. Non-finite entries and
    inconsistent dimensions are rejected by :class:`~hinf_casadi.GeneralizedPlant`.

    Raises
    ------
    AssumptionError
        A1 fails: (A, B2) not stabilizable or (C2, A) not detectable (PBH test of
        :func:`~hinf_casadi.synthesis.assumptions.check_assumptions`), so no
        controller of any order stabilizes the plant.
    """
    from ..assumptions import check_assumptions

    rep = check_assumptions(plant)
    failed = [f for f in rep.failed() if f.startswith("A1")]
    if failed:
        raise AssumptionError(
            f"plant {plant.name!r} fails the stabilizability test of fixed-order synthesis: "
            + "; ".join(failed) + " (PBH test on the scaled plant): no controller of any "
            "order stabilizes it")
    return rep


def _check_fixed_modes(pf: PlantFreq, sc: PlantScaling) -> None:
    """Raise SynthesisError when a mode no controller can move is not stable."""
    bad = [lam for lam in pf.fixed_modes if lam.real >= -1e-12 * max(1.0, abs(lam))]
    if bad:
        raise SynthesisError(
            f"mode(s) {[complex(b * sc.time_scale) for b in bad]} rad/s are not in the loop "
            "u -> y' (uncontrollable or unobservable) and not stable: no controller of any "
            "order stabilizes the plant", status="unstabilizable")


#: gamma is normalized by the full-order estimate unless the best start's gamma is more than
#: this many times above it (the paper's plant: at most 5.2, order 0)
GAMMA_REF_RATIO = 50.0
#: at most this many plant pole magnitudes are added to the base samples (the least damped)
MAX_RESONANCE_SAMPLES = 16


def _grids(pf: PlantFreq, nfreq: int) -> tuple:
    """(base NLP samples, dense check grid) in scaled rad/s; ``nfreq`` base points."""
    A = pf.blocks[0]
    scale_a = max(1.0, float(np.abs(A).max()) if A.size else 1.0)
    wlo, whi = pf.wmin, pf.wmax
    base = base_grid(wlo, whi, nfreq)
    # the plant's own resonances are sharp: sample them
    lam = np.linalg.eigvals(A) if A.size else np.array([])
    def at(x):
        # an undamped pole's own frequency is a pole of the plant's response: sample next to it
        return round(float(abs(x)) * (1.0 + 1e-3 * (abs(x.real) <= 1e-12 * abs(x))), 12)

    zeta = {}
    for x in lam:
        if abs(x) > 1e-12 * scale_a:
            z = abs(x.real) / abs(x)
            zeta[at(x)] = min(zeta.get(at(x), z), z)
    res = sorted(zeta)
    if len(res) > MAX_RESONANCE_SAMPLES:
        # large plants: the least damped poles only (the NLP's cost grows with the samples)
        res = sorted(sorted(res, key=lambda w: (zeta[w], w))[:MAX_RESONANCE_SAMPLES])
    base = np.unique(np.concatenate([base, np.asarray(res, dtype=float)]))
    if A.size and np.linalg.cond(A) > 1e12:
        base = base[base > 0]  # a pole at s = 0: no sample at w = 0
    dense = np.logspace(math.log10(wlo) - 3, math.log10(whi) + 3, 1500)
    return base, dense


# --------------------------------------------------------------------------- entry point


def fixed_order_synthesis(plant: GeneralizedPlant, order: int, seed: int | None = 0, *,
                          objective=None, constraints=(), **options) -> Design:
    """Fixed-order H-infinity controller u = K y' by a CasADi NLP solved with IPOPT.

    Minimizes gamma = ||F_l(G, K)||_inf over controllers with ``order``
    states for the generalized plant of eqs (15)-(18). The NLP (on the scaled
    plant) has the controller's parallel-section coordinates and the level
    t = gamma^2 as variables; the performance is sigma_max(T(j w_i))^2 <= t
    at adaptively refined sample frequencies (principal minors of
    t I - T^H T), and closed-loop stability is an exact test whose domain is the
    stable set (no iterate is unstable; no Python callback in IPOPT's loop). With
    ``chain`` (default) order k is never worse than order k - 1. The
    result is certified by :func:`~hinf_casadi.hinf_norm` on the original
    plant; see the module docstring for the formulation and references.

    Parameters
    ----------
    plant : GeneralizedPlant
        Generalized plant (original units), e.g. the paper's Controller 2
        plant from :func:`~hinf_casadi.generalized_plant`.
    order : int
        Controller order k, 0 (static gain) <= k <= n (plant order).
    seed : int or None
        Seed of the random restarts (deterministic for a given seed; ``None``
        means 0).
    objective : Requirement, optional
        What to optimize (:mod:`hinf_casadi.synthesis.requirements`): ``Hinf()``
        (default), ``AddedDamping(band_hz)`` or ``Passivity()``.
    constraints : sequence of Requirement
        Hard requirements: ``Hinf(at_most=...)``, ``RobustStability(margin, structure)``,
        ``Passivity(margin)``, ``AddedDamping(band_hz, at_least=...)``,
        ``MaxPoleFrequency(hz)``, ``StrictlyProper()``. Each is enforced inside the
        NLP (sampled, refined where its exact certificate finds the worst point)
        and re-checked exactly after the solve (``Design.requirements``).
    **options
        Keyword options of :class:`FixedOrderOptions`: ``strictly_proper``,
        ``max_pole_hz``, ``starts``, ``restarts``, ``levels``, ``init``,
        ``scaling``, ``ipopt`` (dict merged onto :data:`IPOPT_DEFAULTS`),
        ``nfreq``, ``nrefine``, ``refine_rtol``, ``max_refinements``, ``rtol``,
        ``exit_rtol``, ``warm_start``, ``time_limit``, ``nonsmooth``.

    Returns
    -------
    Design
        ``method="casadi"``; ``gamma`` certified by ``hinf_norm``;
        ``gamma_claimed`` the NLP's sampled level (a lower bound of gamma that
        agrees with it within ``refine_rtol`` when the refinement converged);
        ``solver_status`` IPOPT's return status; ``iterations`` the total IPOPT
        iterations of all starts; ``settings`` the options, the scaling, every
        start with its initial and final gamma; ``warnings`` the fallbacks that
        may have degraded the result (each also issued as a
        :class:`~hinf_casadi.HinfCasadiWarning`): no full-order lower bound,
        only the zero controller as a start, a start that could not be
        stabilized or converted, the ``time_limit`` cutting the search, or a
        certified gamma more than ``CLAIM_RTOL`` above the NLP's bound.

    Raises
    ------
    ParameterError
        Bad order, unknown option or IPOPT option, bad option value.
    AssumptionError
        The plant fails A1 (not stabilizable or not detectable), before any solver runs.
    SynthesisError
        No start gives a certified, stable closed loop with IPOPT converged
        ("no stabilizing controller of order k found" with the best spectral
        abscissa when no start could be stabilized)
        (e.g. no static gain stabilizes the plant, or a mode that no controller
        can move is unstable). ``.status`` is IPOPT's return status (or the
        reason), ``.best`` the best stable certified :class:`Design` found, if
        any.

    Notes
    -----
    gamma on the paper's plant is set by the actuator (~21 Hz) and virtual
    structure (~42 kHz) dynamics, not by the 50-1000 Hz band: compare designs
    also by :func:`~hinf_casadi.peak_reduction`.

    Early exit: the full-order optimum (Riccati bisection, cached per plant,
    reported as ``settings["gamma_lower_bound"]``) bounds every order's gamma
    from below; a start whose certified gamma is within ``exit_rtol`` of it
    ends the search. Per-plant data are cached by plant identity, so
    repeated calls on one plant object are faster than the first.

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> plant = hc.paper.reference_plant("ncf_unstable")
    >>> d = hc.synthesize(plant, order=0)
    >>> round(d.gamma, 4), d.stable, d.order
    (2.6131, True, 0)
    """
    t0 = time.perf_counter()
    if not isinstance(plant, GeneralizedPlant):
        raise TypeError(f"plant must be a GeneralizedPlant, got {type(plant).__name__}")
    order = v.integer("order", order, 0, plant.nstates)
    seed = 0 if seed is None else v.integer("seed", seed, 0, None)
    given_objective = objective is not None
    asked = (objective, tuple(constraints))     # as given (the chain repeats the call)
    objective, constraints, req_opts = split_requirements(objective, constraints)
    for name, val in req_opts.items():
        if name in options and options[name] != val:
            raise ParameterError(f"{name} = {options[name]!r} contradicts the requirement that "
                                 f"sets it to {val!r}; allowed: one of the two")
    opts = FixedOrderOptions.from_kwargs({**options, **req_opts})
    su = _plant_setup(plant, opts)
    targets = Targets.from_requirements(plant, su.scaling, objective, constraints)
    base_ipopt = {} if targets.default else dict(REQUIREMENT_IPOPT)
    if uses_sigma_rows(plant.nexo, plant.nperf):
        base_ipopt = {**SIGMA_IPOPT, **base_ipopt}
    ipopt_items = validate_ipopt_options({**base_ipopt, **opts.ipopt})
    prob = _problem(plant, su, order, opts, ipopt_items, t0)
    if not targets.default:
        prob.targets, prob.goal_spec = targets, targets.spec
        prob.exit_level = 0.0        # the gamma bound says nothing about other goals
    if opts.chain and order > (1 if opts.strictly_proper else 0):
        _chain(prob, su, int(seed), *asked, options)
    if prob.lower_exact is not None and prob.targets is None and prob.exit_level > 0:
        low = _lower_candidate(prob)
        if low is not None and low.gamma <= prob.exit_level:
            # the padded lower order is at the full-order lower bound: nothing to improve
            return _finish(prob, targets, constraints, given_objective,
                           _result(prob, [], int(seed)))
    starts, rng = _cached_starts(prob, su, int(seed))
    prob.init_start = next((s_ for s_ in starts if s_.label == "init"), None)
    if prob.targets is not None:
        tg = prob.targets
        gamma_starts = [] if tg.pas is not None else list(starts)   # never passive: skip
        user = [s_ for s_ in starts if s_.label == "init"]
        starts = user + (_template_starts(prob, rng) if tg.pas is not None or
                         tg.dmp is not None else []) + [s_ for s_ in gamma_starts
                                                         if s_.label != "init"]
        lower = _lower_start(prob)
        if lower is not None:
            # the chain's padded order-(k-1) design is a start too, not only a candidate:
            # it meets every requirement, and order k's solve keeps it or improves on it
            starts = [lower] + starts
    finite = [s.gamma for s in starts if math.isfinite(s.gamma) and s.stable] or \
        [s.gamma for s in starts if math.isfinite(s.gamma)]
    if not math.isfinite(su.fulls.gamma_est) or su.gamma_lb <= 0 or \
            (finite and min(finite) > GAMMA_REF_RATIO * prob.gamma_ref):
        # no full-order estimate to normalize gamma with, only that of a regularized singular
        # plant, or one far below what this order reaches (COMPleib AC4, order 0: t = 1.9e5
        # at the start, and IPOPT stalls): the best (stable) start's gamma instead
        prob.gamma_ref = min(finite) if finite and min(finite) > 0 else 1.0
    mode = _nonsmooth_mode(prob)
    cands = _bfgs_from_starts(prob, starts) if mode == "only" else []
    if not cands:
        cands = _run(prob, _plan(prob, starts, rng))
        if mode != "off":
            cands += _polish(prob, cands)
    return _finish(prob, targets, constraints, given_objective, _result(prob, cands, int(seed)))


def _finish(prob: Problem, targets: Targets, constraints, given_objective: bool,
            d: Design) -> Design:
    """The re-check of the requirements the plain engine enforces through its options."""
    order = prob.order
    if targets.default and (constraints or given_objective):
        # requirements the plain engine enforces through its options: re-check them too
        from ..requirements import check_requirements

        res = check_requirements(d.controller, prob.plant, targets.objective, constraints)
        missed = [r for r in res if not r.met]
        d = dataclasses.replace(d, requirements=res)
        if missed:
            raise SynthesisError(
                f"fixed-order synthesis (order {order}) could not meet the hard "
                "requirements: " + "; ".join(r.summary() for r in missed), status=d.solver_status,
                best=d)
    return d


def _chain(prob: Problem, su: _Setup, seed: int, objective, constraints, options: dict):
    """The order-(k-1) design of the same call (cached per plant), padded exactly to order k
    with one uncoupled state, as ``prob.lower_exact`` (``None`` when order k - 1 fails)."""
    import warnings

    from ...exceptions import HinfCasadiWarning

    lower_opts = {k_: val for k_, val in options.items() if k_ != "init"}
    key = (prob.order - 1, seed, repr(sorted(lower_opts.items())), repr(objective),
           repr(tuple(constraints)))
    if key not in su.chained:
        try:
            with warnings.catch_warnings():
                # the order-(k-1) call's own notes belong to that call
                warnings.simplefilter("ignore", HinfCasadiWarning)
                d = fixed_order_synthesis(prob.plant, prob.order - 1, seed, objective=objective,
                                          constraints=constraints, **lower_opts)
        except SynthesisError:
            d = None
        su.chained[key] = d
    d = su.chained[key]
    if d is None or not (d.stable and math.isfinite(d.gamma)):
        return
    K0 = d.controller
    prob.lower_design = d
    prob.lower_exact = ct.parallel(K0, _padding_state(prob, K0))


def _padding_state(prob: Problem, K0: ct.StateSpace, gain: float = 0.0) -> ct.StateSpace:
    """One state whose output gains are ``gain`` times K0's at its pole (``gain = 0``: a zero
    output matrix, so K0 + it has K0's transfer function), its real pole at the geometric
    middle of the plant's frequency range (below half of ``max_pole_hz``): inside the band
    any implementation samples, never a fast pole a DSP cannot represent."""
    ts = prob.scaling.time_scale
    w = math.sqrt(prob.pf.wmin * prob.pf.wmax) * ts
    if prob.opts.max_pole_hz is not None:
        w = min(w, 0.5 * 2 * math.pi * prob.opts.max_pole_hz)
    ny, nu = K0.ninputs, K0.noutputs
    g = 0.0 if gain == 0.0 else gain * max(
        float(np.max(np.abs(ct.frequency_response(K0, [w]).magnitude))), 1e-300)
    return ct.ss([[-w]], np.full((1, ny), w), np.full((nu, 1), g), np.zeros((nu, ny)))


def _lower_start(prob: Problem) -> Start | None:
    """The chain's order-(k-1) design plus one state of negligible gain
    (:func:`_padding_state` with ``gain=1e-6``) as a start of a
    requirement design; ``None`` without a chained design, a section form or stability.

    As a candidate alone (:func:`_lower_candidate`) the padded design only bounds order k
    from below; as a start, order k's solve begins where order k - 1 ended (a feasible
    point, kept unless a round improves on it): on the paper's plant, robust order 2
    reaches 3299 N s/m from the order-1 design, against 2416 from the other starts.
    """
    d = prob.lower_design
    if d is None or prob.lower_exact is None:
        return None
    K0 = d.controller
    Ks = prob.scaling.controller_to_scaled(ct.parallel(K0, _padding_state(prob, K0, gain=1e-6)))
    # a generator of its own: the search's stream (templates, restarts) stays as it was
    sec = _sections(prob, *(np.asarray(M, dtype=float) for M in (Ks.A, Ks.B, Ks.C, Ks.D)),
                    np.random.default_rng(0))
    if sec is None:
        return None
    theta, om, be, st = sec
    stable, gam = prob.start_quality(st, theta, om, be)
    if not stable:
        return None
    return Start(f"the order-{prob.order - 1} design, padded", st, theta, om, be, stable, gam)


def _kept_status(order: int, status: str) -> str:
    """"order-j design kept (<status of the search that found it>)", j the lowest order kept."""
    head = "design kept ("
    if status.startswith("order-") and head in status:
        return status       # already a kept lower-order design: name the order it came from
    return f"order-{order} {head}{status})"


def _lower_candidate(prob: Problem) -> Candidate | None:
    """The padded order-(k-1) design (:func:`_chain`) as a certified candidate, or None."""
    K = prob.lower_exact
    if K is None:
        return None
    cert = prob.certify_controller(_named(prob, K))
    if not (cert.ok and cert.stable):
        return None
    st = structure_for(prob.order, prob.scaled.ncon, prob.scaled.nmeas,
                       prob.opts.strictly_proper)
    return Candidate.from_certificate(
        cert, theta=np.zeros(st.ntheta), omegas=np.ones(st.nsec), betas=np.ones(st.nsec),
        st=st, gamma_nlp=prob.lower_design.gamma_claimed,
        status=_kept_status(prob.order - 1, prob.lower_design.solver_status),
        iterations=0, refinements=0, solves=0,
        start=f"the order-{prob.order - 1} design, padded with an uncoupled state",
        start_gamma=cert.gamma)


def _problem(plant: GeneralizedPlant, su: _Setup, order: int, opts: FixedOrderOptions,
             ipopt_items: tuple, t0: float) -> Problem:
    """The call's :class:`~.solve.Problem` from the plant's cached setup."""
    g_est = su.fulls.gamma_est
    inv_rho = 0.0 if opts.max_pole_hz is None else \
        su.scaling.time_scale / (2 * math.pi * opts.max_pole_hz)
    return Problem(plant=plant, scaled=su.scaled, scaling=su.scaling, pf=su.pf, order=order,
                   opts=opts, ipopt_items=ipopt_items,
                   gamma_ref=float(g_est) if math.isfinite(g_est) else 1.0,
                   base=su.base, dense=su.dense, Gdense=su.Gdense, inv_rho=inv_rho, t0=t0,
                   fulls=su.fulls, gamma_lower_bound=su.gamma_lb,
                   exit_level=su.gamma_lb * (1 + opts.exit_rtol) if su.gamma_lb > 0 else 0.0,
                   notes=list(su.notes))


def _worth_running(entry: PlanEntry, cands: list) -> bool:
    """False for a start twice as bad as a converged design: not worth its solves."""
    done = [c.gamma for c in cands if c.converged]
    return not (done and entry.start_gamma is not None and entry.start_gamma > 2.0 * min(done))


def _run(prob: Problem, plan: list) -> list:
    """Run the plan's starts in turn; the candidates (early exit at the lower bound)."""
    limit = prob.opts.time_limit
    cands = []
    for i, entry in enumerate(plan):
        if limit is not None and cands and time.perf_counter() - prob.t0 > limit:
            left = sum(1 for e in plan[i:] if _worth_running(e, cands))
            if left:
                prob.note(f"time_limit = {limit:g} s stopped the search with {left} of its "
                          f"{len(plan)} starts not run (the result depends on the machine's "
                          "speed)")
            break
        if not _worth_running(entry, cands):
            continue
        solver = StartSolver if prob.targets is None else RequirementSolver
        c = solver(prob, entry).run()
        cands.append(c)
        if c.stable and c.certified:
            prob.check_bound(c.gamma)
        if c.converged and c.gamma <= prob.exit_level:
            break  # at the full-order lower bound: no start can do better
    return cands


#: at most this many points (the best distinct stable ones) are polished by BFGS
POLISH_POINTS = 2
#: BFGS iterations from a converged IPOPT point, and from any other point (a failed IPOPT
#: point or a start: BFGS alone must converge it; COMPleib TF1 needs 578)
POLISH_ITERS, BFGS_ITERS = 200, 1000
#: static gains with more entries than this skip IPOPT (``nonsmooth="only"``): the exact
#: Hessian of the compiled NLP is CasADi's forward-over-adjoint sweep of every sample's
#: rows in nu ny directions, so its cost and its generated code grow like (nu ny)^2
#: (COMPleib AC9, 20 entries, 2026-12-22: 250 ms per Hessian on CasADi's virtual
#: machine, 315 s for the design with a cold cache, and a C file gcc needed more than
#: 13 min and 2 GB to compile; AC1, 9 entries: 2.5 MB of C, 20 ms per iteration on the
#: virtual machine), while a BFGS iteration on the true norm costs O(n^3) and needs no
#: compiled code (AC9: 8.8 s, gamma 0.5 % above IPOPT's; HE3: 12 s and 2.7 % below).
#: At most 9 entries (AC1, AC2: IPOPT finds basins BFGS from the starts misses, AC1
#: 1.7e-6 against 0.015) the IPOPT search and its polish run as before
NONSMOOTH_ONLY_GAINS = 9


def _nonsmooth_mode(prob: Problem) -> str:
    """"off", "polish" or "only": the BFGS stage of this call (static gains, gamma only)."""
    opt = prob.opts.nonsmooth
    if prob.order != 0 or prob.targets is not None or opt is False:
        return "off"
    if opt == "only" or prob.scaled.ncon * prob.scaled.nmeas > NONSMOOTH_ONLY_GAINS:
        return "only"
    return "polish"


def _distinct(items: list, n: int) -> list:
    """The ``n`` best of ``items`` (candidates or starts) by ``.gamma``, with distinct gammas."""
    picked = []
    for x in sorted(items, key=lambda x: x.gamma):
        if len(picked) >= n:
            break
        if all(abs(x.gamma - q.gamma) > 1e-6 * q.gamma for q in picked):
            picked.append(x)
    return picked


def _bfgs_candidate(prob: Problem, norm, K0: np.ndarray, label: str, start_gamma: float,
                    converged_start: bool, beat: float | None = None):
    """BFGS from the scaled static gain K0, certified; the candidate or ``None``.

    With ``beat``, ``None`` unless BFGS moved and the certified gamma is below it.

    The candidate is eligible as the result when its start was a converged
    IPOPT point or BFGS itself stopped by a convergence test (no decrease
    along its direction, stalled, at a lower bound); one that hit the
    iteration limit from any other point is kept only as ``SynthesisError.best``.
    """
    from .nonsmooth import bfgs_static

    def certified(r):
        # (theta, omegas, betas, st, certificate) of BFGS's gain; None if not worth it
        if not math.isfinite(r.gamma) or beat is not None and not (r.iterations and
                                                                    r.gamma < beat):
            return None
        sec = _sections(prob, np.zeros((0, 0)), np.zeros((0, r.K.shape[1])),
                        np.zeros((r.K.shape[0], 0)), r.K, np.random.default_rng(0))
        if sec is None:
            return None
        theta, om, be, st = sec
        return theta, om, be, st, prob.certify(st, theta, om, be)

    budget = POLISH_ITERS if converged_start else BFGS_ITERS
    r = bfgs_static(norm, K0, max_iter=budget, floor=prob.exit_level)
    found = certified(r)
    if found is not None and r.reason == "at the lower bound" and r.iterations < budget \
            and found[4].ok and not prob.check_bound(found[4].gamma):
        # the bound BFGS stopped at was wrong (now dropped): go on from there
        more = bfgs_static(norm, r.K, max_iter=budget - r.iterations)
        r = more._replace(iterations=r.iterations + more.iterations)
        found = certified(r)
    prob.nonsmooth_iterations += r.iterations
    if found is None:
        return None
    theta, om, be, st, cert = found
    if not cert.ok or beat is not None and not cert.gamma < beat:
        return None
    eligible = converged_start or r.reason != "iteration limit"
    status = f"{NONSMOOTH_STATUS} ({r.reason})" if eligible else f"nonsmooth BFGS {r.reason}"
    return Candidate.from_certificate(
        cert, theta=theta, omegas=om, betas=be, st=st, gamma_nlp=r.gamma, status=status,
        iterations=0, refinements=0, solves=0,
        start=f"nonsmooth BFGS ({r.iterations} iterations) from: {label}",
        start_gamma=start_gamma)


def _polish(prob: Problem, cands: list) -> list:
    """BFGS on the true norm from the best stable certified IPOPT points; the improved ones.

    Each polished gain is certified on the original plant like any candidate
    and kept only when its certified gamma is below its start's (eligibility:
    :func:`_bfgs_candidate`).
    """
    from .nonsmooth import LoopNorm

    picked = _distinct([c for c in cands
                        if c.stable and c.certified and math.isfinite(c.gamma)], POLISH_POINTS)
    if not picked:
        return []
    norm = LoopNorm(prob.scaled.blocks())
    out = []
    for c in picked:
        Dk = realization(c.st, c.theta, c.omegas, c.betas)[3]
        cand = _bfgs_candidate(prob, norm, Dk, c.start, c.gamma, c.converged, beat=c.gamma)
        if cand is not None:
            out.append(cand)
    return out


def _bfgs_from_starts(prob: Problem, starts: list) -> list:
    """``nonsmooth="only"``: BFGS from the best distinct stable starts; the candidates.

    Empty when no start is stable (the caller then runs IPOPT, which stabilizes).
    """
    from .nonsmooth import LoopNorm, stabilize_static

    norm = LoopNorm(prob.scaled.blocks())
    picked = [(s.label, s.gamma, realization(s.st, s.theta, s.omegas, s.betas)[3])
              for s in _distinct([s for s in starts if s.stable and math.isfinite(s.gamma)],
                                 POLISH_POINTS)]
    if not picked:
        # no stable start: HIFOO's first phase, BFGS on the spectral abscissa from the
        # first starts (the search's order: the best full-order truncations first)
        for s in starts[:POLISH_POINTS]:
            K = stabilize_static(norm, realization(s.st, s.theta, s.omegas, s.betas)[3])
            if K is not None:
                picked.append((f"{s.label} (stabilized: BFGS on the spectral abscissa)",
                               math.inf, K))
    if not picked:
        prob.note("no stable start for BFGS alone (nonsmooth='only'), and BFGS on the "
                  "spectral abscissa stabilized none: IPOPT was run to stabilize")
        return []
    out = []
    for label, gamma, Dk in picked:
        cand = _bfgs_candidate(prob, norm, Dk, label, gamma, False)
        if cand is not None:
            out.append(cand)
    return out


# --------------------------------------------------------------------------- the result


def _settings(prob: Problem, cands: list) -> dict:
    """``Design.settings`` shared by the result and the best failed candidate."""
    opts, sc, fulls = prob.opts, prob.scaling, prob.fulls
    return {
        "options": {k: val for k, val in asdict(opts).items() if k != "init"},
        "init_given": opts.init is not None,
        "ipopt": dict(prob.ipopt_items),
        "scaling": {"time_scale": sc.time_scale, "u_scale": sc.u_scale.tolist(),
                    "y_scale": sc.y_scale.tolist()},
        "parametrization": "parallel normalized second-order sections (fixed_order.params)",
        "performance_rows": (
            "sampled directions |T(j w) v|^2 <= t (compiled)"
            if uses_sigma_rows(prob.scaled.nexo, prob.scaled.nperf)
            else "principal minors of t I - T^H T (compiled)"),
        "full_order": {"gamma_est": fulls.gamma_est, "note": fulls.note,
                       "count": len(fulls.controllers)},
        "nsamples": int(prob.base.size + opts.nrefine),
        "gamma_lower_bound": prob.gamma_lower_bound,
        "solves": prob.solves,
        "nonsmooth_mode": _nonsmooth_mode(prob),     # "off", "polish" or "only"
        "nonsmooth_iterations": prob.nonsmooth_iterations,
        "starts": [c.summary() for c in cands],
    }


def _claim_note(c: Candidate) -> str | None:
    """The note when the certified gamma is more than CLAIM_RTOL above the NLP's bound."""
    g, gn = c.gamma, c.gamma_nlp
    if not (math.isfinite(g) and math.isfinite(gn) and g > gn * (1 + CLAIM_RTOL)):
        return None
    return (f"the certified gamma {g:.6g} is {100 * (g / gn - 1):.3g} % above the NLP's "
            f"sampled bound {gn:.6g} (tolerance {100 * CLAIM_RTOL:g} %): the frequency "
            "samples missed the peak, so this point is not a local optimum of the true problem")


def _design(prob: Problem, c: Candidate, settings: dict, seed: int,
            requirements: tuple = ()) -> Design:
    """The :class:`~hinf_casadi.Design` of candidate ``c``, with the call's notes."""
    notes, status = list(prob.notes), c.status
    claim = _claim_note(c) if prob.targets is None or prob.targets.spec.objective == "hinf" \
        else None
    if claim is not None:
        notes.append(claim)
        status = f"{status}; certificate above the NLP bound"
    return Design(controller=c.K, gamma=c.gamma, gamma_claimed=c.gamma_nlp,
                  peak_frequency_hz=c.omega / (2 * math.pi), closed_loop_poles=c.poles,
                  stable=c.stable, method="casadi", order=prob.order, solver_status=status,
                  iterations=prob.iterations, wall_time=time.perf_counter() - prob.t0,
                  seed=seed, plant=prob.plant, settings=dict(settings, chosen=c.start),
                  warnings=tuple(notes), requirements=requirements)


def _solver_status(status: str) -> str:
    """A candidate's status for a message: IPOPT's return status is named as such."""
    return status if status.startswith(("nonsmooth", NONSMOOTH_STATUS, "stabilization")) \
        else f"IPOPT {status}"


def _failure(prob: Problem, cands: list, best: Design | None, extra: str = "",
             head: str | None = None):
    statuses = sorted({c.status for c in cands})
    status = statuses[0] if len(statuses) == 1 else ", ".join(statuses)
    why = "; ".join(f"{c.start}: {_solver_status(c.status)}, gamma = {c.gamma:.6g}, "
                    f"{'stable' if c.stable else 'unstable'}, {c.cert_message}" for c in cands)
    notes = f" (notes: {'; '.join(prob.notes)})" if prob.notes else ""
    if head is None:
        head = f"found no certified stabilizing controller{extra}"
    raise SynthesisError(f"fixed-order synthesis (order {prob.order}) {head}: {why}{notes}",
                         status=status, best=best)


def _result(prob: Problem, cands: list, seed: int) -> Design:
    """The best converged candidate as a Design (its notes issued as warnings), else raise."""
    settings = _settings(prob, cands)
    if prob.targets is not None:
        return _requirement_result(prob, cands, settings, seed)
    ok = [c for c in cands if c.converged]
    pick = min(ok, key=lambda c: c.gamma) if ok else None
    low = _lower_candidate(prob)
    if low is not None and (pick is None or low.gamma < pick.gamma):
        # order k contains the padded order k - 1 (chain): never worse than it
        pick = low
        settings["starts"].append(low.summary())
    kept = _init_candidate(prob, pick)
    if kept is not None:
        # order k contains the (padded) lower-order init: never return a worse controller
        prob.note(f"no start improved on the given init controller (certified gamma "
                  f"{kept.gamma:.6g}{'' if pick is None else f' < {pick.gamma:.6g}'}), so it "
                  "is returned (padded to the order)")
        pick = kept
        settings["starts"].append(kept.summary())
    if pick is not None:
        d = _design(prob, pick, settings, seed)
        for note in d.warnings:
            warn(f"fixed-order synthesis (order {prob.order}): {note}")
        return d
    good = [c for c in cands if c.stable and c.certified]
    best = _design(prob, min(good, key=lambda c: c.gamma), settings, seed) if good else None
    if not any(c.stable for c in cands):
        alphas = [float(np.max(c.poles.real)) for c in cands if np.size(c.poles)]
        extra = "" if not alphas else (
            f"; best closed-loop spectral abscissa {min(alphas):.6g} rad/s (>= 0: unstable)")
        _failure(prob, cands, best, "", head=f"no stabilizing controller of order "
                 f"{prob.order} found{extra}")
    _failure(prob, cands, best, " with IPOPT converged")


def _init_candidate(prob: Problem, pick: Candidate | None) -> Candidate | None:
    """The user's init controller as a candidate when it beats ``pick`` (certified); else None."""
    s = prob.init_start
    if s is None or not s.stable:
        return None
    exact = getattr(prob, "init_exact", None)
    if exact is not None:
        # the exactly embedded init (zero-output padding): its certificate is the init's
        cert = prob.certify_controller(_named(prob, exact))
    else:
        cert = prob.certify(s.st, s.theta, s.omegas, s.betas)
    if not cert.ok or (pick is not None and cert.gamma >= pick.gamma):
        return None
    return Candidate.from_certificate(
        cert, theta=np.asarray(s.theta), omegas=np.asarray(s.omegas),
        betas=np.asarray(s.betas), st=s.st, gamma_nlp=math.nan,
        status="init controller kept (no IPOPT point improved on it)", iterations=0,
        refinements=0, solves=0, start="init (as given, padded to the order)",
        start_gamma=s.gamma)


def _named(prob: Problem, K: ct.StateSpace) -> ct.StateSpace:
    """K (original units) with the plant's measurement and control names."""
    sys = prob.plant.system
    names_in = [sys.output_labels[-prob.plant.nmeas + i] for i in range(prob.plant.nmeas)]
    names_out = [sys.input_labels[-prob.plant.ncon + i] for i in range(prob.plant.ncon)]
    return ct.ss(K.A, K.B, K.C, K.D, inputs=names_in, outputs=names_out, name="K")


def _scaled_gain(K: ct.StateSpace, lam: float) -> ct.StateSpace:
    """lam K (C and D scaled), with K's signal names."""
    return ct.ss(K.A, K.B, lam * np.asarray(K.C), lam * np.asarray(K.D),
                 inputs=list(K.input_labels), outputs=list(K.output_labels), name=K.name)


def _restore(prob: Problem, c, res):
    """The largest gain scaling lam in (0, 1) of a near-feasible candidate's controller that
    meets every hard requirement (passivity and robust stability hold for lam -> 0, where
    only the bare actuator is left); ``None`` when none is found.

    The NLP's point can end between samples just outside a bound (an iteration limit, a
    crossing between samples); scaling the controller back is an exact, certified repair.
    """
    from ..requirements import check_requirements

    tg = prob.targets

    def trial(lam):
        K = _scaled_gain(c.K, lam)
        out = check_requirements(K, prob.plant, tg.objective, tg.constraints)
        return K, out, all(r.met for r in out)

    lo = None
    for lam in (0.99, 0.95, 0.85, 0.7, 0.5, 0.3):
        got = trial(lam)
        if got[2]:
            lo = (lam, got)
            break
    if lo is None:
        return None
    lam, best = lo
    hi = {0.99: 1.0, 0.95: 0.99, 0.85: 0.95, 0.7: 0.85, 0.5: 0.7, 0.3: 0.5}[lam]
    for _ in range(8):
        mid = 0.5 * (lam + hi)
        got = trial(mid)
        if got[2]:
            lam, best = mid, got
        else:
            hi = mid
    K, out, _ = best
    cert = prob.certify_controller(K)
    if not cert.stable:
        return None
    fields = {f: getattr(c, f) for f in c.__dataclass_fields__}
    fields.update(cert=cert,
                  start=f"{c.start}, gain scaled by {lam:.6g} to meet the requirements")
    return type(c)(**fields), out


def _requirement_result(prob: Problem, cands: list, settings: dict, seed: int) -> Design:
    """The best candidate that meets every hard requirement, re-checked exactly.

    Candidates that miss a bound are repaired by scaling the controller's gain back
    (:func:`_restore`) when that meets every requirement.
    """
    from ..requirements import check_requirements

    tg = prob.targets
    checked = []
    cands = [x for c in cands for x in (c, getattr(c, "alternative", None)) if x is not None]
    # order k contains the lower-order init exactly (zero-output padding): a candidate too,
    # so a design chained from order k - 1 is never worse than it (the padded start that
    # IPOPT sees has small nonzero sections and can miss a tight bound)
    init_c = _init_candidate(prob, None)
    if init_c is not None:
        cands.append(init_c)
    low = _lower_candidate(prob)
    if low is not None:
        cands.append(low)
    for c in cands:
        if not (c.stable and c.certified):
            continue
        res = check_requirements(c.K, prob.plant, tg.objective, tg.constraints)
        checked.append((c, res))
    settings["requirements"] = {c.start: [r.summary() for r in res] for c, res in checked}
    # eligible: certified and every hard requirement met by its exact re-check (IPOPT's
    # status is kept in solver_status: a point that meets every requirement is a valid
    # design even when IPOPT stopped at its iteration limit)
    ok = [(c, res) for c, res in checked if all(r.met for r in res)]
    for c, res in sorted((x for x in checked if not all(r.met for r in x[1])),
                         key=lambda x: x[1][0].value, reverse=tg.spec.objective != "hinf")[:2]:
        fixed = _restore(prob, c, res)
        if fixed is not None:
            ok.append(fixed)
            settings["requirements"][fixed[0].start] = [r.summary() for r in fixed[1]]
    if ok:
        pick = ok[0]
        for c, res in ok[1:]:
            if tg.better(res[0].value, pick[1][0].value):
                pick = (c, res)
        if pick[0] is init_c:
            prob.note("no start improved on the given init controller, which meets every "
                      "requirement, so it is returned (padded to the order)")
            settings["starts"].append(init_c.summary())
        d = _design(prob, pick[0], settings, seed, pick[1])
        for note in d.warnings:
            warn(f"fixed-order synthesis (order {prob.order}): {note}")
        return d
    if not checked:
        _failure(prob, cands, None)

    # the closest miss: the smallest total shortfall relative to each bound
    def miss(item):
        return sum(r.shortfall / max(abs(r.bound or 1.0), 1e-12) for r in item[1])

    c, res = min(checked, key=miss)
    best = _design(prob, c, settings, seed, res)
    missed = [r for r in res if not r.met]
    what = "; ".join(f"{r.name} missed: {r.value:.6g} {r.unit} vs {r.sense} {r.bound:.6g} "
                     f"(short by {r.shortfall:.3g})".replace("  ", " ") for r in missed)
    if not missed:
        what = f"IPOPT did not converge ({c.status})"
    raise SynthesisError(f"fixed-order synthesis (order {prob.order}) could not meet the "
                         f"hard requirements: {what}; best point from the start "
                         f"'{c.start}' (in SynthesisError.best)", status=c.status, best=best)
