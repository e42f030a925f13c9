"""Benchmark of issue 22 (the compiled engine): COMPleib orders 0-2 and requirement designs,
each against the engine as it stood before (a frozen copy) and control.hinfsyn, in one run.

Run::

    python benchmarks/bench_engine.py [--out bench_out] [--update-results]
        [--parts compleib requirements] [--engines new old] [--orders 0 1 2]
        [--problems AC2 HE1 ...] [--timeout 120] [--old-root /work/wt/frozen]
        [--req-orders 1 2 4] [--hinfsyn-repeats 2]

Each engine runs in its own subprocess (``PYTHONPATH`` = this tree for ``new``,
``--old-root`` for ``old``), one engine at a time, BLAS threads limited to one.
Results go to ``--out`` (``bench_engine.json`` and ``.md``; default ``./bench_out``),
to ``benchmarks/results`` only with ``--update-results``.

* **compleib**: every problem of ``tests/data/compleib/problems.json`` at each order
  of ``--orders``, in the order 0, 1, 2, on one plant object per problem and one
  process per engine (a problem that exceeds ``--timeout`` is killed and the worker
  restarted at the next problem). Time of order k: the call ``synthesize(plant,
  order=k)``, setup included (the per-plant setup is shared by the orders, as in a
  user's sweep). Every gamma is re-certified by ``hinf_norm`` of the closed loop
  rebuilt from the controller. "Best known" static gamma: the smallest of the
  published values (``benchmarks/compleib.py``), the committed earlier run
  (``results/compleib_order0.json``) and both engines' order-0 results of this run.
  The compiled-library cache state (libraries loaded, solvers built on CasADi's
  virtual machine, background compiles started) is recorded per problem.
* **requirements**: on the paper's Controller 2 plant, ``Hinf`` (gamma / gamma*),
  ``AddedDamping((100, 1000))`` subject to ``Passivity()`` (passive) and to
  ``RobustStability()`` (robust), at each order of ``--req-orders``; each design
  on a fresh plant object (nothing cached per plant: a chained design computes its
  lower orders). The new engine runs every design once untimed first (warm-up: it
  compiles the structures into the disk cache, then waits for the compiles), so the
  timed pass is the steady state of a machine whose cache holds the structures; the
  warm-up times are reported too. ``control.hinfsyn`` on the default-scaled plant
  (it fails on the raw one) is timed ``--hinfsyn-repeats`` times in the same
  process, before and after the designs; the median is the baseline of the ratios.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import selectors  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
#: relative excess of order k's certified gamma over order k-1's that counts as "worse"
#: (the hinf_norm certificates' rtol)
CERT_RTOL = 1e-6
#: "within 1 %" of the best known static gamma
TOL = 0.01
BAND = (100.0, 1000.0)


# --------------------------------------------------------------------------- workers


def _certify(plant, K):
    import numpy as np

    import hinf_casadi as hc

    cl = plant.closed_loop(K)
    poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float)) if cl.nstates else np.zeros(0)
    stable = bool(poles.size == 0 or poles.real.max() < 0)
    return (float(hc.hinf_norm(cl)[0]) if stable else math.inf), stable


def _cache_stats():
    try:
        from hinf_casadi.synthesis.fixed_order import compiled
    except ImportError:
        return {}
    return {k: compiled.compile_stats[k] for k in ("loaded", "vm", "background", "compiled")}


def _emit(row):
    print("ROW " + json.dumps(row, default=float), flush=True)


def worker_compleib(problems, orders, seed, stop_at=None):
    import warnings

    sys.path.insert(0, str(HERE))
    import compleib_data as cd

    import hinf_casadi as hc

    for name in problems:
        if stop_at is not None and time.time() > stop_at:
            return      # the run's deadline: no new problem is started
        plant = cd.plant(name)
        for k in orders:
            row = {"problem": name, "order": k, "nx": plant.nstates}
            before = _cache_stats()
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    d = hc.synthesize(plant, order=k, seed=seed)
                row["time_s"] = time.perf_counter() - t0
                g, stable = _certify(plant, d.controller)
                row.update(gamma=g, stable=stable, iterations=d.iterations,
                           status=d.solver_status, chosen=str(d.settings.get("chosen"))[:120],
                           nstates=d.controller.nstates)
            except Exception as exc:  # noqa: BLE001 -- recorded with its type
                row["time_s"] = time.perf_counter() - t0
                row.update(gamma=math.inf, stable=False, error=f"{type(exc).__name__}: {exc}"[:300])
            after = _cache_stats()
            row["cache"] = {key: after[key] - before.get(key, 0) for key in after}
            _emit(row)


def _paper_plant():
    import hinf_casadi as hc

    act = hc.ProofMassActuator.paper()
    return hc.generalized_plant(act, hc.VirtualStructure.paper(),
                                hc.ActuatorUncertainty.fraction(act, 0.5, 0.5))


def _gamma_opt():
    import hinf_casadi as hc

    reg = getattr(getattr(hc, "paper", None), "REFERENCE_PLANTS", None) or hc.REFERENCE_PLANTS
    return float(reg["paper_controller2"].gamma_opt)


def _time_hinfsyn():
    import warnings

    import control as ct

    from hinf_casadi.scaling import scale_plant

    gs = scale_plant(_paper_plant())[0]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ct.hinfsyn(gs.system, gs.nmeas, gs.ncon)
    return time.perf_counter() - t0


def _designs(orders):
    import hinf_casadi as hc

    out = []
    for k in orders:
        out.append(("hinf", k, None, ()))
    for k in orders:
        out.append(("passive", k, hc.AddedDamping(BAND), (hc.Passivity(),)))
    for k in orders:
        out.append(("robust", k, hc.AddedDamping(BAND), (hc.RobustStability(),)))
    return out


def _one_design(kind, k, objective, constraints):
    import warnings

    import numpy as np

    import hinf_casadi as hc

    plant = _paper_plant()      # fresh object: no per-plant cache
    before = _cache_stats()
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kw = {} if objective is None else {"objective": objective,
                                               "constraints": list(constraints)}
            d = hc.synthesize(plant, order=k, seed=0, **kw)
        t = time.perf_counter() - t0
        row = {"kind": kind, "order": k, "time_s": t, "gamma": d.gamma,
               "iterations": d.iterations, "status": d.solver_status,
               "chosen": str(d.settings.get("chosen"))[:120],
               "K": [np.asarray(M, dtype=float).tolist() for M in
                     (d.controller.A, d.controller.B, d.controller.C, d.controller.D)]}
        if objective is None:
            row["gamma_ratio"] = d.gamma / _gamma_opt()
        else:
            row["value"] = float(d.requirements[0].value)
            row["met"] = [bool(r.met) for r in d.requirements]
            row["requirements"] = [r.summary() for r in d.requirements]
    except Exception as exc:  # noqa: BLE001 -- recorded with its type
        row = {"kind": kind, "order": k, "time_s": time.perf_counter() - t0,
               "error": f"{type(exc).__name__}: {exc}"[:300]}
    after = _cache_stats()
    row["cache"] = {key: after[key] - before.get(key, 0) for key in after}
    return row


def worker_recheck(path):
    """Re-check every design's controller of ``path`` (rows with "K") with this tree's
    requirement checks (the D_K >= 0 rule of passivity included): one engine's rules for both."""
    import control as ct
    import numpy as np

    from hinf_casadi.synthesis.requirements import check_requirements

    rows = json.loads(Path(path).read_text())
    spec = {d[0]: d for d in _designs(sorted({r["order"] for r in rows}))}
    for r in rows:
        if "K" not in r or r["kind"] == "hinf":
            continue
        _kind, _k, obj, cons = spec[r["kind"]]
        K = ct.ss(*(np.asarray(M, dtype=float).reshape(np.shape(M)) for M in r["K"]))
        res = check_requirements(K, _paper_plant(), obj, list(cons))
        _emit({"design_engine": r["engine"], "kind": r["kind"], "order": r["order"],
               "recheck_value": float(res[0].value), "recheck_met": [bool(x.met) for x in res],
               "D_K": float(np.asarray(K.D).ravel()[0]),
               "recheck": [x.summary() for x in res]})


