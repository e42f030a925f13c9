"""Benchmark: full-order H-infinity synthesis on the paper's Controller 2 plant.

Times, in the same run and on the same plant:

* ``riccati``  -- :func:`hinf_casadi.riccati_synthesis` (bisection + SB10AD job=4
  + certificate; the baseline of the ratios),
* ``lmi``      -- :func:`hinf_casadi.lmi_synthesis` (two Clarabel SDPs + certificate),
* ``hinfsyn``  -- ``control.hinfsyn`` on ``scale_plant(plant)[0]`` (on the raw plant it
  raises at once: "had not full row rank"; the raw attempt is reported too),
* ``sb10ad1``  -- SLICOT SB10AD job=1 (its own bisection) on the scaled plant.

Each is run ``--repeats`` times (setup outside the timed region); the table
shows median, min-max spread, the ratio of medians to the baseline, the level
each method claims and the certified closed-loop norm (``hinf_norm``) of the
controller it returns. Not a pytest file: run ``python benchmarks/bench_full_order.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import control as ct
import numpy as np
import slycot

import hinf_casadi as hc
from hinf_casadi.scaling import scale_plant


def _plant():
    act = hc.ProofMassActuator.paper()
    return hc.generalized_plant(act, hc.VirtualStructure.paper(),
                                hc.ActuatorUncertainty.fraction(act, 0.5, 0.5))


def run_riccati(g):
    d = hc.synthesis.riccati_synthesis(g)
    return d.gamma_claimed, d.controller


def run_lmi(g):
    d = hc.synthesis.lmi_synthesis(g)
    return d.gamma_claimed, d.controller


def run_hinfsyn(g, sc=None):
    """control.hinfsyn on plant ``g``; ``sc`` maps its controller back to the original plant."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K, _, gam, _ = ct.hinfsyn(g.system, g.nmeas, g.ncon)
    return float(gam), (sc.controller_to_original(K) if sc is not None else K)


def run_sb10ad1(g, gs, sc):
    A, B, C, D = (np.asarray(M, dtype=float) for M in (gs.system.A, gs.system.B,
                                                       gs.system.C, gs.system.D))
    n, m = B.shape
    out = slycot.sb10ad(n, m, C.shape[0], g.ncon, g.nmeas, 1e6, A, B, C, D, job=1)
    return float(out[0]), sc.controller_to_original(ct.ss(*out[1:5]))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--hinfsyn-repeats", type=int, default=3,
                    help="control.hinfsyn is slow (seconds per call)")
    args = ap.parse_args(argv)
    g = _plant()
    gs, sc = scale_plant(g)
    cases = {
        "riccati": (lambda: run_riccati(g), args.repeats),
        "lmi": (lambda: run_lmi(g), args.repeats),
        "hinfsyn": (lambda: run_hinfsyn(gs, sc), args.hinfsyn_repeats),
        "hinfsyn_raw": (lambda: run_hinfsyn(g), 1),
        "sb10ad1": (lambda: run_sb10ad1(g, gs, sc), args.repeats),
    }
    results = {}
    for name, (fn, reps) in cases.items():
        times = []
        out = None
        err = ""
        for _ in range(max(reps, 1)):
            t0 = time.perf_counter()
            try:
                out = fn()
            except Exception as exc:  # noqa: BLE001 - a failing baseline is a result
                err = f"{type(exc).__name__}: {' '.join(str(exc).split())[:70]}"
            times.append(time.perf_counter() - t0)
        if out is None:
            results[name] = (times, float("nan"), float("nan"), err)
            continue
        claim, K = out
        true = hc.hinf_norm(g.closed_loop(K))[0]
        results[name] = (times, claim, true, err)
    med = {name: statistics.median(r[0]) for name, r in results.items()}
    print(f"plant: {g.name} ({g.nstates} states); repeats {args.repeats} "
          f"(hinfsyn {args.hinfsyn_repeats})")
    print(f"{'method':12s} {'median [s]':>11s} {'min-max [s]':>19s} {'/riccati':>9s} "
          f"{'/hinfsyn':>9s} {'/sb10ad1':>9s} {'claimed':>12s} {'certified':>12s}")
    for name, (times, claim, true, err) in results.items():
        m = med[name]
        print(f"{name:12s} {m:11.4f} {min(times):9.4f}-{max(times):<9.4f} "
              f"{m / med['riccati']:9.3f} {m / med['hinfsyn']:9.4f} {m / med['sb10ad1']:9.2f} "
              f"{claim:12.2f} {true:12.2f}  {err}")

if __name__ == "__main__":
    main()
