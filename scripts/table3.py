"""Reproduce Table 3 and Figs. 8-12 of the paper on the plate twin (Section 5).

The five (ErK, ErC) cases are realized as in Section 5.1: Controller 2 is designed
(full-order Riccati, eqs 15-18, Q = 0.32, R = 1.4e4, +-50 % box) for the actuator *model*
altered by the error, k_model = k_0 / (1 + ErK), c_model = c_0 / (1 + ErC), and runs on
the real, nominal Table 1 actuator mounted on the plate twin
(:meth:`hinf_casadi.PlateStructure.paper`, calibrated to the measured 114 / 257 Hz), with
the 4th-order Butterworth of Section 5.1 after the controller. The paper gives neither
the cutoff nor the DSP rate: the cutoff is an assumption (``--cutoff``, default 3 kHz)
and the loop is modelled in continuous time (no sampling, no computation delay).

Usage::

    python scripts/table3.py [--cutoff 3000] [--damping 0.005] [--out out/]

Prints the table with the paper's numbers beside the twin's, the robustness checker's
alpha* and the passivity margin beta* on the plate, and writes ``fig8.png`` ...
``fig12.png`` (f -> a_1 at the actuator point without and with control) to ``--out``.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

import hinf_casadi as hc
from hinf_casadi.lft import frf
from hinf_casadi.paper.plate import PAPER_TABLE3, TABLE3_CUTOFF_HZ, table3_analog
from hinf_casadi.structures import PlateStructure


def _cutoff(text: str):
    return None if text.lower() in ("none", "off", "0") else float(text)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cutoff", type=_cutoff, default=TABLE3_CUTOFF_HZ,
                    help="Butterworth cutoff in Hz, or 'none' (default %(default)s)")
    ap.add_argument("--damping", type=float, default=None,
                    help="modal damping ratio of the twin (default: the calibrated twin's)")
    ap.add_argument("--out", default="out", help="output directory for the figures")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    plate = PlateStructure.paper()
    if args.damping is not None:
        plate = replace(plate, damping_ratio=args.damping)
    act = hc.ProofMassActuator.paper()
    print("twin: " + plate.summary())
    filt = "no filter" if args.cutoff is None else \
        f"4th-order Butterworth, cutoff {args.cutoff:.0f} Hz (assumed), continuous time"
    print(f"loop: u = F(s) K(s) a_1, F = {filt}")
    print()
    rows = table3_analog(args.cutoff, plate)
    print("Table 3 analog (reduction at the 1st and 3rd peak; paper's values beside the twin's)")
    print(f"{'ErK [%]':>7s} {'ErC [%]':>7s} | {'1st peak (114 Hz) [dB]':>24s} | "
          f"{'3rd peak (257 Hz) [dB]':>24s} | {'efficiency 1st / 3rd [%]':>29s} | "
          f"{'alpha*':>6s} {'beta*':>6s}")
    print(f"{'':7s} {'':7s} | {'paper':>11s} {'twin':>12s} | {'paper':>11s} {'twin':>12s} | "
          f"{'paper':>14s} {'twin':>14s} |")
    for r, p in zip(rows, PAPER_TABLE3, strict=True):
        eff = [100 * (1 - 10 ** (r[k] / 20)) for k in ("peak1_db", "peak3_db")]
        twin1 = f"{r['peak1_db']:.1f}" if r["stable"] else "unstable"
        twin3 = f"{r['peak3_db']:.1f}" if r["stable"] else "unstable"
        print(f"{r['erk'] * 100:+7.0f} {r['erc'] * 100:+7.0f} | {p['peak1_db']:11.1f} "
              f"{twin1:>12s} | {p['peak3_db']:11.1f} {twin3:>12s} | "
              f"{p['peak1_eff']:6.1f} / {p['peak3_eff']:5.1f} {eff[0]:6.1f} / {eff[1]:5.1f} | "
              f"{r['alpha']:6.3f} {r['beta']:6.3f}")
    print()
    print("twin peaks: " + " / ".join(f"{rows[0][k]:.1f} Hz" for k in ("peak1_hz", "peak3_hz"))
          + " (the paper's 3rd peak is the twin's 2nd mode, first torsion; the paper's 2nd "
          "peak has no counterpart in a clamped plate)")
    print("alpha*: exact margin of the robustness checker on the plate over the design's "
          "+-50 % box, around the altered model (the real actuator is a corner); "
          "beta*: passivity margin (>= 1: stable on every passive structure)")

    from matplotlib.figure import Figure

    from hinf_casadi.plotting import OPEN_LOOP_COLOR, design_color, save_figure

    os.environ.setdefault("MPLBACKEND", "Agg")
    f = np.geomspace(20.0, 2000.0, 4000)
    w = 2 * np.pi * f
    ol = np.abs(frf(hc.analysis.open_loop(plate, act), w)[:, 0, 0])
    for num, r in zip(range(8, 13), rows, strict=True):
        fig = Figure(figsize=(6.8, 4.2), layout="constrained")
        ax = fig.subplots()
        ax.semilogx(f, 20 * np.log10(ol), color=OPEN_LOOP_COLOR, label="without control")
        if r["stable"]:
            cl = np.abs(
                frf(hc.closed_loop(r["controller"], structure=plate, actuator=act), w)[:, 0, 0]
            )
            ax.semilogx(f, 20 * np.log10(cl), color=design_color("Controller 2"),
                        label=f"with control: {r['peak1_db']:.1f} / {r['peak3_db']:.1f} dB")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("|a_1 / f| [dB re 1 (m/s^2)/N]")
        ax.set_title(f"Fig. {num} (twin): ErK = {r['erk'] * 100:+.0f} %, "
                     f"ErC = {r['erc'] * 100:+.0f} %")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        for p in save_figure(fig, out / f"fig{num}", formats=("png",), dpi=120):
            print(f"wrote {p}")
    if not all(math.isfinite(r["alpha"]) for r in rows):
        print("note: a non-finite alpha* means no actuator error destabilizes that loop")


if __name__ == "__main__":
    main()
