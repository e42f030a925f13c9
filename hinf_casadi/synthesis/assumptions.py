"""Standard H-infinity assumptions A1-A4 and the D11 bound gamma_d.

For a generalized plant G (eqs 15-18, or any user plant) the Riccati path
needs (on a well-scaled copy, :func:`~hinf_casadi.scale_plant`):

* A1: (A, B2) stabilizable and (C2, A) detectable;
* A2: D12 full column rank, D21 full row rank;
* A3/A4: no imaginary-axis zeros of P12 = (A, B2, C1, D12) and
  P21 = (A, B1, C2, D21).

The LMI path needs only A1. The paper's Controller 1 plant fails A4: its
w -> y' channel has a double zero at s = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import AssumptionError
from ..plant import GeneralizedPlant
from ..scaling import scale_plant

__all__ = ["AssumptionReport", "check_assumptions", "require_regular", "gamma_d", "rank",
           "RANK_TOL", "JW_TOL", "ZERO_SNAP"]

#: zeros closer than this to s = 0 (scaled units) are reported as exactly 0
ZERO_SNAP = 1e-5
#: relative rank / PBH tolerance on the scaled plant
RANK_TOL = 1e-9
#: a zero z (scaled units) is on the imaginary axis when |Re z| <= JW_TOL * (1 + |z|)
JW_TOL = 1e-6


@dataclass(frozen=True)
class AssumptionReport:
    """Result of the standard H-infinity assumption checks (A1-A4).

    Attributes
    ----------
    stabilizable : bool
        A1: (A, B2) stabilizable.
    detectable : bool
        A1: (C2, A) detectable.
    d12_full_column_rank : bool
        A2: rank D12 = ncon.
    d21_full_row_rank : bool
        A2: rank D21 = nmeas.
    p12_jw_zeros : tuple of complex
        A3: imaginary-axis zeros (rad/s, original time) of
        [[A - sI, B2], [C1, D12]] (loses column rank); empty when A2 fails.
    p21_jw_zeros : tuple of complex
        A4: imaginary-axis zeros (rad/s) of [[A - sI, B1], [C2, D21]] (loses
        row rank); empty when A2 fails.
    gamma_d : float
        Lower bound on gamma from the feed-through D11 alone
        (max(||U12_perp' D11||, ||D11 V21_perp||)); 0 when A2 fails.
    """

    stabilizable: bool
    detectable: bool
    d12_full_column_rank: bool
    d21_full_row_rank: bool
    p12_jw_zeros: tuple
    p21_jw_zeros: tuple
    gamma_d: float

    @property
    def a1(self) -> bool:
        """A1 holds (stabilizable and detectable)."""
        return self.stabilizable and self.detectable

    @property
    def a2(self) -> bool:
        """A2 holds (D12 full column rank, D21 full row rank)."""
        return self.d12_full_column_rank and self.d21_full_row_rank

    @property
    def regular(self) -> bool:
        """A1-A4 all hold: the Riccati path applies."""
        return self.a1 and self.a2 and not self.p12_jw_zeros and not self.p21_jw_zeros

    def failed(self) -> list[str]:
        """Human-readable list of the failed assumptions (empty when regular)."""
        out = []
        if not self.stabilizable:
            out.append("A1: (A, B2) is not stabilizable")
        if not self.detectable:
            out.append("A1: (C2, A) is not detectable")
        if not self.d12_full_column_rank:
            out.append("A2: D12 does not have full column rank")
        if not self.d21_full_row_rank:
            out.append("A2: D21 does not have full row rank")
        if self.p12_jw_zeros:
            out.append("A3: P12 = (A, B2, C1, D12) has imaginary-axis zeros at "
                       + _fmt_zeros(self.p12_jw_zeros) + " rad/s")
        if self.p21_jw_zeros:
            out.append("A4: P21 = (A, B1, C2, D21) has imaginary-axis zeros at "
                       + _fmt_zeros(self.p21_jw_zeros) + " rad/s")
        return out

    def as_dict(self) -> dict:
        """Plain dict (for ``Design.settings``)."""
        return {
            "stabilizable": self.stabilizable,
            "detectable": self.detectable,
            "d12_full_column_rank": self.d12_full_column_rank,
            "d21_full_row_rank": self.d21_full_row_rank,
            "p12_jw_zeros_rad_s": [complex(z) for z in self.p12_jw_zeros],
            "p21_jw_zeros_rad_s": [complex(z) for z in self.p21_jw_zeros],
            "gamma_d": self.gamma_d,
            "regular": self.regular,
        }


def _fmt_zeros(zs) -> str:
    return ", ".join(f"{complex(z).real:.3g}{complex(z).imag:+.3g}j" for z in zs)


def rank(M, tol=RANK_TOL) -> int:
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > tol * max(s[0], np.finfo(float).tiny)))


def _pbh_uncontrollable(A, B, lams, tol=RANK_TOL):
    """Eigenvalues in ``lams`` at which [A - lam I, B] loses row rank."""
    n = A.shape[0]
    scale = max(np.linalg.norm(np.hstack([A, B]), 2), 1.0)
    out = []
    for lam in lams:
        M = np.hstack([A - lam * np.eye(n), B]) if B.size else A - lam * np.eye(n)
        s = np.linalg.svd(M, compute_uv=False)
        if s[-1] <= 10 * tol * scale:
            out.append(lam)
    return out


def _complement(M, side):
    """Orthonormal basis of the left ('left') or right ('right') null space of M."""
    if M.size == 0:
        k = M.shape[0] if side == "left" else M.shape[1]
        return np.eye(k)
    U, s, Vt = np.linalg.svd(M)
    r = int(np.sum(s > RANK_TOL * max(s[0], np.finfo(float).tiny)))
    return U[:, r:] if side == "left" else Vt[r:].T


def gamma_d(D11, D12, D21) -> float:
    Up = _complement(D12, "left")
    Vp = _complement(D21, "right")
    a = np.linalg.norm(Up.T @ D11, 2) if Up.size and D11.size else 0.0
    b = np.linalg.norm(D11 @ Vp, 2) if Vp.size and D11.size else 0.0
    return float(max(a, b))


def _jw_zeros_p12(A, B2, C1, D12):
    """Imaginary-axis zeros of the tall pencil [[A - sI, B2], [C1, D12]] (D12 full col. rank).

    Column rank is lost at s iff s is an unobservable mode of
    (U_perp' C1, A - B2 D12^+ C1).
    """
    Dp = np.linalg.pinv(D12)
    At = A - B2 @ Dp @ C1
    Ct = _complement(D12, "left").T @ C1
    lams = np.linalg.eigvals(At)
    # a multiple zero at s = 0 (the Controller 1 plant) splits by ~sqrt(eps): snap it
    lams = np.where(np.abs(lams) <= ZERO_SNAP, 0.0, lams)
    cand = [lam for lam in lams if abs(lam.real) <= JW_TOL * (1 + abs(lam))]
    if Ct.size == 0:
        return cand
    return _pbh_uncontrollable(At.T, Ct.T, cand)


def _jw_zeros_p21(A, B1, C2, D21):
    """Imaginary-axis zeros of [[A - sI, B1], [C2, D21]] (D21 full row rank), by duality."""
    return _jw_zeros_p12(A.T, C2.T, B1.T, D21.T)


def check_assumptions(plant: GeneralizedPlant) -> AssumptionReport:
    """Check the standard H-infinity assumptions A1-A4 on a generalized plant.

    The checks run on the scaled copy of :func:`~hinf_casadi.scaling.scale_plant`
    (relative tolerances ``RANK_TOL``, ``JW_TOL``); zero locations are reported
    in rad/s of the original plant.

    Parameters
    ----------
    plant : GeneralizedPlant
        Plant of eqs (15)-(18) or any user plant.

    Returns
    -------
    AssumptionReport
        Never raises on a failed assumption; see :func:`require_regular`.

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> act, vs = hc.ProofMassActuator.paper(), hc.VirtualStructure.paper()
    >>> rep = hc.synthesis.check_assumptions(hc.generalized_plant(act, vs))  # Controller 1
    >>> rep.regular, len(rep.p21_jw_zeros)
    (False, 2)
    """
    return _check_scaled(plant)[0]


def _check_scaled(plant: GeneralizedPlant):
    """:func:`check_assumptions` and the scaled plant it ran on: ``(report, scaled, scaling)``.

    ``scaled, scaling`` are ``scale_plant(plant)`` (its defaults), which the full-order
    paths reuse instead of scaling the plant again.
    """
    if not isinstance(plant, GeneralizedPlant):
        raise TypeError(f"plant must be a GeneralizedPlant, got {type(plant).__name__}")
    gs, sc = scale_plant(plant)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = gs.blocks()
    n = A.shape[0]
    lams = np.linalg.eigvals(A) if n else np.array([])
    bad = [lam for lam in lams if lam.real >= -JW_TOL * (1 + abs(lam))]
    stabilizable = not _pbh_uncontrollable(A, B2, bad)
    detectable = not _pbh_uncontrollable(A.T, C2.T, bad)
    r12 = D12.shape[0] >= D12.shape[1] and rank(D12) == D12.shape[1]
    r21 = D21.shape[1] >= D21.shape[0] and rank(D21) == D21.shape[0]
    z12: tuple = ()
    z21: tuple = ()
    gd = 0.0
    if r12 and r21:
        w0 = sc.time_scale
        z12 = tuple(sorted((complex(z) * w0 for z in _jw_zeros_p12(A, B2, C1, D12)),
                           key=lambda z: (abs(z), z.imag)))
        z21 = tuple(sorted((complex(z) * w0 for z in _jw_zeros_p21(A, B1, C2, D21)),
                           key=lambda z: (abs(z), z.imag)))
        gd = gamma_d(D11, D12, D21)
    return (AssumptionReport(stabilizable, detectable, bool(r12), bool(r21), z12, z21, gd),
            gs, sc)


def require_regular(plant: GeneralizedPlant, need: str = "riccati") -> AssumptionReport:
    """Raise :class:`AssumptionError` naming the failed assumption(s).

    Parameters
    ----------
    plant : GeneralizedPlant
    need : {"riccati", "lmi"}
        ``"riccati"`` needs A1-A4; ``"lmi"`` needs only A1.

    Returns
    -------
    AssumptionReport
    """
    return _require(plant, check_assumptions(plant), need)


def _require(plant, rep: AssumptionReport, need: str) -> AssumptionReport:
    """:func:`require_regular` on an already computed report."""
    failed = rep.failed()
    if need == "lmi":
        failed = [f for f in failed if f.startswith("A1")]
    if failed:
        hint = ""
        if need == "riccati" and rep.a1:
            hint = " (method='lmi' or 'auto' handles A2-A4 failures)"
        raise AssumptionError(
            f"plant {plant.name!r} fails the H-infinity assumption(s) required by the "
            f"{need} path: " + "; ".join(failed) + hint
        )
    return rep