def worker_requirements(orders, hinfsyn_repeats, warmup):
    designs = _designs(orders)
    if warmup:
        from hinf_casadi.synthesis.fixed_order import compiled

        for kind, k, obj, cons in designs:
            row = _one_design(kind, k, obj, cons)
            row["pass"] = "warm-up"
            _emit(row)
            compiled.wait_for_compiles()
    t_h = []
    for _ in range(hinfsyn_repeats):
        t_h.append(_time_hinfsyn())
    for kind, k, obj, cons in designs:
        row = _one_design(kind, k, obj, cons)
        row["pass"] = "timed"
        _emit(row)
    for _ in range(hinfsyn_repeats):
        t_h.append(_time_hinfsyn())
    _emit({"hinfsyn_s": t_h})


# --------------------------------------------------------------------------- parent


#: every COMPleib row, appended as it arrives (``--rows`` rebuilds a report from such files)
ROWS_FILE: list = []


def _run_worker(engine_root, args, timeout, label):
    """Run a worker subprocess; its ROW dicts. ``timeout`` bounds the time between rows."""
    env = dict(os.environ, PYTHONPATH=str(engine_root), MPLBACKEND="Agg",
               OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env=env, cwd=str(HERE))
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    rows, timed_out = [], False
    while True:
        ready = sel.select(timeout)
        if not ready:
            proc.kill()
            timed_out = True
            break
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith("ROW "):
            row = json.loads(line[4:])
            row["engine"] = label
            rows.append(row)
            if ROWS_FILE:
                with open(ROWS_FILE[0], "a") as fh:
                    fh.write(json.dumps(row, default=float) + "\n")
            print(f"[{label}] {json.dumps(row, default=float)[:220]}", flush=True)
    proc.wait()
    return rows, timed_out


