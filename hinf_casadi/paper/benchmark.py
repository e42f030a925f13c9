"""Benchmark: full order vs balanced truncation vs direct fixed order.

Run it as ``hinf-casadi bench`` (outputs in ``./bench_results`` unless ``--out``
is given) or, from a source checkout, ``python benchmarks/full_vs_reduced.py``
(outputs in ``benchmarks/results``); both take the same flags::

    [--quick] [--plant NAME] [--orders 1,2,4] [--repeats 3] [--seed 0] [--out DIR] [--json]

Re-run on a quiet machine for final numbers. The smoke test
``tests/test_bench_smoke.py`` runs ``--quick`` on a small plant.

For a reference plant (:data:`hinf_casadi.REFERENCE_PLANTS`, default the paper's
Controller 2 plant: +-50 % actuator errors, Q = 0.32, R = 1.4e4, eqs 15-18) it
computes, in one run:

* **full order**: ``synthesize(plant)`` (Riccati when A1-A4 hold) and the LMI
  path; gamma* is the lowest certified full-order gamma of the run (an upper
  bound on the optimum; what the registry proves about the optimum,
  :attr:`hinf_casadi.ReferencePlant.proven`, is recorded beside it);
* **balanced truncation** at every order k: the full-order controllers at
  Riccati back-offs delta = 1e-4 ... 1 (levels (1 + delta) gamma_hi, i.e. 1.0 to
  2.0 x gamma*) and the LMI controller are each truncated
  (:func:`hinf_casadi.balanced_truncation`, in the plant's scaled coordinates)
  and certified with ``hinf_norm``. Listed per order: the one with the lowest
  certified gamma (``bt-gamma``) and, when it is another one, the one with the
  best nominal reduction at the SDOF object's 146 Hz peak (``bt-reduction``) --
  gamma and reduction are *not* aligned on this plant, so both are shown;
* **direct fixed order**: ``synthesize(plant, order=k, seed=...)`` (CasADi/IPOPT),
  with its ``SynthesisError`` status when it fails; with ``--quick``:
  ``restarts=0`` and no further timing repeat once a design's samples exceed 12 s;
* for every listed controller: certified gamma (fresh ``hinf_norm`` of the
  closed loop), gamma/gamma*, stability, the exact robust margin alpha* over the
  +-50 % box (:func:`hinf_casadi.robustness`; on the paper's SDOF object and on
  the design model), nominal and worst-case (over the box) peak reduction in dB
  at the 146 Hz peak (``SDOFStructure.paper()``), the controller's highest pole
  frequency (Hz) and the design wall time (median and min-max over
  ``--repeats``);
* **baselines in the same run**: ``control.hinfsyn`` and SLICOT SB10AD job=1 on
  ``scale_plant(plant)[0]`` (hinfsyn fails on the raw plant: "had not full row
  rank"); their claimed and certified gamma; every time is also given as a ratio
  to both. hinfsyn runs (and is timed) in a forked child process that is cut
  off after ``--hinfsyn-timeout`` (default 600 s, quick 60 s; it takes ~10 s on
  the paper's plant but ~200 s on ``other_pair``); SB10AD is timed over
  max(repeats, 5) calls.

Outputs: a Markdown table on stdout (on stderr with ``--json``, which prints the
JSON document instead), ``full_vs_reduced_<plant>[_quick].json`` (every figure,
machine, library versions, seed), ``.md`` and ``.png`` in ``--out``. Exit status
1 if any listed controller is not certified (finite gamma, stable, equal to a
fresh ``hinf_norm``), 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import control as ct
import numpy as np

from .._version import __version__
from ..analysis import closed_loop as _actual_loop
from ..analysis import peak_reduction
from ..exceptions import AssumptionError, ParameterError, SynthesisError
from ..lft import frf
from ..norms import hinf_norm
from ..robust import robustness
from ..scaling import scale_plant
from ..structures import SDOFStructure
from ..synthesis import lmi_synthesis, riccati_synthesis, synthesize
from ..synthesis.reduction import balanced_truncation
from .reference import REFERENCE_PLANTS

__all__ = ["SCHEMA", "Evaluator", "add_arguments", "build_parser", "controller_from_json",
           "execute", "main", "markdown", "plot", "run", "validate_args"]

SCHEMA = "hinf_casadi.bench.full_vs_reduced/1"
#: default output folder of ``hinf-casadi bench``, relative to the current folder
DEFAULT_OUT = Path("bench_results")
#: Riccati back-offs delta of the truncated full-order controllers: levels
#: (1 + delta) gamma_hi from 1.0 to 2.0 x gamma* (backoff must lie in (0, 1])
BT_BACKOFFS = (1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.2, 0.5, 1.0)
#: LMI back-offs when the plant is singular (no Riccati path)
BT_LMI_BACKOFFS = (1e-4, 1e-2, 0.1, 1.0)
QUICK_ORDERS = (1, 2, 4)
#: relative agreement required between a recorded gamma and a fresh hinf_norm
RECERT_RTOL = 1e-5
ROBUST_GRID = (41, 41)
BAND_HZ = (50.0, 1000.0)


# --------------------------------------------------------------------------- helpers


def _timing(samples) -> dict:
    s = sorted(float(x) for x in samples)
    q1, q3 = (np.percentile(s, [25, 75]).tolist() if len(s) > 1 else (s[0], s[0]))
    return {"median": statistics.median(s), "min": s[0], "max": s[-1], "iqr": q3 - q1,
            "repeats": len(s), "samples": s}


def _timed(fn, repeats: int, budget: float | None = None):
    """Call ``fn`` ``repeats`` times; return (last result, timing dict).

    With ``budget`` (s), no further repeat starts once the samples add up to
    more than it (at least one call; ``timing["repeats"]`` says how many ran).
    """
    out, samples = None, []
    for _ in range(max(int(repeats), 1)):
        t0 = time.perf_counter()
        out = fn()
        samples.append(time.perf_counter() - t0)
        if budget is not None and sum(samples) > budget:
            break
    return out, _timing(samples)


def _clean(obj):
    """JSON-safe copy: numpy -> Python, non-finite floats -> None, complex -> [re, im]."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, complex):
        return [_clean(obj.real), _clean(obj.imag)]
    return obj


