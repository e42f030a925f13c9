"""Main job on the paper's defaults: design, certify, save, plot.

Designs Controller 2 (+-50 % actuator uncertainty, Q = 0.32, R = 1.4e4) at full
order (Riccati) and as direct fixed-order CasADi/IPOPT designs of order 4 and 2,
certifies each over the whole +-50 % actuator box on the paper's SDOF object,
prints a summary table and writes ``out/*.h5`` plus the paper's plots
(Fig. 3, Fig. 6, controller Bode, robustness heat-maps) as PNG and PDF.
A relative ``--out`` is taken relative to the current folder.

Usage: ``scripts/demo.sh [--out DIR] [--orders 4 2] [--seed 0]``

Exit status: 0 when every design is stable, certified over the box and has no
warnings; 1 otherwise; 2 on bad arguments (one line on stderr).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import hinf_casadi as hc

PROG = "demo"


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line on stderr, exit status 2."""

    def error(self, message):  # noqa: D102  (argparse API)
        print(f"{PROG}: error: {message} (see '{PROG} --help')", file=sys.stderr)
        raise SystemExit(2)


def parse_orders(texts, nstates: int) -> list[int]:
    """The fixed orders of ``--orders``, each an integer in [0, nstates].

    Parameters
    ----------
    texts : list of str
        The values given after ``--orders`` (``2`` and ``2.0`` are both order 2).
    nstates : int
        The plant order (the largest controller order).

    Returns
    -------
    list of int

    Raises
    ------
    ValueError
        A value that is not an integer in range; the message names it.
    """
    orders = []
    for text in texts:
        try:
            x = float(text)
        except ValueError:
            x = math.nan
        if not (x.is_integer() and 0 <= x <= nstates):
            raise ValueError(f"--orders {text}; allowed: integers in [0, {nstates}] "
                             "(the plant order)")
        orders.append(int(x))
    return orders


def main(argv=None) -> int:
    """Run the demo; return the exit status (see the module docstring).

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
    """
    ap = _Parser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out",
                    help="output directory, relative to the current folder (default: out/)")
    ap.add_argument("--orders", nargs="*", default=["4", "2"], metavar="K",
                    help="fixed orders to design besides the full order (default: 4 2)")
    ap.add_argument("--seed", type=int, default=0, help="seed for the fixed-order restarts")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    t_start = time.perf_counter()

    act = hc.ProofMassActuator.paper()
    vs = hc.VirtualStructure.paper()
    sdof = hc.SDOFStructure.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    plant = hc.generalized_plant(act, vs, unc)
    try:
        orders = parse_orders(args.orders, plant.nstates)
    except ValueError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"{PROG}: error: --out {str(out)!r} exists and is not a directory",
              file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)

    f_lo, f_hi = hc.valid_band(act, vs)
    print(f"actuator: m0 = {act.mass} kg, k0 = {act.stiffness} N/m, c0 = {act.damping} N s/m")
    print(f"virtual structure: mv = {vs.mass} kg, kv = {vs.stiffness} N/m; "
          f"eq (9) holds for {f_lo:.2f} Hz - {f_hi / 1e3:.2f} kHz")
    print(f"Controller 2 plant: {plant.nstates} states, inputs {plant.system.input_labels}, "
          f"outputs {plant.system.output_labels}\n")

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", hc.HinfCasadiWarning)
        designs = {"full": hc.synthesize(plant)}
        for k in orders:
            designs[f"order{k}"] = hc.synthesize(plant, order=k, seed=args.seed)
        rows, failed = [], False
        for tag, d in designs.items():
            rep = hc.robustness(
                d.controller, actuator=act, uncertainty=unc, structure=sdof, grid=(41, 41)
            )
            path = hc.save_design(out / f"controller2_{tag}.h5", d, robustness=rep,
                                  overwrite=True)
            poles = np.linalg.eigvals(np.asarray(d.controller.A)) if d.order else np.zeros(0)
            fmax = float(np.max(np.abs(poles), initial=0.0)) / (2 * np.pi)  # Hz, 0 for a gain
            rows.append((tag, d, rep, fmax, path))
            failed |= not (d.success and rep.certified) or bool(d.warnings)
            hc.plotting.save_figure(hc.plotting.plot_robustness(rep), out / f"robustness_{tag}")
    gstar = designs["full"].gamma
    model = rows[0][2].model  # every report is on the SDOF object

    print(f"{'design':8s} {'method':8s} {'order':>5s} {'gamma':>10s} {'g/g*':>8s} "
          f"{'alpha*':>7s} {'f_crit Hz':>9s} {'nominal dB':>10s} {'worst dB':>9s} "
          f"{'max |pole| Hz':>13s} {'time s':>7s}")
    for tag, d, rep, fmax, _ in rows:
        print(f"{tag:8s} {d.method:8s} {d.order:5d} {d.gamma:10.1f} {d.gamma / gstar:8.5f} "
              f"{rep.margin:7.3f} {rep.critical_frequency_hz:9.2f} "
              f"{rep.nominal_reduction_db:10.1f} "
              f"{rep.worst_reduction_db:9.1f} {fmax:13.4g} {d.wall_time:7.3f}")
    print(f"\ngamma: certified closed-loop norm on the design plant; alpha*: exact robust "
          f"margin on the {model}"
          f"\n(>= 1: stable for every actuator with |ErK|, |ErC| <= 50 %);"
          "\ndB: reduction at the SDOF object's 146 Hz peak, nominal and worst case over the box."
          "\nA lower gamma is not a better vibration controller here: gamma is set near 21 Hz and"
          "\n42 kHz, outside the 50-1000 Hz band -- compare the dB columns.")
    notes = [w for d in designs.values() for w in d.warnings]
    for tag, d in designs.items():
        for w in d.warnings:
            print(f"warning: {tag}: {' '.join(w.split())}")
    for w in caught:  # anything a design's own warnings do not already say
        msg = " ".join(str(w.message).split())
        if not any(n in msg for n in notes):
            print(f"{PROG}: warning: {msg}", file=sys.stderr)

    hc.plotting.save_figure(hc.paper.plot_transmissibility(act, vs), out / "fig3_transmissibility")
    ctrls = {f"Controller 2 ({tag})": d.controller for tag, d in designs.items()}
    hc.plotting.save_figure(hc.paper.plot_fig6(ctrls, act, sdof), out / "fig6_frf")
    hc.plotting.save_figure(hc.plotting.plot_controller_bode(ctrls), out / "controller_bode")
    print(f"\nwrote {len(rows)} archives and plots to {out}/ "
          f"in {time.perf_counter() - t_start:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
