"""Benchmark: measured data -- FRD robustness, actuator identification, plate twin.

Run from the repository root (re-run on a quiet machine for final numbers)::

    python benchmarks/bench_measured.py [--seeds 20] [--trials 100] [--quick] [--save FILE]

Goals (each printed with its measured figure and PASS/FAIL):

1. **FRD alpha* vs state-space alpha*** on the SDOF object (Section 4.1) and on a 4-mode
   plate twin (``PlateStructure.paper(n_modes=4)``), for the paper's Controller 2 (full
   order) and an order-4 design (``synthesize(plant, order=4, seed=0)``): the structure
   sampled at 2000 log-spaced points over 1 Hz - 10 kHz; |alpha_FRD / alpha_ss - 1| <= 1e-3
   exact, <= 5 % with 1 % seeded relative complex noise (median and max over ``--seeds``).
2. **Identification** of the Table 1 actuator from synthetic FRFs with 1 % noise
   (400 log points, 5-500 Hz, ``--trials`` seeds): m0, k0, c0 within 1 %, 1 %, 5 % and 95 %
   intervals covering the truth in >= 90 % of the trials, for the free-mass acceleration
   FRF (m0 identified) and the blocked-force FRF (m0 weighed, given).
3. **Plate twin**: the uncontrolled FRF (``actual_system``: plate + Table 1 actuator) peaks
   within 2 % of 114 / 257 Hz; the bare, ideally clamped plate's 139 / 413 / 860 Hz.
4. **Table 3 analog**: the five (ErK, ErC) cases realized as Section 5.1 (controller
   designed for the actuator model altered by the error, run on the real nominal actuator),
   with the 4th-order Butterworth of Section 5.1 in the loop, continuous time, assumed
   cutoff 3 kHz (sensitivity to the cutoff printed); reductions at both peaks next to the
   paper's; alpha* of the robustness checker and beta* of the passivity margin on the plate.

Timings are medians with min-max over repeated calls (informational; no timing goal).
Not a pytest file.
"""

from __future__ import annotations

import argparse
import io
import math
import statistics
import sys
import time
import warnings
from contextlib import redirect_stdout

import control as ct
import numpy as np

import hinf_casadi as hc
from hinf_casadi.identify import actuator_frf, identify_actuator
from hinf_casadi.paper.plate import (
    PAPER_PLATE_PEAKS_HZ,
    TABLE3_CUTOFF_HZ,
    butterworth_lowpass,
    table3_analog,
)
from hinf_casadi.structures import PlateStructure, sample_frd

F_FRD = np.geomspace(1.0, 1e4, 2000)
F_ID = np.geomspace(5.0, 500.0, 400)


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _median_range(xs):
    xs = sorted(xs)
    return statistics.median(xs), xs[0], xs[-1]


def bench_frd(seeds: int, repeats: int) -> bool:
    plant = hc.paper.reference_plant("paper_controller2")
    designs = {"C2 full order": hc.synthesize(plant),
               "order 4 (seed 0)": hc.synthesize(plant, order=4, seed=0)}
    structures = {"SDOF object": hc.SDOFStructure.paper(),
                  "4-mode plate twin": PlateStructure.paper(n_modes=4)}
    print("1. FRD alpha* vs state-space alpha* (2000 log points, 1 Hz - 10 kHz; noise: 1 % "
          f"relative complex, {seeds} seeds)")
    print(f"{'structure':18s} {'design':17s} {'alpha* ss':>10s} {'f_c [Hz]':>9s} "
          f"{'alpha* FRD':>11s} {'rel. err':>9s} {'noisy: median':>14s} {'max':>8s} "
          f"{'FRD call [s] med (min-max)':>28s}")
    ok = True
    worst_exact, worst_noisy = 0.0, 0.0
    for sname, st in structures.items():
        data = sample_frd(st, F_FRD)
        for dname, d in designs.items():
            ref = hc.robustness(d, structure=st, grid=3)
            rep = hc.robustness(d, structure=data, grid=3)
            err = abs(rep.margin / ref.margin - 1)
            noisy = []
            for seed in range(seeds):
                nd = sample_frd(st, F_FRD, noise=0.01, seed=seed)
                with warnings.catch_warnings():
                    warnings.simplefilter("error", hc.HinfCasadiWarning)
                    noisy.append(abs(hc.robustness(d, structure=nd, grid=3).margin
                                     / ref.margin - 1))
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                hc.robustness(d, structure=data, grid=3)
                times.append(time.perf_counter() - t0)
            tm, tlo, thi = _median_range(times)
            nm, _, nmax = _median_range(noisy)
            worst_exact, worst_noisy = max(worst_exact, err), max(worst_noisy, nmax)
            print(f"{sname:18s} {dname:17s} {ref.margin:10.6f} {ref.critical_frequency_hz:9.3f} "
                  f"{rep.margin:11.6f} {err:9.2e} {nm:14.2e} {nmax:8.2e} "
                  f"{tm:12.3f} ({tlo:.3f}-{thi:.3f})")
            ok &= rep.nominal_stable and not rep.limited_by_coverage
    ok_exact, ok_noisy = worst_exact <= 1e-3, worst_noisy <= 0.05
    print(f"   largest exact-data error {worst_exact:.2e} (goal <= 1e-3): {_verdict(ok_exact)}; "
          f"largest noisy error {worst_noisy:.2e} (goal <= 5e-2): {_verdict(ok_noisy)}")
    print("   (the FRD margin is data-based: zero exclusion per measured frequency, minima "
          "refined with the cubic-interpolated FRF, Nyquist on the measured loop)")
    print()
    return ok and ok_exact and ok_noisy


