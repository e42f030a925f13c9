"""Benchmark: hinf_casadi.hinf_norm against SLICOT AB13DD and a dense sweep.

Run from the repository root (re-run on a quiet machine for final numbers):

    python benchmarks/bench_norm.py [--repeats 30]

Systems (all seeded, built outside the timed region):

* ``paper-loop``: the paper's Controller 2 plant (+-50 %, Q = 0.32, R = 1.4e4),
  scaled (time 1e4, u 1e-3, y 1e5), SB10AD job=1 controller mapped back,
  closed loop with 8 + 8 states (poles ~21 Hz ... 42 kHz);
* ``random-n{6,12,24}``: seeded random stable MIMO systems (2 inputs, 3 outputs);
* ``light-n8``: four modes with damping ratios 1e-4 ... 2e-2 (MIMO, D != 0).

For each system and method: median wall time per call, interquartile range,
ratio of medians to AB13DD (``control.norm(sys, "inf")``) measured in the same
run, and the relative difference of the returned value from hinf_norm's.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import control as ct
import numpy as np
import slycot
from scipy.linalg import block_diag

import hinf_casadi as hc


def paper_loop():
    act = hc.ProofMassActuator.paper()
    plant = hc.generalized_plant(act, hc.VirtualStructure.paper(),
                                 hc.ActuatorUncertainty.fraction(act, 0.5, 0.5))
    scaled, scaling = hc.scaling.scale_plant(plant, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
    S = scaled.system
    out = slycot.sb10ad(S.nstates, S.ninputs, S.noutputs, 1, 1, 1e5, np.asarray(S.A),
                        np.asarray(S.B), np.asarray(S.C), np.asarray(S.D), job=1)
    return plant.closed_loop(scaling.controller_to_original(ct.ss(*out[1:5])))


def random_stable(rng, n, m, p):
    blocks, k = [], 0
    while k < n:
        if n - k >= 2 and rng.random() < 0.6:
            wn, z = 10.0 ** rng.uniform(-1, 1), 10.0 ** rng.uniform(-2, 0)
            q = wn * math.sqrt(1 - z * z)
            blocks.append(np.array([[-z * wn, q], [-q, -z * wn]]))
            k += 2
        else:
            blocks.append(np.array([[-(10.0 ** rng.uniform(-1, 1))]]))
            k += 1
    T = np.eye(n) + 0.4 * rng.standard_normal((n, n)) / math.sqrt(n)
    A = np.linalg.solve(T, block_diag(*blocks) @ T)
    return ct.ss(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)),
                 rng.standard_normal((p, m)))


def lightly_damped(rng):
    freqs, zetas = [1.0, 3.7, 12.0, 60.0], [1e-4, 3e-3, 1e-5, 2e-2]
    A = block_diag(*[np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
                     for w, z in zip(freqs, zetas, strict=True)])
    B = rng.standard_normal((8, 2))
    B[1::2] *= np.asarray(freqs)[:, None] ** 2
    return ct.ss(A, B, rng.standard_normal((3, 8)), 0.5 * rng.standard_normal((3, 2)))


def dense_sweep(sys, points=2000):
    p = np.linalg.eigvals(np.asarray(sys.A, dtype=float))
    mags = np.abs(p[np.abs(p) > 0])
    w = np.logspace(np.log10(mags.min()) - 2, np.log10(mags.max()) + 2, points)
    return float(np.linalg.svd(hc.lft.frf(sys, w), compute_uv=False)[:, 0].max())


METHODS = {
    "ab13dd": lambda s: ct.norm(s, "inf"),
    "hinf_norm": lambda s: hc.hinf_norm(s)[0],
    "sweep2000": dense_sweep,
}


def time_calls(fun, sys, repeats):
    fun(sys)  # warm-up
    ts, val = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        val = fun(sys)
        ts.append(time.perf_counter() - t0)
    q = statistics.quantiles(ts, n=4)
    return statistics.median(ts), q[2] - q[0], val


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--sweep-repeats", type=int, default=3)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(20261212)
    systems = {"paper-loop": paper_loop()}
    for n in (6, 12, 24):
        systems[f"random-n{n}"] = random_stable(rng, n, 2, 3)
    systems["light-n8"] = lightly_damped(rng)

    print(f"{'system':12s} {'n':>3s} {'method':10s} {'median ms':>10s} {'IQR ms':>8s} "
          f"{'x ab13dd':>9s} {'value':>16s} {'rel diff':>9s}")
    for name, sys in systems.items():
        rows = {}
        for meth, fun in METHODS.items():
            reps = args.sweep_repeats if meth.startswith("sweep") else args.repeats
            rows[meth] = time_calls(fun, sys, reps)
        base = rows["ab13dd"][0]
        ref = rows["hinf_norm"][2]
        for meth, (med, iqr, val) in rows.items():
            print(f"{name:12s} {sys.nstates:3d} {meth:10s} {med * 1e3:10.3f} {iqr * 1e3:8.3f} "
                  f"{med / base:9.2f} {val:16.10g} {(val - ref) / ref:9.1e}")
    cert = hc.norms.hinf_norm_certificate(systems["paper-loop"])
    print(f"\npaper loop certificate: {cert.message}; peak at {cert.omega_peak:.6g} rad/s, "
          f"{cert.iterations} level test(s), {cert.evaluations} evaluations")


if __name__ == "__main__":
    main()
