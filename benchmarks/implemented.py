"""Survey (issue 20, part 6): which DSP does a model-free design need?

For continuous time and DSPs at 10, 20 and 40 kHz (one sample of delay, ZOH, a
4th-order Butterworth at fs/4 after the DAC) and a structure-damping floor of 0, 10 and
50 N s/m above 1 kHz, it reports

* the damping limit (:func:`hinf_casadi.damping_limit`: the best worst-case added
  damping over 100-1000 Hz found by the LP over a rich basis, re-checked; not a bound);
* the designs of order 2, 4 and 6 (``synthesize(..., objective=AddedDamping, constraints=
  [Passivity(structure_damping_ns_per_m=floor, above_hz=1000)], dsp=chain)``): in-band
  damping on the implemented loop (worst case over the +-50 % box), its fraction of the
  limit, beta*_s of the implemented impedance (continuous: beta*) and the design time;
* an exact Monte Carlo for the best design of each cell: >= 200 seeded random passive
  N-DOF chains (behind a grounded damper, so that their own damping varies) and >= 200
  light single-mode structures (10 Hz - 30 kHz, 0.05-1 kg, zeta 0.2-1 %), each closed
  with the implemented controller at the 3 x 3 points of the actuator box -- the exact
  sampled loop (transition-matrix eigenvalues, :mod:`hinf_casadi.dsp.loop`) on a DSP,
  the closed-loop poles in continuous time. Each structure is classified by whether it
  meets the design's certified deficit d(f) (``Implementation.passivity.check``; in
  continuous time Re Z_s >= max(0, -min Re Z_a)), and by whether it meets the floor the
  design assumed (Re Z_s >= floor(f) on a grid to 200 kHz: the design's
  ``structure_damping_ns_per_m`` above 1 kHz and its rows' 0.5 N s/m below); the goal is
  0 unstable among those that do; the counts among those that do not are reported.

Writes ``implemented.json`` and ``implemented.md`` to ``--out`` (default ./bench_out;
``--update-results`` for the committed benchmarks/results). ``--start limit
[--pole-search N]`` starts each design from the cell's damping limit
(``lim.reduced_controller(k, pole_search=N)``) instead of the order before. ``--quick``: 10 kHz and
continuous, floors 0 and 50, orders 2 and 6, 50 structures per family; ``--rates``,
``--floors``, ``--orders`` choose a part of the grid::

    python benchmarks/implemented.py [--quick] [--structures 200] [--seed 0]
                                     [--rates c,10,20,40] [--floors 0,10,50] [--orders 2,4,6]
                                     [--start chain|limit] [--pole-search N]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
import warnings

import numpy as np

import hinf_casadi as hc
from hinf_casadi.dsp.loop import analog_loop, sampled_loop

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _out import add_out_arguments, out_dir  # noqa: E402

BAND = (100.0, 1000.0)
ABOVE_HZ = 1000.0
BOX9 = np.array([(dk, dc) for dk in (-1.0, 0.0, 1.0) for dc in (-1.0, 0.0, 1.0)])
F_CHECK = np.geomspace(0.5, 2e5, 6000)


def chain_for(fs):
    if fs is None:
        return None
    return hc.Sampled(fs, delay_samples=1, antialias=hc.Butterworth(order=4, cutoff_fraction=0.25),
                      filter_position="output")


def structures(n, seed):
    singles = hc.structures.single_mode_structures(n, seed=seed, frequency_hz=(10.0, 3e4),
                                                   mass_kg=(0.05, 1.0), damping_ratio=(0.002, 0.01))
    rng = np.random.default_rng(seed + 1)
    chains = []
    for G in hc.structures.random_chain_structures(n, seed=seed + 1):
        m_a = float(np.exp(rng.uniform(math.log(0.05), math.log(0.5))))
        f_a = float(np.exp(rng.uniform(math.log(100.0), math.log(5000.0))))
        c = float(np.exp(rng.uniform(math.log(1.0), math.log(400.0))))
        k_c = float(np.exp(rng.uniform(math.log(1e4), math.log(1e7))))
        Z = hc.structures.damped_chain(G, m_a, m_a * (2 * math.pi * f_a) ** 2, c, k_c)
        chains.append(hc.structures.ModelStructure(Z, label="damped chain"))
    return {"single_mode": singles, "chain": chains}


def continuous_deficit(design, act, unc):
    _, worst, _ = hc.robust.added_damping_bounds(design, actuator=act, uncertainty=unc,
                                                 frequency_hz=F_CHECK)
    return np.maximum(0.0, -worst)


def monte_carlo(design, impl, act, unc, families):
    """Counts per family: meets / does not meet the certified deficit, and unstable; and the
    same for the design's assumed floor (sampled: ``impl.passivity.floor``)."""
    out = {}
    if impl is not None:
        Kd, delay, filt = impl.controller, impl.delay_samples, impl.antialias
        rep = impl.passivity
    else:
        d_c = continuous_deficit(design, act, unc)
    for fam, sts in families.items():
        counts = {"meets": [0, 0], "does_not": [0, 0], "meets_floor": [0, 0],
                  "below_floor": [0, 0]}
        for st in sts:
            s = hc.as_structure(st)
            if impl is not None:
                meets = rep.check(s).meets
                on_floor = bool(np.all(s.impedance(F_CHECK).real >= rep.floor(F_CHECK) - 1e-9))
                loop = analog_loop(s, act, unc, None, filt)
                unstable = bool(sampled_loop(loop, Kd, delay).spectral_radius(
                    BOX9[:, 0], BOX9[:, 1]).max() >= 1.0)
            else:
                meets = bool(np.all(s.impedance(F_CHECK).real >= d_c - 1e-9))
                on_floor = meets
                unstable = False
                for dk, dc in BOX9:
                    L = hc.closed_loop(design.controller, structure=s,
                                       actuator=unc.actual(act, dk, dc))
                    if np.max(np.linalg.eigvals(L.A).real) >= 0:
                        unstable = True
                        break
            for key in ("meets" if meets else "does_not",
                        "meets_floor" if on_floor else "below_floor"):
                counts[key][0] += 1
                counts[key][1] += int(unstable)
        out[fam] = {k: {"n": v[0], "unstable": v[1]} for k, v in counts.items()}
    return out


