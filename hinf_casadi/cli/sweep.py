"""The ``hinf-casadi sweep SPEC.toml [--workers N] [--scheduler ADDRESS]`` command.

Register it in the command line's parser with :func:`add_parser` (it sets
``func=cmd_sweep``); :func:`cmd_sweep` returns ``(exit_code, payload, text)``
like the other commands and raises :class:`~hinf_casadi.ParameterError` for
bad input (exit code 2).

The spec file (TOML; relative paths in it are relative to its folder)::

    [sweep]                      # all optional
    seed = 0
    executor = "processes"       # "serial" (default) or "processes"
    workers = 2                  # processes (default: all cores)
    checkpoint = "study.ckpt"    # stream rows here; rerun to resume
    out = "study_out"            # rows.csv, front.csv, pareto.png/.pdf
    batch_size = 4

    [axes]                       # names as hinf_casadi.sweeps.AXES
    order = [1, 2, 4]            # "full" for full order
    Q = [0.16, 0.32, 0.64]
    "vs_mass,vs_stiffness" = [[1e-5, 7e5], [2e-5, 1.4e6]]   # zipped

    [base]                       # fixed inputs; [base.options]: synthesize options
    R = 1.4e4

    [objective]                  # optional: a requirement by name and its arguments
    name = "AddedDamping"
    band_hz = [100, 1000]

    [[constraints]]              # optional, repeated
    name = "Passivity"
    margin = 1.0

    [checks]                     # hinf_casadi.SweepChecks fields
    survey = 20
    errors = [[0, 0], [0.5, -0.5]]

    [pareto]
    objectives = ["max:min_added_damping", "max:alpha_sdof", "min:design_order"]
    bounds = { alpha_sdof = [1.0, inf] }
    plot = ["alpha_sdof", "min_added_damping"]   # x, y of pareto.png
    reference = true             # mark the paper's Controller 2 (same checks)

``--workers N`` runs on N local processes (1: serial), ``--scheduler
tcp://HOST:8786`` on a Dask cluster (see :mod:`hinf_casadi.sweeps`:
``dask scheduler`` and ``dask worker ... --nthreads 1``), ``--checkpoint`` and
``--out`` (relative to the current folder) override the file. Exit code 0 when
at least one design is ``ok``, 1 when none is, 2 for bad input.
"""

from __future__ import annotations

import csv
import io
import math
import os

from ..exceptions import ParameterError

__all__ = ["add_parser", "cmd_sweep", "load_spec"]

_SECTIONS = ("sweep", "axes", "base", "objective", "constraints", "checks", "pareto")
_SWEEP_KEYS = ("seed", "executor", "workers", "checkpoint", "out", "batch_size")
_PARETO_KEYS = ("objectives", "bounds", "plot", "reference")
_DEFAULT_OBJECTIVES = ("max:min_added_damping", "max:alpha_sdof", "min:design_order")


def add_parser(subparsers, parents=()):
    """Add the ``sweep`` command (arguments and return as :func:`.implement.add_parser`).

    The new sub-parser's ``func`` default is :func:`cmd_sweep`.
    """
    p = subparsers.add_parser(
        "sweep", parents=list(parents), help="design-space sweep and Pareto front",
        description="Design and check every point of a grid of design inputs (a TOML spec: "
        "[sweep], [axes], [base], [objective], [[constraints]], [checks], [pareto]; see "
        "hinf_casadi.cli.sweep), locally or on a Dask cluster, with a resumable checkpoint.")
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep spec")
    p.add_argument("--workers", type=int, metavar="N",
                   help="run on N local processes (1: serial; default: the spec's, else serial)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster, e.g. tcp://HOST:8786 (pip install "
                   "hinf_casadi[dask]; workers started with --nthreads 1)")
    p.add_argument("--checkpoint", metavar="DIR", help="checkpoint folder (overrides the spec)")
    p.add_argument("--out", metavar="DIR", help="output folder (overrides the spec)")
    p.set_defaults(func=cmd_sweep)
    return p


def _toml(path: str) -> dict:
    try:
        import tomllib
    except ImportError:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML ({exc})") from None


