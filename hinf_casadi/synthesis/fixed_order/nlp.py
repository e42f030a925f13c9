"""The fixed-order H-infinity NLP in CasADi (exact derivatives) solved by IPOPT.

Decision variables: the scaled controller coordinates theta_h
(:mod:`.params`; theta = scale * theta_h) and the level
t = gamma^2 / gamma_ref^2. Problem::

    minimize    t + rho |theta_h - theta_h,c|^2                    (rho: 1e-5 ... 1e-1)
    subject to  t I - T^(j w_i)^H T^(j w_i) >= 0   for every sample w_i   (performance)
                t I - T^(inf)' T^(inf)       >= 0
                alpha(theta) = max_i Re l_i(A_cl) + 1e-7 |l_i| <= 0       (stability)
                Jury inequalities of every section (optional pole bound)

T^ = T / gamma_ref, T = G11 + G12 K (I - G22 K)^-1 G21 from the plant's
precomputed frequency response. Each matrix inequality is written through
*all* principal minors of the small Hermitian matrix (min(m1, p1) square): an
exact, smooth description of positive semidefiniteness (leading minors alone
admit spurious points). The per-sample function is one SX function mapped over
the samples (inlining all samples into one SX function gives the same cost
per IPOPT iteration but takes 3x longer to build), so the solver is built once
per structure. Re-solves after a refinement use a second, warm-started solver
(:data:`WARM_OPTIONS`, built on first use).

**Stability inside the problem.** alpha is evaluated exactly at every IPOPT
iterate by a CasADi callback (LAPACK eigenvalues of the closed-loop A of the
loop realization; gradient from left/right eigenvectors). Outside the stable
domain the callback returns NaN, which IPOPT treats as an evaluation error
and answers by cutting the step back: from a stable start *no iterate is ever
unstable*. (A frequency-sampled problem alone has unstable minimizers: the
sampled response of an unstable loop can be smaller; ``tests`` show one.) The
bounded-real-lemma alternative with factored Lyapunov and slack matrices
(X = L L' + eps I, -M = S S' + eps I) was implemented first and dropped: on the
paper's plant (loop poles from 0.02 to 800 rad/s scaled, an actuator mode with
2 % damping) its Jacobians were 1e3 times larger than the performance rows,
IPOPT needed hundreds of iterations or failed, and each iteration of an
order-8 design cost 30 ms.

All plant data are NLP parameters, so one compiled solver serves every
restart, every refinement of the sample set and every plant of the same
dimensions (module-level cache).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..._lru import LRUCache
from .goals import (
    ACT_FIELDS,
    EPS_K,
    RS_SLOT,
    WELL_POSED,
    GoalSpec,
    controller_stability_rows,
    damping_row,
    limit_rows,
    passivity_rows,
    robust_rows,
)
from .params import SectionStructure, freq_response, pole_constraints, realization

__all__ = ["NLPKey", "FixedOrderNLP", "get_nlp", "validate_ipopt_options", "IPOPT_DEFAULTS",
           "EPS_REL", "MINORS_MAX_M", "SIGMA_IPOPT", "uses_sigma_rows"]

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
#: the performance rows of min(m1, p1) <= MINORS_MAX_M are principal minors (exact
#: derivatives of every order); larger channels use sigma_max by SVD (:class:`_SigmaMaxSq`)
MINORS_MAX_M = 2
#: IPOPT defaults (under the user's options) when the sigma_max rows are used
SIGMA_IPOPT: dict = {}
#: relative damping demanded of every closed-loop pole: Re p <= -EPS_REL |p|
EPS_REL = 1e-7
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


class _SpectralAbscissa(ca.Callback):
    """CasADi callback: alpha(theta_h, q) = max_i (Re l_i + EPS_REL |l_i|).

    l_i are the eigenvalues of the closed-loop A (loop realization with K),
    computed by LAPACK at every call. The Jacobian comes from the left and
    right eigenvectors of the maximizing eigenvalue (d l = w^H dA v / w^H v);
    its own derivative is reported as zero (the constraint is inactive at a
    strictly stable optimum, where its multiplier vanishes).

    Parameters
    ----------
    name : str
        CasADi function name.
    fA, fJ : casadi.Function
        (theta_h, q) -> closed-loop A, and -> d vec(A) / d theta_h.
    nt, nq : int
        Sizes of theta_h and of the parameter slice q.
    jac : bool
        Build the Jacobian callback (inputs theta_h, q, the nominal output;
        outputs d alpha / d theta_h, d alpha / d q) instead of alpha itself.
    """

    def __init__(self, name, fA, fJ, nt, nq, jac=False, eps_rel=EPS_REL, memo=None):
        ca.Callback.__init__(self)
        self.fA, self.fJ, self.nt, self.nq, self.jac = fA, fJ, nt, nq, jac
        self.eps_rel = eps_rel
        # the last point's decomposition, shared with the Jacobian callback: IPOPT asks for
        # alpha, its Jacobian and the Hessian's pattern at the same iterate
        self.memo = {"key": None, "val": None} if memo is None else memo
        # CasADi holds callbacks by raw pointer: the Jacobian callback must stay referenced
        self._refs = []
        self.construct(name, {})

    def get_n_in(self):
        return 3 if self.jac else 2

    def get_n_out(self):
        return 2 if self.jac else 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense([self.nt, self.nq, 1][i], 1)

    def get_sparsity_out(self, i):
        if not self.jac:
            return ca.Sparsity.dense(1, 1)
        return ca.Sparsity.dense(1, self.nt if i == 0 else self.nq)

    def eig(self, th, q):
        """Eigen-decomposition of the closed-loop A: (lam, V, index of alpha, alpha)."""
        th_a = np.asarray(th, dtype=float)
        q_a = np.asarray(q, dtype=float)
        key = (th_a.tobytes(), q_a.tobytes())
        if self.memo["key"] != key:
            A = np.asarray(self.fA(th_a, q_a), dtype=float)
            lam, V = np.linalg.eig(A)
            c = lam.real + self.eps_rel * np.abs(lam)
            i = int(np.argmax(c))
            self.memo["val"] = (lam, V, i, float(c[i]))
            self.memo["key"] = key
        return self.memo["val"]

    def gradient(self, th, q, lam, V, i):
        """d alpha / d theta_h (1-D) at the eigenvalue ``lam[i]``; ``None`` if V is singular."""
        try:
            w = np.linalg.solve(V.T, np.eye(V.shape[0])[:, i])  # row i of V^-1
        except np.linalg.LinAlgError:
            return None
        J = np.asarray(self.fJ(th, q), dtype=float)             # d vec(A) / d theta_h
        # d l / d theta_k = w^T (dA_k) v with vec column-major: dA_k[r, c] = J[c * n + r, k]
        outer = np.outer(w, V[:, i])                            # (r, c) -> w_r v_c
        dl = outer.reshape(-1, order="F") @ J
        li = lam[i]
        return dl.real + self.eps_rel * (np.conj(li) * dl).real / max(abs(li), 1e-300)

    def eval(self, arg):
        th, q = arg[0], arg[1]
        lam, V, i, c = self.eig(th, q)
        if c >= 0 or not np.isfinite(c):
            # outside the domain: IPOPT treats NaN as an evaluation error and cuts the step
            # back, so no iterate after a stable start is ever unstable
            if not self.jac:
                return [np.nan]
            return [np.full((1, self.nt), np.nan), np.zeros((1, self.nq))]
        if not self.jac:
            return [c]
        dc = self.gradient(th, q, lam, V, i)
        if dc is None:
            return [np.zeros((1, self.nt)), np.zeros((1, self.nq))]
        return [dc.reshape(1, -1), np.zeros((1, self.nq))]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        if not self.jac:
            cb = _SpectralAbscissa(name, self.fA, self.fJ, self.nt, self.nq, jac=True,
                                   eps_rel=self.eps_rel, memo=self.memo)
            self._refs.append(cb)
            return cb
        ins = []
        for i, nm in enumerate(inames):
            sp = self.sparsity_in(i) if i < self.get_n_in() else \
                self.sparsity_out(i - self.get_n_in())
            ins.append(ca.MX.sym(nm, sp))
        outs = []
        for o in range(self.get_n_out()):
            for i in range(self.get_n_in()):
                r, c = self.sparsity_out(o).numel(), self.sparsity_in(i).numel()
                # d^2 alpha / d theta_h^2 is reported as a dense zero block (the Hessian's
                # pattern); the blocks of the parameters q (nq ~ n^2: 17000 for COMPleib
                # HF1) are structural zeros: a dense one cost 11 s to build and 0.4 s per
                # IPOPT iteration
                dense = o == 0 and i == 0
                outs.append(ca.MX.zeros(r, c) if dense else ca.MX(r, c))
        return ca.Function(name, ins, outs, inames, onames)


def _sigma_hessian(U, S, Vh, floor: float = 1e-8) -> np.ndarray:
    """Hessians of sigma_max(T_k)^2 in the coordinates [vec Re T; vec Im T] (column-major).

    ``U, S, Vh``: the full SVDs of the n matrices T_k (p x m), stacked. With
    T = sum_j s_j u_j v_j^H and a simple s_1, the second-order term of
    s_1(T + E)^2 is ||E v_1||^2 + sum_{j >= 2} |s_j u_j^H E v_1 + s_1 conj(u_1^H E v_j)|^2
    / (s_1^2 - s_j^2) (eigenvalue perturbation of T^H T): a sum of squares of
    real-linear functionals r(E), so the Hessian 2 Re(R^H W R) is positive
    semidefinite. The gaps s_1^2 - s_j^2 are floored at ``floor * s_1^2`` (a
    multiple s_1 is a kink). Returns an (n, 2 p m, 2 p m) array.
    """
    n, p, m = U.shape[0], U.shape[1], Vh.shape[1]
    pm = p * m
    s1 = S[:, 0]
    u1, v1 = U[:, :, 0], Vh[:, 0, :].conj()

    def vec(M):   # (..., p, m) -> (..., p m), column-major
        return np.swapaxes(M, -1, -2).reshape(M.shape[:-2] + (pm,))

    def rows(c):  # a^H E b = c . (vec Er + j vec Ei)
        return np.concatenate([c, 1j * c], axis=-1)

    eye = np.eye(p)
    # ||E v1||^2: the functionals e_i^H E v1
    R1 = rows(vec(eye[None, :, :, None] * v1[:, None, None, :]))           # (n, p, 2pm)
    W1 = np.ones((n, p))
    Vr = Vh[:, 1:, :].conj()                                               # (n, m-1, m)
    R2 = s1[:, None, None] * rows(vec(u1.conj()[:, None, :, None] * Vr[:, :, None, :])).conj()
    q = min(p, m)
    if q > 1:
        sj = S[:, 1:q]                                                     # (n, q-1)
        Uj = U[:, :, 1:q]                                                  # (n, p, q-1)
        RB = rows(vec(np.swapaxes(Uj.conj(), 1, 2)[:, :, :, None] * v1[:, None, None, :]))
        R2[:, :q - 1] += sj[:, :, None] * RB
    sj_all = np.zeros((n, m - 1))
    sj_all[:, :q - 1] = S[:, 1:q]
    gap = np.maximum(s1[:, None] ** 2 - sj_all ** 2, floor * np.maximum(s1[:, None] ** 2,
                                                                        1e-300))
    R = np.concatenate([R1, R2], axis=1)
    W = np.concatenate([W1, 1.0 / gap], axis=1)
    RW = np.swapaxes(R.conj(), 1, 2) * W[:, None, :]
    return 2.0 * (RW @ R).real


def _sigma_hessian_pullback(U, S, Vh, Kr, floor: float = 1e-8) -> np.ndarray:
    """:func:`_sigma_hessian` composed with a real-linear map e -> dT (e real).

    ``Kr[k, j, i, :]`` = d dT_k[i, j] / d e. The functionals of :func:`_sigma_hessian`
    become rows of length e.size: the cost is that of the rows, not of the
    (2 p m)^2 Hessian in T. Returns an (n, ne, ne) array.
    """
    n, p, m = U.shape[0], U.shape[1], Vh.shape[1]
    s1 = S[:, 0]
    u1, v1 = U[:, :, 0], Vh[:, 0, :].conj()
    # two-operand contractions (a three-operand einsum loops over every index at once:
    # 20 ms per call for COMPleib AC13, p = m = 28)
    R1 = np.einsum("kj,kjit->kit", v1, Kr)                               # e_i^H dT v1
    Vr = Vh[:, 1:, :].conj()                                             # (n, m-1, m)
    uK = np.einsum("ki,kjit->kjt", u1.conj(), Kr)                        # u1^H dT e_j
    R2 = s1[:, None, None] * np.einsum("kqj,kjt->kqt", Vr, uK).conj()
    q = min(p, m)
    if q > 1:
        Uj = U[:, :, 1:q]
        R2[:, :q - 1] += S[:, 1:q, None] * np.einsum("kiq,kit->kqt", Uj.conj(), R1)
    sj = np.zeros((n, m - 1))
    sj[:, :q - 1] = S[:, 1:q]
    gap = np.maximum(s1[:, None] ** 2 - sj ** 2, floor * np.maximum(s1[:, None] ** 2, 1e-300))
    R = np.concatenate([R1, R2], axis=1)
    W = np.concatenate([np.ones((n, p)), 1.0 / gap], axis=1)
    RW = np.swapaxes(R.conj(), 1, 2) * W[:, None, :]
    return 2.0 * (RW @ R).real



def _zero_jacobian(cb, name, inames, onames):
    """The Jacobian past a callback's last exact level: structural zeros of the right shapes.

    IPOPT never asks for it (the exact Hessian is the level-2 Jacobian); CasADi needs
    a function with the Jacobian's signature when it builds the derivative graph.
    """
    n_in = cb.get_n_in()
    ins = [ca.MX.sym(nm, cb.sparsity_in(i) if i < n_in else cb.sparsity_out(i - n_in))
           for i, nm in enumerate(inames)]
    outs = [ca.MX(cb.sparsity_out(o).numel(), cb.sparsity_in(i).numel())
            for o in range(cb.get_n_out()) for i in range(n_in)]
    return ca.Function(name, ins, outs, inames, onames)

class _SigmaMaxSq(ca.Callback):
    """CasADi callback: sigma_max(T_k)^2 of n complex p x m matrices T_k (batched SVD).

    The performance rows when min(p, m) > MINORS_MAX_M (where the number of
    principal minors, 2^m - 1 determinants of size up to m, explodes). Input:
    Re and Im of [T_1, ..., T_n] (p x m n, the horzcat a mapped function
    returns); output: the column of sigma_max(T_k)^2. First and second
    derivatives are exact where sigma_max is simple: d sigma^2 = 2 sigma
    Re(u^H dT v) with the leading singular vectors u, v, and the Hessian of
    :func:`_sigma_hessian` (positive semidefinite); third derivatives are
    reported as zero. Both are declared block-diagonal (sample k depends on T_k
    only). The cost per evaluation is one batched SVD of the small closed-loop
    matrices: it scales with the channel sizes and the number of samples, not
    with the plant order (the plant's response is precomputed).

    Parameters
    ----------
    name : str
        CasADi function name.
    p, m, n : int
        Shape of each T_k and number of samples.
    level : int
        0: the values; 1: their Jacobian (inputs Tr, Ti, the nominal output;
        outputs d / d vec(Tr), d / d vec(Ti)); 2: the Jacobian of level 1.
    """

    def __init__(self, name, p, m, n, level=0):
        ca.Callback.__init__(self)
        self.p, self.m, self.n, self.level = p, m, n, level
        pm = p * m
        k = np.repeat(np.arange(n), pm)
        c = np.arange(pm * n)
        self._sp_jac = ca.Sparsity.triplet(n, pm * n, k.tolist(), c.tolist())
        # level 2: row (k + c n) of vec(J), column c'; c, c' in the block of sample k; the
        # column-major order of its nonzeros is that of the blocks' column-major order
        kk = np.repeat(np.arange(n), pm * pm)
        jl = np.tile(np.arange(pm), n * pm)                  # row-block index (fast)
        jc = np.tile(np.repeat(np.arange(pm), pm), n)        # column-block index
        rows = kk + (kk * pm + jl) * n
        cols = kk * pm + jc
        self._sp_hess = ca.Sparsity.triplet(n * pm * n, pm * n, rows.tolist(), cols.tolist())
        self._refs = []
        self.construct(name, {})

    def get_n_in(self):
        return (2, 3, 5)[self.level]

    def get_n_out(self):
        return (1, 2, 6)[self.level]

    def get_sparsity_in(self, i):
        if i < 2:
            return ca.Sparsity.dense(self.p, self.m * self.n)
        return ca.Sparsity.dense(self.n, 1) if i == 2 else self._sp_jac

    def get_sparsity_out(self, i):
        if self.level == 0:
            return ca.Sparsity.dense(self.n, 1)
        if self.level == 1:
            return self._sp_jac
        if i % 3 == 2:
            return ca.Sparsity(self.n * self.p * self.m * self.n, self.n)
        return self._sp_hess

    def _svd(self, arg, full):
        p, m, n = self.p, self.m, self.n
        Tr = np.asarray(arg[0], dtype=float).reshape(p, m, n, order="F")
        Ti = np.asarray(arg[1], dtype=float).reshape(p, m, n, order="F")
        T = np.transpose(Tr + 1j * Ti, (2, 0, 1))            # (n, p, m)
        if not np.all(np.isfinite(T)):
            return T, None
        return T, np.linalg.svd(T, full_matrices=full)

    def eval(self, arg):
        T, usv = self._svd(arg, self.level == 2)
        if usv is None:
            return _nan_outputs(self)
        U, S, Vh = usv
        s = S[:, 0]
        if self.level == 0:
            return [s * s]
        if self.level == 1:
            # G_k[i, j] = 2 s conj(u_i) v_j, nonzeros in vec (column-major) order per sample
            G = 2.0 * s[:, None, None] * U[:, :, 0].conj()[:, :, None] * Vh[:, 0, :].conj()[
                :, None, :]
            Gv = np.transpose(G, (0, 2, 1)).reshape(-1)
            return [ca.DM(self._sp_jac, Gv.real.tolist()),
                    ca.DM(self._sp_jac, (-Gv.imag).tolist())]
        pm = self.p * self.m
        blocks = _sigma_hessian(U, S, Vh)
        out = []
        a, b = slice(0, pm), slice(pm, None)
        for sl in ((a, a), (a, b), None, (b, a), (b, b), None):
            if sl is None:
                out.append(ca.DM(self.get_sparsity_out(2), 0.0))
                continue
            rr, cc = sl
            nz = np.swapaxes(blocks[:, rr, cc], 1, 2).reshape(-1)
            out.append(ca.DM(self._sp_hess, nz.tolist()))
        return out

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        if self.level < 2:
            cb = _SigmaMaxSq(name, self.p, self.m, self.n, level=self.level + 1)
            self._refs.append(cb)
            return cb
        return _zero_jacobian(self, name, inames, onames)


def _nan_outputs(cb) -> list:
    """NaN in every output of callback ``cb``: IPOPT then rejects the trial point."""
    return [ca.DM(cb.get_sparsity_out(i), np.nan) for i in range(cb.get_n_out())]


def _loop_svd(G11, G12, G21, G22, K):
    """(M, R, T, svd of T) per sample: M = (I - G22 K)^-1, R = M G21, T = G11 + G12 K R.

    The SVD is ``None`` when T has a non-finite entry (a singular I - G22 K).
    """
    M = np.linalg.inv(np.eye(G22.shape[-2])[None] - G22 @ K)
    R = M @ G21
    T = G11 + G12 @ K @ R
    return M, R, T, (np.linalg.svd(T, full_matrices=True) if np.all(np.isfinite(T)) else None)


class _StaticSigma(ca.Callback):
    """CasADi callback: sigma_max(T(j w_k))^2 of a static gain K = D_K at n samples.

    The performance rows of a static gain on a large channel (min(m1, p1) >
    MINORS_MAX_M), in the controller's own coordinates: with M = (I - G22 K)^-1,
    T = G11 + G12 K M G21, and a perturbation E of K,
    T(K + E) = T + L E R + L E N E R + O(E^3) with L = G12 (I + K M G22),
    R = M G21, N = M G22. So the gradient is 2 s Re(conj(a) b^T) with
    a = L^H u, b = R v (u, v the leading singular vectors), and the Hessian is
    that of 2 s Re(a^H E N E b) plus the positive semidefinite second-order term
    of sigma^2 (:func:`_sigma_hessian`) composed with E -> L E R. Its cost per
    sample is O(p1 m1 min(p1, m1) + (nu ny)^2 (p1 + m1)): it scales with the
    plant's channels and the number of controller coordinates, never with a
    Jacobian of every entry of T (which a chain through T costs).

    Input: theta_h (nt = nu ny, row-major D_K / scale); output: the n values.
    The sample data (scale and the slots of the NLP's parameter vector) are set
    by :meth:`set_data` before each solve (:meth:`FixedOrderNLP.solve`), not
    passed as a CasADi input: converting them at every evaluation cost more than
    the evaluation. The decomposition of the last theta_h is shared by the three
    derivative levels.
    """

    def __init__(self, name, dims, nslots, nsp, level=0, shared=None, nt=None):
        ca.Callback.__init__(self)
        self.dims, self.n, self.nsp, self.level = dims, nslots, nsp, level
        p1, m1, nu, ny = dims
        self.nt = nu * ny if nt is None else nt    # set before construct() asks the sparsity
        self.shared = {"data": None, "key": None, "val": None} if shared is None else shared
        self._refs = []
        self.construct(name, {})

    def set_data(self, scale, slots):
        """The scale of theta and the (nsp * n) slot parameters of the next solve."""
        scale = np.asarray(scale, dtype=float).ravel()
        self.shared["data"] = (scale, self._blocks(scale, slots))
        self.shared["key"] = None

    def get_n_in(self):
        return (1, 2, 3)[self.level]

    def get_n_out(self):
        return (1, 1, 2)[self.level]

    def get_sparsity_in(self, i):
        n, nt = self.n, self.nt
        return [ca.Sparsity.dense(nt, 1), ca.Sparsity.dense(n, 1), ca.Sparsity.dense(n, nt)][i]

    def get_sparsity_out(self, i):
        n, nt = self.n, self.nt
        if self.level == 0:
            return ca.Sparsity.dense(n, 1)
        if self.level == 1:
            return ca.Sparsity.dense(n, nt)
        return ca.Sparsity.dense(n * nt, nt) if i == 0 else ca.Sparsity(n * nt, n)

    def _blocks(self, scale, slots):
        p1, m1, nu, ny = self.dims
        S = np.asarray(slots, dtype=float).reshape(self.n, self.nsp)
        out, pos = [], 1
        for a, b in ((p1, m1), (p1, nu), (ny, m1), (ny, nu)):
            re = S[:, pos:pos + a * b].reshape(self.n, b, a).transpose(0, 2, 1)
            pos += a * b
            im = S[:, pos:pos + a * b].reshape(self.n, b, a).transpose(0, 2, 1)
            pos += a * b
            out.append(re + 1j * im)
        return out

    def _decompose(self, th):
        """:meth:`_compute` at theta_h, cached for the last theta_h (shared by all levels)."""
        sh = self.shared
        key = th.tobytes()
        if sh["key"] != key:
            if sh["data"] is None:
                raise RuntimeError(f"{type(self).__name__}: set_data() was not called "
                                   "before the solve")
            sh["val"] = self._compute(th, sh["data"])
            sh["key"] = key
        return sh["val"]

    def _compute(self, th, data):
        """(K, M, R, T, U, S, Vh) at theta_h."""
        scale, (G11, G12, G21, G22) = data
        p1, m1, nu, ny = self.dims
        K = (scale * th).reshape(nu, ny)
        return (K, *_loop_svd(G11, G12, G21, G22, K))

    def _top(self, arg):
        """theta_h, its decomposition and sigma_max per sample (``None``: T not finite)."""
        th = np.asarray(arg[0], dtype=float).ravel()
        dec = self._decompose(th)
        if dec[4] is None:
            return None
        return th, dec, dec[4][1][:, 0]

    def _directions(self, dec):
        """(L, a, b): L = G12 (I + K M G22), a = L^H u1, b = R v1 (top singular pair)."""
        K, M, R = dec[:3]
        U, _, Vh = dec[4]
        _G11, G12, _G21, G22 = self.shared["data"][1]
        L = G12 + G12 @ K @ M @ G22
        a = np.einsum("kpr,kp->kr", L.conj(), U[:, :, 0])
        b = np.einsum("kcm,km->kc", R, Vh[:, 0, :].conj())
        return L, a, b

    def eval(self, arg):
        top = self._top(arg)
        if top is None:
            return _nan_outputs(self)
        th, dec, s = top
        if self.level == 0:
            return [s * s]
        K, M, R, T, (U, S, Vh) = dec
        p1, m1, nu, ny = self.dims
        n, nt = self.n, self.nt
        scale, (G11, G12, G21, G22) = self.shared["data"]
        L, a, b = self._directions(dec)
        G = 2.0 * s[:, None, None] * (a.conj()[:, :, None] * b[:, None, :]).real
        J = G.reshape(n, nt) * scale[None, :]
        if self.level == 1:
            return [J]
        N = M @ G22                                           # (n, ny, nu)
        # 2 s Re(a^H E N E b): e^T Q e with Q[(r,c),(r',c')] = conj(a_r) N[c,r'] b[c']
        Q = (a.conj()[:, :, None, None, None] * N[:, None, :, :, None]
             * b[:, None, None, None, :]).reshape(n, nt, nt)
        H1 = 2.0 * s[:, None, None] * (Q + np.swapaxes(Q, 1, 2)).real
        # second-order term of sigma^2 composed with E -> L E R (E real): the T-space
        # Hessian on [vec Re dT; vec Im dT] pulled back by d vec(dT) / d vec(E)
        # dT[i, j] = sum_(r,c) L[i, r] R[c, j] E[r, c]: Kr[k, j, i, (r, c)]
        Kr = np.einsum("kcm,kpr->kmprc", R, L).reshape(n, m1, p1, nt)
        H2 = _sigma_hessian_pullback(U, S, Vh, Kr)
        H = (H1 + H2) * scale[None, :, None] * scale[None, None, :]
        # rows of vec(J) (n x nt, column-major): (k, j) -> k + j n; columns theta_h
        Hv = np.transpose(H, (2, 0, 1)).reshape(n * nt, nt)   # [j * n + k, l] = H[k, j, l]
        return [Hv, ca.DM(self.get_sparsity_out(1), 0.0)]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        if self.level < 2:
            cb = _StaticSigma(name, self.dims, self.n, self.nsp, level=self.level + 1,
                              shared=self.shared)
            self._refs.append(cb)
            return cb
        return _zero_jacobian(self, name, inames, onames)


class _DirectSigma(_StaticSigma):
    """CasADi callback: sigma_max(T(j w_k))^2 of a dynamic MIMO controller at n samples.

    The performance rows of a controller with k > 0 states and nu ny > 1, in the
    controller's own coordinates theta_h (:class:`_StaticSigma` is the case k = 0):
    with K(j w) = K(theta) and its first and second derivatives K_i, K_ij (one
    SX function of the section coordinates at one frequency, mapped over the
    samples: 2 nu ny entries, never the p1 m1 entries of T),

    * gradient: 2 s Re(a^H K_i b), a = L^H u, b = R v (as for a static gain);
    * Hessian: 2 s Re(a^H (K_i N K_j + K_j N K_i) b) (the loop's second-order
      term) + 2 s Re(a^H K_ij b) (the controller's curvature, a weighted SX
      Hessian) + the positive semidefinite second-order term of sigma^2 pulled
      back through theta -> L K_i R.

    The cost per sample is O(p1 m1 min(p1, m1) + nu ny nt (p1 + m1) + nt^2 (nu + ny)):
    it scales with the channels and the controller's coordinates, not with a
    Jacobian of every entry of T.
    """

    def __init__(self, name, dims, nslots, nsp, nt, fK, fKH, level=0, shared=None):
        self.fK, self.fKH = fK, fKH
        _StaticSigma.__init__(self, name, dims, nslots, nsp, level=level, shared=shared, nt=nt)

    def set_data(self, scale, slots, omega=None, beta=None):
        """As :meth:`_StaticSigma.set_data`, plus the sections' omega and beta."""
        scale = np.asarray(scale, dtype=float).ravel()
        S = np.asarray(slots, dtype=float).reshape(self.n, self.nsp)
        self.shared["data"] = (scale, self._blocks(scale, slots),
                               (ca.DM(scale), ca.DM(np.asarray(omega, float)),
                                ca.DM(np.asarray(beta, float)), ca.DM(S[:, 0]).T))
        self.shared["key"] = None

    def _compute(self, th, data):
        """(K, M, R, T, usv, dK) at theta_h."""
        scale, (G11, G12, G21, G22), (pS, pw, pb, wrow) = data
        p1, m1, nu, ny = self.dims
        n, nt, nk = self.n, self.nt, nu * ny
        kv, jk = self.fK(ca.DM(th), pS, pw, pb, wrow)
        kv = np.asarray(kv)                                     # (2 nk, n)
        K = (kv[:nk] + 1j * kv[nk:]).T.reshape(n, nu, ny)
        jk = np.asarray(jk).reshape(2 * nk, n, nt)              # horzcat of (2 nk, nt)
        dK = np.transpose(jk[:nk] + 1j * jk[nk:], (1, 0, 2)).reshape(n, nu, ny, nt)
        return (K, *_loop_svd(G11, G12, G21, G22, K), dK)

    def eval(self, arg):
        top = self._top(arg)
        if top is None:
            return _nan_outputs(self)
        th, dec, s = top
        if self.level == 0:
            return [s * s]
        K, M, R, T, (U, S, Vh), dK = dec
        p1, m1, nu, ny = self.dims
        n, nt = self.n, self.nt
        scale, (G11, G12, G21, G22), (pS, pw, pb, wrow) = self.shared["data"]
        L, a, b = self._directions(dec)
        g = a.conj()[:, :, None] * b[:, None, :]              # (n, nu, ny)
        J = 2.0 * s[:, None] * np.einsum("krc,krcl->kl", g, dK).real
        if self.level == 1:
            return [J]
        N = M @ G22                                           # (n, ny, nu)
        x = np.einsum("kr,krcl->kcl", a.conj(), dK)           # a^H K_i   (n, ny, nt)
        y = np.einsum("krcl,kc->krl", dK, b)                  # K_j b     (n, nu, nt)
        Q = np.einsum("kcl,kcr,krm->klm", x, N, y)
        H1 = 2.0 * s[:, None, None] * (Q + np.swapaxes(Q, 1, 2)).real
        gs = (2.0 * s[:, None] * g.reshape(n, nu * ny)).T     # (nk, n)
        cw = ca.DM(np.concatenate([gs.real, -gs.imag], axis=0))
        H3 = np.asarray(self.fKH(ca.DM(th), pS, pw, pb, wrow, cw)).reshape(nt, n, nt)
        H3 = np.transpose(H3, (1, 0, 2))
        Kr = np.einsum("kpr,krml->kmpl", L, np.einsum("krcl,kcm->krml", dK, R))
        H2 = _sigma_hessian_pullback(U, S, Vh, Kr)
        H = H1 + H2 + H3
        Hv = np.transpose(H, (2, 0, 1)).reshape(n * nt, nt)
        return [Hv, ca.DM(self.get_sparsity_out(1), 0.0)]

    def get_jacobian(self, name, inames, onames, opts):
        if self.level < 2:
            cb = _DirectSigma(name, self.dims, self.n, self.nsp, self.nt, self.fK, self.fKH,
                              level=self.level + 1, shared=self.shared)
            self._refs.append(cb)
            return cb
        return _StaticSigma.get_jacobian(self, name, inames, onames, opts)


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
        # m <= MINORS_MAX_M: principal minors (exact, smooth, exact Hessian); larger: the
        # sigma_max callback (the number of minors is 2^m - 1, each a det of size <= m)
        self.perf = "minors" if self.m <= MINORS_MAX_M else "sigma"
        self._sig = []     # the sigma_max callbacks (CasADi holds them by raw pointer)
        self._static = None    # the static-gain callback, whose data solve() sets
        self._static_inf = None    # ... and that of the infinite-frequency row
        # MIMO controllers (nu ny > 1): sigma_max^2 by a callback in the controller's own
        # coordinates (:class:`_StaticSigma`, :class:`_DirectSigma`), whose cost per sample
        # does not grow with a symbolic complex solve of size ny (25 ms per IPOPT iteration
        # for COMPleib AC8's principal minors, ny = 5) or with a chain through T's entries
        self.direct = nu * ny > 1 and key.goals.hinf is not None
        if self.direct:
            self.nper = 1
            f_T = None
            if st.order:
                wsym = SX.sym("w_k")
                Kre, Kim = freq_response(st, theta, wl, bl, wsym, zeros=SX.zeros)
                kvec = ca.vertcat(ca.vec(Kre.T), ca.vec(Kim.T))
                cw = SX.sym("cw", kvec.shape[0])
                fK1 = ca.Function("K_jw", [th, pS, pw, pb, wsym],
                                  [kvec, ca.jacobian(kvec, th)])
                fKH1 = ca.Function("K_hess", [th, pS, pw, pb, wsym, cw],
                                   [ca.hessian(ca.dot(cw, kvec), th)[0]])
                self._kfun = (fK1.map(key.nslots, "serial"), fKH1.map(key.nslots, "serial"))
        elif self.perf == "minors":
            f_slot = ca.Function("slot_minors", [th, ts, pS, pw, pb, ps],
                                 [ca.vertcat(*self._minors(T, ts))])
            self.nper = f_slot.size1_out(0)
        else:
            f_T = ca.Function("slot_T", [th, pS, pw, pb, ps], [T[0], T[1]])
            self.nper = 1
        # infinite frequency
        pD22 = SX.sym("D22", ny, nu)
        pD11 = SX.sym("D11n", p1, m1)
        pD12 = SX.sym("D12n", p1, nu)
        pD21 = SX.sym("D21", ny, m1)
        Ak, Bk, Ck, Dk = realization(st, theta, wl, bl, zeros=SX.zeros)
        Einf = _inv_real(SX.eye(ny) - pD22 @ Dk)
        Tinf = pD11 + pD12 @ Dk @ Einf @ pD21
        inf_args = [th, ts, pS, pw, pb, pD11, pD12, pD21, pD22]
        if self.perf == "minors":
            f_inf = ca.Function("inf_minors", inf_args,
                                [ca.vertcat(*self._minors((Tinf, SX.zeros(p1, m1)), ts))])
        else:
            f_Tinf = ca.Function("inf_T", [a for i, a in enumerate(inf_args) if i != 1],
                                 [Tinf, SX.zeros(p1, m1)])
            f_inf = self._sigma_rows(f_Tinf, inf_args, 1, 1)
        # closed-loop stability of the loop realization (the spectral-abscissa callback)
        self._stab = self._stability_callback("spectral_abscissa", st, th, theta, wl, bl, pS,
                                              pw, pb, n22, nu, ny, nt,
                                              eps_rel=max(EPS_REL, key.goals.min_damping))
        self.nq = self._stab.nq
        # pole bound
        pr = SX.sym("invrho_sec", ns)
        pc = pole_constraints(st, theta, [pr[j] for j in range(ns)])
        f_pole = ca.Function("poles", [th, pS, pr], [ca.vertcat(*[e for e, _, _ in pc])
                                                      if pc else SX.zeros(0, 1)])
        goals = key.goals
        self.goals = goals
        rows = self._goal_functions(st, th, pS, pw, pb, theta, wl, bl, n22, nu, ny, nt)
        self._rows = rows   # keeps the callbacks alive as long as the solver
        # ---------------------------------------------------------------- parameters
        self.sizes_p = [("scale", nt), ("omega", ns), ("beta", ns),
                        ("A22", n22 * n22), ("B22", n22 * nu), ("C22", ny * n22),
                        ("D22", ny * nu), ("invrho", ns), ("D11n", p1 * m1),
                        ("D12n", p1 * nu), ("D21", ny * m1), ("slots", nsp * key.nslots),
                        ("center", nt), ("prox", 1)]
        if rows:
            self.sizes_p += [("act", len(ACT_FIELDS)), ("pas", goals.n_pas), ("beta_fix", 1),
                             ("dmp", 3 * goals.n_dmp), ("d_fix", 1), ("tmax", 1),
                             ("rs", goals.n_rs * RS_SLOT), ("rs_margin", 1)]
        self.np = sum(n for _, n in self.sizes_p)

        def split(p):
            P, o = {}, 0
            for name, n in self.sizes_p:
                P[name] = p[o:o + n]
                o += n
            return P

        n_inf = f_inf.size1_out(0)
        # ---------------------------------------------------------------- MX problem
        MX = ca.MX
        n_phi = goals.n_rs
        x = MX.sym("x", nt + n_phi + 1)    # [theta_h; phi (robust-stability angles); tau]
        p = MX.sym("p", self.np)
        P = split(p)
        xth = x[:nt]
        xphi = x[nt:nt + n_phi]
        xt = x[-1]
        g_stab = self._stab(xth, p[:self.nq])
        blocks = [("stab", g_stab, -np.inf, 0.0)]
        if goals.hinf is not None:
            t_h = xt if goals.hinf == "objective" else P["tmax"][0]
            slots = ca.reshape(P["slots"], nsp, key.nslots)
            if self.direct and st.order:
                cb = _DirectSigma("direct_sigma", (p1, m1, nu, ny), key.nslots, nsp, nt,
                                  *self._kfun)
                self._sig.append(cb)
                self._static = cb
                g_slots = t_h - cb(xth)
            elif self.perf == "minors" and not self.direct:
                F = f_slot.map(key.nslots, "serial")
                g_slots = F(xth, t_h, P["scale"], P["omega"], P["beta"], slots)
            elif st.order == 0:
                cb = _StaticSigma("static_sigma", (p1, m1, nu, ny), key.nslots, nsp)
                self._sig.append(cb)
                self._static = cb
                g_slots = t_h - cb(xth)
            else:
                Tr, Ti = f_T.map(key.nslots, "serial")(xth, P["scale"], P["omega"], P["beta"],
                                                       slots)
                g_slots = t_h - self._sigma_cb(p1, m1, key.nslots)(Tr, Ti)
            if self.direct and self.perf == "sigma" and not st.strictly_proper:
                # T(inf) = D11 + D12 D_K (I - D22 D_K)^-1 D21 depends on D_K only (the last
                # nu ny coordinates): the static-gain callback with one slot. Through T's
                # entries its Hessian is (2 p1 m1)^2 numbers per evaluation: 2.4e6 for
                # COMPleib AC13 (p1 = m1 = 28), 50 of its 84 s
                cb_inf = _StaticSigma("static_sigma_inf", (p1, m1, nu, ny), 1, nsp)
                self._sig.append(cb_inf)
                self._static_inf = cb_inf
                g_inf = t_h - cb_inf(xth[nt - nu * ny:])
            else:
                g_inf = f_inf(xth, t_h, P["scale"], P["omega"], P["beta"],
                              ca.reshape(P["D11n"], p1, m1), ca.reshape(P["D12n"], p1, nu),
                              ca.reshape(P["D21"], ny, m1), ca.reshape(P["D22"], ny, nu))
            blocks += [("samples", ca.vec(g_slots), 0.0, np.inf), ("inf", g_inf, 0.0, np.inf)]
        else:
            n_inf = 0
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
            self.slices["samples"] = slice(1, 1)
            self.slices["inf"] = slice(1, 1)
        self.lbg = np.asarray(lbg, dtype=float)
        self.ubg = np.asarray(ubg, dtype=float)
        self.nx = x.shape[0]
        self.ntheta = nt
        opts = {"print_time": False, "error_on_fail": False, "show_eval_warnings": False}
        for kk, vv in key.ipopt:
            opts["ipopt." + kk] = vv
        # proximal term: pole-zero pairs and redundant sections have flat directions; a
        # small pull towards the centre makes the Hessian regular (the caller re-centres)
        f = xt + P["prox"][0] * ca.sumsqr(xth - P["center"])
        self._problem = {"x": x, "f": f, "g": g, "p": p}
        self._opts = opts
        self.solver = ca.nlpsol("fixed_order_hinf", "ipopt", self._problem, opts)
        self._solver_warm = None
        self.lbx = -np.inf * np.ones(self.nx)
        self.ubx = np.inf * np.ones(self.nx)
        if goals.objective == "hinf":
            self.lbx[-1] = 0.0
        del n_inf

    @staticmethod
    def _stability_callback(name, st, th, theta, wl, bl, pS, pw, pb, n, nu, ny, nt,
                            eps_rel=EPS_REL):
        """The spectral-abscissa callback of the loop (A, B, C, D) of order n closed by K.

        Its second input q = [scale, omega, beta, vec A, vec B, vec C, vec D] carries
        the section normalization and the loop realization (scaled units).
        """
        SX = ca.SX
        Ak, Bk, Ck, Dk = realization(st, theta, wl, bl, zeros=SX.zeros)
        pA = SX.sym("A22", n, n)
        pB = SX.sym("B22", n, nu)
        pC = SX.sym("C22", ny, n)
        pD22 = SX.sym("D22", ny, nu)
        E = _inv_real(SX.eye(nu) - Dk @ pD22)
        A11 = pA + pB @ E @ Dk @ pC
        if st.order:
            A12 = pB @ E @ Ck
            A21 = Bk @ (pC + pD22 @ E @ Dk @ pC)
            A22 = Ak + Bk @ pD22 @ E @ Ck
            Acl = ca.vertcat(ca.horzcat(A11, A12), ca.horzcat(A21, A22))
        else:
            Acl = A11
        q = ca.vertcat(pS, pw, pb, ca.vec(pA), ca.vec(pB), ca.vec(pC), ca.vec(pD22))
        fA = ca.Function("Acl", [th, q], [Acl])
        fJ = ca.Function("dAcl", [th, q], [ca.jacobian(ca.vec(Acl), th)])
        return _SpectralAbscissa(name, fA, fJ, nt, q.shape[0], eps_rel=eps_rel)

    # ----------------------------------------------------------------- requirement blocks
    def _goal_functions(self, st, th, pS, pw, pb, theta, wl, bl, n22, nu, ny, nt) -> dict:
        """SX functions of the requirement rows of :class:`~.goals.GoalSpec` (empty: none)."""
        goals = self.goals
        if goals.default:
            self._rs_size = 0
            return {}
        SX = ca.SX
        pact = SX.sym("act", len(ACT_FIELDS))
        act = {name: pact[i] for i, name in enumerate(ACT_FIELDS)}
        beta, dval = SX.sym("beta_box"), SX.sym("d")
        out = {}
        if goals.n_pas:
            w_s = SX.sym("w_pas")
            out["pas"] = ca.Function("pas_rows", [th, pS, pw, pb, pact, w_s, beta],
                                     [ca.vertcat(*passivity_rows(st, theta, wl, bl, w_s, beta,
                                                                 act))])
            out["lim"] = ca.Function("pas_limits", [th, pS, pw, pb, pact, beta],
                                     [ca.vertcat(*limit_rows(st, theta, wl, bl, beta, act))])
        if goals.n_dmp:
            pd = SX.sym("pair", 3)
            out["dmp"] = ca.Function("dmp_row", [th, pS, pw, pb, pact, pd, dval],
                                     [damping_row(st, theta, wl, bl, pd[0], pd[1], pd[2], dval,
                                                  act)])
        if goals.k_stable and st.order:
            out["ks"] = ca.Function("k_stable", [th, pS],
                                    [ca.vertcat(*controller_stability_rows(st, theta))])
        if goals.k_stable and not st.strictly_proper and st.nmeas == st.ncon == 1:
            # keep the loop's algebraic part 1 - D22 D_K away from 0: maximizing damping
            # otherwise drives it towards an ill-posed loop (a closed-loop pole near
            # infinity, whose eigenvalues no certificate can trust)
            d22 = SX.sym("D22_wp", 1, 1)
            dk = realization(st, theta, wl, bl, zeros=SX.zeros)[3]
            out["wp"] = ca.Function("well_posed", [th, pS, pw, pb, d22],
                                    [1.0 - d22[0, 0] * dk[0, 0]])
        self._rs_size = RS_SLOT
        if goals.n_rs:
            phi, slot, margin = SX.sym("phi"), SX.sym("rs_slot", RS_SLOT), SX.sym("rs_margin")
            out["rs"] = ca.Function("rs_rows", [th, pS, pw, pb, phi, slot, margin],
                                    [ca.vertcat(*robust_rows(st, theta, wl, bl, phi, slot,
                                                             margin))])
        out["_"] = None   # marks "goal blocks present" even when only k_stable is
        return out

    @staticmethod
    def _phi(xphi):
        """The angle variables as a 1 x n row for the mapped rows."""
        return ca.reshape(xphi, 1, xphi.shape[0])

    def _goal_blocks(self, rows, xth, xphi, xt, P) -> list:
        """(name, MX rows, lower, upper) of the requirement blocks."""
        goals, blocks = self.goals, []
        args = (xth, P["scale"], P["omega"], P["beta"], P["act"])
        beta = -xt if goals.objective == "passivity" else P["beta_fix"][0]
        dref = P["act"][ACT_FIELDS.index("dref")]
        d = -xt * dref if goals.objective == "damping" else P["d_fix"][0]
        if "pas" in rows:
            F = rows["pas"].map(goals.n_pas, "serial")
            blocks.append(("pas", ca.vec(F(*args, ca.reshape(P["pas"], 1, goals.n_pas), beta)),
                           0.0, np.inf))
            blocks.append(("lim", rows["lim"](*args, beta), 0.0, np.inf))
        if "dmp" in rows:
            F = rows["dmp"].map(goals.n_dmp, "serial")
            blocks.append(("dmp", ca.vec(F(*args, ca.reshape(P["dmp"], 3, goals.n_dmp), d)),
                           0.0, np.inf))
        if "ks" in rows:
            blocks.append(("ks", rows["ks"](xth, P["scale"]), EPS_K, np.inf))
        if "wp" in rows:
            blocks.append(("wp", rows["wp"](xth, P["scale"], P["omega"], P["beta"],
                                            ca.reshape(P["D22"], 1, 1)), WELL_POSED, np.inf))
        if goals.n_rs:
            F = rows["rs"].map(goals.n_rs, "serial")
            phi = self._phi(xphi)
            blocks.append(("rs", ca.vec(F(xth, P["scale"], P["omega"], P["beta"], phi,
                                          ca.reshape(P["rs"], RS_SLOT, goals.n_rs),
                                          P["rs_margin"][0])), 0.0, np.inf))
        return blocks

    def _sigma_cb(self, p, m, n):
        """A new batched sigma_max^2 callback for n samples (kept alive by the NLP)."""
        cb = _SigmaMaxSq(f"sigma_max_sq_{len(self._sig)}", p, m, n)
        self._sig.append(cb)
        return cb

    def _sigma_rows(self, f_T, args, it, n):
        """MX function of ``args``: t - sigma_max(T)^2 with T = f_T(args without t).

        ``args[it]`` is the level t; the others are SX symbols whose shapes are copied.
        """
        mx = [ca.MX.sym(f"a{i}", a.sparsity()) for i, a in enumerate(args)]
        Tr, Ti = f_T(*[a for i, a in enumerate(mx) if i != it])
        p, m = f_T.size_out(0)
        return ca.Function(f"{f_T.name()}_sigma", mx,
                           [mx[it] - self._sigma_cb(p, m // n, n)(Tr, Ti)])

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
    def spectral(self, theta_h, p):
        """(alpha, d alpha / d theta_h) of the spectral-abscissa constraint (numpy).

        Unlike the callback inside the NLP, alpha is returned also where it is
        >= 0 (the stabilization of an unstable start minimizes it).
        """
        q = np.asarray(p, dtype=float)[:self.nq]
        lam, V, i, c = self._stab.eig(theta_h, q)
        dc = self._stab.gradient(theta_h, q, lam, V, i)
        return c, (np.zeros(self.ntheta) if dc is None else dc)

    def pack_params(self, scale, omegas, betas, inv_rho, loop, D11n, D12n, D21, slots,
                    center, prox, goal=None):
        """Parameter vector (order of :attr:`sizes_p`).

        ``slots`` is a list of (w, G11n, G12n, G21, G22) with complex arrays
        (G11 and G12 already divided by gamma_ref); ``center`` and ``prox`` are
        the centre theta_h,c and the weight rho of the proximal term. ``goal``
        holds the requirement blocks' data (:meth:`_goal_params`).
        """
        A22, B22, C22, D22 = loop
        vec = [np.asarray(scale, float), np.asarray(omegas, float), np.asarray(betas, float)]
        for M in (A22, B22, C22, D22):
            vec.append(np.asarray(M, dtype=float).reshape(-1, order="F"))
        vec.append(np.asarray(inv_rho, float))
        for M in (D11n, D12n, D21):
            vec.append(np.asarray(M, dtype=float).reshape(-1, order="F"))
        if len(slots) != self.key.nslots:
            raise RuntimeError(f"{len(slots)} samples given; the NLP has {self.key.nslots}")
        for w, *G in slots:
            vec.append(np.array([w], dtype=float))
            for M in G:
                M = np.asarray(M)
                vec.append(M.real.reshape(-1, order="F"))
                vec.append(M.imag.reshape(-1, order="F"))
        vec.append(np.asarray(center, dtype=float))
        vec.append(np.array([prox], dtype=float))
        if self._rows:
            vec += self._goal_params(goal or {})
        p = np.concatenate(vec)
        if p.size != self.np:
            raise RuntimeError(f"parameter vector has {p.size} entries; the NLP needs {self.np}")
        return p

    def _goal_params(self, goal: dict) -> list:
        """Parameter pieces of the requirement blocks, in the order of :attr:`sizes_p`.

        ``goal`` keys: ``act`` (the values of ACT_FIELDS), ``pas`` (scaled sample
        frequencies), ``beta_fix``, ``dmp`` ((w_scaled, dk, dc) pairs), ``d_fix``,
        ``tmax``, ``rs`` (RS_SLOT numbers per robust-stability sample), ``rs_margin``.
        """
        gs = self.goals
        act = np.asarray(goal.get("act", np.ones(len(ACT_FIELDS))), dtype=float)
        pas = np.asarray(goal.get("pas", np.ones(gs.n_pas)), dtype=float).reshape(-1)
        dmp = np.asarray(goal.get("dmp", np.ones((gs.n_dmp, 3))), dtype=float).reshape(-1, 3)
        if act.size != len(ACT_FIELDS) or pas.size != gs.n_pas or dmp.shape[0] != gs.n_dmp:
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

    def warm_solver(self):
        """The same NLP with IPOPT warm-started from given multipliers (built on first use).

        Used for the re-solves after a refinement of the samples: the previous
        solution and its multipliers (0 for the replaced samples) are a good
        primal-dual start, so a small initial barrier parameter suffices.
        """
        if self._solver_warm is None:
            opts = dict(self._opts)
            opts.update(WARM_OPTIONS)
            self._solver_warm = ca.nlpsol("fixed_order_hinf_warm", "ipopt", self._problem, opts)
        return self._solver_warm

    def solve(self, x0, p, lam_x0=None, lam_g0=None):
        """Run IPOPT; return (x, lam_x, lam_g, f, stats).

        With multipliers ``lam_g0`` the warm-started solver is used.
        """
        args = {"x0": x0, "p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg,
                "ubg": self.ubg}
        if isinstance(self._static, _DirectSigma):
            self._static.set_data(self._param(p, "scale"), self._param(p, "slots"),
                                  self._param(p, "omega"), self._param(p, "beta"))
        elif self._static is not None:
            self._static.set_data(self._param(p, "scale"), self._param(p, "slots"))
        if self._static_inf is not None:
            nk = self.key.st.ncon * self.key.st.nmeas
            slot = [np.zeros(1)]
            for name in ("D11n", "D12n", "D21", "D22"):
                v = self._param(p, name)
                slot += [v, np.zeros_like(v)]
            self._static_inf.set_data(self._param(p, "scale")[-nk:], np.concatenate(slot))
        solver = self.solver
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
            args["lam_x0"] = np.zeros(self.nx) if lam_x0 is None else lam_x0
            solver = self.warm_solver()
        r = solver(**args)
        stats = solver.stats()
        return (np.asarray(r["x"]).ravel(), np.asarray(r["lam_x"]).ravel(),
                np.asarray(r["lam_g"]).ravel(), float(r["f"]), stats)


def uses_sigma_rows(m1: int, p1: int) -> bool:
    """True when the performance rows of an (m1 inputs, p1 outputs) channel use sigma_max."""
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
