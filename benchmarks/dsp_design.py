"""Design for the implementation (issue 20, part 4): damping and deficit as implemented.

    python benchmarks/dsp_design.py [--orders 2,4,6] [--cases 10k,20k] [--starts engine,limit]
                                    [--out ./bench_out] [--update-results]

For each chain (10 kHz / delay 1 / Butterworth(4) at 2.5 kHz, and 20 kHz / 1 / 5 kHz,
the filter after the DAC as in the paper) and each order, ``hc.synthesize`` maximizes
the worst-case added damping over 100-1000 Hz on the implemented loop, with the
passivity floor ``Passivity(structure_damping_ns_per_m=50, above_hz=1000)`` (Re Z_a
>= -0.5 N s/m below 1 kHz, >= -50 above), ``dsp=`` the chain.

Every figure is re-checked **independently of the NLP and of
hinf_casadi.synthesis.implemented**: K_d is the Tustin discretization of the design's
prototype by python-control (``sample_system``), K_eff = K_d(e^{j w T}) x ZOH x delay x
filter is evaluated on a dense grid to 100 kHz (log to fs/2, then fs/1000 apart), and
the worst case over the +-50 % box is a brute-force minimum over the box's edges
(201 points each; Re Z_a is harmonic in (k, c), so the edges hold the minimum).
Every controller is also checked to be stable (its continuous prototype, hence K_d).

Goals (the issue): at 10 kHz, order <= 6: >= 60 N s/m in band, deficit <= 0.5 below
1 kHz and <= 50 above, design time <= 10 s; at 20 kHz: >= 150 N s/m. "% of limit" is
against the damping limit computed in the same run (``limit`` start; otherwise the
committed 66.1 and 175.4 N s/m).

Two starts (``--starts engine,limit``):

* ``engine``: the engine's own starts (chain templates). Orders are chained: order k
  also starts from the order k - 2 design (``init=``; the engine never returns worse
  than its init), as a user would; ``--no-chain`` runs each order from the templates
  alone. The time is that of the one call.
* ``limit``: ``lim = hc.damping_limit(act, unc, BAND, dsp=chain,
  structure_damping_ns_per_m=50, above_hz=1000, basis=LimitBasis(n_sections=80,
  n_taps=25))`` once per chain (its time is reported on its own), then per order
  ``K0 = lim.reduced_controller(k)`` (the Tustin prototype of a refit order-k K_d) and
  ``synthesize(..., init=K0)``. The time is reduced_controller + synthesize; the row
  also reports the start's own rechecked value. ``--pole-search N`` adds N LP
  evaluations of a Nelder-Mead search over the start's poles.

The certificate columns are the harmonic certificate with every alias term
(``hc.implement(design).passivity``, against the design's own floor: 50 N s/m above 1 kHz,
the rows' 0.5 below); ``start_engine_check`` in the JSON holds the start's own floor margin,
band value, certificate and the largest real part of its continuous prototype loop with the
design model (a start with an unstable one is designed on the decoupled model).

Measured 2026-12-22 (``dsp_design.md``, runs merged, the floor rows with the alias
terms): engine starts 14.46 / 19.97 / 20.01 N s/m at orders 2 / 4 / 6 (10 kHz); limit
starts at order 6: 40.75 N s/m at 10 kHz (limit 66.82) and, with ``--pole-search 300``,
64.81 at 20 kHz (limit 94.96); every design certified for its floor.

Timing: one untimed warm-up design per order (it compiles the NLP of that structure
into the disk cache), then the timed designs (wall time of ``synthesize``, seeded,
deterministic). Output: ``dsp_design.json`` and ``dsp_design.md`` in ``--out``
(default ./bench_out; benchmarks/results only with ``--update-results``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from pathlib import Path

import control as ct
import numpy as np

import hinf_casadi as hc
from hinf_casadi.lft import lower_lft
from hinf_casadi.synthesis import LimitBasis
from hinf_casadi.synthesis.implemented import band_minima, floor_margin

CASES = {"10k": (10e3, 2500.0, 60.0, 66.1), "20k": (20e3, 5000.0, 150.0, 175.4)}
BAND = (100.0, 1000.0)
FLOOR, ABOVE = 50.0, 1000.0
TOL = 0.5
TIME_GOAL_S = 10.0
F_MAX = 1e5


def dense_grid(fs: float) -> np.ndarray:
    """Check grid, independent of the NLP's samples: log to fs/2, then fs/1000 apart."""
    lo = np.geomspace(1.0, fs / 2, 6000)
    hi = np.arange(fs / 2, F_MAX + fs / 1000, fs / 1000)
    return np.unique(np.concatenate([lo, hi, [ABOVE * (1 - 1e-9), ABOVE]]))