def _noisy(act, kind, seed):
    rng = np.random.default_rng(seed)
    h = actuator_frf(act, kind, F_ID)
    e = rng.standard_normal(F_ID.size) + 1j * rng.standard_normal(F_ID.size)
    return ct.frd(h * (1 + 0.01 * e / math.sqrt(2)), 2 * np.pi * F_ID)


def bench_identify(trials: int) -> bool:
    act = hc.ProofMassActuator.paper()
    print(f"2. actuator identification: Table 1 actuator, 1 % noise, 400 points 5-500 Hz, "
          f"{trials} seeded trials, 95 % intervals")
    print(f"{'kind':24s} {'param':10s} {'median err':>11s} {'max err':>9s} {'goal':>6s} "
          f"{'within':>7s} {'coverage':>9s}")
    ok = True
    goals = {"mass": 0.01, "stiffness": 0.01, "damping": 0.05}
    for kind, kw in (("free_mass_acceleration", {}), ("blocked_force", {"mass": act.mass})):
        errs = {k: [] for k in goals}
        cover = {k: 0 for k in goals}
        joint = 0
        t0 = time.perf_counter()
        for seed in range(trials):
            fit = identify_actuator(_noisy(act, kind, seed), kind, **kw)
            c = fit.covers(act)
            joint += all(c.values())
            for k in goals:
                errs[k].append(abs(fit.parameters[k] / getattr(act, k) - 1))
                cover[k] += c[k]
        dt = (time.perf_counter() - t0) / trials
        for k, g in goals.items():
            e = np.array(errs[k])
            within = float(np.mean(e <= g))
            given = kind == "blocked_force" and k == "mass"
            cov = cover[k] / trials
            ok_k = within == 1.0 and (given or cov >= 0.9)
            ok &= ok_k
            print(f"{kind:24s} {k:10s} {np.median(e):11.2e} {e.max():9.2e} {g:6.0%} "
                  f"{within:7.0%} {'(given)' if given else f'{cov:9.0%}'} {_verdict(ok_k)}")
        print(f"{'':24s} all three intervals cover the truth in {joint / trials:.0%} of the "
              f"trials; {dt * 1e3:.1f} ms per fit")
    print()
    return ok


def bench_plate() -> bool:
    act = hc.ProofMassActuator.paper()
    plate = PlateStructure.paper()
    print("3. plate twin (Kirchhoff plate, Rayleigh-Ritz 10 x 12 Legendre; see "
          "hinf_casadi.plate)")
    print("   " + plate.summary())
    bare = plate.bare().natural_frequencies_hz[:3]
    print(f"   bare plate, ideal clamp: {bare[0]:.1f} / {bare[1]:.1f} / {bare[2]:.1f} Hz "
          "(issue: about 139 / 413 / 860 Hz)")
    zero = ct.ss([], [], [], [[0.0]])
    res = hc.peak_reduction(zero, structure=plate, actuator=act, band=(50.0, 1000.0)).resonances
    peaks = [r.frequency_hz for r in res]
    print("   uncontrolled FRF peaks with the Table 1 actuator (actual_system, 50-1000 Hz): "
          + ", ".join(f"{p:.2f}" for p in peaks) + " Hz")
    ok = True
    for target in PAPER_PLATE_PEAKS_HZ:
        near = min(peaks, key=lambda f, t=target: abs(f - t))
        err = near / target - 1
        ok &= abs(err) <= 0.02
        print(f"   paper {target:.0f} Hz -> twin {near:.2f} Hz ({err:+.3%}; goal within 2 %): "
              f"{_verdict(abs(err) <= 0.02)}")
    print()
    return ok


