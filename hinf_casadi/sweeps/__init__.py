"""Design-space sweeps and Pareto fronts, in one process, on all cores or on a Dask cluster.

The paper chose Q, R and the virtual structure by trial and error; a sweep
designs and checks every point of a grid instead::

    import hinf_casadi as hc

    res = hc.sweep({"order": [1, 2, 4], "Q": [0.16, 0.32, 0.64], "R": [7e3, 1.4e4]},
                   executor="processes", checkpoint="study.ckpt")
    front = hc.pareto(res, ["max:min_added_damping", "max:alpha_sdof", "min:design_order"],
                      bounds={"alpha_sdof": (1.0, None)})
    fig = hc.plotting.plot_pareto(res, x="alpha_sdof", y="min_added_damping",
                         reference=hc.paper.reference_row())      # the paper's Controller 2

Modules: :mod:`.spec` (axes, validation, points, seeds), :mod:`.checks` (what
each row holds), :mod:`.worker` (one point), :mod:`.execute` (executors, dead
workers), :mod:`.checkpoint` (the crash-safe stream), :mod:`.result`
(:class:`SweepResult`), :mod:`.pareto` (fronts, the reference row).

Axes
----
A dict of lists over the design inputs (names in :data:`AXES`): ``order``
(an integer, or ``None``/``"full"``), ``method``, ``Q``, ``R``,
``actuator_mass``/``_stiffness``/``_damping``, ``vs_mass``/``_stiffness``/
``_damping``, ``uncertainty`` (k_e/k_0 = c_e/c_0 designed for; 0 is the
Controller 1 plant) or ``uncertainty_stiffness``/``_damping``, ``seed``, and
requirement levels -- ``objective``, ``band``, ``hinf_at_most``,
``robust_margin``, ``passivity_margin``, ``damping_at_least``,
``max_pole_hz``, ``strictly_proper`` -- which become the ``objective`` /
``constraints`` of :func:`~hinf_casadi.synthesize` (fixed order only: a full-order
point with requirements is refused up front). ``base`` fixes inputs (and
``options``, a dict of synthesize options); the rest are the paper's values.
Names joined by commas (``"vs_mass,vs_stiffness": [(1e-5, 7e5), (2e-5,
1.4e6)]``) vary together. Everything is validated before any work: an unknown
or empty axis, a repeated or out-of-range value, or a combination that makes no
plant raises :class:`~hinf_casadi.ParameterError` naming the axis.

Rows
----
One per design, in the order of the axes' product (the last axis varies
fastest): ``point``, ``key``, every input, ``status`` (``"ok"``,
``"unstable"``, ``"synthesis_failed"``, ``"invalid"``, ``"check_failed"``,
``"error"``, ``"worker_died"``, ``"worker_error"``), ``error`` (the text of a
failed point), ``warnings``, the design's ``gamma`` (certified),
``gamma_claimed``, ``stable``, ``design_order``, ``solver_status``,
``iterations``, the checks (:class:`SweepChecks`: alpha* on the paper's SDOF
object and on the design model, beta*, the minimum added damping in 100-1000
Hz, the SDOF reductions at (0, 0) and (+50 %, -50 %), the Monte-Carlo survey)
and last the run's columns (``wall_time``, ``synthesis_time``, ``check_time``,
``cpu_time`` in seconds, ``worker`` = host:pid). A failed point is a row, never
a crash of the sweep.

Reproducibility
---------------
A point's synthesis seed is the ``seed`` input if given, else derived from the
sweep ``seed`` and the point's coordinates; the survey's random structures come
from the sweep seed. Rows are bit-for-bit the same whichever executor runs them
(serial, processes, Dask) and in whatever order, except the run's columns
(:data:`TIMING_COLUMNS`, which :meth:`SweepResult.identical` ignores). Every
point runs with one BLAS thread, because the number of BLAS threads changes the
last bits of some figures. Designs of one plant run together
(one batch) so that they share the fixed-order per-plant cache, which changes
the time, never a number.

Checkpoint
----------
``checkpoint="study.ckpt"`` streams rows to a folder as they finish (Parquet
when pyarrow is installed, else HDF5; see :mod:`.checkpoint`): each batch of
finished rows is one atomically published file, so a sweep killed at any moment
loses no finished row and leaves no half-written one. Running the same sweep
again with the same folder skips the finished points and computes the others;
a folder of a different spec is refused. :func:`load_sweep` reads one.

Executors
---------
``executor=None`` (serial), ``"processes"`` (a loky process pool, all cores, or
``workers=N``), any :class:`concurrent.futures.Executor`, or a
``dask.distributed.Client`` (or its ``client.get_executor()``). A worker that
dies marks its points failed (``"worker_died"``, after running the points it
shared the worker with again) and the sweep goes on. A tqdm progress bar with
ETA is shown on a terminal.

Running on a Dask cluster
-------------------------
``pip install hinf_casadi[dask]`` (dask, distributed, pandas) on every machine,
the same hinf_casadi version everywhere. Then::

    dask scheduler                                   # prints tcp://HOST:8786
    dask worker tcp://HOST:8786 --nworkers 8 --nthreads 1   # on each machine

and either ``hinf-casadi sweep study.toml --scheduler tcp://HOST:8786`` or, in
Python, ``hc.sweep(axes, executor=distributed.Client("tcp://HOST:8786"),
checkpoint="study.ckpt")``. Use one thread per worker process (``--nthreads
1``): a process runs one design at a time (CasADi's solvers are shared per
process), so more threads only wait. Only the submitting process writes the
checkpoint (workers need no shared file system); if it is interrupted, run the
same command again to resume.
"""