def _matrices(K: ct.StateSpace) -> dict:
    n, m, p = K.nstates, K.ninputs, K.noutputs
    return {"A": np.asarray(K.A, dtype=float).reshape(n, n).tolist(),
            "B": np.asarray(K.B, dtype=float).reshape(n, m).tolist(),
            "C": np.asarray(K.C, dtype=float).reshape(p, n).tolist(),
            "D": np.asarray(K.D, dtype=float).reshape(p, m).tolist()}


def controller_from_json(entry: dict) -> ct.StateSpace:
    """Rebuild a listed controller from its JSON ``controller`` field.

    Parameters
    ----------
    entry : dict
        One listed controller of the benchmark's JSON document.

    Returns
    -------
    control.StateSpace
    """
    m = entry["controller"]
    D = np.asarray(m["D"], dtype=float)
    n = len(m["A"])
    A = np.asarray(m["A"], dtype=float).reshape(n, n)
    B = np.asarray(m["B"], dtype=float).reshape(n, D.shape[1])
    C = np.asarray(m["C"], dtype=float).reshape(D.shape[0], n)
    return ct.ss(A, B, C, D)


def machine_info() -> dict:
    """Platform, CPU and load of this machine (recorded with every run)."""
    info = {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor(), "cpu_count": os.cpu_count(),
            "python": platform.python_version()}
    try:
        info["load_average"] = list(os.getloadavg())
    except OSError:
        info["load_average"] = None
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu_model"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return info


def library_versions() -> dict:
    """Versions of hinf_casadi and its numerical libraries, and the git commit if any.

    The commit is looked up only when the package sits in a git checkout (an
    editable install); an installed package records ``None``.
    """
    out = {"hinf_casadi": __version__, "git_commit": None, "git_dirty": None}
    for name in ("numpy", "scipy", "control", "slycot", "casadi", "cvxpy", "clarabel",
                 "matplotlib"):
        try:
            out[name] = str(getattr(importlib.import_module(name), "__version__", "?"))
        except ImportError:
            out[name] = None
    root = Path(__file__).resolve().parent.parent
    if not (root / ".git").exists():
        return out
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                             text=True, check=False, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True,
                               text=True, check=False, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return out
    out["git_commit"] = rev.stdout.strip() or None
    out["git_dirty"] = bool(dirty.stdout.strip()) if rev.returncode == 0 else None
    return out


def _progress(iterable, desc, enabled):
    from tqdm import tqdm

    # enabled=None: tqdm decides (a bar only when stderr is a terminal)
    return tqdm(iterable, desc=desc, file=sys.stderr, leave=False,
                disable=None if enabled else True)


# --------------------------------------------------------------------------- evaluation


