"""The fixed-order H-infinity NLP: CasADi expressions only, compiled, solved by IPOPT.

Decision variables: the scaled controller coordinates theta_h (:mod:`.params`;
theta = scale * theta_h), the angles phi of the robust-stability rows and the
level tau (t = gamma^2 / gamma_ref^2 for a gamma objective). Problem::

    minimize    tau + rho |theta_h - theta_h,c|^2 + guard(theta_h)   (rho: 1e-5 ... 1)
    subject to  performance rows at every sample w_i and at w = inf
                Jury inequalities of every section (optional pole bound)
                requirement rows (:mod:`.goals`)

Every function IPOPT evaluates is a CasADi expression; :mod:`.compiled` turns the
whole NLP (objective, constraints, Jacobian, Hessian of the Lagrangian) into C
code compiled once per problem structure, so no Python runs inside IPOPT's
iterations.

**Performance rows.** T^ = T / gamma_ref with T = G11 + G12 K (I - G22 K)^-1 G21
from the plant's precomputed frequency response. For min(m1, p1) <= MINORS_MAX_M
the condition t I - T^H T >= 0 is written through *all* principal minors of the
small Hermitian matrix (exact and smooth; leading minors alone admit spurious
points). Larger channels use *sampled directions*: t - |T^(j w_i) v_i|^2 >= 0
for a unit vector v_i (the leading right singular vector of T at the current
point, or of T' when p1 < m1). |T v|^2 <= sigma_max(T)^2 with equality at the
leading vector, so the sampled level is a lower bound of the true one, as for
the frequencies, and the refinement re-aims the directions at the current point.
A row costs one solve of size nmeas and a product with G12, never an SVD, and its
exact second derivatives are cheap (the plant's response is precomputed; only
K(j w) depends on theta).

**Stability: an exact test in the normalized coordinates, as the domain of the
objective.** With A_cl(theta) = A_bar + B_bar M(theta) C_bar (the loop realization
closed by K; M is small, (ncon + k) x (nmeas + k)) and the closed loop A_0 of the
solve's start, each solve works in coordinates z = T x in which T A_0 T^-1 has a
negative definite symmetric part: every real modal block of A_0 is normalized by
its own Lyapunov solution (P~ = I certifies A_0), which is well conditioned
whatever the spread of the poles (the paper's loops reach 7e-5 ... 800 rad/s
scaled, where one Lyapunov solve with Q = I has a condition number of 1e16). The
guard evaluates the Cayley transform A_d = (s I - A~)^-1 (s I + A~) of
A~(theta) = T A_cl T^-1 and squares it until a power has Frobenius norm below 1/2
(then the spectral radius of A_d is < 1: A~ is stable) or GUARD_SQUARINGS powers
are spent (unstable, or within ~1e-15 of the boundary). The squarings are
short-circuit conditionals in the generated code: at the start A_d is a
contraction, so nearby a few squarings decide. The guard adds 0 to the objective
on the stable set and NaN outside it, with no derivative: IPOPT treats the NaN as
an evaluation error and cuts the step back, so from a stable start no iterate is
unstable, and the guard never perturbs the optimality conditions. (A
frequency-sampled problem alone has unstable minimizers: the sampled response of
an unstable loop can be smaller; ``tests`` show one.) A demanded damping ratio zeta
(requirement designs) runs the same test on the real form of e^(j asin zeta) A~,
whose stability is exactly Re p <= -zeta |p| for every pole p. Two formulations
were tried and dropped: the bounded-real lemma with factored Lyapunov and slack
matrices (Jacobians 1e3 times the performance rows on the paper's plant, hundreds
of iterations), and a Lyapunov certificate P~ as a variable tied to theta by the
Lyapunov equality (P~ = I at the start): one full IPOPT step on the paper's plant
left the equality violated by 130, because P~ changes like 1 / sigma with the slow
modes' decay rates sigma, and IPOPT stalled restoring it. The exact eigenvalues
are re-checked after every solve, and every gamma is certified independently
(:func:`hinf_casadi.certify`).

All plant data are NLP parameters, so one compiled solver serves every restart,
every refinement of the sample set and every plant of the same dimensions
(module-level cache, and the disk cache of :mod:`.compiled`).
"""

from __future__ import annotations

import hashlib
import itertools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sl

from ..._lru import LRUCache
from .compiled import compiled_nlpsol
from .goals import (
    ACT_FIELDS,
    EPS_K,
    RS_SLOT,
    WELL_POSED,
    GoalSpec,
    controller_stability_rows,
    damping_row,
    feedthrough_row,
    limit_rows,
    passivity_rows,
    robust_rows,
    sampled_goal_functions,
)
from .params import (
    SectionStructure,
    freq_response,
    freq_response_grid,
    pole_constraints,
    realization,
)

__all__ = ["NLPKey", "FixedOrderNLP", "get_nlp", "validate_ipopt_options", "IPOPT_DEFAULTS",
           "EPS_REL", "MINORS_MAX_M", "SIGMA_IPOPT", "uses_sigma_rows", "GUARD_SQUARINGS",
           "N_INF_DIRS", "psd_minors", "top_direction"]

#: IPOPT options used unless overridden (``ipopt`` option of fixed_order_synthesis).
IPOPT_DEFAULTS = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-9,
    "acceptable_tol": 1e-6,
    "acceptable_iter": 4,
    "acceptable_obj_change_tol": 1e-10,
    "max_iter": 80,   # a converging solve needs 20-60; a failing one moves up PROX_LADDER
    "mu_strategy": "adaptive",   # 2-4x fewer iterations than "monotone" here
    "mu_init": 1e-3,
    "nlp_scaling_method": "gradient-based",
    "bound_relax_factor": 0.0,
}
#: options (on top of the user's) of the warm-started re-solves after a refinement
WARM_OPTIONS = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-6,
    "ipopt.warm_start_bound_push": 1e-8,
    "ipopt.warm_start_mult_bound_push": 1e-8,
    "ipopt.warm_start_slack_bound_push": 1e-8,
}
#: the performance rows of min(m1, p1) <= MINORS_MAX_M are principal minors; larger
#: channels use sampled directions
MINORS_MAX_M = 2
#: IPOPT defaults (under the user's options) when the direction rows are used
SIGMA_IPOPT: dict = {}
#: relative damping demanded of every closed-loop pole by the stabilization of a start
#: (the spectral abscissa Re p + EPS_REL |p| is minimized below 0)
EPS_REL = 1e-7
#: squarings of the stability guard's Cayley transform before a point counts as unstable
#: (2^60 powers: a spectral radius below 1 - 1e-15 is decided)
GUARD_SQUARINGS = 60
#: direction rows at w = inf (the leading right singular vectors of T(inf) at the
#: current point): used when the channel is larger than MINORS_MAX_M
N_INF_DIRS = 2
_CACHE = LRUCache(24)
_VALIDATED: set = set()


