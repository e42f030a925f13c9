"""The ``hinf-casadi`` command line.

Commands::

    hinf-casadi design     [--config FILE.toml] [parameter flags] [--out DIR]
    hinf-casadi check      FILE [--grid NK NC] [--uncertainty-stiffness FRAC]
                                [--uncertainty-damping FRAC] [--sdof] [--save]
    hinf-casadi reproduce  [--what table2 fig3 fig6] [--out DIR]
    hinf-casadi bench      [--quick] [benchmark flags] [--out DIR]
    hinf-casadi show       FILE [--out DIR]
    hinf-casadi implement  FILE [--fs HZ] [--delay N] [--lpf ORDER,CUTOFF] [--sweep] ...
    hinf-casadi sweep      SPEC.toml [--workers N] [--scheduler ADDRESS] [--out DIR]

Every command accepts ``--json`` (one JSON object on stdout, non-finite
numbers written as the strings ``"inf"``, ``"-inf"``, ``"nan"``) and
``--debug`` (tracebacks). Relative ``--out`` folders, and the defaults
``out/`` (design, reproduce) and ``bench_results/`` (bench), are taken
relative to the current folder.

Exit codes: 0 success; 1 a design or check that failed (synthesis error, not
stable, a design with warnings, not robustly stable over the actuator box of
eq (10)); 2 usage or input errors (bad flags, bad TOML, bad parameter values,
unreadable design file), reported as one line on stderr. Warnings raised
while a command runs are reported as one-line ``warning:`` messages on
stderr (and in the JSON object's ``warnings``).

Progress bars (stderr) are shown on long work only when stderr is a terminal
and ``--json`` is not given.

Modules: :mod:`.config` (the ``design`` settings), :mod:`.commands` (the
commands), :mod:`.implement` (the DSP implementation), :mod:`.sweep` (design
sweeps); strict JSON comes from :mod:`hinf_casadi.io.jsonfmt`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings

from .. import exceptions
from .._jsonfmt import to_json
from . import commands
from .commands import PROG, Context, one_line
from .config import UsageError
from .implement import add_parser as add_implement
from .sweep import add_parser as add_sweep

__all__ = ["main", "build_parser", "UsageError"]

#: exit codes
OK, FAILED, USAGE = 0, 1, 2

#: exceptions reported as input errors (exit 2) and as failed work (exit 1)
_INPUT_ERRORS = (UsageError, exceptions.ParameterError, exceptions.AssumptionError,
                 exceptions.ArchiveError, TypeError, FileNotFoundError)
_FAILURES = (exceptions.SynthesisError, exceptions.CertificateError)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single line and exit code 2."""

    def error(self, message):  # noqa: D102  (argparse API)
        raise UsageError(f"{message} (see '{self.prog} --help')")


# --------------------------------------------------------------------------- parser


