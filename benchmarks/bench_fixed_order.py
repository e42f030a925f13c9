"""Benchmark: fixed-order CasADi/IPOPT synthesis vs balanced truncation and control.hinfsyn.

Run: ``python benchmarks/bench_fixed_order.py [--repeats N] [--quick]``

For every order k of the paper's Controller 2 plant (Q = 0.32, R = 1.4e4,
+-50 %) it reports

* gamma / gamma* of the fixed-order design (certified by hinf_norm) and of the
  best balanced truncation found (SB10AD controllers at several levels and
  two scalings, truncated, each certified by hinf_norm);
* wall time per design (first call = includes building the CasADi solver;
  median and spread of the following calls, solver cached), and its ratio to
  control.hinfsyn's time on the same plant measured in the same run;
* the in-band reduction (peak_reduction, 50-1000 Hz, paper's SDOF object) at
  actuator errors (0, 0) and (+50 %, -50 %): gamma is set by the 21 Hz and
  42 kHz dynamics, so a lower gamma is not a better vibration controller.

Then the same (gamma, time) on non-paper plants of hinf_casadi.reference.
Setup (plant building, truncations) is outside the timed region. Seeded.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
import warnings

import control as ct
import numpy as np

import hinf_casadi as hc
from hinf_casadi.scaling import scale_plant
from hinf_casadi.synthesis.fixed_order import fixed_order_synthesis
from hinf_casadi.synthesis.fixed_order.starts import balanced_truncation


def best_truncations(plant, orders, levels=(1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0)):
    """Best certified balanced truncation gamma per order over several SB10AD controllers."""
    from slycot import sb10ad

    best = {k: math.inf for k in orders}
    for scaling in ({"time_scale": 1e4, "u_scale": 1e-3, "y_scale": 1e5}, {}):
        gs, sc = scale_plant(plant, **scaling)
        A, B, C, D = (np.asarray(M, dtype=float) for M in (gs.system.A, gs.system.B,
                                                            gs.system.C, gs.system.D))
        n, m = B.shape
        p = C.shape[0]
        g_est = sb10ad(n, m, p, 1, 1, 1e9, A, B, C, D, job=1)[0]
        for d in levels:
            try:
                K = sb10ad(n, m, p, 1, 1, g_est * (1 + d), A, B, C, D, job=4)[1:5]
            except Exception:  # noqa: BLE001
                continue
            for k in orders:
                bt = balanced_truncation(*K, k)
                if bt is None:
                    continue
                Kk = sc.controller_to_original(ct.ss(*bt))
                try:
                    g, _ = hc.hinf_norm(plant.closed_loop(Kk))
                except hc.CertificateError:
                    continue
                best[k] = min(best[k], g)
    return best


def time_design(plant, k, repeats, **kw):
    times, d = [], None
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        d = fixed_order_synthesis(plant, k, seed=0, **kw)
        times.append(time.perf_counter() - t0)
    warm = times[1:] or times
    return d, times[0], statistics.median(warm), (min(warm), max(warm))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="orders 1, 2, 4 only; no hinfsyn")
    a = ap.parse_args(argv)
    print("load average (1, 5, 15 min) at start: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    act, _vs = hc.ProofMassActuator.paper(), hc.VirtualStructure.paper()
    sdof = hc.SDOFStructure.paper()
    plant = hc.paper.reference_plant("paper_controller2")
    gopt = hc.paper.REFERENCE_PLANTS["paper_controller2"].gamma_opt
    orders = [1, 2, 4] if a.quick else list(range(plant.nstates + 1))
    if not a.quick:
        # hinfsyn fails on the raw plant ("had not full row rank"): time it on the
        # default-scaled copy, as benchmarks/full_vs_reduced.py does
        gs = scale_plant(plant)[0]
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ct.hinfsyn(gs.system, gs.nmeas, gs.ncon)
        t_hinfsyn = time.perf_counter() - t0
    else:
        t_hinfsyn = math.nan
    trunc = best_truncations(plant, orders)
    print(f"paper Controller 2 plant, gamma* = {gopt:.1f} (reference registry); "
          f"control.hinfsyn: {t_hinfsyn:.2f} s")
    print(" k  gamma/g*   best BT/g*  first[s]  median[s] (min-max)    /hinfsyn  "
          "(0,0) dB   (+50,-50) dB  IPOPT it")
    for k in orders:
        d, t_first, t_med, (lo, hi) = time_design(plant, k, a.repeats)
        r0 = hc.peak_reduction(d.controller, structure=sdof, actuator=act)
        r1 = hc.peak_reduction(d.controller, structure=sdof, actuator=act.with_errors(0.5, -0.5))
        bt = trunc.get(k, math.inf)
        print(f"{k:2d}  {d.gamma / gopt:9.6f}  {bt / gopt:9.6f}  {t_first:8.3f}  {t_med:8.3f} "
              f"({lo:.3f}-{hi:.3f})  {t_med / t_hinfsyn:8.3f}  {r0.reduction_db:8.2f}  "
              f"{r1.reduction_db if r1.stable else float('nan'):10.2f}    {d.iterations}")
    print("\nnon-paper plants (hinf_casadi.reference)")
    for name, ks in (("other_pair", (1, 2, 4)), ("ncf_unstable", (0, 1)),
                     ("ncf_integrator", (0, 1))):
        ref = hc.paper.REFERENCE_PLANTS[name]
        p = ref.plant()
        for k in ks:
            d, t_first, t_med, _ = time_design(p, k, 1)
            print(f"  {name:15s} k={k}: gamma/gamma* = {d.gamma / ref.gamma_opt:.6f} "
                  f"(gamma* {ref.gamma_opt:.6g}), first {t_first:.3f} s, warm {t_med:.3f} s")
    print("load average (1, 5, 15 min) at end: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