STOP_AT: list = [None]


def run_compleib(engine_root, label, problems, orders, seed, timeout):
    rows, left = [], list(problems)
    while left:
        extra = [] if STOP_AT[0] is None else ["--stop-at", str(STOP_AT[0])]
        got, timed_out = _run_worker(engine_root, ["compleib", "--seed", str(seed),
                                                   "--orders", *map(str, orders),
                                                   "--problems", *left, *extra],
                                     timeout, label)
        rows += got
        done = {r["problem"] for r in got}
        # the problem being worked on when the worker ended or was killed
        pending = [p for p in left if p not in done or
                   sum(1 for r in got if r["problem"] == p) < len(orders)]
        if not pending or not timed_out and STOP_AT[0] is not None and \
                time.time() > STOP_AT[0]:
            break
        cur = pending[0]
        have = {r["order"] for r in got if r["problem"] == cur}
        for k in orders:
            if k not in have:
                rows.append({"problem": cur, "order": k, "engine": label, "gamma": math.inf,
                             "stable": False, "time_s": timeout if timed_out else math.nan,
                             "error": "timeout" if timed_out else "worker ended"})
        left = pending[1:]
    return rows


def _best_known(rows, names):
    sys.path.insert(0, str(HERE))
    from compleib import PUBLISHED

    best = {}
    committed = RESULTS / "compleib_order0.json"
    if committed.exists():
        for r in json.loads(committed.read_text()).get("results", []):
            r0 = r.get("orders", {}).get("0", {})
            if r0.get("stable") and math.isfinite(r0.get("gamma", math.inf)):
                best[r["name"]] = min(best.get(r["name"], math.inf), r0["gamma"])
    for name, vals in PUBLISHED.items():
        best[name] = min(best.get(name, math.inf), min(v[0] for v in vals))
    for r in rows:
        if r["order"] == 0 and r.get("stable") and math.isfinite(r["gamma"]):
            best[r["problem"]] = min(best.get(r["problem"], math.inf), r["gamma"])
    return {n: best.get(n, math.inf) for n in names}