def k_eff_independent(K, chain, f) -> np.ndarray:
    """K_d(e^{j w T}) x ZOH x delay x filters, K_d from python-control's Tustin."""
    opts = {}
    if chain.prewarp_hz:
        opts["prewarp_frequency"] = 2 * math.pi * chain.prewarp_hz
    Kd = ct.sample_system(K, chain.dt, method="bilinear", **opts)
    z = np.exp(2j * math.pi * f * chain.dt)
    num, den = (np.asarray(x, float).ravel() for x in ct.tfdata(Kd)[:2])
    kd = np.polyval(num, z) / np.polyval(den, z)
    T = chain.dt
    w = 2 * math.pi * f
    zoh = np.sinc(f * T) * np.exp(-0.5j * w * T)
    delay = np.exp(-1j * w * T * chain.delay_samples)
    s = 1j * w
    filt = np.ones_like(s)
    for flt in chain.filters():
        b, a = ct.tfdata(ct.ss(*flt.matrices(), np.zeros((1, 1))))[:2]
        b, a = np.asarray(b, float).ravel(), np.asarray(a, float).ravel()
        filt = filt * np.polyval(b, s) / np.polyval(a, s)
    return kd * zoh * delay * filt


def worst_over_box(Ke, f, act, unc, n: int = 201) -> np.ndarray:
    """Brute-force min over the edges of the box of Re Z_a with K_eff (N s/m)."""
    s = 2j * math.pi * f
    t = np.linspace(-1.0, 1.0, n)
    pts = np.concatenate([np.stack([t, -np.ones(n)], 1), np.stack([t, np.ones(n)], 1),
                          np.stack([-np.ones(n), t], 1), np.stack([np.ones(n), t], 1)])
    out = np.full(f.shape, np.inf)
    for dk, dc in pts:
        k = act.stiffness + dk * unc.stiffness
        c = act.damping + dc * unc.damping
        z = (act.mass * s * (Ke * s * s + c * s + k) / (act.mass * s * s + c * s + k)).real
        out = np.minimum(out, z)
    return out


def check(design, act, unc) -> dict:
    """In-band damping and deficits of the implemented loop, recomputed independently."""
    chain = design.dsp
    f = dense_grid(chain.fs)
    worst = worst_over_box(k_eff_independent(design.controller, chain, f), f, act, unc)
    fb = np.geomspace(*BAND, 3000)
    band = worst_over_box(k_eff_independent(design.controller, chain, fb), fb, act, unc)
    deficit = np.maximum(0.0, -worst)
    below, above = f < ABOVE, f >= ABOVE
    lam = np.linalg.eigvals(np.asarray(design.controller.A)) if design.controller.nstates \
        else np.zeros(0)
    # the certificate with every alias harmonic (not independent of the package: it is the
    # verdict a user gets), against the design's own floor (50 above 1 kHz, 0.5 below)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)
        rep = hc.implement(design).passivity
    return {"added_damping_ns_per_m": float(band.min()),
            "certified_below_ns_per_m": rep.max_deficit_ns_per_m((1e-3, ABOVE * (1 - 1e-9))),
            "certified_above_ns_per_m": rep.max_deficit_ns_per_m((ABOVE, 1e9)),
            "certified_critical_hz": rep.critical_frequency_hz,
            "beta_s": rep.margin, "certified": rep.certified,
            "certificate_s": rep.timings["total"],
            "stable": bool(np.all(lam.real < 0)),
            "band_min_at_hz": float(fb[int(np.argmin(band))]),
            "deficit_below_ns_per_m": float(deficit[below].max()),
            "deficit_above_ns_per_m": float(deficit[above].max()),
            "deficit_above_at_hz": float(f[above][int(np.argmax(deficit[above]))]),
            "grid_points": int(f.size), "grid_max_hz": float(f.max())}