@dataclass(frozen=True)
class NLPKey:
    """Everything that fixes the NLP's structure (the solver cache key)."""

    st: SectionStructure
    n22: int
    m1: int
    p1: int
    nslots: int
    ipopt: tuple
    goals: GoalSpec = GoalSpec()

    def structure(self) -> str:
        """The key without the IPOPT options (what the compiled code depends on)."""
        return repr((self.st, self.n22, self.m1, self.p1, self.nslots, self.goals))


# --------------------------------------------------------------------------- small SX algebra


def _cdet(re, im, idx):
    """Determinant (re, im) of the complex principal submatrix on ``idx`` (cofactors)."""
    return _cdet_rc(re, im, list(idx), list(idx))


def _cdet_rc(re, im, rows, cols):
    if len(rows) == 1:
        return re[rows[0], cols[0]], im[rows[0], cols[0]]
    r0 = rows[0]
    acc_r, acc_i = 0, 0
    for c, jc in enumerate(cols):
        mr, mi = _cdet_rc(re, im, rows[1:], [j for j in cols if j != jc])
        ar, ai = re[r0, jc], im[r0, jc]
        sgn = 1 if c % 2 == 0 else -1
        acc_r = acc_r + sgn * (ar * mr - ai * mi)
        acc_i = acc_i + sgn * (ar * mi + ai * mr)
    return acc_r, acc_i


def psd_minors(re, im, m):
    """All principal minors of the m x m Hermitian matrix (re + j im) (real parts)."""
    out = []
    for size in range(1, m + 1):
        for idx in itertools.combinations(range(m), size):
            out.append(_cdet(re, im, list(idx))[0])
    return out


def _cmul(a, b):
    return a[0] @ b[0] - a[1] @ b[1], a[0] @ b[1] + a[1] @ b[0]


def _csolve(M, R):
    """Solve M X = R for complex (re, im) SX matrices (small M)."""
    Mr, Mi = M
    n = Mr.shape[0]
    if n == 1:
        den = Mr * Mr + Mi * Mi
        return ((R[0] * Mr + R[1] * Mi) / den, (R[1] * Mr - R[0] * Mi) / den)
    big = ca.vertcat(ca.horzcat(Mr, -Mi), ca.horzcat(Mi, Mr))
    X = ca.solve(big, ca.vertcat(R[0], R[1]))
    return X[:n, :], X[n:, :]


def _diff_opts(n_in: int, n_diff: int) -> dict:
    """Function options: only the first ``n_diff`` inputs are differentiable.

    The other inputs are NLP parameters; without this, CasADi's derivative code also
    carries the adjoints of every parameter (the slots' plant data), which tripled
    the generated code and its compile time.
    """
    return {"is_diff_in": [i < n_diff for i in range(n_in)]}


def _inv_real(M):
    if M.shape[0] == 1:
        return 1.0 / M
    return ca.inv(M)


def _sym_from_vec(v, n, skew=False):
    """The symmetric (or skew-symmetric) n x n SX matrix of the upper-triangle vector v."""
    P = ca.SX(n, n)
    k = 0
    for i in range(n):
        for j in range(i + (1 if skew else 0), n):
            P[i, j] = v[k]
            P[j, i] = -v[k] if skew else v[k]
            k += 1
    return P


def _upper(M, strict=False):
    """The upper-triangle entries of a square SX matrix as a column (row by row)."""
    n = M.shape[0]
    return ca.vertcat(*[M[i, j] for i in range(n) for j in range(i + (1 if strict else 0), n)])


def _np_upper(M, strict=False):
    n = M.shape[0]
    return np.array([M[i, j] for i in range(n) for j in range(i + (1 if strict else 0), n)])


