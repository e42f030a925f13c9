"""The ``hinf-casadi`` commands: design, check, show, reproduce, bench.

Each command takes the parsed arguments and a :class:`Context` and returns
``(exit_code, payload, text)``: the payload is printed as JSON with ``--json``,
the text otherwise. Errors are raised (see :func:`hinf_casadi.cli.main` for
how they map to exit codes).

Every alpha* printed names the model it was computed on (the design model,
the paper's SDOF object, ...), every gamma says which is certified and which
is only the solver's claim.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from .._jsonfmt import to_json
from . import config
from .config import UsageError

__all__ = ["Context", "cmd_bench", "cmd_check", "cmd_design", "cmd_reproduce", "cmd_show"]

PROG = "hinf-casadi"

#: the check box when the design's plant has no uncertainty: the paper's +-50 %
DEFAULT_BOX = 0.5


@dataclasses.dataclass
class Context:
    """What every command needs besides its arguments.

    Attributes
    ----------
    json : bool
        ``--json`` was given.
    debug : bool
        ``--debug`` was given (tracebacks instead of one-line errors).
    progress : bool
        Show progress bars (stderr is a terminal and no ``--json``).
    argv : list of str
        The command line (recorded by ``bench``).
    notes : list of str
        Warnings for the user, printed as ``warning:`` lines on stderr.
    reported : list of str
        Notes already in the command's own output (a design's warnings): a
        captured Python warning that repeats one of them is not printed again.
    """

    json: bool = False
    debug: bool = False
    progress: bool = False
    argv: list = dataclasses.field(default_factory=list)
    notes: list = dataclasses.field(default_factory=list)
    reported: list = dataclasses.field(default_factory=list)


# --------------------------------------------------------------------------- formatting


def one_line(msg) -> str:
    """``msg`` as a single line (whitespace runs collapsed)."""
    return " ".join(str(msg).split())


def _fmt(x, spec=".6g") -> str:
    return "n/a" if x is None else format(x, spec)


def _out_dir(path, flag="--out") -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{flag} {str(p)!r} exists and is not a directory")
    p.mkdir(parents=True, exist_ok=True)
    return p


def _progress(ctx, iterable, desc):
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, disable=not ctx.progress, file=sys.stderr, leave=False)


def disagrees(d) -> bool:
    """The design's certificate disagrees with what its solver claimed (exit code 1).

    Other warnings (an inaccurate SDP status for a controller that is certified
    anyway, a fallback taken) are printed but do not fail the command.

    Parameters
    ----------
    d : Design

    Returns
    -------
    bool
    """
    return "certificate above the NLP bound" in d.solver_status


def design_summary(d) -> dict:
    """The JSON summary of a Design (certified gamma, the solver's claim, warnings).

    Parameters
    ----------
    d : Design

    Returns
    -------
    dict
    """
    return {
        "plant": d.plant.name, "plant_states": d.plant.nstates, "method": d.method,
        "order": d.order, "gamma": d.gamma, "gamma_claimed": d.gamma_claimed,
        "peak_frequency_hz": d.peak_frequency_hz, "stable": d.stable, "success": d.success,
        "solver_status": d.solver_status, "iterations": d.iterations,
        "wall_time_s": d.wall_time, "seed": d.seed, "warnings": list(d.warnings),
        "requirements": [{"name": r.name, "role": r.role, "value": r.value, "bound": r.bound,
                          "sense": r.sense, "unit": r.unit, "met": r.met, "method": r.method}
                         for r in d.requirements],
    }


def design_lines(d, ctx=None) -> list[str]:
    """Text lines of a Design: plant, order, certified gamma vs solver claim, warnings.

    Parameters
    ----------
    d : Design
    ctx : Context, optional
        Its ``reported`` list receives the design's warnings.

    Returns
    -------
    list of str
    """
    if ctx is not None:
        ctx.reported.extend(d.warnings)
    claim, peak = d.gamma_phrases()
    lines = [f"{d.plant.name} plant ({d.plant.nstates} states): {d.method}, controller order "
             f"{d.order}",
             f"  gamma = {_fmt(d.gamma)} (certified; {claim}), {peak}, "
             f"{'stable' if d.stable else 'UNSTABLE'}, {d.wall_time:.2f} s, "
             f"status {d.solver_status!r}"]
    lines += [f"  requirement {r.summary()}" for r in d.requirements]
    lines += [f"warning: {one_line(w)}" for w in d.warnings]
    return lines


def report_json(report, arrays: bool = True) -> dict:
    """A RobustnessReport as JSON: its fields (grid arrays optional), model and verdict.

    Parameters
    ----------
    report : RobustnessReport
    arrays : bool
        Include the grid maps.

    Returns
    -------
    dict
    """
    out = to_json(report, arrays=arrays)
    out.update(certified=report.certified, model=report.model, summary=report.summary())
    return out


def _verdict(report) -> str:
    """One line: for which structures stability is proven (or, on data, observed)."""
    if getattr(report, "data_based", False):
        lo, hi = report.frequency_range_hz
        head = ("robustly stable on the measured data" if report.robust_on_data
                else "NOT robustly stable on the measured data")
        return (f"{head} (data-based, {lo:.4g}-{hi:.4g} Hz, alpha* = {report.margin:.4g}; "
                "not a proof)")
    return report.verdict()


def _passivity_json(report) -> dict | None:
    p = getattr(report, "passivity", None)
    if p is None:
        return None
    return {"margin": p.margin, "certified": p.certified, "verdict": p.verdict(),
            "critical_frequency_hz": p.critical_frequency_hz,
            "min_added_damping_100_1000_hz": p.min_added_damping((100.0, 1000.0))}


# --------------------------------------------------------------------------- robustness


def check_box(plant, stiffness_fraction=None, damping_fraction=None):
    """The actuator-error box to check: the plant's own, or the flags', or +-50 %.

    Parameters
    ----------
    plant : GeneralizedPlant
        The design's plant (it must carry an actuator).
    stiffness_fraction, damping_fraction : float or None
        ``--uncertainty-stiffness`` and ``--uncertainty-damping`` (k_e / k_0,
        c_e / c_0); ``None`` keeps the plant's value, or 0.5 when the plant has
        no uncertainty (a Controller 1 design).

    Returns
    -------
    uncertainty : ActuatorUncertainty
    source : str
        Where the box comes from, for the report.
    """
    from ..uncertainty import ActuatorUncertainty

    act = plant.actuator
    if act is None:
        raise UsageError(f"the design's plant {plant.name!r} has no actuator model; "
                         "there is no actuator-error box (eq 10) to check")
    if plant.uncertainty is not None:
        fk, fc = plant.uncertainty.fractions_of(act)
        source = "the design's plant"
    else:
        fk = fc = DEFAULT_BOX
        source = "default +-50 %: the design's plant has no uncertainty"
    given = []
    for flag, val, of in (("--uncertainty-stiffness", stiffness_fraction, "k_0"),
                          ("--uncertainty-damping", damping_fraction, "c_0")):
        if val is None:
            continue
        if not (np.isfinite(val) and 0 <= val < 1):
            raise UsageError(f"{flag} {val:g}; allowed: a fraction of {of} in [0, 1) "
                             "(0.5 = +-50 %)")
        given.append(flag)
    if given:
        fk = fk if stiffness_fraction is None else stiffness_fraction
        fc = fc if damping_fraction is None else damping_fraction
        source = " and ".join(given)
    return ActuatorUncertainty.fraction(act, fk, fc), source


def _box_text(unc, actuator, source) -> str:
    fk, fc = unc.fractions_of(actuator)
    return (f"box: |ErK| <= {100 * fk:.4g} % of k_0 (k_e = {unc.stiffness:.6g} N/m), "
            f"|ErC| <= {100 * fc:.4g} % of c_0 (c_e = {unc.damping:.6g} N s/m); from {source}")


def run_robustness(design, uncertainty, grid, ctx, structure=None):
    """:func:`hinf_casadi.robustness` of a design over ``uncertainty``'s box.

    Parameters
    ----------
    design : Design
    uncertainty : ActuatorUncertainty
        The box of eq (10).
    grid : (int, int)
        Grid points along Delta_k and Delta_c.
    ctx : Context
    structure : SDOFStructure, optional
        An actual structure; ``None`` is the design model (actuator + virtual
        structure of the design's plant).

    Returns
    -------
    RobustnessReport
    """
    from ..robust import robustness

    plant = design.plant
    if structure is None and plant.vs is None:
        raise UsageError(f"the design's plant {plant.name!r} has no virtual structure, so "
                         "there is no design model to check; use --sdof")
    # progress=None: the robustness module shows a bar on large grids (on a terminal only)
    return robustness(
        design.controller,
        actuator=plant.actuator,
        uncertainty=uncertainty,
        structure=structure,
        grid=tuple(grid),
        vs=plant.vs,
        progress=None if ctx.progress else False,
    )


def _save_robustness_plot(report, stem) -> list[str]:
    from ..plotting import plot_robustness, save_figure

    return save_figure(plot_robustness(report), stem)


# --------------------------------------------------------------------------- design


def cmd_design(args, ctx):
    """``design``: synthesize on the paper's defaults (or a TOML file and flags), save."""
    from .. import synthesis
    from ..io import save_design

    cfg = config.resolve(args)
    ctx.notes.extend(cfg.notes)
    inp = config.build_inputs(cfg)
    plant = inp.plant
    order_tag = "full" if inp.order is None else f"order{inp.order}"
    name = cfg["output"]["name"] or f"{plant.name}_{order_tag}"
    out = _out_dir(cfg["output"]["out"], cfg.origin.get(("output", "out")) or "output.out")
    target = out / (name if name.endswith(".h5") else f"{name}.h5")
    overwrite = cfg["output"]["overwrite"]
    if target.exists() and not overwrite:
        raise UsageError(f"{target} exists; pass --overwrite (or output.overwrite = true)")

    reqs = {}
    if inp.objective is not None:
        reqs["objective"] = inp.objective
    if inp.constraints:
        reqs["constraints"] = list(inp.constraints)
    if inp.dsp is not None:
        reqs["dsp"] = inp.dsp
    design = synthesis.synthesize(plant, order=inp.order, method=inp.method, seed=inp.seed,
                                  **reqs, **inp.options)
    check = cfg["check"]["enabled"]
    report = None
    if inp.uncertainty is not None and check and design.success and inp.dsp is None:
        report = run_robustness(design, inp.uncertainty, cfg["check"]["grid"], ctx)
    save_design(target, design, robustness=report, overwrite=overwrite)

    lines = design_lines(design, ctx)
    if inp.dsp is not None:
        lines.append(f"  designed for the implementation: {inp.dsp.describe()}; the "
                     "continuous loop's robustness is not the implemented one's: "
                     f"'{PROG} implement FILE' certifies it on the chain")
    if report is not None:
        lines.append("  robustness over the actuator box (eq 10): " + one_line(report.summary()))
    elif inp.uncertainty is None:
        lines.append("  robustness: not checked (Controller 1 plant, no uncertainty; "
                     f"'{PROG} check FILE' checks it over a +-box)")
    elif not check:
        lines.append("  robustness check skipped (--no-check)")
    lines.append(f"saved {target}")
    robust = None if report is None else report.certified
    if not design.success:
        lines.append("FAILED: the closed loop is not stable or gamma is not finite")
    elif robust is False:
        lines.append(f"FAILED: not certified robustly stable over the actuator box on the "
                     f"{report.model}")
    elif disagrees(design):
        lines.append("FAILED: the certified gamma disagrees with the solver's claim (warning "
                     "above); the file is saved for inspection")
    ok = design.success and robust is not False and not disagrees(design)
    payload = {"file": str(target), "design": design_summary(design),
               "robustness": report_json(report, arrays=False) if report is not None else None,
               "robust": robust, "config": cfg.values}
    return (0 if ok else 1), payload, "\n".join(lines)


# --------------------------------------------------------------------------- check / show


def _load(path):
    from ..io import load_archive

    return load_archive(path)


def cmd_check(args, ctx):
    """``check``: robust stability of a saved design over an actuator-error box."""
    from ..io import save_design
    from ..structures import SDOFStructure

    arch = _load(args.file)
    d = arch.design
    unc, source = check_box(d.plant, args.uncertainty_stiffness, args.uncertainty_damping)
    if args.sdof and args.structure:
        raise UsageError("--sdof and --structure exclude each other; allowed: one of them")
    if args.structure:
        from ..io import load_structure

        structure = load_structure(args.structure)
    else:
        structure = SDOFStructure.paper() if args.sdof else None
    report = run_robustness(d, unc, args.grid, ctx, structure)
    files = []
    if args.out:
        out = _out_dir(args.out)
        files += _save_robustness_plot(report, out / f"{Path(args.file).stem}_robustness")
    if args.save:
        save_design(args.file, d, robustness=report,
                    frf=arch.frf if arch.frf is not None else False, overwrite=True)
        files.append(str(args.file))
    fk, fc = unc.fractions_of(d.plant.actuator)
    payload = {"file": str(args.file), "design": design_summary(d),
               "box": {"stiffness_fraction": fk, "damping_fraction": fc,
                       "stiffness": unc.stiffness, "damping": unc.damping, "source": source},
               "robust": report.certified, "robustness": report_json(report),
               "passivity": _passivity_json(report), "verdict": _verdict(report),
               "files": files}
    lines = [*design_lines(d, ctx), "  " + _box_text(unc, d.plant.actuator, source),
             "  " + one_line(report.summary())]
    if getattr(report, "passivity", None) is not None:
        lines.append("  " + one_line(report.passivity.summary()))
    lines.append(f"verdict: {_verdict(report)}")
    lines += [f"wrote {f}" for f in files]
    ok = report.certified or getattr(report, "robust_on_data", False)
    return (0 if ok and d.success else 1), payload, "\n".join(lines)


def _reduction(structure, actuator, controller, erk: float, erc: float) -> dict:
    """Table 2 entry: reduction at the open-loop peak (analysis.peak_reduction)."""
    from ..analysis import peak_reduction

    r = peak_reduction(controller, structure=structure, actuator=actuator.with_errors(erk, erc))
    return {"erk": float(erk), "erc": float(erc), "peak_hz": r.peak_frequency_hz,
            "reduction_db": r.reduction_db if r.stable else None,
            "efficiency_pct": r.efficiency_percent if r.stable else None,
            "stable": r.stable, "band_hz": list(r.band)}


def _structure_name(structure) -> str:
    from ..structures import describe_structure

    return describe_structure(structure)


def cmd_show(args, ctx):
    """``show``: everything a design file holds, and its plots with ``--out``."""
    arch = _load(args.file)
    d = arch.design
    p = d.plant
    rob = arch.robustness
    payload = {
        "file": str(args.file), "schema_version": arch.schema_version,
        "created_utc": arch.created_utc, "versions": arch.versions,
        "design": design_summary(d), "controller": d.controller,
        "plant": {"name": p.name, "states": p.nstates, "actuator": p.actuator,
                  "virtual_structure": p.vs, "uncertainty": p.uncertainty,
                  "Q": p.Q, "R": p.R,
                  "inputs": list(p.system.input_labels),
                  "outputs": list(p.system.output_labels)},
        "settings": d.settings,
        "robust": rob.certified if rob is not None else None,
        "robustness": report_json(rob, arrays=False) if rob is not None else None,
        "frf": None, "files": [],
    }
    lines = [f"{args.file}: schema {arch.schema_version}, written {arch.created_utc} by "
             f"hinf_casadi {arch.versions.get('hinf_casadi', '?')}", *design_lines(d, ctx)]
    if p.actuator is not None:
        lines.append(f"  actuator m0 = {p.actuator.mass} kg, k0 = {p.actuator.stiffness} N/m, "
                     f"c0 = {p.actuator.damping} N s/m")
    if p.vs is not None:
        lines.append(f"  virtual structure mv = {p.vs.mass} kg, kv = {p.vs.stiffness} N/m, "
                     f"cv = {p.vs.damping} N s/m")
    if p.uncertainty is not None:
        lines.append(f"  uncertainty k_e = {p.uncertainty.stiffness:.6g} N/m, "
                     f"c_e = {p.uncertainty.damping:.6g} N s/m")
    if p.Q is not None:
        lines.append(f"  weights Q = {p.Q:g} s^2/m, R = {p.R:g} 1/N")
    K = d.controller
    lines.append(f"  controller: {K.nstates} states, input {list(K.input_labels)} (m/s^2), "
                 f"output {list(K.output_labels)} (N)")
    if rob is not None:
        lines.append("  stored robustness report: " + one_line(rob.summary()))
    if arch.frf is not None:
        where = _structure_name(arch.frf.structure)
        cases = []
        for erk, erc in arch.frf.errors:
            r = _reduction(arch.frf.structure, arch.frf.actuator, d.controller, erk, erc)
            cases.append(r)
            val = ("unstable" if r["reduction_db"] is None
                   else f"{r['reduction_db']:.1f} dB ({r['efficiency_pct']:.1f} %)")
            lines.append(f"  {where}, ErK {100 * erk:+.0f} %, ErC {100 * erc:+.0f} %: "
                         f"1st peak ({r['peak_hz']:.0f} Hz) {val}")
        payload["frf"] = {"structure": where, "cases": cases}
    if args.out:
        from ..plotting import plot_controller_bode, plot_paper_frf, save_figure

        out = _out_dir(args.out)
        stem = Path(args.file).stem
        label = f"{d.method} order {d.order}"
        files = save_figure(plot_controller_bode({label: d}), out / f"{stem}_controller_bode")
        if arch.frf is not None:
            files += save_figure(plot_paper_frf({label: arch.frf}), out / f"{stem}_fig6")
        if rob is not None:
            files += _save_robustness_plot(rob, out / f"{stem}_robustness")
        payload["files"] = files
        lines += [f"wrote {f}" for f in files]
    return 0, payload, "\n".join(lines)


# --------------------------------------------------------------------------- reproduce


def cmd_reproduce(args, ctx):
    """``reproduce``: the paper's Table 2, Fig. 3 and Fig. 6."""
    from ..exceptions import AssumptionError, CertificateError, SynthesisError
    from ..models import ProofMassActuator, VirtualStructure, valid_band
    from ..paper import PAPER_TABLE2
    from ..structures import SDOFStructure

    what = set(args.what or ("table2", "fig3", "fig6"))
    out = _out_dir(args.out)
    act, vs, sdof = ProofMassActuator.paper(), VirtualStructure.paper(), SDOFStructure.paper()
    files: list[str] = []
    payload: dict = {"files": files}
    lines: list[str] = []
    code = 0
    if "fig3" in what:
        from ..paper import plot_transmissibility
        from ..plotting import save_figure

        f_lo, f_hi = valid_band(act, vs)
        files += save_figure(plot_transmissibility(act, vs), out / "fig3")
        payload["fig3"] = {"valid_band_hz": [f_lo, f_hi], "paper_band_hz": [20.6, 4.03e4]}
        lines.append(f"Fig. 3: eq (9) holds for {f_lo:.2f} Hz - {f_hi / 1e3:.2f} kHz "
                     "(paper, read off the plot: 20.6 Hz - 40.3 kHz)")
    if what & {"table2", "fig6"}:
        from .. import synthesis
        from ..paper import paper_frf
        from ..plant import generalized_plant
        from ..uncertainty import ActuatorUncertainty

        plants = {"Controller 1": generalized_plant(act, vs, None),
                  "Controller 2": generalized_plant(act, vs,
                                                    ActuatorUncertainty.fraction(act, 0.5, 0.5))}
        designs, frfs, failures = {}, {}, {}
        for name in _progress(ctx, list(plants), "designing"):
            try:
                designs[name] = synthesis.synthesize(plants[name])
            except (SynthesisError, AssumptionError, CertificateError) as exc:
                failures[name] = one_line(exc)
                continue
            if "fig6" in what:
                frfs[name] = paper_frf(
                    designs[name].controller, actuator=act, structure=sdof,
                    errors=[(r["erk"], r["erc"]) for r in PAPER_TABLE2],
                    frequency_hz=np.logspace(1, np.log10(2000.0), 3001))
        payload["designs"] = {k: design_summary(v) for k, v in designs.items()}
        payload["failures"] = failures
        for name, d in designs.items():
            lines += [f"{name}: {one_line(line)}" for line in design_lines(d, ctx)]
            if disagrees(d):
                code = 1
        for name, msg in failures.items():
            lines.append(f"{name}: synthesis FAILED: {msg}")
        if failures:
            code = 1
        if "table2" in what:
            rows = []
            for ref in PAPER_TABLE2:
                row = {"erk": ref["erk"], "erc": ref["erc"]}
                for j, name in enumerate(plants, start=1):
                    r = (_reduction(sdof, act, designs[name].controller, ref["erk"], ref["erc"])
                         if name in designs else None)
                    row[f"controller{j}"] = r
                    row[f"paper_controller{j}_db"] = ref[f"controller{j}_db"]
                rows.append(row)
            payload["table2"] = rows
            lines.append(_table2_text(rows))
        if "fig6" in what and frfs:
            from ..plotting import plot_paper_frf, save_figure

            files += save_figure(plot_paper_frf(frfs), out / "fig6")
    lines += [f"wrote {f}" for f in files]
    return code, payload, "\n".join(lines)


def _table2_text(rows) -> str:
    def cell(r):
        if r is None:
            return "failed"
        if r["reduction_db"] is None:
            return "unstable"
        return f"{r['reduction_db']:6.1f} dB {r['efficiency_pct']:5.1f} %"

    def paper(x):
        return "unstable" if x is None else f"{x:6.1f} dB"

    def pct(x):
        return f"{100 * x:+.0f}%" if x else "0%"

    head = ("Table 2 (1st peak, SDOF object of Section 4.1): reduction and efficiency\n"
            f"  {'ErK':>5} {'ErC':>5} | {'Controller 1':>18} {'(paper)':>9} | "
            f"{'Controller 2':>18} {'(paper)':>9}")
    body = [f"  {pct(r['erk']):>5} {pct(r['erc']):>5} | {cell(r['controller1']):>18} "
            f"{paper(r['paper_controller1_db']):>9} | {cell(r['controller2']):>18} "
            f"{paper(r['paper_controller2_db']):>9}" for r in rows]
    return "\n".join([head, *body])


# --------------------------------------------------------------------------- bench


def cmd_bench(args, ctx):
    """``bench``: the full-order vs reduced-order benchmark (:mod:`hinf_casadi.paper.benchmark`)."""
    from ..paper import benchmark

    benchmark.validate_args(args)
    code, result, text, files = benchmark.execute(args, command=[PROG, *ctx.argv],
                                                  progress=ctx.progress)
    payload = {"result": result, "files": {k: str(f) for k, f in files.items()}}
    wrote = ", ".join(str(f) for f in files.values())
    return code, payload, f"{text}\n\nwrote {wrote}"
