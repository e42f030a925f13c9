"""Benchmark: hinf_norm against SLICOT AB13DD, and the Riccati full-order path against SB10AD.

Run from the repository root (re-run on a quiet machine for final numbers)::

    python benchmarks/bench_norm.py [--repeats 200] [--riccati-repeats 30] [--quick]
                                    [--out bench_out] [--update-results]

Goals (issue 22, part 4): ``hinf_norm`` <= 1.5 x AB13DD on the paper's loops, and the
Riccati full-order path (``synthesize(plant)``) <= 1 x SB10AD job=1.

Systems (all seeded, built outside the timed region):

* ``paper-k1``, ``paper-k2``, ``paper-k4``: the paper's Controller 2 plant closed with the
  committed fixed-order designs of orders 1, 2 and 4
  (``benchmarks/results/full_vs_reduced_paper_controller2.json``);
* ``paper-full``: the same plant closed with ``synthesize(plant)`` (Riccati, order 8);
* ``paper-sb10ad``: the plant scaled (time 1e4, u 1e-3, y 1e5), SB10AD job=1 controller
  mapped back (16 states, poles ~21 Hz ... 42 kHz, the loop of ``tests/test_norms.py``);
* ``random-n{6,12,24}``: seeded random stable MIMO systems (2 inputs, 3 outputs);
* ``light-n8``: four modes with damping ratios 1e-5 ... 2e-2 (MIMO, D != 0);
* ``zeta1e-8``: four modes, one with damping ratio 1e-8, mixed by a similarity (seed 1):
  AB13DD's returned value differs from the exact sigma_max at its own peak frequency by
  ~2e-4 (recorded as ``ab13dd_value_error``), hinf_norm's is certified (the system of
  ``tests/test_norms.py::test_zeta_1e8_where_ab13dd_fails``).

Timing: the methods of one system are called in interleaved rounds (one call of each per
round, after a warm-up), so that load on a shared machine hits all of them alike; reported
are the median per call, the interquartile range and the ratio of medians to the baseline
(AB13DD via ``control.linfnorm``; slycot's ``ab13dd`` called directly is listed too).
"AB13DD start" is ``hinf_norm_certificate(sys, ab13dd_start=True)``: AB13DD's peak
frequency (slycot, compiled wrapper) as the start of the certifying level tests instead of
hinf_norm's own initial search; "path" says whether one level test certified it
(``ab13dd``), more were needed (``ab13dd+tests``) or the search ran after all (``search``),
and "rel. diff" is its value relative to hinf_norm's.
The Riccati rows compare ``synthesize(plant)`` (assumption checks, scaling, gamma
bisection, SB10AD job=4 controller, certificate) and ``riccati_gamma_opt`` alone with
``slycot.sb10ad(job=1)`` on the same scaled plant (``scale_plant`` defaults, bisection from
1e6), as in ``hinf_casadi.paper.benchmark``.

Writes ``bench_norm[_quick].json`` and ``.md`` to ``--out`` (default ``./bench_out``);
``--update-results`` also writes them to ``benchmarks/results``. Not a pytest file.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from fractions import Fraction
from pathlib import Path

import control as ct
import numpy as np
import slycot
from scipy.linalg import block_diag

import hinf_casadi as hc
from hinf_casadi.paper.benchmark import controller_from_json
from hinf_casadi.paper.reference import reference_plant
from hinf_casadi.scaling import scale_plant
from hinf_casadi.synthesis.riccati import riccati_gamma_opt

RESULTS = Path(__file__).resolve().parent / "results"
COMMITTED = RESULTS / "full_vs_reduced_paper_controller2.json"
GOAL_NORM, GOAL_RICCATI = 1.5, 1.0


# --------------------------------------------------------------------------- systems


def paper_loops():
    """The paper's closed loops: committed designs of orders 1, 2, 4 and synthesize(plant)."""
    plant = reference_plant("paper_controller2")
    doc = json.loads(COMMITTED.read_text(encoding="utf-8"))
    out = {}
    for row in doc["rows"]:
        if row["order"] in (1, 2, 4):
            entry = row["fixed_order"]["entries"][0]
            out[f"paper-k{row['order']}"] = plant.closed_loop(controller_from_json(entry))
    out["paper-full"] = plant.closed_loop(hc.synthesize(plant).controller)
    return plant, out


