"""Benchmark: the sampled-passivity certificate (issue 20, part 2) against exact sampled loops.

The continuous passive order-2 design of the README (``synthesize(plant, order=2,
objective=AddedDamping((100, 1000)), constraints=[Passivity()])``, beta* >= 1) on the
chain 10 kHz / one sample of delay / ZOH / 4th-order Butterworth at 2.5 kHz. Measured:

* the certificate (:func:`hinf_casadi.robust.sampled_passivity`): the largest deficit d
  and where, against the fundamental estimate of 106 N s/m near 1.48 kHz (goal: 0.8-1.3 x,
  at 1.3-1.7 kHz); its time, median (min-max) over ``--repeats`` calls (goal <= 0.5 s);
* the exact sampled loop (transition-matrix eigenvalues, :mod:`hinf_casadi.dsp.loop`) on
  single-mode structures with modes at 0.9-2.5 kHz: the damping c at which the loop turns
  unstable at a point of the 3 x 3 box, by bisection (the issue: unstable up to 103.5,
  stable above 106.4 N s/m); the certificate must lie at or above every such threshold;
* a seeded Monte Carlo over light single-mode structures (modes 10 Hz - 30 kHz, 0.05-1 kg,
  zeta 0.2-1 %) and passive chains behind a grounded damper (so that Re Z_s >= the damper):
  each is classified by ``report.check(structure)``; goal: 0 unstable, at the 3 x 3 box,
  among those that meet d(f) (the count among the others is reported, not a goal);
* adversarial structures whose damping hugs d(f): a mass on a spring (resonance at
  0.8-12 kHz, where it can sit on an alias frequency) with Maxwell elements shaping
  Re Z_s(f), scaled until min (Re Z_s - d) is 0.1 % of d above 0.

Writes ``sampled_certificate.json`` and ``sampled_certificate_deficit.png/.pdf`` to
``--out`` (default ./bench_out). The design is cached in ``--design-cache`` (an HDF5
archive, default /tmp/hinf_casadi_passive2.h5; synthesis takes about 10 s). Not a pytest
file::

    python benchmarks/sampled_certificate.py [--out DIR] [--repeats 15] [--structures 200]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import control as ct
import numpy as np

import hinf_casadi as hc
from hinf_casadi.dsp import discretize as dz
from hinf_casadi.dsp.loop import analog_loop, sampled_loop
from hinf_casadi.robust import sampled_passivity

FS = 10e3
BOX9 = np.array([(dk, dc) for dk in (-1.0, 0.0, 1.0) for dc in (-1.0, 0.0, 1.0)])
#: the issue's figures
FUNDAMENTAL_ESTIMATE = 106.0
ISSUE_UNSTABLE_UP_TO, ISSUE_STABLE_ABOVE = 103.5, 106.4


def _design(cache: Path):
    if cache.exists():
        return hc.load_design(cache), 0.0
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    plant = hc.generalized_plant(act, hc.VirtualStructure.paper(), unc)
    t0 = time.perf_counter()
    d = hc.synthesize(plant, order=2, objective=hc.AddedDamping((100.0, 1000.0)),
                      constraints=[hc.Passivity()])
    elapsed = time.perf_counter() - t0
    hc.save_design(cache, d, frf=False, overwrite=True)
    return d, elapsed


def shaped_structure(m_a: float, k_a: float, c0: float, maxwell) -> ct.StateSpace:
    """Mass m_a on k_a || c0 with Maxwell elements (k_i in series with c_i) to ground.

    Re Z_s(j w) = c0 + sum_i c_i k_i^2 / (k_i^2 + c_i^2 w^2): a damping that falls with
    frequency, shaped by the elements; the state space is force -> acceleration.
    """
    M = len(maxwell)
    A = np.zeros((2 + M, 2 + M))
    A[0, 1] = 1.0
    A[1, 0] = -(k_a + sum(k for k, _ in maxwell)) / m_a
    A[1, 1] = -c0 / m_a
    for i, (k, c) in enumerate(maxwell):
        A[1, 2 + i] = k / m_a
        A[2 + i, 0] = k / c
        A[2 + i, 2 + i] = -k / c
    B = np.zeros((2 + M, 1))
    B[1, 0] = 1.0 / m_a
    return ct.ss(A, B, A[1:2, :].copy(), [[1.0 / m_a]], inputs=["f"], outputs=["a_1"],
                 name="shaped")


def hugging(rep, rng, count: int, curve=None, factor: float = 1.001) -> list:
    """Shaped structures scaled so that min over f of (Re Z_s - d) is just above 0.

    Scaling every c_i, k_i and c0 by lam scales Re Z_s by lam (the mass and k_a keep the
    resonance, placed at 0.8-12 kHz so that it can sit on an alias frequency).
    """
    f = rep.frequency_hz
    d = rep.deficit_ns_per_m if curve is None else curve
    out = []
    for _ in range(count):
        m_a = float(np.exp(rng.uniform(math.log(0.05), math.log(1.0))))
        f_a = float(np.exp(rng.uniform(math.log(800.0), math.log(12e3))))
        c0 = float(np.exp(rng.uniform(math.log(0.5), math.log(20.0))))
        els = []
        for _ in range(int(rng.integers(1, 4))):
            fc = float(np.exp(rng.uniform(math.log(300.0), math.log(2e4))))
            c = float(np.exp(rng.uniform(math.log(20.0), math.log(300.0))))
            els.append((c * 2 * math.pi * fc, c))     # corner k / c at fc
        w = 2 * math.pi * f
        re = c0 + sum(c * k * k / (k * k + c * c * w * w) for k, c in els)
        lam = factor * float(np.max(d / re))
        G = shaped_structure(m_a, m_a * (2 * math.pi * f_a) ** 2, lam * c0,
                             [(lam * k, lam * c) for k, c in els])
        out.append(hc.structures.ModelStructure(G, label="shaped, hugging d(f)"))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench_out", help="output folder (default ./bench_out)")
    ap.add_argument("--repeats", type=int, default=15, help="timing repeats (default 15)")
    ap.add_argument("--structures", type=int, default=200,
                    help="structures per Monte-Carlo family (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="Monte-Carlo seed (default 0)")
    ap.add_argument("--design-cache", default="/tmp/hinf_casadi_passive2.h5",
                    help="HDF5 archive of the order-2 passive design (made if missing)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    d, t_design = _design(Path(args.design_cache))
    act, unc = d.plant.actuator, d.plant.uncertainty
    chain = hc.Sampled(FS, delay_samples=1, antialias=hc.Butterworth(order=4, cutoff_hz=2500.0))
    Kc, fast = dz.split_fast_modes(d.controller, math.pi * FS, "residualize")
    Kd = dz.discretize(Kc, FS, "tustin", None)

    # --- the certificate and its time (setup outside the timed region) ----------------
    times = []
    for _ in range(max(1, args.repeats)):
        t0 = time.perf_counter()
        rep = sampled_passivity(Kd, chain, actuator=act, uncertainty=unc)
        times.append(time.perf_counter() - t0)
    fund = float(np.max(rep.fundamental_deficit_ns_per_m))
    f_fund = float(rep.frequency_hz[int(np.argmax(rep.fundamental_deficit_ns_per_m))])
    dmax = rep.max_deficit_ns_per_m()
    ratio = dmax / FUNDAMENTAL_ESTIMATE
    t_med = statistics.median(times)

    # --- exact thresholds on single-mode structures at 0.9-2.5 kHz --------------------
    def radius(structure, points=BOX9):
        loop = analog_loop(structure, act, unc, None, chain.antialias)
        return float(sampled_loop(loop, Kd, 1).spectral_radius(points[:, 0],
                                                               points[:, 1]).max())

    def threshold(f_mode, mass, hi=400.0):
        k = mass * (2 * math.pi * f_mode) ** 2
        if radius(hc.SDOFStructure(mass, k, hi)) >= 1:
            return math.inf
        lo = 0.0
        while hi - lo > 0.02:
            mid = 0.5 * (lo + hi)
            if mid > 0 and radius(hc.SDOFStructure(mass, k, mid)) >= 1:
                lo = mid
            else:
                hi = mid
        return hi

    thresholds = []
    for f_mode in (900.0, 1200.0, 1400.0, 1480.0, 1500.0, 1600.0, 1800.0, 2200.0, 2500.0):
        for mass in (0.05, 0.3, 1.0):
            thresholds.append({"mode_hz": f_mode, "mass_kg": mass,
                               "unstable_up_to_ns_per_m": threshold(f_mode, mass)})
    th_max = max(t["unstable_up_to_ns_per_m"] for t in thresholds)

    # --- Monte Carlo ----------------------------------------------------------------------
    rng = np.random.default_rng(args.seed)
    singles = hc.structures.single_mode_structures(
        args.structures, seed=args.seed, frequency_hz=(10.0, 3e4), mass_kg=(0.05, 1.0),
        damping_ratio=(0.002, 0.01))
    chains = []
    for G in hc.structures.random_chain_structures(args.structures, seed=args.seed + 1):
        m_a = float(np.exp(rng.uniform(math.log(0.05), math.log(0.5))))
        f_a = float(np.exp(rng.uniform(math.log(100.0), math.log(5000.0))))
        c = float(np.exp(rng.uniform(math.log(20.0), math.log(400.0))))
        k_c = float(np.exp(rng.uniform(math.log(1e4), math.log(1e7))))
        Z = hc.structures.damped_chain(G, m_a, m_a * (2 * math.pi * f_a) ** 2, c, k_c)
        chains.append(hc.structures.ModelStructure(Z, label="damped chain"))
    shaped = hugging(rep, rng, args.structures)
    # the same shapes hugging the fundamental deficit instead (no alias budget): informational
    fund_hug = hugging(rep, np.random.default_rng(args.seed + 7), args.structures,
                       curve=rep.fundamental_deficit_ns_per_m)
    margins = {}
    mc = {}
    for family, sts in (("single_mode", singles), ("damped_chain", chains),
                        ("shaped_hugging_d", shaped),
                        ("shaped_hugging_fundamental", fund_hug)):
        counts = {"meets": [0, 0], "fails": [0, 0], "inconclusive": [0, 0]}
        radii = []
        for st in sts:
            status = rep.check(st).status
            rho = radius(st)
            radii.append(rho)
            unstable = rho >= 1 - 1e-12
            counts[status][0] += 1
            counts[status][1] += int(unstable)
        mc[family] = {k: {"n": v[0], "unstable": v[1]} for k, v in counts.items()}
        margins[family] = {"max_spectral_radius": float(max(radii)),
                           "median_spectral_radius": float(statistics.median(radii))}

    # --- figure ------------------------------------------------------------------------------
    example = hc.SDOFStructure(0.3, 0.3 * (2 * math.pi * 1500.0) ** 2, 2 * 0.005 * 0.3 * 2 *
                               math.pi * 1500.0)
    files = hc.plotting.save_figure(rep.plot(structure=example),
                                    out / "sampled_certificate_deficit")

    goals = {
        "max_deficit_0.8_1.3x_estimate": bool(0.8 <= ratio <= 1.3),
        "critical_frequency_1.3_1.7_khz": bool(1300.0 <= rep.critical_frequency_hz <= 1700.0),
        "deficit_at_or_above_every_exact_threshold": bool(dmax >= th_max),
        "zero_unstable_among_those_meeting_d": bool(
            all(v["meets"]["unstable"] == 0 for v in mc.values())),
        "certificate_time_le_0.5_s": bool(t_med <= 0.5),
    }
    doc = {
        "benchmark": "sampled_certificate", "hinf_casadi_version": hc.__version__,
        "seed": args.seed, "chain": chain.describe(), "design": d.summary(),
        "design_seconds": t_design, "fast_poles": len(fast),
        "certificate": {
            "max_deficit_ns_per_m": dmax, "critical_frequency_hz": rep.critical_frequency_hz,
            "critical_point": rep.critical_point, "fundamental_max_ns_per_m": fund,
            "fundamental_max_frequency_hz": f_fund,
            "ratio_to_fundamental_estimate_106": ratio,
            "max_deficit_100_1000_hz": rep.max_deficit_ns_per_m((100.0, 1000.0)),
            "max_deficit_above_fs_over_2": rep.max_deficit_ns_per_m((FS / 2, 1e7)),
            "alias_harmonics": rep.alias_harmonics, "tail_bound": rep.tail_bound,
            "seconds_median": t_med, "seconds_min": min(times), "seconds_max": max(times),
            "verdict": rep.verdict()},
        "exact_thresholds": {"issue_unstable_up_to": ISSUE_UNSTABLE_UP_TO,
                             "issue_stable_above": ISSUE_STABLE_ABOVE,
                             "max_unstable_up_to": th_max, "rows": thresholds},
        "monte_carlo": mc, "spectral_radius": margins, "goals": goals, "files": files,
    }
    path = out / "sampled_certificate.json"
    path.write_text(json.dumps(doc, indent=2, allow_nan=False, default=float) + "\n",
                    encoding="utf-8")
    print(f"chain: {chain.describe()}")
    print(f"design: {d.summary()}")
    print(f"fundamental max deficit {fund:.2f} N s/m at {f_fund:.0f} Hz; certified max "
          f"{dmax:.2f} N s/m at {rep.critical_frequency_hz:.0f} Hz = {ratio:.3f} x 106")
    print(f"exact loops (single mode at 0.9-2.5 kHz, 3 x 3 box): unstable up to "
          f"{th_max:.2f} N s/m (issue: {ISSUE_UNSTABLE_UP_TO} / {ISSUE_STABLE_ABOVE})")
    for fam, v in mc.items():
        print(f"Monte Carlo {fam}: " + ", ".join(
            f"{k} {x['n']} ({x['unstable']} unstable)" for k, x in v.items())
            + f"; max spectral radius {margins[fam]['max_spectral_radius']:.6f}")
    print(f"certificate time: median {t_med:.3f} s (min {min(times):.3f}, max "
          f"{max(times):.3f}) over {len(times)} calls")
    for k, ok in goals.items():
        print(f"  goal {k}: {'PASS' if ok else 'MISS'}")
    print(f"wrote {path}")
    return 0 if all(goals.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