def summarize_compleib(rows, names, orders):
    best = _best_known(rows, names)
    out = {}
    for label in sorted({r["engine"] for r in rows}):
        mine = {(r["problem"], r["order"]): r for r in rows if r["engine"] == label}
        s = {}
        for k in orders:
            ts = [mine[(n, k)]["time_s"] for n in names if (n, k) in mine
                  and math.isfinite(mine[(n, k)].get("time_s", math.nan))]
            s[f"order{k}"] = {"n": len(ts), "median_s": statistics.median(ts) if ts else None,
                              "max_s": max(ts) if ts else None,
                              "over_10s": sum(1 for t in ts if t > 10.0),
                              "stable": sum(1 for n in names if mine.get((n, k), {}).get(
                                  "stable"))}
        if 0 in orders:
            has = [n for n in names if math.isfinite(best[n])]
            within = [n for n in has if mine.get((n, 0), {}).get("stable") and
                      mine[(n, 0)]["gamma"] <= best[n] * (1 + TOL)]
            s["order0"]["with_best_known"] = len(has)
            s["order0"]["within_1pct"] = len(within)
            s["order0"]["missed_1pct"] = sorted(set(has) - set(within))
        for k in orders:
            if k == 0 or k - 1 not in orders:
                continue
            worse = []
            for n in names:
                lo, hi = mine.get((n, k - 1)), mine.get((n, k))
                if lo is None or hi is None or not lo.get("stable"):
                    continue
                if not hi.get("stable") or hi["gamma"] > lo["gamma"] * (1 + CERT_RTOL):
                    worse.append({"problem": n, "gamma_lower": lo["gamma"],
                                  "gamma": hi["gamma"], "error": hi.get("error", "")[:120]})
            s[f"order{k}"]["worse_than_order_below"] = worse
        out[label] = s
    return out, best


def summarize_requirements(rows):
    out = {}
    for label in sorted({r["engine"] for r in rows}):
        mine = [r for r in rows if r["engine"] == label]
        th = [t for r in mine if "hinfsyn_s" in r for t in r["hinfsyn_s"]]
        base = statistics.median(th) if th else math.nan
        items = []
        for r in mine:
            if r.get("pass") != "timed":
                continue
            items.append(dict(r, ratio_to_hinfsyn=r["time_s"] / base))
        out[label] = {"hinfsyn_s": th, "hinfsyn_median_s": base, "designs": items,
                      "warmup": [r for r in mine if r.get("pass") == "warm-up"]}
    return out


def compare_rechecked(rows, rtol=1e-6):
    """Per (design, k): the new engine's re-checked value against the old one's (both by
    this tree's rules). A design whose every requirement is met beats one that misses any;
    between two that meet them, the larger worst-case damping wins (within ``rtol``)."""
    by = {(r["design_engine"], r["kind"], r["order"]): r for r in rows}
    out = []
    for kind, k in sorted({(r["kind"], r["order"]) for r in rows}):
        new, old = by.get(("new", kind, k)), by.get(("old", kind, k))
        if new is None or old is None:
            continue
        new_ok, old_ok = all(new["recheck_met"]), all(old["recheck_met"])
        if new_ok != old_ok:
            verdict = new_ok
        else:
            verdict = new["recheck_value"] >= old["recheck_value"] * (1 - rtol)
        out.append({"kind": kind, "order": k, "new": new["recheck_value"], "new_met": new_ok,
                    "old": old["recheck_value"], "old_met": old_ok,
                    "new_at_least_as_good": bool(verdict)})
    return out