class Evaluator:
    """Certificate and vibration figures of a controller on one plant.

    Parameters
    ----------
    plant : GeneralizedPlant
        The plant every controller is certified on.
    grid : (int, int)
        Robustness grid over (Delta_k, Delta_c).
    """

    def __init__(self, plant, grid=ROBUST_GRID):
        self.plant = plant
        self.grid = grid
        self.structure = SDOFStructure.paper()
        self.actuator = plant.actuator
        self.uncertainty = plant.uncertainty
        self.gamma_star = math.nan
        self.has_vibration = self.actuator is not None and plant.ncon == 1 and plant.nmeas == 1
        if self.has_vibration:
            ref = peak_reduction(
                ct.ss([], [], [], [[0.0]]),
                structure=self.structure,
                actuator=self.actuator,
                band=BAND_HZ,
            )
            self.peak_hz = ref.peak_frequency_hz
            self.open_gain = ref.open_loop_gain

    def certify(self, K):
        """(gamma, peak frequency in rad/s, stable) of the closed loop with ``K``."""
        cl = self.plant.closed_loop(K)
        poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float)) if cl.nstates else np.zeros(0)
        gamma, omega = hinf_norm(cl)
        stable = bool(math.isfinite(gamma) and (poles.size == 0 or poles.real.max() < 0))
        return float(gamma), float(omega), stable

    def fast_reduction(self, K) -> float:
        """Nominal reduction (dB) at the open-loop peak; nan when unstable (search only)."""
        if not self.has_vibration:
            return math.nan
        cl = _actual_loop(self.structure, self.actuator, K)
        if cl.nstates and np.linalg.eigvals(np.asarray(cl.A, dtype=float)).real.max() >= 0:
            return math.nan
        g = abs(frf(cl, 2 * math.pi * self.peak_hz)[0, 0, 0])
        return 20 * math.log10(g / self.open_gain)

    def evaluate(self, K, *, label, method, order, source, timing, claimed=None,
                 design_gamma=None, extra=None) -> dict:
        """One listed controller: its certificate, vibration figures and the given labels."""
        gamma, omega, stable = self.certify(K)
        poles = np.linalg.eigvals(np.asarray(K.A, dtype=float)) if K.nstates else np.zeros(0)
        e = {"label": label, "method": method, "order": int(order), "source": source,
             "gamma": gamma, "gamma_ratio": gamma / self.gamma_star,
             "claimed_gamma": claimed, "design_gamma": design_gamma,
             "peak_frequency_hz": omega / (2 * math.pi), "stable": stable,
             "max_pole_frequency_hz": (float(np.abs(poles).max() / (2 * math.pi))
                                       if poles.size else None),
             "controller_poles_hz": [[p.real / (2 * math.pi), p.imag / (2 * math.pi)]
                                     for p in poles],
             "time": timing, "controller": _matrices(K)}
        consistent = design_gamma is None or (
            math.isfinite(design_gamma)
            and abs(design_gamma - gamma) <= RECERT_RTOL * max(gamma, 1e-300))
        e["certified"] = bool(stable and math.isfinite(gamma) and consistent)
        e.update(self._vibration(K))
        if extra:
            e.update(extra)
        return e

    def _vibration(self, K) -> dict:
        out = {"margin": None, "margin_exact": None, "margin_critical_frequency_hz": None,
               "margin_critical_point": None, "margin_design_model": None,
               "nominal_reduction_db": None, "worst_reduction_db": None,
               "worst_point": None, "worst_unstable_in_box": None,
               "robustness_error": None}
        if not self.has_vibration:
            out["robustness_error"] = "plant has no actuator model (no SDOF loop)"
            return out
        pr = peak_reduction(K, structure=self.structure, actuator=self.actuator, band=BAND_HZ)
        out["nominal_reduction_db"] = pr.reduction_db if pr.stable else None
        out["reduction_peak_hz"] = pr.peak_frequency_hz
        if self.uncertainty is None:
            out["robustness_error"] = "plant has no uncertainty model"
            return out
        try:
            rep = robustness(
                K,
                actuator=self.actuator,
                uncertainty=self.uncertainty,
                structure=self.structure,
                grid=self.grid,
                band=BAND_HZ,
                progress=False,
            )
            out.update(margin=rep.margin, margin_exact=rep.margin_exact,
                       margin_critical_frequency_hz=rep.critical_frequency_hz,
                       margin_critical_point=list(rep.critical_point),
                       worst_point=list(rep.worst_point) if rep.worst_point else None,
                       worst_unstable_in_box=not math.isfinite(rep.worst_reduction_db),
                       worst_reduction_db=rep.worst_reduction_db,
                       robust_nominal_reduction_db=rep.nominal_reduction_db)
            if self.plant.vs is not None:
                rd = robustness(
                    K,
                    actuator=self.actuator,
                    uncertainty=self.uncertainty,
                    vs=self.plant.vs,
                    grid=2,
                    refine=False,
                    progress=False,
                )
                out["margin_design_model"] = rd.margin
                out["margin_design_model_critical_frequency_hz"] = rd.critical_frequency_hz
        except Exception as exc:  # noqa: BLE001 - an analysis failure is recorded, not fatal
            out["robustness_error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        return out


# --------------------------------------------------------------------------- stages


def run_full_order(plant, ev: Evaluator, repeats: int):
    """synthesize(plant) (auto) and the LMI path; timed; returns (entries, designs)."""
    entries, designs = {}, {}
    d, t = _timed(lambda: synthesize(plant), repeats)
    designs["auto"] = d
    runs = [("auto", d, t)]
    if d.method != "lmi":
        try:
            dl, tl = _timed(lambda: lmi_synthesis(plant), repeats)
            designs["lmi"] = dl
            runs.append(("lmi", dl, tl))
        except (SynthesisError, AssumptionError) as exc:
            entries["lmi_error"] = f"{type(exc).__name__}: {exc}"
    # gamma* = lowest certified full-order gamma of this run
    ev.gamma_star = min(x[1].gamma for x in runs if x[1].success)
    for key, dd, tt in runs:
        label = f"full-{dd.method}"
        source = "synthesize(plant)" if key == "auto" else "lmi_synthesis(plant)"
        entries[key] = ev.evaluate(dd.controller, label=label, method=f"full order ({dd.method})",
                                   order=dd.order, source=source, timing=tt,
                                   claimed=dd.gamma_claimed, design_gamma=dd.gamma,
                                   extra={"design_wall_time": dd.wall_time,
                                          "solver_status": dd.solver_status})
    return entries, designs


def _sources(plant, designs, timings):
    """Full-order controllers to truncate: (label, Design, timing of producing it)."""
    base = designs["auto"]
    out = []
    if base.method == "riccati":
        hi = base.settings["bisection"]["gamma_hi"]
        for delta in BT_BACKOFFS:
            try:
                d = riccati_synthesis(plant, gamma=hi * (1 + delta))
            except SynthesisError:
                continue
            out.append({"label": f"riccati delta={delta:g}", "design": d, "kind": "riccati",
                        "backoff": delta, "level": hi * (1 + delta), "timing": None})
        if "lmi" in designs:
            out.append({"label": "lmi", "design": designs["lmi"], "kind": "lmi",
                        "backoff": None, "level": designs["lmi"].gamma_claimed,
                        "timing": timings.get("lmi")})
    else:
        for delta in BT_LMI_BACKOFFS:
            try:
                d = lmi_synthesis(plant, backoff=(delta,))
            except SynthesisError:
                continue
            out.append({"label": f"lmi delta={delta:g}", "design": d, "kind": "lmi",
                        "backoff": delta, "level": d.gamma_claimed, "timing": None})
    return out


def _source_timing(plant, src, repeats):
    """Time the call a user makes to obtain this full-order controller (cached)."""
    if src["timing"] is None:
        def fn():
            if src["kind"] == "riccati":
                return riccati_synthesis(plant, backoff=(src["backoff"],))
            if src["backoff"] is None:
                return lmi_synthesis(plant)
            return lmi_synthesis(plant, backoff=(src["backoff"],))

        _, src["timing"] = _timed(fn, repeats)
    return src["timing"]


def run_truncations(plant, ev, sources, orders, repeats, scaling):
    """Best balanced truncations per order; returns (rows, search seconds)."""
    t0 = time.perf_counter()
    table = {}
    for k in orders:
        cands = []
        for src in sources:
            rec = {"source": src["label"], "source_gamma": src["design"].gamma,
                   "source_level": src["level"]}
            try:
                K = balanced_truncation(src["design"].controller, k, scaling=scaling)
            except ParameterError as exc:
                rec.update(gamma=None, stable=False, error=str(exc))
                cands.append(rec)
                continue
            g, _, stable = ev.certify(K)
            rec.update(gamma=g, gamma_ratio=g / ev.gamma_star, stable=stable,
                       nominal_reduction_db=ev.fast_reduction(K) if stable else None)
            rec["_K"], rec["_src"] = K, src
            cands.append(rec)
        table[k] = cands
    search = time.perf_counter() - t0
    rows = {}
    for k, cands in table.items():
        good = [c for c in cands if c["stable"] and c["gamma"] is not None
                and math.isfinite(c["gamma"])]
        listed = []
        if good:
            by_gamma = min(good, key=lambda c: c["gamma"])
            listed.append(("bt-gamma", by_gamma))
            with_red = [c for c in good if c.get("nominal_reduction_db") is not None
                        and math.isfinite(c["nominal_reduction_db"])]
            if with_red:
                by_red = min(with_red, key=lambda c: c["nominal_reduction_db"])
                if by_red is not by_gamma:
                    listed.append(("bt-reduction", by_red))
        entries = []
        for tag, c in listed:
            src, K = c["_src"], c["_K"]
            ts = _source_timing(plant, src, repeats)

            def chain(src=src, k=k):
                Kr = balanced_truncation(src["design"].controller, k, scaling=scaling)
                return ev.certify(Kr)

            _, tt = _timed(chain, repeats)
            total = [a + b for a, b in zip(ts["samples"], tt["samples"], strict=False)]
            timing = _timing(total)
            timing["source_design"] = ts["median"]
            timing["truncate_and_certify"] = tt["median"]
            entries.append(ev.evaluate(
                K, label=tag, method="balanced truncation", order=k, source=src["label"],
                timing=timing, design_gamma=c["gamma"],
                extra={"selected_by": "lowest gamma" if tag == "bt-gamma"
                       else "best nominal reduction", "source_gamma": src["design"].gamma}))
        rows[k] = {"entries": entries,
                   "status": "ok" if entries else "no stabilizing truncation among sources",
                   "candidates": [{kk: vv for kk, vv in c.items() if not kk.startswith("_")}
                                  for c in cands]}
    return rows, search


def run_fixed_order(plant, ev, orders, seed, repeats, restarts, budget=None, progress=None):
    """Direct fixed-order designs at each order; returns (rows, the options passed)."""
    rows = {}
    opts = {} if restarts is None else {"restarts": int(restarts)}
    for k in _progress(orders, "fixed order", progress):
        gammas = []

        def design(k=k, gammas=gammas):
            d = synthesize(plant, order=k, seed=seed, **opts)
            gammas.append(d.gamma)
            return d

        try:
            d, t = _timed(design, repeats, budget)
        except SynthesisError as exc:
            rows[k] = {"entries": [], "status": f"fixed-order: SynthesisError (status "
                       f"{getattr(exc, 'status', None)!r}): {' '.join(str(exc).split())[:200]}"}
            continue
        except Exception as exc:  # noqa: BLE001 - a failing path is a result, not a crash
            rows[k] = {"entries": [], "status": f"fixed-order: {type(exc).__name__}: "
                       f"{' '.join(str(exc).split())[:200]}"}
            continue
        e = ev.evaluate(d.controller, label="fixed-order", method=f"fixed order ({d.method})",
                        order=d.order, source=d.solver_status, timing=t,
                        claimed=d.gamma_claimed, design_gamma=d.gamma,
                        extra={"design_wall_time": d.wall_time, "seed": d.seed,
                               "iterations": d.iterations, "repeat_gammas": gammas,
                               "deterministic": len(set(gammas)) == 1,
                               "solver_status": d.solver_status})
        if d.order != k:
            e["certified"] = False
            e["order_mismatch"] = f"asked for order {k}, got {d.order}"
        rows[k] = {"entries": [e], "status": "ok"}
    return rows, opts


def _hinfsyn_child(conn, s, nmeas, ncon, reps):
    """Child process: time control.hinfsyn ``reps`` times, send samples and the result."""
    try:
        samples, res = [], None
        for _ in range(reps):
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = ct.hinfsyn(s, nmeas, ncon)
            samples.append(time.perf_counter() - t0)
        K = res[0]
        conn.send(("ok", samples, [np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D)],
                   float(res[2])))
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}"))
    finally:
        conn.close()


