"""The ``hinf-casadi implement`` command: a saved design on a DSP.

::

    hinf-casadi implement FILE [--fs 10000] [--delay 1] [--lpf 4,2000 | 4,fs/4 | none]
                               [--method tustin] [--prewarp HZ] [--sdof]
                               [--structure-damping NS_PER_M] [--floor-above HZ]
                               [--floor-below NS_PER_M] [--quantize q15] [--fast-modes residualize]
                               [--header OUT.h] [--export-json OUT.json] [--overwrite]
                               [--no-simulate]
    hinf-casadi implement FILE --sweep [--fs-min 2000] [--fs-max 100000] [--points 25]
                               [--out DIR]

Prints the verdict of the controller as implemented (the sampled-passivity
certificate: "stable on every passive structure whose driving-point damping is at
least d(f)", with the floor of ``--structure-damping``), alpha* of the sampled loop
(with ``--sdof`` on the paper's SDOF object of Section 4.1, the verdict; else on the
design model, for information), beta* (continuous time), the reduction
at the SDOF peak and the losses against continuous time; with ``--sweep`` a
table over fs, the lowest fs that keeps alpha* >= 1 and, with ``--out``, the
plot of alpha* against fs. Exit code 0 when the sampled loop is certified
(alpha* >= 1) and no quantized realization loses stability, 1 otherwise.

Register with ``add_parser(subparsers, parents=[common])``; the command
function follows the CLI's convention ``func(args, ctx) -> (code, payload, text)``
(``ctx`` may be None).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from .._jsonfmt import to_json

__all__ = ["add_parser", "cmd_implement", "parse_lpf"]

#: the box used when the design's plant has no uncertainty (as ``hinf-casadi check``)
DEFAULT_BOX = 0.5


def add_parser(subparsers, parents=()):
    """Add the ``implement`` sub-command to an argparse ``subparsers`` object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers()``.
    parents : sequence of argparse.ArgumentParser
        Parent parsers (e.g. the common ``--json``/``--debug`` flags).

    Returns
    -------
    argparse.ArgumentParser
        The new sub-parser (its ``func`` default is :func:`cmd_implement`).
    """
    from ..sampling import FAST_MODE_POLICIES, METHODS

    p = subparsers.add_parser(
        "implement", parents=list(parents), help="the design on a DSP: sampled-loop certificate",
        description="Discretize a saved design for a DSP at --fs, certify the sampled loop "
        "(ADC, delay, discrete K, ZOH, analog low-pass) over the actuator box of eq (10), "
        "report the losses against continuous time and export the coefficients.")
    p.add_argument("file", help="design file (.h5)")
    p.add_argument("--fs", type=float, default=None, metavar="HZ",
                   help="sample rate in Hz (default: the design's chain, else 10000)")
    p.add_argument("--delay", type=int, default=None, metavar="N",
                   help="samples between the ADC sample and the DAC update (default: the "
                   "design's chain, else 1)")
    p.add_argument("--lpf", default=None, metavar="ORDER,CUTOFF",
                   help="analog Butterworth: order and cutoff in Hz or as fs/N, or 'none' "
                   "(default: the design's chain, else 4,fs/4)")
    p.add_argument("--method", choices=METHODS, default=None,
                   help="discretization (default: the design's chain, else tustin)")
    p.add_argument("--prewarp", type=float, metavar="HZ", help="Tustin prewarping frequency")
    p.add_argument("--sdof", action="store_true",
                   help="certify on the paper's SDOF object (Section 4.1) instead of the "
                   "design model")
    p.add_argument("--structure", metavar="FILE",
                   help="a structure of your own: a state-space .h5 (alpha* of the exact "
                   "sampled loop) or a measured FRF (.csv, .uff/.unv, .h5: its driving-point "
                   "damping is checked against the deficit d(f))")
    p.add_argument("--phase-error", type=float, default=None, metavar="DEG",
                   help="phase accuracy of a measured FRF (degrees) for the deficit check")
    p.add_argument("--structure-damping", type=float, default=None, metavar="NS_PER_M",
                   help="the floor of the sampled-passivity verdict: driving-point damping "
                   "(N s/m) the structure brings (default: the design's floor, else 0)")
    p.add_argument("--floor-above", type=float, metavar="HZ",
                   help="the floor applies above this frequency only (default: everywhere)")
    p.add_argument("--floor-below", type=float, metavar="NS_PER_M",
                   help="damping (N s/m) assumed below --floor-above (default: 0.5, the "
                   "tolerance of a chain design's floor rows, when the floor comes from the "
                   "design; else 0)")
    p.add_argument("--quantize", action="append", choices=("q15", "q31"),
                   help="also report fixed-point coefficients (repeatable)")
    p.add_argument("--fast-modes", choices=FAST_MODE_POLICIES, default=None,
                   help="controller poles above fs/2 (default: the design's chain, else "
                   "residualize)")
    p.add_argument("--no-simulate", action="store_true",
                   help="skip the time-simulation cross-check at the nine box points")
    p.add_argument("--header", metavar="FILE.h", help="write the C header")
    p.add_argument("--export-json", metavar="FILE.json", help="write the implementation as JSON")
    p.add_argument("--overwrite", action="store_true", help="replace existing export files")
    p.add_argument("--force", action="store_true",
                   help="write the C header even when the float32 coefficients or the nominal "
                   "sampled loop are unstable (marked in the header)")
    p.add_argument("--sweep", action="store_true", help="table of alpha* over fs")
    p.add_argument("--fs-min", type=float, default=2000.0, metavar="HZ",
                   help="sweep: lowest fs (default 2000)")
    p.add_argument("--fs-max", type=float, default=100000.0, metavar="HZ",
                   help="sweep: highest fs (default 100000)")
    p.add_argument("--points", type=int, default=25, help="sweep: number of fs (log-spaced)")
    p.add_argument("--out", metavar="DIR", help="sweep: write the plot of alpha* against fs")
    p.set_defaults(func=cmd_implement)
    return p


def parse_lpf(text: str):
    """``--lpf`` as a Butterworth: ``"4,2000"`` (Hz), ``"4,fs/4"``, ``"none"``.

    Parameters
    ----------
    text : str

    Returns
    -------
    Butterworth or None

    Raises
    ------
    ParameterError
        Not of those forms.
    """
    from ..dsp import Butterworth
    from ..exceptions import ParameterError

    t = str(text).strip().lower()
    if t in ("none", "off", "0"):
        return None
    m = re.fullmatch(r"\s*(\d+)\s*,\s*(?:fs\s*/\s*([0-9.]+)|([0-9.eE+-]+))\s*", t)
    if not m:
        raise ParameterError(f"--lpf {text!r}; allowed: ORDER,CUTOFF_HZ (e.g. 4,2000), "
                             "ORDER,fs/N (e.g. 4,fs/4) or none")
    order = int(m.group(1))
    if m.group(2) is not None:
        div = float(m.group(2))
        if not div > 2:
            raise ParameterError(f"--lpf {text!r}: fs/{m.group(2)}; allowed: fs/N with N > 2 "
                                 "(a cutoff below fs/2)")
        return Butterworth(order, cutoff_fraction=1.0 / div)
    return Butterworth(order, cutoff_hz=float(m.group(3)))


def _box(plant):
    from ..exceptions import ParameterError
    from ..uncertainty import ActuatorUncertainty

    if plant.actuator is None:
        raise ParameterError(f"the design's plant {plant.name!r} has no actuator model; there "
                             "is no actuator box (eq 10) to certify")
    if plant.uncertainty is not None:
        return plant.uncertainty, "the design's plant"
    return (ActuatorUncertainty.fraction(plant.actuator, DEFAULT_BOX, DEFAULT_BOX),
            "default +-50 %: the design's plant has no uncertainty")


def cmd_implement(args, ctx=None):
    """``implement``: certify a saved design on a DSP, export it, or sweep fs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed by the parser of :func:`add_parser`.
    ctx : object, optional
        The CLI context (unused except for ``ctx.notes``, which receives nothing:
        warnings are issued as HinfCasadiWarnings and reported by the CLI).

    Returns
    -------
    (int, dict, str)
        Exit code (0 certified, 1 not), JSON payload, text.
    """
    import numpy as np

    from ..dsp import implement, sweep_fs
    from ..exceptions import ParameterError
    from ..io import load_archive
    from ..structures import SDOFStructure

    arch = load_archive(args.file)
    d = arch.design
    unc, source = _box(d.plant)
    chain = getattr(d, "dsp", None)
    if chain is None or args.sweep:
        # no chain stored (or a sweep over fs): the flags' documented defaults
        args.fs = 10000.0 if args.fs is None else args.fs
        args.delay = 1 if args.delay is None else args.delay
        args.lpf = "4,fs/4" if args.lpf is None else args.lpf
        args.method = "tustin" if args.method is None else args.method
        args.fast_modes = "residualize" if args.fast_modes is None else args.fast_modes
    if args.sdof and args.structure:
        raise ParameterError("--sdof and --structure exclude each other; allowed: one of them")
    measured = None
    if args.structure:
        from ..io import load_structure

        structure = load_structure(args.structure)
        if not structure.has_model:   # no state space: the deficit check instead of alpha*
            measured, structure = structure, None
    else:
        structure = SDOFStructure.paper() if args.sdof else None
    # only the flags given override the design's chain (implement() warns about each)
    chain_args = {k: val for k, val in (("delay_samples", args.delay), ("method", args.method),
                                        ("fast_modes", args.fast_modes)) if val is not None}
    if args.lpf is not None:
        chain_args["antialias"] = parse_lpf(args.lpf)
    if args.delay is None:
        args.delay = chain.delay_samples
    filt = chain_args.get("antialias", chain.antialias if chain is not None else None)
    common = dict(structure=structure, actuator=d.plant.actuator, uncertainty=unc,
                  vs=d.plant.vs, **chain_args)
    if args.sweep:
        if not (args.fs_min > 0 and args.fs_max > args.fs_min):
            raise ParameterError(f"--fs-min {args.fs_min:g} --fs-max {args.fs_max:g}; allowed: "
                                 "0 < fs-min < fs-max (Hz)")
        if args.points < 2:
            raise ParameterError(f"--points {args.points}; allowed: >= 2")
        fs = np.geomspace(args.fs_min, args.fs_max, args.points)
        sw = sweep_fs(d, fs, **common)
        files = []
        if args.out:
            from ..plotting import plot_margin_vs_fs, save_figure

            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            files = save_figure(plot_margin_vs_fs({f"{d.method} order {d.order}": sw}),
                                out / f"{Path(args.file).stem}_margin_vs_fs")
        ftext = "no filter" if filt is None else filt.describe()
        text = "\n".join([f"{args.file}: {d.summary()}", f"box: from {source}",
                          f"alpha* of the sampled loop on the {sw.model} (delay "
                          f"{args.delay} sample(s), {ftext}); continuous time "
                          f"{sw.margin_continuous:.6g}",
                          sw.table(), *[f"wrote {f}" for f in files]])
        payload = {"file": str(args.file), "model": sw.model, "fs_hz": sw.fs,
                   "margin": sw.margin, "margin_estimate": sw.margin_estimate,
                   "reduction_db": sw.reduction_db, "margin_continuous": sw.margin_continuous,
                   "lowest_fs_hz": sw.lowest_fs_hz, "files": files}
        return (0 if math.isfinite(sw.lowest_fs_hz) else 1), to_json(payload), text

    if args.prewarp is not None:
        common["prewarp_hz"] = args.prewarp
    impl = implement(d, args.fs, quantize=args.quantize, simulate=not args.no_simulate,
                     structure_damping_ns_per_m=args.structure_damping,
                     floor_above_hz=args.floor_above, floor_below_ns_per_m=args.floor_below,
                     **common)
    from ..robust.passivity import passivity

    beta = passivity(impl.continuous_controller, actuator=d.plant.actuator, uncertainty=unc).margin
    from ..exceptions import CertificateError

    files, refused = [], []
    if args.header:
        try:
            files.append(impl.to_c_header(args.header, overwrite=args.overwrite,
                                          force=args.force))
        except CertificateError as exc:
            refused.append(f"C header not written: {exc}")
    if args.export_json:
        files.append(impl.to_json(args.export_json, overwrite=args.overwrite))
    lost = [q.format for q in impl.quantization.values() if q.lost_stability]
    lines = [f"{args.file}: {d.summary()}", f"box: from {source}", impl.summary(),
             f"  beta* (passivity, continuous time, the DSP not included) = {beta:.6g}"]
    verdict = ("certified" if impl.certified else "NOT certified") + \
        f" on a DSP at {impl.fs:g} Hz" + (f" ({impl.model})" if impl.structure is not None
                                          else " (as implemented, model-free)")
    if lost:
        verdict += "; quantized coefficients lose stability: " + ", ".join(lost)
    lines.append(f"as implemented: {impl.passivity.verdict()}")
    check = None
    if measured is not None:
        check = impl.passivity.check(measured, phase_error_deg=args.phase_error)
        lines.append(f"measured structure {args.structure}: {check.summary()}")
    lines.append(f"verdict: {verdict}")
    lines += [f"wrote {f}" for f in files] + refused
    from ..dsp.export import json_document

    pas = impl.passivity
    payload = {"file": str(args.file), "implementation": json_document(impl), "beta": beta,
               "certified": impl.certified, "verdict": impl.verdict(),
               "max_deficit_ns_per_m": pas.max_deficit_ns_per_m(),
               "beta_star_s": pas.margin, "files": files, "refused": refused}
    if check is not None:
        payload["structure_check"] = check.to_dict(arrays=False)
    ok = impl.certified or (check is not None and check.meets)
    code = 0 if ok and not lost and not refused else 1
    return code, to_json(payload), "\n".join(lines)