def design_for(plant, chain, order: int, seed: int = 0, init=None):
    t0 = time.perf_counter()
    extra = {} if init is None else {"init": init}
    try:
        d = hc.synthesize(plant, order=order, seed=seed, **extra,
                          objective=hc.AddedDamping(BAND),
                          constraints=[hc.Passivity(structure_damping_ns_per_m=FLOOR,
                                                    above_hz=ABOVE)],
                          dsp=chain)
        status = "ok"
    except hc.SynthesisError as exc:
        d, status = exc.best, f"SynthesisError: {exc}"
    return d, time.perf_counter() - t0, status


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--orders", default="2,4,6")
    ap.add_argument("--cases", default="10k,20k")
    ap.add_argument("--starts", default="engine,limit",
                    help="engine: the engine's own starts; limit: init = "
                    "damping_limit(...).reduced_controller(order)")
    ap.add_argument("--pole-search", type=int, default=0,
                    help="limit start: LP evaluations of the local pole search after the fit "
                    "(reduced_limit(pole_search=...); default 0)")
    ap.add_argument("--out", default="./bench_out")
    ap.add_argument("--stem", default="dsp_design", help="output file names (STEM.json/.md)")
    ap.add_argument("--update-results", action="store_true",
                    help="write into benchmarks/results instead of --out")
    ap.add_argument("--no-chain", action="store_true",
                    help="design every order from the chain templates only (default: order k "
                    "also starts from the order k - 2 design, init=, never worse than it)")
    ap.add_argument("--no-warmup", action="store_true",
                    help="skip the untimed warm-up design per order (compile included)")
    args = ap.parse_args(argv)
    out = Path(__file__).resolve().parent / "results" if args.update_results \
        else Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    orders = [int(x) for x in args.orders.split(",")]
    cases = [c.strip() for c in args.cases.split(",")]
    act = hc.ProofMassActuator.paper()
    vs = hc.VirtualStructure.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    plant = hc.generalized_plant(act, vs, unc)
    chains = {c: hc.Sampled(CASES[c][0], 1, antialias=hc.Butterworth(4, cutoff_hz=CASES[c][1]),
                            filter_position="output") for c in cases}
    starts = [x.strip() for x in args.starts.split(",")]
    if not args.no_warmup:
        for order in orders:       # compiles each structure's NLP (disk cache), untimed
            design_for(plant, chains[cases[0]], order)
    rows = []
    limits = {}
    for c in cases:
        fs, fc, goal, lp = CASES[c]
        for start in starts:
            lim, t_lim = None, math.nan
            if start == "limit":
                t0 = time.perf_counter()
                lim = hc.damping_limit(act, unc, BAND, dsp=chains[c],
                                       structure_damping_ns_per_m=FLOOR, above_hz=ABOVE,
                                       basis=LimitBasis(n_sections=80, n_taps=25))
                t_lim = time.perf_counter() - t0
                lp = lim.ns_per_m
                limits[c] = {"ns_per_m": lim.ns_per_m, "time_s": t_lim,
                             "floor_slack_ns_per_m": lim.floor_slack_ns_per_m,
                             "summary": lim.summary()}
                print(f"{c}: {lim.summary()} [{t_lim:.1f} s]", flush=True)
            prev = None
            for order in orders:
                row = {"case": c, "fs_hz": fs, "cutoff_hz": fc, "order": order, "start": start,
                       "goal_ns_per_m": goal, "lp_limit_ns_per_m": lp}
                t_start = 0.0
                if start == "limit":
                    t0 = time.perf_counter()
                    red = lim.reduced_limit(order, pole_search=args.pole_search)
                    init = hc.sampling.tustin_prototype(red.controller, chains[c])
                    t_start = time.perf_counter() - t0
                    # the engine's own check of the start (its floor margin and band value)
                    ch = chains[c].for_design()
                    rep0 = hc.robust.sampled_passivity(
                        init, ch, actuator=act, uncertainty=unc,
                        structure_damping_ns_per_m=FLOOR, above_hz=ABOVE,
                        floor_below_ns_per_m=TOL)
                    lam0 = np.linalg.eigvals(lower_lft(plant, init).A)
                    row["start_engine_check"] = {
                        "beta_s": floor_margin(init, act, unc, ch, FLOOR, ABOVE)[0],
                        "band_ns_per_m": band_minima(init, act, unc, BAND, ch)[0][1],
                        "certified_beta_s": rep0.margin,
                        "certified_below_ns_per_m": rep0.max_deficit_ns_per_m(
                            (1e-3, ABOVE * (1 - 1e-9))),
                        "certified_above_ns_per_m": rep0.max_deficit_ns_per_m((ABOVE, 1e9)),
                        # the engine keeps the continuous design-model loop (the prototype
                        # closed with the virtual structure) stable: irrelevant to the
                        # implemented loop, but a start outside it is not kept
                        "design_model_loop_max_real_rad_s": float(np.max(lam0.real)),
                        "controller": {k: np.asarray(getattr(init, k)).tolist()
                                       for k in ("A", "B", "C", "D")}}
                    row.update({"init": "lim.reduced_controller(order)",
                                "start_ns_per_m": red.ns_per_m,
                                "start_floor_slack_ns_per_m": red.floor_slack_ns_per_m,
                                "start_time_s": t_start, "limit_time_s": t_lim})
                else:
                    init = None if args.no_chain or prev is None else prev.controller
                    row["init"] = None if init is None else "the previous order's design"
                d, wall, status = design_for(plant, chains[c], order, init=init)
                prev = d if d is not None else prev
                row.update({"status": status, "time_s": wall + t_start,
                            "pole_search": args.pole_search if start == "limit" else None,
                            "synthesize_time_s": wall})
                if d is not None:
                    row.update(check(d, act, unc))
                    row["reported"] = [r.summary() for r in d.requirements]
                    row["fraction_of_lp"] = row["added_damping_ns_per_m"] / lp
                    row["meets_damping"] = row["added_damping_ns_per_m"] >= goal
                    row["meets_deficit"] = (row["deficit_below_ns_per_m"] <= TOL + 1e-9
                                            and row["deficit_above_ns_per_m"] <= FLOOR + 1e-9
                                            and row["certified_below_ns_per_m"] <= TOL + 1e-6
                                            and row["certified_above_ns_per_m"]
                                            <= FLOOR + 1e-6)
                    row["meets_time"] = row["time_s"] <= TIME_GOAL_S
                    row["controller"] = {k: np.asarray(getattr(d.controller, k)).tolist()
                                         for k in ("A", "B", "C", "D")}
                rows.append(row)
                print(f"{c} {start} order {order}: "
                      f"{row.get('added_damping_ns_per_m', math.nan):.2f} N s/m (goal {goal:g}, "
                      f"limit {lp:.1f}), start {row.get('start_ns_per_m', math.nan):.2f}, "
                      f"deficit < 1 kHz {row.get('deficit_below_ns_per_m', math.nan):.3f}, "
                      f"> 1 kHz {row.get('deficit_above_ns_per_m', math.nan):.2f}, certified "
                      f"{row.get('certified_below_ns_per_m', math.nan):.3f} / "
                      f"{row.get('certified_above_ns_per_m', math.nan):.2f}, "
                      f"{row['time_s']:.1f} s, {status}", flush=True)
    meta = {"python": sys.version.split()[0], "hinf_casadi": hc.__version__,
            "threads": os.environ.get("OPENBLAS_NUM_THREADS"), "band_hz": BAND,
            "floor_ns_per_m": FLOOR, "above_hz": ABOVE, "tol_ns_per_m": TOL,
            "box": "+-50 % of k0 and c0", "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                     time.gmtime())}
    meta["limits"] = limits
    (out / f"{args.stem}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = ["| chain | start | order | in-band (N s/m) | goal | % of limit | start's value | "
             "deficit < 1 kHz | deficit > 1 kHz | certified < 1 kHz | certified > 1 kHz | "
             "beta*_s | stable | time (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "added_damping_ns_per_m" not in r:
            lines.append(f"| {r['case']} | {r['start']} | {r['order']} | failed | | | | | | | "
                         f"| | | {r['time_s']:.1f} |")
            continue
        sv = f"{r['start_ns_per_m']:.2f}" if "start_ns_per_m" in r else ""
        lines.append(f"| {r['case']} | {r['start']} | {r['order']} | "
                     f"{r['added_damping_ns_per_m']:.2f} | {r['goal_ns_per_m']:g} | "
                     f"{100 * r['fraction_of_lp']:.0f} % | {sv} | "
                     f"{r['deficit_below_ns_per_m']:.3f} | {r['deficit_above_ns_per_m']:.2f} | "
                     f"{r['certified_below_ns_per_m']:.3f} | "
                     f"{r['certified_above_ns_per_m']:.2f} | {r['beta_s']:.4g} | "
                     f"{'yes' if r['stable'] else 'NO'} | {r['time_s']:.1f} |")
    for c, lim in limits.items():
        lines.append(f"\n{c}: {lim['summary']}; {lim['time_s']:.0f} s")
    (out / f"{args.stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out / (args.stem + '.json')}, {out / (args.stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
