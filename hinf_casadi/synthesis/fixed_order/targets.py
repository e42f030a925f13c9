"""Requirement-based fixed-order design: the targets of one call and their refinement.

:class:`Targets` turns an objective and constraints
(:mod:`hinf_casadi.synthesis.requirements`) into the NLP's requirement blocks
(:class:`~.goals.GoalSpec`) and their data, and checks a solved point with the
*exact* certificates: :func:`hinf_casadi.passivity` (beta*), the closed-form
worst-case added damping over the box, :func:`hinf_casadi.robustness` (alpha*),
:func:`hinf_casadi.certify` (gamma). Where a certificate finds a point worse
than the NLP's samples claim, that point (a frequency, or a frequency and a box
point, or a box point) becomes a new sample and IPOPT is re-run, as the
H-infinity samples are refined where ``hinf_norm`` finds the peak.

:class:`RequirementSolver` is the :class:`~.solve.StartSolver` of such a call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ...exceptions import ParameterError
from ...lft import frf
from ...models import actual_system, vco_state_space
from ...uncertainty import ActuatorUncertainty
from ..implemented import FLOOR_TOL_NS_PER_M
from ..requirements import (
    AddedDamping,
    Hinf,
    MaxPoleFrequency,
    Passivity,
    RobustStability,
    StrictlyProper,
)
from .goals import ACT_FIELDS, CORNERS, GoalSpec
from .solve import (
    OK_STATUS,
    PROX_LADDER,
    STALL_ROUNDS,
    Candidate,
    StartSolver,
    _Check,
    _Round,
)

__all__ = ["Targets", "RequirementSolver", "split_requirements"]

#: base and refinement sample counts of the passivity frequencies
N_PAS_BASE, N_PAS_REFINE = 36, 12
#: passivity-floor frequencies (each with the 4 corners) below and above fs/2 (or the
#: actuator's modes without a chain), and refinement samples (frequency, box point)
N_FLOOR_LOW, N_FLOOR_HIGH, N_FLOOR_REFINE = 44, 64, 24
#: the chain template of :meth:`Targets.chain_templates` (rad/s, N s/m, kg, Hz)
_CHAIN_TEMPLATE = {"fs": 10e3, "mass": 0.2013, "gain": 75.17, "wz": 2566.0, "w1": 665.6,
                   "w2": 9270.4, "extra_hz": 1500.0,
                   "extra_gain": 0.3}
#: a chain's floor samples reach this multiple of fs (the multiplier decays with the filter)
FLOOR_FS_MULTIPLE = 6.0
#: added-damping frequencies in the band (each with the 4 corners), and refinement pairs
N_DMP_FREQ, N_DMP_REFINE = 10, 16
#: the NLP demands this much more (relative) than a bound, so that the continuous
#: certificate between the samples meets the bound itself
TIGHTEN = 2e-4
#: robust-stability sample frequencies (zero exclusion), and refinement frequencies
N_RS_BASE, N_RS_REFINE = 30, 10
#: damping ratio every nominal closed-loop pole keeps in requirement designs whose
#: objective is not gamma: maximizing added damping otherwise drives a loop mode onto the
#: imaginary axis (a 31 Hz pole with zeta = 1e-7 on the paper's plant), where no finite
#: frequency sampling of the robust-stability rows can follow it
MIN_CL_DAMPING = 5e-3
#: IPOPT statuses after which the point is still refined (the samples may not yet bound
#: the objective; the final status is reported as it is)
CONTINUE_STATUS = ("Maximum_Iterations_Exceeded",)
#: proximal weights of the damping and beta objectives (a step of O(1) in the scaled
#: coordinates per solve; a failed solve retries with the next)
PROX_STEPS = (1e-2, 1e-1, 1.0)
#: refinement rounds of one start of a requirement design (at most ``max_refinements``)
REQUIREMENT_ROUNDS = 6
#: at most this many extra rounds after an iteration limit without any violated target
CONTINUE_ROUNDS = 3
#: a target counts as met by the NLP's point when the certificate is within this
#: relative distance of what the NLP's samples claim
TARGET_RTOL = 1e-6


def _damping_minima(K, actuator, box, band_hz) -> list:
    """Refined local minima (f_hz, worst-case Re Z_a) of the added damping over a band, lowest
    first (the first is the band's minimum)."""
    from scipy import optimize

    from ...robust.passivity import added_damping_bounds

    f1, f2 = band_hz
    f = np.geomspace(f1, f2, max(64, int(200 * math.log10(f2 / f1))))
    y = added_damping_bounds(K, actuator=actuator, uncertainty=box, frequency_hz=f)[1]
    idx = [i for i in range(f.size) if (i == 0 or y[i] <= y[i - 1])
           and (i == f.size - 1 or y[i] <= y[i + 1])]
    out = []
    for i in sorted(idx, key=lambda j: y[j])[:6]:
        lo, hi = f[max(i - 1, 0)], f[min(i + 1, f.size - 1)]
        best = (float(f[i]), float(y[i]))
        if hi > lo:
            r = optimize.minimize_scalar(
                lambda x: float(
                    added_damping_bounds(
                        K, actuator=actuator, uncertainty=box, frequency_hz=[math.exp(x)]
                    )[1][0]
                ),
                bounds=(math.log(lo), math.log(hi)),
                method="bounded",
                options={"xatol": 1e-10},
            )
            if r.fun < best[1]:
                best = (math.exp(float(r.x)), float(r.fun))
        out.append(best)
    return sorted(out, key=lambda p: p[1])


def _numerator_floor(st, scale, fraction: float = 0.1) -> np.ndarray:
    """Variable scales whose numerator entries are at least ``fraction`` of the largest.

    The engine scales each coordinate by its start value; a template's small extra
    sections (gains 1e-3) would then stay frozen. Requirement designs let every
    numerator grow to the size of the main section's in O(1) steps.
    """
    out = np.array(scale, dtype=float)
    num = np.ones(out.size, dtype=bool)
    i = 0
    for s_ in st.sizes:
        num[i:i + s_] = False                 # denominator coefficients keep their scale
        i += st.section_len(s_)
    if num.any():
        out[num] = np.maximum(out[num], fraction * float(out[num].max()))
    return out


def split_requirements(objective, constraints) -> tuple:
    """Validate the requirement types; (objective, constraints, options for the engine).

    MaxPoleFrequency and StrictlyProper map to the engine's ``max_pole_hz`` and
    ``strictly_proper`` options; at most one of each other kind is allowed.
    """
    objective = Hinf() if objective is None else objective
    kinds = (Hinf, RobustStability, Passivity, AddedDamping, MaxPoleFrequency, StrictlyProper)
    if not isinstance(objective, kinds):
        raise ParameterError(f"objective = {objective!r}; allowed: one of hc.Hinf(), "
                             "hc.RobustStability(), hc.Passivity(), hc.AddedDamping(...)")
    if isinstance(constraints, kinds):
        constraints = [constraints]
    try:
        constraints = tuple(constraints)
    except TypeError:
        raise ParameterError(f"constraints = {constraints!r}; allowed: a sequence of "
                             "requirement objects") from None
    opts = {}
    seen = {type(objective)}
    for c in constraints:
        if not isinstance(c, kinds):
            raise ParameterError(f"constraints contain {c!r}; allowed: hc.Hinf(at_most=...), "
                                 "hc.RobustStability(...), hc.Passivity(...), "
                                 "hc.AddedDamping(..., at_least=...), hc.MaxPoleFrequency(hz), "
                                 "hc.StrictlyProper()")
        if type(c) in seen:
            raise ParameterError(f"{c.name} appears more than once among the objective and "
                                 "constraints; allowed: one requirement of each kind")
        seen.add(type(c))
        if isinstance(c, MaxPoleFrequency):
            opts["max_pole_hz"] = c.hz
        elif isinstance(c, StrictlyProper):
            opts["strictly_proper"] = True
    return objective, constraints, opts


@dataclass
class Targets:
    """The requirement blocks of one call: what is sampled, and the exact checks.

    Build with :meth:`from_requirements`; the attributes are the resolved goals.
    """

    plant: object
    scaling: object
    objective: object
    constraints: tuple
    spec: GoalSpec
    hinf_max: float | None = None
    pas: Passivity | None = None
    pas_box: ActuatorUncertainty | None = None
    dmp: AddedDamping | None = None
    dmp_box: ActuatorUncertainty | None = None
    rs: RobustStability | None = None
    rs_box: ActuatorUncertainty | None = None
    act: np.ndarray = field(default_factory=lambda: np.ones(len(ACT_FIELDS)))
    dsp: object = None               # the DSP chain of the implemented-loop rows (or None)

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_requirements(cls, plant, scaling, objective, constraints) -> Targets:
        """Resolve the requirements on a plant (ParameterError when one does not apply)."""
        objective.validate(plant, "objective")
        for c in constraints:
            c.validate(plant, "constraint")
        reqs = (objective, *constraints)

        def find(kind):
            return next((r for r in reqs if isinstance(r, kind)), None)

        hinf, pas, dmp, rs = find(Hinf), find(Passivity), find(AddedDamping), \
            find(RobustStability)
        kind = {Hinf: "hinf", AddedDamping: "damping", Passivity: "passivity"}.get(
            type(objective))
        if kind is None:
            raise ParameterError(f"objective = {objective.name}: maximizing alpha* is not "
                                 "supported by the fixed-order engine; allowed objectives: "
                                 "Hinf, Passivity, AddedDamping (use RobustStability as a "
                                 "constraint)")
        unc = plant.uncertainty
        t = cls(plant, scaling, objective, tuple(constraints), GoalSpec())
        t.hinf_max = hinf.at_most if hinf is not None and objective is not hinf else None
        if pas is not None:
            t.pas, t.pas_box = pas, pas.uncertainty or unc
        if dmp is not None:
            t.dmp, t.dmp_box = dmp, dmp.uncertainty or unc
        if rs is not None:
            t.rs, t.rs_box = rs, rs.uncertainty or unc
        chains = {r.dsp for r in (pas, dmp) if r is not None and r.dsp is not None}
        if len(chains) > 1:
            raise ParameterError("Passivity and AddedDamping are evaluated on different DSP "
                                 "chains; allowed: one chain (synthesize(..., dsp=...))")
        t.dsp = chains.pop() if chains else None
        if t.dsp is not None and (rs is not None or hinf is not None):
            raise ParameterError(
                f"{(rs or hinf).name} with a DSP chain: the H-infinity and zero-exclusion rows "
                "describe the continuous loop, not the implemented one; allowed with dsp: "
                "AddedDamping, Passivity, MaxPoleFrequency, StrictlyProper (check robust "
                "stability of the implementation with hc.implement(design, structure=...))")
        floor = pas is not None and pas.floor
        n_pas = 0 if pas is None else (4 * (N_FLOOR_LOW + N_FLOOR_HIGH) + N_FLOOR_REFINE
                                       if floor else N_PAS_BASE + N_PAS_REFINE)
        n_rs = N_RS_BASE + N_RS_REFINE if rs is not None else 0
        t.spec = GoalSpec(
            objective=kind,
            hinf=("objective" if kind == "hinf" else ("constraint" if t.hinf_max else None)),
            n_pas=n_pas,
            n_dmp=4 * N_DMP_FREQ + N_DMP_REFINE if dmp is not None else 0,
            n_rs=n_rs, k_stable=pas is not None or dmp is not None,
            min_damping=MIN_CL_DAMPING if kind != "hinf" else 0.0,
            floor=floor, sampled=t.dsp is not None and dmp is not None)
        if plant.actuator is not None:
            a = plant.actuator
            pb = t.pas_box or ActuatorUncertainty(0.0, 0.0)
            db = t.dmp_box or ActuatorUncertainty(0.0, 0.0)
            gain = float(scaling.u_scale[0] / scaling.y_scale[0])
            t.act = np.array([a.mass, a.stiffness, a.damping, pb.stiffness, pb.damping,
                              db.stiffness, db.damping, gain, scaling.time_scale, a.damping])
        return t

    def chain_templates(self, order: int) -> list:
        """Starts of a design for a DSP chain: [(label, K)] in original units (order <= 2).

        A lagged velocity feedback u = g (s + w_z) / ((s + w_1)(s + w_2)) a, found by a
        seeded SLSQP search on the 10 kHz chain of the issue (Table 1 actuator, delay 1,
        Butterworth(4) at fs/4, floor 50 N s/m above 1 kHz: 15 N s/m in band after the
        NLP), its poles and zero scaled with fs / 10 kHz and its gain with the actuator
        mass; and the same at a third of the gain (inside the floor on slower chains).
        """
        if self.dsp is None or order < 1:
            return []
        r = self.dsp.fs / _CHAIN_TEMPLATE["fs"]
        mass = self.plant.actuator.mass / _CHAIN_TEMPLATE["mass"]
        w1, w2, wz = (_CHAIN_TEMPLATE[k] * r for k in ("w1", "w2", "wz"))
        g = _CHAIN_TEMPLATE["gain"] * mass
        if order == 1:
            return [("chain lag (first order)", ct.ss(ct.tf([g], [1.0, w1])))]
        out = []
        for scale in (1.0, 1.0 / 3.0):
            K = ct.ss(ct.tf([scale * g, scale * g * wz], np.polymul([1.0, w1], [1.0, w2])))
            # further states: weak band-pass sections just above the band (where the phase
            # of the chain limits the damping), an octave apart, and a first-order lag
            for i in range((order - 2) // 2):
                w = 2 * math.pi * _CHAIN_TEMPLATE["extra_hz"] * r * 2.0 ** i
                K = ct.parallel(K, ct.ss(ct.tf([_CHAIN_TEMPLATE["extra_gain"] * g, 0.0],
                                                [1.0, 1.4 * w, w * w])))
            if order % 2:
                w = 2 * math.pi * _CHAIN_TEMPLATE["extra_hz"] * r
                K = ct.parallel(K, ct.ss(ct.tf([1e-2 * g / w], [1.0, w])))
            out.append((f"chain lagged velocity feedback x {scale:.3g}", K))
        return out

    @property
    def default(self) -> bool:
        """Only the H-infinity objective: the plain engine runs."""
        return self.spec.default

    # ----------------------------------------------------------------- sample sets
    def slot(self, f_hz, dk: float, dc: float) -> list:
        """Implemented-loop sample data: [w~, w~_proto, Re M, Im M, dk, dc] at f_hz."""
        from ..implemented import multiplier, prototype_rad_s

        w0 = self.scaling.time_scale
        f = np.array([float(f_hz)])
        m = multiplier(f, self.dsp)[0]
        return [2 * math.pi * f[0] / w0, float(prototype_rad_s(f, self.dsp)[0]) / w0,
                float(m.real), float(m.imag), float(dk), float(dc)]

    def floor_alias(self, f_hz) -> np.ndarray:
        """The sampled loop's alias term (N s/m per kg^2) at the floor samples ``f_hz``, on
        the requirement's box (0 above fs/2 and without a chain)."""
        from ..implemented import alias_weight

        pas = self.pas
        box = pas.margin if self.spec.objective != "passivity" else 1.0
        return alias_weight(f_hz, self.plant.actuator, self.pas_box, self.dsp,
                            pas.structure_damping_ns_per_m, pas.above_hz, box)

    def floor_slot(self, f_hz, dk: float, dc: float, alias: float | None = None) -> list:
        """A passivity-floor sample: :meth:`slot` + floor / dref (tightened) + alias / dref
        (:meth:`floor_alias`, computed here unless given)."""
        fl = float(self.pas.floor_ns_per_m([f_hz])[0]) * (1 - TIGHTEN)
        if alias is None:
            alias = float(self.floor_alias([f_hz])[0])
        dref = self.act[ACT_FIELDS.index("dref")]
        return self.slot(f_hz, dk, dc) + [fl / dref, alias * (1 + TIGHTEN) / dref]

    def floor_frequencies(self) -> np.ndarray:
        """Floor sample frequencies (Hz): the actuator's box modes, a log grid to fs/2 (or
        to 3000 x the suspension frequency) and, with a chain, a log grid to
        FLOOR_FS_MULTIPLE fs away from the odd multiples of fs/2."""
        a = self.plant.actuator
        fa = math.sqrt(a.stiffness / a.mass) / (2 * math.pi)
        box = self.pas_box
        modes = [math.sqrt(max(a.stiffness + s_ * box.stiffness, 1e-300) / a.mass)
                 / (2 * math.pi) for s_ in (-1.0, 0.0, 1.0)]
        if self.dsp is None:
            lo = np.geomspace(fa / 50.0, fa * 3000.0, N_FLOOR_LOW + N_FLOOR_HIGH - 3)
            return np.sort(np.concatenate([lo, modes]))
        nyq = self.dsp.fs / 2
        near = np.geomspace(modes[0] / 3.0, modes[2] * 3.0, 12)
        low = np.concatenate([np.geomspace(fa / 50.0, nyq * 0.98, N_FLOOR_LOW - 12 - 3 - 4),
                              nyq * np.array([0.99, 0.995, 0.999, 1.0])])
        high = np.geomspace(nyq * 1.02, FLOOR_FS_MULTIPLE * self.dsp.fs, N_FLOOR_HIGH)
        # keep away from (m + 1/2) fs, where the prototype's frequency is infinite
        ph = np.mod(high / self.dsp.fs - 0.5, 1.0)
        high = np.where(np.minimum(ph, 1 - ph) < 0.01, high * 1.011, high)
        return np.sort(np.concatenate([low, near, modes, high]))

    def initial_floor(self) -> list:
        """Floor samples: every frequency of :meth:`floor_frequencies` x the box corners."""
        f = self.floor_frequencies()
        alias = self.floor_alias(f)          # one evaluation per frequency, not per corner
        out = [self.floor_slot(fi, sk, sc, float(ai)) for fi, ai in zip(f, alias, strict=True)
               for sk, sc in CORNERS]
        return out + [out[0]] * N_FLOOR_REFINE

    def initial_pas(self) -> list:
        """Passivity sample frequencies (scaled rad/s): a log grid around the actuator's modes."""
        if self.spec.floor:
            return self.initial_floor()
        a, w0 = self.plant.actuator, self.scaling.time_scale
        wn = math.sqrt(a.stiffness / a.mass)
        w = np.geomspace(wn / 50.0, wn * 3000.0, N_PAS_BASE)
        box = self.pas_box
        modes = [math.sqrt(max(a.stiffness + s * box.stiffness, 1e-300) / a.mass)
                 for s in (-1.0, 1.0)]
        w[np.argmin(np.abs(w - modes[0]))] = modes[0]
        w[np.argmin(np.abs(w - modes[1]))] = modes[1]
        grid = list(np.sort(w) / w0)
        return grid + [grid[len(grid) // 2]] * N_PAS_REFINE

    def initial_dmp(self) -> list:
        """Damping pairs (scaled w, dk, dc): band frequencies x box corners, then refinements."""
        f1, f2 = self.dmp.band_hz
        w0 = self.scaling.time_scale
        if self.spec.sampled:
            out = [self.slot(f, sk, sc) for f in np.geomspace(f1, f2, N_DMP_FREQ)
                   for sk, sc in CORNERS]
            return out + [out[0]] * N_DMP_REFINE
        out = [(2 * math.pi * f / w0, sk, sc) for f in np.geomspace(f1, f2, N_DMP_FREQ)
               for sk, sc in CORNERS]
        return out + [out[0]] * N_DMP_REFINE

    def initial_rs(self) -> list:
        """Robust-stability sample frequencies (scaled rad/s) over the loop's dynamics."""
        a, w0 = self.plant.actuator, self.scaling.time_scale
        wn = math.sqrt(a.stiffness / a.mass)
        lam = np.linalg.eigvals(self._rs_model()[0])
        mags = np.abs(lam[np.abs(lam) > 0])
        lo, hi = min(wn / 20.0, mags.min()), max(wn * 20.0, mags.max() * 3.0)
        box = self.rs_box
        modes = [math.sqrt(max(a.stiffness + s_ * box.stiffness, 1e-300) / a.mass)
                 for s_ in (-1.0, 0.0, 1.0)]
        # the suspension modes of the box are where robust stability is decided for the
        # design model: half of the samples lie within a factor 3 of them
        n_near = N_RS_BASE // 2
        w = np.concatenate([np.geomspace(lo, hi, N_RS_BASE - n_near),
                            np.geomspace(modes[0] / 3.0, modes[2] * 3.0, n_near)])
        for mode in modes:
            w[int(np.argmin(np.abs(np.log(w / mode))))] = mode
        grid = list(np.sort(w) / w0)
        return grid + [grid[len(grid) // 2]] * N_RS_REFINE

    def _rs_model(self):
        """(A, B, C, D, stroke row) of the RS model with the nominal actuator, u column only.

        The stroke is the displacement the suspension error acts on, signed so that
        the error force (dk k_e + dc c_e s) r acts in the direction of u.
        """
        act = self.plant.actuator
        if self.rs.structure is None:
            G = vco_state_space(act, self.plant.vs)
            A, B, C, D = (np.asarray(M, float) for M in (G.A, G.B, G.C, G.D))
            stroke = np.zeros(A.shape[0])
            stroke[0], stroke[1] = 1.0, -1.0             # r = x_v - x_0
            return A, B[:, 1:2], C[4:5], D[4:5, 1:2], stroke
        G = actual_system(self.rs.structure, act)
        A, B, C, D = (np.asarray(M, float) for M in (G.A, G.B, G.C, G.D))
        stroke = np.zeros(A.shape[0])
        stroke[-2] = -1.0                                # r = x_1 - x_0 (minus the state)
        return A, B[:, 1:2], C, D[:, 1:2], stroke

    def _light_modes(self, K, count: int = 4, zeta_max: float = 0.05) -> list:
        """Scaled frequencies of the least damped nominal closed-loop modes of the RS model."""
        from ...lft import controller_matrices
        from ...robust.loop import loop_arrays

        A, B, C, D, _ = self._rs_model()
        n = A.shape[0]
        Acl = loop_arrays(A, np.hstack([np.zeros((n, 1)), B]), C,
                          np.hstack([np.zeros((1, 1)), D]), controller_matrices(K))[0]
        lam = np.linalg.eigvals(Acl)
        lam = lam[lam.imag > 0]
        zeta = -lam.real / np.abs(lam)
        pick = [i for i in np.argsort(zeta) if zeta[i] < zeta_max][:count]
        return [float(lam[i].imag) / self.scaling.time_scale for i in pick]

    def rs_slots(self, freqs) -> np.ndarray:
        """(n, RS_SLOT) data of the robust-stability samples: w~, P~, h_k, h_c."""
        A, B, C, D, stroke = self._rs_model()
        sc = self.scaling
        w0, su, sy = sc.time_scale, float(sc.u_scale[0]), float(sc.y_scale[0])
        w = np.asarray(freqs, dtype=float) * w0
        Cs = np.vstack([C, stroke[None, :]])
        Ds = np.vstack([D, [[0.0]]])
        R = frf(ct.ss(A, B, Cs, Ds), w)[:, :, 0]        # [P, H_r]
        P, H = R[:, 0] * su / sy, R[:, 1]
        hk = self.rs_box.stiffness * H
        hc = self.rs_box.damping * 1j * w * H
        return np.column_stack([w / w0, P.real, P.imag, hk.real, hk.imag, hc.real, hc.imag])

    def best_angles(self, K_scaled_jw, slots, margin) -> np.ndarray:
        """For each sample, the angle phi maximizing the smallest corner row (a 1-D search)."""
        kr, ki = K_scaled_jw.real, K_scaled_jw.imag
        dr = 1.0 - (kr * slots[:, 1] - ki * slots[:, 2])
        di = -(kr * slots[:, 2] + ki * slots[:, 1])
        corners = [(dr - margin * (sk * slots[:, 3] + sc_ * slots[:, 5]),
                    di - margin * (sk * slots[:, 4] + sc_ * slots[:, 6])) for sk, sc_ in CORNERS]

        def worst(phi):        # phi: (n, m) angles -> smallest corner row, (n, m)
            out = np.full(phi.shape, np.inf)
            for zr, zi in corners:
                out = np.minimum(out, np.cos(phi) * zr[:, None] - np.sin(phi) * zi[:, None])
            return out

        # a coarse scan, then two finer ones around the best angle (a thin value set needs
        # the separating angle to a fraction of a degree)
        phi = np.broadcast_to(np.linspace(-math.pi, math.pi, 360, endpoint=False),
                              (slots.shape[0], 360))
        best = phi[np.arange(phi.shape[0]), np.argmax(worst(phi), axis=1)]
        for half in (math.pi / 180, math.pi / 180 / 50):
            phi = best[:, None] + np.linspace(-half, half, 101)[None]
            best = phi[np.arange(phi.shape[0]), np.argmax(worst(phi), axis=1)]
        return best

    def goal_params(self, pas, dmp, rs, tau, gamma_ref) -> dict:
        """The NLP's requirement data for the current sample sets."""
        wd = self.spec.dmp_width
        out = {"act": self.act, "pas": np.asarray(pas, float).reshape(-1) if pas else np.zeros(0),
               "dmp": np.asarray(dmp, float).reshape(-1, wd) if dmp else np.zeros((0, wd))}
        if self.rs is not None:
            out["rs"] = self.rs_slots(rs)
            out["rs_margin"] = self.rs.margin * (1 + TIGHTEN)
        if self.pas is not None and self.spec.objective != "passivity":
            out["beta_fix"] = self.pas.margin * (1 + TIGHTEN)
        if self.dmp is not None and self.spec.objective != "damping":
            out["d_fix"] = self.dmp.at_least + TIGHTEN * max(abs(self.dmp.at_least), 1.0)
        if self.hinf_max is not None:
            out["tmax"] = (self.hinf_max * (1 - TIGHTEN) / gamma_ref) ** 2
        return out

    # ----------------------------------------------------------------- exact checks
    def claimed(self, tau: float) -> dict:
        """What the NLP's point claims for each sampled target."""
        a = self.act
        out = {}
        if self.pas is not None:
            out["pas"] = -tau if self.spec.objective == "passivity" else self.pas.margin
        if self.dmp is not None:
            out["dmp"] = -tau * a[ACT_FIELDS.index("dref")] if self.spec.objective == "damping" \
                else self.dmp.at_least
        if self.rs is not None:
            out["rs"] = self.rs.margin
        return out

    def check(self, K: ct.StateSpace, tau: float) -> tuple:
        """Exact values and the samples to add: ({name: value}, {name: new sample})."""
        from ...robust import robustness
        from ...robust.passivity import added_damping_bounds, passivity

        claim = self.claimed(tau)
        values, new = {}, {}
        w0 = self.scaling.time_scale
        act = self.plant.actuator
        if self.pas is not None and self.spec.floor:
            values["pas"], new_pas = self._check_floor(K, claim["pas"])
            if new_pas:
                new["pas"] = new_pas
        elif self.pas is not None:
            rep = passivity(K, actuator=act, uncertainty=self.pas_box)
            values["pas"] = rep.margin
            if rep.margin < claim["pas"] * (1 - TARGET_RTOL) - 1e-12:
                # every local minimum below the claim, worst first
                fs = [f for f, b in rep.local_minima
                      if b < claim["pas"] * (1 + TIGHTEN) and math.isfinite(f) and f > 0]
                if fs:
                    new["pas"] = [2 * math.pi * f / w0 for f in fs[:N_PAS_REFINE // 2]]
        if self.dmp is not None and self.spec.sampled:
            values["dmp"], new_dmp = self._check_impl_damping(K, claim["dmp"])
            if new_dmp:
                new["dmp"] = new_dmp
        elif self.dmp is not None:
            d = claim["dmp"]
            minima = _damping_minima(K, act, self.dmp_box, self.dmp.band_hz)
            values["dmp"] = minima[0][1]
            low = [(f, val) for f, val in minima
                   if val < d + TIGHTEN * max(abs(d), 1.0)]
            if minima[0][1] < d - TARGET_RTOL * max(abs(d), 1.0) and low:
                fs = [f for f, _ in low[:N_DMP_REFINE // 4]]
                _, _, where = added_damping_bounds(
                    K, actuator=act, uncertainty=self.dmp_box, frequency_hz=fs
                )
                new["dmp"] = [(2 * math.pi * f / w0, float(p[0]), float(p[1]))
                              for f, p in zip(fs, where, strict=True)]
        if self.rs is not None:
            rep = robustness(
                K,
                actuator=act,
                uncertainty=self.rs_box,
                structure=self.rs.structure,
                grid=(2, 2),
                vs=self.plant.vs,
                refine=False,
                progress=False,
            )
            values["rs"] = rep.margin
            m = self.rs.margin
            f = rep.critical_frequency_hz
            if rep.margin < m * (1 - TARGET_RTOL):
                # the crossing, and the lightly damped closed-loop modes: near them the value
                # set moves fast and coarse samples miss a crossing
                new["rs"] = ([2 * math.pi * f / w0] if math.isfinite(f) and f > 0 else []) \
                    + self._light_modes(K)
        return values, new

    def _check_floor(self, K, beta_claim: float) -> tuple:
        """(beta*_s-like value, new floor samples) of the floor rows at the claimed box.

        The value is the claimed scaling when the floor holds there on the dense grid
        and its refined minima, else the exact beta*_s (a bisection) for a passivity
        objective and 0 for a constraint (the final re-check computes beta*_s).
        """
        from ..implemented import floor_margin, floor_minima

        pas = self.pas
        act = self.plant.actuator
        b = max(float(beta_claim), 1e-9)
        mins = floor_minima(K, act, self.pas_box, self.dsp, pas.structure_damping_ns_per_m,
                            pas.above_hz, box=b)
        tol = TARGET_RTOL * FLOOR_TOL_NS_PER_M
        low = [m for m in mins if m[1] < tol + TIGHTEN * FLOOR_TOL_NS_PER_M]
        if not mins or mins[0][1] >= -tol:
            return b, []
        # the exact margin only where it is the objective (a bisection); a missed constraint
        # reports 0 (its samples are what the refinement needs)
        beta_s = floor_margin(K, act, self.pas_box, self.dsp, pas.structure_damping_ns_per_m,
                              pas.above_hz)[0] if self.spec.objective == "passivity" else 0.0
        new = [self.floor_slot(f, dk, dc) for f, _, (dk, dc) in low[:N_FLOOR_REFINE // 3]]
        return beta_s, new

    def _check_impl_damping(self, K, d: float) -> tuple:
        """(worst in-band Re Z_a,impl, new pairs) of the implemented damping rows."""
        from ..implemented import band_minima, worst_impedance

        act = self.plant.actuator
        minima = band_minima(K, act, self.dmp_box, self.dmp.band_hz, self.dsp)
        low = [(f, val) for f, val in minima if val < d + TIGHTEN * max(abs(d), 1.0)]
        new = []
        if minima[0][1] < d - TARGET_RTOL * max(abs(d), 1.0) and low:
            fs = [f for f, _ in low[:N_DMP_REFINE // 4]]
            where = worst_impedance(K, act, self.dmp_box, fs, self.dsp)[2]
            new = [self.slot(f, p[0], p[1]) for f, p in zip(fs, where, strict=True)]
        return minima[0][1], new

    def objective_value(self, values: dict, gamma: float) -> float:
        """The certified objective (larger is better for damping and beta)."""
        kind = self.spec.objective
        if kind == "hinf":
            return gamma
        return values["dmp"] if kind == "damping" else values["pas"]

    def better(self, a: float, b: float) -> bool:
        """Whether objective value a beats b."""
        return a < b if self.spec.objective == "hinf" else a > b


#: the check's key of an objective that is also a sampled row (a gamma objective is not)
_OBJECTIVE_ROWS = {"damping": "dmp", "passivity": "pas"}


class RequirementSolver(StartSolver):
    """A :class:`~.solve.StartSolver` with requirement blocks (see the module docstring).

    The last NLP variable tau is t (gamma objective), -d / dref (added-damping
    objective) or -beta (passivity objective). After each accepted solve the
    H-infinity samples are refined as in the plain engine (when present) and every
    requirement target is checked exactly; a violated one adds its worst point.
    """

    def __init__(self, prob, entry):
        self.targets = prob.targets
        tg = self.targets
        self.pas = tg.initial_pas() if tg.pas is not None else []
        self.dmp = tg.initial_dmp() if tg.dmp is not None else []
        self.rs = tg.initial_rs() if tg.rs is not None else []
        self.phi = None                   # angles of the robust-stability rows (None: best)
        super().__init__(prob, entry)
        self.scale = _numerator_floor(self.st, self.scale)
        self.values: dict = {}
        self.kept = None                  # (objective, theta, tau, values, status) of the best
        self.continued = 0                # feasible point, and rounds continued after a limit
        self.since_kept = 0               # rounds since the kept point last improved
        self.last = None                  # the last point, when the kept one replaced it
        self.kept_start = False           # the kept point is the start (no solve improved it)
        # refinement rounds: each adds samples at the certificates' worst points; past a
        # few, a start that has found no feasible point rarely finds one
        self.max_rounds = min(prob.opts.max_refinements, REQUIREMENT_ROUNDS)
        # maximizing damping or beta: each solve is a proximal step from the last point (the
        # sampled problem need not bound the objective); the rounds continue while it improves
        self.prox_ladder = PROX_LADDER if self.targets.spec.objective == "hinf" else PROX_STEPS
        if tg.spec.objective != "hinf":
            self.t = self._initial_tau()

    def run(self) -> Candidate:
        """Stabilize if needed, solve and refine until every target is certified."""
        if not self._stabilize():
            return self._unstabilizable()
        self.best = _Round(math.inf, self.theta.copy(), self.t, 0)
        # the start itself counts: a feasible start (e.g. a lower-order design padded) is
        # never returned worse than it came
        K = self.prob.controller(self.st, self.theta, self.omegas, self.betas)
        self.values, new = self.targets.check(K, self._start_tau())
        # the objective's level at the start is whatever the start achieves exactly (its
        # sampled level can be above it): only the constraints decide whether it is feasible
        new.pop(_OBJECTIVE_ROWS.get(self.targets.spec.objective), None)
        if not new:
            self.status = "start (feasible)"
            self._keep_best(True)
            self.kept_start = True
        return self._finish()

    def _stabilize(self) -> bool:
        ok = super()._stabilize()
        if ok and self.targets.spec.objective != "hinf":
            self.t = self._initial_tau()   # the stabilized point's own level
        return ok

    def _params(self, prox: float) -> np.ndarray:
        goal = self.targets.goal_params(self.pas, self.dmp, self.rs, self.t,
                                        self.prob.gamma_ref)
        return self.prob.nlp_params(self.nlp, self.scale, self.omegas, self.betas, self.freqs,
                                    self.theta / self.scale, prox, goal)

    def _angles(self) -> np.ndarray:
        """Separating angles of the robust-stability samples for the current controller."""
        if not self.rs:
            return np.zeros(0)
        from .params import freq_response_grid

        tg = self.targets
        slots = tg.rs_slots(self.rs)
        Kj = freq_response_grid(self.st, self.theta, self.omegas, self.betas, slots[:, 0])
        return tg.best_angles(Kj[:, 0, 0], slots, tg.rs.margin * (1 + TIGHTEN))

    def _solve(self) -> tuple:
        """IPOPT from the current point with the angle variables between theta and tau."""
        phi = self.phi if self.phi is not None else self._angles()
        x0 = np.concatenate([self.theta / self.scale, phi, [self.t]])
        x, lam_x, lam_g, status = self._ipopt(x0, self.prox_ladder[self.rung])
        nt = self.nlp.ntheta
        self.phi = x[nt:nt + len(self.rs)].copy() if status in OK_STATUS else None
        return x, lam_x, lam_g, status

    def _start_tau(self) -> float:
        """tau as the exact checks read it at the start: the start's own level."""
        if self.targets.spec.objective == "hinf":
            return self.t
        return self._initial_tau()

    def _initial_tau(self) -> float:
        """A level the start satisfies: its own beta* or its worst sampled damping."""
        K = self.prob.controller(self.st, self.theta, self.omegas, self.betas)
        tg = self.targets
        if tg.spec.objective == "passivity" and tg.spec.floor:
            from ..implemented import floor_margin

            return -floor_margin(K, tg.plant.actuator, tg.pas_box, tg.dsp,
                                 tg.pas.structure_damping_ns_per_m, tg.pas.above_hz)[0]
        if tg.spec.objective == "passivity":
            from ...robust.passivity import passivity

            return -passivity(K, actuator=tg.plant.actuator, uncertainty=tg.pas_box).margin
        if tg.spec.sampled:
            from ..implemented import worst_impedance

            f = [p[0] * tg.scaling.time_scale / (2 * math.pi)
                 for p in self.dmp[: 4 * N_DMP_FREQ : 4]]
            vals = worst_impedance(K, tg.plant.actuator, tg.dmp_box, f, tg.dsp)[1]
            return -float(np.min(vals)) / tg.act[ACT_FIELDS.index("dref")]
        from ...robust.passivity import added_damping_bounds

        w0 = tg.scaling.time_scale
        vals = [
            float(
                added_damping_bounds(
                    K,
                    actuator=tg.plant.actuator,
                    uncertainty=tg.dmp_box,
                    frequency_hz=[w * w0 / (2 * math.pi)],
                )[1][0]
            )
            for w, _dk, _dc in self.dmp[: 4 * N_DMP_FREQ : 4]
        ]
        dref = tg.act[ACT_FIELDS.index("dref")]
        return -min(vals) / dref

    @property
    def gamma_nlp(self) -> float:
        """The NLP's H-infinity level: t for a gamma objective, the bound for a constraint."""
        tg = self.targets
        if tg.spec.objective == "hinf":
            return super().gamma_nlp
        return tg.hinf_max if tg.hinf_max is not None else math.nan

    def _iterate(self) -> bool:
        x, lam_x, lam_g, status = self._solve()
        if status not in OK_STATUS and not (status in CONTINUE_STATUS
                                            and self.nref < self.max_rounds):
            return self._after_failure(x, status)
        # an iteration limit on a sampled problem usually means the samples do not bound the
        # objective yet: refine at the certificate's worst points and solve again
        self.status, self.accepted = status, True
        self.theta = x[:self.nlp.ntheta] * self.scale
        self.t = float(x[-1])
        self.cert = None
        done_hinf, check = True, None
        if self.targets.spec.hinf is not None:
            check = self._hinf_check()
            done_hinf = check is None
        K = self.prob.controller(self.st, self.theta, self.omegas, self.betas)
        self.values, new = self.targets.check(K, self.t)
        improved = self._keep_best(done_hinf and not new)
        self.since_kept = 0 if improved else self.since_kept + 1
        # IPOPT stopped at its iteration limit while still improving: continue (a few rounds)
        unfinished = (status in CONTINUE_STATUS or self.targets.spec.objective != "hinf") \
            and improved and self.continued < CONTINUE_ROUNDS
        if done_hinf and not new and not unfinished:
            self._restore_best()
            self._certify()
            return False
        if self.nref >= self.max_rounds or (
                self.kept is not None and not self.kept_start
                and self.since_kept >= STALL_ROUNDS):
            # out of rounds, or rounds that no longer improve on a feasible point kept
            self._restore_best()
            return False
        self.continued += unfinished and not new
        self.nref += 1
        lam_g = lam_g.copy()
        for name, samples in new.items():
            used = set()
            for sample in samples:
                used.add(self._add_sample(name, sample, lam_g, used))
        if check is not None:
            lam_g = self._replace_samples(check.new, lam_g)
            gref = self.prob.gamma_ref
            if self.targets.spec.objective == "hinf":
                self.t = max(self.t, (max(sv for _, sv in check.new) / gref) ** 2) * (1 + 1e-9)
        self.warm = (lam_x, lam_g)
        return True

    def _after_failure(self, x, status: str) -> bool:
        go_on = super()._after_failure(x, status)
        if not go_on:
            self._restore_best()
        return go_on

    def _keep_best(self, feasible: bool) -> bool:
        """Record the point when every exact check passed and it beats the best one kept.

        Returns whether it improved the kept objective by more than 1 % (a reason to
        continue after an iteration limit).
        """
        if not feasible:
            return False
        tg = self.targets
        val = tg.objective_value(self.values, self.gamma_nlp) if tg.spec.objective != "hinf" \
            else self.t
        old = self.kept
        if old is not None and not tg.better(val, old[0]):
            return False
        self.kept = (val, self.theta.copy(), self.t, dict(self.values), self.status)
        self.kept_start = False
        return old is None or abs(val - old[0]) > 0.01 * max(abs(old[0]), 1e-12)

    def _restore_best(self) -> None:
        """Go back to the best point that passed every exact check, if the current one is not
        it (later rounds can end infeasible)."""
        if self.kept is None:
            return
        val, theta, t, values, status = self.kept
        if self.theta is not theta and not np.array_equal(self.theta, theta):
            # the last point stays a candidate too: restoring its gain may beat the kept one
            self.last = (self.theta.copy(), self.t, dict(self.values), self.status)
            self.theta, self.t, self.values, self.status = theta.copy(), t, values, status
            self.cert = None

    def _hinf_check(self):
        """Dense-grid peaks above the H-infinity level (objective or bound); None when none."""
        prob, opts = self.prob, self.prob.opts
        level = self.gamma_nlp
        tol = level * (1 + opts.refine_rtol)
        peaks = prob.pf.local_maxima(self.st, self.theta, self.omegas, self.betas, prob.dense,
                                     prob.Gdense, top=max(4, opts.nrefine // 2))
        new = [(w, sv) for w, sv in peaks if sv > tol]
        if not new:
            return None
        return _Check(new, False)

    def _add_sample(self, name: str, sample, lam_g, used) -> int:
        """Replace the least active refinement slot of block ``name`` (not in ``used``)."""
        pas_block = (self.pas, self.targets.spec.n_pas - N_FLOOR_REFINE, 1) \
            if self.targets.spec.floor else (self.pas, N_PAS_BASE, 4)
        blocks = {"pas": pas_block, "dmp": (self.dmp, 4 * N_DMP_FREQ, 1),
                  "rs": (self.rs, N_RS_BASE, 4)}
        samples, nbase, per = blocks[name]
        sl = self.nlp.slices[name]
        lam = np.abs(lam_g[sl]).reshape(-1, per).sum(axis=1)
        free = [j for j in range(nbase, len(samples)) if j not in used]
        i = min(free, key=lambda j: lam[j])
        samples[i] = sample
        lam_g[sl.start + i * per:sl.start + (i + 1) * per] = 0.0
        if name == "rs":
            self.phi = None      # a new frequency: recompute its separating angle
        return i

    def _result(self, cert, gamma_nlp, status):
        c = super()._result(cert, gamma_nlp, status)
        alt = None
        if self.last is not None:
            theta, t, values, last_status = self.last
            cert_last = self.prob.certify(self.st, theta, self.omegas, self.betas)
            alt = RequirementCandidate.from_certificate(
                cert_last, theta=theta, omegas=c.omegas, betas=c.betas, st=c.st,
                gamma_nlp=gamma_nlp, status=last_status, iterations=c.iterations,
                refinements=c.refinements, solves=c.solves, start=f"{c.start} (last point)",
                start_gamma=c.start_gamma, history=c.history, values=values, tau=t)
        return RequirementCandidate(**{f: getattr(c, f) for f in c.__dataclass_fields__},
                                    values=dict(self.values), tau=self.t, alternative=alt)


@dataclass(frozen=True)
class RequirementCandidate(Candidate):
    """A :class:`~.solve.Candidate` with the exact requirement values of its point."""

    values: dict = field(default_factory=dict)
    tau: float = math.nan
    alternative: object = None     # the start's last point when the kept one was returned