def run(args):
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    plant = hc.generalized_plant(act, hc.VirtualStructure.paper(), unc)
    rates = [None, 10e3] if args.quick else [None, 10e3, 20e3, 40e3]
    floors = [0.0, 50.0] if args.quick else [0.0, 10.0, 50.0]
    orders = [2, 6] if args.quick else [2, 4, 6]
    if args.rates:
        rates = [None if r in ("c", "continuous") else float(r) * 1e3
                 for r in args.rates.split(",")]
    if args.floors:
        floors = [float(x) for x in args.floors.split(",")]
    if args.orders:
        orders = [int(x) for x in args.orders.split(",")]
    fams = structures(args.structures, args.seed)
    rows = []
    for fs in rates:
        chain = chain_for(fs)
        for floor in floors:
            above = ABOVE_HZ if floor > 0 else None
            t0 = time.perf_counter()
            lim = hc.damping_limit(act, unc, BAND, dsp=chain, structure_damping_ns_per_m=floor,
                                   above_hz=above)
            t_lim = time.perf_counter() - t0
            cell = {"fs_hz": fs, "floor_ns_per_m": floor, "limit_ns_per_m": lim.ns_per_m,
                    "limit_seconds": t_lim, "limit_method": lim.method, "designs": []}
            best = None
            init = None
            for k in orders:
                req = hc.Passivity(structure_damping_ns_per_m=floor, above_hz=above)
                t0 = time.perf_counter()
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        if args.start == "limit":
                            # the limit's reduced controller (a pole fit of its K_d, LP refit)
                            init = lim.reduced_controller(k, pole_search=args.pole_search)
                        d = hc.synthesize(plant, order=k, objective=hc.AddedDamping(BAND),
                                          constraints=[req], dsp=chain, init=init)
                except hc.SynthesisError as exc:
                    cell["designs"].append({"order": k, "error": str(exc)[:300]})
                    continue
                t_d = time.perf_counter() - t0
                init = d
                value = d.requirements[0].value
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    if chain is None:
                        impl = None
                        beta = hc.passivity(d).margin
                        dmax = float(continuous_deficit(d, act, unc).max())
                        crit, dfund = math.nan, dmax
                    else:
                        # the design's own floor (and its rows' 0.5 N s/m below 1 kHz)
                        impl = hc.implement(d, simulate=False)
                        beta = impl.passivity.margin
                        dmax = impl.passivity.max_deficit_ns_per_m()
                        crit = impl.passivity.critical_frequency_hz
                        dfund = float(np.max(impl.passivity.fundamental_deficit_ns_per_m))
                row = {"order": k, "added_damping_ns_per_m": value,
                       "fraction_of_limit": value / lim.ns_per_m if lim.ns_per_m > 0 else math.nan,
                       "beta_s": beta, "max_deficit_ns_per_m": dmax, "critical_hz": crit,
                       "max_fundamental_deficit_ns_per_m": dfund, "seconds": t_d}
                cell["designs"].append(row)
                if best is None or value > best[0]:
                    best = (value, d, impl, k)
            if best is not None:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    cell["monte_carlo_order"] = best[3]
                    cell["monte_carlo"] = monte_carlo(best[1], best[2], act, unc, fams)
            rows.append(cell)
            print(json.dumps(cell, default=float), flush=True)
    return rows


