"""Structures made to order: passive N-DOF chains, random sets of them, sampled FRFs.

:func:`chain_structure` returns a ``control.StateSpace`` (accepted wherever a
structure is, through :func:`~hinf_casadi.structures.as_structure`);
:func:`random_chain_structures` draws seeded sets for Monte-Carlo checks;
:func:`damped_chain` hangs a chain behind a grounded damper (a known floor of Re Z_s);
:func:`single_mode_structures` draws light single-mode structures; :func:`sample_frd`
turns a model into measured-like data, optionally with seeded noise.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from .. import _validate as v
from ..exceptions import ParameterError
from ..lft import frf
from .coerce import as_structure
from .kind import MIN_POINTS
from .sdof import SDOFStructure

__all__ = ["chain_structure", "damped_chain", "random_chain_structures", "single_mode_structures",
           "sample_frd"]


def chain_structure(masses, stiffnesses, damping_ratios, at: int = 0) -> ct.StateSpace:
    """A passive N-DOF chain: masses in series on springs and dampers, the first grounded.

    Mass i is joined to mass i - 1 (mass 0 to the ground) by spring k_i and a
    damper c_i; the dampers are set so that each spring-mass pair i has damping
    ratio ``damping_ratios[i]`` on its own (c_i = 2 zeta_i sqrt(k_i m_i)). Every
    such chain is passive: its driving-point mobility is positive real.

    Parameters
    ----------
    masses, stiffnesses, damping_ratios : sequence of float
        m_i in kg (> 0), k_i in N/m (> 0), zeta_i (>= 0), all of length N >= 1.
    at : int
        Index of the mass where the actuator is attached (force in, acceleration out).

    Returns
    -------
    control.StateSpace
        Force (N) at mass ``at`` to its acceleration (m/s^2); 2N states
        (positions then velocities). Accepted wherever a structure is.

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> G = hc.chain_structure([1.2], [1e6], [0.005])   # the paper's SDOF object, nearly
    >>> G.nstates, G.ninputs, G.noutputs
    (2, 1, 1)
    """
    m = np.array([v.positive(f"masses[{i}]", x, "kg") for i, x in enumerate(masses)])
    n = m.size
    if n == 0:
        raise ParameterError("masses is empty; allowed: at least one mass")
    if len(stiffnesses) != n or len(damping_ratios) != n:
        raise ParameterError(f"masses, stiffnesses and damping_ratios have lengths {n}, "
                             f"{len(stiffnesses)}, {len(damping_ratios)}; allowed: equal")
    k = np.array([v.positive(f"stiffnesses[{i}]", x, "N/m") for i, x in enumerate(stiffnesses)])
    z = np.array([v.nonnegative(f"damping_ratios[{i}]", x) for i, x in enumerate(damping_ratios)])
    at = v.integer("at", at, 0, n - 1)
    c = 2.0 * z * np.sqrt(k * m)
    Kmat = np.zeros((n, n))
    Cmat = np.zeros((n, n))
    for i in range(n):
        Kmat[i, i] += k[i]
        Cmat[i, i] += c[i]
        if i > 0:
            for M, val in ((Kmat, k[i]), (Cmat, c[i])):
                M[i - 1, i - 1] += val
                M[i - 1, i] -= val
                M[i, i - 1] -= val
    minv = 1.0 / m
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-minv[:, None] * Kmat, -minv[:, None] * Cmat]])
    B = np.zeros((2 * n, 1))
    B[n + at, 0] = minv[at]
    C = A[n + at:n + at + 1, :].copy()
    D = np.array([[minv[at]]])
    return ct.ss(A, B, C, D, inputs=["f"], outputs=["a_1"],
                 states=[f"x_{i}" for i in range(n)] + [f"xd_{i}" for i in range(n)],
                 name=f"chain{n}_at{at}")


def damped_chain(chain, mass_kg: float, stiffness_n_per_m: float, damping_ns_per_m: float,
                 coupling_n_per_m: float) -> ct.StateSpace:
    """A passive chain hung by a spring from an attachment mass on a grounded spring and damper.

    The actuator drives the attachment mass m_a, which sits on k_a || c to the ground;
    the chain (a driving-point model such as :func:`chain_structure` returns, force in,
    acceleration of its attachment point out) hangs from it by the spring k_c. Then
    Z_s = m_a s + c + k_a / s + Z_(k_c in series with the chain), so Re Z_s(j w) >= c at
    every frequency: a structure whose own driving-point damping is known to be at
    least ``damping_ns_per_m``.

    Parameters
    ----------
    chain : control.StateSpace
        The hung chain: a :func:`chain_structure` model (states: displacements, then
        velocities; input the force at its attachment mass).
    mass_kg, stiffness_n_per_m, damping_ns_per_m, coupling_n_per_m : float
        m_a (kg), k_a (N/m), c (N s/m) and k_c (N/m).

    Returns
    -------
    control.StateSpace
        Force (N) -> acceleration of the attachment mass (m/s^2).
    """
    m_a, k_a, c, k_c = (float(x) for x in (mass_kg, stiffness_n_per_m, damping_ns_per_m,
                                            coupling_n_per_m))
    A, B = np.asarray(chain.A, dtype=float), np.asarray(chain.B, dtype=float)
    nc = A.shape[0]
    # the chain's attachment displacement: the state whose velocity the force drives
    at = int(np.flatnonzero(B[:, 0])[0]) - nc // 2
    Af = np.zeros((nc + 2, nc + 2))
    Af[0, 1] = 1.0
    Af[1, 0] = -(k_a + k_c) / m_a
    Af[1, 1] = -c / m_a
    Af[1, 2 + at] = k_c / m_a
    Af[2:, 2:] = A
    Af[2:, 0] += B[:, 0] * k_c
    Af[2:, 2 + at] -= B[:, 0] * k_c
    Bf = np.zeros((nc + 2, 1))
    Bf[1, 0] = 1.0 / m_a
    return ct.ss(Af, Bf, Af[1:2, :].copy(), [[1.0 / m_a]], inputs=["f"], outputs=["a_1"],
                 name="damped_chain")


def random_chain_structures(count: int, seed: int = 0, *, max_dof: int = 4,
                            mass_kg=(0.2, 3.0), stiffness_n_per_m=(1e4, 3e6),
                            damping_ratio=(0.002, 0.05)) -> list[ct.StateSpace]:
    """Seeded random passive chains (:func:`chain_structure`) for Monte-Carlo checks.

    N is uniform in 1..max_dof, masses, stiffnesses and damping ratios
    log-uniform in their ranges, the actuator at a uniformly chosen mass.

    Parameters
    ----------
    count : int
        Number of structures (>= 1).
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same list.
    max_dof : int
        Largest number of masses (>= 1).
    mass_kg, stiffness_n_per_m, damping_ratio : (float, float)
        Ranges (lo, hi), 0 < lo <= hi.

    Returns
    -------
    list of control.StateSpace
    """
    count = v.integer("count", count, 1, None)
    max_dof = v.integer("max_dof", max_dof, 1, None)
    rng = np.random.default_rng(v.integer("seed", seed, 0, None))
    ranges = {}
    for name, (lo, hi) in (("mass_kg", mass_kg), ("stiffness_n_per_m", stiffness_n_per_m),
                           ("damping_ratio", damping_ratio)):
        lo, hi = v.positive(f"{name}[0]", lo), v.positive(f"{name}[1]", hi)
        if hi < lo:
            raise ParameterError(f"{name} = ({lo!r}, {hi!r}); allowed: lo <= hi")
        ranges[name] = (math.log(lo), math.log(hi))
    out = []
    for _ in range(count):
        n = int(rng.integers(1, max_dof + 1))
        draw = {name: np.exp(rng.uniform(*r, size=n)) for name, r in ranges.items()}
        out.append(chain_structure(draw["mass_kg"], draw["stiffness_n_per_m"],
                                   draw["damping_ratio"], at=int(rng.integers(0, n))))
    return out


def single_mode_structures(count: int, seed: int = 0, *, frequency_hz=(10.0, 3e4),
                           mass_kg=(0.05, 1.0), damping_ratio=(0.002, 0.01)) -> list:
    """Seeded light single-mode structures (:class:`SDOFStructure`) for Monte-Carlo checks.

    Natural frequency, modal mass and damping ratio are log-uniform in their ranges;
    the stiffness follows from the frequency and the mass.

    Parameters
    ----------
    count : int
        Number of structures (>= 1).
    seed : int
        Seed of ``numpy.random.default_rng``.
    frequency_hz, mass_kg, damping_ratio : (float, float)
        Ranges (lo, hi), 0 < lo <= hi.

    Returns
    -------
    list of SDOFStructure
    """
    count = v.integer("count", count, 1, None)
    rng = np.random.default_rng(v.integer("seed", seed, 0, None))
    logs = []
    for name, (lo, hi) in (("frequency_hz", frequency_hz), ("mass_kg", mass_kg),
                           ("damping_ratio", damping_ratio)):
        lo, hi = v.positive(f"{name}[0]", lo), v.positive(f"{name}[1]", hi)
        if hi < lo:
            raise ParameterError(f"{name} = ({lo!r}, {hi!r}); allowed: lo <= hi")
        logs.append((math.log(lo), math.log(hi)))
    out = []
    for _ in range(count):
        f, m, z = (math.exp(rng.uniform(*r)) for r in logs)
        k = m * (2 * math.pi * f) ** 2
        out.append(SDOFStructure(m, k, 2.0 * z * math.sqrt(k * m)))
    return out


def sample_frd(structure, frequency_hz, *, noise: float = 0.0, seed: int | None = None,
               name: str | None = None) -> ct.FrequencyResponseData:
    """A structure's accelerance sampled as FRD, optionally with seeded relative noise.

    Parameters
    ----------
    structure : SDOFStructure, control.StateSpace, control.TransferFunction or PlateStructure
        Force -> acceleration at the actuator point.
    frequency_hz : array_like
        Strictly increasing frequencies (Hz, > 0).
    noise : float
        Relative complex noise: each value is multiplied by 1 + noise (e1 + j e2) / sqrt(2)
        with e1, e2 standard normal, so E|error|^2 = noise^2 |G|^2 (0.01 = 1 %).
    seed : int, optional
        Seed of ``numpy.random.default_rng`` (required when ``noise > 0``).
    name : str, optional
        Name of the FRD (default: the model's name + ``"_frd"``).

    Returns
    -------
    control.FrequencyResponseData
        Input ``f``, output ``a_1``, ``omega`` in rad/s.

    Examples
    --------
    >>> import numpy as np, hinf_casadi as hc
    >>> from hinf_casadi.structures import sample_frd
    >>> d = sample_frd(hc.SDOFStructure.paper(), np.geomspace(1, 1e4, 50))
    >>> d.frdata.shape
    (1, 1, 50)
    """
    st = as_structure(structure)
    G = None if st is None else st.state_space()
    if G is None:
        raise ParameterError(f"structure = {structure!r}; allowed: a model with a state space "
                             "(sample_frd samples a model)")
    f = np.asarray(frequency_hz, dtype=float).ravel()
    if f.size < MIN_POINTS or not np.all(np.isfinite(f)) or np.any(f <= 0) \
            or np.any(np.diff(f) <= 0):
        raise ParameterError(f"frequency_hz has {f.size} values; allowed: >= {MIN_POINTS} "
                             "strictly increasing finite frequencies > 0 Hz")
    noise = v.nonnegative("noise", noise)
    g = frf(G, 2 * math.pi * f)[:, 0, 0]
    if noise > 0:
        if seed is None:
            raise ParameterError("noise > 0 needs a seed (reproducible data); allowed: an int")
        rng = np.random.default_rng(v.integer("seed", seed, 0, None))
        e = rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)
        g = g * (1.0 + noise * e / math.sqrt(2.0))
    label = name if name is not None else f"{getattr(G, 'name', 'structure')}_frd"
    return ct.frd(g.reshape(1, 1, -1), 2 * math.pi * f, inputs="f", outputs="a_1", name=label)