def _cholesky_ok(P):
    """SX condition: every pivot of the Cholesky factorization of symmetric P is > 0.

    The factor's entries use max(pivot, tiny) so the expression stays finite; the
    returned condition carries the definiteness.
    """
    n = P.shape[0]
    L = [[None] * n for _ in range(n)]
    ok = 1
    for j in range(n):
        d = P[j, j]
        for k in range(j):
            d = d - L[j][k] * L[j][k]
        ok = ca.logic_and(ok, d > 0)
        ljj = ca.sqrt(ca.fmax(d, 1e-300))
        L[j][j] = ljj
        for i in range(j + 1, n):
            s = P[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s / ljj
    return ok


def top_direction(T: np.ndarray, transposed: bool, count: int = 1) -> np.ndarray:
    """Leading right singular vectors of T (of T' when ``transposed``): (count, q) array."""
    To = T.T if transposed else T
    if not np.all(np.isfinite(To)):
        q = To.shape[1]
        return np.eye(q)[:count].astype(complex)
    _u, _s, vh = np.linalg.svd(To)
    return vh[:count].conj()


# --------------------------------------------------------------------------- the NLP


class FixedOrderNLP:
    """IPOPT solvers (compiled) for one :class:`NLPKey` (see the module docstring).

    The per-sample constraint is one SX function mapped over the samples, so the
    generated code and the build time do not grow with the number of samples.
    """

    def __init__(self, key: NLPKey):
        self.key = key
        st = key.st
        k, ny, nu = st.order, st.nmeas, st.ncon
        n22, m1, p1 = key.n22, key.m1, key.p1
        ns = st.nsec
        N = n22 + k
        self.N = N
        self.m = min(m1, p1)
        self.transposed = p1 < m1
        self.perf = "minors" if self.m <= MINORS_MAX_M else "directions"
        self.use_ttH = self.transposed
        SX = ca.SX
        nt = st.ntheta
        self.ntheta = nt
        goals = key.goals
        self.goals = goals
        # ---------------------------------------------------------------- SX pieces
        th = SX.sym("theta_h", nt)          # theta = scale .* theta_h (variable scaling)
        ts = SX.sym("t")
        pS = SX.sym("theta_scale", nt)
        pw = SX.sym("omega_sec", ns)
        pb = SX.sym("beta_sec", ns)
        theta = pS * th
        wl = [pw[j] for j in range(ns)]
        bl = [pb[j] for j in range(ns)]
        f_slot, self.nsp, self.nper = self._slot_function(st, th, ts, pS, pw, pb, theta, wl,
                                                          bl, m1, p1)
        pD22 = SX.sym("D22", ny, nu)
        pD11 = SX.sym("D11n", p1, m1)
        pD12 = SX.sym("D12n", p1, nu)
        pD21 = SX.sym("D21", ny, m1)
        Ak, Bk, Ck, Dk = realization(st, theta, wl, bl, zeros=SX.zeros)
        f_inf, self.ninf_par = self._inf_function(th, ts, pS, pw, pb, Dk, pD11, pD12, pD21,
                                                  pD22)
        # closed-loop structure A_cl = A_bar + B_bar M C_bar and the stability block
        E = _inv_real(SX.eye(nu) - Dk @ pD22)
        if k:
            Mcl = ca.vertcat(ca.horzcat(E @ Dk, E @ Ck),
                             ca.horzcat(Bk @ (SX.eye(ny) + pD22 @ E @ Dk),
                                        Ak + Bk @ pD22 @ E @ Ck))
        else:
            Mcl = E @ Dk
        self.r1, self.r2 = nu + k, ny + k
        self._fM = ca.Function("M_cl", [th, pS, pw, pb, pD22],
                               [ca.vec(Mcl), ca.jacobian(ca.vec(Mcl), th)])
        self.beta_rot = math.asin(min(goals.min_damping, 0.5)) if goals.min_damping > 0 else 0.0
        f_stab, _ = self._stability_function(th, pS, pw, pb, pD22, Mcl)
        # pole bound
        pr = SX.sym("invrho_sec", ns)
        pc = pole_constraints(st, theta, [pr[j] for j in range(ns)])
        f_pole = ca.Function("poles", [th, pS, pr], [ca.vertcat(*[e for e, _, _ in pc])
                                                      if pc else SX.zeros(0, 1)],
                             _diff_opts(3, 1))
        rows = self._goal_functions(st, th, pS, pw, pb, theta, wl, bl)
        self._rows = rows
        # ---------------------------------------------------------------- parameters
        r1, r2 = self.r1, self.r2
        self.sizes_p = [("scale", nt), ("omega", ns), ("beta", ns), ("D22", ny * nu),
                        ("invrho", ns), ("D11n", p1 * m1), ("D12n", p1 * nu),
                        ("D21", ny * m1), ("slots", self.nsp * key.nslots),
                        ("infdir", self.ninf_par), ("center", nt), ("prox", 1),
                        ("Af", N * N), ("Bt", N * r1), ("Ct", r2 * N), ("shift", 1)]
        if rows:
            self.sizes_p += [("act", len(ACT_FIELDS)), ("pas", goals.pas_width * goals.n_pas),
                             ("beta_fix", 1), ("dmp", goals.dmp_width * goals.n_dmp),
                             ("d_fix", 1), ("tmax", 1),
                             ("rs", goals.n_rs * RS_SLOT), ("rs_margin", 1)]
        self.np = sum(n for _, n in self.sizes_p)
        # ---------------------------------------------------------------- MX problem
        MX = ca.MX
        n_phi = goals.n_rs
        self.n_phi = n_phi
        x = MX.sym("x", nt + n_phi + 1)   # [theta_h; phi; tau]
        p = MX.sym("p", self.np)
        P = self._split(p)
        xth = x[:nt]
        xphi = x[nt:nt + n_phi]
        xt = x[-1]
        D22m = ca.reshape(P["D22"], ny, nu)
        guard = f_stab(xth, P["scale"], P["omega"], P["beta"], D22m, ca.reshape(P["Af"], N, N),
                       ca.reshape(P["Bt"], N, r1), ca.reshape(P["Ct"], r2, N), P["shift"][0])
        blocks = []
        if goals.hinf is not None:
            t_h = xt if goals.hinf == "objective" else P["tmax"][0]
            slots = ca.reshape(P["slots"], self.nsp, key.nslots)
            F = f_slot.map(key.nslots, "serial")
            g_slots = F(xth, t_h, P["scale"], P["omega"], P["beta"], slots)
            g_inf = f_inf(xth, t_h, P["scale"], P["omega"], P["beta"],
                          ca.reshape(P["D11n"], p1, m1), ca.reshape(P["D12n"], p1, nu),
                          ca.reshape(P["D21"], ny, m1), D22m, P["infdir"])
            blocks += [("samples", ca.vec(g_slots), 0.0, np.inf), ("inf", g_inf, 0.0, np.inf)]
        g_pole = f_pole(xth, P["scale"], P["invrho"])
        blocks.append(("poles", g_pole, None, None))
        if rows:
            blocks += self._goal_blocks(rows, xth, xphi, xt, P)
        g = ca.vertcat(*[b[1] for b in blocks])
        self.slices, lbg, ubg, o = {}, [], [], 0
        for name, expr, lo, hi in blocks:
            n = expr.shape[0]
            self.slices[name] = slice(o, o + n)
            o += n
            if name == "poles":
                lbg += [lo_ for _, lo_, _ in pc]
                ubg += [hi_ for _, _, hi_ in pc]
            else:
                lbg += [lo] * n
                ubg += [hi] * n
        if goals.hinf is None:
            self.slices["samples"] = slice(0, 0)
            self.slices["inf"] = slice(0, 0)
        self.lbg = np.asarray(lbg, dtype=float)
        self.ubg = np.asarray(ubg, dtype=float)
        self.nx = x.shape[0]
        opts = {"print_time": False, "error_on_fail": False, "show_eval_warnings": False}
        for kk, vv in key.ipopt:
            opts["ipopt." + kk] = vv
        # proximal term: pole-zero pairs and redundant sections have flat directions; a
        # small pull towards the centre makes the Hessian regular (the caller re-centres)
        # the stability guard (0, or NaN outside the stable set) is part of the objective,
        # which IPOPT evaluates at every trial point: an unstable trial point is an
        # evaluation error, and IPOPT cuts its step back
        f = xt + P["prox"][0] * ca.sumsqr(xth - P["center"]) + guard
        problem = {"x": x, "f": f, "g": g, "p": p}
        name = "hinf_fo_" + hashlib.sha256(key.structure().encode()).hexdigest()[:10]
        self._solvers = compiled_nlpsol(name, problem, opts, key.structure(),
                                        variants={"warm": WARM_OPTIONS})
        self.lbx = -np.inf * np.ones(self.nx)
        self.ubx = np.inf * np.ones(self.nx)
        if goals.objective == "hinf":
            self.lbx[-1] = 0.0
        # numeric copies used outside IPOPT (start quality, stabilization, directions)
        self._fK = None

    # ----------------------------------------------------------------- performance rows
    def _slot_function(self, st, th, ts, pS, pw, pb, theta, wl, bl, m1, p1):
        """(f(theta_h, t, scale, omega, beta, slot) -> rows, slot size, rows per slot)."""
        SX = ca.SX
        ny, nu = st.nmeas, st.ncon
        if self.perf == "minors":
            shapes = [(p1, m1), (p1, nu), (ny, m1), (ny, nu)]
        elif self.transposed:
            # rows on T': a = G11' v (m1), G12o = G21' (m1 x ny), b = G12n' v (nu),
            # G22o = G22' (nu x ny), K' (ny x nu)
            shapes = [(m1, 1), (m1, ny), (nu, 1), (nu, ny)]
        else:
            shapes = [(p1, 1), (p1, nu), (ny, 1), (ny, nu)]
        nsp = 1 + sum(2 * a * b for a, b in shapes)
        ps = SX.sym("slot", nsp)
        w = ps[0]
        pos, G = 1, []
        for a, b in shapes:
            re = ca.reshape(ps[pos:pos + a * b], a, b)
            pos += a * b
            im = ca.reshape(ps[pos:pos + a * b], a, b)
            pos += a * b
            G.append((re, im))
        K = freq_response(st, theta, wl, bl, w, zeros=SX.zeros)
        if self.perf == "minors":
            G11, G12, G21, G22 = G
            GK = _cmul(G22, K)
            M = (SX.eye(ny) - GK[0], -GK[1])
            Yc = _csolve(M, G21)
            T = _cmul(G12, _cmul(K, Yc))
            T = (G11[0] + T[0], G11[1] + T[1])
            rows = self._minors(T, ts)
            return ca.Function("slot_minors", [th, ts, pS, pw, pb, ps],
                               [ca.vertcat(*rows)], _diff_opts(6, 2)), nsp, len(rows)
        a, G12o, b, G22o = G
        Ko = (K[0].T, K[1].T) if self.transposed else K
        GK = _cmul(G22o, Ko)
        nyo = G22o[0].shape[0]
        xv = _csolve((SX.eye(nyo) - GK[0], -GK[1]), b)
        Tv = _cmul(G12o, _cmul(Ko, xv))
        Tr, Ti = a[0] + Tv[0], a[1] + Tv[1]
        row = ts - ca.sumsqr(Tr) - ca.sumsqr(Ti)
        return ca.Function("slot_direction", [th, ts, pS, pw, pb, ps], [row],
                           _diff_opts(6, 2)), nsp, 1

    def _inf_function(self, th, ts, pS, pw, pb, Dk, pD11, pD12, pD21, pD22):
        """(f(theta_h, t, scale, omega, beta, D11n, D12n, D21, D22, infdir) -> rows, size)."""
        SX = ca.SX
        ny, nu = pD22.shape
        args = [th, ts, pS, pw, pb, pD11, pD12, pD21, pD22]
        if self.perf == "minors":
            Einf = _inv_real(SX.eye(ny) - pD22 @ Dk)
            Tinf = pD11 + pD12 @ Dk @ Einf @ pD21
            pdir = SX.sym("infdir", 0)
            rows = self._minors((Tinf, SX.zeros(*Tinf.shape)), ts)
            return ca.Function("inf_minors", args + [pdir], [ca.vertcat(*rows)],
                               _diff_opts(10, 2)), 0
        if self.transposed:
            Do, D12o, D22o = Dk.T, pD21.T, pD22.T
            po = pD11.shape[1]
        else:
            Do, D12o, D22o = Dk, pD12, pD22
            po = pD11.shape[0]
        nyo = D22o.shape[0]
        per = po + nyo
        pdir = SX.sym("infdir", N_INF_DIRS * per)
        Einf = _inv_real(SX.eye(nyo) - D22o @ Do)
        rows = []
        for i in range(N_INF_DIRS):
            a = pdir[i * per:i * per + po]
            b = pdir[i * per + po:(i + 1) * per]
            Tv = a + D12o @ (Do @ (Einf @ b))
            rows.append(ts - ca.sumsqr(Tv))
        return ca.Function("inf_directions", args + [pdir], [ca.vertcat(*rows)],
                           _diff_opts(10, 2)), N_INF_DIRS * per

    def _minors(self, T, t):
        Tr, Ti = T
        if self.use_ttH:
            # T T^H = (Tr + j Ti)(Tr' - j Ti') = Tr Tr' + Ti Ti' + j (Ti Tr' - Tr Ti')
            Hr = Tr @ Tr.T + Ti @ Ti.T
            Hi = Ti @ Tr.T - Tr @ Ti.T
        else:
            # T^H T = (Tr' - j Ti')(Tr + j Ti) = Tr'Tr + Ti'Ti + j (Tr'Ti - Ti'Tr)
            Hr = Tr.T @ Tr + Ti.T @ Ti
            Hi = Tr.T @ Ti - Ti.T @ Tr
        m = self.m
        Hr = t * ca.SX.eye(m) - Hr
        Hi = -Hi
        return psd_minors(Hr, Hi, m)

    # ----------------------------------------------------------------- stability block
    def _stability_function(self, th, pS, pw, pb, pD22, Mcl):
        """SX/MX function (theta_h, ..., Af, Bt, Ct, shift) -> 0 if the loop is stable, else NaN.

        A~ = Af + Bt M(theta) Ct is the closed loop in the normalized coordinates of
        the solve's start. Its Cayley transform A_d = (s I - A~)^-1 (s I + A~) (shift
        s > 0) has spectral radius < 1 iff A~ is stable; that holds iff some power
        A_d^(2^j) has Frobenius norm < 1/2 (a norm of a power bounds the spectral
        radius of the power; for a stable A~ the powers tend to 0). The squarings
        stop at the first such power (short-circuit conditionals in the generated
        code): at the normalized start A_d is a contraction, so near it a few
        squarings decide; after GUARD_SQUARINGS the point counts as unstable (a
        spectral radius within ~1e-15 of 1). With a demanded damping ratio the test
        runs on the real form of e^(j beta) A~, whose stability is the sector
        condition Re p <= -sin(beta) |p|.
        """
        SX, MX = ca.SX, ca.MX
        N, r1, r2 = self.N, self.r1, self.r2
        pAf, pBt, pCt = SX.sym("Af", N, N), SX.sym("Bt", N, r1), SX.sym("Ct", r2, N)
        At = pAf + pBt @ (Mcl @ pCt)
        if self.beta_rot:
            c, s_ = math.cos(self.beta_rot), math.sin(self.beta_rot)
            At = ca.vertcat(ca.horzcat(c * At, -s_ * At), ca.horzcat(s_ * At, c * At))
        fA = ca.Function("A_normalized", [th, pS, pw, pb, pD22, pAf, pBt, pCt], [At])
        n = At.shape[0]
        X = MX.sym("X", n, n)
        level = ca.Function(f"stable_{GUARD_SQUARINGS}", [X],
                            [ca.if_else(ca.sumsqr(X) < 0.25, 0.0, np.nan, True)])
        for j in range(GUARD_SQUARINGS - 1, -1, -1):
            level = ca.Function(f"stable_{j}", [X],
                                [ca.if_else(ca.sumsqr(X) < 0.25, 0.0, level(X @ X), True)])
        mth, mS, mw, mb = (MX.sym(nm, a.sparsity()) for nm, a in
                           (("th", th), ("pS", pS), ("pw", pw), ("pb", pb)))
        mD22 = MX.sym("D22", pD22.sparsity())
        mAf, mBt, mCt = MX.sym("Af", N, N), MX.sym("Bt", N, r1), MX.sym("Ct", r2, N)
        msh = MX.sym("shift")
        A = fA(mth, mS, mw, mb, mD22, mAf, mBt, mCt)
        eye = ca.DM.eye(n)
        Ad = ca.solve(msh * eye - A, msh * eye + A, "qr")
        self._fA = fA
        # no input is differentiable: the guard is 0 wherever it is defined
        return ca.Function("stability_guard", [mth, mS, mw, mb, mD22, mAf, mBt, mCt, msh],
                           [level(Ad)], {"is_diff_in": [False] * 9,
                                         "is_diff_out": [False]}), 0

    def stability_params(self, theta_h, scale, omegas, betas, loop) -> tuple:
        """(Af, Bt, Ct, shift) of the stability guard, normalized at theta_h (numpy).

        ``loop`` = (A22, B2, C2, D22), scaled units. When the closed loop at theta_h
        is not stable (a start not yet stabilized) the identity transform is used
        (the NLP is not solved from such a point).
        """
        A22, B2, C2, D22 = (np.asarray(Mx, dtype=float) for Mx in loop)
        N, k = self.N, self.key.st.order
        n = A22.shape[0]
        Abar = np.zeros((N, N))
        Abar[:n, :n] = A22
        Bbar = np.zeros((N, self.r1))
        Bbar[:n, :B2.shape[1]] = B2
        Cbar = np.zeros((self.r2, N))
        Cbar[:C2.shape[0], :n] = C2
        if k:
            Bbar[n:, B2.shape[1]:] = np.eye(k)
            Cbar[C2.shape[0]:, n:] = np.eye(k)
        Mv = np.asarray(self._fM(theta_h, scale, omegas, betas, D22)[0], dtype=float)
        A0 = Abar + Bbar @ Mv.reshape(self.r1, self.r2, order="F") @ Cbar
        T, Ti = _normalizing_transform(A0, self.beta_rot)
        Af = T @ Abar @ Ti
        Bt, Ct = T @ Bbar, Cbar @ Ti
        with np.errstate(all="ignore"):
            lam = np.abs(np.linalg.eigvals(A0)) if N else np.ones(1)
        lam = lam[np.isfinite(lam) & (lam > 0)]
        # the Cayley shift: the geometric mean of the pole magnitudes balances the
        # contraction of the slowest and the fastest poles
        shift = float(np.exp(np.mean(np.log(lam)))) if lam.size else 1.0
        return Af, Bt, Ct, shift

    def spectral(self, theta_h, p):
        """(alpha, d alpha / d theta_h) with alpha = max_i Re l_i + eps |l_i| (numpy).

        l_i are the closed-loop eigenvalues (similar to the normalized A~ of the
        parameter vector ``p``), eps = max(EPS_REL, the demanded damping ratio).
        Used outside IPOPT, to stabilize a start; alpha is returned also where it
        is >= 0.
        """
        eps = max(EPS_REL, self.goals.min_damping)
        N = self.N
        Af = self._param(p, "Af").reshape(N, N, order="F")
        Bt = self._param(p, "Bt").reshape(N, self.r1, order="F")
        Ct = self._param(p, "Ct").reshape(self.r2, N, order="F")
        D22 = self._param(p, "D22")
        Mv, J = self._fM(theta_h, self._param(p, "scale"), self._param(p, "omega"),
                         self._param(p, "beta"), D22.reshape(self.key.st.nmeas,
                                                              self.key.st.ncon, order="F"))
        M = np.asarray(Mv, dtype=float).reshape(self.r1, self.r2, order="F")
        A = Af + Bt @ M @ Ct
        if N == 0:          # no closed-loop state depends on theta (e.g. a decoupled plant)
            return -math.inf, np.zeros(self.ntheta)
        with np.errstate(all="ignore"):
            lam, V = np.linalg.eig(A)
        if not np.all(np.isfinite(lam)):
            return math.inf, np.zeros(self.ntheta)
        c = lam.real + eps * np.abs(lam)
        i = int(np.argmax(c))
        try:
            w = np.linalg.solve(V.T, np.eye(N)[:, i])     # row i of V^-1
        except np.linalg.LinAlgError:
            return float(c[i]), np.zeros(self.ntheta)
        # d l = w^T Bt dM Ct v: with dM = reshape(J dtheta)
        left = w @ Bt                                       # (r1,)
        right = Ct @ V[:, i]                                # (r2,)
        outer = np.outer(left, right).reshape(-1, order="F")
        dl = outer @ np.asarray(J, dtype=float)
        li = lam[i]
        g = dl.real + eps * (np.conj(li) * dl).real / max(abs(li), 1e-300)
        return float(c[i]), np.asarray(g, dtype=float)

    # ----------------------------------------------------------------- requirement blocks
    def _goal_functions(self, st, th, pS, pw, pb, theta, wl, bl) -> dict:
        """SX functions of the requirement rows of :class:`~.goals.GoalSpec` (empty: none)."""
        goals = self.goals
        if goals.default:
            self._rs_size = 0
            return {}
        SX = ca.SX
        pact = SX.sym("act", len(ACT_FIELDS))
        act = {name: pact[i] for i, name in enumerate(ACT_FIELDS)}
        beta, dval = SX.sym("beta_box"), SX.sym("d")
        # hook: floor rows and the implemented (DSP chain) rows live in goals.py
        out = sampled_goal_functions(goals, st, th, pS, pw, pb, theta, wl, bl, pact, act, beta,
                                     dval)
        if goals.n_pas and not goals.floor:
            w_s = SX.sym("w_pas")
            # beta is the objective's variable when passivity is maximized
            out["pas"] = ca.Function("pas_rows", [th, pS, pw, pb, pact, w_s, beta],
                                     [ca.vertcat(*passivity_rows(st, theta, wl, bl, w_s, beta,
                                                                 act))],
                                     {"is_diff_in": [True, False, False, False, False, False,
                                                     True]})
            out["lim"] = ca.Function("pas_limits", [th, pS, pw, pb, pact, beta],
                                     [ca.vertcat(*limit_rows(st, theta, wl, bl, beta, act))],
                                     {"is_diff_in": [True, False, False, False, False, True]})
            if not st.strictly_proper:
                out["dkpos"] = ca.Function("dk_nonnegative", [th, pS, pw, pb, pact],
                                           [feedthrough_row(st, theta, wl, bl, act)],
                                           _diff_opts(5, 1))
        if goals.n_dmp and not goals.sampled:
            pd = SX.sym("pair", 3)
            out["dmp"] = ca.Function("dmp_row", [th, pS, pw, pb, pact, pd, dval],
                                     [damping_row(st, theta, wl, bl, pd[0], pd[1], pd[2], dval,
                                                  act)],
                                     {"is_diff_in": [True, False, False, False, False, False,
                                                     True]})
        if goals.k_stable and st.order:
            out["ks"] = ca.Function("k_stable", [th, pS],
                                    [ca.vertcat(*controller_stability_rows(st, theta))],
                                    _diff_opts(2, 1))
        if goals.k_stable and not st.strictly_proper and st.nmeas == st.ncon == 1:
            # keep the loop's algebraic part 1 - D22 D_K away from 0: maximizing damping
            # otherwise drives it towards an ill-posed loop (a closed-loop pole near
            # infinity, whose eigenvalues no certificate can trust)
            d22 = SX.sym("D22_wp", 1, 1)
            dk = realization(st, theta, wl, bl, zeros=SX.zeros)[3]
            out["wp"] = ca.Function("well_posed", [th, pS, pw, pb, d22],
                                    [1.0 - d22[0, 0] * dk[0, 0]], _diff_opts(5, 1))
        self._rs_size = RS_SLOT
        if goals.n_rs:
            phi, slot, margin = SX.sym("phi"), SX.sym("rs_slot", RS_SLOT), SX.sym("rs_margin")
            out["rs"] = ca.Function("rs_rows", [th, pS, pw, pb, phi, slot, margin],
                                    [ca.vertcat(*robust_rows(st, theta, wl, bl, phi, slot,
                                                             margin))],
                                    {"is_diff_in": [True, False, False, False, True, False,
                                                    False]})
        out["_"] = None   # marks "goal blocks present" even when only k_stable is
        return out

    def _goal_blocks(self, rows, xth, xphi, xt, P) -> list:
        """(name, MX rows, lower, upper) of the requirement blocks."""
        goals, blocks = self.goals, []
        args = (xth, P["scale"], P["omega"], P["beta"], P["act"])
        beta = -xt if goals.objective == "passivity" else P["beta_fix"][0]
        dref = P["act"][ACT_FIELDS.index("dref")]
        d = -xt * dref if goals.objective == "damping" else P["d_fix"][0]
        if "pas" in rows:
            F = rows["pas"].map(goals.n_pas, "serial")
            blocks.append(("pas", ca.vec(F(*args, ca.reshape(P["pas"], goals.pas_width,
                                                             goals.n_pas), beta)), 0.0, np.inf))
            if "lim" in rows:
                blocks.append(("lim", rows["lim"](*args, beta), 0.0, np.inf))
        if "dkpos" in rows:
            blocks.append(("dkpos", rows["dkpos"](*args), 0.0, np.inf))
        if "dmp" in rows:
            F = rows["dmp"].map(goals.n_dmp, "serial")
            blocks.append(("dmp", ca.vec(F(*args, ca.reshape(P["dmp"], goals.dmp_width,
                                                             goals.n_dmp), d)), 0.0, np.inf))
        if "ks" in rows:
            blocks.append(("ks", rows["ks"](xth, P["scale"]), EPS_K, np.inf))
        if "wp" in rows:
            blocks.append(("wp", rows["wp"](xth, P["scale"], P["omega"], P["beta"],
                                            ca.reshape(P["D22"], 1, 1)), WELL_POSED, np.inf))
        if goals.n_rs:
            F = rows["rs"].map(goals.n_rs, "serial")
            phi = ca.reshape(xphi, 1, xphi.shape[0])
            blocks.append(("rs", ca.vec(F(xth, P["scale"], P["omega"], P["beta"], phi,
                                          ca.reshape(P["rs"], RS_SLOT, goals.n_rs),
                                          P["rs_margin"][0])), 0.0, np.inf))
        return blocks

    # ----------------------------------------------------------------- parameters
    def _split(self, p):
        P, o = {}, 0
        for name, n in self.sizes_p:
            P[name] = p[o:o + n]
            o += n
        return P

    def controller_response(self, theta_h, scale, omegas, betas, w) -> np.ndarray:
        """K(j w) of the scaled coordinates theta_h (numpy), (nw, ncon, nmeas)."""
        theta = np.asarray(theta_h, dtype=float) * np.asarray(scale, dtype=float)
        return freq_response_grid(self.key.st, theta, omegas, betas, np.asarray(w, float))

    def pack_params(self, scale, omegas, betas, inv_rho, loop, D11n, D12n, D21, slots,
                    center, prox, goal=None, dirs=None):
        """Parameter vector (order of :attr:`sizes_p`).

        ``slots`` is a list of (w, G11n, G12n, G21, G22) with complex arrays
        (G11 and G12 already divided by gamma_ref); ``loop`` = (A22, B2, C2, D22);
        ``center`` and ``prox`` are the centre theta_h,c (also the point whose closed
        loop normalizes the Lyapunov certificate) and the weight rho of the proximal
        term. ``goal`` holds the requirement blocks' data (:meth:`_goal_params`).
        ``dirs`` (direction rows only): per slot a unit vector or None (the leading
        right singular vector at the centre).
        """
        D22 = np.asarray(loop[3], dtype=float)
        vec = [np.asarray(scale, float), np.asarray(omegas, float), np.asarray(betas, float),
               D22.reshape(-1, order="F"), np.asarray(inv_rho, float)]
        for M in (D11n, D12n, D21):
            vec.append(np.asarray(M, dtype=float).reshape(-1, order="F"))
        if len(slots) != self.key.nslots:
            raise RuntimeError(f"{len(slots)} samples given; the NLP has {self.key.nslots}")
        if self.perf == "minors":
            for w, *G in slots:
                vec.append(np.array([w], dtype=float))
                for M in G:
                    M = np.asarray(M)
                    vec.append(M.real.reshape(-1, order="F"))
                    vec.append(M.imag.reshape(-1, order="F"))
        else:
            vec.append(self._direction_slots(slots, center, scale, omegas, betas, dirs))
        vec.append(self._inf_directions(center, scale, D11n, D12n, D21, D22))
        vec.append(np.asarray(center, dtype=float))
        vec.append(np.array([prox], dtype=float))
        Af, Bt, Ct, shift = self.stability_params(center, scale, omegas, betas, loop)
        for M in (Af, Bt, Ct):
            vec.append(np.asarray(M, dtype=float).reshape(-1, order="F"))
        vec.append(np.array([shift]))
        if self._rows:
            vec += self._goal_params(goal or {})
        p = np.concatenate(vec)
        if p.size != self.np:
            raise RuntimeError(f"parameter vector has {p.size} entries; the NLP needs {self.np}")
        return p

    def _direction_slots(self, slots, center, scale, omegas, betas, dirs) -> np.ndarray:
        """Slot data of the direction rows: w, a = G11o v, G12o, b = G21o v, G22o."""
        ws = np.array([s[0] for s in slots], dtype=float)
        G11 = np.stack([np.asarray(s[1]) for s in slots])
        G12 = np.stack([np.asarray(s[2]) for s in slots])
        G21 = np.stack([np.asarray(s[3]) for s in slots])
        G22 = np.stack([np.asarray(s[4]) for s in slots])
        if self.transposed:
            G11o = np.swapaxes(G11, 1, 2)
            G12o = np.swapaxes(G21, 1, 2)
            G21o = np.swapaxes(G12, 1, 2)
            G22o = np.swapaxes(G22, 1, 2)
        else:
            G11o, G12o, G21o, G22o = G11, G12, G21, G22
        V = np.zeros((ws.size, G11o.shape[2]), dtype=complex)
        need = [i for i in range(ws.size) if dirs is None or dirs[i] is None]
        if need:
            K = self.controller_response(center, scale, omegas, betas, ws[need])
            T = _closed_loop(G11[need], G12[need], G21[need], G22[need], K)
            for j, i in enumerate(need):
                V[i] = top_direction(T[j], self.transposed)[0]
        for i in range(ws.size):
            if dirs is not None and dirs[i] is not None:
                V[i] = np.asarray(dirs[i], dtype=complex)
        a = np.einsum("kij,kj->ki", G11o, V)
        b = np.einsum("kij,kj->ki", G21o, V)
        parts = [ws[:, None]]
        for M in (a, G12o, b, G22o):
            Mf = np.swapaxes(M, -1, -2).reshape(ws.size, -1) if M.ndim == 3 else M
            parts += [Mf.real, Mf.imag]
        return np.concatenate(parts, axis=1).reshape(-1)

    def _inf_directions(self, center, scale, D11n, D12n, D21, D22) -> np.ndarray:
        """Data of the w = inf direction rows: [D11o v, D21o v] per leading vector v."""
        if self.perf == "minors":
            return np.zeros(0)
        st = self.key.st
        from .params import _dk, _np_zeros, _unpack

        theta = np.asarray(center, dtype=float) * np.asarray(scale, dtype=float)
        Dk = _dk(st, _unpack(st, theta)[1], _np_zeros)
        D11n, D12n, D21 = (np.asarray(M, dtype=float) for M in (D11n, D12n, D21))
        with np.errstate(all="ignore"):
            Tinf = D11n + D12n @ Dk @ np.linalg.solve(np.eye(D22.shape[0]) - D22 @ Dk, D21)
        V = top_direction(Tinf, self.transposed, count=min(N_INF_DIRS, Tinf.shape[
            0 if self.transposed else 1])).real
        if V.shape[0] < N_INF_DIRS:
            V = np.vstack([V, np.repeat(V[-1:], N_INF_DIRS - V.shape[0], axis=0)])
        D11o, D21o = (D11n.T, D12n.T) if self.transposed else (D11n, D21)
        out = [np.concatenate([D11o @ v, D21o @ v]) for v in V]
        return np.concatenate(out)

    def _goal_params(self, goal: dict) -> list:
        """Parameter pieces of the requirement blocks, in the order of :attr:`sizes_p`.

        ``goal`` keys: ``act`` (the values of ACT_FIELDS), ``pas`` (scaled sample
        frequencies), ``beta_fix``, ``dmp`` ((w_scaled, dk, dc) pairs), ``d_fix``,
        ``tmax``, ``rs`` (RS_SLOT numbers per robust-stability sample), ``rs_margin``.
        """
        gs = self.goals
        act = np.asarray(goal.get("act", np.ones(len(ACT_FIELDS))), dtype=float)
        pas = np.asarray(goal.get("pas", np.ones(gs.n_pas * gs.pas_width)),
                         dtype=float).reshape(-1)
        dmp = np.asarray(goal.get("dmp", np.ones((gs.n_dmp, gs.dmp_width))),
                         dtype=float).reshape(-1, gs.dmp_width)
        if act.size != len(ACT_FIELDS) or pas.size != gs.n_pas * gs.pas_width \
                or dmp.shape[0] != gs.n_dmp:
            raise RuntimeError("requirement data do not fit the NLP's blocks "
                               f"(act {act.size}, pas {pas.size}, dmp {dmp.shape[0]})")
        out = [act, pas, np.array([goal.get("beta_fix", 0.0)], dtype=float), dmp.reshape(-1),
               np.array([goal.get("d_fix", 0.0)], dtype=float),
               np.array([goal.get("tmax", 0.0)], dtype=float)]
        rs = np.asarray(goal.get("rs", np.ones((gs.n_rs, RS_SLOT))), dtype=float).reshape(-1)
        if rs.size != gs.n_rs * RS_SLOT:
            raise RuntimeError(f"{rs.size // RS_SLOT} robust-stability samples given; the NLP "
                               f"has {gs.n_rs}")
        out += [rs, np.array([goal.get("rs_margin", 1.0)], dtype=float)]
        return out

    def _param(self, p, name):
        """The slice ``name`` of a parameter vector (order of :attr:`sizes_p`)."""
        o = 0
        for nm, n in self.sizes_p:
            if nm == name:
                return np.asarray(p, dtype=float)[o:o + n]
            o += n
        raise KeyError(name)

    # ----------------------------------------------------------------- solving
    @property
    def mode(self) -> str:
        """"compiled" or "vm" (CasADi's virtual machine): what the next solve runs on."""
        return self._solvers.mode

    @property
    def solver(self):
        """The IPOPT solver (compiled once the library exists)."""
        return self._solvers.solvers["main"]

    def warm_solver(self):
        """The same NLP with IPOPT warm-started from given multipliers."""
        return self._solvers.solvers["warm"]

    def solve(self, x0, p, lam_x0=None, lam_g0=None):
        """Run IPOPT; return (x, lam_x, lam_g, f, stats).

        ``x0`` is [theta_h; phi; tau]. With multipliers ``lam_g0`` the warm-started
        solver is used.
        """
        self._solvers.refresh()       # between solves: switch to a finished compile
        args = {"x0": np.asarray(x0, dtype=float), "p": p, "lbx": self.lbx, "ubx": self.ubx,
                "lbg": self.lbg, "ubg": self.ubg}
        solver = self.solver
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
            args["lam_x0"] = np.zeros(self.nx) if lam_x0 is None else lam_x0
            solver = self.warm_solver()
        r = solver(**args)
        stats = solver.stats()
        return (np.asarray(r["x"]).ravel(), np.asarray(r["lam_x"]).ravel(),
                np.asarray(r["lam_g"]).ravel(), float(r["f"]), stats)


#: the modal normalization is used when the real eigenvector basis is better conditioned
#: than this (else a Lyapunov solve on the balanced matrix, else the identity)
MODAL_COND_MAX = 1e10


def _normalizing_transform(A0: np.ndarray, beta: float = 0.0) -> tuple:
    """(T, T^-1) such that T A0 T^-1 has a negative definite symmetric part (P~ = I).

    The closed loop is split into its real modal blocks (eigenvectors, columns of
    unit norm), and each 1 x 1 or 2 x 2 block is normalized by its own Lyapunov
    solution: every mode gets the certificate I, whatever its decay rate (the paper's
    loops have poles from 7e-5 to 800 rad/s scaled, where a single Lyapunov solve
    with Q = I has a condition number of 1e16). A near-defective loop (eigenvector
    basis worse conditioned than MODAL_COND_MAX) uses one Lyapunov solve instead.
    With ``beta`` > 0 the blocks are normalized for the rotated matrix
    e^(j beta) A0 (its real part). Returns the identity when A0 is not stable.
    """
    N = A0.shape[0]
    eye = np.eye(N)
    if N == 0:
        return eye, eye
    with np.errstate(all="ignore"):
        lam, V = np.linalg.eig(A0)
    if not (np.all(np.isfinite(lam)) and lam.real.max() < 0):
        return eye, eye
    cols, blocks, used = [], [], np.zeros(N, dtype=bool)
    scale = max(1.0, float(np.abs(lam).max()))
    for i in np.argsort(-np.abs(lam.imag)):
        if used[i]:
            continue
        used[i] = True
        if abs(lam[i].imag) > 1e-12 * scale:
            j = min((j for j in range(N) if not used[j]), key=lambda j: abs(lam[j] - lam[i].conj()),
                    default=None)
            if j is not None:
                used[j] = True
            v = V[:, i]
            cols += [v.real / np.linalg.norm(v.real), v.imag / np.linalg.norm(v.imag)]
            blocks.append(2)
        else:
            v = V[:, i].real
            cols.append(v / np.linalg.norm(v))
            blocks.append(1)
    TV = np.column_stack(cols)
    if np.linalg.cond(TV) <= MODAL_COND_MAX:
        TVi = np.linalg.inv(TV)
        L = TVi @ A0 @ TV
        R = np.zeros((N, N))
        o = 0
        for b in blocks:
            Bb = L[o:o + b, o:o + b]
            if beta:
                Bb = math.cos(beta) * Bb   # the real part of e^(j beta) Bb's symmetric part
            try:
                Pb = sl.solve_continuous_lyapunov(Bb.T, -np.eye(b))
                R[o:o + b, o:o + b] = sl.cholesky(0.5 * (Pb + Pb.T), lower=False)
            except (np.linalg.LinAlgError, ValueError):
                return eye, eye
            o += b
        T = R @ TVi
        Ti = TV @ sl.solve_triangular(R, np.eye(N), lower=False) if _is_upper(R) else \
            np.linalg.inv(T)
    else:
        try:
            P0 = sl.solve_continuous_lyapunov(A0.T, -eye)
            T = sl.cholesky(0.5 * (P0 + P0.T), lower=False)
            Ti = sl.solve_triangular(T, eye, lower=False)
        except (np.linalg.LinAlgError, ValueError):
            return eye, eye
    At = T @ A0 @ Ti
    if not (np.all(np.isfinite(At)) and np.linalg.eigvalsh(-(At + At.T)).min() > 0):
        return eye, eye
    return T, Ti


def _is_upper(R: np.ndarray) -> bool:
    return bool(np.allclose(R, np.triu(R)))


def _closed_loop(G11, G12, G21, G22, K) -> np.ndarray:
    """T = G11 + G12 K (I - G22 K)^-1 G21 for stacked arrays (numpy)."""
    ny = G22.shape[1]
    with np.errstate(all="ignore"):
        M = np.eye(ny)[None] - G22 @ K
        return G11 + G12 @ K @ np.linalg.solve(M, G21)


def uses_sigma_rows(m1: int, p1: int) -> bool:
    """True when the performance rows of an (m1 inputs, p1 outputs) channel are sampled
    directions (min(m1, p1) > MINORS_MAX_M) rather than principal minors."""
    return min(m1, p1) > MINORS_MAX_M


def get_nlp(key: NLPKey) -> FixedOrderNLP:
    """Compiled solver for ``key`` from the module-level cache (built on first use)."""
    return _CACHE.get_or_build(key, lambda: FixedOrderNLP(key))


def validate_ipopt_options(opts: dict) -> tuple:
    """Merge ``opts`` onto :data:`IPOPT_DEFAULTS`; reject unknown names or bad values.

    Returns the merged options as a sorted tuple of (name, value).

    Raises
    ------
    ParameterError
        An option IPOPT does not know, or a value of the wrong type (the
        message names the option).
    """
    from ...exceptions import ParameterError

    if opts is None:
        opts = {}
    if not isinstance(opts, dict):
        raise ParameterError(f"ipopt = {opts!r}; allowed: a dict of IPOPT option names to values")
    merged = dict(IPOPT_DEFAULTS)
    for name, val in opts.items():
        if not isinstance(name, str):
            raise ParameterError(f"IPOPT option name {name!r} must be a string")
        key = name[6:] if name.startswith("ipopt.") else name
        merged[key] = val
    items = tuple(sorted(merged.items()))
    try:
        hash(items)
    except TypeError:
        raise ParameterError("IPOPT option values must be numbers or strings") from None
    new = {kv for kv in items if kv not in _VALIDATED}
    if new:
        xs = ca.SX.sym("x")
        for kv in sorted(new, key=str):
            try:
                ca.nlpsol("ipopt_option_check", "ipopt", {"x": xs, "f": xs * xs},
                          {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                           "ipopt." + kv[0]: kv[1]})
            except RuntimeError as exc:
                msg = str(exc).strip().splitlines()[-1]
                raise ParameterError(f"IPOPT option {kv[0]!r} = {kv[1]!r} rejected: {msg}") \
                    from None
            _VALIDATED.add(kv)
    return items