def _requirement(where: str, table):
    from ..structures import SDOFStructure
    from ..synthesis import requirements as rq

    if not isinstance(table, dict) or "name" not in table:
        raise ParameterError(f"{where}: allowed: a table with name = \"Passivity\" (or Hinf, "
                             "RobustStability, AddedDamping, MaxPoleFrequency, StrictlyProper) "
                             "and its arguments")
    kw = dict(table)
    name = kw.pop("name")
    classes = {c: getattr(rq, c) for c in ("Hinf", "RobustStability", "Passivity",
                                           "AddedDamping", "MaxPoleFrequency",
                                           "StrictlyProper")}
    if name not in classes:
        raise ParameterError(f"{where}.name = {name!r}; allowed: {sorted(classes)}")
    if kw.get("structure") == "sdof":
        kw["structure"] = SDOFStructure.paper()
    if "band_hz" in kw:
        kw["band_hz"] = tuple(kw["band_hz"])
    try:
        return classes[name](**kw)
    except TypeError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def load_spec(path) -> dict:
    """Read and check a sweep spec file: the keyword arguments of ``hc.sweep`` and the rest.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.

    Returns
    -------
    dict
        ``{"sweep": kwargs of hc.sweep, "pareto": {...}, "out": str or None,
        "executor": str or None, "workers": int or None}``.

    Raises
    ------
    ParameterError
        Unknown sections or keys, bad values (the message names the file and key).
    """
    from ..sweeps import SweepChecks

    path = os.fspath(path)
    doc = _toml(path)
    here = os.path.dirname(os.path.abspath(path))
    name = os.path.basename(path)
    bad = sorted(set(doc) - set(_SECTIONS))
    if bad:
        raise ParameterError(f"{name}: unknown section(s) {bad}; allowed: {list(_SECTIONS)}")
    sw = doc.get("sweep", {})
    bad = sorted(set(sw) - set(_SWEEP_KEYS))
    if bad:
        raise ParameterError(f"{name}: unknown [sweep] key(s) {bad}; allowed: "
                             f"{list(_SWEEP_KEYS)}")
    kwargs = {"axes": doc.get("axes", {}), "base": doc.get("base") or None,
              "seed": sw.get("seed", 0)}
    if "objective" in doc:
        kwargs["objective"] = _requirement(f"{name}: [objective]", doc["objective"])
    if "constraints" in doc:
        cons = doc["constraints"]
        if not isinstance(cons, list):
            raise ParameterError(f"{name}: constraints must be [[constraints]] tables")
        kwargs["constraints"] = [_requirement(f"{name}: constraints[{i}]", c)
                                 for i, c in enumerate(cons)]
    if "checks" in doc:
        ch = dict(doc["checks"])
        for key in ("band_hz", "box", "reduction_band_hz"):
            if key in ch:
                ch[key] = tuple(ch[key])
        if "errors" in ch:
            ch["errors"] = tuple(tuple(e) for e in ch["errors"])
        if "structures" in ch or "extra" in ch:
            raise ParameterError(f"{name}: [checks] structures/extra are Python objects; "
                                 "allowed in a spec file: the other SweepChecks fields")
        try:
            kwargs["checks"] = SweepChecks(**ch)
        except TypeError as exc:
            raise ParameterError(f"{name}: [checks]: {exc}") from None
        except ParameterError as exc:
            raise ParameterError(f"{name}: [checks]: {exc}") from None
    if "batch_size" in sw:
        kwargs["batch_size"] = sw["batch_size"]
    par = doc.get("pareto", {})
    bad = sorted(set(par) - set(_PARETO_KEYS))
    if bad:
        raise ParameterError(f"{name}: unknown [pareto] key(s) {bad}; allowed: "
                             f"{list(_PARETO_KEYS)}")

    def rel(p):
        return None if p is None else os.path.join(here, p)

    return {"sweep": kwargs, "pareto": par, "out": rel(sw.get("out")),
            "checkpoint": rel(sw.get("checkpoint")), "executor": sw.get("executor"),
            "workers": sw.get("workers")}


def _csv(rows: list, columns: list) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float)
                                                  else r[c]) for c in columns])
    return buf.getvalue()


def _write(path: str, text: str) -> str:
    from .._atomic import atomic_write

    def fill(tmp):
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(text)

    return atomic_write(path, fill, overwrite=True)


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.5g}" if math.isfinite(x) else str(x)
    return "-" if x is None else str(x)


