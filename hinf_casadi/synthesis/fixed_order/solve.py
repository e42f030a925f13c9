"""One start of the fixed-order search: IPOPT with adaptive refinement of the samples.

:class:`Problem` holds what every start of one call shares (scaled plant,
frequency data, options, counters, the notes of degraded fallbacks);
:class:`StartSolver` runs IPOPT from one :class:`PlanEntry` and returns a
:class:`Candidate`, certified by :func:`hinf_casadi.certify` on the original
plant.

The refinement loop of one start:

1. IPOPT solves the NLP on the current sample set (a solve that fails is
   retried from the same point with a stronger proximal pull,
   :data:`PROX_LADDER`);
2. the closed loop is evaluated on the dense grid; its polished local maxima
   above the NLP's level become new samples, replacing samples whose
   constraints are inactive;
3. when no peak is left, the point is certified and the certificate's peak is
   added if it still exceeds the level;
4. the start ends when the certificate agrees with the level, at the
   full-order lower bound, after ``max_refinements`` re-solves, or when the
   dense-grid peak stalls (:data:`STALL_ROUNDS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import control as ct
import numpy as np

from ...exceptions import ParameterError
from ...plant import GeneralizedPlant
from ...scaling import PlantScaling
from .freq import PlantFreq
from .goals import GoalSpec
from .nlp import FixedOrderNLP, NLPKey, get_nlp
from .params import SectionStructure, project_poles, realization, theta_scale
from .starts import FullOrder

if TYPE_CHECKING:
    from .search import FixedOrderOptions

__all__ = ["OK_STATUS", "NONSMOOTH_STATUS", "PROX_LADDER", "STALL_ROUNDS", "STALL_RTOL",
           "Problem", "PlanEntry", "Certificate", "Candidate", "StartSolver"]

#: IPOPT statuses accepted as a converged solve
OK_STATUS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: status prefix of a static gain polished by nonsmooth BFGS (search._polish) that is
#: eligible as the result: from a converged IPOPT point, or BFGS stopped at a stationary point
NONSMOOTH_STATUS = "Nonsmooth_BFGS_Polished"
#: weights of the proximal term rho |theta_h - theta_h,c|^2 (theta_h ~ 1), tried in turn
#: when IPOPT fails from a start (a larger weight regularizes the flat directions of
#: high-order controllers, a smaller one biases the optimum less); see nlp.py
PROX_LADDER = (1e-5, 1e-3, 1e-1)
#: a certified gamma this far (relative) below the full-order lower bound disproves it
BOUND_RTOL = 1e-4
#: refinement stops when the dense-grid peak has not decreased for this many re-solves
STALL_ROUNDS = 3
#: ... where "decreased" means by more than this relative amount
STALL_RTOL = 1e-4
#: the refinement check of a MIMO controller also samples around this many of the closed
#: loop's least damped poles, those with damping ratio below POLE_ZETA
POLE_SAMPLES = 8
POLE_ZETA = 0.05
#: seeded restarts of the spectral-abscissa minimization when a start cannot be stabilized
STAB_RESTARTS = 24
#: BFGS iterations of each restart
STAB_MAXITER = 300
#: seed of the restarts' generator (independent of the search's seed)
STAB_SEED = 20061
#: the initial level t sits this far (relative) above the start's own gamma^2, so the
#: start is strictly feasible for the sampled constraints
_T_MARGIN = 1e-6


# --------------------------------------------------------------------------- data


def _closed_loop_A(loop, Ak, Bk, Ck, Dk) -> np.ndarray:
    """Closed-loop A of the loop realization with u = K y (positive feedback)."""
    A, B2, C2, D22 = loop
    nu = B2.shape[1]
    E = np.linalg.inv(np.eye(nu) - Dk @ D22)
    A11 = A + B2 @ E @ Dk @ C2
    if Ak.shape[0] == 0:
        return A11
    return np.block([[A11, B2 @ E @ Ck],
                     [Bk @ (C2 + D22 @ E @ Dk @ C2), Ak + Bk @ D22 @ E @ Ck]])


class Certificate(NamedTuple):
    """:func:`hinf_casadi.certify` of one controller, with the controller itself.

    Attributes
    ----------
    K : control.StateSpace
        The controller in original units.
    gamma : float
        Certified closed-loop norm (``inf`` when unstable or ill-posed).
    omega : float
        Peak frequency, rad/s (original units; ``nan`` when there is none).
    omega_scaled : float
        The same peak in scaled rad/s (a candidate NLP sample).
    poles : numpy.ndarray
        Closed-loop poles, rad/s.
    stable, certified : bool
        As in :class:`~hinf_casadi.norms.LoopCertificate`.
    message : str
        The certificate's message (why it failed, if it did).
    """

    K: ct.StateSpace
    gamma: float
    omega: float
    omega_scaled: float
    poles: np.ndarray
    stable: bool
    certified: bool
    message: str

    @property
    def ok(self) -> bool:
        """Stable and certified."""
        return self.stable and self.certified

    @property
    def has_peak(self) -> bool:
        """The peak frequency is finite and positive (usable as a new sample)."""
        return math.isfinite(self.omega_scaled) and self.omega_scaled > 0

    @property
    def peak(self) -> tuple:
        """(omega_scaled, gamma): the certificate's peak as a refinement sample."""
        return (self.omega_scaled, self.gamma)


