"""Which controller should I pick? gamma-optimal vs most added damping, robust vs passive.

For the paper's Controller 2 plant (Table 1 actuator, +-50 % actuator errors, Q = 0.32,
R = 1.4e4) and every controller order k = 1 ... 6 this designs, in one run:

* ``gamma``: the gamma-optimal fixed-order design (``synthesize(plant, order=k)``);
* ``robust``: the most worst-case added damping over 100-1000 Hz with alpha* >= 1 on the
  design model (the paper's robustness): ``objective=AddedDamping((100, 1000))``,
  ``constraints=[RobustStability()]``;
* ``passive``: the same with beta* >= 1 (stable on every passive structure):
  ``constraints=[Passivity()]``.

Order k starts from the order k - 1 design of the same kind (``init``; order k contains
order k - 1). For each design: gamma / gamma* (gamma* = the best certified gamma of the
run), alpha* on the design model and on the paper's SDOF object, beta*, the minimum
worst-case added damping over 100-1000 Hz (N s/m), the SDOF object's reduction at
(ErK, ErC) = (0, 0) and (+50 %, -50 %) peak to peak over 1 Hz - 100 kHz (the honest
figure) and at the open-loop peak frequency (the paper's Table 2 reading), the design time,
and a Monte-Carlo check: the unstable closed loops among ``--structures`` seeded random
passive chains x the 3 x 3 box points {-1, 0, 1}^2. The paper's full-order Controller 2 is
listed for reference.

Outputs (``--out``, default ``benchmarks/results``): ``tradeoff.json`` (every figure,
versions, seed), ``tradeoff.md`` (the table) and ``tradeoff.png`` (added damping vs
frequency of the order-2 designs and Controller 2). Not a pytest file::

    python benchmarks/tradeoff.py [--orders 1-6] [--structures 200] [--seed 0] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

import hinf_casadi as hc

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _out import add_out_arguments, out_dir  # noqa: E402

BAND = (100.0, 1000.0)
KINDS = ("gamma", "robust", "passive")
CORNERS = ((0.0, 0.0), (0.5, -0.5))


def _design(plant, kind: str, order: int, init, seed: int):
    if kind == "gamma":
        return hc.synthesize(plant, order=order, seed=seed)
    cons = [hc.RobustStability()] if kind == "robust" else [hc.Passivity()]
    return hc.synthesize(plant, order=order, seed=seed, objective=hc.AddedDamping(BAND),
                         constraints=cons, init=init)


def _figures(d, act, unc, structures, gamma_star) -> dict:
    sdof = hc.SDOFStructure.paper()
    alpha = hc.robustness(
        d, actuator=act, uncertainty=unc, vs=d.plant.vs, grid=2, refine=False
    ).margin
    alpha_sdof = hc.robustness(
        d, actuator=act, uncertainty=unc, structure=sdof, grid=2, refine=False
    ).margin
    pas = hc.passivity(d, actuator=act, uncertainty=unc)
    red = {}
    for erk, erc in CORNERS:
        r = hc.peak_reduction(d, structure=sdof, actuator=act.with_errors(erk, erc))
        red[f"{erk:+.1f},{erc:+.1f}"] = {
            "peak_to_peak_db": r.peak_to_peak_db if r.stable else None,
            "at_open_loop_peak_db": r.reduction_db if r.stable else None,
            "closed_loop_peak_hz": r.closed_loop_peak_hz, "stable": r.stable}
    survey = hc.stability_survey(d, actuator=act, uncertainty=unc, structures=structures)
    return {"gamma": d.gamma, "gamma_ratio": d.gamma / gamma_star, "alpha_design": alpha,
            "alpha_sdof": alpha_sdof, "beta": pas.margin,
            "min_added_damping_n_s_per_m": pas.min_added_damping(BAND),
            "reduction": red, "mc_unstable": survey.n_unstable, "mc_loops": survey.n_loops,
            "mc_unstable_nominal": survey.n_unstable_nominal,
            "max_pole_hz": float(np.max(np.abs(np.linalg.eigvals(d.controller.A)),
                                        initial=0.0)) / (2 * math.pi)}


def _orders(text: str) -> list[int]:
    if "-" in text:
        a, b = (int(x) for x in text.split("-"))
        return list(range(a, b + 1))
    return [int(x) for x in text.split(",")]


def run(args) -> dict:
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    plant = hc.generalized_plant(act, hc.VirtualStructure.paper(), unc)
    structures = hc.structures.random_chain_structures(args.structures, seed=args.seed)
    c2 = hc.synthesize(plant)
    rows, designs, prev = [], {}, {k: None for k in KINDS}
    for order in args.orders:
        for kind in KINDS:
            t0 = time.perf_counter()
            try:
                d = _design(plant, kind, order, prev[kind], args.seed)
            except hc.SynthesisError as exc:
                rows.append({"order": order, "kind": kind, "status": f"failed: {exc}"[:300],
                             "time_s": time.perf_counter() - t0})
                continue
            dt = time.perf_counter() - t0
            prev[kind] = d.controller
            designs[(order, kind)] = d
            rows.append({"order": order, "kind": kind, "status": d.solver_status,
                         "time_s": dt, "requirements": [r.summary() for r in d.requirements],
                         "_design": d})
        print(f"order {order} done", file=sys.stderr, flush=True)
    gamma_star = min([c2.gamma] + [d.gamma for d in designs.values()])
    for row in rows:
        d = row.pop("_design", None)
        if d is not None:
            try:
                row.update(_figures(d, act, unc, structures, gamma_star))
            except hc.CertificateError as exc:   # reported, not hidden
                row["status"] = f"certificate inconsistent: {exc}"[:300]
    ref = {"order": c2.order, "kind": "paper Controller 2 (full order, Riccati)",
           "status": c2.solver_status, "time_s": c2.wall_time,
           **_figures(c2, act, unc, structures, gamma_star)}
    versions = {p: metadata.version(p) for p in ("numpy", "scipy", "control", "casadi")}
    return {"schema": "hinf_casadi.bench.tradeoff/1", "rows": rows, "reference": ref,
            "gamma_star": gamma_star, "band_hz": BAND, "structures": args.structures,
            "seed": args.seed, "machine": platform.platform(),
            "python": sys.version.split()[0], "versions": versions,
            "date": time.strftime("%Y-%m-%d"), "_designs": designs, "_c2": c2}


def _f(x, fmt="{:.4g}"):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else \
        fmt.format(x)


def markdown(res) -> str:
    head = ("| k | design | gamma/gamma* | alpha* design / SDOF | beta* | min Re Z_a 100-1000 Hz "
            "[N s/m] | SDOF dB p2p (0,0) / (+50,-50) | SDOF dB at peak | MC unstable | "
            "time [s] |\n|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for row in [*res["rows"], res["reference"]]:
        if "gamma" not in row:
            lines.append(f"| {row['order']} | {row['kind']} | {row['status']} | | | | | | | "
                         f"{row['time_s']:.2f} |")
            continue
        r = row["reduction"]
        p2p = " / ".join(_f(r[k]["peak_to_peak_db"], "{:.1f}") for k in r)
        pk = " / ".join(_f(r[k]["at_open_loop_peak_db"], "{:.1f}") for k in r)
        lines.append(
            f"| {row['order']} | {row['kind']} | {row['gamma_ratio']:.4f} | "
            f"{row['alpha_design']:.3f} / {row['alpha_sdof']:.3f} | {row['beta']:.3f} | "
            f"{row['min_added_damping_n_s_per_m']:.1f} | {p2p} | {pk} | "
            f"{row['mc_unstable']}/{row['mc_loops']} | {row['time_s']:.2f} |")
    return "\n".join(lines)


def plot(res, path: Path) -> None:
    from matplotlib.figure import Figure

    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    f = np.logspace(0.5, 4.5, 1200)
    fig = Figure(figsize=(8.6, 4.8), layout="constrained")
    ax = fig.subplots()
    items = [(f"order 2, {k}", res["_designs"].get((2, k))) for k in KINDS]
    items.append(("paper Controller 2 (full order)", res["_c2"]))
    for label, d in items:
        if d is None:
            continue
        _, worst, _ = hc.robust.added_damping_bounds(
            d, actuator=act, uncertainty=unc, frequency_hz=f
        )
        ax.semilogx(f, worst, color=hc.plotting.design_color(label), lw=1.4, label=label)
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.axvspan(*BAND, color="0.9", zorder=0, label="100-1000 Hz band")
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel("worst-case added damping min over the box Re Z_a [N s/m]")
    ax.set_title("Damping the actuator adds at its attachment point (+-50 % actuator box)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    fig.savefig(path, dpi=150)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--orders", type=_orders, default=list(range(1, 7)),
                    help="orders, e.g. 1-6 or 1,2,4 (default 1-6)")
    ap.add_argument("--structures", type=int, default=200,
                    help="random passive structures of the Monte-Carlo check (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    add_out_arguments(ap)
    args = ap.parse_args(argv)
    out = out_dir(args)
    out.mkdir(parents=True, exist_ok=True)
    res = run(args)
    md = markdown(res)
    print(md)
    plot(res, out / "tradeoff.png")
    doc = {k: v for k, v in res.items() if not k.startswith("_")}
    (out / "tradeoff.json").write_text(json.dumps(doc, indent=1, default=float))
    (out / "tradeoff.md").write_text(md + "\n")
    print(f"wrote {out / 'tradeoff.json'}, {out / 'tradeoff.md'}, {out / 'tradeoff.png'}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
