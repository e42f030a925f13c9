"""Reproduce Table 2 and Fig. 6 of the paper (Section 4, SDOF object of Fig. 5).

Controller 2: full-order Riccati design on the +-50 % uncertainty plant
(Q = 0.32, R = 1.4e4). Controller 1: the true singular optimum of the
no-uncertainty plant by the LMI path, plus eps-regularized Riccati designs
(sensor noise eps on y') to show how gamma converges as eps -> 0 and how the
(+50 %, -50 %) stability depends on the way Controller 1 is computed.

Usage::

    python scripts/table2.py [--out out/]

Prints the table and writes ``fig6a.png``, ``fig6b.png`` to ``--out``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

import hinf_casadi as hc
from hinf_casadi.exceptions import SynthesisError
from hinf_casadi.lft import frf

ERRORS = ((0.0, 0.0), (0.5, -0.5))
BAND = (50.0, 1000.0)


def _design_eps(g1, eps):
    gr = hc.synthesis.regularize(g1, eps)
    try:
        return hc.synthesis.riccati_synthesis(gr)
    except SynthesisError:
        return hc.synthesis.lmi_synthesis(gr)


def _row(name, d, st, act):
    cells = []
    for erk, erc in ERRORS:
        r = hc.peak_reduction(
            d.controller, structure=st, actuator=act.with_errors(erk, erc), band=BAND
        )
        cells.append(r)
    # certificate over the whole +-50 % box on the actual SDOF object
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    cert = hc.robustness(
        d.controller, actuator=act, uncertainty=unc, structure=st, grid=(11, 11), refine=False
    )
    return name, d, cells, cert


def _fmt(r):
    if not r.stable:
        return f"{'unstable':>9s} {'unstable':>9s}"
    return f"{r.reduction_db:9.1f} {r.efficiency_percent:9.1f}"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output directory for the PNGs")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    act = hc.ProofMassActuator.paper()
    vs = hc.VirtualStructure.paper()
    st = hc.SDOFStructure.paper()
    g2 = hc.generalized_plant(act, vs, hc.ActuatorUncertainty.fraction(act, 0.5, 0.5))
    g1 = hc.generalized_plant(act, vs)

    c2 = hc.synthesis.riccati_synthesis(g2)
    c2_lmi = hc.synthesis.lmi_synthesis(g2)
    c1 = hc.synthesis.lmi_synthesis(g1)
    rows = [_row("Controller 2 (Riccati, central)", c2, st, act),
            _row("Controller 2 (LMI, max-t)", c2_lmi, st, act),
            _row("Controller 1 (LMI, singular)", c1, st, act)]
    for eps in (1.0, 0.1, 0.01, 0.001):
        rows.append(_row(f"Controller 1 (eps = {eps:g})", _design_eps(g1, eps), st, act))

    print(
        f"open-loop peak of the SDOF object in {BAND} Hz: "
        f"{hc.peak_reduction(c2.controller, structure=st, actuator=act, band=BAND).peak_frequency_hz:.2f}"  # noqa: E501
        " Hz"
    )
    print()
    print("Table 2 (reduction at the 1st peak; paper: C1 -31.3 dB / unstable, "
          "C2 -31.6 dB / -31.3 dB)")
    hdr = "".join(f"  ErK={erk * 100:+.0f}% ErC={erc * 100:+.0f}%   " for erk, erc in ERRORS)
    print(f"{'design':34s} {'gamma (cert.)':>14s} {'method':>7s}  {hdr}"
          f"{'alpha*':>8s} {'f_crit':>8s}  +-50% box")
    print(f"{'':34s} {'':>14s} {'':>7s}  " + "       dB         %   " * len(ERRORS)
          + f"{'':>8s} {'[Hz]':>8s}")
    # certified gamma on the plant each design is judged on: Controller 2 designs on the
    # uncertainty plant, every Controller 1 (eps-regularized or not) on the singular plant
    shown = {name: d.gamma if d.plant is g1 or d.plant is g2
             else hc.hinf_norm(g1.closed_loop(d.controller))[0] for name, d, _, _ in rows}
    for name, d, cells, cert in rows:
        verdict = "certified" if cert.certified else "NOT certified"
        print(f"{name:34s} {shown[name]:14.2f} "
              f"{d.method:>7s}  " + "  ".join(_fmt(r) for r in cells)
              + f"  {cert.margin:7.3f} {cert.critical_frequency_hz:8.2f}  {verdict}")
    print("alpha*: exact robust stability margin on the SDOF object (alpha* >= 1 certifies the "
          "whole +-50 % box); f_crit: where the first actuator in the scaled box goes unstable")
    print()
    print("Controller 1 gamma on the singular plant as eps -> 0 (LMI optimum "
          f"{c1.settings['gamma_lmi']:.2f}, certified LMI controller {c1.gamma:.2f})")
    for name, d, _, _ in rows[3:]:
        print(f"  {name:30s} gamma(eps plant) = {d.gamma:.3f}   gamma(singular plant) = "
              f"{shown[name]:.3f}")

    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt

    f = np.geomspace(20.0, 2000.0, 3000)
    w = 2 * np.pi * f
    eps_c1 = rows[4][1]  # eps = 0.1
    for tag, (erk, erc) in zip("ab", ERRORS, strict=True):
        a = act.with_errors(erk, erc)
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        ol = np.abs(frf(hc.analysis.open_loop(st, a), w)[:, 0, 0])
        ax.semilogx(f, 20 * np.log10(ol), "b", label="without control")
        for d, lab, col in ((c1, "Controller 1 (LMI)", "r"),
                            (eps_c1, "Controller 1 (eps = 0.1)", "m"),
                            (c2, "Controller 2", "g")):
            r = hc.peak_reduction(d.controller, structure=st, actuator=a, band=BAND)
            if r.stable:
                cl = np.abs(frf(hc.closed_loop(d.controller, structure=st, actuator=a), w)[:, 0, 0])
                ax.semilogx(f, 20 * np.log10(cl), col, label=f"{lab}: {r.reduction_db:.1f} dB")
            else:
                ax.plot([], [], col, label=f"{lab}: unstable")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("|a_1 / f| [dB re 1 m/s^2/N]")
        ax.set_title(f"Fig. 6({tag}): ErK = {erk * 100:+.0f} %, ErC = {erc * 100:+.0f} %")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out / f"fig6{tag}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