def bench_table3(quick: bool) -> None:
    print(f"4. Table 3 analog: 4th-order Butterworth after the controller, cutoff "
          f"{TABLE3_CUTOFF_HZ:.0f} Hz assumed, continuous time (no sampling, no DSP delay)")
    t0 = time.perf_counter()
    rows = table3_analog()
    print(f"   ({time.perf_counter() - t0:.1f} s: 5 syntheses, reductions, robustness on the "
          "plate)")
    print(f"{'ErK':>5s} {'ErC':>5s} | {'paper 114 Hz':>12s} {'twin':>7s} | {'paper 257 Hz':>12s} "
          f"{'twin':>7s} | {'p-to-p':>7s} {'stable':>6s} | {'alpha* plate':>12s} "
          f"{'f_c [Hz]':>8s} {'beta*':>6s}")
    for r in rows:
        print(f"{r['erk'] * 100:+5.0f} {r['erc'] * 100:+5.0f} | {r['paper_peak1_db']:12.1f} "
              f"{r['peak1_db']:7.1f} | {r['paper_peak3_db']:12.1f} {r['peak3_db']:7.1f} | "
              f"{r['peak_to_peak_db']:7.1f} {'yes' if r['stable'] else 'NO':>6s} | "
              f"{r['alpha']:12.3f} {r['critical_frequency_hz']:8.2f} {r['beta']:6.3f}")
    print("   dB: 20 log10 |T_cl / T_ol| at the twin's peaks nearest 114 / 257 Hz (114.0 / "
          "257.0 Hz), the real Table 1 actuator on the plate; alpha*: exact margin of the "
          "robustness checker on the plate over the design's +-50 % box (the real actuator "
          "is its corner (+-1, +-1)); beta*: passivity margin (structure-independent)")
    print("   cutoff sensitivity, case (0, 0):")
    act = hc.ProofMassActuator.paper()
    plate = PlateStructure.paper()
    d = hc.synthesize(hc.paper.reference_plant("paper_controller2"))
    cutoffs = (1500.0, 2000.0, 3000.0, None) if quick else (1000.0, 1500.0, 2000.0, 3000.0,
                                                            5000.0, None)
    for fc in cutoffs:
        K = d.controller if fc is None else ct.series(d.controller, butterworth_lowpass(fc))
        r = hc.peak_reduction(K, structure=plate, actuator=act)
        label = "no filter" if fc is None else f"{fc:.0f} Hz"
        if r.stable:
            db = {round(x.frequency_hz): x.reduction_db for x in r.resonances}
            near = [min(db, key=lambda f, t=t: abs(f - t)) for t in PAPER_PLATE_PEAKS_HZ]
            print(f"     {label:>9s}: {db[near[0]]:6.1f} / {db[near[1]]:6.1f} dB, peak to peak "
                  f"{r.peak_to_peak_db:6.1f} dB (closed-loop peak {r.closed_loop_peak_hz:.0f} Hz)")
        else:
            print(f"     {label:>9s}: UNSTABLE (max Re pole {r.max_pole_real:.3g} rad/s)")
    print("   damping sensitivity, case (0, 0), 3 kHz: zeta = 0.2 %, 1 %, 2 %, 10 %:")
    from dataclasses import replace

    K = ct.series(d.controller, butterworth_lowpass(TABLE3_CUTOFF_HZ))
    for z in (0.002, 0.01, 0.02, 0.1):
        r = hc.peak_reduction(K, structure=replace(plate, damping_ratio=z), actuator=act)
        db = [min(r.resonances, key=lambda x, t=t: abs(x.frequency_hz - t)).reduction_db
              for t in PAPER_PLATE_PEAKS_HZ]
        print(f"     zeta = {z:5.3f}: {db[0]:6.1f} / {db[1]:6.1f} dB")
    print("   data-based check on the twin sampled as FRF (2000 points, 1 Hz - 10 kHz), case "
          "(0, 0):")
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    rep = hc.robustness(
        K, actuator=act, uncertainty=unc, structure=sample_frd(plate, F_FRD), grid=11
    )
    ref = hc.robustness(K, actuator=act, uncertainty=unc, structure=plate, grid=11)
    print(f"     FRD alpha* = {rep.margin:.6f} vs state space {ref.margin:.6f}; "
          f"{rep.verdict()[:150]}...")
    print()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="noise seeds per FRD case")
    ap.add_argument("--trials", type=int, default=100, help="identification trials")
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats per FRD call")
    ap.add_argument("--quick", action="store_true", help="5 seeds, 20 trials, 2 repeats")
    ap.add_argument("--save", help="also write the output to this file (atomically)")
    args = ap.parse_args(argv)
    if args.quick:
        args.seeds, args.trials, args.repeats = 5, 20, 2
    buf = io.StringIO()

    class _Tee(io.TextIOBase):
        def write(self, s):
            sys.__stdout__.write(s)
            buf.write(s)
            return len(s)

    t0 = time.perf_counter()
    with redirect_stdout(_Tee()):
        print(f"hinf_casadi {hc.__version__}; load average at start "
              f"{' '.join(f'{x:.2f}' for x in __import__('os').getloadavg())}")
        print()
        ok = bench_frd(args.seeds, args.repeats)
        ok &= bench_identify(args.trials)
        ok &= bench_plate()
        bench_table3(args.quick)
        print(f"all goals {'PASS' if ok else 'NOT all met'}; "
              f"total {time.perf_counter() - t0:.1f} s")
    if args.save:
        from hinf_casadi.io.atomic import atomic_write

        def write(tmp):
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(buf.getvalue())

        atomic_write(args.save, write, overwrite=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