from __future__ import annotations

import math
import sys
import time
from collections import OrderedDict

from .._deprecation import moved_attribute
from ..exceptions import warn
from .checkpoint import Checkpoint
from .checks import CheckContext, SweepCheck, SweepChecks, default_structures
from .execute import Runner, resolve_executor
from .pareto import pareto
from .result import SweepResult, load_sweep
from .spec import AXES, SweepSpec
from .worker import STATUSES, TIMING_COLUMNS, PointTask

__all__ = ["sweep", "SweepResult", "SweepChecks", "SweepCheck", "CheckContext", "pareto",
           "load_sweep", "default_structures", "AXES", "STATUSES",
           "TIMING_COLUMNS"]

#: largest batch of designs of one plant sent to a worker at once
MAX_BATCH = 8


def _task(spec: SweepSpec, i: int, cols: tuple) -> PointTask:
    coords = spec.coordinates(i)
    x = spec.inputs(coords)
    d = spec.design(x)
    return PointTask(i, spec.key(coords), spec.row_inputs(x, d), d, spec.checks, spec.seed,
                     cols)


def _batches(spec: SweepSpec, indices: list, size: int):
    """Batches of tasks: points of one plant together (they share its cache), at most
    ``size`` each, in the order of their first point; tasks are built as they are needed."""
    groups: OrderedDict = OrderedDict()
    for i in indices:
        groups.setdefault(spec.design(spec.inputs(spec.coordinates(i))).plant_key,
                          []).append(i)
    plan = [g[j:j + size] for g in groups.values() for j in range(0, len(g), size)]
    plan.sort(key=lambda b: b[0])
    cols = tuple(spec.checks.columns())
    for b in plan:
        yield [_task(spec, i, cols) for i in b]


def _progress(total: int, initial: int, enabled):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="sweep", unit="design", dynamic_ncols=True,
                disable=(None if enabled is None else not enabled), file=sys.stderr,
                smoothing=0.1)


