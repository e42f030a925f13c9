"""The figure of the paper's full- vs reduced-order benchmark (from its JSON result)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_full_vs_reduced"]


def _fmt(x) -> str:
    return "?" if x is None else f"{x:.0f}"


def plot_full_vs_reduced(result: dict) -> Figure:
    """The full- vs reduced-order benchmark's figure from its JSON result.

    Parameters
    ----------
    result : dict
        What :func:`hinf_casadi.paper.benchmark.run` returns (also its JSON file).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: gamma / gamma* - 1 against the order, the SDOF reduction (dB)
        against the order, and the gamma-reduction trade-off of every candidate.
    """
    fig = Figure(figsize=(15, 4.8), layout="constrained")
    axes = fig.subplots(1, 3)
    ax_g, ax_r, ax_t = axes
    series = {"bt-gamma": ("balanced truncation (lowest gamma)", "o", "C0"),
              "bt-reduction": ("balanced truncation (best reduction)", "s", "C1"),
              "fixed-order": ("direct fixed order (CasADi/IPOPT)", "^", "C2")}
    lin = 1e-5  # symlog: linear within +-lin, so gamma < gamma* stays visible
    for tag, (lab, sty, col) in series.items():
        pts = [(e["order"], e) for r in result["rows"]
               for e in r["balanced_truncation"]["entries"] + r["fixed_order"]["entries"]
               if e["label"] == tag]
        if not pts:
            continue
        # one point per listed order, nan where this series has none (breaks the line)
        have = {k: e for k, e in pts}
        blank = {"gamma_ratio": None, "nominal_reduction_db": None, "worst_reduction_db": None}
        pts = [(r["order"], have.get(r["order"], blank)) for r in result["rows"]]
        ks = [k for k, _ in pts]
        ax_g.plot(ks, [e["gamma_ratio"] - 1.0 if e["gamma_ratio"] else np.nan
                       for _, e in pts], sty + "-", color=col, label=lab)
        nom = [e["nominal_reduction_db"] if e["nominal_reduction_db"] is not None else np.nan
               for _, e in pts]
        wst = [e["worst_reduction_db"] if e.get("worst_reduction_db") is not None else np.nan
               for _, e in pts]
        ax_r.plot(ks, nom, sty + "-", color=col, label=f"{lab}, nominal")
        ax_r.plot(ks, wst, sty + ":", color=col, alpha=0.6, mfc="none",
                  label=f"{lab}, worst case")
    for key, ls in (("auto", "--"), ("lmi", "-.")):
        full = result["full_order"].get(key)
        if not isinstance(full, dict):
            continue
        ax_g.axhline(full["gamma_ratio"] - 1.0, color="k", lw=0.8, ls=ls,
                     label=f"{full['label']} ({full['order']} states)")
        if full.get("nominal_reduction_db") is not None:
            ax_r.axhline(full["nominal_reduction_db"], color="k", lw=0.8, ls=ls,
                         label=f"{full['label']}, nominal")
    ax_g.set_xlabel("controller order k")
    ax_g.set_yscale("symlog", linthresh=lin)
    ax_g.set_ylabel(f"gamma / gamma* - 1  (symlog, linear below {lin:g})")
    ax_g.set_title("certified H-infinity level vs order")
    ax_g.grid(True, which="both", alpha=0.3)
    ax_g.legend(fontsize=7)
    ax_r.set_xlabel("controller order k")
    ax_r.set_ylabel(f"reduction at {_fmt(result.get('reduction_peak_hz'))} Hz peak [dB]"
                    " (lower = better)")
    ax_r.set_title("SDOF object: nominal and worst case over the box")
    ax_r.grid(True, alpha=0.3)
    ax_r.legend(fontsize=6, loc="center right")
    for ax in (ax_g, ax_r):
        ax.xaxis.get_major_locator().set_params(integer=True)
    # trade-off: every certified truncation candidate
    pts = [(r["order"], c) for r in result["rows"] for c in r["balanced_truncation"]["candidates"]
           if c.get("stable") and c.get("nominal_reduction_db") is not None]
    if pts:
        sc = ax_t.scatter([c["gamma_ratio"] - 1 for _, c in pts],
                          [c["nominal_reduction_db"] for _, c in pts],
                          c=[k for k, _ in pts], cmap="viridis", s=18, label="BT candidates")
        fig.colorbar(sc, ax=ax_t, label="order k")
    fo = [e for r in result["rows"] for e in r["fixed_order"]["entries"]
          if e.get("nominal_reduction_db") is not None]
    if fo:
        ax_t.scatter([e["gamma_ratio"] - 1 for e in fo],
                     [e["nominal_reduction_db"] for e in fo], marker="^", s=60,
                     facecolors="none", edgecolors="C2", label="fixed order")
    ax_t.set_xscale("symlog", linthresh=lin)
    ax_t.set_xlabel(f"gamma / gamma* - 1  (symlog, linear below {lin:g})")
    ax_t.set_ylabel("nominal reduction [dB]")
    ax_t.set_title("trade-off: gamma vs reduction")
    ax_t.grid(True, which="both", alpha=0.3)
    if pts or fo:
        ax_t.legend(fontsize=7)
    fig.suptitle(f"{result['plant']['name']}: full order vs balanced truncation vs fixed order"
                 f" ({result['created'][:10]}, {'quick' if result['quick'] else 'full'} run)")
    return fig
