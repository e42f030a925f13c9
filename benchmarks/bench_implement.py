"""Benchmark: from design to DSP -- the goals, measured.

Run from the repository root (re-run on a quiet machine for final numbers):

    python benchmarks/bench_implement.py [--repeats 7] [--quick] [--out benchmarks/results]

Designs (built outside the timed regions, seeded): the landed fixed-order designs
``hc.synthesize(plant, order=2, seed=0)`` and ``order=4, seed=0`` and the full-order
Controller 2 ``hc.synthesize(plant)`` (8 states, a 42 kHz pole pair), on the paper's
Controller 2 plant (+-50 %, Q = 0.32, R = 1.4e4).

Goals (the issue's):

1. **Lowest fs with alpha* >= 1** (delay 1 sample, 4th-order Butterworth at fs/4), on
   the paper's SDOF object (Section 4.1) and on the design model (actuator + virtual
   structure): a log sweep 300 Hz - 200 kHz, then bisection to 0.5 % at the last
   transition ("keeps": every swept fs above it has alpha* >= 1).
2. **Reduction loss at fs = 10 kHz** against continuous time, at the SDOF peak.
3. **Certificate vs time simulation** at the nine box points {-1, 0, 1}^2, at
   10 kHz and at the issue's failing configuration (2 kHz, 3 samples, 500 Hz), and
   at a few sweep points on both sides of the stability boundary.
4. **Accuracy of the ray search**: alpha* (64 rays) against a dense reference (720
   rays x 400 radii, no early stop), and the continuous-time estimate's distance.
5. **SOS accuracy**: max relative error of the cascade against the discrete
   state-space controller over 0 < f <= fs/2.
6. **Timings** (medians and min-max over ``--repeats``): ``implement(...,
   simulate=False)`` (discretization, SOS, sampled alpha*, estimate, reductions,
   float32 check) <= 1 s; the continuous-time estimate alone <= 0.05 s; the time
   simulation, separately.
7. The fast-mode policies for the full-order design at 10 kHz.

BLAS threads: the certificate works on thousands of small matrices; on a shared
two-core machine multithreaded BLAS only contends. The script pins one BLAS
thread unless ``--blas-threads`` says otherwise (the setting is recorded).

Not a pytest file.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _out import add_out_arguments, out_dir  # noqa: E402


def _pin_threads(argv):
    n = "1"
    for i, a in enumerate(argv):
        if a == "--blas-threads" and i + 1 < len(argv):
            n = argv[i + 1]
        elif a.startswith("--blas-threads="):
            n = a.split("=", 1)[1]
    if n != "default":
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, n)
    return n


_THREADS = _pin_threads(sys.argv[1:])

import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import hinf_casadi as hc  # noqa: E402
from hinf_casadi.dsp import Butterworth, implement, sweep_fs  # noqa: E402
from hinf_casadi.dsp import certificate as cert  # noqa: E402
from hinf_casadi.dsp.export import _strict  # noqa: E402
from hinf_casadi.dsp.implementation import simulate_box  # noqa: E402
from hinf_casadi.dsp.loop import analog_loop, sampled_loop  # noqa: E402
from hinf_casadi.exceptions import HinfCasadiWarning  # noqa: E402
from hinf_casadi.lft import controller_matrices  # noqa: E402


def _designs():
    plant = hc.paper.reference_plant("paper_controller2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HinfCasadiWarning)
        return plant, {"order 2": hc.synthesize(plant, order=2, seed=0),
                       "order 4": hc.synthesize(plant, order=4, seed=0),
                       "full order": hc.synthesize(plant)}


def _quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HinfCasadiWarning)
        return fn(*a, **k)


def _stats(ts):
    return {"median_s": statistics.median(ts), "min_s": min(ts), "max_s": max(ts),
            "n": len(ts)}


def _timed(fn, repeats):
    ts, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return out, _stats(ts)


def lowest_fs(design, structure, fs_grid):
    sw = _quiet(sweep_fs, design, fs_grid, structure=structure, rtol=0.005)
    return sw


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="fewer sweep points and repeats")
    add_out_arguments(ap)
    ap.add_argument("--blas-threads", default="1",
                    help="BLAS threads (default 1; 'default' leaves the library's choice)")
    args = ap.parse_args(argv)
    reps = 3 if args.quick else args.repeats
    plant, designs = _designs()
    sdof = hc.SDOFStructure.paper()
    act, unc, vs = plant.actuator, plant.uncertainty, plant.vs
    doc = {"blas_threads": _THREADS, "repeats": reps, "quick": args.quick, "designs": {}}
    lines = [f"# bench_implement ({'quick' if args.quick else 'full'}; BLAS threads "
             f"{_THREADS}; {reps} repeats)", ""]
    fs_grid = np.geomspace(300.0, 2e5, 15 if args.quick else 31)
    for name, d in designs.items():
        out = {"summary": d.summary()}
        # 1. lowest fs
        for tag, st in (("sdof", sdof), ("design_model", None)):
            t = time.perf_counter()
            sw = lowest_fs(d, st, fs_grid)
            out[f"sweep_{tag}"] = {"fs_hz": sw.fs, "margin": sw.margin,
                                   "margin_estimate": sw.margin_estimate,
                                   "lowest_fs_hz": sw.lowest_fs_hz,
                                   "certified_ranges_hz": sw.certified_ranges_hz,
                                   "margin_continuous": sw.margin_continuous,
                                   "wall_s": time.perf_counter() - t}
            # simulation cross-check at sweep points around the boundary (stable and not)
            picks = sorted({int(i) for i in np.linspace(0, len(sw.fs) - 1, 5)})
            checks = []
            for i in picks:
                impl = _quiet(implement, d, float(sw.fs[i]), structure=st, quantize=None,
                              n_rays=16)
                s = impl.simulation
                checks.append({"fs_hz": float(sw.fs[i]), "n_unstable": int(np.sum(
                    ~s.certificate_stable)), "agree": int(np.sum(s.agree)),
                    "disagree": s.n_disagree, "undecided": s.n_undecided})
            out[f"sim_sweep_{tag}"] = checks
        # 2/3/5. at 10 kHz on the SDOF object
        impl = _quiet(implement, d, 10000.0, structure=sdof, quantize=("q15", "q31"))
        s = impl.simulation
        out["at_10khz"] = {
            "margin": impl.margin, "margin_continuous": impl.margin_continuous,
            "margin_estimate": impl.margin_estimate, "estimate_error": impl.estimate_error,
            "critical_frequency_hz": impl.critical_frequency_hz,
            "reduction_db": impl.reduction_db,
            "reduction_continuous_db": impl.reduction_continuous_db,
            "reduction_loss_db": impl.reduction_loss_db, "sos_error": impl.sos_error,
            "sim": {"agree": int(np.sum(s.agree)), "disagree": s.n_disagree,
                    "undecided": s.n_undecided, "verdict": list(s.verdict),
                    "n_samples": s.n_samples},
            "quantization": {k: {"margin": q.margin, "reduction_db": q.reduction_db,
                                 "frf_error": q.frf_error, "lost": q.lost_stability}
                             for k, q in impl.quantization.items()},
            "fast_poles_hz": list(np.abs(impl.fast_poles) / (2 * np.pi)),
            "margin_fast_modes": impl.margin_fast_modes,
            "reduction_fast_modes_db": impl.reduction_fast_modes_db}
        bad = _quiet(implement, d, 2000.0, delay_samples=3,
                     antialias=Butterworth(4, cutoff_hz=500.0), structure=sdof, quantize=None)
        s = bad.simulation
        out["issue_failing_case"] = {"margin": bad.margin, "nominal_stable": bad.nominal_stable,
                                     "n_unstable": int(np.sum(~s.certificate_stable)),
                                     "agree": int(np.sum(s.agree)), "disagree": s.n_disagree,
                                     "undecided": s.n_undecided}
        # 4. accuracy against the dense reference (SDOF at 10 kHz; design model where stable)
        acc = []
        cases = [("sdof", sdof, 10000.0)]
        dm = out["sweep_design_model"]
        ok = [f for f, m in zip(dm["fs_hz"], dm["margin"], strict=True) if 0 < m < 4]
        if ok:
            cases.append(("design_model", None, float(ok[len(ok) // 2])))
        for tag, st, fs in cases:
            im = _quiet(implement, d, fs, structure=st, quantize=None, simulate=False)
            loop = analog_loop(st, act, unc, vs, im.antialias)
            sl_ = sampled_loop(loop, im.controller, 1)
            t = time.perf_counter()
            ref = cert.dense_reference(sl_, n_rays=180 if args.quick else 720,
                                       n_radii=100 if args.quick else 400)
            acc.append({"model": tag, "fs_hz": fs, "ray_margin": im.margin,
                        "reference": ref.alpha, "rel_error": (im.margin - ref.alpha) / ref.alpha,
                        "estimate": im.margin_estimate, "reference_evaluations": ref.n_evaluations,
                        "reference_s": time.perf_counter() - t})
        out["accuracy"] = acc
        # 6. timings
        _, t_impl = _timed(lambda d=d: _quiet(implement, d, 10000.0, structure=sdof,
                                              simulate=False), reps)
        _, t_impl_dm = _timed(lambda d=d: _quiet(implement, d, 10000.0, simulate=False), reps)
        loop_f = analog_loop(sdof, act, unc, vs, Butterworth(4, cutoff_hz=2500.0))
        K = controller_matrices(impl.continuous_controller)
        _, t_est = _timed(lambda lf=loop_f, K=K: cert.delay_margin(lf, K, 1.5e-4), max(reps, 5))
        sl_ = sampled_loop(loop_f, impl.controller, 1)
        _, t_sim = _timed(lambda s_=sl_, im=impl: simulate_box(
            s_, sdof, act, unc, vs, im.antialias, "input", im.sos, 10000.0, 1), reps)
        out["timings"] = {"implement_sdof": t_impl, "implement_design_model": t_impl_dm,
                          "estimate": t_est, "simulation": t_sim}
        # 5b. SOS accuracy over fs (residualized controller, Tustin)
        from hinf_casadi.dsp import discretize as dz

        sos_fs = {}
        for fs in (500.0, 1e3, 2e3, 5e3, 1e4, 2e4, 5e4, 1e5, 2e5):
            Kc = dz.split_fast_modes(d.controller, math.pi * fs, "residualize")[0]
            Kd = dz.discretize(Kc, fs, "tustin", None)
            sos_fs[f"{fs:g}"] = dz.sos_error(dz.to_sos(Kd), Kd, fs)
        out["sos_error_vs_fs"] = sos_fs
        # 7. fast modes
        if impl.fast_poles.size:
            pol = {}
            for p in ("residualize", "truncate", "keep"):
                im = _quiet(implement, d, 10000.0, structure=sdof, fast_modes=p, quantize=None,
                            simulate=False)
                pol[p] = {"margin": im.margin, "reduction_db": im.reduction_db,
                          "order": im.controller.nstates, "sos_error": im.sos_error}
            out["fast_modes"] = pol
        doc["designs"][name] = out
        new = _report(name, out)
        lines += new
        print("\n".join(new), flush=True)
    args.out = str(out_dir(args))
    stem = Path(args.out) / ("bench_implement_quick" if args.quick else "bench_implement")
    with open(f"{stem}.json", "w", encoding="utf-8") as fh:
        json.dump(_strict(doc), fh, indent=2, allow_nan=False)
    with open(f"{stem}.md", "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"wrote {stem}.json, {stem}.md")
    return 0


def _fmt(x, spec=".4g"):
    return "none" if x is None or (isinstance(x, float) and not math.isfinite(x)) else \
        format(x, spec)


def _report(name, o):
    a = o["at_10khz"]
    t = o["timings"]
    bad = o["issue_failing_case"]
    lines = [f"## {name}: {o['summary']}", ""]
    for tag in ("sdof", "design_model"):
        sw = o[f"sweep_{tag}"]
        sims = o[f"sim_sweep_{tag}"]
        lines.append(f"- lowest fs keeping alpha* >= 1 ({tag}, delay 1, Butterworth 4 at fs/4): "
                     f"{_fmt(sw['lowest_fs_hz'], '.5g')} Hz (swept fs with alpha* >= 1: "
                     + (", ".join(f"{a:.4g}-{b:.4g}" for a, b in sw["certified_ranges_hz"])
                        or "none") + f" Hz); continuous alpha* "
                     f"{sw['margin_continuous']:.5g}; sweep {sw['wall_s']:.1f} s")
        lines.append("  - simulation at sweep points: " + "; ".join(
            f"{c['fs_hz']:.4g} Hz: {c['n_unstable']} unstable, {c['agree']}/9 agree, "
            f"{c['disagree']} disagree, {c['undecided']} undecided" for c in sims))
    lines += [
        f"- 10 kHz (SDOF): alpha* {a['margin']:.6g} (continuous {a['margin_continuous']:.6g}, "
        f"estimate {a['margin_estimate']:.6g}, estimate - sampled {a['estimate_error']:+.3g}); "
        f"reduction {a['reduction_db']:.3f} dB vs {a['reduction_continuous_db']:.3f} dB "
        f"continuous: loss {a['reduction_loss_db']:+.3f} dB; SOS error {a['sos_error']:.2g}",
        f"- 10 kHz simulation at the 9 box points: {a['sim']['agree']}/9 agree, "
        f"{a['sim']['disagree']} disagree, {a['sim']['undecided']} undecided "
        f"({a['sim']['n_samples']} samples)",
        f"- issue's failing case (2 kHz, delay 3, 500 Hz): alpha* {bad['margin']:.4g}, "
        f"{bad['n_unstable']} of 9 points unstable, {bad['agree']}/9 agree, "
        f"{bad['disagree']} disagree",
        "- quantization at 10 kHz: " + "; ".join(
            f"{k}: alpha* {q['margin']:.5g}, reduction {_fmt(q['reduction_db'], '.3f')} dB, "
            f"response error {q['frf_error']:.2g}{' LOST' if q['lost'] else ''}"
            for k, q in a["quantization"].items()),
    ]
    for r in o["accuracy"]:
        lines.append(f"- accuracy ({r['model']}, {r['fs_hz']:.5g} Hz): ray alpha* "
                     f"{r['ray_margin']:.8g} vs dense reference {r['reference']:.8g} "
                     f"(rel {r['rel_error']:+.2g}); estimate {r['estimate']:.6g}")
    ti, te = t["implement_sdof"], t["estimate"]
    lines.append(
        f"- timings: implement+certificate SDOF {ti['median_s']:.3f} s (min {ti['min_s']:.3f}, "
        f"max {ti['max_s']:.3f}); design model {t['implement_design_model']['median_s']:.3f} s; "
        f"estimate {te['median_s']:.4f} s (min {te['min_s']:.4f}, max {te['max_s']:.4f}); "
        f"simulation {t['simulation']['median_s']:.3f} s")
    lines.append("- SOS error vs fs: " + ", ".join(
        f"{k} Hz {e:.1e}" for k, e in o["sos_error_vs_fs"].items()))
    if "fast_modes" in o:
        lines.append("- fast modes (10 kHz, SDOF): " + "; ".join(
            f"{k}: alpha* {v['margin']:.6g}, reduction {v['reduction_db']:.3f} dB, order "
            f"{v['order']}, SOS error {v['sos_error']:.2g}" for k, v in o["fast_modes"].items()))
    return lines + [""]


if __name__ == "__main__":
    raise SystemExit(main())