def _run_hinfsyn(gs, reps, timeout):
    """control.hinfsyn in a forked child (timed inside it) so a slow call can be cut off."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_hinfsyn_child, args=(child, gs.system, gs.nmeas, gs.ncon, reps))
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout):
            return None, f"timeout: no result within {timeout:g} s ({reps} call(s))"
        msg = parent.recv()
    finally:
        if proc.is_alive():
            proc.terminate()
        proc.join(5)
        parent.close()
    if msg[0] != "ok":
        return None, msg[1]
    return (msg[1], ct.ss(*msg[2]), msg[3]), None


def run_baselines(plant, repeats_hinfsyn, repeats_sb, skip_hinfsyn, hinfsyn_timeout=None):
    """control.hinfsyn and SLICOT SB10AD on the scaled plant, timed and certified."""
    gs, sc = scale_plant(plant)
    s = gs.system
    A, B, C, D = (np.asarray(M, dtype=float) for M in (s.A, s.B, s.C, s.D))
    out = {}

    def certify(K):
        g, w = hinf_norm(plant.closed_loop(K))
        return float(g), bool(math.isfinite(g))

    def sb10ad():
        import slycot

        return slycot.sb10ad(A.shape[0], B.shape[1], C.shape[0], gs.ncon, gs.nmeas, 1e6,
                             A, B, C, D, job=1)

    what_h = ("control.hinfsyn on scale_plant(plant)[0] (timed inside a forked child "
              "process, cut off after the timeout)")
    if not skip_hinfsyn:
        res, err = _run_hinfsyn(gs, repeats_hinfsyn, hinfsyn_timeout)
        if err is not None:
            out["hinfsyn"] = {"what": what_h, "error": err, "time": None}
        else:
            samples, Ks, claim = res
            K = sc.controller_to_original(Ks)
            g, stable = certify(K)
            out["hinfsyn"] = {"what": what_h, "claimed_gamma": claim, "certified_gamma": g,
                              "stable": stable, "time": _timing(samples), "order": K.nstates,
                              "error": None}
    cases = [("sb10ad_job1", sb10ad, repeats_sb, "SLICOT SB10AD job=1 (bisection from 1e6) "
              "on scale_plant(plant)[0]")]
    for name, fn, reps, what in cases:
        try:
            res, t = _timed(fn, reps)
        except Exception as exc:  # noqa: BLE001 - a failing baseline is recorded
            out[name] = {"what": what, "error": f"{type(exc).__name__}: "
                         f"{' '.join(str(exc).split())[:200]}", "time": None}
            continue
        claim, Ks = float(res[0]), ct.ss(*res[1:5])
        K = sc.controller_to_original(Ks)
        g, stable = certify(K)
        out[name] = {"what": what, "claimed_gamma": claim, "certified_gamma": g,
                     "stable": stable, "time": t, "order": K.nstates, "error": None}
    if skip_hinfsyn:
        out["hinfsyn"] = {"what": "control.hinfsyn", "error": "skipped (--no-hinfsyn)",
                          "time": None}
    return out


# --------------------------------------------------------------------------- report


def _f(x, fmt="{:.4g}", none="n/a"):
    if x is None:
        return none
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else none
    return fmt.format(x)


def _listed(result):
    out = [result["full_order"][k] for k in ("auto", "lmi")
           if isinstance(result["full_order"].get(k), dict)]
    for row in result["rows"]:
        out += row["balanced_truncation"]["entries"] + row["fixed_order"]["entries"]
    return out


def markdown(result) -> str:
    b = result["baselines"]
    th = (b.get("hinfsyn") or {}).get("time")
    tsb = (b.get("sb10ad_job1") or {}).get("time")
    gs = result["gamma_star"]
    lines = [
        f"## full vs reduced order -- plant `{result['plant']['name']}` "
        f"({result['plant']['nstates']} states)",
        "",
        f"{result['created']} | {result['machine']['platform']} | "
        f"{result['machine']['cpu_count']} CPUs | seed {result['seed']} | repeats "
        f"{result['repeats']} | {'quick' if result['quick'] else 'full'} run | "
        f"total {result['total_wall_time']:.1f} s",
        "",
        f"gamma* = {gs:.7g} (lowest certified full-order gamma of this run; about the "
        f"optimum: {result['plant'].get('gamma_opt_proven', 'n/a')}). "
        + ("alpha*: exact robust-stability margin over the +-box (>= 1 certifies it) with the "
           "SDOF object / with the design model; dB: reduction at the SDOF object's "
           f"{_f(result.get('reduction_peak_hz'), '{:.1f}')} Hz peak, nominal and worst case "
           "over the box." if result.get("reduction_peak_hz") else
           "alpha* and dB: n/a (this plant has no actuator model)."),
        "",
        "| k | controller | source | gamma | gamma/gamma* | stable | alpha* SDOF / design "
        "| f_crit [Hz] | nominal [dB] | worst [dB] | max pole [Hz] | time [s] median (min-max) "
        "| / hinfsyn | / SB10AD |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def ratio(t, base):
        if t is None or base is None:
            return "n/a"
        return f"{t['median'] / base['median']:.3g}"

    def row(e, k=None):
        t = e["time"]
        worst = e.get("worst_reduction_db")
        worst_s = ("unstable in box" if e.get("worst_unstable_in_box")
                   else _f(worst, "{:.1f}"))
        return (f"| {e['order'] if k is None else k} | {e['label']} | {e['source']} | "
                f"{_f(e['gamma'], '{:.6g}')} | {_f(e['gamma_ratio'], '{:.5f}')} | "
                f"{'yes' if e['stable'] else 'NO'}{'' if e['certified'] else ' (NOT CERTIFIED)'}"
                f" | {_f(e.get('margin'), '{:.3f}')} / {_f(e.get('margin_design_model'), '{:.3f}')}"
                f" | {_f(e.get('margin_critical_frequency_hz'), '{:.1f}')}"
                f" | {_f(e.get('nominal_reduction_db'), '{:.1f}')} | {worst_s}"
                f" | {_f(e.get('max_pole_frequency_hz'), '{:.4g}', '-')}"
                f" | {t['median']:.3g} ({t['min']:.3g}-{t['max']:.3g})"
                f" | {ratio(t, th)} | {ratio(t, tsb)} |")

    for key in ("auto", "lmi"):
        e = result["full_order"].get(key)
        if isinstance(e, dict):
            lines.append(row(e))
    for r in result["rows"]:
        k = r["order"]
        for e in r["balanced_truncation"]["entries"]:
            lines.append(row(e, k))
        if not r["balanced_truncation"]["entries"]:
            lines.append(f"| {k} | bt | {r['balanced_truncation']['status']} |" + " |" * 11)
        for e in r["fixed_order"]["entries"]:
            lines.append(row(e, k))
        if not r["fixed_order"]["entries"]:
            st = r["fixed_order"]["status"]
            st = st if len(st) <= 120 else st[:117] + "..."
            lines.append(f"| {k} | fixed-order | {st} |" + " |" * 11)
    lines += ["", "Baselines (same run, same scaled plant):", "",
              "| method | time [s] median (min-max) | repeats | claimed gamma | certified gamma "
              "| stable | / SB10AD |", "|---|---|---|---|---|---|---|"]
    for name in ("hinfsyn", "sb10ad_job1"):
        e = b.get(name) or {}
        if e.get("time") is None:
            lines.append(f"| {name} | {e.get('error', 'n/a')} | | | | | |")
            continue
        t = e["time"]
        lines.append(f"| {name} | {t['median']:.3g} ({t['min']:.3g}-{t['max']:.3g}) | "
                     f"{t['repeats']} | {_f(e['claimed_gamma'], '{:.6g}')} | "
                     f"{_f(e['certified_gamma'], '{:.6g}')} | {e['stable']} | "
                     f"{ratio(t, tsb)} |")
    lines += ["", f"Balanced-truncation search over {len(result['truncation_sources'])} "
              f"full-order controllers: {result['truncation_search_time']:.2f} s for all "
              "orders (designs excluded; time column = producing the source controller + "
              "truncation + certificate).", ""]
    lines.append("Trade-off per order (lowest gamma vs best nominal reduction):")
    lines.append("")
    for r in result["rows"]:
        es = r["balanced_truncation"]["entries"] + r["fixed_order"]["entries"]
        if not es:
            continue
        bg = min(es, key=lambda e: e["gamma"])
        withr = [e for e in es if e.get("nominal_reduction_db") is not None]
        txt = (f"- k = {r['order']}: lowest gamma {bg['label']} (gamma/gamma* = "
               f"{bg['gamma_ratio']:.5f}, {_f(bg.get('nominal_reduction_db'), '{:.1f}')} dB)")
        if withr:
            br = min(withr, key=lambda e: e["nominal_reduction_db"])
            txt += (f"; best reduction {br['label']} ({br['nominal_reduction_db']:.1f} dB, "
                    f"gamma/gamma* = {br['gamma_ratio']:.5f})")
        lines.append(txt)
    lines += ["", f"all listed controllers certified: {result['all_certified']}"
              f" ({result['n_listed']} listed); orders without a fixed-order design: "
              f"{result['fixed_order_missing'] or 'none'}; without a stabilizing truncation: "
              f"{result['truncation_missing'] or 'none'}"]
    return "\n".join(lines)


def plot(result, path: Path) -> None:
    """Write the benchmark's figure (:func:`hinf_casadi.plotting.plot_full_vs_reduced`)."""
    from ..plotting import plot_full_vs_reduced

    plot_full_vs_reduced(result).savefig(path, dpi=120)