def sweep(axes, *, base=None, objective=None, constraints=(), checks=None, executor=None,
          workers=None, checkpoint=None, checkpoint_format=None, seed: int = 0,
          progress=None, batch_size=None) -> SweepResult:
    """Design and check every point of a grid of design inputs (see the module docstring).

    Parameters
    ----------
    axes : dict
        ``{name: [values]}`` over the design inputs (:data:`AXES`), e.g.
        ``{"order": [1, 2, 4], "Q": [0.16, 0.32, 0.64]}``; comma-joined names vary
        together. ``{}`` is the single design of ``base``.
    base : dict, optional
        Fixed inputs (same names, plus ``options``: synthesize keyword options);
        the others take the paper's values (Table 1, +-50 %, Q = 0.32, R = 1.4e4,
        full order).
    objective : Requirement or str, optional
        Objective of every design (e.g. ``hc.AddedDamping((100, 1000))``), passed to
        :func:`~hinf_casadi.synthesize`; default its own (gamma).
    constraints : sequence of Requirement
        Constraints of every design (requirement-level axes add theirs).
    checks : SweepChecks, sequence of str or None
        What each row holds besides the design: ``None`` the defaults
        (:class:`SweepChecks`), ``()`` none, names (``"robustness"``,
        ``"passivity"``, ``"reductions"``, ``"survey"``) only those.
    executor : None, "serial", "processes", int, concurrent.futures.Executor or dask Client
        What runs the designs (default serial; an int: that many processes).
    workers : int, optional
        Processes of ``executor="processes"`` (default: all cores).
    checkpoint : str or os.PathLike, optional
        Folder streaming the rows as they finish; rerunning with it resumes.
    checkpoint_format : {"parquet", "hdf5"}, optional
        Of a new checkpoint (default Parquet when pyarrow is installed, else HDF5).
    seed : int
        Sweep seed: the points' derived synthesis seeds and the survey's structures.
    progress : bool or None
        tqdm progress bar with ETA on stderr: ``None`` when stderr is a terminal.
    batch_size : int, optional
        Designs of one plant sent to a worker together (default: up to 8, fewer
        when there are few points per worker).

    Returns
    -------
    SweepResult
        Every point's row (with a checkpoint: those of earlier runs too).

    Raises
    ------
    ParameterError
        Bad axes, base, requirements, checks, executor or checkpoint, before any
        design runs (the message names the axis).
    ArchiveError
        The checkpoint is being written by another sweep, or it is damaged.

    Examples
    --------
    >>> from hinf_casadi.sweeps import sweep
    >>> res = sweep({"order": [1, None]}, checks=(), progress=False)
    >>> [(r["order"], r["design_order"], r["status"]) for r in res.rows]
    [(1, 1, 'ok'), (None, 8, 'ok')]
    """
    t0 = time.perf_counter()
    spec = SweepSpec(axes, base, objective, constraints, SweepChecks.coerce(checks), seed)
    backend = resolve_executor(executor, workers)
    if batch_size is not None:
        from .. import _validate as v

        batch_size = v.integer("batch_size", batch_size, 1, None)
    columns = spec.columns()
    ckpt, done = None, {}
    if checkpoint is not None:
        manifest = {"fingerprint": spec.fingerprint(), "description": spec.describe(),
                    "columns": [list(c) for c in columns], "n_points": spec.n_points,
                    "version": spec.version}
        ckpt = Checkpoint(checkpoint, manifest, checkpoint_format)
        done = ckpt.open()
    rows: dict = {}
    computed: list = []
    notes: list = []
    try:
        for p, r in done.items():
            if not (0 <= p < spec.n_points) or r.get("key") != spec.key(spec.coordinates(p)):
                from ..exceptions import ArchiveError

                raise ArchiveError(f"checkpoint {ckpt.folder!r}: the row of point {p} does not "
                                   "belong to this sweep (its key differs)")
            rows[p] = r
        todo = [i for i in range(spec.n_points) if i not in rows]
        per = max(1, math.ceil(len(todo) / max(1, 4 * backend.workers)))
        size = batch_size or min(MAX_BATCH, per)
        with _progress(spec.n_points, len(rows), progress) as bar:
            n_failed = [sum(1 for r in rows.values() if r["status"] != "ok")]

            def on_rows(new):
                if ckpt is not None:
                    ckpt.append(new)
                for r in new:
                    rows[int(r["point"])] = r
                    computed.append(int(r["point"]))
                    n_failed[0] += r["status"] != "ok"
                bar.update(len(new))
                if n_failed[0]:
                    bar.set_postfix(failed=n_failed[0], refresh=False)

            runner = Runner(backend, on_rows)
            try:
                runner.run(_batches(spec, todo, size))
            finally:
                notes += runner.notes
                backend.shutdown()
        ordered = [rows[p] for p in sorted(rows)]
        if ckpt is not None and len(ordered) == spec.n_points:
            ckpt.finalize(ordered)
    finally:
        if ckpt is not None:
            ckpt.close()
    with_warnings = [r for r in ordered if r.get("warnings")]
    if with_warnings:
        first = with_warnings[0]
        warn(f"sweep: {len(with_warnings)} of {len(ordered)} designs have warnings (column "
             f"'warnings'); e.g. point {first['point']}: {first['warnings']}")
    axes_desc = {label: [vals[0] if len(names) == 1 else vals for vals in
                         ([_shown(x) for x in c] for c in values)]
                 for label, (names, values) in spec.axes.items()}
    return SweepResult(ordered, tuple(columns), axes=axes_desc, n_points=spec.n_points,
                       computed=tuple(sorted(computed)), resumed=tuple(sorted(done)),
                       wall_time=time.perf_counter() - t0, executor=backend.label,
                       checkpoint=None if ckpt is None else ckpt.folder,
                       fingerprint=spec.fingerprint(), notes=tuple(notes))


def _shown(x):
    from .spec import _label

    return x if isinstance(x, (int, float, bool, str)) or x is None else _label(x)


def __getattr__(name):
    return moved_attribute(__name__, name, {"reference_row": "hinf_casadi.paper"})
