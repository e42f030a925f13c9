"""Design-space sweeps (hinf_casadi.sweeps): validation, rows, executors, checkpoint, Pareto.

Small sweeps on the paper's Controller 2 plant (fixed order 1 and full order:
order 0 on this plant legitimately warns, see ``test_warnings_recorded``), with
light checks except where the default checks are compared with the direct
calls. Nothing here is timed: speed-up and the kill-at-50 % run are in
``benchmarks/bench_sweep.py``.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import struct
import warnings

import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.exceptions import ArchiveError
from hinf_casadi.paper import reference_row
from hinf_casadi.sweeps import (
    SweepCheck,
    SweepChecks,
    execute,
    load_sweep,
    pareto,
    spec,
    sweep,
    worker,
)
from hinf_casadi.sweeps import checkpoint as ckpt_mod

AXES = {"R": [1.4e4, 2.8e4], "order": [1, None]}
LIGHT = SweepChecks(reductions=False, survey=0)          # alpha*, beta*, added damping
# a new checkpoint is Parquet when pyarrow is installed, else HDF5
EXT = ckpt_mod._EXT[ckpt_mod.default_format()]


def _bits(x):
    return struct.pack("<d", x) if isinstance(x, float) else x


@pytest.fixture(scope="module")
def serial():
    """The reference run: serial, warm caches (every test that compares uses it)."""
    return sweep(AXES, checks=LIGHT, progress=False)


@pytest.fixture
def no_work(monkeypatch):
    """Fail if any design runs (validation must happen before any work)."""
    def boom(*a, **k):
        raise AssertionError("a design ran before the input was validated")

    monkeypatch.setattr(worker, "run_point", boom)
    monkeypatch.setattr(worker, "run_batch", boom)
    monkeypatch.setattr(execute, "run_batch", boom)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(("axes", "base", "match"), [
    ({"Qx": [1.0]}, None, "unknown axis 'Qx'"),
    ({"Q": []}, None, "axis 'Q' is empty"),
    ({"Q": [0.32, -1.0]}, None, r"axis 'Q': Q = -1.0"),
    ({"order": [1, 9]}, None, r"axis 'order': order = 9"),
    ({"order": [1.5]}, None, r"axis 'order'"),
    ({"uncertainty": [0.5, 1.0]}, None, r"axis 'uncertainty'"),
    ({"seed": [-1]}, None, r"axis 'seed'"),
    ({"Q": [0.32, 0.32]}, None, r"axis 'Q' has the value 0.32 more than once"),
    ({"Q": 0.32}, None, r"axis 'Q' = 0.32; allowed: a list"),
    ({"Q": [0.32]}, {"Q": 0.5}, "both an axis and in base"),
    ({"vs_mass,vs_stiffness": [(1e-5,)]}, None, r"axis 'vs_mass,vs_stiffness'"),
    ({"vs_mass": [1e-5, 0.1]}, None, r"axes \['vs_mass'\]: at vs_mass = 0.1"),
    ({"uncertainty": [0.0], "order": [1, 6]}, None, r"axis 'order': order = 6 .*\[0, 4\]"),
    ({"uncertainty": [0.5], "uncertainty_damping": [0.2]}, None, "cannot be combined"),
    ({}, {"R": "big"}, r"base 'R'"),
    ({}, {"options": {"seed": 1}}, "base 'options' contains"),
])
def test_bad_input_raises_before_any_work(no_work, axes, base, match):
    with pytest.raises(hc.ParameterError, match=match):
        sweep(axes, base=base, checks=(), progress=False)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"executor": "threads"}, "executor = 'threads'"),
    ({"executor": None, "workers": 2}, "workers = 2"),
    ({"executor": "processes", "workers": 0}, "workers = 0"),
    ({"checks": ("robustnes",)}, "checks contain 'robustnes'"),
    ({"checks": SweepChecks.none(), "seed": -3}, "seed = -3"),
    ({"batch_size": 0}, "batch_size = 0"),
])
def test_bad_options_raise_before_any_work(no_work, kwargs, match):
    kwargs.setdefault("checks", ())
    with pytest.raises(hc.ParameterError, match=match):
        sweep({"Q": [0.32]}, progress=False, **kwargs)


def test_checks_validation():
    with pytest.raises(hc.ParameterError, match="checks box"):
        SweepChecks(box=(0.5, 1.0))
    with pytest.raises(hc.ParameterError, match="repeat an error"):
        SweepChecks(errors=((0.5, -0.5), (0.5, -0.5)))
    with pytest.raises(hc.ParameterError, match="structure 'bad'"):
        SweepChecks(structures=(("bad", "not a structure"),))
    with pytest.raises(hc.ParameterError, match="columns"):
        SweepCheck("x", lambda d, c: {}, columns=("Bad Name",))


def test_requirements_are_passed_to_synthesize(monkeypatch):
    """Requirement axes become objective/constraints of synthesize (when it takes them)."""
    if not spec.synthesize_takes_requirements():
        with pytest.raises(hc.ParameterError, match="does not take objective= and "
                                                    "constraints= yet"):
            sweep({"passivity_margin": [1.0]}, checks=(), progress=False)
        monkeypatch.setattr(spec, "synthesize_takes_requirements", lambda: True)
    s = spec.SweepSpec({"passivity_margin": [0.5, 1.0], "max_pole_hz": [2000.0]},
                       base={"order": 2, "objective": "AddedDamping", "band": (100, 1000)},
                       constraints=[hc.RobustStability(1.0)], checks=SweepChecks.none())
    x = s.inputs(s.coordinates(1))
    kw = s.design(x).synthesize_kwargs()
    assert kw["order"] == 2 and kw["objective"] == hc.AddedDamping((100.0, 1000.0))
    assert kw["constraints"] == [hc.RobustStability(1.0), hc.Passivity(margin=1.0),
                                 hc.MaxPoleFrequency(2000.0)]
    row = s.row_inputs(x, s.design(x))
    assert row["objective"] == "AddedDamping((100, 1000) Hz)"
    assert row["constraints"] == ("RobustStability(margin=1); Passivity(margin=1); "
                                  "MaxPoleFrequency(2000 Hz)")
    assert row["passivity_margin"] == 1.0 and row["band"] == "100-1000 Hz"
    # a requirement that does not apply to a plant is refused up front, naming the axis
    with pytest.raises(hc.ParameterError, match="axis 'band'.*valid band"):
        spec.SweepSpec({"band": [(100, 1000), (5, 1000)]},
                       base={"objective": "AddedDamping", "order": 2},
                       checks=SweepChecks.none())


def test_requirement_axes_reach_synthesize():
    if not spec.synthesize_takes_requirements():
        pytest.skip("this synthesize takes no objective/constraints yet")
    res = sweep({"max_pole_hz": [3000.0]}, base={"order": 1}, checks=(), progress=False)
    (r,) = res.rows
    assert r["status"] == "ok" and r["constraints"] == "MaxPoleFrequency(3000 Hz)"
    plant = hc.paper.reference_plant("paper_controller2")
    d = hc.synthesize(plant, order=1, seed=r["seed"], constraints=[hc.MaxPoleFrequency(3000)])
    assert _bits(d.gamma) == _bits(r["gamma"])
    poles = np.linalg.eigvals(np.asarray(d.controller.A))
    assert np.all(np.abs(poles) / (2 * np.pi) <= 3000 * (1 + 1e-9))
    with pytest.raises(hc.ParameterError, match="axis 'order': full order"):
        sweep({"order": [1, None]}, constraints=[hc.Passivity()], checks=(), progress=False)


# --------------------------------------------------------------------------- rows


def test_rows_in_product_order_reproducible_from_their_inputs(serial):
    assert serial.complete and len(serial) == 4
    assert [(r["R"], r["order"]) for r in serial.rows] == [
        (1.4e4, 1), (1.4e4, None), (2.8e4, 1), (2.8e4, None)]
    assert [r["point"] for r in serial.rows] == [0, 1, 2, 3]
    assert all(r["status"] == "ok" and r["error"] == "" for r in serial.rows)
    assert [r["design_order"] for r in serial.rows] == [1, 8, 1, 8]
    # seeds: derived from the coordinates, distinct, the same in a new spec
    seeds = [r["seed"] for r in serial.rows]
    assert len(set(seeds)) == 4
    s = spec.SweepSpec(AXES, checks=SweepChecks.none())
    assert seeds == [s.inputs(s.coordinates(i))["seed"] for i in range(4)]
    # each row is the design hc.synthesize gives for its inputs, bit for bit
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    r = serial.rows[2]
    plant = hc.generalized_plant(act, hc.VirtualStructure.paper(), unc, Q=0.32, R=2.8e4)
    d = hc.synthesize(plant, order=1, seed=r["seed"])
    assert _bits(d.gamma) == _bits(r["gamma"]) and d.iterations == r["iterations"]
    # and the full-order row is hc.synthesize's default design
    d = hc.synthesize(plant, seed=r["seed"])
    assert _bits(d.gamma) == _bits(serial.rows[3]["gamma"])
    pytest.importorskip("pandas")
    df = serial.to_pandas()
    assert list(df.columns) == list(serial.column_names) and df["order"].isna().tolist() == [
        False, True, False, True]


def test_default_checks_are_the_direct_calls():
    checks = SweepChecks(survey=3, errors=((0.5, -0.5),))
    res = sweep({}, base={"R": 2.8e4}, checks=checks, seed=5, progress=False)
    (r,) = res.rows
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    sd = hc.SDOFStructure.paper()
    d = hc.synthesize(hc.generalized_plant(act, hc.VirtualStructure.paper(), unc, R=2.8e4))
    with worker.single_blas_thread():       # as every point runs (see the next test)
        pr = hc.peak_reduction(d, structure=sd, actuator=act.with_errors(0.5, -0.5))
        survey = hc.stability_survey(
            d, actuator=act, uncertainty=unc, structures=hc.structures.random_chain_structures(3, 5)
        )
        want = {
            "alpha_sdof": hc.robustness(d, structure=sd, grid=(3, 3), refine=False).margin,
            "alpha_design": hc.robustness(d, grid=3).margin,
            "beta": hc.passivity(d).margin,
            "min_added_damping": hc.passivity(d).min_added_damping((100, 1000)),
            "sdof_reduction_db_k+50_c-50": pr.reduction_db,
            "sdof_p2p_db_k+50_c-50": pr.peak_to_peak_db,
            "n_unstable": survey.n_unstable, "n_loops": survey.n_loops,
        }
    assert {k: _bits(r[k]) for k in want} == {k: _bits(v) for k, v in want.items()}
    assert r["n_loops"] == 27 and r["status"] == "ok"


def test_failed_points_are_rows_and_the_sweep_goes_on():
    def fail_on_q064(design, ctx):
        if ctx.inputs["Q"] == 0.64:
            raise RuntimeError("boom")
        return {"q_check": 2 * ctx.inputs["Q"]}

    q_check = SweepCheck("q", fail_on_q064, ("q_check",))
    # IPOPT stopped after one iteration fails order 1; full order refuses the options
    res = sweep({"order": [1, None]},
                base={"options": {"ipopt": {"max_iter": 1}, "starts": 1, "restarts": 0,
                                  "chain": False}},
                checks=(q_check,), progress=False)
    assert [(r["order"], r["status"]) for r in res.rows] == [(1, "synthesis_failed"),
                                                             (None, "invalid")]
    assert res.rows[0]["solver_status"] == "Maximum_Iterations_Exceeded"
    assert res.rows[0]["error"].startswith("SynthesisError: fixed-order synthesis (order 1)")
    assert "unknown option(s) ['chain', 'ipopt', 'restarts', 'starts']" in res.rows[1]["error"]
    assert math.isnan(res.rows[0]["gamma"]) and math.isnan(res.rows[0]["q_check"])
    assert res.failed == res.rows and res.ok == []
    # a check that raises: the design's figures stay, the check's columns are NaN
    res2 = sweep({"Q": [0.32, 0.64]}, checks=(q_check,), progress=False)
    assert [r["status"] for r in res2.rows] == ["ok", "check_failed"]
    assert res2.rows[0]["q_check"] == 0.64 and math.isnan(res2.rows[1]["q_check"])
    assert res2.rows[1]["error"] == "q: RuntimeError: boom"
    assert math.isfinite(res2.rows[1]["gamma"])


def test_warnings_recorded_and_summarized():
    # order 0 without the nonsmooth polish: the certificate is above the NLP's bound
    with pytest.warns(hc.HinfCasadiWarning, match=r"sweep: 1 of 1 designs have warnings"):
        res = sweep({"order": [0]}, base={"options": {"nonsmooth": False}}, checks=(),
                    progress=False)
    assert "certified gamma" in res.rows[0]["warnings"] and res.rows[0]["status"] == "ok"


def test_progress_bar_with_eta(capsys):
    sweep({"Q": [0.32, 0.16]}, checks=(), progress=True)
    err = capsys.readouterr().err
    assert "sweep" in err and "2/2" in err and "<00:00" in err   # done, 0 s remaining


# --------------------------------------------------------------------------- executors


def test_same_rows_whatever_runs_them_and_whatever_ran_before(serial):
    from hinf_casadi.synthesis.fixed_order import search

    # processes (loky, 2 workers, other caches, one point per batch)
    par = sweep(AXES, checks=LIGHT, executor="processes", workers=2, progress=False)
    assert par.executor.startswith("processes") and par.identical(serial), \
        par.differences(serial)
    assert par.digest() == serial.digest()
    # the fixed-order per-plant cache warmed by an order-2 design cannot change order 1
    worker._PLANTS.clear()
    search._SETUPS.clear()
    warm = sweep({"R": [1.4e4], "order": [2, 1]}, checks=LIGHT, progress=False)
    row, want = warm.rows[1], serial.rows[0]
    assert (row["key"], row["seed"]) == (want["key"], want["seed"])
    skip = {"point", *warm.TIMING_COLUMNS}
    assert {k: _bits(v) for k, v in row.items() if k not in skip} == {
        k: _bits(v) for k, v in want.items() if k not in skip}
    # timing differs between runs: it is the only thing excluded
    assert not par.identical(serial, ignore=())
    assert all(r["wall_time"] > 0 for r in par.rows)


def test_blas_threads_cannot_change_a_row():
    """Workers run with one BLAS thread; the serial sweep must give the same bits."""
    ctl = worker._openblas_controls()
    if not ctl:
        pytest.skip("no OpenBLAS control found in this process")
    checks = SweepChecks(robustness=False, passivity=False, survey=0, errors=((0.0, 0.0),))
    old = [get() for _, get in ctl]
    rows = []
    try:
        for n in (2, 1):
            for set_fn, _ in ctl:
                set_fn(n)
            # a library started with OPENBLAS_NUM_THREADS=1 cannot go above 1 thread
            set_to = [get() for _, get in ctl]
            if n == 2 and max(set_to) < 2:
                pytest.skip("every OpenBLAS in this process is limited to one thread")
            rows.append(sweep({}, base={"R": 3.5e3, "Q": 0.16}, checks=checks,
                              progress=False).rows[0])
            assert [get() for _, get in ctl] == set_to   # restored after the point
    finally:
        for (set_fn, _), n in zip(ctl, old, strict=True):
            set_fn(n)
    col = "sdof_p2p_db_k0_c0"
    assert _bits(rows[0][col]) == _bits(rows[1][col]) and math.isfinite(rows[0][col])


def test_dask_local_cluster(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = sweep({"R": [1.4e4], "order": [1, None]}, checks=LIGHT, executor=client,
                    progress=False)
        res2 = sweep({"Q": [0.32]}, checks=(), executor=client.get_executor(),
                     progress=False)
    assert res.executor.startswith("dask")
    # the same points as the serial run's first two: the same rows, bit for bit
    skip = set(res.TIMING_COLUMNS)
    assert [{k: _bits(v) for k, v in r.items() if k not in skip} for r in res.rows] == [
        {k: _bits(v) for k, v in r.items() if k not in skip} for r in serial.rows[:2]]
    assert res2.rows[0]["status"] == "ok" and res2.executor.startswith("dask")


def _die_on_seed2(design, ctx):
    if ctx.inputs["Q"] == 0.64 and ctx.inputs["seed"] == 2:
        os._exit(3)
    return {"ran_in": float(os.getpid())}


def _forkserver_pool(n):
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["hinf_casadi", "hinf_casadi.sweeps.worker", __name__])
    return cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx)


def test_dead_worker_marks_its_point_failed_and_the_sweep_goes_on(monkeypatch):
    # forkserver pools (no import per worker) stand in for loky's to keep this test fast
    monkeypatch.setattr(execute, "_loky_pool", _forkserver_pool)
    checks = SweepChecks(robustness=False, passivity=False, reductions=False, survey=0,
                         extra=(SweepCheck("die", _die_on_seed2, ("ran_in",)),))
    # full order ignores the seed: two designs per plant, one batch of two per plant
    axes = {"Q": [0.32, 0.64], "seed": [1, 2]}
    res = sweep(axes, checks=checks, executor="processes", workers=2, batch_size=2,
                progress=False)
    st = [(r["Q"], r["seed"], r["status"]) for r in res.rows]
    assert st == [(0.32, 1, "ok"), (0.32, 2, "ok"), (0.64, 1, "ok"), (0.64, 2, "worker_died")]
    assert "BrokenProcessPool" in res.rows[3]["error"] and math.isnan(res.rows[3]["gamma"])
    assert res.rows[2]["gamma"] == res.rows[2]["gamma"]   # the batch-mate was computed
    # a user's pool that breaks is replaced by a new one (with a warning); the sweep goes on
    with _forkserver_pool(1) as pool, pytest.warns(hc.HinfCasadiWarning, match="broke"):
        res2 = sweep({"Q": [0.64]}, base={"seed": 2}, checks=checks, executor=pool,
                     progress=False)
    assert [r["status"] for r in res2.rows] == ["worker_died"]
    assert res2.notes and "goes on" in res2.notes[0]


class _FailingExecutor(cf.Executor):
    """Futures that fail without running anything: an exception, or cancelled (None)."""

    _max_workers = 1

    def __init__(self, exc):
        self.exc = exc

    def submit(self, fn, *args, **kwargs):
        f = cf.Future()
        if self.exc is None:
            f.cancel()
            f.set_running_or_notify_cancel()   # as an executor does with a cancelled future
        else:
            f.set_exception(self.exc)
        return f


def test_executor_errors_are_rows_a_lost_executor_stops(tmp_path):
    res = sweep({"Q": [0.32, 0.16]}, checks=(), executor=_FailingExecutor(
        TypeError("cannot pickle 'generator' object")), progress=False)
    assert [r["status"] for r in res.rows] == ["worker_error", "worker_error"]
    assert res.rows[0]["error"] == "TypeError: cannot pickle 'generator' object"
    with pytest.raises(execute.ExecutorLost, match="run the same sweep again"):
        sweep({"Q": [0.32]}, checks=(), executor=_FailingExecutor(None),
              checkpoint=tmp_path / "ck", progress=False)
    assert load_sweep(tmp_path / "ck").rows == []      # nothing was marked failed


# --------------------------------------------------------------------------- checkpoint


class _Killed(BaseException):
    pass


def test_checkpoint_restart_skips_finished_points(serial, tmp_path, monkeypatch):
    folder = tmp_path / "study.ckpt"
    real_append = ckpt_mod.Checkpoint.append
    calls = []

    def append_then_die(self, rows):
        if len(calls) == 2:
            raise _Killed  # killed after two points were published
        calls.append([r["point"] for r in rows])
        real_append(self, rows)

    monkeypatch.setattr(ckpt_mod.Checkpoint, "append", append_then_die)
    with pytest.raises(_Killed):
        sweep(AXES, checks=LIGHT, checkpoint=folder, progress=False)
    monkeypatch.setattr(ckpt_mod.Checkpoint, "append", real_append)
    on_disk = load_sweep(folder)
    assert sorted(on_disk.resumed) == sorted(p for c in calls for p in c) and len(on_disk) == 2
    # a writer killed mid-file leaves a hidden temporary: never read as rows
    (folder / f".part-0000000003-dead{EXT}.tmp").write_bytes(b"PAR1 half a row")
    again = sweep(AXES, checks=LIGHT, checkpoint=folder, progress=False)
    assert set(again.resumed) == set(on_disk.resumed)
    assert set(again.computed) == set(range(4)) - set(on_disk.resumed)   # none twice
    assert again.identical(serial), again.differences(serial)
    assert sorted(os.listdir(folder)) == [".lock", f".part-0000000003-dead{EXT}.tmp",
                                          "manifest.json", f"rows{EXT}"]
    # complete: a third run computes nothing; another spec is refused
    third = sweep(AXES, checks=LIGHT, checkpoint=folder, progress=False)
    assert third.computed == () and third.identical(serial)
    with pytest.raises(hc.ParameterError, match="belongs to another sweep.*axes"):
        sweep({"R": [1.4e4]}, checks=LIGHT, checkpoint=folder, progress=False)


@pytest.mark.parametrize("fmt", ["parquet", "hdf5"])
def test_checkpoint_round_trip_bit_exact(tmp_path, fmt, monkeypatch):
    if fmt == "parquet":
        pytest.importorskip("pyarrow")
    cols = [("point", "int"), ("key", "str"), ("order", "int"), ("x", "float"),
            ("ok", "bool"), ("text", "str")]
    rows = [{"point": 0, "key": "a", "order": None, "x": 0.1 + 0.2, "ok": True, "text": "µ"},
            {"point": 1, "key": "b", "order": 3, "x": math.nan, "ok": None, "text": ""},
            {"point": 2, "key": "c", "order": 0, "x": -math.inf, "ok": False, "text": None},
            {"point": 3, "key": "d", "order": 2, "x": 5e-324, "ok": True, "text": "x y"}]
    monkeypatch.setattr(ckpt_mod, "MERGE_AT", 2)      # merge every second part
    c = ckpt_mod.Checkpoint(tmp_path / "c", {"fingerprint": "f", "columns": cols}, fmt)
    c.open()
    for r in rows:
        c.append([r])
    files = sorted(f for f in os.listdir(tmp_path / "c") if f.startswith("part-"))
    assert len(files) == 2    # two merged parts of two rows each
    with pytest.raises(ArchiveError, match="being written by another sweep"):
        ckpt_mod.Checkpoint(tmp_path / "c", {"fingerprint": "f", "columns": cols}).open()
    c.close()
    manifest, back = ckpt_mod.read_rows(tmp_path / "c")
    assert manifest["format"] == fmt
    assert [{k: _bits(v) for k, v in back[i].items()} for i in range(4)] == [
        {k: _bits(v) for k, v in r.items()} for r in rows]


def test_unreadable_part_is_recomputed(tmp_path, serial):
    folder = tmp_path / "ck"
    axes = {"R": [1.4e4], "order": [None]}           # point 1 of the serial run
    sweep(axes, checks=LIGHT, checkpoint=folder, progress=False)
    # damage the published file (e.g. a disk error): its points are computed again
    (folder / f"rows{EXT}").write_bytes(b"not a table file")
    with pytest.warns(hc.HinfCasadiWarning, match="unreadable"):
        res = sweep(axes, checks=LIGHT, checkpoint=folder, progress=False)
    assert res.computed == (0,)
    (row,) = res.rows
    want = serial.rows[1]
    skip = {"point", *res.TIMING_COLUMNS}
    assert {k: _bits(v) for k, v in row.items() if k not in skip} == {
        k: _bits(v) for k, v in want.items() if k not in skip}


# --------------------------------------------------------------------------- Pareto


def _brute_front(F):
    n = F.shape[0]
    return sorted(i for i in range(n) if not any(
        np.all(F[j] >= F[i]) and np.any(F[j] > F[i]) for j in range(n)))


def test_pareto_is_the_set_of_non_dominated_rows():
    rng = np.random.default_rng(7)
    F = np.round(rng.normal(size=(150, 3)), 1)      # rounding makes ties
    rows = [{"status": "ok", "a": float(a), "b": float(b), "c": float(c), "i": i}
            for i, (a, b, c) in enumerate(F)]
    rows.append({"status": "synthesis_failed", "a": 99.0, "b": 99.0, "c": 99.0, "i": -1})
    rows.append({"status": "ok", "a": math.nan, "b": 99.0, "c": 99.0, "i": -2})
    front = pareto(rows, ["max:a", ("b", "min"), "max:c"])
    want = _brute_front(F * np.array([1.0, -1.0, 1.0]))
    assert sorted(r["i"] for r in front) == want
    assert [r["a"] for r in front] == sorted((r["a"] for r in front), reverse=True)
    # bounds and where restrict the candidates
    fb = pareto(rows, ["max:a", "min:b", "max:c"], bounds={"a": (None, 0.0)},
                where=lambda r: r["i"] % 2 == 0)
    sub = [i for i in range(150) if F[i, 0] <= 0 and i % 2 == 0]
    assert sorted(r["i"] for r in fb) == [sub[j] for j in _brute_front(
        F[sub] * np.array([1.0, -1.0, 1.0]))]


def test_pareto_directions_and_errors():
    rows = [{"status": "ok", "gamma": 2.0, "alpha_sdof": 1.5, "design_order": 2},
            {"status": "ok", "gamma": 1.0, "alpha_sdof": 1.2, "design_order": 4},
            {"status": "ok", "gamma": 3.0, "alpha_sdof": 1.1, "design_order": 4}]
    assert [r["gamma"] for r in pareto(rows, ["gamma", "alpha_sdof"])] == [1.0, 2.0]
    assert [r["gamma"] for r in pareto(rows, ["design_order"])] == [2.0]
    with pytest.raises(hc.ParameterError, match="no default direction"):
        pareto(rows, ["status"])
    with pytest.raises(hc.ParameterError, match="not in the table"):
        pareto(rows, ["max:nope"])
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame(rows, index=[10, 11, 12])
    assert list(pareto(df, ["gamma", "alpha_sdof"]).index) == [11, 10]


def test_plot_pareto_marks_the_front_and_the_reference():
    from matplotlib.figure import Figure

    rows = [{"status": "ok", "alpha_sdof": a, "min_added_damping": m, "design_order": k}
            for a, m, k in [(1.2, 300.0, 1), (1.5, 250.0, 2), (1.4, 200.0, 2), (1.9, 50.0, 4)]]
    rows.append({"status": "invalid", "alpha_sdof": math.nan, "min_added_damping": math.nan,
                 "design_order": None})
    ref = {"alpha_sdof": 1.586, "min_added_damping": 224.7}
    fig = hc.plotting.plot_pareto(rows, reference=ref)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["designs", "Pareto front (3)", "paper's Controller 2"]
    front_pts = ax.collections[1].get_offsets()
    assert sorted(map(tuple, np.asarray(front_pts))) == [(1.2, 300.0), (1.5, 250.0),
                                                          (1.9, 50.0)]
    assert tuple(np.asarray(ax.collections[2].get_offsets())[0]) == (1.586, 224.7)
    assert "1 failed" in ax.get_title() and "N s/m" in ax.get_ylabel()


def test_reference_row_is_controller2():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = reference_row(checks=("passivity",))
    d = hc.synthesize(hc.paper.reference_plant("paper_controller2"))
    assert r["status"] == "ok" and r["order"] is None and r["design_order"] == 8
    assert (r["Q"], r["R"], r["uncertainty_stiffness"]) == (0.32, 1.4e4, 0.5)
    assert _bits(r["min_added_damping"]) == _bits(hc.passivity(d).min_added_damping())
    assert 224 < r["min_added_damping"] < 226


# --------------------------------------------------------------------------- command line


def test_cli_sweep(tmp_path):
    import argparse

    from hinf_casadi.cli import sweep as cli_sweep

    spec_file = tmp_path / "study.toml"
    spec_file.write_text("""