# --------------------------------------------------------------------------- arguments


def _orders(text, n):
    """The orders of ``--orders`` (sorted, unique), or None when it is not given."""
    if text is None:
        return None
    allowed = f"allowed: comma-separated integers in [0, {n}]"
    try:
        ks = sorted({int(x) for x in text.replace(" ", "").split(",") if x != ""})
    except ValueError:
        raise ParameterError(f"--orders {text!r}; {allowed}") from None
    if not ks or any(not 0 <= k <= n for k in ks):
        raise ParameterError(f"--orders {text!r}; {allowed} (the plant order)")
    return ks


def add_arguments(ap: argparse.ArgumentParser, *, default_out, json_flag: bool = True) -> None:
    """Add the benchmark's flags to a parser (the script's and ``hinf-casadi bench``).

    Parameters
    ----------
    ap : argparse.ArgumentParser
        Parser (or sub-parser) to extend.
    default_out : str or os.PathLike
        Output folder when ``--out`` is not given (a relative path is taken
        relative to the current folder when the benchmark runs).
    json_flag : bool
        Add ``--json`` too (False when the parser already has it).
    """
    ap.add_argument("--plant", default="paper_controller2", choices=sorted(REFERENCE_PLANTS),
                    help="reference plant (default: the paper's Controller 2 plant)")
    ap.add_argument("--quick", action="store_true",
                    help=f"orders {QUICK_ORDERS}, fewer restarts, hinfsyn once")
    ap.add_argument("--orders", help="comma-separated orders (default: 0..n; quick: 1,2,4)")
    ap.add_argument("--repeats", type=int, default=3, help="timing repeats (default 3)")
    ap.add_argument("--hinfsyn-repeats", type=int, default=None,
                    help="repeats of control.hinfsyn (default: --repeats; 1 with --quick)")
    ap.add_argument("--restarts", type=int, default=None,
                    help="fixed-order random restarts (default: the path's own; quick: 0)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the fixed-order restarts")
    ap.add_argument("--no-hinfsyn", action="store_true", help="skip control.hinfsyn")
    ap.add_argument("--hinfsyn-timeout", type=float, default=None,
                    help="seconds before control.hinfsyn is cut off (default 600; quick: 60)")
    ap.add_argument("--grid", type=int, default=ROBUST_GRID[0],
                    help="robustness grid points per axis (default 41)")
    ap.add_argument("--out", metavar="DIR", default=str(default_out),
                    help=f"output directory (default {default_out})")
    if json_flag:
        ap.add_argument("--json", action="store_true",
                        help="print the JSON document on stdout (the table goes to stderr)")