def _add_design(sub, common):
    p = sub.add_parser("design", parents=[common], help="design a controller (paper defaults)",
                       description="Design an H-infinity controller on the paper's defaults "
                       "(Table 1, +-50 % actuator errors, Q = 0.32, R = 1.4e4); every "
                       "parameter can be set by a flag or a TOML file (flags win).")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file with sections [actuator], "
                   "[virtual_structure], [uncertainty], [weights], [synthesis], [check], "
                   "[output] (keys as in hinf_casadi.cli.config)")
    g = p.add_argument_group("models (SI units)")
    g.add_argument("--actuator-mass", type=float, metavar="KG", help="m_0 (default 0.2013)")
    g.add_argument("--actuator-stiffness", type=float, metavar="N/M", help="k_0 (default 3518)")
    g.add_argument("--actuator-damping", type=float, metavar="NS/M",
                   help="c_0 (default 1.186)")
    g.add_argument("--vs-mass", type=float, metavar="KG", help="m_v (default 1e-5)")
    g.add_argument("--vs-stiffness", type=float, metavar="N/M", help="k_v (default 7e5)")
    g.add_argument("--vs-damping", type=float, metavar="NS/M", help="c_v (default 0)")
    _add_box_flags(g, "0.5; TOML uncertainty.stiffness_fraction",
                   "0.5; TOML uncertainty.damping_fraction")
    g.add_argument("--no-uncertainty", action="store_true",
                   help="Controller 1 plant (no uncertainty channels)")
    g = p.add_argument_group("synthesis")
    g.add_argument("--Q", "-Q", type=float, help="weight on y' in s^2/m (default 0.32)")
    g.add_argument("--R", "-R", type=float, help="weight on u in 1/N (default 1.4e4)")
    g.add_argument("--order", metavar="K",
                   help="controller order: 'full' (default) or an integer in [0, plant order]")
    g.add_argument("--method", help="full order: 'auto' (default: Riccati when A1-A4 hold, "
                   "else LMI), 'riccati' or 'lmi'; with an integer --order: 'auto' or "
                   "'casadi' (the fixed-order CasADi/IPOPT NLP)")
    g.add_argument("--seed", type=int, help="random seed of fixed-order restarts (default 0)")
    g.add_argument("--grid", type=int, nargs=2, metavar=("NK", "NC"),
                   help="robustness grid over (Delta_k, Delta_c) (default 41 41)")
    g.add_argument("--no-check", action="store_true", help="skip the robustness check")
    g = p.add_argument_group("requirements (with an integer --order; each is re-checked exactly "
                             "after the solve)")
    g.add_argument("--objective", choices=("hinf", "added-damping"),
                   help="what the NLP optimizes: 'hinf' (gamma of eqs 15-18, default) or "
                        "'added-damping' (the worst-case Re Z_a over --band and the box, N s/m)")
    g.add_argument("--band", type=float, nargs=2, metavar=("F1", "F2"),
                   help="band of the added damping in Hz (default 100 1000)")
    g.add_argument("--robust-stability", type=float, nargs="?", const=1.0, metavar="MARGIN",
                   help="require alpha* >= MARGIN on the design model (default 1: the box)")
    g.add_argument("--passivity", type=float, nargs="?", const=1.0, metavar="MARGIN",
                   help="require beta* >= MARGIN (1: stable on every passive structure over "
                        "the box)")
    g.add_argument("--min-added-damping", type=float, metavar="NS/M",
                   help="require a worst-case added damping >= NS/M over --band")
    g.add_argument("--max-pole-hz", type=float, metavar="HZ",
                   help="require every controller pole below HZ (e.g. for a DSP)")
    g.add_argument("--strictly-proper", action="store_true",
                   help="require D_K = 0 (no feed-through)")
    g.add_argument("--structure-damping", type=float, metavar="NS/M",
                   help="passivity floor: the structure brings NS/M of driving-point damping "
                        "(above --damping-above), the deficit the design may have there")
    g.add_argument("--damping-above", type=float, metavar="HZ",
                   help="where --structure-damping applies (default: every frequency; below "
                        "it Re Z_a >= -0.5 N s/m)")
    g = p.add_argument_group("design for the implementation (see hinf_casadi.Sampled)")
    g.add_argument("--dsp", dest="dsp_enabled", action="store_true",
                   help="design for the DSP chain ([dsp] of the TOML file, these flags)")
    g.add_argument("--fs", type=float, metavar="HZ", help="DSP sample rate (default 10000)")
    g.add_argument("--delay-samples", type=int, metavar="N",
                   help="computation delay in samples (default 1)")
    g.add_argument("--antialias-order", type=int, metavar="N",
                   help="Butterworth order (default 4; 0: no filter)")
    g.add_argument("--antialias-cutoff", type=float, metavar="HZ",
                   help="Butterworth cutoff (default fs/4)")
    g = p.add_argument_group("output")
    g.add_argument("--out", metavar="DIR", help="output directory (default ./out)")
    g.add_argument("--name", help="file name stem (default <plant>_<full|orderK>)")
    g.add_argument("--overwrite", action="store_true", help="replace an existing file")
    p.set_defaults(func=commands.cmd_design)


def _add_box_flags(group, default_k, default_c):
    group.add_argument("--uncertainty-stiffness", type=float, metavar="FRAC",
                       help=f"k_e / k_0 of eq (10), a fraction in [0, 1) ({default_k})")
    group.add_argument("--uncertainty-damping", type=float, metavar="FRAC",
                       help=f"c_e / c_0 of eq (10), a fraction in [0, 1) ({default_c})")


