"""Smoke test of the benchmark (:mod:`hinf_casadi.paper.benchmark`): ``--quick`` on a small plant.

Nothing is timed here: the benchmark runs once, through its thin wrapper
``benchmarks/full_vs_reduced.py``, on the 1-state textbook plant
``ncf_integrator`` (gamma_opt = sqrt 2, Glover & McFarlane 1989), orders 0..1,
one repeat, and the test checks the JSON document's schema and that every
controller it lists is certified (finite gamma, stable closed loop, equal to a
fresh ``hinf_norm`` of the closed loop rebuilt from the stored matrices).
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.paper import benchmark

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "full_vs_reduced.py"
PLANT = "ncf_integrator"


def _load():
    spec = importlib.util.spec_from_file_location("full_vs_reduced", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _strict(text):
    def bad(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=bad)


@pytest.fixture(scope="module")
def bench():
    return _load()


@pytest.fixture(scope="module")
def run(bench, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    rc = bench.main(["--quick", "--plant", PLANT, "--orders", "0,1", "--repeats", "1",
                     "--seed", "3", "--out", str(out)])
    stem = f"full_vs_reduced_{PLANT}_quick"
    doc = _strict((out / f"{stem}.json").read_text(encoding="utf-8"))
    return rc, doc, out, stem


def _listed(doc):
    out = [doc["full_order"][k] for k in ("auto", "lmi") if isinstance(doc["full_order"].get(k),
                                                                       dict)]
    for row in doc["rows"]:
        out += row["balanced_truncation"]["entries"] + row["fixed_order"]["entries"]
    return out


def test_exit_status_and_files(run):
    rc, doc, out, stem = run
    assert rc == 0
    assert doc["all_certified"] is True
    assert (out / f"{stem}.png").stat().st_size > 5000
    md = (out / f"{stem}.md").read_text(encoding="utf-8")
    assert md.startswith("## full vs reduced order") and "| k | controller |" in md


def test_schema(run):
    _, doc, _, _ = run
    assert doc["schema"] == "hinf_casadi.bench.full_vs_reduced/1"
    assert doc["seed"] == 3 and doc["quick"] is True and doc["repeats"] == 1
    assert doc["orders"] == [0, 1]
    assert doc["plant"]["name"] == PLANT and doc["plant"]["nstates"] == 1
    for key in ("platform", "cpu_count", "python"):
        assert doc["machine"][key]
    for lib in ("hinf_casadi", "numpy", "scipy", "control", "slycot", "casadi"):
        assert isinstance(doc["versions"][lib], str)
    assert [r["order"] for r in doc["rows"]] == [0, 1]
    for r in doc["rows"]:
        bt, fo = r["balanced_truncation"], r["fixed_order"]
        assert isinstance(bt["status"], str) and isinstance(fo["status"], str)
        assert len(bt["candidates"]) == len(doc["truncation_sources"]) >= 2
        if not fo["entries"]:
            assert fo["status"].startswith("fixed-order:")
    for name in ("hinfsyn", "sb10ad_job1"):
        b = doc["baselines"][name]
        assert b["error"] is None, b["error"]
        assert b["time"]["min"] <= b["time"]["median"] <= b["time"]["max"]
        # SB10AD / hinfsyn on this regular textbook plant reach sqrt(2) (certified)
        assert b["certified_gamma"] == pytest.approx(math.sqrt(2), rel=1e-3)
    listed = _listed(doc)
    assert doc["n_listed"] == len(listed) >= 3
    fields = {"label", "method", "order", "source", "gamma", "gamma_ratio", "stable",
              "certified", "margin", "nominal_reduction_db", "worst_reduction_db",
              "max_pole_frequency_hz", "time", "controller"}
    for e in listed:
        assert fields <= set(e)
        t = e["time"]
        assert t["repeats"] == 1 and t["min"] <= t["median"] <= t["max"]


def test_every_listed_controller_is_certified(run, bench):
    _, doc, _, _ = run
    plant = hc.paper.reference_plant(PLANT)
    gstar = doc["gamma_star"]
    for e in _listed(doc):
        K = bench.controller_from_json(e)
        assert K.nstates == e["order"]
        cl = plant.closed_loop(K)
        poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float))
        assert np.all(poles.real < 0), e["label"]
        g, _ = hc.hinf_norm(cl)
        assert e["certified"] is True and e["stable"] is True
        assert math.isfinite(e["gamma"]) and g == pytest.approx(e["gamma"], rel=1e-6)
        assert e["gamma_ratio"] == pytest.approx(e["gamma"] / gstar, rel=1e-12)


def test_gamma_star_and_truncation_invariants(run):
    _, doc, _, _ = run
    ref = hc.paper.REFERENCE_PLANTS[PLANT]
    gstar = doc["gamma_star"]
    # a certified norm cannot beat the known optimum; the full-order paths get close to it
    assert ref.gamma_opt * (1 - 1e-9) <= gstar <= ref.gamma_opt * (1 + 1e-3)
    full = {e["order"]: e for e in _listed(doc) if e["method"].startswith("full order")}
    bt1 = [e for e in doc["rows"][1]["balanced_truncation"]["entries"]
           if e["label"] == "bt-gamma"][0]
    # truncation to the full order returns the controller unchanged, hence its gamma
    assert bt1["gamma"] == pytest.approx(gstar, rel=1e-6)
    assert 1 in full
    for r in doc["rows"]:
        for c in r["balanced_truncation"]["candidates"]:
            if c["stable"]:
                assert c["gamma"] >= ref.gamma_opt * (1 - 1e-9)


def test_bad_arguments_return_2(bench, tmp_path, capsys):
    assert bench.main(["--plant", PLANT, "--orders", "5", "--out", str(tmp_path)]) == 2
    assert "--orders '5'; allowed: comma-separated integers in [0, 1]" in capsys.readouterr().err
    assert bench.main(["--plant", "no_such_plant", "--out", str(tmp_path)]) == 2
    assert bench.main(["--repeats", "0", "--out", str(tmp_path)]) == 2
    assert "--repeats 0; allowed range: >= 1" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_wrapper_leaves_the_committed_results_alone_by_default(bench, monkeypatch, capsys):
    """./bench_out by default; benchmarks/results only with --update-results."""
    seen = {}

    def fake_execute(args, *, command=None, progress=None):
        seen["out"], seen["command"] = Path(args.out), command
        return 0, {}, "table", {"json": "a", "markdown": "b", "plot": "c"}

    monkeypatch.setattr(benchmark, "execute", fake_execute)
    assert bench.main(["--quick"]) == 0
    assert seen["out"] == Path("bench_out") and seen["command"][1:] == ["--quick"]
    assert bench.main(["--quick", "--update-results"]) == 0
    assert seen["out"] == SCRIPT.parent / "results"
    assert bench.main(["--update-results", "--out", "x"]) == 2
    assert benchmark.build_parser().parse_args([]).out == "bench_results"
    capsys.readouterr()


def test_uncertified_controller_gives_exit_1(bench, tmp_path, monkeypatch, capsys):
    """A recorded gamma that disagrees with the fresh certificate fails the run."""
    monkeypatch.setattr(benchmark, "RECERT_RTOL", -1.0)  # no agreement can pass
    rc = bench.main(["--quick", "--plant", PLANT, "--orders", "1", "--repeats", "1",
                     "--no-hinfsyn", "--out", str(tmp_path)])
    doc = _strict((tmp_path / f"full_vs_reduced_{PLANT}_quick.json").read_text("utf-8"))
    assert rc == 1 and doc["all_certified"] is False
    assert any(not e["certified"] for e in _listed(doc))
    assert doc["baselines"]["hinfsyn"]["error"].startswith("skipped")
    capsys.readouterr()