def build_parser(prog: str = "full_vs_reduced", default_out=DEFAULT_OUT) -> argparse.ArgumentParser:
    """The benchmark's own argument parser.

    Parameters
    ----------
    prog : str
        Program name shown in usage and error messages.
    default_out : str or os.PathLike
        Output folder when ``--out`` is not given.

    Returns
    -------
    argparse.ArgumentParser
    """
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    add_arguments(ap, default_out=default_out)
    return ap


def validate_args(args) -> None:
    """Check parsed arguments before anything runs or is written.

    Parameters
    ----------
    args : argparse.Namespace
        From a parser built with :func:`add_arguments`.

    Raises
    ------
    ParameterError
        A value out of range; the message names the flag, the value and the
        allowed range.
    """
    for flag, val in (("--repeats", args.repeats), ("--hinfsyn-repeats", args.hinfsyn_repeats),
                      ("--restarts", args.restarts)):
        lo = 0 if flag == "--restarts" else 1
        if val is not None and val < lo:
            raise ParameterError(f"{flag} {val}; allowed range: >= {lo}")
    if args.hinfsyn_timeout is not None and not args.hinfsyn_timeout > 0:
        raise ParameterError(f"--hinfsyn-timeout {args.hinfsyn_timeout:g}; allowed range: > 0 s")
    if args.grid < 2:
        raise ParameterError(f"--grid {args.grid}; allowed range: >= 2")
    _orders(args.orders, REFERENCE_PLANTS[args.plant].plant().nstates)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {str(out)!r} exists and is not a directory")


