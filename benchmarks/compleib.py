"""Benchmark: fixed-order synthesis on COMPleib (orders 0, 1, 2; full order by LMI).

Run: ``python benchmarks/compleib.py [--quick] [--orders 0 1 2] [--problems AC15 HE4 ...]
[--timeout S] [--jobs N] [--seed 0]``

For every problem of ``tests/data/compleib/problems.json`` (73 problems of
COMPleib 1.1, see its README) it runs, each problem in a fresh process (the
time of a new user's first call: setup, CasADi build, search):

* order 0, then order k = 1, 2 started from the order k-1 design padded with
  a negligible-gain state (``init=``; the engine returns a controller never
  worse than its ``init``, so order k is never worse than order k-1 *by
  construction*; the benchmark checks it);
* the full-order LMI design (``method="lmi"``, problems with nx <= 20): its
  solver level is a near-lower bound (not proven: an SDP solver's optimum),
  its certified gamma an upper bound of the full-order optimum.

Every gamma is re-certified here by :func:`hinf_casadi.hinf_norm` of the closed
loop rebuilt from the controller, with a stability check. The best published
static values are cited with their source; "none found" where the stored
literature gave none (values are never invented).

Output: ``compleib[_quick].json`` and ``.md`` in ``--out`` (default ``./bench_out``;
``--update-results`` writes the committed ``benchmarks/results/``). Seeded
(``--seed``); the times depend on the machine and its load (the load average is
recorded). BLAS threads are limited to one (set before numpy is imported): on
this 2-core machine, shared with other jobs, threaded BLAS made the Riccati
solves of the setup 10-20x slower.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _out import add_out_arguments, out_dir  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

#: the --quick subset: the four problems with a published value, unstable, undamped,
#: MIMO, singular ones, and one that is not stabilizable (rejected before any solver)
QUICK = ("AC4", "AC15", "HE1", "HE4", "REA1", "DIS2", "NN2", "NN4", "HF2D11", "DLR2", "REA4")

_GUO = ("X. Guo, D. Keivan, G. Dullerud, P. Seiler, B. Hu, \"Complexity of derivative-free "
        "policy optimization for structured H-infinity control\", NeurIPS 2023, Table 1 "
        "(static output feedback; baseline values as recorded in the authors' public code, "
        "repository xi1ngang/Hinf-structured-output-Feedback, figure3_table1_code.m)")
#: best published static (order 0) gamma: problem -> [(value, method, source)]
PUBLISHED = {
    "AC15": [(15.2, "hinfstruct", _GUO), (15.2919, "HIFOO", _GUO)],
    "HF2D11": [(7.72e4, "hinfstruct", _GUO), (7.7237e4, "HIFOO", _GUO)],
    "DLR2": [(4.01e3, "hinfstruct", _GUO), (4.0066e3, "HIFOO", _GUO)],
    "HE4": [(22.8, "hinfstruct", _GUO), (22.8382, "HIFOO", _GUO)],
}
#: "within 1 %" of the best published value
TOL = 0.01
#: order k counts as worse than order k-1 when its certified gamma exceeds order k-1's by more
#: than this relative amount: the rtol of the hinf_norm certificates (``FixedOrderOptions.rtol``
#: and ``hinf_norm``'s default), i.e. the resolution at which two certified values of one
#: transfer function (order k-1's, and order k's exactly padded copy of it) can differ
CERT_RTOL = 1e-6


def _best_published(name):
    vals = PUBLISHED.get(name)
    if not vals:
        return None
    return min(vals, key=lambda v: v[0])


# --------------------------------------------------------------------------- one problem


def _certify(plant, K):
    import numpy as np

    import hinf_casadi as hc

    cl = plant.closed_loop(K)
    poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float)) if cl.nstates else np.zeros(0)
    stable = bool(poles.size == 0 or poles.real.max() < 0)
    g = hc.hinf_norm(cl)[0] if stable else math.inf
    return float(g), stable


def _engine_stats():
    """What the compiled engine did so far in this process (cumulative; {} for an engine
    without one): libraries loaded from the cache, NLPs on the virtual machine, background
    compiles started, and the seconds of code generation."""
    try:
        from hinf_casadi.synthesis.fixed_order import compiled
    except ImportError:
        return {}
    return {k: compiled.compile_stats[k] for k in ("loaded", "vm", "background", "codegen_s")}


def run_problem(name, orders, seed, lmi_max_nx):
    """All designs of one problem (in this process); a JSON-able dict."""
    import warnings

    import compleib_data as cd

    import hinf_casadi as hc

    plant = cd.plant(name)
    out = {"name": name, "nx": plant.nstates, "nu": plant.ncon, "ny": plant.nmeas,
           "nw": plant.nexo, "nz": plant.nperf, "orders": {}}
    prev = None
    for k in orders:
        row = {"order": k}
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", hc.HinfCasadiWarning)
                kw = {} if prev is None or k == 0 else {"init": prev.controller}
                d = hc.synthesize(plant, order=k, seed=seed, **kw)
            row["time_s"] = time.perf_counter() - t0
            g, stable = _certify(plant, d.controller)
            row.update(gamma=g, gamma_design=d.gamma, stable=stable, iterations=d.iterations,
                       status=d.solver_status, chosen=d.settings.get("chosen"),
                       from_init=bool(kw), warnings=[str(w.message) for w in caught],
                       engine=_engine_stats())
            prev = d if stable else None
        except Exception as exc:  # noqa: BLE001 -- recorded with its type
            row["time_s"] = time.perf_counter() - t0
            row.update(gamma=math.inf, stable=False, error=f"{type(exc).__name__}: {exc}"[:600],
                       error_type=type(exc).__name__)
            best = getattr(exc, "best", None)
            if best is not None:
                # a failed search can still hold a certified stabilizing controller (IPOPT
                # stopped at a limit): recertified here, reported apart, never as a result
                g, stable = _certify(plant, best.controller)
                row.update(failed_best_gamma=g, failed_best_stable=stable)
            prev = None
        out["orders"][str(k)] = row
        print("ROW " + json.dumps(row, default=float), flush=True)
    if plant.nstates <= lmi_max_nx:
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                d = hc.synthesize(plant, method="lmi")
            out["lmi"] = {"gamma": d.gamma, "level": d.gamma_claimed, "stable": d.stable,
                          "time_s": time.perf_counter() - t0}
        except Exception as exc:  # noqa: BLE001
            out["lmi"] = {"error": f"{type(exc).__name__}: {exc}"[:300],
                          "time_s": time.perf_counter() - t0}
    else:
        out["lmi"] = {"skipped": f"nx = {plant.nstates} > {lmi_max_nx}"}
    return out


def _worker(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--worker", required=True)
    ap.add_argument("--orders", type=int, nargs="+")
    ap.add_argument("--seed", type=int)
    ap.add_argument("--lmi-max-nx", type=int)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    res = run_problem(a.worker, a.orders, a.seed, a.lmi_max_nx)
    print("RESULT " + json.dumps(res, default=float))


def _spawn(name, a, engine=None):
    """One problem in a fresh process; ``engine``: a checkout whose hinf_casadi is imported
    instead of this one (``--baseline``)."""
    env = None
    if engine is not None:
        env = {**os.environ, "PYTHONPATH": str(engine)}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", name, "--orders",
           *map(str, a.orders), "--seed", str(a.seed), "--lmi-max-nx", str(a.lmi_max_nx)]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=a.timeout, env=env)
    except subprocess.TimeoutExpired as exc:
        # keep the designs that finished; the one under way is reported as a timeout
        text = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        rows = [json.loads(line[4:]) for line in text.splitlines() if line.startswith("ROW ")]
        res = {"name": name, "orders": {str(row["order"]): row for row in rows},
               "lmi": {"skipped": "timeout"}, "wall_s": time.perf_counter() - t0}
        done = sum(row["time_s"] for row in rows)
        for k in a.orders:
            if str(k) not in res["orders"]:
                res["orders"][str(k)] = {
                    "order": k, "gamma": math.inf, "stable": False, "error_type": "timeout",
                    "time_s": a.timeout - done,
                    "error": f"timeout: the problem's designs took more than {a.timeout:g} s"}
                break
        sys.path.insert(0, str(HERE))
        import compleib_data as cd

        g = cd.plant(name)
        res.update(nx=g.nstates, nu=g.ncon, ny=g.nmeas, nw=g.nexo, nz=g.nperf)
        return res
    for line in r.stdout.splitlines():
        if line.startswith("RESULT "):
            res = json.loads(line[7:])
            res["wall_s"] = time.perf_counter() - t0
            return res
    return {"name": name, "error": f"worker failed: {r.stderr[-400:]}",
            "wall_s": time.perf_counter() - t0}


# --------------------------------------------------------------------------- summary


def _fmt(g):
    if g is None or not math.isfinite(g):
        return "-"
    return f"{g:.5g}"


def summarize(results, orders, reference=None):
    """Counts, medians and checks of the goals (see the module docstring)."""
    s = {"problems": len(results)}
    o0 = [r for r in results if "0" in r.get("orders", {})]
    ok0 = [r for r in o0 if r["orders"]["0"].get("stable")]
    s["order0_attempted"] = len(o0)
    s["order0_stabilized"] = len(ok0)
    # failed searches (SynthesisError) whose best point is nevertheless certified stabilizing
    s["order0_failed_but_certified_stabilizing"] = sorted(
        r["name"] for r in o0 if r["orders"]["0"].get("failed_best_stable"))
    times0 = [r["orders"]["0"]["time_s"] for r in o0]
    s["order0_median_time_s"] = statistics.median(times0) if times0 else math.nan
    s["order0_max_time_s"] = max(times0) if times0 else math.nan
    all_t = [(r["name"], k, row["time_s"]) for r in results
             for k, row in r.get("orders", {}).items()]
    s["designs_over_30s"] = [(n, k, round(t, 1)) for n, k, t in all_t if t > 30]
    s["timeouts"] = [r["name"] for r in results if "timeout" in r.get("error", "")
                     or any(row.get("error_type") == "timeout"
                            for row in r.get("orders", {}).values())]
    pub = []
    for r in o0:
        best = _best_published(r["name"])
        if best is None:
            continue
        g = r["orders"]["0"].get("gamma", math.inf)
        pub.append((r["name"], g / best[0] if math.isfinite(g) else math.inf))
    s["with_published"] = len(pub)
    # best known static gamma: the published value, this run's and the baseline engine's
    # certified order-0 gammas (the smallest); both engines are compared with it
    # a reference run (--reference): its certified order-0 gammas as the baseline (no times)
    ref = reference or {}
    for r in o0:
        if "baseline" not in r and r["name"] in ref:
            r["baseline"] = {"gamma": ref[r["name"]]["gamma"], "stable": ref[r["name"]]["stable"],
                             "time_s": ref[r["name"]]["time_s"], "from_reference": True}
    base = [r for r in o0 if "baseline" in r]
    if base:
        within, within_b, known = 0, 0, {}
        for r in base:
            g = r["orders"]["0"].get("gamma", math.inf)
            gb = r["baseline"].get("gamma", math.inf)
            pubv = _best_published(r["name"])
            best = min([g, gb] + ([pubv[0]] if pubv else []))
            if not math.isfinite(best):
                continue
            known[r["name"]] = best
            within += g <= best * (1 + TOL)
            within_b += gb <= best * (1 + TOL)
        tb = [r["baseline"]["time_s"] for r in base]
        s["baseline"] = {
            "kind": "reference" if any(r["baseline"].get("from_reference") for r in base)
            else "same run",
            "problems": len(base), "with_best_known": len(known),
            "within_1pct_of_best_known": within, "baseline_within_1pct_of_best_known": within_b,
            "baseline_median_time_s": statistics.median(tb), "baseline_max_time_s": max(tb),
            "median_time_s_same_problems": statistics.median(
                r["orders"]["0"]["time_s"] for r in base),
            "baseline_stabilized": sum(1 for r in base if r["baseline"].get("stable")),
            "worse_than_baseline_by_1pct": sorted(
                r["name"] for r in base if r["orders"]["0"].get("gamma", math.inf)
                > r["baseline"].get("gamma", math.inf) * (1 + TOL)),
            "better_than_baseline_by_1pct": sorted(
                r["name"] for r in base if r["baseline"].get("gamma", math.inf)
                > r["orders"]["0"].get("gamma", math.inf) * (1 + TOL))}
    eng = [r["orders"]["0"].get("engine") for r in o0 if r["orders"]["0"].get("engine")]
    if eng:
        s["engine"] = {"problems_on_cached_library": sum(1 for e in eng if e["loaded"] > 0),
                       "problems_with_vm_nlp": sum(1 for e in eng if e["vm"] > 0),
                       "background_compiles_started": sum(e["background"] for e in eng),
                       "codegen_s_total": sum(e["codegen_s"] for e in eng)}
    s["within_1pct_of_published"] = sum(1 for _, x in pub if x <= 1 + TOL)
    s["published_ratios"] = {n: x for n, x in pub}
    worse, unfinished = [], []
    for r in results:
        rows = r.get("orders", {})
        for k in orders[1:]:
            a, b = rows.get(str(k - 1)), rows.get(str(k))
            if a and b and a.get("stable") and math.isfinite(a["gamma"]):
                if b.get("error_type") == "timeout":
                    unfinished.append((r["name"], k))     # no result: not a comparison
                    continue
                gb = b.get("gamma", math.inf)
                if not gb <= a["gamma"] * (1 + CERT_RTOL):
                    worse.append((r["name"], k, gb, a["gamma"]))
    s["order_k_worse_than_k_minus_1"] = worse
    s["order_k_cert_rtol"] = CERT_RTOL
    s["order_k_timed_out_after_k_minus_1"] = unfinished
    fails = {}
    for r in results:
        if "error" in r:
            fails[r["name"]] = r["error"][:200]
            continue
        for k, row in r["orders"].items():
            if "error" in row:
                fails[f"{r['name']} order {k}"] = row["error"][:200]
    s["failures"] = fails
    return s


def _baseline_lines(doc):
    s = doc["summary"]
    out = []
    e = s.get("engine")
    if e:
        out.append(f"* cache ({doc.get('cache', 'default')}): order-0 designs on a cached compiled "
                   f"library: {e['problems_on_cached_library']}, with an NLP on CasADi's virtual "
                   f"machine: {e['problems_with_vm_nlp']}; background compiles started: "
                   f"{e['background_compiles_started']}; code generation "
                   f"{e['codegen_s_total']:.1f} s in all (the compiles run in the background; "
                   "their time is in no design's time but slows those running meanwhile)")
    b = s.get("baseline")
    if b:
        how = ("its times are that run's, on another day and load: not comparable"
               if b.get("kind") == "reference" else
               "order 0 in the same run, each problem run by both, one after the other")
        out.append(
            f"* baseline `{doc.get('baseline')}` ({how}): on {b['problems']} problems median "
            f"{b['baseline_median_time_s']:.2f} s (this engine "
            f"{b['median_time_s_same_problems']:.2f} s), max {b['baseline_max_time_s']:.2f} s; "
            "certified stabilizing "
            f"{b['baseline_stabilized']}")
        out.append(
            f"* within 1 % of the best known static gamma (min of the published value and both "
            f"engines' certified gammas; {b['with_best_known']} problems): this engine "
            f"{b['within_1pct_of_best_known']}, baseline {b['baseline_within_1pct_of_best_known']}"
            f"; this engine worse by > 1 %: {', '.join(b['worse_than_baseline_by_1pct']) or 'none'}"
            f"; better by > 1 %: {', '.join(b['better_than_baseline_by_1pct']) or 'none'}")
    return out


def markdown(doc):
    s, orders = doc["summary"], doc["orders"]
    lines = [f"# COMPleib benchmark{' (--quick)' if doc['quick'] else ''}", "",
             f"Command: `{doc['command']}`  ", f"Date: {doc['date']}; machine: "
             f"{doc['machine']}; load average at start {doc['load_start']}, at end "
             f"{doc['load_end']}; jobs in parallel: {doc['jobs']}; seed {doc['seed']}.", "",
             "Every gamma is certified by `hinf_norm` of the closed loop (stability checked); "
             "order k starts from the order k-1 design (`init=`). LMI: full order "
             "(`method=\"lmi\"`), certified gamma and the SDP level (near-lower bound, not "
             "proven). Times: one fresh process per problem (setup, CasADi build, search).", "",
             "## Summary", "",
             f"* problems: {s['problems']}; order 0 attempted {s['order0_attempted']}, "
             f"certified stabilizing {s['order0_stabilized']}; failed (SynthesisError) but "
             f"holding a certified stabilizing point (`SynthesisError.best`): "
             f"{', '.join(s.get('order0_failed_but_certified_stabilizing', [])) or 'none'}",
             f"* with a published value: {s['with_published']}; within 1 % (or below): "
             f"{s['within_1pct_of_published']}",
             f"* order 0 wall time: median {s['order0_median_time_s']:.2f} s, max "
             f"{s['order0_max_time_s']:.2f} s; designs over 30 s: "
             f"{s['designs_over_30s'] or 'none'}; problem timeouts: {s['timeouts'] or 'none'}",
             f"* order k worse than order k-1 (certified gamma_k > gamma_(k-1) (1 + "
             f"{s.get('order_k_cert_rtol', CERT_RTOL):g}), the certificates' rtol): "
             f"{s['order_k_worse_than_k_minus_1'] or 'none'}; order k not finished (timeout): "
             f"{s.get('order_k_timed_out_after_k_minus_1') or 'none'}",
             *_baseline_lines(doc),
             "", "## Results", "",
             "| problem | nx/nu/ny | " + " | ".join(f"gamma_{k} (s, it)" for k in orders)
             + (" | baseline gamma_0 (s, it)" if doc.get("baseline") else "")
             + " | LMI full order (level) | best published (method) | gamma_0 / published |",
             "|---|---|" + "---|" * (len(orders) + bool(doc.get("baseline"))) + "---|---|---|"]
    for r in doc["results"]:
        if "error" in r and "orders" not in r:
            lines.append(f"| {r['name']} | | {r['error'][:80]} |" + " |" * (len(orders) + 2))
            continue
        cells = []
        for k in orders:
            row = r["orders"].get(str(k))
            if row is None:
                cells.append("not run")
            elif "error" in row:
                held = (f"; best certified {_fmt(row['failed_best_gamma'])}"
                        if row.get("failed_best_stable") else "")
                cells.append(f"{row.get('error_type', 'error')} ({row['time_s']:.1f} s{held})")
            else:
                cells.append(f"{_fmt(row['gamma'])} ({row['time_s']:.2f}, "
                             f"{row.get('iterations', '-')})")
        if doc.get("baseline"):
            b = r.get("baseline", {})
            cells.append("not run" if not b else
                         f"{b.get('error_type', 'error')} ({b['time_s']:.1f} s)" if "error" in b
                         else f"{_fmt(b['gamma'])} ({b['time_s']:.2f}, {b.get('iterations', '-')})")
        lm = r.get("lmi", {})
        lmc = ("skipped" if "skipped" in lm else "failed" if "error" in lm else
               f"{_fmt(lm['gamma'])} ({_fmt(lm['level'])})")
        best = _best_published(r["name"])
        pub = "none found" if best is None else f"{best[0]:g} ({best[1]})"
        g0 = r["orders"].get("0", {}).get("gamma", math.inf)
        ratio = "-" if best is None or not math.isfinite(g0) else f"{g0 / best[0]:.4f}"
        lines.append(f"| {r['name']} | {r['nx']}/{r['nu']}/{r['ny']} | " + " | ".join(cells)
                     + f" | {lmc} | {pub} | {ratio} |")
    lines += ["", "## Failures", ""]
    lines += [f"* {k}: {v}" for k, v in s["failures"].items()] or ["none"]
    lines += ["", "## Sources of the published values", ""]
    srcs = sorted({src for vals in PUBLISHED.values() for _, _, src in vals})
    lines += [f"* {src}" for src in srcs]
    lines += ["* every other problem: none found in the stored literature searched "
              "(COMPleib papers of Leibfritz, HIFOO and hinfstruct benchmarks); no value is "
              "invented"]
    return "\n".join(lines) + "\n"


def _with_baseline(res, name, a):
    """Add the baseline engine's order-0 design of ``name`` (``--baseline``) to ``res``."""
    if not a.baseline or "orders" not in res:
        return res
    b = argparse.Namespace(**{**vars(a), "orders": [0], "lmi_max_nx": 0})
    other = _spawn(name, b, engine=a.baseline)
    res["baseline"] = other.get("orders", {}).get("0", {"error": other.get("error", "failed"),
                                                          "time_s": other.get("wall_s", 0.0)})
    return res


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if "--worker" in argv:
        return _worker(argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"the subset {', '.join(QUICK)}")
    ap.add_argument("--orders", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--problems", nargs="+")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=180.0,
                    help="per problem (all its orders and the LMI), s")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--lmi-max-nx", type=int, default=20)
    ap.add_argument("--baseline", default=None, metavar="DIR",
                    help="a checkout of another engine (e.g. the frozen old one): its order-0 "
                         "design of each problem runs right after this engine's, same settings")
    ap.add_argument("--reference", default=None, metavar="JSON",
                    help="an earlier results file of the same data: its certified order-0 "
                         "gammas join the best known values and are compared (its times are "
                         "another run's)")
    ap.add_argument("--stem", default=None, help="output file stem (default compleib[_quick])")
    add_out_arguments(ap)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    import compleib_data as cd

    names = a.problems or (list(QUICK) if a.quick else cd.names())
    load0 = " ".join(f"{x:.2f}" for x in os.getloadavg())
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max(1, a.jobs)) as ex:
        results = []
        for r in ex.map(lambda n: _with_baseline(_spawn(n, a), n, a), names):
            results.append(r)
            o0 = r.get("orders", {}).get("0", {})
            print(f"{r['name']:8s} " + ("; ".join(
                f"k={k}: {_fmt(row.get('gamma'))} {row['time_s']:.2f}s"
                for k, row in r.get("orders", {}).items()) or r.get("error", "")[:100])
                + ("" if o0.get("stable", True) else f"  [{o0.get('error', '')[:90]}]"),
                flush=True)
    doc = {"command": "python benchmarks/compleib.py " + " ".join(argv), "quick": a.quick,
           "orders": a.orders, "seed": a.seed, "jobs": a.jobs,
           "date": time.strftime("%Y-%m-%d %H:%M:%S"),
           "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
                      f"{platform.python_version()}",
           "load_start": load0, "load_end": " ".join(f"{x:.2f}" for x in os.getloadavg()),
           "total_wall_s": time.perf_counter() - t0, "data_sha256": cd.SHA256,
           "baseline": a.baseline, "cache": os.environ.get("HINF_CASADI_CACHE", "default"),
           "published": {k: [list(v) for v in vals] for k, vals in PUBLISHED.items()},
           "results": results}
    reference = None
    if a.reference:
        rd = json.loads(Path(a.reference).read_text())
        if rd.get("data_sha256") != cd.SHA256:
            raise SystemExit(f"--reference {a.reference}: other COMPleib data")
        reference = {}
        for r in rd["results"]:
            row = r.get("orders", {}).get("0")
            if row is not None:
                g = row.get("gamma")
                g = math.inf if g in (None, "inf") else float(g)
                reference[r["name"]] = {"gamma": g, "stable": bool(row.get("stable")),
                                        "time_s": float(row.get("time_s", math.nan))}
        doc["baseline"] = f"reference run {a.reference} ({rd.get('date')}, " \
                          f"{rd.get('command')})"
        doc["reference"] = reference
    doc["summary"] = summarize(results, a.orders, reference)
    stem = a.stem or ("compleib_quick" if a.quick else "compleib")
    results_dir = out_dir(a)

    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    (results_dir / f"{stem}.json").write_text(json.dumps(clean(doc), indent=1) + "\n")
    (results_dir / f"{stem}.md").write_text(markdown(doc))
    print(json.dumps(clean(doc["summary"]), indent=1))
    print(f"total {doc['total_wall_s']:.1f} s; wrote {results_dir / stem}.json/.md")


if __name__ == "__main__":
    main()
