"""Requirement rows of the fixed-order NLP beyond the H-infinity minors (CasADi SX).

The actuator + controller is a one-port with the driving-point impedance
Z_a(s) = m0 s (K s^2 + c s + k) / (m0 s^2 + c s + k) (see
:mod:`hinf_casadi.robust.passivity`), and with the actual stiffness and damping
k = k0 + dk k_e, c = c0 + dc c_e (eq 10)

    Re Z_a(j w) = m0 w^4 L / ((k - m0 w^2)^2 + w^2 c^2),
    L = Im K(j w) (k - m0 w^2) / w + (m0 - Re K(j w)) c.

Both are *affine in K(j w)*, and K(j w) is smooth in the section coordinates
(:func:`~.params.freq_response`), so every requirement row below is a smooth
function of theta:

* **passivity** (beta): at a sample frequency, L >= 0 at the four corners of the
  box scaled by beta (L is affine in (dk, dc), so the corners decide), plus the
  exact limits w -> 0 (L -> K'(0) k + (m0 - K(0)) c) and w -> inf
  (L -> m0 C_K B_K + (m0 - D_K) c), all normalized by m0 c0;
* **added damping** (d, N s/m): Re Z_a(j w_i; dk_i, dc_i) >= d at sample pairs of a
  frequency and a box point (refined where the exact worst case lies), normalized
  by ``dref``;
* **no negative feed-through** (with passivity): D_K >= 0 in original units,
  as the row g D_K / m0 >= 0 (a linear row). A negative D_K is a negative mass
  the actuator would have to synthesize at s -> infinity: an active element
  whatever the sampled rows say, and unsafe once the loop is implemented;
* **controller stability**: every section's denominator has positive
  coefficients (a biquad s^2 + a1 s + a0 with a0, a1 > 0; a first-order s + a0 with
  a0 > 0) -- linear, and necessary for passivity;
* **robust stability** (alpha* >= m) by zero exclusion: the actuator errors enter
  the loop as a force (dk k_e + dc c_e s) r in the direction of u, r the stroke, so
  the closed-loop characteristic function is, up to a nonzero factor,
  D(j w) - dk h_k(j w) - dc h_c(j w) with D = 1 - K P, h_k = k_e H_r, h_c = c_e j w H_r
  (P the nominal u -> y, H_r the nominal u -> r): affine in K(j w) and in the
  errors. With a nominally stable loop the m-scaled box is stable iff at every w
  the parallelogram of values at the box excludes 0, i.e. some line through 0
  separates it: with one angle variable phi per sample frequency,
  Re(e^{j phi} (D - m (s_k h_k + s_c h_c))) >= 0 at the four corners (s_k, s_c). The
  rows are smooth in (theta, phi); the frequencies are refined where the exact
  margin of :func:`hinf_casadi.robustness` finds the crossing.

**Designs for a DSP chain, and passivity floors** (:mod:`hinf_casadi.synthesis.implemented`):
with ``GoalSpec.sampled`` the damping rows take K_eff(j w) = K(j warp(f)) multiplier(f)
in place of K(j w) (each sample carries the scaled prototype frequency and the
multiplier, :data:`IMPL_DMP_SLOT` numbers), exactly the fundamental harmonic of the
DSP's K_d(e^{j w T}) times the chain; with ``GoalSpec.floor`` the passivity block is
one row per (frequency, box point) sample, (Re Z_a,impl(j w; beta dk, beta dc) +
floor(f) - alias(f) |K(j w_proto)|^2) / dref >= 0 (:data:`FLOOR_SLOT` numbers), refined
where the exact worst case lies, as the damping rows; alias(f) >= 0 is the sampled
loop's alias term at fold frequencies (0 above fs/2 and without a chain;
:func:`hinf_casadi.synthesis.implemented.alias_weight`).

K in the NLP is the scaled controller K~; the original one is
K(j w) = g K~(j w / w0) with g = S_u / S_y (:class:`~hinf_casadi.PlantScaling`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .params import _unpack, freq_response, realization

__all__ = ["GoalSpec", "FLOOR_SLOT", "IMPL_DMP_SLOT", "floor_row", "impl_damping_row",
           "sampled_goal_functions",
           "ACT_FIELDS", "CORNERS", "EPS_K", "RS_SLOT", "WELL_POSED", "passivity_rows",
           "limit_rows", "damping_row", "robust_rows", "controller_stability_rows",
           "feedthrough_row"]

#: the actuator data of the NLP's "act" parameter block, in this order
ACT_FIELDS = ("m0", "k0", "c0", "ke_pas", "ce_pas", "ke_dmp", "ce_dmp", "gain", "w0", "dref")
#: the box corners (sign of dk, sign of dc)
CORNERS = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))
#: lower bound of every section-denominator coefficient (section units, ~1 at the start)
EPS_K = 1e-6
#: data of one robust-stability sample: scaled w, Re/Im of P~, h_k, h_c
RS_SLOT = 7
#: lower bound of 1 - D22 D_K (scaled units) in requirement designs: a well-posed loop
WELL_POSED = 0.1
#: data of one passivity-floor sample: scaled w, scaled prototype w, Re/Im of the chain's
#: multiplier, (dk, dc) in units of the beta-scaled box, floor / dref, alias / dref
FLOOR_SLOT = 8
#: data of one implemented added-damping pair: scaled w, scaled prototype w, Re/Im of the
#: multiplier, dk, dc
IMPL_DMP_SLOT = 6


@dataclass(frozen=True)
class GoalSpec:
    """Which requirement blocks the NLP has (part of its cache key).

    Attributes
    ----------
    objective : {"hinf", "damping", "passivity"}
        What the last decision variable tau is: t = gamma^2 / gamma_ref^2
        (minimized), -d / dref (maximized added damping) or -beta.
    hinf : {"objective", "constraint", None}
        Whether the H-infinity minors are present and whether their level is tau
        or the parameter ``tmax``.
    n_pas : int
        Passivity sample frequencies (each gives 4 corner rows; with n_pas > 0 the
        8 limit rows are added too).
    n_dmp : int
        Added-damping sample pairs (frequency, box point).
    n_rs : int
        Robust-stability sample frequencies (each with its angle variable phi and
        4 corner rows).
    k_stable : bool
        Rows that keep the controller itself stable.
    min_damping : float
        Damping ratio demanded of every nominal closed-loop pole (Re p <= -zeta |p|);
        0 keeps the engine's rounding margin only.
    floor : bool
        The passivity block is floor rows (:func:`floor_row`, n_pas samples of
        :data:`FLOOR_SLOT` numbers, no limit rows) instead of the beta corner rows.
    sampled : bool
        The damping rows use the implemented K_eff (:func:`impl_damping_row`,
        :data:`IMPL_DMP_SLOT` numbers per pair).
    """

    objective: str = "hinf"
    hinf: str | None = "objective"
    n_pas: int = 0
    n_dmp: int = 0
    n_rs: int = 0
    k_stable: bool = False
    min_damping: float = 0.0
    floor: bool = False
    sampled: bool = False

    @property
    def pas_width(self) -> int:
        """Parameters per passivity sample."""
        return FLOOR_SLOT if self.floor else 1

    @property
    def dmp_width(self) -> int:
        """Parameters per added-damping pair."""
        return IMPL_DMP_SLOT if self.sampled else 3

    @property
    def default(self) -> bool:
        """The plain H-infinity problem (no other block)."""
        return self == GoalSpec()


def _k_orig(st, theta, wl, bl, w_scaled, act):
    """(Re K, Im K) of the original-units controller at the scaled frequency w_scaled."""
    kr, ki = freq_response(st, theta, wl, bl, w_scaled, zeros=ca.SX.zeros)
    return act["gain"] * kr[0, 0], act["gain"] * ki[0, 0]


def _L(kre, kim, w, k, c, m0):
    return kim * (k - m0 * w * w) / w + (m0 - kre) * c


def passivity_rows(st, theta, wl, bl, w_scaled, beta, act):
    """Four rows L / (m0 c0) >= 0 at the corners of the beta-scaled box, one frequency."""
    kre, kim = _k_orig(st, theta, wl, bl, w_scaled, act)
    w = act["w0"] * w_scaled
    m0, k0, c0 = act["m0"], act["k0"], act["c0"]
    out = []
    for sk, sc in CORNERS:
        k = k0 + beta * sk * act["ke_pas"]
        c = c0 + beta * sc * act["ce_pas"]
        out.append(_L(kre, kim, w, k, c, m0) / (m0 * c0))
    return out


def limit_rows(st, theta, wl, bl, beta, act):
    """The w -> 0 and w -> inf passivity limits at the four corners (8 rows, >= 0).

    D_K >= 0 is the separate :func:`feedthrough_row` (one row, only when the
    controller has a feed-through)."""
    Ak, Bk, Ck, Dk = realization(st, theta, wl, bl, zeros=ca.SX.zeros)
    g, w0 = act["gain"], act["w0"]
    m0, k0, c0 = act["m0"], act["k0"], act["c0"]
    d = Dk[0, 0]
    if st.order:
        x = ca.solve(Ak, Bk)
        k_dc = g * (d - (Ck @ x)[0, 0])                     # K(0)
        k_slope = -g * (Ck @ ca.solve(Ak, x))[0, 0] / w0     # K'(0) = -C A^-2 B (time scaled)
        cb = g * w0 * (Ck @ Bk)[0, 0]                        # C_K B_K
    else:
        k_dc, k_slope, cb = g * d, 0.0, 0.0
    out = []
    for sk, sc in CORNERS:
        k = k0 + beta * sk * act["ke_pas"]
        c = c0 + beta * sc * act["ce_pas"]
        out.append((k_slope * k + (m0 - k_dc) * c) / (m0 * c0))
        out.append((m0 * cb + (m0 - g * d) * c) / (m0 * c0))
    return out


def feedthrough_row(st, theta, wl, bl, act):
    """g D_K / m0 (original-units feed-through over the actuator mass): >= 0 with passivity."""
    dk = realization(st, theta, wl, bl, zeros=ca.SX.zeros)[3]
    return act["gain"] * dk[0, 0] / act["m0"]


def damping_row(st, theta, wl, bl, w_scaled, dk, dc, d, act):
    """(Re Z_a(j w; dk, dc) - d) / dref >= 0 at one (frequency, box point) pair."""
    kre, kim = _k_orig(st, theta, wl, bl, w_scaled, act)
    w = act["w0"] * w_scaled
    m0 = act["m0"]
    k = act["k0"] + dk * act["ke_dmp"]
    c = act["c0"] + dc * act["ce_dmp"]
    w2 = w * w
    re_z = m0 * w2 * w2 * _L(kre, kim, w, k, c, m0) / ((k - m0 * w2) ** 2 + w2 * c * c)
    return (re_z - d) / act["dref"]


def _impl_re_z(st, theta, wl, bl, slot, k, c, act, with_k=False):
    """Re Z_a(j w) with K_eff = K(j w_proto) M (slot: w~, w~_proto, Re M, Im M, ...);
    with ``with_k`` also (Re K, Im K) at the prototype frequency."""
    kr, ki = _k_orig(st, theta, wl, bl, slot[1], act)
    er, ei = kr * slot[2] - ki * slot[3], kr * slot[3] + ki * slot[2]
    w = act["w0"] * slot[0]
    m0 = act["m0"]
    w2 = w * w
    re_z = m0 * w2 * w2 * _L(er, ei, w, k, c, m0) / ((k - m0 * w2) ** 2 + w2 * c * c)
    return (re_z, kr, ki) if with_k else re_z


def floor_row(st, theta, wl, bl, slot, beta, act):
    """(Re Z_a,impl(j w; beta dk, beta dc) + floor - alias |K|^2) / dref >= 0 at one sample
    (:data:`FLOOR_SLOT` numbers: w~, w~_proto, Re M, Im M, dk, dc, floor / dref,
    alias / dref)."""
    k = act["k0"] + beta * slot[4] * act["ke_pas"]
    c = act["c0"] + beta * slot[5] * act["ce_pas"]
    re_z, kr, ki = _impl_re_z(st, theta, wl, bl, slot, k, c, act, with_k=True)
    return re_z / act["dref"] + slot[6] - slot[7] * (kr * kr + ki * ki)


def impl_damping_row(st, theta, wl, bl, slot, d, act):
    """(Re Z_a,impl(j w; dk, dc) - d) / dref >= 0 at one pair
    (:data:`IMPL_DMP_SLOT` numbers: w~, w~_proto, Re M, Im M, dk, dc)."""
    k = act["k0"] + slot[4] * act["ke_dmp"]
    c = act["c0"] + slot[5] * act["ce_dmp"]
    return (_impl_re_z(st, theta, wl, bl, slot, k, c, act) - d) / act["dref"]


def sampled_goal_functions(goals, st, th, pS, pw, pb, theta, wl, bl, pact, act, beta,
                           dval) -> dict:
    """CasADi functions of the floor and implemented-damping blocks (the NLP's hook).

    Same arguments as the plain passivity and damping rows, with a sample vector of
    :data:`FLOOR_SLOT` / :data:`IMPL_DMP_SLOT` numbers in place of the frequency.
    """
    out = {}
    if goals.floor and goals.n_pas:
        slot = ca.SX.sym("floor_slot", FLOOR_SLOT)
        out["pas"] = ca.Function("floor_rows", [th, pS, pw, pb, pact, slot, beta],
                                 [floor_row(st, theta, wl, bl, slot, beta, act)],
                                 {"is_diff_in": [True, False, False, False, False, False,
                                                 True]})
        if not goals.sampled and not st.strictly_proper:
            # a continuous floor design keeps D_K >= 0 (no active negative mass at s -> inf);
            # a sampled one's K_eff vanishes at infinity (ZOH and filters)
            out["dkpos"] = ca.Function("dk_nonnegative", [th, pS, pw, pb, pact],
                                       [feedthrough_row(st, theta, wl, bl, act)],
                                       {"is_diff_in": [True, False, False, False, False]})
    if goals.sampled and goals.n_dmp:
        slot = ca.SX.sym("impl_pair", IMPL_DMP_SLOT)
        out["dmp"] = ca.Function("impl_dmp_row", [th, pS, pw, pb, pact, slot, dval],
                                 [impl_damping_row(st, theta, wl, bl, slot, dval, act)],
                                 {"is_diff_in": [True, False, False, False, False, False,
                                                 True]})
    return out


def robust_rows(st, theta, wl, bl, phi, slot, margin):
    """Four zero-exclusion rows at one frequency: the value parallelogram of the
    margin-scaled box lies on the positive side of the line through 0 at angle phi."""
    kr, ki = freq_response(st, theta, wl, bl, slot[0], zeros=ca.SX.zeros)
    kr, ki = kr[0, 0], ki[0, 0]
    pr, pi, hkr, hki, hcr, hci = (slot[i] for i in range(1, 7))
    dr = 1.0 - (kr * pr - ki * pi)      # D = 1 - K~ P~
    di = -(kr * pi + ki * pr)
    c, s = ca.cos(phi), ca.sin(phi)
    out = []
    for sk, sc in CORNERS:
        zr = dr - margin * (sk * hkr + sc * hcr)
        zi = di - margin * (sk * hki + sc * hci)
        out.append(c * zr - s * zi)
    return out


def controller_stability_rows(st, theta):
    """Section denominator coefficients (each >= EPS_K keeps K stable)."""
    secs, _ = _unpack(st, theta)
    out = []
    for s, (a, _b, _c) in zip(st.sizes, secs, strict=True):
        out.append(a[0])
        if s == 2:
            out.append(a[1])
    return out