# --------------------------------------------------------------------------- run


def run(args, *, command=None, progress=None) -> dict:
    """Run the benchmark; return its JSON document (not yet cleaned of numpy values).

    Parameters
    ----------
    args : argparse.Namespace
        Validated arguments (:func:`validate_args`).
    command : list of str, optional
        The command line recorded in the document.
    progress : bool or None
        Progress bar of the fixed-order stage: None or True on a terminal only,
        False never.

    Returns
    -------
    dict
    """
    t_start = time.perf_counter()
    ref = REFERENCE_PLANTS[args.plant]
    plant = ref.plant()
    n = plant.nstates
    orders = _orders(args.orders, n)
    if orders is None:
        orders = [k for k in QUICK_ORDERS if k <= n] if args.quick else list(range(0, n + 1))
    restarts = args.restarts if args.restarts is not None else (0 if args.quick else None)
    hreps = args.hinfsyn_repeats if args.hinfsyn_repeats is not None else (
        1 if args.quick else args.repeats)
    ev = Evaluator(plant, grid=(args.grid, args.grid))
    full, designs = run_full_order(plant, ev, args.repeats)
    sources = _sources(plant, designs, {k: e["time"] for k, e in full.items()
                                        if isinstance(e, dict)})
    _, scaling = scale_plant(plant)
    bt_rows, search = run_truncations(plant, ev, sources, orders, args.repeats, scaling)
    fo_budget = 12.0 if args.quick else None  # quick: stop repeating a slow design
    fo_rows, fo_opts = run_fixed_order(plant, ev, orders, args.seed, args.repeats, restarts,
                                       fo_budget, progress)
    htimeout = args.hinfsyn_timeout if args.hinfsyn_timeout is not None else (
        60.0 if args.quick else 600.0)
    # SB10AD takes ~10 ms here: a few more samples cost nothing and steady its median
    baselines = run_baselines(plant, hreps, max(args.repeats, 5), args.no_hinfsyn, htimeout)
    rows = [{"order": k, "balanced_truncation": bt_rows[k], "fixed_order": fo_rows[k]}
            for k in orders]
    result = {
        "schema": SCHEMA,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": list(command or []),
        "seed": args.seed, "quick": bool(args.quick), "repeats": args.repeats,
        "hinfsyn_repeats": hreps, "hinfsyn_timeout": htimeout, "restarts": restarts,
        "fixed_order_repeat_budget_s": fo_budget,
        "fixed_order_options": fo_opts,
        "orders": orders,
        "plant": {"name": ref.name, "description": ref.description, "nstates": n,
                  "gamma_opt_reference": ref.gamma_opt, "gamma_opt_source": ref.source,
                  "gamma_opt_proven": ref.proven},
        "machine": machine_info(), "versions": library_versions(),
        "gamma_star": ev.gamma_star,
        "gamma_star_definition": "lowest certified full-order gamma of this run",
        "reduction_peak_hz": getattr(ev, "peak_hz", None),
        "robustness_grid": list(ev.grid), "band_hz": list(BAND_HZ),
        "full_order": full,
        "truncation_sources": [{"label": s["label"], "level": s["level"],
                                "gamma": s["design"].gamma, "backoff": s["backoff"]}
                               for s in sources],
        "truncation_search_time": search,
        "rows": rows,
        "baselines": baselines,
    }
    listed = _listed(result)
    result["n_listed"] = len(listed)
    result["all_certified"] = bool(listed) and all(e["certified"] for e in listed)
    result["fixed_order_missing"] = [r["order"] for r in rows if not r["fixed_order"]["entries"]]
    result["truncation_missing"] = [r["order"] for r in rows
                                    if not r["balanced_truncation"]["entries"]]
    result["total_wall_time"] = time.perf_counter() - t_start
    return result