def _add_check(sub, common):
    p = sub.add_parser("check", parents=[common], help="robustness report of a saved design",
                       description="Robust stability of a saved design over the actuator "
                       "error box of eq (10): the box of the design's plant, or the one the "
                       "flags give (+-50 % for a plant without uncertainty, e.g. Controller "
                       "1). Exit 1 if it is not certified robustly stable.")
    p.add_argument("file", help="design file (.h5)")
    p.add_argument("--grid", type=int, nargs=2, default=(41, 41), metavar=("NK", "NC"),
                   help="grid over (Delta_k, Delta_c) (default 41 41)")
    _add_box_flags(p, "default: the plant's, else 0.5", "default: the plant's, else 0.5")
    p.add_argument("--sdof", action="store_true",
                   help="check the actuator on the paper's SDOF object (Section 4.1) instead "
                   "of the design model, with the peak-reduction map")
    p.add_argument("--structure", metavar="FILE",
                   help="check on a structure of your own: a measured FRF (.csv, .uff/.unv, "
                   ".h5; force -> acceleration at the actuator point) or a state-space .h5")
    p.add_argument("--save", action="store_true", help="store the report in the design file")
    p.add_argument("--out", metavar="DIR", help="write the robustness heat-map (PNG, PDF)")
    p.set_defaults(func=commands.cmd_check)


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of the ``hinf-casadi`` command (see the module docstring).

    Returns
    -------
    argparse.ArgumentParser
    """
    from ..paper.benchmark import add_arguments as add_bench_arguments

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--json", action="store_true", help="machine-readable JSON on stdout")
    common.add_argument("--debug", action="store_true", help="show tracebacks on errors")

    parser = _Parser(prog=PROG, description="Model-free robust H-infinity vibration control "
                     "with a virtual controlled object (design, check, reproduce the paper).")
    parser.add_argument("--debug", dest="debug_global", action="store_true",
                        help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_design(sub, common)
    _add_check(sub, common)

    p = sub.add_parser("reproduce", parents=[common], help="Table 2, Fig. 3, Fig. 6 of the paper")
    p.add_argument("--what", nargs="+", choices=("table2", "fig3", "fig6"),
                   help="what to reproduce (default all)")
    p.add_argument("--out", metavar="DIR", default="out", help="output directory (default ./out)")
    p.set_defaults(func=commands.cmd_reproduce)

    p = sub.add_parser("bench", parents=[common], help="full-order vs reduced-order benchmark",
                       description="The full-order vs balanced-truncation vs fixed-order "
                       "benchmark (hinf_casadi.paper.benchmark; the same flags as "
                       "benchmarks/full_vs_reduced.py).")
    add_bench_arguments(p, default_out="bench_results", json_flag=False)
    p.set_defaults(func=commands.cmd_bench)

    p = sub.add_parser("show", parents=[common], help="summary of a saved design")
    p.add_argument("file", help="design file (.h5)")
    p.add_argument("--out", metavar="DIR", help="write the controller Bode plot and Fig. 6")
    p.set_defaults(func=commands.cmd_show)
    add_implement(sub, parents=[common])
    add_sweep(sub, parents=[common])
    return parser


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    """Entry point of the ``hinf-casadi`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code: 0 success, 1 design/check failed, 2 usage or input error.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    want_json = "--json" in argv
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        return _fail(USAGE, exc, want_json, "usage error")
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    if args.command is None:
        return _fail(USAGE, f"a command is required: design, check, reproduce, bench, show, "
                            f"implement or sweep (see '{PROG} --help')", want_json, "usage error")
    debug = bool(args.debug or args.debug_global)
    ctx = Context(json=args.json, debug=debug, progress=not args.json and sys.stderr.isatty(),
                  argv=argv)
    try:
        with warnings.catch_warnings(record=True) as caught:
            _warning_filters()
            try:
                code, payload, text = args.func(args, ctx)
            finally:
                ctx.notes += [str(w.message) for w in caught]
    except KeyboardInterrupt:
        if debug:
            raise
        return _fail(130, "interrupted", args.json, "interrupted", args.command, ctx)
    except _INPUT_ERRORS as exc:
        if debug:
            raise
        return _fail(USAGE, exc, args.json, type(exc).__name__, args.command, ctx)
    except _FAILURES as exc:
        if debug:
            raise
        status = getattr(exc, "status", "")
        msg = f"{exc} (solver status: {status})" if status else exc
        return _fail(FAILED, msg, args.json, type(exc).__name__, args.command, ctx)
    except Exception as exc:
        if debug:
            raise
        return _fail(FAILED, f"unexpected {type(exc).__name__}: {exc} (run with --debug for "
                             "the traceback)", args.json, type(exc).__name__, args.command, ctx)
    notes = _print_notes(args.command, ctx)
    try:
        if args.json:
            doc = {"command": args.command, "ok": code == OK, "exit_code": code,
                   "warnings": notes, **to_json(payload)}
            print(json.dumps(doc, indent=2, allow_nan=False))
        elif text:
            print(text)
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into `head`: the reader left, not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return code


def _warning_filters() -> None:
    """Inside ``catch_warnings``: record our warnings (each time), drop others' deprecations."""
    warnings.simplefilter("ignore", DeprecationWarning)
    warnings.simplefilter("ignore", PendingDeprecationWarning)
    # a deprecated hinf_casadi name used by the CLI itself is worth reporting
    warnings.filterwarnings("always", category=DeprecationWarning, module=r"hinf_casadi\b")
    warnings.simplefilter("always", exceptions.HinfCasadiWarning)


def _print_notes(command, ctx) -> list[str]:
    """Print each new note once as ``hinf-casadi CMD: warning: ...``; return them.

    Notes that repeat one the command's output already holds (``ctx.reported``,
    a design's warnings) are left out.
    """
    seen: list[str] = []
    for note in ctx.notes:
        line = one_line(note)
        if any(one_line(r) in line for r in ctx.reported if r):
            continue
        if line and line not in seen:
            seen.append(line)
            print(f"{PROG} {command}: warning: {line}", file=sys.stderr)
    return seen


def _fail(code: int, msg, as_json: bool, kind: str, command: str | None = None,
          ctx: Context | None = None) -> int:
    notes = _print_notes(command, ctx) if ctx is not None else []
    line = one_line(msg)
    where = f"{PROG} {command}" if command else PROG
    print(f"{where}: error: {line}", file=sys.stderr)
    if as_json:
        print(json.dumps({"command": command, "ok": False, "exit_code": code,
                          "error": line, "error_type": kind, "warnings": notes},
                         allow_nan=False))
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