[sweep]
seed = 3
checkpoint = "study.ckpt"
[axes]
order = ["full"]
Q = [0.32, 0.16]
[checks]
reductions = false
survey = 0
[pareto]
objectives = ["max:min_added_damping", "max:alpha_sdof"]
bounds = { alpha_sdof = [1.0, inf] }
reference = false
""", encoding="utf-8")
    parser = argparse.ArgumentParser()
    cli_sweep.add_parser(parser.add_subparsers())
    args = parser.parse_args(["sweep", str(spec_file), "--workers", "1", "--out",
                              str(tmp_path / "out")])
    code, payload, text = args.func(args)
    assert code == 0 and payload["n_points"] == 2 and payload["statuses"] == {"ok": 2}
    assert payload["checkpoint"] == str(tmp_path / "study.ckpt")
    names = sorted(os.path.basename(f) for f in payload["files"])
    assert names == ["front.csv", "pareto.pdf", "pareto.png", "rows.csv"]
    rows = (tmp_path / "out" / "rows.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("point,key,order,method,Q,R")
    assert "Pareto front" in text and payload["front"]
    # resumed from the checkpoint the second time
    code, payload, _ = args.func(args)
    assert payload["resumed"] == 2 and payload["computed"] == 0
    spec_file.write_text("[axes]\nQ = [-1.0]\n", encoding="utf-8")
    with pytest.raises(hc.ParameterError, match="axis 'Q'"):
        args.func(args)
    spec_file.write_text("[axis]\nQ = [1.0]\n", encoding="utf-8")
    with pytest.raises(hc.ParameterError, match=r"unknown section\(s\) \['axis'\]"):
        args.func(args)