def _md(report):
    lines = ["# Issue 22 engine benchmark", "", f"Command: `{report['command']}`  ",
             f"Date: {report['date']}; {report['machine']}; load average at start "
             f"{report['load_start']}, at end {report['load_end']}.", ""]
    c = report.get("compleib")
    if c:
        lines += ["## COMPleib", "", f"Problems: {len(c['problems'])}; orders "
                  f"{c['orders']}; timeout {c['timeout_s']} s per problem.", ""]
        for label, s in c["summary"].items():
            lines.append(f"### engine: {label}")
            for k, v in s.items():
                worse = v.get("worse_than_order_below")
                extra = "" if worse is None else f", worse than the order below: {len(worse)}" \
                    + (f" ({', '.join(w['problem'] for w in worse)})" if worse else "")
                w1 = "" if "within_1pct" not in v else \
                    f", within 1 % of best known: {v['within_1pct']}/{v['with_best_known']}"
                med = "-" if v["median_s"] is None else f"{v['median_s']:.2f}"
                mx = "-" if v["max_s"] is None else f"{v['max_s']:.2f}"
                lines.append(f"* {k}: n = {v['n']}, median {med} s, max {mx} s, over 10 s: "
                             f"{v['over_10s']}, stable {v['stable']}{w1}{extra}")
            lines.append("")
        lines += ["| problem | k | " + " | ".join(f"{e} gamma (s)" for e in c["engines"]) +
                  " | best known k=0 |", "|---|---|" + "---|" * len(c["engines"]) + "---|"]
        by = {(r["engine"], r["problem"], r["order"]): r for r in c["rows"]}
        for n in c["problems"]:
            for k in c["orders"]:
                cells = []
                for e in c["engines"]:
                    r = by.get((e, n, k))
                    if r is None:
                        cells.append("-")
                    elif r.get("stable"):
                        cells.append(f"{r['gamma']:.6g} ({r['time_s']:.2f})")
                    else:
                        cells.append(f"{r.get('error', 'unstable')[:40]} ({r['time_s']:.2f})")
                bk = c["best_known"].get(n, math.inf)
                lines.append(f"| {n} | {k} | " + " | ".join(cells) +
                             f" | {bk:.6g} |" if k == 0 else f"| {n} | {k} | " +
                             " | ".join(cells) + " | |")
        lines.append("")
    q = report.get("requirements")
    if q:
        lines += ["## Requirement designs (paper Controller 2 plant)", ""]
        for label, s in q.items():
            lines += [f"### engine: {label}; control.hinfsyn median {s['hinfsyn_median_s']:.2f} s "
                      f"(runs: {', '.join(f'{t:.2f}' for t in s['hinfsyn_s'])})", "",
                      "| design | k | time s | / hinfsyn | gamma/gamma* or value (N s/m) | "
                      "chosen | cache |", "|---|---|---|---|---|---|---|"]
            for r in s["designs"]:
                val = r.get("gamma_ratio", r.get("value", r.get("error", "")))
                val = f"{val:.6f}" if isinstance(val, float) else str(val)[:60]
                lines.append(f"| {r['kind']} | {r['order']} | {r['time_s']:.2f} | "
                             f"{r['ratio_to_hinfsyn']:.3f} | {val} | {r.get('chosen', '')[:50]} "
                             f"| {r.get('cache', {})} |")
            if s["warmup"]:
                lines.append("")
                lines.append("Warm-up (cold cache) times: " + ", ".join(
                    f"{r['kind']} k={r['order']}: {r['time_s']:.2f} s" for r in s["warmup"]))
            lines.append("")
    rc = report.get("requirements_recheck")
    if rc:
        lines += ["### Every requirement design re-checked by this tree's rules (D_K >= 0 with "
                  "passivity)", "", "| engine | design | k | value (N s/m) | met | D_K |",
                  "|---|---|---|---|---|---|"]
        for r in rc:
            lines.append(f"| {r['design_engine']} | {r['kind']} | {r['order']} | "
                         f"{r['recheck_value']:.6f} | {r['recheck_met']} | {r['D_K']:.6g} |")
        lines.append("")
    cmp = report.get("requirements_compare")
    if cmp:
        lines += ["### New against old (re-checked values; a design that meets every requirement "
                  "beats one that misses any)", "",
                  "| design | k | new (N s/m) | met | old (N s/m) | met | new at least as good |",
                  "|---|---|---|---|---|---|---|"]
        for r in cmp:
            lines.append(f"| {r['kind']} | {r['order']} | {r['new']:.4f} | {r['new_met']} | "
                         f"{r['old']:.4f} | {r['old_met']} | "
                         f"{'yes' if r['new_at_least_as_good'] else 'NO'} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worker", nargs="?", const=None, default=None)
    ap.add_argument("--out", default="bench_out")
    ap.add_argument("--update-results", action="store_true")
    ap.add_argument("--parts", nargs="+", default=["compleib", "requirements"])
    ap.add_argument("--engines", nargs="+", default=["new", "old"])
    ap.add_argument("--old-root", default="/work/wt/frozen")
    ap.add_argument("--orders", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--req-orders", nargs="+", type=int, default=[1, 2, 4])
    ap.add_argument("--problems", nargs="+", default=None)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--hinfsyn-repeats", type=int, default=2)
    ap.add_argument("--no-warmup", action="store_true")
    ap.add_argument("--recheck", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--stop-at", type=float, default=None,
                    help="epoch seconds after which no new problem starts (COMPleib)")
    ap.add_argument("--rows", nargs="+", default=None,
                    help="build the COMPleib report from these rows.jsonl files (no run)")
    a, rest = ap.parse_known_args(argv)
    if a.worker is not None:
        if a.worker == "compleib":
            worker_compleib(a.problems, a.orders, a.seed, a.stop_at)
        elif a.worker == "recheck":
            worker_recheck(a.recheck)
        elif a.worker == "requirements":
            worker_requirements(a.req_orders, a.hinfsyn_repeats, not a.no_warmup)
        return 0
    roots = {"new": ROOT, "old": Path(a.old_root)}
    sys.path.insert(0, str(HERE))
    import compleib_data as cd

    names = a.problems or cd.names()
    report = {"command": "python benchmarks/bench_engine.py " + " ".join(argv or sys.argv[1:]),
              "date": time.strftime("%Y-%m-%d %H:%M:%S"),
              "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
                         f"{platform.python_version()}",
              "load_start": " ".join(f"{x:.2f}" for x in os.getloadavg())}
    t_all = time.perf_counter()
    if "requirements" in a.parts:
        rows = []
        for e in a.engines:
            args = ["requirements", "--req-orders", *map(str, a.req_orders),
                    "--hinfsyn-repeats", str(a.hinfsyn_repeats)]
            if e == "old" or a.no_warmup:
                args.append("--no-warmup")
            rows += _run_worker(roots[e], args, 3600.0, e)[0]
        report["requirements"] = summarize_requirements(rows)
        # every design re-checked by this tree's rules (D_K >= 0 with passivity included)
        out_tmp = Path(a.out) if not a.update_results else RESULTS
        out_tmp.mkdir(parents=True, exist_ok=True)
        tmp = out_tmp / "bench_engine_designs.json"
        tmp.write_text(json.dumps([r for r in rows if r.get("pass") == "timed"]))
        report["requirements_recheck"] = _run_worker(ROOT, ["recheck", "--recheck", str(tmp)],
                                                     600.0, "recheck")[0]
        report["requirements_compare"] = compare_rechecked(report["requirements_recheck"])
    if "compleib" in a.parts:
        out_dir = RESULTS if a.update_results else Path(a.out)
        out_dir.mkdir(parents=True, exist_ok=True)
        rows = []
        if a.rows:
            for f in a.rows:
                rows += [json.loads(x) for x in Path(f).read_text().splitlines() if x.strip()]
            names = [n for n in names if any(r["problem"] == n for r in rows)]
        else:
            ROWS_FILE[:] = [out_dir / "bench_engine_compleib_rows.jsonl"]
            STOP_AT[0] = a.stop_at
            for e in a.engines:
                rows += run_compleib(roots[e], e, names, a.orders, a.seed, a.timeout)
        summary, best = summarize_compleib(rows, names, a.orders)
        report["compleib"] = {"problems": names, "orders": a.orders, "engines": a.engines,
                              "timeout_s": a.timeout, "rows": rows, "summary": summary,
                              "best_known": best}
    report["load_end"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    report["total_wall_s"] = time.perf_counter() - t_all
    out = RESULTS if a.update_results else Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_engine.json").write_text(json.dumps(report, indent=1, default=float))
    (out / "bench_engine.md").write_text(_md(report))
    print(f"wrote {out / 'bench_engine.json'} and .md ({report['total_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
