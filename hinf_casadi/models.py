"""Physical models: the proof-mass actuator, the virtual structure, and the actuator mounted.

This module owns the first stage of the pipeline: the actuator and the
*virtual controlled object* of the paper (Section 2), eqs (1)-(9), and the actual
system of Fig. 2(a) -- the actuator on any structure of :mod:`hinf_casadi.structures`.

Units are SI throughout: kg, N/m, N s/m, rad/s for ``omega`` and Hz for
anything named ``f_*`` or ``*_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from . import _validate as v
from ._deprecation import moved_attribute
from .exceptions import ParameterError
from .structures import as_structure
from .structures.sdof import MassSpringDamper
from .structures.sdof import SDOFStructure as _SDOF

__all__ = [
    "ProofMassActuator",
    "VirtualStructure",
    "vco_state_space",
    "transmissibility",
    "valid_band",
    "check_design_condition",
    "propose_virtual_structure",
    "actual_system",
    "MIN_SEPARATION",
    "CONTROL_BAND_HZ",
    "DAMPING_BAND_HZ",
]

#: names that lived here before 0.2.1 (structures moved to hinf_casadi.structures)
_MOVED = {"SDOFStructure": "hinf_casadi.structures", "chain_structure": "hinf_casadi.structures",
          "random_chain_structures": "hinf_casadi.structures",
          "describe_structure": "hinf_casadi.structures"}

#: The control band of the paper's experiment (Section 5.1), Hz: the default band of the
#: reduction figures (the open-loop peak is sought there).
CONTROL_BAND_HZ = (50.0, 1000.0)
#: The band (Hz) over which the added damping of a design is reported and optimized by
#: default (the SDOF object's 146 Hz mode and the plate's modes up to 1 kHz).
DAMPING_BAND_HZ = (100.0, 1000.0)

#: A virtual structure must be at least this many times lighter and stiffer
#: than the actuator; otherwise eq (4) (T_xv x1 ~ 1) cannot hold in any useful band.
MIN_SEPARATION = 10.0


@dataclass(frozen=True)
class ProofMassActuator(MassSpringDamper):
    """Proof-mass actuator modelled as an SDOF system (paper Section 2.1, Table 1).

    Parameters
    ----------
    mass : float
        Moving (proof) mass m_0 in kg, > 0.
    stiffness : float
        Suspension stiffness k_0 in N/m, > 0.
    damping : float
        Suspension damping c_0 in N s/m, >= 0.
    """

    _label = "actuator"

    @classmethod
    def paper(cls) -> ProofMassActuator:
        """Table 1 of the paper: m_0 = 0.2013 kg, k_0 = 3518 N/m, c_0 = 1.186 N s/m."""
        return cls(0.2013, 3518.0, 1.186)

    def with_errors(self, erk: float = 0.0, erc: float = 0.0) -> ProofMassActuator:
        """Actuator whose stiffness and damping differ by fractions ``erk``, ``erc``.

        ``with_errors(0.5, -0.5)`` is the paper's (ErK, ErC) = (+50 %, -50 %).
        Fractions must be > -1 so that the actual stiffness stays positive.
        """
        erk = v.in_range("erk (stiffness error fraction)", erk, -1.0, math.inf, lo_open=True)
        erc = v.in_range("erc (damping error fraction)", erc, -1.0, math.inf)
        return ProofMassActuator(
            self.mass, self.stiffness * (1 + erk), self.damping * (1 + erc)
        )


@dataclass(frozen=True)
class VirtualStructure(MassSpringDamper):
    """SDOF virtual structure inserted between actuator and structure (Fig. 2(b)).

    Parameters
    ----------
    mass : float
        Virtual mass m_v in kg, > 0 (small).
    stiffness : float
        Virtual stiffness k_v in N/m, > 0 (large).
    damping : float, optional
        Virtual damping c_v in N s/m, >= 0; the paper uses 0.
    """

    damping: float = 0.0
    _label = "virtual structure"

    @classmethod
    def paper(cls) -> VirtualStructure:
        """Table 1 of the paper: m_v = 1e-5 kg, k_v = 7.0e5 N/m, c_v = 0."""
        return cls(1e-5, 7.0e5, 0.0)


def _check_pair(actuator: ProofMassActuator, vs: VirtualStructure) -> None:
    """Reject a virtual structure that is not much lighter and stiffer than the actuator."""
    if not isinstance(actuator, ProofMassActuator):
        raise TypeError(f"actuator must be a ProofMassActuator, got {type(actuator).__name__}")
    if not isinstance(vs, VirtualStructure):
        raise TypeError(f"vs must be a VirtualStructure, got {type(vs).__name__}")
    mmax = actuator.mass / MIN_SEPARATION
    if vs.mass > mmax:
        raise ParameterError(
            f"virtual structure mass = {vs.mass!r} kg; allowed range: (0, {mmax!r}] kg "
            f"(at least {MIN_SEPARATION:g} x lighter than the actuator mass {actuator.mass!r} kg, "
            "otherwise eq (4) cannot hold)"
        )
    kmin = actuator.stiffness * MIN_SEPARATION
    if vs.stiffness < kmin:
        raise ParameterError(
            f"virtual structure stiffness = {vs.stiffness!r} N/m; allowed range: >= {kmin!r} N/m "
            f"(at least {MIN_SEPARATION:g} x the actuator stiffness {actuator.stiffness!r} N/m, "
            "otherwise eq (4) cannot hold)"
        )


def vco_state_space(actuator: ProofMassActuator, vs: VirtualStructure) -> ct.StateSpace:
    """Actuator + virtual structure, eqs (6)-(8).

    States ``[x_v, x_0, xd_v, xd_0]`` (m, m/s), inputs ``[w, u]`` (N) where
    ``w = c_v xd_1 + k_v x_1`` is the force of eq (5) exerted by the actual
    structure, outputs ``[x_v, x_0, xd_v, xd_0, a_v]`` with ``a_v`` the
    virtual structure's acceleration (m/s^2).

    Parameters
    ----------
    actuator : ProofMassActuator
    vs : VirtualStructure

    Returns
    -------
    control.StateSpace
    """
    _check_pair(actuator, vs)
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    mv, kv, cv = vs.mass, vs.stiffness, vs.damping
    A = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [-(k0 + kv) / mv, k0 / mv, -(c0 + cv) / mv, c0 / mv],
            [k0 / m0, -k0 / m0, c0 / m0, -c0 / m0],
        ]
    )
    B = np.array([[0.0, 0.0], [0.0, 0.0], [1.0 / mv, -1.0 / mv], [0.0, 1.0 / m0]])
    C = np.vstack([np.eye(4), A[2:3, :]])
    D = np.vstack([np.zeros((4, 2)), B[2:3, :]])
    return ct.ss(
        A, B, C, D,
        inputs=["w", "u"],
        outputs=["x_v", "x_0", "xd_v", "xd_0", "a_v"],
        states=["x_v", "x_0", "xd_v", "xd_0"],
        name="vco",
    )


def transmissibility(actuator: ProofMassActuator, vs: VirtualStructure) -> ct.TransferFunction:
    """T_xv x1(s) = X_v(s)/X_1(s) of eq (3) as a transfer function.

    Parameters
    ----------
    actuator : ProofMassActuator
        Its m_0, c_0, k_0 enter the numerator and denominator.
    vs : VirtualStructure
        Its m_v, c_v, k_v set the corner of the pass band.

    Returns
    -------
    control.TransferFunction
        Dimensionless, input ``x_1``, output ``x_v``; ~1 inside :func:`valid_band` (eq (4)).
    """
    _check_pair(actuator, vs)
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    mv, kv, cv = vs.mass, vs.stiffness, vs.damping
    act = np.array([m0, c0, k0])
    num = np.polymul(act, [cv, kv])
    den = np.polysub(
        np.polymul([mv, c0 + cv, k0 + kv], act), np.polymul([c0, k0], [c0, k0])
    )
    return ct.tf(num, den, inputs="x_1", outputs="x_v", name="T_xv_x1")


def _eq9_roots_rad(actuator: ProofMassActuator, vs: VirtualStructure) -> tuple[float, float]:
    """The two Omega > 0 where eq (9) holds with equality (rad/s)."""
    m0, k0 = actuator.mass, actuator.stiffness
    mv, kv = vs.mass, vs.stiffness
    # Multiplying (9) by m_v k_0 gives  -m_v x^2 + (k_v + k_0 + m_v k_0/m_0) x - k_v k_0/m_0 > 0
    # with x = Omega^2: the characteristic equation of the undamped 2DOF system.
    b = kv + k0 + mv * k0 / m0
    c = kv * k0 / m0
    disc = math.sqrt(b * b - 4 * mv * c)
    x_hi = (b + disc) / (2 * mv)
    x_lo = c / (mv * x_hi)  # product of the roots, avoids cancellation
    return math.sqrt(x_lo), math.sqrt(x_hi)


def _eq9_margin(actuator, vs, omega: float) -> float:
    """Left minus right side of eq (9) at omega (rad/s); > 0 where (9) holds."""
    m0, k0 = actuator.mass, actuator.stiffness
    mv, kv = vs.mass, vs.stiffness
    a = omega**2 / k0 - 1.0 / m0
    return (a * kv + omega**2) / mv - a * omega**2


def valid_band(actuator: ProofMassActuator, vs: VirtualStructure) -> tuple[float, float]:
    """Frequency band (Hz) in which the design condition eq (9) holds.

    Returns the *exact* roots of eq (9), which are the two undamped natural
    frequencies of the actuator + virtual-structure 2DOF system with the actual
    structure held fixed. For Table 1 these are about 20.99 Hz and 42.2 kHz.
    The paper's 20.6 Hz and 40.3 kHz are read graphically off the Bode plot of
    T_xv x1 (Fig. 3) and are not roots of (9); we return the exact roots
    because they are reproducible and are what :func:`check_design_condition`
    tests against.

    Parameters
    ----------
    actuator : ProofMassActuator
        m_0, k_0: the lower edge lies near its suspension mode sqrt(k_0/m_0).
    vs : VirtualStructure
        m_v, k_v: the upper edge lies near sqrt(k_v/m_v).

    Returns
    -------
    (f_low, f_high) : tuple of float
        Band edges in Hz; eq (9) holds strictly inside.
    """
    _check_pair(actuator, vs)
    lo, hi = _eq9_roots_rad(actuator, vs)
    return lo / (2 * math.pi), hi / (2 * math.pi)


def check_design_condition(
    actuator: ProofMassActuator, vs: VirtualStructure, f_low: float, f_high: float
) -> None:
    """Raise ParameterError unless eq (9) holds on the control band [f_low, f_high] Hz.

    The message names the violating edge, the valid band and the violation
    in Hz and as a fraction.

    Parameters
    ----------
    actuator : ProofMassActuator
    vs : VirtualStructure
    f_low, f_high : float
        Lower and upper edge of the control band in Hz (Omega_1, Omega_2 of eq (9)).

    Raises
    ------
    ParameterError
        If an edge violates eq (9) or the band is empty.
    """
    f_low = v.positive("f_low", f_low, "Hz")
    f_high = v.positive("f_high", f_high, "Hz")
    if f_high <= f_low:
        raise ParameterError(f"f_high = {f_high!r} Hz must be greater than f_low = {f_low!r} Hz")
    lo, hi = valid_band(actuator, vs)
    problems = []
    if _eq9_margin(actuator, vs, 2 * math.pi * f_low) <= 0:
        problems.append(
            f"lower edge f_low = {f_low:.6g} Hz violates eq (9): it is {lo - f_low:.4g} Hz "
            f"({(lo - f_low) / lo:.2%}) below the valid lower limit {lo:.6g} Hz"
        )
    if _eq9_margin(actuator, vs, 2 * math.pi * f_high) <= 0:
        problems.append(
            f"upper edge f_high = {f_high:.6g} Hz violates eq (9): it is {f_high - hi:.4g} Hz "
            f"({(f_high - hi) / hi:.2%}) above the valid upper limit {hi:.6g} Hz"
        )
    if problems:
        raise ParameterError("; ".join(problems))


def propose_virtual_structure(
    actuator: ProofMassActuator, f_low: float, f_high: float, margin: float = 10.0
) -> VirtualStructure:
    """Propose (m_v, k_v) so that eq (9) holds on [f_low, f_high] with a frequency margin.

    k_v is set to 200 k_0 (the Table 1 ratio) and m_v so that the upper root
    of eq (9) lies ``margin`` times above ``f_high``; the lower root then sits
    just below the actuator resonance. A lower band edge at or below the
    actuator's own resonance cannot be met by any virtual structure (the lower
    root of (9) tends to sqrt(k_0/m_0) as k_v grows).

    Parameters
    ----------
    actuator : ProofMassActuator
    f_low, f_high : float
        Control band in Hz.
    margin : float, optional
        Ratio of the upper valid-band edge to ``f_high`` (> 1, default 10).

    Returns
    -------
    VirtualStructure
    """
    f_low = v.positive("f_low", f_low, "Hz")
    f_high = v.positive("f_high", f_high, "Hz")
    margin = v.in_range("margin", margin, 1.0, math.inf, lo_open=True)
    fa = actuator.natural_frequency_hz
    if f_low <= fa:
        raise ParameterError(
            f"f_low = {f_low!r} Hz; allowed range: > {fa:.6g} Hz (the actuator's natural "
            "frequency, below which eq (9) fails for every virtual structure)"
        )
    if f_high <= f_low:
        raise ParameterError(f"f_high = {f_high!r} Hz must be greater than f_low = {f_low!r} Hz")
    # Choose k_v >> k_0 (200 x, as Table 1) and set m_v from the upper root.
    kv = max(200.0 * actuator.stiffness, MIN_SEPARATION * actuator.stiffness)
    w_hi = 2 * math.pi * f_high * margin
    # Upper root approx (k_v + k_0 + m_v k_0/m_0)/m_v ~ w_hi^2; solve exactly for m_v:
    # m_v w^4 - (k_v + k_0 + m_v k_0/m_0) w^2 + k_v k_0/m_0 = 0 (linear in m_v).
    k0, m0 = actuator.stiffness, actuator.mass
    mv = ((kv + k0) * w_hi**2 - kv * k0 / m0) / (w_hi**4 - w_hi**2 * k0 / m0)
    mv = min(mv, m0 / MIN_SEPARATION)
    vs = VirtualStructure(mv, kv, 0.0)
    check_design_condition(actuator, vs, f_low, f_high)
    return vs


def actual_system(structure, actuator: ProofMassActuator) -> ct.StateSpace:
    """Actuator mounted on an actual structure, no virtual structure (Fig. 2(a)).

    Parameters
    ----------
    structure : any form :func:`hinf_casadi.structures.as_structure` accepts, with a model
        The controlled object (force at the actuator point, N, to the acceleration
        there, m/s^2): an SDOFStructure, a PlateStructure, a SISO StateSpace or
        TransferFunction, or any Structure with a state space.
    actuator : ProofMassActuator
        The *actual* actuator (possibly with parameter errors).

    Returns
    -------
    control.StateSpace
        Inputs ``[f, u]`` (disturbance force on the structure, actuator
        command force, N), output ``[a_1]`` (structure acceleration at the
        actuator point, m/s^2). States are the structure's followed by the
        actuator stroke ``r = x_0 - x_1`` and its rate.

    Raises
    ------
    ParameterError
        ``structure`` is None (use the design model's vco_state_space) or measured
        data without a state space.
    """
    st = as_structure(structure)
    if st is None:
        raise ParameterError("structure = None; allowed: a structure (the design model, "
                             "actuator + virtual structure, is vco_state_space)")
    G = st.state_space()
    if G is None:
        raise ParameterError(
            f"structure is {st.describe()}: measured data have no state space, so no "
            "state-space loop can be built; the data-based analyses (robustness, "
            "peak_reduction, Implementation.passivity.check) accept it")
    if not isinstance(actuator, ProofMassActuator):
        raise TypeError(f"actuator must be a ProofMassActuator, got {type(actuator).__name__}")
    m0, k0, c0 = actuator.mass, actuator.stiffness, actuator.damping
    As, Bs, Cs, Ds = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    ns = As.shape[0]
    # Force on the structure: F = f - u + k0 r + c0 rd  (r = x0 - x1).
    # Stroke: m0 (rdd + a1) + c0 rd + k0 r = u  =>  rdd = (u - c0 rd - k0 r)/m0 - a1.
    # a1 = Cs xs + Ds F.
    Fx = np.concatenate([np.zeros(ns), [k0, c0]])  # F = Fx @ x + f - u
    A = np.zeros((ns + 2, ns + 2))
    B = np.zeros((ns + 2, 2))
    A[:ns, :ns] = As
    A[:ns, :] += Bs @ Fx[None, :]
    B[:ns, 0] = Bs[:, 0]
    B[:ns, 1] = -Bs[:, 0]
    a1_x = np.concatenate([Cs[0], [0.0, 0.0]]) + Ds[0, 0] * Fx
    a1_u = np.array([Ds[0, 0], -Ds[0, 0]])
    A[ns, ns + 1] = 1.0
    A[ns + 1, :] = -a1_x
    A[ns + 1, ns] += -k0 / m0
    A[ns + 1, ns + 1] += -c0 / m0
    B[ns + 1, :] = -a1_u + np.array([0.0, 1.0 / m0])
    C = a1_x[None, :]
    D = a1_u[None, :]
    states = [f"s{i}" for i in range(ns)]
    if isinstance(st, _SDOF):
        states = ["x_1", "xd_1"]
    return ct.ss(A, B, C, D, inputs=["f", "u"], outputs=["a_1"],
                 states=states + ["r", "rd"], name="actual_system")


def __getattr__(name):
    return moved_attribute(__name__, name, _MOVED)
