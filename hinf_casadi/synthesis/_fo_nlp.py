"""The fixed-order H-infinity NLP in CasADi (SX, exact derivatives) solved by IPOPT.

Decision variables: controller coordinates theta (:mod:`._fo_param`), the
lower-triangular factor L of a Lyapunov matrix, and the level t = gamma^2 /
gamma_ref^2. Problem::

    minimize    t
    subject to  A_cl(theta)' X + X A_cl(theta) + I = 0,   X = L L' + eps I   (stability)
                t I - T^(j w_i)^H T^(j w_i)  >= 0   for every sample w_i    (performance)
                t I - T^(inf)' T^(inf)         >= 0
                Jury inequalities on each section (optional pole bound)

where A_cl is the closed loop of the loop realization of G22 with K and
T^ = T / gamma_ref. A Lyapunov equation with a positive semidefinite solution
for the right-hand side -I forces A_cl to be Hurwitz (if X v = 0 then
v^H (A'X + XA) v = 0 != -|v|^2), so *every feasible point is internally
stable*; near the stability boundary X grows without bound, which keeps the
iterates away from it. The matrix inequalities on the samples are written
through *all* principal minors of the small Hermitian matrix (min(m1, p1)
square), an exact, smooth description of positive semidefiniteness.

All plant data enter as NLP parameters, so one compiled solver serves every
restart, every refinement of the sample set and every plant of the same
dimensions (module-level cache).
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ._fo_param import SectionStructure, freq_response, pole_constraints, realization

__all__ = ["NLPKey", "FixedOrderNLP", "get_nlp", "validate_ipopt_options", "IPOPT_DEFAULTS"]

#: IPOPT options used unless overridden (``ipopt`` option of fixed_order_synthesis).
IPOPT_DEFAULTS = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-10,
    "acceptable_tol": 1e-7,
    "acceptable_iter": 5,
    "max_iter": 400,
    "mu_strategy": "adaptive",
    "nlp_scaling_method": "gradient-based",
    "bound_relax_factor": 0.0,
}
#: IPOPT options of the warm-started re-solves after a refinement of the samples.
IPOPT_WARM = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "mu_init": 1e-6,
}

LYAP_EPS = 1e-8
_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 24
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
    warm: bool


def _vech_index(N):
    return [(i, j) for i in range(N) for j in range(i + 1)]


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


def _inv_real(M):
    if M.shape[0] == 1:
        return 1.0 / M
    return ca.inv(M)


class FixedOrderNLP:
    """A compiled CasADi/IPOPT solver for one :class:`NLPKey` (see module docstring).

    The per-sample constraint is one SX function mapped over the samples, so
    building the solver costs the same for 20 or 200 samples.
    """

    def __init__(self, key: NLPKey):
        self.key = key
        st = key.st
        k, ny, nu = st.order, st.nmeas, st.ncon
        n22, m1, p1 = key.n22, key.m1, key.p1
        ns = st.nsec
        N = n22 + k
        self.N = N
        self.nL = N * (N + 1) // 2
        self.m = min(m1, p1)
        self.use_ttH = p1 < m1  # t I - T T^H (p1 x p1) when it is the smaller one
        SX = ca.SX
        nt = st.ntheta
        # ---------------------------------------------------------------- SX pieces
        th = SX.sym("theta_h", nt)          # theta = scale .* theta_h (variable scaling)
        ts = SX.sym("t")
        pS = SX.sym("theta_scale", nt)
        pw = SX.sym("omega_sec", ns)
        pb = SX.sym("beta_sec", ns)
        theta = pS * th
        wl = [pw[j] for j in range(ns)]
        bl = [pb[j] for j in range(ns)]
        # one frequency sample: parameters [w, G11 re/im, G12 re/im, G21 re/im, G22 re/im]
        shapes = [(p1, m1), (p1, nu), (ny, m1), (ny, nu)]
        nsp = 1 + sum(2 * a * b for a, b in shapes)
        self.nsp = nsp
        ps = SX.sym("slot", nsp)
        w = ps[0]
        pos = 1
        G = []
        for a, b in shapes:
            re = ca.reshape(ps[pos:pos + a * b], a, b)
            pos += a * b
            im = ca.reshape(ps[pos:pos + a * b], a, b)
            pos += a * b
            G.append((re, im))
        G11, G12, G21, G22 = G
        K = freq_response(st, theta, wl, bl, w, zeros=SX.zeros)
        GK = _cmul(G22, K)
        M = (SX.eye(ny) - GK[0], -GK[1])
        Yc = _csolve(M, G21)
        T = _cmul(G12, _cmul(K, Yc))
        T = (G11[0] + T[0], G11[1] + T[1])
        f_slot = ca.Function("slot_minors", [th, ts, pS, pw, pb, ps],
                             [ca.vertcat(*self._minors(T, ts))])
        self.nper = f_slot.size1_out(0)
        # infinite frequency
        pD22 = SX.sym("D22", ny, nu)
        pD11 = SX.sym("D11n", p1, m1)
        pD12 = SX.sym("D12n", p1, nu)
        pD21 = SX.sym("D21", ny, m1)
        _, _, _, Dk = realization(st, theta, wl, bl, zeros=SX.zeros)
        Einf = _inv_real(SX.eye(ny) - pD22 @ Dk)
        Tinf = pD11 + pD12 @ Dk @ Einf @ pD21
        f_inf = ca.Function("inf_minors", [th, ts, pS, pw, pb, pD11, pD12, pD21, pD22],
                            [ca.vertcat(*self._minors((Tinf, SX.zeros(p1, m1)), ts))])
        # stability
        pA = SX.sym("A22", n22, n22)
        pB = SX.sym("B22", n22, nu)
        pC = SX.sym("C22", ny, n22)
        pT = SX.sym("Tlyap", N, N)
        pTi = SX.sym("Tlyap_inv", N, N)
        Lv = SX.sym("L", self.nL)
        Sv = SX.sym("S", self.nL)
        Ak, Bk, Ck, Dk = realization(st, theta, wl, bl, zeros=SX.zeros)
        E = _inv_real(SX.eye(nu) - Dk @ pD22)
        A11 = pA + pB @ E @ Dk @ pC
        if k:
            A12 = pB @ E @ Ck
            A21 = Bk @ (pC + pD22 @ E @ Dk @ pC)
            A22 = Ak + Bk @ pD22 @ E @ Ck
            Acl = ca.vertcat(ca.horzcat(A11, A12), ca.horzcat(A21, A22))
        else:
            Acl = A11
        L = SX.zeros(N, N)
        S = SX.zeros(N, N)
        for r, (i, j) in enumerate(_vech_index(N)):
            L[i, j] = Lv[r]
            S[i, j] = Sv[r]
        # Lyapunov inequality A_cl' X + X A_cl < 0, X > 0, in the coordinates x = T x^ fixed
        # at the start point (where Y = T' X T = I):
        #   A^' Y + Y A^ + S S' + eps I = 0,  A^ = T^-1 A_cl T,  Y = L L' + eps I.
        Y = L @ L.T + LYAP_EPS * SX.eye(N)
        Ah = pTi @ Acl @ pT
        R = Ah.T @ Y + Y @ Ah + S @ S.T + LYAP_EPS * SX.eye(N)
        f_lyap = ca.Function("lyap", [th, Lv, Sv, pS, pw, pb, pA, pB, pC, pD22, pT, pTi],
                             [ca.vertcat(*[R[i, j] for (i, j) in _vech_index(N)])])
        # pole bound
        pr = SX.sym("invrho_sec", ns)
        pc = pole_constraints(st, theta, [pr[j] for j in range(ns)])
        f_pole = ca.Function("poles", [th, pS, pr], [ca.vertcat(*[e for e, _, _ in pc])
                                                      if pc else SX.zeros(0, 1)])
        # ---------------------------------------------------------------- MX problem
        MX = ca.MX
        self.sizes_p = [("scale", nt), ("omega", ns), ("beta", ns), ("invrho", ns),
                        ("A22", n22 * n22), ("B22", n22 * nu), ("C22", ny * n22),
                        ("D22", ny * nu), ("D11n", p1 * m1), ("D12n", p1 * nu),
                        ("D21", ny * m1), ("T", N * N), ("Ti", N * N),
                        ("slots", nsp * key.nslots)]
        self.np = sum(n for _, n in self.sizes_p)
        x = MX.sym("x", nt + 2 * self.nL + 1)
        p = MX.sym("p", self.np)
        parts = {}
        o = 0
        for name, n in self.sizes_p:
            parts[name] = p[o:o + n]
            o += n
        xth = x[:nt]
        xL = x[nt:nt + self.nL]
        xS = x[nt + self.nL:nt + 2 * self.nL]
        xt = x[-1]
        P = parts
        g_lyap = f_lyap(xth, xL, xS, P["scale"], P["omega"], P["beta"],
                        ca.reshape(P["A22"], n22, n22), ca.reshape(P["B22"], n22, nu),
                        ca.reshape(P["C22"], ny, n22), ca.reshape(P["D22"], ny, nu),
                        ca.reshape(P["T"], N, N), ca.reshape(P["Ti"], N, N))
        F = f_slot.map(key.nslots, "serial")
        g_slots = F(xth, xt, P["scale"], P["omega"], P["beta"],
                    ca.reshape(P["slots"], nsp, key.nslots))
        g_inf = f_inf(xth, xt, P["scale"], P["omega"], P["beta"],
                      ca.reshape(P["D11n"], p1, m1), ca.reshape(P["D12n"], p1, nu),
                      ca.reshape(P["D21"], ny, m1), ca.reshape(P["D22"], ny, nu))
        g_pole = f_pole(xth, P["scale"], P["invrho"])
        g = ca.vertcat(g_lyap, ca.vec(g_slots), g_inf, g_pole)
        n_s = self.nper * key.nslots
        n_inf = f_inf.size1_out(0)
        self.slices = {"lyap": slice(0, self.nL),
                       "samples": slice(self.nL, self.nL + n_s),
                       "inf": slice(self.nL + n_s, self.nL + n_s + n_inf),
                       "poles": slice(self.nL + n_s + n_inf, g.shape[0])}
        self.lbg = np.concatenate([np.zeros(self.nL), np.zeros(n_s + n_inf),
                                   [lo for _, lo, _ in pc]]).astype(float)
        self.ubg = np.concatenate([np.zeros(self.nL), np.full(n_s + n_inf, np.inf),
                                   [hi for _, _, hi in pc]]).astype(float)
        self.nx = x.shape[0]
        self.ntheta = nt
        opts = {"print_time": False, "error_on_fail": False}
        for kk, vv in key.ipopt:
            opts["ipopt." + kk] = vv
        self.solver = ca.nlpsol("fixed_order_hinf", "ipopt", {"x": x, "f": xt, "g": g, "p": p},
                                opts)
        self.lbx = -np.inf * np.ones(self.nx)
        self.ubx = np.inf * np.ones(self.nx)
        self.lbx[-1] = 0.0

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

    # ----------------------------------------------------------------- helpers
    def pack_params(self, scale, omegas, betas, inv_rho, loop, D11n, D12n, D21, T, slots):
        """Parameter vector: section data, loop realization, feed-throughs, samples.

        ``slots`` is a list of (w, G11n, G12n, G21, G22) with complex arrays
        (G11 and G12 already divided by gamma_ref).
        """
        A22, B22, C22, D22 = loop
        vec = [np.asarray(scale, float), np.asarray(omegas, float), np.asarray(betas, float),
               np.asarray(inv_rho, float)]
        for M in (A22, B22, C22, D22, D11n, D12n, D21, T, np.linalg.inv(T)):
            vec.append(np.asarray(M, dtype=float).reshape(-1, order="F"))
        for w, *G in slots:
            vec.append(np.array([w], dtype=float))
            for M in G:
                M = np.asarray(M)
                vec.append(M.real.reshape(-1, order="F"))
                vec.append(M.imag.reshape(-1, order="F"))
        if len(slots) != self.key.nslots:
            raise RuntimeError(f"{len(slots)} samples given; the NLP has {self.key.nslots}")
        p = np.concatenate(vec)
        if p.size != self.np:
            raise RuntimeError(f"parameter vector has {p.size} entries; the NLP needs {self.np}")
        return p

    def solve(self, x0, p, lam_x0=None, lam_g0=None):
        """Run IPOPT; return (x, lam_x, lam_g, f, stats)."""
        args = {"x0": x0, "p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg,
                "ubg": self.ubg}
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        r = self.solver(**args)
        stats = self.solver.stats()
        return (np.asarray(r["x"]).ravel(), np.asarray(r["lam_x"]).ravel(),
                np.asarray(r["lam_g"]).ravel(), float(r["f"]), stats)

    def constraint_values(self, x, p):
        """g(x, p) (for diagnostics and tests)."""
        if not hasattr(self, "_gfun"):
            self._gfun = self.solver.get_function("nlp_g")
        return np.asarray(self._gfun(x, p)).ravel()


def get_nlp(key: NLPKey) -> FixedOrderNLP:
    """Compiled solver for ``key`` from the module-level cache (built on first use)."""
    nlp = _CACHE.get(key)
    if nlp is None:
        nlp = FixedOrderNLP(key)
        _CACHE[key] = nlp
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return nlp


def validate_ipopt_options(opts: dict) -> tuple:
    """Merge ``opts`` onto :data:`IPOPT_DEFAULTS`; reject unknown names or bad values.

    Returns the merged options as a sorted tuple of (name, value).

    Raises
    ------
    ParameterError
        An option IPOPT does not know, or a value of the wrong type (the
        message names the option).
    """
    from ..exceptions import ParameterError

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
