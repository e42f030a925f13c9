"""Benchmark: robust stability margin and grid maps over the actuator box (eq 10).

Run from the repository root (re-run on a quiet machine for final numbers):

    python benchmarks/bench_robustness.py [--repeats 15] [--quick]

Designs (built outside the timed regions, seeded):

* ``C2-riccati``: :func:`hinf_casadi.riccati_synthesis` on the paper's Controller 2
  plant (+-50 %, Q = 0.32, R = 1.4e4), near-optimal;
* ``C1-eps0.1``: Controller 1 on ``regularize(plant1, 0.1)`` (sensor noise 0.1 on y');
* ``C2-sb10ad``: SLICOT SB10AD job=4 at gamma = 2e4 on the scaled plant;
* ``rand-{0..3}``: seeded random stable low-order controllers.

Figures:

1. **Exact margin** (design model): median wall time of ``robustness(..., grid=2)``
   (verification of the rank-one model + zero exclusion + 4 corner points) and of
   the margin part alone, with min-max spread; the baseline measured in the same
   run is a dense *ray bisection on the grid* (first instability along the rays
   through every boundary point of an N x N grid, eigenvalue scan + bisection),
   whose value must agree with alpha* within 1e-3 relative.
2. **101 x 101 grid with the SDOF structure** (Section 4.1): median wall time of
   ``robustness(C2, ..., structure, grid=101)`` (eigenvalues, Table 2 map and peak
   ratio at every point, worst case); baseline: the per-point path
   (``analysis.peak_reduction`` + eigenvalues of the directly built loop) timed on
   a subset and extrapolated to 10201 points.
3. **Certificate column for Table 2**: alpha*, critical frequency and critical
   (ErK, ErC) for Controllers 1 and 2, design model and SDOF structure.

Not a pytest file.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import control as ct
import numpy as np

import hinf_casadi as hc
from hinf_casadi.lft import as_controller, controller_matrices
from hinf_casadi.robust.loop import build_affine_loop, loop_arrays


def _designs(quick: bool):
    act = hc.ProofMassActuator.paper()
    vs = hc.VirtualStructure.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    g2 = hc.generalized_plant(act, vs, unc)
    g1 = hc.generalized_plant(act, vs)
    out = {}
    out["C2-riccati"] = hc.synthesis.riccati_synthesis(g2).controller
    try:
        out["C1-eps0.1"] = hc.synthesis.riccati_synthesis(
            hc.synthesis.regularize(g1, 0.1)
        ).controller
    except hc.SynthesisError:
        out["C1-eps0.1"] = hc.synthesis.lmi_synthesis(hc.synthesis.regularize(g1, 0.1)).controller
    out["C2-sb10ad"] = _sb10ad(g2, 2e4)
    rng = np.random.default_rng(20261212)
    n_rand = 2 if quick else 4
    while sum(k.startswith("rand") for k in out) < n_rand:
        K = _random_controller(rng)
        if hc.robustness(K, actuator=act, uncertainty=unc, vs=vs, grid=2).nominal_stable:
            out[f"rand-{sum(k.startswith('rand') for k in out)}"] = K
    return act, vs, unc, out


def _sb10ad(g, gamma):
    import slycot

    from hinf_casadi.scaling import scale_plant

    gs, sc = scale_plant(g, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
    s = gs.system
    A, B, C, D = (np.asarray(M, dtype=float) for M in (s.A, s.B, s.C, s.D))
    o = slycot.sb10ad(A.shape[0], B.shape[1], C.shape[0], 1, 1, gamma, A, B, C, D, job=4)
    return sc.controller_to_original(ct.ss(*o[1:5]))


def _random_controller(rng):
    order = int(rng.integers(1, 4))
    poles = -(10.0 ** rng.uniform(1.5, 4.0, order))
    zeros = -(10.0 ** rng.uniform(1.0, 4.0, order - 1))
    K = ct.ss(ct.tf(np.poly(zeros) if zeros.size else [1.0], np.poly(poles)))
    g0 = abs(np.asarray(ct.frequency_response(K, [2 * np.pi * 100]).complex).ravel()[0])
    g = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-6.0, -4.0) / g0
    return ct.ss(K.A, K.B, g * np.asarray(K.C), g * np.asarray(K.D))


def _loop(K, act, unc, vs):
    Km = controller_matrices(as_controller(K))

    def model(dk, dc):
        G = hc.models.vco_state_space(unc.actual(act, dk, dc), vs)
        return loop_arrays(G.A, G.B, np.asarray(G.C)[4:5], np.asarray(G.D)[4:5], Km)

    return build_affine_loop(model, 1.0)


def _maxre(loop, dk, dc):
    return np.linalg.eigvals(loop.matrices(dk, dc)).real.max(axis=-1)


def grid_bisection_margin(loop, n_grid, tmax, nt=120, iters=50):
    """Dense bisection on the grid: first instability along the rays through every
    boundary point of an n_grid x n_grid grid of [-1, 1]^2 (batched eigenvalues)."""
    x = np.linspace(-1.0, 1.0, n_grid)
    one = np.ones(n_grid)
    d = np.unique(np.concatenate([np.stack([x, -one], 1), np.stack([x, one], 1),
                                  np.stack([-one, x], 1), np.stack([one, x], 1)]), axis=0)
    ts = np.linspace(0.0, tmax, nt + 1)[1:]
    best = math.inf
    for i in range(0, d.shape[0], 256):
        dd = d[i:i + 256]
        un = _maxre(loop, dd[:, :1] * ts, dd[:, 1:] * ts) > 0
        has = un.any(axis=1)
        if not np.any(has):
            continue
        dd, un = dd[has], un[has]
        first = np.argmax(un, axis=1)
        lo = np.where(first > 0, ts[np.maximum(first - 1, 0)], 0.0)
        hi = ts[first]
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            u = _maxre(loop, dd[:, 0] * mid, dd[:, 1] * mid) > 0
            hi = np.where(u, mid, hi)
            lo = np.where(u, lo, mid)
        best = min(best, float(hi.min()))
    return best


def _stats(ts):
    ts = sorted(ts)
    return statistics.median(ts), ts[0], ts[-1]


def _time(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return _stats(out)


def bench_margin(act, vs, unc, designs, repeats, n_grid):
    print(f"1. exact margin (design model); baseline: ray bisection on a {n_grid}x{n_grid} grid")
    print(f"{'design':12s} {'alpha*':>9s} {'f_c [Hz]':>9s} {'call med [s]':>12s} "
          f"{'(min-max)':>17s} {'margin [s]':>10s} {'bisect [s]':>10s} {'ratio':>7s} "
          f"{'alpha_grid':>10s} {'rel.diff':>9s}")
    worst_t, worst_d = 0.0, 0.0
    for name, K in designs.items():
        rep = hc.robustness(K, actuator=act, uncertainty=unc, vs=vs, grid=2)
        med, lo, hi = _time(
            lambda K=K: hc.robustness(K, actuator=act, uncertainty=unc, vs=vs, grid=2), repeats
        )
        tm = statistics.median(
            hc.robustness(K, actuator=act, uncertainty=unc, vs=vs, grid=2).timings["margin"]
            for _ in range(5)
        )
        loop = _loop(K, act, unc, vs)
        tmax = min(2.5 * rep.margin, 0.999 * act.stiffness / unc.stiffness) \
            if rep.margin > 0 else 1.0
        t0 = time.perf_counter()
        ag = grid_bisection_margin(loop, n_grid, tmax)
        tb = time.perf_counter() - t0
        if not math.isfinite(ag):  # nothing unstable within the physical range
            ag_s, rd = "none", (0.0 if rep.margin >= tmax else math.inf)
        else:
            ag_s, rd = f"{ag:10.6f}", abs(rep.margin - ag) / rep.margin
        worst_t, worst_d = max(worst_t, med), max(worst_d, rd)
        print(f"{name:12s} {rep.margin:9.5f} {rep.critical_frequency_hz:9.3f} {med:12.4f} "
              f"({lo:.4f}-{hi:.4f}) {tm:10.4f} {tb:10.3f} {tb / med:7.1f} {ag_s:>10s} "
              f"{rd:9.2e}")
    print(f"   slowest median call {worst_t:.4f} s (target <= 0.1 s); largest relative "
          f"difference to the grid bisection {worst_d:.2e} (target <= 1e-3)")
    print()


def bench_grid(act, unc, K, repeats, n_subset):
    st = hc.SDOFStructure.paper()
    rep = hc.robustness(K, actuator=act, uncertainty=unc, structure=st, grid=101)
    med, lo, hi = _time(
        lambda: hc.robustness(K, actuator=act, uncertainty=unc, structure=st, grid=101), repeats
    )
    parts = [
        hc.robustness(K, actuator=act, uncertainty=unc, structure=st, grid=101).timings
        for _ in range(3)
    ]
    gmed = statistics.median(p["grid"] for p in parts)
    # baseline: per-point path (direct loop + eigenvalues + analysis.peak_reduction)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, (n_subset, 2))
    from hinf_casadi.analysis import closed_loop, peak_reduction

    t0 = time.perf_counter()
    for dk, dc in pts:
        a = unc.actual(act, dk, dc)
        np.linalg.eigvals(np.asarray(closed_loop(K, structure=st, actuator=a).A, dtype=float))
        peak_reduction(K, structure=st, actuator=a, band=rep.band)
    per_pt = (time.perf_counter() - t0) / n_subset
    base = per_pt * 101 * 101
    print("2. 101 x 101 grid, SDOF structure (eigenvalues + Table 2 map + peak ratio + worst "
          "case), Controller 2")
    print(f"   robustness(): median {med:.3f} s (min {lo:.3f}, max {hi:.3f}; grid part "
          f"{gmed:.3f} s) over {repeats} runs; target <= 1 s")
    print(f"   per-point baseline: {per_pt * 1e3:.2f} ms/point x 10201 = {base:.1f} s "
          f"(from {n_subset} points) -> speed-up {base / med:.0f}x")
    print(f"   alpha* = {rep.margin:.5f} at {rep.critical_frequency_hz:.3f} Hz; nominal "
          f"{rep.nominal_reduction_db:.2f} dB; worst {rep.worst_reduction_db:.2f} dB at "
          f"(dk, dc) = ({rep.worst_point[0]:.3f}, {rep.worst_point[1]:.3f}); "
          f"{rep.n_unstable} unstable points")
    print()


def certificate_column(act, vs, unc, designs):
    st = hc.SDOFStructure.paper()
    print("3. certificate column for Table 2 (alpha* >= 1 certifies the +-50 % box)")
    print(f"{'design':12s} {'model':>10s} {'alpha*':>9s} {'f_c [Hz]':>9s} "
          f"{'critical (ErK %, ErC %)':>25s} {'certified':>9s}")
    for name in ("C1-eps0.1", "C2-riccati", "C2-sb10ad"):
        for label, s in (("design", None), ("SDOF", st)):
            r = hc.robustness(
                designs[name], actuator=act, uncertainty=unc, structure=s, grid=11, vs=vs
            )
            ek, ec = r.critical_percent
            print(f"{name:12s} {label:>10s} {r.margin:9.5f} {r.critical_frequency_hz:9.3f} "
                  f"({ek:+10.3f}, {ec:+10.3f}) {'yes' if r.certified else 'no':>9s}")
    print("   sanity: near-optimal Riccati C2 alpha* ~ 1.59 at ~28 Hz; "
          "eps = 0.1 C1 alpha* ~ 0.105 at ~20 Hz")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--quick", action="store_true", help="fewer designs, smaller baselines")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    act, vs, unc, designs = _designs(args.quick)
    print(f"designs built in {time.perf_counter() - t0:.1f} s (not timed below)")
    print()
    bench_margin(act, vs, unc, designs, args.repeats, 201 if args.quick else 401)
    bench_grid(act, unc, designs["C2-riccati"], max(3, args.repeats // 3),
               20 if args.quick else 60)
    certificate_column(act, vs, unc, designs)


if __name__ == "__main__":
    main()