def _hz(x):
    return "-" if x is None or not math.isfinite(x) else f"{x:.0f}"


def _num(x):
    return "-" if x is None or not math.isfinite(x) else f"{x:.1f}"


def markdown(rows):
    lines = ["| DSP | floor above 1 kHz [N s/m] | limit [N s/m] | order | in band [N s/m] | "
             "% of limit | beta*_s | max deficit [N s/m] | at [Hz] | fundamental only [N s/m] | "
             "time [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in rows:
        dsp = "continuous" if c["fs_hz"] is None else f"{c['fs_hz'] / 1e3:g} kHz"
        for r in c["designs"]:
            if "error" in r:
                lines.append(f"| {dsp} | {c['floor_ns_per_m']:g} | {c['limit_ns_per_m']:.1f} | "
                             f"{r['order']} | failed | | | | | | |")
                continue
            lines.append(f"| {dsp} | {c['floor_ns_per_m']:g} | {c['limit_ns_per_m']:.1f} | "
                         f"{r['order']} | {r['added_damping_ns_per_m']:.1f} | "
                         f"{100 * r['fraction_of_limit']:.0f} | {r['beta_s']:.3f} | "
                         f"{r['max_deficit_ns_per_m']:.1f} | {_hz(r.get('critical_hz'))} | "
                         f"{_num(r.get('max_fundamental_deficit_ns_per_m'))} | "
                         f"{r['seconds']:.1f} |")
    lines += ["", "| DSP | floor | MC order | family | meet d(f): n (unstable) | "
              "do not: n (unstable) | meet the floor: n (unstable) | below it: n (unstable) |",
              "|---|---|---|---|---|---|---|---|"]
    for c in rows:
        dsp = "continuous" if c["fs_hz"] is None else f"{c['fs_hz'] / 1e3:g} kHz"
        for fam, v in c.get("monte_carlo", {}).items():
            lines.append(f"| {dsp} | {c['floor_ns_per_m']:g} | {c['monte_carlo_order']} | {fam} | "
                         f"{v['meets']['n']} ({v['meets']['unstable']}) | "
                         f"{v['does_not']['n']} ({v['does_not']['unstable']}) | "
                         + (f"{v['meets_floor']['n']} ({v['meets_floor']['unstable']}) | "
                            f"{v['below_floor']['n']} ({v['below_floor']['unstable']}) |"
                            if "meets_floor" in v else "- | - |"))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smaller grid (see the docstring)")
    ap.add_argument("--structures", type=int, default=200, help="per family (default 200)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rates", help="sample rates in kHz, 'c' for continuous (e.g. c,10,20)")
    ap.add_argument("--floors", help="floors in N s/m (e.g. 0,10,50)")
    ap.add_argument("--orders", help="design orders (e.g. 2,4,6)")
    ap.add_argument("--stem", help="output file stem (default implemented[_quick])")
    ap.add_argument("--start", choices=("chain", "limit"), default="chain",
                    help="chain: order k starts from the order before (init=); limit: from "
                         "the cell's damping limit, lim.reduced_controller(k)")
    ap.add_argument("--pole-search", type=int, default=0,
                    help="with --start limit: LP evaluations of the pole search (default 0)")
    add_out_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick and args.structures == 200:
        args.structures = 50
    out = out_dir(args)
    t0 = time.perf_counter()
    rows = run(args)
    doc = {"benchmark": "implemented", "version": hc.__version__, "seed": args.seed,
           "structures_per_family": args.structures, "quick": args.quick,
           "start": args.start, "pole_search": args.pole_search,
           "machine": f"{platform.machine()}, {os.cpu_count()} cores, load "
                      + " ".join(f"{x:.2f}" for x in os.getloadavg()),
           "total_seconds": time.perf_counter() - t0, "cells": rows}
    stem = args.stem or ("implemented_quick" if args.quick else "implemented")
    (out / f"{stem}.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    (out / f"{stem}.md").write_text(f"# Which DSP do I need? ({doc['machine']})\n\n"
                                     + markdown(rows))
    print(markdown(rows))
    bad = sum(v["meets"]["unstable"] for c in rows for v in c.get("monte_carlo", {}).values())
    print(f"unstable among structures meeting d(f): {bad}; wrote {out / stem}.json/.md")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