class PlanEntry(NamedTuple):
    """One start the search runs: section coordinates of an initial controller.

    ``start_gamma`` is the start's own dense-grid gamma, used to skip starts
    far worse than a converged design; ``None`` for a random restart (never
    skipped).
    """

    label: str
    st: SectionStructure
    theta: np.ndarray
    omegas: np.ndarray
    betas: np.ndarray
    start_gamma: float | None


@dataclass(frozen=True)
class Candidate:
    """The result of one start: the certified controller and how the search got there.

    Attributes
    ----------
    cert : Certificate
        The certificate of the final point; its fields ``K, gamma, omega,
        omega_scaled, poles, stable, certified`` read as the candidate's own
        attributes, ``cert_message`` is its ``message``.
    theta, omegas, betas, st
        Final section coordinates (scaled units) and their structure.
    gamma_nlp : float
        The NLP's sampled level sqrt(t) gamma_ref (``nan`` if IPOPT never ran).
    status : str
        IPOPT's return status of the last accepted solve (or of the failed
        one, or why IPOPT did not run).
    iterations, refinements, solves : int
        IPOPT iterations, refinements of the sample set, IPOPT runs.
    start : str
        Label of the start.
    start_gamma : float
        Dense-grid gamma of the start (after any pole projection).
    history : list of dict
        Per solve: IPOPT status, level t and iterations.
    """

    cert: Certificate
    theta: np.ndarray
    omegas: np.ndarray
    betas: np.ndarray
    st: SectionStructure
    gamma_nlp: float
    status: str
    iterations: int
    refinements: int
    solves: int
    start: str
    start_gamma: float
    history: list[dict] = field(default_factory=list)

    def __getattr__(self, name):
        # only reached when normal lookup fails: the certificate's fields
        if name in Certificate._fields:
            return getattr(self.cert, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def cert_message(self) -> str:
        """The certificate's message (why it failed, if it did)."""
        return self.cert.message

    @classmethod
    def from_certificate(cls, cert: Certificate, **run) -> Candidate:
        """The candidate of a certified point; ``run`` gives the remaining fields."""
        return cls(cert=cert, **run)

    @property
    def converged(self) -> bool:
        """Stable, certified and IPOPT converged (or an eligible BFGS polish of such a point)."""
        return self.stable and self.certified and (
            self.status in OK_STATUS or self.status.startswith(NONSMOOTH_STATUS))

    def summary(self) -> dict:
        """The start's entry of ``Design.settings["starts"]``."""
        return {"start": self.start, "start_gamma": self.start_gamma,
                "gamma_nlp": self.gamma_nlp, "gamma": self.gamma, "stable": self.stable,
                "certified": self.certified, "status": self.status,
                "iterations": self.iterations, "refinements": self.refinements}


@dataclass
class Problem:
    """Per-call data shared by every start, and the call's counters and notes.

    Attributes
    ----------
    plant, scaled : GeneralizedPlant
        The original plant and its scaled copy (the NLP works on the latter).
    scaling : PlantScaling
        The map between them.
    pf : PlantFreq
        Frequency data of the scaled plant.
    order : int
        Controller order k.
    opts : FixedOrderOptions
        Validated options.
    ipopt_items : tuple
        Merged IPOPT options (part of the solver cache key).
    gamma_ref : float
        Normalization of gamma in the NLP (t = gamma^2 / gamma_ref^2): the
        full-order estimate, or the best start's gamma when there is none.
    base, dense : numpy.ndarray
        Base NLP samples and the dense check grid (scaled rad/s).
    Gdense : tuple
        Plant response on ``dense``.
    inv_rho : float
        1 / rho (scaled s) of the pole bound, 0 without one.
    t0 : float
        ``time.perf_counter()`` at the call's start.
    fulls : FullOrder
        The full-order controllers whose truncations are the starts.
    gamma_lower_bound : float
        Full-order optimum's lower bound (0: none available).
    exit_level : float
        A certified gamma at or below it ends the search (0: no early exit).
    iterations, solves : int
        IPOPT iterations and runs of all starts so far.
    nonsmooth_iterations : int
        BFGS iterations of the static-gain polish (:mod:`.nonsmooth`).
    notes : list of str
        Fallbacks that may have degraded the result (become ``Design.warnings``).
    goal_spec : GoalSpec
        The NLP's requirement blocks (default: H-infinity only).
    targets : Targets or None
        The requirement targets (:mod:`.targets`) of a requirement-based call.
    init_start : Start or None
        The user's ``init`` controller (padded to the order) in section
        coordinates: the result is never worse than it.
    init_exact, lower_exact : control.StateSpace or None
        The init, and the order-(k-1) design of the chain (``chain`` option), padded
        exactly (zero-output states: the same transfer function), original units.
    lower_design : Design or None
        The order-(k-1) design of the chain.
    """

    plant: GeneralizedPlant
    scaled: GeneralizedPlant
    scaling: PlantScaling
    pf: PlantFreq
    order: int
    opts: FixedOrderOptions
    ipopt_items: tuple
    gamma_ref: float
    base: np.ndarray
    dense: np.ndarray
    Gdense: tuple
    inv_rho: float
    t0: float
    fulls: FullOrder
    gamma_lower_bound: float
    exit_level: float
    iterations: int = 0
    solves: int = 0
    notes: list[str] = field(default_factory=list)
    goal_spec: GoalSpec = GoalSpec()
    targets: object = None
    init_start: object = None
    init_exact: object = None
    lower_exact: object = None
    lower_design: object = None
    stab_calls: int = 0
    stab_exhausted: bool = False
    nonsmooth_iterations: int = 0

    def note(self, message: str) -> None:
        """Record a fallback that may have degraded the result (once per message)."""
        if message not in self.notes:
            self.notes.append(message)

    def check_bound(self, gamma: float) -> bool:
        """False when the certified ``gamma`` disproves the full-order lower bound.

        The bound (Riccati bisection on the scaled plant) can fail numerically
        (COMPleib EB4 gave 400.7, against the LMI's 1.85 and a static gain's
        2.06, until the test's axis tolerance followed the plant's damping); a
        certified gamma more than BOUND_RTOL below it drops it (no early exit
        from then on, ``gamma_lower_bound`` 0) with a note.
        """
        lb = self.gamma_lower_bound
        if not (lb > 0 and gamma < lb * (1 - BOUND_RTOL)):
            return True
        self.note(f"the full-order lower bound {lb:.6g} from the Riccati bisection is wrong "
                  f"(a certified controller reaches gamma = {gamma:.6g}): the test failed "
                  "numerically on this plant, so it was dropped (no early exit)")
        self.gamma_lower_bound = self.exit_level = 0.0
        return False

    # ----------------------------------------------------------------- evaluation
    def sigma_dense(self, st, theta, omegas, betas) -> float:
        """The controller's gamma on the dense grid, at w = inf and (if sampled) at w = 0."""
        s = self.pf.sigma(st, theta, omegas, betas, self.dense, self.Gdense)
        out = max(float(s.max()), self.pf.sigma_inf(st, theta))
        if self.base[0] == 0.0:
            out = max(out, float(self.pf.sigma(st, theta, omegas, betas, np.array([0.0]))[0]))
        return out

    def start_quality(self, st, theta, omegas, betas) -> tuple:
        """(stable, dense-grid gamma) of a start."""
        Ak, Bk, Ck, Dk = realization(st, theta, omegas, betas)
        try:
            Acl = _closed_loop_A(self.pf.loop, Ak, Bk, Ck, Dk)
            stable = bool(np.linalg.eigvals(Acl).real.max() < 0) if Acl.size else True
        except np.linalg.LinAlgError:
            return False, math.inf
        return stable, self.sigma_dense(st, theta, omegas, betas)

    def check_grid(self, st, theta, omegas, betas) -> tuple:
        """(grid, response) of the refinement check: the dense grid, plus (MIMO controllers)
        local grids at the closed loop's least damped poles.

        A lightly damped closed-loop pole makes a peak narrower than the dense grid's
        spacing (0.6 %): COMPleib DLR2's NLP converged at a sampled level of 985 whose
        certificate was 2.6e8. Sampling |p| (1 + zeta x) for x in [-3, 3] catches it.
        """
        if st.ncon * st.nmeas == 1:
            return self.dense, self.Gdense
        Ak, Bk, Ck, Dk = realization(st, theta, omegas, betas)
        try:
            lam = np.linalg.eigvals(_closed_loop_A(self.pf.loop, Ak, Bk, Ck, Dk))
        except np.linalg.LinAlgError:
            return self.dense, self.Gdense
        lam = lam[(lam.imag > 0) & (np.abs(lam) > 0)]
        if lam.size == 0:
            return self.dense, self.Gdense
        zeta = -lam.real / np.abs(lam)
        keep = np.argsort(zeta)[:POLE_SAMPLES]
        keep = keep[zeta[keep] < POLE_ZETA]
        if keep.size == 0:
            return self.dense, self.Gdense
        x = np.linspace(-3.0, 3.0, 13)
        extra = np.concatenate([np.abs(lam[i]) * (1.0 + max(zeta[i], 1e-9) * x)
                                for i in keep])
        extra = extra[extra > 0]
        grid = np.concatenate([self.dense, extra])
        order = np.argsort(grid, kind="stable")
        Gx = self.pf.response(extra)
        G = tuple(np.concatenate([a, b])[order] for a, b in zip(self.Gdense, Gx, strict=True))
        return grid[order], G

    def initial_refinement_slots(self, st, theta, omegas, betas) -> list:
        """Frequencies of the ``nrefine`` refinement samples of a start.

        The start's own dense-grid peaks first; the remaining slots get
        midpoints of the base grid (doubling its resolution where they fall).
        """
        nref = self.opts.nrefine
        peaks = self.pf.local_maxima(st, theta, omegas, betas, self.dense, self.Gdense,
                                     top=nref)
        freqs = [w for w, _ in peaks]
        lb = np.log(self.base[1:])
        mids = np.exp(0.5 * (lb[:-1] + lb[1:]))
        if len(freqs) < nref:
            pick = np.linspace(0, mids.size - 1, nref - len(freqs)).round().astype(int)
            freqs += [float(mids[i]) for i in pick]
        return freqs[:nref]

    def nlp_params(self, nlp: FixedOrderNLP, scale, omegas, betas, freqs, center,
                   prox, goal=None) -> np.ndarray:
        """The NLP's parameter vector for one solve (plant data, samples, proximal term)."""
        A, B1, B2, C1, C2, D11, D12, D21, D22 = self.pf.blocks
        g = self.gamma_ref
        G = self.pf.response(freqs)
        slots = [(float(w), G[0][i] / g, G[1][i] / g, G[2][i], G[3][i])
                 for i, w in enumerate(freqs)]
        inv_rho = np.asarray(omegas) * self.inv_rho
        return nlp.pack_params(scale, omegas, betas, inv_rho, self.pf.loop, D11 / g, D12 / g,
                               D21, slots, center, prox, goal)

    # ----------------------------------------------------------------- certificate
    def controller(self, st, theta, omegas, betas) -> ct.StateSpace:
        """The section coordinates as a controller in original units, with signal names."""
        Ak, Bk, Ck, Dk = realization(st, theta, omegas, betas)
        sys = self.plant.system
        names_in = [sys.output_labels[-self.plant.nmeas + i] for i in range(self.plant.nmeas)]
        names_out = [sys.input_labels[-self.plant.ncon + i] for i in range(self.plant.ncon)]
        Ks = ct.ss(Ak, Bk, Ck, Dk, inputs=names_in, outputs=names_out, name="K")
        return self.scaling.controller_to_original(Ks)

    def certify(self, st, theta, omegas, betas) -> Certificate:
        """:func:`hinf_casadi.certify` of the true closed loop (original plant)."""
        return self.certify_controller(self.controller(st, theta, omegas, betas))

    def certify_controller(self, K: ct.StateSpace) -> Certificate:
        """:func:`hinf_casadi.certify` of the loop closed by K (original units, named)."""
        from ...norms import certify

        try:
            c = certify(self.plant, K, self.opts.rtol)
        except ParameterError as exc:  # an ill-posed loop: not a candidate
            return Certificate(K, math.inf, math.nan, math.nan, np.array([]), False, False,
                               str(exc))
        w = c.omega_peak
        w_scaled = w / self.scaling.time_scale if math.isfinite(w) else w
        return Certificate(K, c.gamma, w, w_scaled, c.poles, c.stable, c.certified, c.message)


# --------------------------------------------------------------------------- one start


def _minimize_abscissa(nlp: FixedOrderNLP, theta_h, p, wmin: float, maxiter: int = 200):
    """Minimize the closed-loop spectral abscissa from an unstable start (BFGS).

    Stops as soon as every pole has Re p <= -0.01 wmin (scaled units): the
    NLP only needs a strictly stable start. Returns (theta_h, alpha) of the
    best point seen.
    """
    from scipy.optimize import minimize

    target = -0.01 * wmin

    class _Done(Exception):
        pass

    best = [theta_h, nlp.spectral(theta_h, p)[0]]

    def fun(th):
        a, g = nlp.spectral(th, p)
        if a < best[1]:
            best[0], best[1] = th.copy(), a
        if a <= target:
            raise _Done
        return a, g

    try:
        with np.errstate(over="ignore", invalid="ignore"):   # BFGS line search far out
            minimize(fun, theta_h, jac=True, method="BFGS", options={"maxiter": maxiter})
    except _Done:
        pass
    return best[0], best[1]


class _Round(NamedTuple):
    """The round with the lowest dense-grid peak so far (the start's own included)."""

    gamma: float       # its dense-grid peak
    theta: np.ndarray
    t: float
    solve: int         # the last solve that lowered the peak by more than STALL_RTOL


class _Check(NamedTuple):
    """What the check after an accepted solve asks the next refinement to do."""

    new: list          # [(omega, sigma)] peaks above the level, best first
    jumped: bool       # the true peak jumped far above the best round's


class StartSolver:
    """IPOPT from one start with adaptive refinement of the samples.

    ``StartSolver(prob, entry).run()`` returns the start's :class:`Candidate`.
    Each re-solve starts at the previous solution, warm-started from its
    multipliers (zero for the replaced samples) when ``warm_start`` is set.

    Parameters
    ----------
    prob : Problem
        The call's shared data; its ``iterations``, ``solves`` and ``notes``
        are updated.
    entry : PlanEntry
        The start.
    """

    def __init__(self, prob: Problem, entry: PlanEntry):
        self.prob = prob
        self.label = entry.label
        self.st, self.omegas, self.betas = entry.st, entry.omegas, entry.betas
        opts = prob.opts
        self.nslots = prob.base.size + opts.nrefine
        n22 = prob.pf.loop[0].shape[0]
        dims = prob.pf.dims
        self.nlp = get_nlp(NLPKey(self.st, n22, dims[1], dims[3], self.nslots,
                                  prob.ipopt_items, prob.goal_spec))
        theta0 = entry.theta
        if prob.inv_rho > 0:
            theta0 = project_poles(self.st, theta0, np.asarray(self.omegas) * prob.inv_rho)
        self.freqs = list(prob.base) + prob.initial_refinement_slots(self.st, theta0,
                                                                     self.omegas, self.betas)
        self.scale = theta_scale(self.st, theta0)
        self.start_gamma = self._sigma(theta0)
        self.theta = np.array(theta0, dtype=float)
        self.t = self._level(self.start_gamma) if math.isfinite(self.start_gamma) else 4.0
        self.status = "not run"
        self.accepted = False         # some IPOPT solve converged
        self.rung = 0                 # position on PROX_LADDER (never moves back)
        self.iterations = self.nsolve = self.nref = 0
        self.history: list[dict] = []
        self.cert: Certificate | None = None   # certificate of the current theta, if computed
        self.warm: tuple | None = None         # (lam_x, lam_g) for a warm-started re-solve
        self.best: _Round | None = None

    # ----------------------------------------------------------------- small helpers
    def _sigma(self, theta) -> float:
        return self.prob.sigma_dense(self.st, theta, self.omegas, self.betas)

    def _level(self, gamma: float) -> float:
        """The level t of a gamma, just above it (a strictly feasible start)."""
        return (gamma / self.prob.gamma_ref) ** 2 * (1 + _T_MARGIN)

    @property
    def gamma_nlp(self) -> float:
        """The NLP's sampled level sqrt(t) gamma_ref at the current t."""
        return math.sqrt(max(self.t, 0.0)) * self.prob.gamma_ref

    def _params(self, prox: float) -> np.ndarray:
        return self.prob.nlp_params(self.nlp, self.scale, self.omegas, self.betas, self.freqs,
                                    self.theta / self.scale, prox)

    def _certify(self) -> Certificate:
        """Certify the current point (kept until theta changes)."""
        self.cert = self.prob.certify(self.st, self.theta, self.omegas, self.betas)
        return self.cert

    # ----------------------------------------------------------------- the run
    def run(self) -> Candidate:
        """Stabilize if needed, solve and refine until done; the certified candidate."""
        if not self._stabilize():
            return self._unstabilizable()
        t = self.t
        g = math.sqrt(t / (1 + _T_MARGIN)) * self.prob.gamma_ref if math.isfinite(t) \
            else math.inf
        self.best = _Round(g, self.theta.copy(), t, 0)
        return self._finish()

    def _finish(self) -> Candidate:
        """Iterate until done; the certified candidate."""
        while self._iterate():
            pass
        cert = self.cert if self.cert is not None else self._certify()
        self.prob.iterations += self.iterations
        return self._result(cert, self.gamma_nlp, self.status)

    def _stabilize(self) -> bool:
        """Make the start strictly stable (BFGS on the spectral abscissa) if it is not.

        Returns False when that fails (the NLP needs a stable start: its
        stability constraint is undefined elsewhere).
        """
        p0 = self._params(PROX_LADDER[0])
        alpha, _ = self.nlp.spectral(self.theta / self.scale, p0)
        if alpha < 0:
            return True
        theta_h, alpha = _minimize_abscissa(self.nlp, self.theta / self.scale, p0,
                                            self.prob.pf.wmin)
        if alpha >= 0 and not self.prob.stab_exhausted:
            theta_h, alpha = self._stabilize_restarts(p0, theta_h, alpha)
        self.theta = theta_h * self.scale
        if alpha >= 0:
            return False
        self.t = self._level(self._sigma(self.theta))
        return True

    def _stabilize_restarts(self, p0, theta_h, alpha) -> tuple:
        """Seeded restarts of the spectral-abscissa minimization (as HIFOO's BFGS phase).

        From the zero controller (denominators kept) and from STAB_RESTARTS random points
        of log-uniform size 10^U(-2, 2) around it and around the failed start (theta_h
        ~ 1 in scaled units). The search's generator is not used (the result stays
        deterministic for a seed whether or not this runs). When every restart fails,
        later starts of the same call skip them (``Problem.stab_exhausted``).
        """
        nlp, wmin = self.nlp, self.prob.pf.wmin
        rng = np.random.default_rng(STAB_SEED + self.prob.stab_calls)
        self.prob.stab_calls += 1
        st = self.st
        base = np.zeros_like(theta_h)
        i = 0
        for s_ in st.sizes:      # keep each section's (scaled) denominator
            base[i:i + s_] = (self.theta / self.scale)[i:i + s_]
            i += st.section_len(s_)
        best = (theta_h, alpha)
        for r in range(STAB_RESTARTS + 1):
            if r == 0:
                th0 = base
            else:
                size = 10.0 ** rng.uniform(-2.0, 2.0)
                centre = base if r % 2 else best[0]
                th0 = centre + size * rng.standard_normal(theta_h.size)
            th, a = _minimize_abscissa(nlp, th0, p0, wmin, maxiter=STAB_MAXITER)
            if a < best[1]:
                best = (th, a)
            if best[1] < 0:
                return best
        self.prob.stab_exhausted = True
        return best

    def _unstabilizable(self) -> Candidate:
        """The candidate of a start that could not be stabilized (IPOPT not run)."""
        self.prob.note(f"the start '{self.label}' could not be stabilized (its closed-loop "
                       "spectral abscissa stayed >= 0), so IPOPT was not run from it")
        return self._result(self._certify(), math.nan,
                            "stabilization failed (spectral abscissa >= 0)")

    def _iterate(self) -> bool:
        """One IPOPT solve and its check; False when the start is finished."""
        x, lam_x, lam_g, status = self._solve()
        if status not in OK_STATUS:
            return self._after_failure(x, status)
        self.status, self.accepted = status, True
        self.theta = x[:self.nlp.ntheta] * self.scale
        self.t = float(x[-1])
        check = self._check()
        if check is None or self.nref >= self.prob.opts.max_refinements:
            return False
        self._refine(check, lam_x, lam_g)
        return True

    def _solve(self) -> tuple:
        """Run IPOPT from the current point; (x, lam_x, lam_g, return status)."""
        x0 = np.concatenate([self.theta / self.scale, [self.t]])
        return self._ipopt(x0, PROX_LADDER[self.rung])

    def _ipopt(self, x0: np.ndarray, prox: float) -> tuple:
        """One IPOPT solve from x0 with proximal weight prox (warm-started when set up)."""
        p = self._params(prox)
        warm, self.warm = self.warm, None
        if warm is not None and self.prob.opts.warm_start:
            x, lam_x, lam_g, _f, stats = self.nlp.solve(x0, p, warm[0], warm[1])
        else:
            x, lam_x, lam_g, _f, stats = self.nlp.solve(x0, p)
        n_it = int(stats.get("iter_count", 0))
        self.nsolve += 1
        self.prob.solves += 1
        self.iterations += n_it
        status = str(stats.get("return_status", "unknown"))
        self.history.append({"status": status, "t": float(x[-1]), "iterations": n_it})
        return x, lam_x, lam_g, status

    def _after_failure(self, x, status: str) -> bool:
        """After a failed solve: retry with a stronger pull (True), or settle (False)."""
        if self.rung + 1 < len(getattr(self, "prox_ladder", PROX_LADDER)):
            self.rung += 1          # retry from the same point with a stronger pull
            return True
        if not self.accepted:
            # nothing better: report IPOPT's point and status (not eligible as a result)
            self.status = status
            self.theta = x[:self.nlp.ntheta] * self.scale
            self.t = float(x[-1])
        elif self.best.solve > 0:
            self.theta, self.t = self.best.theta, self.best.t   # the best accepted round
        return False

    def _check(self) -> _Check | None:
        """Compare the accepted point's true peaks with the level; ``None``: the start is done.

        Adds dense-grid peaks above the level; when there are none, certifies
        and adds the certificate's peak if it is still above the level.
        """
        prob, opts = self.prob, self.prob.opts
        g_nlp = self.gamma_nlp
        tol = g_nlp * (1 + opts.refine_rtol)
        grid, Ggrid = prob.check_grid(self.st, self.theta, self.omegas, self.betas)
        peaks = prob.pf.local_maxima(self.st, self.theta, self.omegas, self.betas, grid,
                                     Ggrid, top=max(4, opts.nrefine // 2))
        new = [(w, sv) for w, sv in peaks if sv > tol]
        top = peaks[0][1] if peaks else g_nlp
        jumped = top > 2.0 * self.best.gamma
        if self._stalled(top, jumped):
            # the dense-grid peak has not decreased for STALL_ROUNDS re-solves: the samples
            # chase a moving sharp peak (typical of static gains); keep the best round
            self.theta, self.t = self.best.theta, self.best.t
            self.cert = None
            return None
        if prob.exit_level > 0 and peaks and peaks[0][1] <= prob.exit_level:
            # the dense-grid peak is at the full-order lower bound: certify, and stop
            # if the certificate agrees (no refinement can lower gamma meaningfully)
            cert = self._certify()
            if cert.ok and cert.gamma <= prob.exit_level and prob.check_bound(cert.gamma):
                return None
            if cert.ok and cert.has_peak:
                new = new or [cert.peak]
        if not new:
            cert = self._certify()
            if not (cert.ok and cert.gamma > tol and cert.has_peak):
                return None     # certified at the level (or not certifiable): done
            new = [cert.peak]
        return _Check(new, jumped)

    def _stalled(self, top: float, jumped: bool) -> bool:
        """Record the round's dense-grid peak ``top``; True when the peak has stalled."""
        b = self.best
        if top < b.gamma * (1 - STALL_RTOL):
            self.best = _Round(top, self.theta.copy(), self.t, self.nsolve)
        elif top < b.gamma:
            self.best = b._replace(gamma=top, theta=self.theta.copy(), t=self.t)
        elif self.nsolve - b.solve >= STALL_ROUNDS and not jumped:
            return True
        return False

    def _refine(self, check: _Check, lam_x, lam_g) -> None:
        """Put the new peaks into the sample set and prepare the re-solve."""
        gref = self.prob.gamma_ref
        self.nref += 1
        self.cert = None
        lam_g_next = self._replace_samples(check.new, lam_g)
        self.t = max(self.t, (max(sv for _, sv in check.new) / gref) ** 2) * (1 + 1e-9)
        self.warm = (lam_x, lam_g_next)
        if check.jumped:
            # the solve went to a point whose true peak (between the samples) is far above
            # the best one seen: re-solve with the new samples from the best point instead
            self.warm = None
            b = self.best
            self.theta, self.t = b.theta.copy(), max(b.t, (b.gamma / gref) ** 2)

    def _replace_samples(self, new: list, lam_g) -> np.ndarray:
        """Overwrite refinement slots with the frequencies of ``new``; the next lam_g.

        Only slots whose constraints are inactive are overwritten (dropping an
        active sample lets the level fall and the refinement cycle), but at
        least the top peak always gets a slot; a new sample starts with no
        multiplier.
        """
        nbase = self.prob.base.size
        samp, nper = self.nlp.slices["samples"], self.nlp.nper
        # multiplier mass of each sample's constraints
        lam_s = np.abs(lam_g[samp]).reshape(self.nslots, nper).sum(axis=1)
        order = sorted(range(self.prob.opts.nrefine), key=lambda i: lam_s[nbase + i])
        lam_ref = max(float(lam_s.max()), 1e-300)
        nfree = sum(1 for i in order if lam_s[nbase + i] <= 1e-6 * lam_ref)
        lam_g_next = lam_g.copy()
        for (w, _sv), i in zip(new[:max(1, nfree)], order, strict=False):
            self.freqs[nbase + i] = float(w)
            j0 = samp.start + (nbase + i) * nper
            lam_g_next[j0:j0 + nper] = 0.0
        return lam_g_next

    def _result(self, cert: Certificate, gamma_nlp: float, status: str) -> Candidate:
        return Candidate.from_certificate(
            cert, theta=self.theta, omegas=np.asarray(self.omegas),
            betas=np.asarray(self.betas), st=self.st, gamma_nlp=gamma_nlp, status=status,
            iterations=self.iterations, refinements=self.nref, solves=self.nsolve,
            start=self.label, start_gamma=self.start_gamma, history=self.history)