def execute(args, *, command=None, progress=None):
    """Run the benchmark and write its JSON, Markdown and PNG files into ``args.out``.

    Parameters
    ----------
    args, command, progress
        As for :func:`run` (``args.out`` names the folder).

    Returns
    -------
    exit_code : int
        0 when every listed controller is certified, else 1.
    result : dict
        The JSON document (strict JSON values; non-finite numbers are None).
    text : str
        The Markdown report.
    files : dict
        ``{"json": Path, "markdown": Path, "plot": Path}``.
    """
    result = _clean(run(args, command=command, progress=progress))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"full_vs_reduced_{result['plant']['name']}{'_quick' if args.quick else ''}"
    text = markdown(result)
    files = {"json": out / f"{stem}.json", "markdown": out / f"{stem}.md",
             "plot": out / f"{stem}.png"}
    result["files"] = {k: str(p) for k, p in files.items()}
    files["json"].write_text(json.dumps(result, indent=1, allow_nan=False) + "\n",
                             encoding="utf-8")
    files["markdown"].write_text(text + "\n", encoding="utf-8")
    plot(result, files["plot"])
    return (0 if result["all_certified"] else 1), result, text, files


def main(argv=None, *, prog: str = "full_vs_reduced", default_out=DEFAULT_OUT) -> int:
    """Command-line entry of the benchmark.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).
    prog : str
        Program name for usage and error messages.
    default_out : str or os.PathLike
        Output folder when ``--out`` is not given.

    Returns
    -------
    int
        0 when every listed controller is certified, 1 otherwise, 2 on bad arguments.
    """
    ap = build_parser(prog, default_out)
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = ap.parse_args(argv)
        try:
            validate_args(args)
        except ParameterError as exc:
            ap.error(str(exc))
    except SystemExit as exc:
        return int(exc.code or 0)
    code, result, text, files = execute(args, command=[Path(sys.argv[0]).name, *argv])
    if args.json:
        print(json.dumps(result, indent=1, allow_nan=False))
        print(text, file=sys.stderr)
    else:
        print(text)
        print(f"\nwrote {files['json']}, {files['markdown']}, {files['plot']}")
    return code
