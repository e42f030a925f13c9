"""Initial points of the fixed-order NLP: balanced truncations of full-order controllers.

Full-order central controllers at several levels gamma = (1 + delta) gamma_est
(SLICOT SB10AD, Glover-Doyle formulas, on the scaled plant; a singular plant
is first regularized by :func:`~hinf_casadi.synthesis.regularize.regularize`)
are reduced to order k by :func:`hinf_casadi.balanced_truncation`
(square-root method on the stable part; the unstable part, if any, is kept).
Which full-order controller is truncated matters (the truncations' gamma
differ by several 0.1 %), so every level gives a candidate start.
"""

from __future__ import annotations

from typing import NamedTuple

import control as ct
import numpy as np
import scipy.linalg as sl

from ...exceptions import ParameterError
from .._slicot import sb10ad
from ..reduction import _residualize_stable, stable_unstable_split
from ..reduction import balanced_truncation as _reduce

__all__ = ["FullOrder", "full_order_controllers", "balanced_truncation",
           "balanced_residualization", "DEFAULT_LEVELS"]

#: relative back-offs delta of the full-order controllers that are truncated
DEFAULT_LEVELS = (1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0)


class FullOrder(NamedTuple):
    """Full-order controllers of :func:`full_order_controllers`.

    Attributes
    ----------
    controllers : list of tuple
        (A, B, C, D) per level that SB10AD solved (scaled units); may be empty.
    gamma_est : float
        The gamma estimate the levels multiply (``nan`` when SB10AD failed).
    note : str
        Which plant SB10AD ran on (the scaled plant or a regularization).
    """

    controllers: list
    gamma_est: float
    note: str


def full_order_controllers(scaled_plant, levels=DEFAULT_LEVELS, gamma_est=None) -> FullOrder:
    """Full-order controllers (A, B, C, D) on the scaled plant at (1 + delta) gamma_est.

    ``gamma_est`` (e.g. the feasible end of a Riccati bisection, which is
    accurate) replaces SB10AD's own estimate; SB10AD's estimate (job = 1) can
    be off by percents, so that levels just above it fall below the optimum.

    Without ``gamma_est`` (a singular plant: no Riccati bound), or when SB10AD
    fails at every level, the plant is regularized
    (:func:`~hinf_casadi.synthesis.regularize.regularize`, eps = 1e-3 ... 1 in
    the scaled units) and the levels multiply the Riccati optimum of the
    regularized plant. SB10AD's own bisection (job = 1) is not used there: on
    singular plants it takes tens of seconds to fail (COMPleib AC15: 29 s),
    and on their regularizations its estimate is off by an order of magnitude.

    Returns a :class:`FullOrder`; its ``controllers`` may be empty when
    SB10AD fails on the plant and on its regularizations.
    """
    from ..regularize import regularize
    from ..riccati import riccati_gamma_opt

    plant = scaled_plant
    note = "SB10AD on the scaled plant"
    out = []
    for eps in (None, 1e-3, 1e-2, 1e-1, 1.0):
        if eps is None and gamma_est is None:
            continue
        if eps is not None:
            try:
                plant = regularize(scaled_plant, eps)
                g_est = riccati_gamma_opt(plant.blocks(), rtol=1e-4)[1]
            except Exception:  # noqa: BLE001 -- any failure: no regularized start
                continue
            note = f"SB10AD on the scaled plant regularized with eps = {eps:g}"
        else:
            g_est = float(gamma_est)
        sysm = tuple(np.asarray(M, dtype=float) for M in (plant.system.A, plant.system.B,
                                                          plant.system.C, plant.system.D))
        # on a regularized plant SB10AD often rejects levels that the Riccati test accepts
        # ("not admissible"): then the levels grow by factors of 10 (up to 1e4)
        for grow in ((1.0,) if eps is None else (1.0, 10.0, 100.0, 1e3, 1e4)):
            for d in levels:
                try:
                    out.append(sb10ad(sysm, plant.ncon, plant.nmeas, g_est * grow * (1 + d),
                                      job=4)[1])
                except (ValueError, ArithmeticError):  # slycot reports SLICOT's INFO
                    continue
            if out:
                break
        if out:
            return FullOrder(out, g_est, note)
    return FullOrder(out, float("nan"), "SB10AD failed on the plant and its regularizations")


def balanced_truncation(A, B, C, D, k):
    """Order-k balanced truncation of scaled-coordinate matrices; unstable part kept.

    A thin adapter around :func:`hinf_casadi.balanced_truncation`
    (already in scaled coordinates, so ``scaling=False``). Returns
    (Ar, Br, Cr, Dr), or ``None`` when the truncation does not exist (k below
    the number of unstable poles, inseparable spectra, too few nonzero Hankel
    singular values). k = 0 gives the feed-through D_K.
    """
    A = np.asarray(A, dtype=float)
    D = np.asarray(D, dtype=float)
    if k >= A.shape[0]:
        return A, B, C, D
    if k == 0:
        return np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), D
    try:
        Kr = _reduce(ct.ss(A, B, C, D), k, scaling=False)
    except ParameterError:
        return None
    return tuple(np.asarray(M, dtype=float) for M in (Kr.A, Kr.B, Kr.C, Kr.D))


def balanced_residualization(A, B, C, D, k):
    """Order-k balanced residualization (DC-matched) of scaled matrices; unstable part kept.

    Where truncation drops the weak balanced states, residualization sets them
    to their steady state, so the reduced controller keeps the full one's DC
    gain (at k = 0 it is the DC gain). On COMPleib's low orders it is often the
    much better start: the LMI controller's order-2 residualization is within
    0.1 % of the full-order level on NN4 and 2.3 % on DIS2, where every order-2
    truncation destabilizes the loop (NN4) or is 70 % above it (DIS2). Returns
    (Ar, Br, Cr, Dr), or ``None`` when it does not exist (k below the number of
    unstable poles, too few nonzero Hankel singular values, a singular A22).
    """
    A = np.asarray(A, dtype=float)
    D = np.asarray(D, dtype=float)
    if k >= A.shape[0]:
        return A, B, C, D
    try:
        (As, Bs, Cs), (Au, Bu, Cu) = stable_unstable_split(A, np.asarray(B, dtype=float),
                                                           np.asarray(C, dtype=float))
        nu = Au.shape[0]
        if k < nu:
            return None
        Ar, Br, Cr, Dr = _residualize_stable(As, Bs, Cs, D, k - nu)
    except (ParameterError, np.linalg.LinAlgError, ValueError):
        return None
    out = (sl.block_diag(Ar, Au), np.vstack([Br, Bu]), np.hstack([Cr, Cu]), Dr)
    return out if all(np.all(np.isfinite(M)) for M in out) else None