def paper_sb10ad_loop(plant):
    scaled, scaling = scale_plant(plant, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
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


def modal_system(rng, freqs, zetas, m, p, d_scale=0.0, mix=0.0):
    """Stable modal realization, optionally mixed by a similarity (as in tests/test_norms.py)."""
    A = block_diag(*[np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
                     for w, z in zip(freqs, zetas, strict=True)])
    n = A.shape[0]
    B = rng.standard_normal((n, m))
    B[1::2] *= np.asarray(freqs)[:, None] ** 2
    C = rng.standard_normal((p, n))
    D = d_scale * rng.standard_normal((p, m))
    if mix:
        T = np.diag(10.0 ** rng.uniform(-mix, mix, n)) @ (np.eye(n) + 0.3 * rng.standard_normal(
            (n, n)))
        Ti = np.linalg.inv(T)
        A, B, C = Ti @ A @ T, Ti @ B, C @ T
    return ct.ss(A, B, C, D)


def exact_sigma(sys, w):
    """sigma_max(G(j w)) with G(j w) solved in exact rational arithmetic (then rounded)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    fw = Fraction(float(w))
    # real 2n system [[-A, -w I], [w I, -A]] [xr; xi] = [B; 0]
    M = [[Fraction(0)] * (2 * n) for _ in range(2 * n)]
    for i in range(n):
        for j in range(n):
            a = Fraction(float(A[i, j]))
            M[i][j] = -a
            M[n + i][n + j] = -a
        M[i][n + i] = -fw
        M[n + i][i] = fw
    cols = []
    for c in range(B.shape[1]):
        rhs = [Fraction(float(B[i, c])) for i in range(n)] + [Fraction(0)] * n
        x = _solve_exact([row[:] for row in M], rhs)
        cols.append(np.array([float(v) for v in x[:n]]) + 1j * np.array([float(v) for v in x[n:]]))
    G = C @ np.array(cols).T + D
    return float(np.linalg.svd(G, compute_uv=False)[0])


def _solve_exact(M, b):
    N = len(b)
    for k in range(N):
        piv = next(i for i in range(k, N) if M[i][k] != 0)
        M[k], M[piv], b[k], b[piv] = M[piv], M[k], b[piv], b[k]
        inv = 1 / M[k][k]
        for i in range(k + 1, N):
            if M[i][k]:
                f = M[i][k] * inv
                Mi, Mk = M[i], M[k]
                for j in range(k, N):
                    Mi[j] -= f * Mk[j]
                b[i] -= f * b[k]
    x = [Fraction(0)] * N
    for k in range(N - 1, -1, -1):
        x[k] = (b[k] - sum(M[k][j] * x[j] for j in range(k + 1, N))) / M[k][k]
    return x


def systems(quick):
    plant, out = paper_loops()
    out["paper-sb10ad"] = paper_sb10ad_loop(plant)
    if not quick:
        rng = np.random.default_rng(20261212)
        for n in (6, 12, 24):
            out[f"random-n{n}"] = random_stable(rng, n, 2, 3)
        out["light-n8"] = modal_system(rng, [1.0, 3.7, 12.0, 60.0], [1e-4, 3e-3, 1e-5, 2e-2],
                                       m=2, p=3, d_scale=0.5)
    out["zeta1e-8"] = modal_system(np.random.default_rng(1), [1.0, 3.7, 12.0, 60.0],
                                   [1e-4, 1e-8, 1e-5, 2e-2], m=2, p=3, d_scale=0.5, mix=1.0)
    return plant, out


# --------------------------------------------------------------------------- timing


def interleaved(funs, repeats, warmup=3):
    """Time each of ``funs`` (name -> callable) in interleaved rounds; per-call samples [s]."""
    for f in funs.values():
        for _ in range(warmup):
            f()
    samples = {k: [] for k in funs}
    for _ in range(repeats):
        for k, f in funs.items():
            t0 = time.perf_counter()
            f()
            samples[k].append(time.perf_counter() - t0)
    return samples


def summary(s):
    q = statistics.quantiles(s, n=4) if len(s) > 1 else [s[0], s[0], s[0]]
    return {"median_ms": 1e3 * statistics.median(s), "iqr_ms": 1e3 * (q[2] - q[0]),
            "q1_ms": 1e3 * q[0], "q3_ms": 1e3 * q[2], "min_ms": 1e3 * min(s), "n": len(s)}


def ab13dd_direct(sys):
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    E = np.eye(n)
    return lambda: slycot.ab13dd("C", "I", "N", "D", n, m, p, A, E, B, C, D)


def bench_norms(syss, repeats):
    rows = []
    for name, G in syss.items():
        funs = {"ab13dd": lambda s=G: ct.linfnorm(s), "ab13dd_slycot": ab13dd_direct(G),
                "hinf_norm": lambda s=G: hc.hinf_norm(s),
                "ab13dd_start": lambda s=G: hc.norms.hinf_norm_certificate(s, ab13dd_start=True)}
        samples = interleaved(funs, repeats)
        cert = hc.norms.hinf_norm_certificate(G)
        cert_ab = hc.norms.hinf_norm_certificate(G, ab13dd_start=True)
        ab_val, ab_w = ct.linfnorm(G)
        row = {"system": name, "nstates": G.nstates, "ninputs": G.ninputs,
               "noutputs": G.noutputs, "value": cert.value, "omega_peak": cert.omega_peak,
               "upper": cert.upper, "certified": cert.certified,
               "iterations": cert.iterations, "evaluations": cert.evaluations,
               "path": cert.path, "ab13dd_start": {
                   "value": cert_ab.value, "omega_peak": cert_ab.omega_peak,
                   "upper": cert_ab.upper, "certified": cert_ab.certified,
                   "path": cert_ab.path, "iterations": cert_ab.iterations,
                   "evaluations": cert_ab.evaluations,
                   "rel_diff_hinf_norm": (cert_ab.value - cert.value) / cert.value},
               "ab13dd_value": float(ab_val), "ab13dd_omega": float(ab_w),
               "rel_diff_ab13dd": (float(ab_val) - cert.value) / cert.value,
               "times": {k: summary(v) for k, v in samples.items()}}
        base = row["times"]["ab13dd"]["median_ms"]
        for v in row["times"].values():
            v["ratio_ab13dd"] = v["median_ms"] / base
        if name == "zeta1e-8" or name == "paper-full":
            ex_ours = exact_sigma(G, cert.omega_peak)
            ex_ab = exact_sigma(G, float(ab_w))
            row["exact_at_peak"] = ex_ours
            row["hinf_norm_value_error"] = (cert.value - ex_ours) / ex_ours
            ex_start = exact_sigma(G, cert_ab.omega_peak)
            row["ab13dd_start"]["value_error"] = (cert_ab.value - ex_start) / ex_start
            row["ab13dd_value_error"] = (float(ab_val) - ex_ab) / ex_ab
        rows.append(row)
        t = row["times"]
        print(f"{name:13s} n={G.nstates:2d}  ab13dd {t['ab13dd']['median_ms']:.3f} ms  "
              f"hinf_norm {t['hinf_norm']['median_ms']:.3f} ms  "
              f"ratio {t['hinf_norm']['ratio_ab13dd']:.2f}  "
              f"AB13DD start {t['ab13dd_start']['median_ms']:.3f} ms "
              f"({t['ab13dd_start']['ratio_ab13dd']:.2f}, {cert_ab.path})  "
              f"rel diff {row['rel_diff_ab13dd']:.1e}", flush=True)
    return rows


def bench_riccati(plant, repeats):
    gs, _ = scale_plant(plant)
    s = gs.system
    A, B, C, D = (np.asarray(M, dtype=float) for M in (s.A, s.B, s.C, s.D))
    blocks = gs.blocks()

    def sb10ad():
        return slycot.sb10ad(A.shape[0], B.shape[1], C.shape[0], gs.ncon, gs.nmeas, 1e6,
                             A, B, C, D, job=1)

    funs = {"sb10ad_job1": sb10ad, "synthesize": lambda: hc.synthesize(plant),
            "riccati_gamma_opt": lambda: riccati_gamma_opt(blocks)}
    samples = interleaved(funs, repeats, warmup=2)
    d = hc.synthesize(plant)
    lo, hi, it, _ = riccati_gamma_opt(blocks)
    times = {k: summary(v) for k, v in samples.items()}
    for v in times.values():
        v["ratio_sb10ad"] = v["median_ms"] / times["sb10ad_job1"]["median_ms"]
    res = {"times": times, "design_gamma": d.gamma, "design_gamma_claimed": d.gamma_claimed,
           "bisection": [lo, hi, it], "sb10ad_gamma": float(sb10ad()[0])}
    for k, v in times.items():
        print(f"riccati {k:18s} {v['median_ms']:.3f} ms (IQR {v['iqr_ms']:.3f})  "
              f"ratio SB10AD {v['ratio_sb10ad']:.2f}", flush=True)
    return res


# --------------------------------------------------------------------------- report


def markdown(doc):
    L = [f"## hinf_norm vs AB13DD, Riccati path vs SB10AD{' (quick)' if doc['quick'] else ''}",
         "", f"{doc['created']} | {doc['machine']} | {doc['cpu_count']} CPUs | repeats "
         f"{doc['repeats']} (Riccati {doc['riccati_repeats']}) | interleaved rounds | load average "
         f"{doc['load_average_1_5_15'][0]:.1f} at the start", "",
         f"Goal: hinf_norm <= {GOAL_NORM} x AB13DD (control.linfnorm) on the paper's loops; "
         f"synthesize(plant) <= {GOAL_RICCATI} x SB10AD job=1.", "",
         "| system | n | AB13DD [ms] median (IQR) | slycot ab13dd [ms] | hinf_norm [ms] median "
         "(IQR) | x AB13DD | goal | gamma | rel. diff AB13DD | level tests | evaluations | "
         "AB13DD start [ms] | x AB13DD | path (tests) | rel. diff |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["norms"]:
        t = r["times"]
        paper = r["system"].startswith("paper")
        ok = ("pass" if t["hinf_norm"]["ratio_ab13dd"] <= GOAL_NORM else "miss") if paper else "-"
        L.append(f"| {r['system']} | {r['nstates']} | {t['ab13dd']['median_ms']:.3f} "
                 f"({t['ab13dd']['iqr_ms']:.3f}) | {t['ab13dd_slycot']['median_ms']:.3f} | "
                 f"{t['hinf_norm']['median_ms']:.3f} ({t['hinf_norm']['iqr_ms']:.3f}) | "
                 f"{t['hinf_norm']['ratio_ab13dd']:.2f} | {ok} | {r['value']:.10g} | "
                 f"{r['rel_diff_ab13dd']:.1e} | {r['iterations']} | {r['evaluations']} | "
                 f"{t['ab13dd_start']['median_ms']:.3f} | "
                 f"{t['ab13dd_start']['ratio_ab13dd']:.2f} | "
                 f"{r['ab13dd_start']['path']} ({r['ab13dd_start']['iterations']}) | "
                 f"{r['ab13dd_start']['rel_diff_hinf_norm']:.1e} |")
    for r in doc["norms"]:
        if "ab13dd_value_error" in r:
            L.append(f"\n{r['system']}: sigma_max in exact rational arithmetic at the reported "
                     f"peaks: hinf_norm's value off by {r['hinf_norm_value_error']:.1e} "
                     f"({r['ab13dd_start']['value_error']:.1e} with AB13DD's start), "
                     f"AB13DD's by {r['ab13dd_value_error']:.1e} (relative).")
    ric = doc["riccati"]
    L += ["", "| Riccati path | median [ms] (IQR) | x SB10AD job=1 | goal |", "|---|---|---|---|"]
    for k, v in ric["times"].items():
        goal = ("pass" if v["ratio_sb10ad"] <= GOAL_RICCATI else "miss") if k == "synthesize" \
            else "-"
        L.append(f"| {k} | {v['median_ms']:.3f} ({v['iqr_ms']:.3f}) | "
                 f"{v['ratio_sb10ad']:.2f} | {goal} |")
    L.append(f"\nsynthesize(plant): certified gamma {ric['design_gamma']:.8g} (claimed "
             f"{ric['design_gamma_claimed']:.8g}); bisection bracket "
             f"[{ric['bisection'][0]:.8g}, {ric['bisection'][1]:.8g}] in {ric['bisection'][2]} "
             f"tests (scaled plant); SB10AD job=1 gamma {ric['sb10ad_gamma']:.8g}.")
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200, help="rounds per system (default 200)")
    ap.add_argument("--riccati-repeats", type=int, default=30)
    ap.add_argument("--quick", action="store_true", help="paper loops only, few repeats")
    ap.add_argument("--out", default="bench_out", help="output folder (default ./bench_out)")
    ap.add_argument("--update-results", action="store_true",
                    help="also write the files to benchmarks/results (the committed run)")
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats, args.riccati_repeats = min(args.repeats, 20), min(args.riccati_repeats, 5)
    if args.repeats < 1 or args.riccati_repeats < 1:
        print("bench_norm: error: --repeats and --riccati-repeats must be >= 1", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    plant, syss = systems(args.quick)
    doc = {"schema": "hinf_casadi.bench.norm/1",
           "created": time.strftime("%Y-%m-%dT%H:%M:%S+00:00", time.gmtime()),
           "command": ["python", "benchmarks/bench_norm.py", *(argv or sys.argv[1:])],
           "machine": platform.platform(), "cpu_count": os.cpu_count(),
           "python": platform.python_version(), "numpy": np.__version__,
           "slycot": getattr(slycot, "__version__", "?"), "control": ct.__version__,
           "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
           "load_average_1_5_15": list(os.getloadavg()),
           "quick": args.quick, "repeats": args.repeats,
           "riccati_repeats": args.riccati_repeats}
    doc["norms"] = bench_norms(syss, args.repeats)
    doc["riccati"] = bench_riccati(plant, args.riccati_repeats)
    doc["total_wall_time_s"] = time.perf_counter() - t0
    stem = "bench_norm_quick" if args.quick else "bench_norm"
    targets = [Path(args.out)] + ([RESULTS] if args.update_results else [])
    md = markdown(doc)
    for folder in targets:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{stem}.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n",
                                             encoding="utf-8")
        (folder / f"{stem}.md").write_text(md, encoding="utf-8")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
