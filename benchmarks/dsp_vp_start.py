"""A variable-projection start for a design for the implementation (experiment, issue 20.4).

    python benchmarks/dsp_vp_start.py [--fs 10000] [--sections 3] [--starts 3] [--out ./bench_out]

K_d(z) = d + sum_i (b_i0 + b_i1 z^-1) / (1 + a_i1 z^-1 + a_i2 z^-2) with *fixed* poles is
linear in its numerators, and at a fixed (frequency, box point) Re Z_a,impl is linear in
K_d: the best numerators for given poles are an LP (in-band worst damping >= t, floor
Re Z_a >= -0.5 N s/m below 1 kHz and >= -50 above, at 8 box points and a grid to 5 fs).
Nelder-Mead searches the poles (radius and angle of each pair, seeded), the LP gives
the numerators; the best K_d is mapped back to its Tustin prototype (exact inverse of
scipy's bilinear transform), scaled by 0.99 (the LP's grid is coarser than the exact
check) and given to ``hc.synthesize(..., dsp=..., init=K)``, which re-checks it exactly.
Measured 2026-12-22 at 10 kHz, 3 sections: 34.6 N s/m at order 6 (beta*_s 1.013), against
19.4 for the engine's own starts; the search takes minutes, so it is not a default start.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import control as ct
import numpy as np
from scipy.optimize import linprog, minimize
from scipy.signal import cont2discrete

import hinf_casadi as hc
from hinf_casadi.synthesis import implemented as im

BAND, FLOOR, ABOVE, TOL = (100.0, 1000.0), 50.0, 1000.0, 0.5


def _lp_setup(fs, chain, act, unc):
    f = np.unique(np.concatenate([np.geomspace(2.0, fs / 2, 500),
                                  np.arange(fs / 2, 5 * fs, fs / 60)]))
    M = chain.multiplier(f)
    s = 2j * math.pi * f
    pts = [(a, b) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 1.0)] + [(-1.0, 0.0), (1.0, 0.0)]
    pre = []
    for dk, dc in pts:
        k = act.stiffness + dk * unc.stiffness
        c = act.damping + dc * unc.damping
        den = act.mass * s * s + c * s + k
        pre.append((act.mass * s ** 3 * M / den, (act.mass * s * (c * s + k) / den).real))
    floor = np.where(f >= ABOVE, FLOOR, TOL)
    inband = (f >= BAND[0]) & (f <= BAND[1])
    return f, pre, floor, inband


def _poles(x, nsec):
    out = []
    for i in range(nsec):
        r = 1 / (1 + math.exp(-x[2 * i]))
        th = math.pi / (1 + math.exp(-x[2 * i + 1]))
        out.append((-2 * r * math.cos(th), r * r))
    return out


def _lp(x, nsec, setup, T):
    f, pre, floor, inband = setup
    zi = np.exp(-2j * math.pi * f * T)
    cols = [np.ones_like(zi)]
    for a1, a2 in _poles(x, nsec):
        dd = 1 + a1 * zi + a2 * zi * zi
        cols += [1 / dd, zi / dd]
    E = np.stack(cols, 1)
    n = E.shape[1]
    A, b = [], []
    for G, z0 in pre:
        Gr = (G[:, None] * E).real
        A.append(np.hstack([-Gr[inband], np.ones((int(inband.sum()), 1))]))
        b.append(z0[inband])
        A.append(np.hstack([-Gr, np.zeros((f.size, 1))]))
        b.append(z0 + floor)
    cost = np.zeros(n + 1)
    cost[-1] = -1
    r = linprog(cost, A_ub=np.vstack(A), b_ub=np.concatenate(b),
                bounds=[(-5, 5)] * n + [(None, 400)], method="highs")
    return (-r.fun, r.x) if r.status == 0 else (0.0, None)


def prototype(x, h, nsec, T) -> ct.StateSpace:
    """The Tustin prototype of the K_d of poles x and numerators h."""
    Kd = ct.tf([h[0]], [1], T)
    for i, (a1, a2) in enumerate(_poles(x, nsec)):
        Kd = Kd + ct.tf([h[1 + 2 * i], h[2 + 2 * i], 0], [1, a1, a2], T)
    Kd = ct.ss(Kd)
    Ad, Bd, Cd, Dd = (np.asarray(M) for M in (Kd.A, Kd.B, Kd.C, Kd.D))
    Id = np.eye(Ad.shape[0])
    A = (2 / T) * np.linalg.solve((Ad + Id).T, (Ad - Id).T).T
    ima = Id - A * T / 2
    B, C = ima @ Bd / T, Cd @ ima
    D = Dd - 0.5 * C @ Bd
    back = cont2discrete((A, B, C, D), T, "bilinear")
    if np.abs(back[0] - Ad).max() > 1e-9 or np.abs(back[3] - Dd).max() > 1e-12:
        raise RuntimeError("the inverse Tustin map does not round-trip")
    return ct.ss(A, B, C, D)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fs", type=float, default=10e3)
    ap.add_argument("--sections", type=int, default=3)
    ap.add_argument("--starts", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="./bench_out")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    vs = hc.VirtualStructure.paper()
    fs, T, nsec = args.fs, 1 / args.fs, args.sections
    chain = hc.Sampled(fs, 1, antialias=hc.Butterworth(4, cutoff_hz=fs / 4),
                       filter_position="output")
    setup = _lp_setup(fs, chain, act, unc)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    best = (-1.0, None)
    for _ in range(args.starts):
        x0 = rng.normal(size=2 * nsec) * 1.5
        x0[0::2] += 1.5
        r = minimize(lambda x: -_lp(x, nsec, setup, T)[0], x0, method="Nelder-Mead",
                     options={"maxiter": 250, "xatol": 1e-3, "fatol": 1e-3})
        if -r.fun > best[0]:
            best = (-r.fun, r.x)
    val, h = _lp(best[1], nsec, setup, T)
    t_search = time.perf_counter() - t0
    K = prototype(best[1], h, nsec, T)
    K = ct.ss(K.A, K.B, 0.99 * K.C, 0.99 * K.D)
    plant = hc.generalized_plant(act, vs, unc)
    t1 = time.perf_counter()
    d = hc.synthesize(plant, order=2 * nsec, objective=hc.AddedDamping(BAND),
                      constraints=[hc.Passivity(structure_damping_ns_per_m=FLOOR,
                                                above_hz=ABOVE)], dsp=chain, init=K)
    t_design = time.perf_counter() - t1
    band = im.band_minima(d.controller, act, unc, BAND, d.dsp)[0][1]
    res = {"fs_hz": fs, "sections": nsec, "lp_value_ns_per_m": val, "search_s": t_search,
           "design_s": t_design, "added_damping_ns_per_m": band,
           "requirements": [r.summary() for r in d.requirements]}
    print(json.dumps(res, indent=1))
    (out / "dsp_vp_start.json").write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
