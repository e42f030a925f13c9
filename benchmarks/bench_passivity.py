"""Benchmark: the passivity margin beta* -- exactness against a dense bisection, and speed.

Three controllers with a non-trivial beta* on the paper's Table 1 actuator (+-50 % box):

* ``band-pass``: u = 15.6 s / (s^2 + 2 0.9 w1 s + w1^2) a, w1 = 2 pi 20.25 Hz (passive);
* ``low-pass``: the low-pass mass-feedback template of the requirement designs (beta* < 1);
* ``passive-2``: ``synthesize(plant, order=2, objective=AddedDamping((100, 1000)),
  constraints=[Passivity()])`` (beta* >= 1 by construction).

Reference: bisection on the box scaling (40 halvings), with Re Z_a evaluated *directly*
(``actuator_impedance`` of each actual actuator: no use of the affine sign formula) on a
boundary grid of the scaled box (21 points per edge) at a dense frequency grid (4000
log points 0.1 Hz - 100 kHz plus 4001 points within +-2 % of beta*'s critical frequency).
Timing: median (min-max) of ``passivity()`` over ``--repeats`` calls. Goals: relative
difference <= 1e-6, <= 0.1 s per design. Not a pytest file::

    python benchmarks/bench_passivity.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import control as ct
import numpy as np

import hinf_casadi as hc


def _controllers(plant, act):
    w1 = 2 * math.pi * 20.2475
    bp = ct.ss(ct.tf([15.6, 0.0], [1.0, 2 * 0.9006 * w1, w1 * w1]))
    f1 = 100.0
    wz, wp = 0.85 * 2 * math.pi * f1, 0.95 * 2 * math.pi * f1
    g = 0.9 * act.mass
    lp = ct.ss(ct.tf([g * wp * wp / wz, g * wp * wp], [1.0, 1.1 * wp, wp * wp]))
    p2 = hc.synthesize(plant, order=2, objective=hc.AddedDamping((100.0, 1000.0)),
                       constraints=[hc.Passivity()]).controller
    return {"band-pass": bp, "low-pass": lp, "passive-2": p2}


def _reference(K, act, unc, fc):
    edge = np.linspace(-1.0, 1.0, 21)
    one = np.ones_like(edge)
    pts = np.unique(np.concatenate([np.c_[edge, -one], np.c_[edge, one], np.c_[-one, edge],
                                    np.c_[one, edge]]), axis=0)
    f = np.concatenate([np.geomspace(0.1, 1e5, 4000),
                        fc * np.linspace(0.98, 1.02, 4001) if math.isfinite(fc) else []])
    limit = min(act.stiffness / unc.stiffness, act.damping / unc.damping)

    def passive(beta):
        return all(
            np.min(hc.actuator_impedance(K, actuator=unc.actual(act, dk, dc), frequency_hz=f).real)
            >= 0
            for dk, dc in beta * pts
        )

    lo, hi = 0.0, limit * (1 - 1e-9)
    if passive(hi):
        return hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if passive(mid) else (lo, mid)
    return lo


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="timing repeats (default 15)")
    args = ap.parse_args(argv)
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    plant = hc.generalized_plant(act, hc.VirtualStructure.paper(), unc)
    print(f"{'controller':12s} {'beta*':>12s} {'reference':>12s} {'rel.diff':>9s} "
          f"{'f_crit Hz':>9s} {'median s':>9s} {'(min-max)':>17s}")
    worst, slowest = 0.0, 0.0
    for name, K in _controllers(plant, act).items():
        rep = hc.passivity(K, actuator=act, uncertainty=unc)
        ref = _reference(K, act, unc, rep.critical_frequency_hz)
        rel = abs(rep.margin - ref) / max(ref, 1e-300)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            hc.passivity(K, actuator=act, uncertainty=unc)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        worst, slowest = max(worst, rel), max(slowest, med)
        print(f"{name:12s} {rep.margin:12.8f} {ref:12.8f} {rel:9.1e} "
              f"{rep.critical_frequency_hz:9.3f} {med:9.4f} ({min(times):.4f}-{max(times):.4f})")
    print(f"   largest relative difference {worst:.1e} (goal <= 1e-6); slowest median "
          f"{slowest:.4f} s (goal <= 0.1 s)")
    return 0 if worst <= 1e-6 and slowest <= 0.1 else 1


if __name__ == "__main__":
    raise SystemExit(main())
