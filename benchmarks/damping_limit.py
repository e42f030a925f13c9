"""Benchmark: the damping limit (issue 20, part 5) and a start for the order-6 passive design.

Cases, on the paper's actuator (Table 1) with the +-50 % box in k and c, band 100-1000 Hz:

* ``continuous``: passive (floor 0), the default 121-function basis. Goal >= 186 N s/m.
* ``10k-strict``: fs 10 kHz, delay 1, Butterworth(4) at fs/4, floor 0 (issue: 1.9 N s/m).
* ``10k-floor50``: the same chain, floor 50 N s/m above 1 kHz. Goal >= 71 N s/m.
* ``20k-floor50``: fs 20 kHz, delay 1, Butterworth(4) at fs/4, the same floor. Goal >= 178.
* ``10k-floor50-fundamental``, ``20k-floor50-fundamental``: the same with
  ``alias_terms=False`` (the fundamental harmonic only, as the issue's estimates of 71 and
  178 N s/m were made). The default limit also imposes the alias rows, so that the
  controller's harmonic certificate meets the floor; the goals are shown on both.
* ``order6``: ``synthesize(plant, order=6, objective=AddedDamping((100, 1000)),
  constraints=[Passivity()], init=limit.reduced_controller(6))``. Goal >= 168 N s/m
  (orders 4-6 from the usual starts stop at 157.3).

Every value is the rechecked one (the best found, not a bound). Writes
``damping_limit.json`` and ``damping_limit.md`` to ``--out`` (default ./bench_out);
``--update-results`` also writes them to benchmarks/results. Not a pytest file::

    python benchmarks/damping_limit.py [--cases continuous,order6] [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import hinf_casadi as hc
from hinf_casadi.synthesis import LimitBasis

BAND = (100.0, 1000.0)
GOALS = {"continuous": 186.0, "10k-floor50": 71.0, "20k-floor50": 178.0, "order6": 168.0,
         "10k-floor50-fundamental": 71.0, "20k-floor50-fundamental": 178.0}
CASES = ("continuous", "10k-strict", "10k-floor50", "10k-floor50-fundamental", "20k-floor50",
         "20k-floor50-fundamental", "order6")


def _chain(fs):
    return hc.Sampled(fs, delay_samples=1, antialias=hc.Butterworth(4, cutoff_hz=fs / 4))


def _bases(quick):
    if quick:
        return LimitBasis(n_sections=16, points_per_decade=50), LimitBasis(
            n_sections=16, n_taps=8, points_per_decade=40, n_images=8)
    return LimitBasis(), LimitBasis(n_sections=80, n_taps=25)


def run(cases, quick=False):
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    cont_basis, disc_basis = _bases(quick)
    rows = []
    cont = None
    specs = {
        "continuous": {},
        "10k-strict": {"dsp": _chain(10e3)},
        "10k-floor50": {"dsp": _chain(10e3), "structure_damping_ns_per_m": 50.0,
                        "above_hz": 1000.0},
        "20k-floor50": {"dsp": _chain(20e3), "structure_damping_ns_per_m": 50.0,
                        "above_hz": 1000.0},
    }
    for name in ("10k-floor50", "20k-floor50"):
        specs[name + "-fundamental"] = dict(specs[name], alias_terms=False)
    for name in cases:
        if name == "order6":
            continue
        kw = specs[name]
        basis = cont_basis if "dsp" not in kw else disc_basis
        t0 = time.perf_counter()
        lim = hc.damping_limit(act, unc, BAND, basis=basis, **kw)
        wall = time.perf_counter() - t0
        if name == "continuous":
            cont = lim
        rows.append({"case": name, "ns_per_m": lim.ns_per_m, "lp_value": lim.lp_value,
                     "goal": GOALS.get(name), "met": (lim.ns_per_m >= GOALS[name]
                                                     if name in GOALS else None),
                     "n_basis": lim.n_basis, "states": lim.controller.nstates,
                     "floor_slack_ns_per_m": lim.floor_slack_ns_per_m,
                     "passivity_margin": lim.passivity_margin, "repair_scale": lim.repair_scale,
                     "rounds": lim.n_rounds, "rows": lim.n_rows, "time_s": wall,
                     "basis": lim.basis.describe(lim.dsp), "summary": lim.summary()})
        print(rows[-1]["summary"], f"[{wall:.1f} s]", flush=True)
    if "order6" in cases:
        if cont is None:
            cont = hc.damping_limit(act, unc, BAND, basis=cont_basis)
        plant = hc.generalized_plant(act, hc.VirtualStructure.paper(), unc)
        t0 = time.perf_counter()
        start = cont.reduced_controller(6)
        start_val = hc.passivity(start, actuator=act, uncertainty=unc)
        d = hc.synthesize(plant, order=6, objective=hc.AddedDamping(BAND),
                          constraints=[hc.Passivity()], init=start)
        wall = time.perf_counter() - t0
        rep = hc.passivity(d.controller, actuator=act, uncertainty=unc)
        val = rep.min_added_damping(BAND)
        rows.append({"case": "order6", "ns_per_m": val, "goal": GOALS["order6"],
                     "met": val >= GOALS["order6"], "beta": rep.margin,
                     "fraction_of_limit": cont.fraction(val),
                     "start_beta": start_val.margin,
                     "start_ns_per_m": start_val.min_added_damping(BAND), "time_s": wall,
                     "summary": (f"order-6 passive design from the limit's balanced "
                                 f"truncation: {val:.4g} N s/m, beta* {rep.margin:.4g}, "
                                 f"{100 * cont.fraction(val):.1f} % of the limit "
                                 f"{cont.ns_per_m:.4g}")})
        print(rows[-1]["summary"], f"[{wall:.1f} s]", flush=True)
    return rows


def _markdown(rows):
    out = ["| case | N s/m | LP value | repair scale | goal | met | basis / start | time [s] |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        goal = "" if r.get("goal") is None else f"{r['goal']:g}"
        met = "" if r.get("met") is None else ("yes" if r["met"] else "no")
        extra = r.get("basis", f"start beta* {r.get('start_beta', float('nan')):.3g}")
        lp = "" if r.get("lp_value") is None else f"{r['lp_value']:.2f}"
        sc = "" if r.get("repair_scale") is None else f"{r['repair_scale']:.4f}"
        out.append(f"| {r['case']} | {r['ns_per_m']:.2f} | {lp} | {sc} | {goal} | {met} | "
                   f"{extra} | {r['time_s']:.1f} |")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--quick", action="store_true", help="coarse bases (smoke run)")
    ap.add_argument("--out", default="bench_out")
    ap.add_argument("--update-results", action="store_true",
                    help="also write benchmarks/results/damping_limit.*")
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        ap.error(f"unknown case(s) {unknown}; allowed: {', '.join(CASES)}")
    rows = run(cases, quick=args.quick)
    dirs = [Path(args.out)]
    if args.update_results:
        dirs.append(Path(__file__).resolve().parent / "results")
    for d in dirs:
        d.mkdir(parents=True, exist_ok=True)
        (d / "damping_limit.json").write_text(json.dumps(rows, indent=1, default=str))
        (d / "damping_limit.md").write_text(_markdown(rows))
    return rows


if __name__ == "__main__":
    main()
