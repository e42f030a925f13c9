"""Benchmark: one 200-point sweep serial, on 2 processes and on a Dask LocalCluster; kill and
resume; the Pareto search against the paper's Controller 2.

Run from the repository root (on a quiet machine; the load average is recorded)::

    python benchmarks/bench_sweep.py [--quick] [--workers 2] [--out benchmarks/results]
                                     [--scheduler tcp://HOST:8786]

The sweep (order <= 4 over Q, R, m_v and k_v; default checks of
:class:`hinf_casadi.SweepChecks`: alpha* on the SDOF object and on the design
model, beta*, the minimum worst-case added damping in 100-1000 Hz, the SDOF
reductions at (0, 0) and (+50 %, -50 %), a 20-structure Monte-Carlo survey)::

    order        0, 1, 2, 3, 4
    Q            0.08, 0.16, 0.32, 0.64, 1.28
    R            3.5e3, 1.4e4
    vs_mass      1e-5, 2e-5 kg
    vs_stiffness 7e5, 1.4e6 N/m            (5 x 5 x 2 x 2 x 2 = 200 designs)

Figures:

1. **Executors.** Wall time of the same sweep serial, with ``executor="processes"``
   (loky, ``--workers`` processes, the pool's start-up included) and on a
   ``dask.distributed.LocalCluster`` with as many single-threaded worker processes
   (the cluster's start-up reported apart: a cluster is started once); speed-up
   T_serial / T (measured in one run), parallel efficiency = speed-up / workers,
   Dask / processes; the three tables compared bit for bit (timing columns excluded).
   ``--repeats N`` runs N rounds and keeps each executor's best wall time. On a
   machine shared with other work the wall-clock efficiency measures the machine as
   much as the sweep, so two context figures are recorded too: the cores the run
   actually got (its CPU seconds, children included, over its wall time, with the
   load average) and the efficiency from the points' own CPU seconds (each worker's
   busy time = the CPU of the points it ran; ``serial CPU / (workers x busiest
   worker)``: batching, caches and load balance, independent of other load).
   With ``--scheduler`` the sweep also runs on that cluster.
2. **Kill at 50 % and resume.** The sweep runs in a child process (2 processes,
   with a checkpoint); when half of the points are in the checkpoint the child's
   process group is killed with SIGKILL; the same sweep then resumes from the
   checkpoint. Reported: points read back, points computed after the restart
   (together all of them, none twice), hidden temporary files left by the kill,
   and whether the final table equals the uninterrupted run's.
3. **Pareto search.** The front of the table over (max min added damping, max
   alpha* on the SDOF object, min order) with alpha* >= 1, and the designs that
   beat the paper's Controller 2 (``hc.synthesize(hc.paper.reference_plant
   ("paper_controller2"))``, checked the same way) in minimum added damping
   over 100-1000 Hz (a) at alpha* >= 1 and (b) at alpha* >= Controller 2's own
   alpha* -- or the statement that none exists on this grid. The figure is
   ``bench_sweep_pareto.png``.

Writes ``bench_sweep[_quick].json`` and ``.md`` to ``--out``. Not a pytest file.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _out import add_out_arguments, out_dir  # noqa: E402

AXES = {
    "order": [0, 1, 2, 3, 4],
    "Q": [0.08, 0.16, 0.32, 0.64, 1.28],
    "R": [3.5e3, 1.4e4],
    "vs_mass": [1e-5, 2e-5],
    "vs_stiffness": [7e5, 1.4e6],
}
QUICK_AXES = {
    "order": [1, 2],
    "Q": [0.16, 0.32, 0.64],
    "R": [3.5e3, 1.4e4],
    "vs_mass": [1e-5, 2e-5],
}
OBJECTIVES = ["max:min_added_damping", "max:alpha_sdof", "min:design_order"]
SHOW = ("point", "order", "Q", "R", "vs_mass", "vs_stiffness", "design_order", "gamma",
        "alpha_sdof", "alpha_design", "beta", "min_added_damping",
        "sdof_reduction_db_k0_c0", "sdof_p2p_db_k0_c0", "sdof_p2p_db_k+50_c-50", "n_unstable")


def _axes(quick: bool) -> dict:
    return QUICK_AXES if quick else AXES


def _load() -> list:
    return [round(x, 2) for x in os.getloadavg()]


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _row(r) -> dict:
    return {c: r.get(c) for c in SHOW if c in r}


# --------------------------------------------------------------------------- 1. executors


def _cpu() -> float:
    """CPU seconds of this process and of its finished (waited-for) descendants."""
    import resource

    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _timed(fn):
    c, t = _cpu(), time.perf_counter()
    res = fn()
    wall, cpu = time.perf_counter() - t, _cpu() - c
    return res, {"wall_s": wall, "cpu_s": cpu, "cores_used": cpu / wall, "load_after": _load()}


def _one_round(hc, axes, workers: int, scheduler: str | None) -> tuple:
    out = {"load_before": _load()}
    serial, out["serial"] = _timed(lambda: hc.sweep(axes, progress=True))
    print(f"serial: {out['serial']['wall_s']:.1f} s", file=sys.stderr)
    procs, out["processes"] = _timed(lambda: hc.sweep(axes, executor="processes",
                                                      workers=workers, progress=True))
    out["processes"].update(workers=workers, executor=procs.executor)
    print(f"processes: {out['processes']['wall_s']:.1f} s", file=sys.stderr)
    results = {"serial": serial, "processes": procs}
    try:
        import distributed
    except ImportError:
        out["dask"] = {"skipped": "dask.distributed is not installed (pip install "
                                  "hinf_casadi[dask])"}
        return out, results
    c0, t = _cpu(), time.perf_counter()
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                  processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        startup = time.perf_counter() - t
        t = time.perf_counter()
        dres = hc.sweep(axes, executor=client, progress=True)
        wall = time.perf_counter() - t
    cpu = _cpu() - c0      # the workers' CPU is counted once the cluster is closed
    out["dask"] = {"wall_s": wall, "cluster_startup_s": startup, "workers": workers,
                   "executor": dres.executor, "cpu_s": cpu,
                   "cores_used": cpu / (wall + startup), "load_after": _load()}
    results["dask"] = dres
    print(f"dask: {out['dask']['wall_s']:.1f} s", file=sys.stderr)
    if scheduler:
        with distributed.Client(scheduler) as client:
            t = time.perf_counter()
            rres = hc.sweep(axes, executor=client, progress=True)
            out["scheduler"] = {"address": scheduler, "wall_s": time.perf_counter() - t,
                                "executor": rres.executor}
        results["scheduler"] = rres
    return out, results


def _cpu_efficiency(serial, res, workers: int) -> dict:
    """Efficiency from the points' own CPU time (independent of other load on the machine).

    Each worker's busy time is the sum of the CPU seconds of the points it ran; with a
    core per worker the parallel run would take the largest of them, so
    ``serial CPU / (workers x largest worker CPU)`` is the efficiency of the
    distribution itself (batching, per-worker caches, load balance), start-up excluded.
    """
    per: dict = {}
    for r in res.rows:
        per[r["worker"]] = per.get(r["worker"], 0.0) + r["cpu_time"]
    total = sum(r["cpu_time"] for r in serial.rows)
    return {"points_cpu_s_serial": total, "points_cpu_s_per_worker": per,
            "cpu_efficiency": total / (workers * max(per.values()))}


def run_executors(hc, axes, workers: int, scheduler: str | None, repeats: int = 1) -> tuple:
    """``repeats`` rounds serial -> processes -> Dask; the best wall time of each counts."""
    rounds, first = [], None
    for _ in range(repeats):
        o, res = _one_round(hc, axes, workers, scheduler)
        for name, r in res.items():
            o[name]["identical_to_serial"] = r.identical(res["serial"])
            o[name]["digest"] = r.digest()
        rounds.append(o)
        first = first or res
    results = first
    out = {"load_before": rounds[0]["load_before"], "repeats": repeats, "rounds": rounds}
    for name in results:
        runs = [r[name] for r in rounds if "wall_s" in r.get(name, {})]
        best = dict(min(runs, key=lambda x: x["wall_s"]))
        best["wall_s_all"] = [x["wall_s"] for x in runs]
        out[name] = best
    if "dask" not in results:
        out["dask"] = rounds[0]["dask"]
    serial = results["serial"]
    procs = results["processes"]
    ts = out["serial"]["wall_s"]
    for name, res in results.items():
        if name == "serial":
            continue
        o = out[name]
        o["speedup"] = ts / o["wall_s"]
        o["efficiency"] = o["speedup"] / o.get("workers", workers)
        if "cpu_s" in o:   # CPU spent per unit of the serial run's CPU (overhead, not load)
            o["cpu_over_serial"] = o["cpu_s"] / out["serial"]["cpu_s"]
        o["identical_to_serial"] = res.identical(serial) and all(
            r[name]["digest"] == r["serial"]["digest"] for r in rounds if name in r)
        o["differences"] = [list(map(str, d)) for d in res.differences(serial, limit=5)]
        o.update(_cpu_efficiency(serial, res, o.get("workers", workers)))
    if "wall_s" in out.get("dask", {}):
        out["dask"]["dask_over_processes"] = out["dask"]["wall_s"] / out["processes"]["wall_s"]
    out["digest"] = {name: res.digest() for name, res in results.items()}
    out["all_rounds_identical"] = len({r[n]["digest"] for r in rounds for n in results
                                       if n in r}) == 1
    out["statuses"] = serial.statuses()
    out["designs_per_s_serial"] = len(serial) / ts
    out["mean_point_s"] = {c: sum(r[c] for r in serial.rows) / len(serial)
                           for c in ("synthesis_time", "check_time", "wall_time")}
    return out, serial, procs


# --------------------------------------------------------------------------- 2. kill, resume


def child_run(folder: str, quick: bool, workers: int) -> None:
    import hinf_casadi.sweeps as sw

    sw.sweep(_axes(quick), executor="processes", workers=workers, checkpoint=folder,
             progress=False)


def run_kill(hc, axes, quick: bool, workers: int, reference) -> dict:
    from hinf_casadi.sweeps.checkpoint import read_rows

    base = tempfile.mkdtemp(prefix="bench_sweep_")
    folder = os.path.join(base, "study.ckpt")
    n = reference.n_points
    cmd = [sys.executable, os.path.abspath(__file__), "--child-run", folder,
           "--workers", str(workers)] + (["--quick"] if quick else [])
    t = time.perf_counter()
    child = subprocess.Popen(cmd, start_new_session=True)   # its own process group
    seen = 0
    try:
        while True:
            time.sleep(0.2)
            if child.poll() is not None:
                raise RuntimeError(f"the child sweep ended (code {child.returncode}) before "
                                   "half of the points were done")
            if os.path.exists(os.path.join(folder, "manifest.json")):
                seen = len(read_rows(folder)[1])
                if seen >= n // 2:
                    break
    finally:
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGKILL)   # the child and its loky workers
            child.wait()
    t_kill = time.perf_counter() - t
    time.sleep(0.5)
    before = hc.sweeps.load_sweep(folder)
    tmp_files = sorted(f for f in os.listdir(folder) if f.startswith(".") and
                       f.endswith(".tmp"))
    t = time.perf_counter()
    again = hc.sweep(axes, executor="processes", workers=workers, checkpoint=folder,
                     progress=True)
    t_resume = time.perf_counter() - t
    out = {
        "killed_after_s": t_kill, "points_in_checkpoint_at_kill": len(before),
        "seen_when_killed": seen, "hidden_tmp_files_after_kill": tmp_files,
        "resumed": len(again.resumed), "computed_after_restart": len(again.computed),
        "overlap": len(set(again.resumed) & set(again.computed)),
        "all_points": sorted(set(again.resumed) | set(again.computed)) == list(range(n)),
        "resume_wall_s": t_resume,
        "identical_to_uninterrupted": again.identical(reference),
        "differences": [list(map(str, d)) for d in again.differences(reference, limit=5)],
        "final_files": sorted(os.listdir(folder)),
    }
    shutil.rmtree(base, ignore_errors=True)
    return out


# --------------------------------------------------------------------------- 3. Pareto


def run_pareto(hc, table, out_dir: str, stem: str) -> dict:
    from hinf_casadi.plotting import plot_pareto, save_figure

    c2 = hc.paper.reference_row()
    md2, a2 = c2["min_added_damping"], c2["alpha_sdof"]
    ok = [r for r in table.ok if r["design_order"] <= 4]
    front = hc.pareto(table, OBJECTIVES, bounds={"alpha_sdof": (1.0, None)})
    beat1 = [r for r in ok if r["alpha_sdof"] >= 1.0 and r["min_added_damping"] > md2]
    beat2 = [r for r in beat1 if r["alpha_sdof"] >= a2]
    best = max(beat2 or beat1, key=lambda r: r["min_added_damping"], default=None)
    fig = plot_pareto(table, x="alpha_sdof", y="min_added_damping", reference=c2)
    files = save_figure(fig, os.path.join(out_dir, f"{stem}_pareto"), formats=("png",))
    return {
        "controller2": _row(c2),
        "candidates_ok": len(ok), "front_size": len(front),
        "front": [_row(r) for r in front],
        "beat_at_alpha_ge_1": len(beat1), "beat_at_alpha_ge_controller2": len(beat2),
        "best": None if best is None else _row(best),
        "verdict": (
            "no design on this grid beats Controller 2 in min added damping at alpha* >= 1"
            if not beat1 else
            f"{len(beat1)} designs beat Controller 2's {md2:.4g} N s/m at alpha* >= 1; "
            f"{len(beat2)} of them also at alpha* >= its {a2:.4g}"),
        "figure": files,
    }


def _write_rows(table, path: str) -> None:
    import csv

    with open(path, "w", encoding="utf-8", newline="") as f:
        w = csv.writer(f)
        w.writerow(table.column_names)
        for r in table.rows:
            w.writerow(["" if r.get(c) is None else r.get(c) for c in table.column_names])


# --------------------------------------------------------------------------- report


def _markdown(doc: dict) -> str:
    ex = doc["executors"]
    lines = [f"# Sweep benchmark ({doc['points']} designs{', quick' if doc['quick'] else ''})",
             "", f"Machine: {doc['machine']['cpus']} CPUs, {doc['machine']['python']}, "
             f"load average at start {ex['load_before']}; best of {ex['repeats']} "
             "round(s) (all wall times in the JSON).", "",
             "| executor | wall (s) | speed-up | efficiency (wall) | efficiency (points' CPU) "
             "| CPU (s) | identical to serial |",
             "| --- | ---: | ---: | ---: | ---: | ---: | --- |",
             f"| serial | {ex['serial']['wall_s']:.1f} | 1 | - | - | "
             f"{ex['serial']['cpu_s']:.1f} | - |"]
    for name in ("processes", "dask", "scheduler"):
        o = ex.get(name)
        if not o or "wall_s" not in o:
            continue
        cpu = f"{o['cpu_s']:.1f}" if "cpu_s" in o else "-"
        lines.append(f"| {o.get('executor', name)} | {o['wall_s']:.1f} | {o['speedup']:.2f} | "
                     f"{o['efficiency']:.2f} | {o['cpu_efficiency']:.2f} | {cpu} | "
                     f"{o['identical_to_serial']} |")
    if "dask_over_processes" in ex.get("dask", {}):
        lines += ["", f"Dask / processes wall time: {ex['dask']['dask_over_processes']:.3f} "
                  f"(cluster start-up {ex['dask']['cluster_startup_s']:.1f} s, not included)."]
    k = doc["kill"]
    lines += ["", "## Kill at 50 % and resume", "",
              f"Killed after {k['killed_after_s']:.1f} s with {k['points_in_checkpoint_at_kill']}"
              f" points in the checkpoint; restart read back {k['resumed']} and computed "
              f"{k['computed_after_restart']} (overlap {k['overlap']}, all points: "
              f"{k['all_points']}); hidden temporaries left by the kill: "
              f"{len(k['hidden_tmp_files_after_kill'])}; final table identical to the "
              f"uninterrupted run: {k['identical_to_uninterrupted']}."]
    p = doc["pareto"]
    lines += ["", "## Pareto search", "", p["verdict"] + ".", "",
              f"Controller 2: {json.dumps(_clean(p['controller2']))}", "",
              f"Best: {json.dumps(_clean(p['best']))}", "",
              f"Front ({p['front_size']} designs, alpha* >= 1): see the JSON."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="24 designs (smoke run)")
    ap.add_argument("--workers", type=int, default=2, help="processes / Dask workers")
    add_out_arguments(ap)
    ap.add_argument("--scheduler", help="also run on this Dask scheduler (tcp://HOST:8786)")
    ap.add_argument("--skip-kill", action="store_true", help="skip the kill-and-resume run")
    ap.add_argument("--repeats", type=int, default=1,
                    help="rounds of the executor timings (the best wall time counts)")
    ap.add_argument("--child-run", metavar="DIR", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_run:
        child_run(args.child_run, args.quick, args.workers)
        return 0
    import warnings

    import hinf_casadi as hc
    import hinf_casadi.sweeps as sw

    for name in ("sweep", "load_sweep", "pareto", "reference_row"):   # until hc exports them
        if not hasattr(hc, name):
            setattr(hc, name, getattr(sw, name))
    warnings.simplefilter("ignore", hc.HinfCasadiWarning)   # order 0 warns; rows record it
    axes = _axes(args.quick)
    args.out = str(out_dir(args))
    stem = "bench_sweep_quick" if args.quick else "bench_sweep"
    t0 = time.perf_counter()
    executors, serial, procs = run_executors(hc, axes, args.workers, args.scheduler,
                                             args.repeats)
    _write_rows(serial, os.path.join(args.out, f"{stem}_rows.csv"))
    kill = {"skipped": True} if args.skip_kill else run_kill(hc, axes, args.quick,
                                                             args.workers, procs)
    par = run_pareto(hc, serial, args.out, stem)
    doc = {"benchmark": "bench_sweep", "quick": args.quick, "points": serial.n_points,
           "axes": axes, "checks": "hc.sweeps.SweepChecks() defaults",
           "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                       "platform": platform.platform(), "hinf_casadi": hc.__version__,
                       "hinf_casadi_path": os.path.dirname(hc.__file__)},
           "executors": executors, "kill": kill, "pareto": par,
           "total_s": time.perf_counter() - t0, "load_end": _load()}
    with open(os.path.join(args.out, f"{stem}.json"), "w", encoding="utf-8") as f:
        json.dump(_clean(doc), f, indent=1)
    if "resumed" in kill:
        with open(os.path.join(args.out, f"{stem}.md"), "w", encoding="utf-8") as f:
            f.write(_markdown(doc))
    print(json.dumps(_clean({k: doc[k] for k in ("executors", "kill")}), indent=1))
    print(par["verdict"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