def cmd_sweep(args, ctx=None):
    """Run ``hinf-casadi sweep``: the sweep of a spec file, its front and plot.

    Parameters
    ----------
    args : argparse.Namespace
        ``spec``, ``workers``, ``scheduler``, ``checkpoint``, ``out``.
    ctx : object, optional
        The command line's context (``progress`` is used when present).

    Returns
    -------
    (int, dict, str)
        Exit code (0: some design ok; 1: none), the JSON payload, the text.
    """
    from ..paper import reference_row
    from ..plotting import plot_pareto, save_figure
    from ..sweeps import pareto, sweep

    spec = load_spec(args.spec)
    kw = dict(spec["sweep"])
    workers = getattr(args, "workers", None)
    scheduler = getattr(args, "scheduler", None)
    if workers is not None and scheduler:
        raise ParameterError("--workers and --scheduler: give one (a Dask cluster has its own "
                             "workers)")
    client = None
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ParameterError("--scheduler needs dask.distributed: pip install "
                                 "hinf_casadi[dask]") from None
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        kw["executor"] = client
    elif workers is not None:
        if workers < 1:
            raise ParameterError(f"--workers {workers}; allowed: an integer >= 1")
        kw["executor"] = None if workers == 1 else "processes"
        kw["workers"] = None if workers == 1 else workers
    else:
        kw["executor"] = spec["executor"]
        if spec["workers"] is not None:
            kw["workers"] = spec["workers"]
    kw["checkpoint"] = getattr(args, "checkpoint", None) or spec["checkpoint"]
    kw["progress"] = bool(getattr(ctx, "progress", False)) if ctx is not None else None
    try:
        res = sweep(**kw)
    finally:
        if client is not None:
            client.close()
    par = spec["pareto"]
    cols = set(res.column_names)
    if "objectives" in par:
        objectives = list(par["objectives"])
    else:  # the defaults that this table has
        objectives = [o for o in _DEFAULT_OBJECTIVES if o.split(":")[1] in cols]
    bounds = {k: tuple(val) for k, val in par.get("bounds", {}).items()}
    front = pareto(res, objectives, bounds=bounds) if objectives else []
    files = []
    out = getattr(args, "out", None) or spec["out"]
    lines = [f"sweep {os.path.basename(args.spec)}: {res.summary()}"]
    if res.checkpoint:
        lines.append(f"checkpoint: {res.checkpoint}")
    if out:
        os.makedirs(out, exist_ok=True)
        names = list(res.column_names)
        files.append(_write(os.path.join(out, "rows.csv"), _csv(res.rows, names)))
        files.append(_write(os.path.join(out, "front.csv"), _csv(front, names)))
        plot = par.get("plot", ["alpha_sdof", "min_added_damping"])
        if len(plot) == 2 and set(plot) <= cols and res.ok:
            ref = reference_row(checks=kw.get("checks"), seed=kw.get("seed", 0)) \
                if par.get("reference", True) else None
            fig = plot_pareto(res, x=plot[0], y=plot[1], reference=ref)
            files += save_figure(fig, os.path.join(out, "pareto"))
    shown = [c for c in ("point", *res.axes, "design_order", "gamma", "alpha_sdof",
                         "min_added_damping", "beta") if c in cols]
    shown = list(dict.fromkeys(shown))
    lines.append(f"Pareto front ({len(front)} designs; "
                 f"objectives {', '.join(map(str, objectives))}):")
    lines.append("  " + "  ".join(shown))
    for r in front[:20]:
        lines.append("  " + "  ".join("full" if c == "order" and r.get(c) is None
                                      else _fmt(r.get(c)) for c in shown))
    if len(front) > 20:
        lines.append(f"  ... {len(front) - 20} more (front.csv)")
    for f in files:
        lines.append(f"wrote {f}")
    failed = res.failed
    if failed:
        lines.append(f"{len(failed)} points not ok, e.g. point {failed[0]['point']}: "
                     f"{failed[0]['status']} {failed[0]['error']}")
    payload = {"n_points": res.n_points, "statuses": res.statuses(),
               "wall_time": res.wall_time, "executor": res.executor,
               "checkpoint": res.checkpoint, "computed": len(res.computed),
               "resumed": len(res.resumed), "front": [{c: r.get(c) for c in shown}
                                                      for r in front],
               "files": files, "notes": list(res.notes)}
    return (0 if res.ok else 1), payload, "\n".join(lines)
