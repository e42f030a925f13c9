"""The ``hinf-casadi`` command line: exit codes, JSON, one-line errors (issue 7).

Most checks run the installed console script through ``subprocess``; a few
failure paths that need a misbehaving solver run ``cli.main`` in-process
with a monkeypatched synthesis.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest
from _designs import paper_design

from hinf_casadi import cli
from hinf_casadi.archive import load_archive, load_design, save_design
from hinf_casadi.exceptions import SynthesisError

_SCRIPT = Path(sys.executable).with_name("hinf-casadi")
HAVE_ROBUSTNESS = importlib.util.find_spec("hinf_casadi.robustness") is not None
needs_robustness = pytest.mark.skipif(
    not HAVE_ROBUSTNESS, reason="hinf_casadi.robustness (robustness helper) is not written yet")


def run(*args, cwd=None, timeout=300):
    """Run the console script; return the CompletedProcess (text mode)."""
    cmd = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "hinf_casadi.cli"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=timeout, check=False)


def main_inproc(capsys, *args):
    """Run ``cli.main`` in this process (fast); return a CompletedProcess-like object."""
    code = cli.main([str(a) for a in args])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, cap.out, cap.err)


def strict_json(text: str) -> dict:
    """Parse JSON rejecting NaN/Infinity tokens (strict JSON)."""
    def bad(tok):
        raise ValueError(f"non-standard JSON constant {tok}")

    return json.loads(text, parse_constant=bad)


def assert_one_line_error(proc, code: int, *fragments: str):
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    err = proc.stderr.strip()
    assert "Traceback" not in proc.stderr
    assert len(err.splitlines()) == 1, err
    assert err.startswith("hinf-casadi"), err
    for frag in fragments:
        assert frag in err, (frag, err)
    return err


@pytest.fixture(scope="module")
def design_file(tmp_path_factory):
    d = paper_design()
    path = tmp_path_factory.mktemp("cli") / "c2.h5"
    save_design(path, d)
    return path


# ----------------------------------------------------------------------------- usage errors


def test_help_exits_zero():
    proc = run("--help")
    assert proc.returncode == 0
    for cmd in ("design", "check", "reproduce", "bench", "show"):
        assert cmd in proc.stdout


def test_no_command_is_a_usage_error():
    assert_one_line_error(run(), 2, "a command is required")


def test_unknown_flag_is_a_usage_error():
    assert_one_line_error(run("show", "x.h5", "--bogus"), 2, "unrecognized arguments: --bogus")


def test_bad_parameter_value_names_it(tmp_path):
    proc = run("design", "--actuator-mass", "-1", "--out", tmp_path, "--no-check")
    assert_one_line_error(proc, 2, "actuator mass", "-1.0", "allowed range")
    assert list(tmp_path.iterdir()) == []


def test_bad_flag_type(tmp_path, capsys):
    assert_one_line_error(main_inproc(capsys, "design", "--Q", "heavy", "--out", tmp_path), 2,
                          "--Q", "heavy")


def test_bad_toml(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[weights\nQ = 1\n")
    assert_one_line_error(run("design", "--config", cfg, "--out", tmp_path), 2,
                          "not valid TOML")
    cfg.write_text("[actuator]\nmas = 0.2\n")
    assert_one_line_error(main_inproc(capsys, "design", "--config", cfg, "--out", tmp_path), 2,
                          "unknown key actuator.mas", "mass")
    assert_one_line_error(main_inproc(capsys, "design", "--config", tmp_path / "no.toml"), 2,
                          "does not exist")


def test_json_error_object(tmp_path):
    proc = run("show", tmp_path / "missing.h5", "--json")
    assert_one_line_error(proc, 2, "no such file")
    obj = strict_json(proc.stdout)
    assert obj["ok"] is False and obj["exit_code"] == 2 and "no such file" in obj["error"]


def test_debug_shows_traceback(tmp_path):
    proc = run("show", tmp_path / "missing.h5", "--debug")
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr and "ArchiveError" in proc.stderr


# ----------------------------------------------------------------------------- design


def test_design_toml_and_flags(tmp_path):
    """TOML sets every section; a flag overrides the TOML; --json parses strictly."""
    cfg = tmp_path / "design.toml"
    cfg.write_text(
        "[actuator]\nmass = 0.2013\nstiffness = 3518.0\ndamping = 1.186\n"
        "[virtual_structure]\nmass = 1e-5\nstiffness = 7.0e5\n"
        "[uncertainty]\nstiffness = 0.4\ndamping = 0.3\n"
        "[weights]\nQ = 0.5\nR = 2.0e4\n"
        "[synthesis]\norder = 'full'\nmethod = 'riccati'\nseed = 3\n"
        "[output]\nname = 'mine'\n"
    )
    proc = run("design", "--config", cfg, "--R", "1.4e4", "--out", tmp_path, "--no-check",
               "--json")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress bars under --json / non-TTY
    obj = strict_json(proc.stdout)
    assert obj["ok"] is True and obj["command"] == "design"
    path = Path(obj["file"])
    assert path == tmp_path / "mine.h5" and path.exists()
    d = load_design(path)
    assert d.plant.Q == 0.5 and d.plant.R == 1.4e4
    assert d.plant.uncertainty.stiffness == pytest.approx(0.4 * 3518.0, rel=1e-15)
    assert d.plant.uncertainty.damping == pytest.approx(0.3 * 1.186, rel=1e-15)
    assert d.method == "riccati" and d.order == d.plant.nstates == 8
    assert obj["design"]["gamma"] == d.gamma and math.isfinite(d.gamma)
    assert obj["config"]["weights"] == {"Q": 0.5, "R": 1.4e4}
    # the same target again is refused without --overwrite
    proc = run("design", "--config", cfg, "--out", tmp_path, "--no-check")
    assert_one_line_error(proc, 2, "exists", "--overwrite")


@needs_robustness
def test_design_with_robustness_check(tmp_path):
    """Paper defaults: Controller 2 at full order, certified over the +-50 % box."""
    proc = run("design", "--out", tmp_path, "--grid", "5", "5")
    assert proc.returncode == 0, proc.stderr
    assert "controller2 plant (8 states)" in proc.stdout
    assert "certified" in proc.stdout and "NOT certified" not in proc.stdout
    assert f"saved {tmp_path / 'controller2_full.h5'}" in proc.stdout
    arch = load_archive(tmp_path / "controller2_full.h5")
    assert arch.design.success and arch.frf is not None
    assert arch.robustness is not None and arch.robustness.certified
    assert arch.robustness.stable.shape == (5, 5)


def test_design_fixed_order(tmp_path):
    """--order k goes to the fixed-order path (or says clearly that it is missing)."""
    proc = run("design", "--order", "2", "--out", tmp_path, "--no-check", "--json")
    if importlib.util.find_spec("hinf_casadi.synthesis.fixed_order") is None:
        assert_one_line_error(proc, 2, "hinf_casadi.synthesis.fixed_order", "not available")
        return
    obj = strict_json(proc.stdout)
    assert proc.returncode == (0 if obj["design"]["success"] else 1), proc.stderr
    d = load_design(obj["file"])
    assert d.order == 2 and d.controller.nstates == 2
    assert Path(obj["file"]).name == "controller2_order2.h5"


def _fake_design(stable: bool):
    d = paper_design()
    if stable:
        return d
    return dataclasses.replace(d, gamma=math.inf, stable=False, peak_frequency_hz=math.nan)


def test_design_synthesis_failure_exits_1(tmp_path, monkeypatch, capsys):
    import hinf_casadi.synthesis as syn

    def fail(*a, **k):
        raise SynthesisError("no stabilizing controller", status="Infeasible_Problem_Detected")

    monkeypatch.setattr(syn, "synthesize", fail)
    code = cli.main(["design", "--out", str(tmp_path), "--no-check"])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert len(err.splitlines()) == 1 and "Infeasible_Problem_Detected" in err
    assert list(tmp_path.iterdir()) == []


def test_design_unstable_result_exits_1_but_is_saved(tmp_path, monkeypatch, capsys):
    import hinf_casadi.synthesis as syn

    monkeypatch.setattr(syn, "synthesize", lambda *a, **k: _fake_design(False))
    code = cli.main(["design", "--out", str(tmp_path), "--no-check", "--json"])
    cap = capsys.readouterr()
    obj = strict_json(cap.out)
    assert "design" in obj, cap
    assert code == 1 and obj["ok"] is False and obj["design"]["gamma"] == "inf"
    assert load_design(obj["file"]).gamma == math.inf


def test_progress_only_on_a_terminal(monkeypatch, tmp_path, capsys, design_file):
    seen = []

    def spy(args, ctx):
        seen.append(ctx.progress)
        return 0, {}, ""

    monkeypatch.setattr(cli, "_cmd_show", spy)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    cli.main(["show", str(design_file)])
    cli.main(["show", str(design_file), "--json"])
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    cli.main(["show", str(design_file)])
    assert seen == [True, False, False]


def test_config_resolution_order(tmp_path):
    """Paper defaults < TOML < flags, validated types."""
    parser = cli.build_parser()
    args = parser.parse_args(["design"])
    cfg = cli._resolve_design_config(args)
    assert cfg["actuator"] == {"mass": 0.2013, "stiffness": 3518.0, "damping": 1.186}
    assert cfg["weights"] == {"Q": 0.32, "R": 1.4e4}
    assert cfg["synthesis"]["order"] is None and cfg["check"]["grid"] == [41, 41]
    toml = tmp_path / "c.toml"
    toml.write_text("[synthesis]\norder = 4\nseed = 7\n[check]\ngrid = [5, 6]\n")
    args = parser.parse_args(["design", "--config", str(toml), "--order", "2"])
    cfg = cli._resolve_design_config(args)
    assert cfg["synthesis"]["order"] == 2 and cfg["synthesis"]["seed"] == 7
    assert cfg["check"]["grid"] == [5, 6]
    toml.write_text("[synthesis]\norder = -1\n")
    with pytest.raises(cli.UsageError, match="synthesis.order = -1"):
        cli._resolve_design_config(parser.parse_args(["design", "--config", str(toml)]))
    toml.write_text("[weights]\nQ = 'big'\n")
    with pytest.raises(cli.UsageError, match="weights.Q must be a number"):
        cli._resolve_design_config(parser.parse_args(["design", "--config", str(toml)]))


# ----------------------------------------------------------------------------- show


def test_show_json_matches_file(design_file, tmp_path):
    proc = run("show", design_file, "--json", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    obj = strict_json(proc.stdout)
    d = load_design(design_file)
    np.testing.assert_array_equal(np.array(obj["controller"]["A"]), np.asarray(d.controller.A))
    np.testing.assert_array_equal(np.array(obj["controller"]["D"]), np.asarray(d.controller.D))
    assert obj["controller"]["inputs"] == list(d.controller.input_labels)
    assert obj["design"]["gamma"] == d.gamma
    assert obj["plant"]["actuator"] == {"mass": 0.2013, "stiffness": 3518.0, "damping": 1.186}
    assert obj["schema_version"] == 1
    cases = obj["frf"]["cases"]
    assert [(c["erk"], c["erc"]) for c in cases] == [(0.0, 0.0), (0.5, -0.5)]
    for c in cases:
        assert 130.0 < c["peak_hz"] < 160.0
    files = [Path(f) for f in obj["files"]]
    assert {f.suffix for f in files} == {".png", ".pdf"}
    assert all(f.stat().st_size > 1000 for f in files)


def test_show_text(design_file):
    proc = run("show", design_file)
    assert proc.returncode == 0, proc.stderr
    assert "schema 1" in proc.stdout and "actuator m0 = 0.2013 kg" in proc.stdout
    assert "controller: 8 states" in proc.stdout


@pytest.mark.parametrize(("content", "fragment"), [
    (b"", "truncated"),
    (b"not a design\n" * 10, "not an HDF5 file"),
])
def test_show_bad_files(tmp_path, content, fragment, capsys):
    p = tmp_path / "bad.h5"
    p.write_bytes(content)
    assert_one_line_error(main_inproc(capsys, "show", p), 2, fragment)


def test_show_truncated_design(design_file, tmp_path):
    p = tmp_path / "half.h5"
    p.write_bytes(design_file.read_bytes()[: design_file.stat().st_size // 2])
    proc = run("show", p, "--json")
    assert_one_line_error(proc, 2, "truncated")
    assert strict_json(proc.stdout)["error_type"] == "ArchiveError"


# ----------------------------------------------------------------------------- check


@needs_robustness
def test_check_robust_design(design_file, tmp_path):
    target = tmp_path / "c2.h5"
    target.write_bytes(design_file.read_bytes())
    proc = run("check", target, "--json", "--grid", "9", "7", "--out", tmp_path, "--save")
    obj = strict_json(proc.stdout)
    assert proc.returncode == (0 if obj["robust"] else 1), proc.stderr
    assert obj["robust"] is True and obj["robustness"]["certified"] is True
    assert obj["robustness"]["margin"] >= 1.0
    assert np.array(obj["robustness"]["stable"]).shape == (9, 7)
    arch = load_archive(target)  # --save stored the report, kept the FRFs
    assert arch.robustness.margin == obj["robustness"]["margin"]
    assert arch.frf is not None
    assert {Path(f).suffix for f in obj["files"]} >= {".png", ".pdf", ".h5"}


@needs_robustness
def test_check_unstable_design_exits_1(tmp_path):
    d = paper_design()
    K = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1e3]])
    bad = dataclasses.replace(d, controller=K, order=0, gamma=math.inf, stable=False)
    p = tmp_path / "bad.h5"
    save_design(p, bad, frf=False)
    proc = run("check", p, "--grid", "5", "5")
    assert proc.returncode == 1, (proc.stdout, proc.stderr)
    assert "NOT robustly stable" in proc.stdout


def test_check_needs_uncertainty(tmp_path, capsys):
    d = paper_design()
    import hinf_casadi as hc

    plant1 = hc.generalized_plant(d.plant.actuator, d.plant.vs, None)
    p = tmp_path / "c1.h5"
    save_design(p, dataclasses.replace(d, plant=plant1), frf=False)
    proc = main_inproc(capsys, "check", p)
    if HAVE_ROBUSTNESS:
        assert_one_line_error(proc, 2, "no actuator uncertainty")
    else:
        assert_one_line_error(proc, 2, "hinf_casadi.robustness")


# ----------------------------------------------------------------------------- reproduce, bench


def test_reproduce_fig3(tmp_path):
    proc = run("reproduce", "--what", "fig3", "--out", tmp_path, "--json")
    assert proc.returncode == 0, proc.stderr
    obj = strict_json(proc.stdout)
    lo, hi = obj["fig3"]["valid_band_hz"]
    assert lo == pytest.approx(20.99, abs=0.01) and hi == pytest.approx(42.2e3, rel=1e-3)
    assert (tmp_path / "fig3.png").stat().st_size > 1000
    assert (tmp_path / "fig3.pdf").stat().st_size > 1000


def test_reproduce_table2(tmp_path):
    proc = run("reproduce", "--what", "table2", "--out", tmp_path, "--json")
    obj = strict_json(proc.stdout)
    assert proc.returncode == (0 if not obj["failures"] else 1), proc.stderr
    rows = obj["table2"]
    assert [(r["erk"], r["erc"]) for r in rows] == [(0.0, 0.0), (0.5, -0.5)]
    c2 = [r["controller2"] for r in rows]
    assert "Controller 2" not in obj["failures"]
    # Controller 2 is stable in both cases and removes most of the 1st peak (paper: -31.6, -31.3)
    for r in c2:
        assert r["stable"] is True and r["reduction_db"] < -25.0
        assert 130.0 < r["peak_hz"] < 160.0


def test_bench_missing_or_runs(monkeypatch, tmp_path, capsys):
    script = cli._bench_script()
    if not script.exists():
        proc = run("bench", "--quick")
        assert_one_line_error(proc, 2, "full_vs_reduced.py", "does not exist")
    # pass-through of the benchmark's exit code and JSON, with a stand-in script
    fake = tmp_path / "fake_bench.py"
    fake.write_text("import json, sys\nprint(json.dumps({'quick': '--quick' in sys.argv}))\n"
                    "sys.exit(0 if '--quick' in sys.argv else 1)\n")
    monkeypatch.setattr(cli, "_bench_script", lambda: fake)
    assert cli.main(["bench", "--quick", "--json"]) == 0
    obj = strict_json(capsys.readouterr().out)
    assert obj["result"] == {"quick": True} and obj["ok"] is True
    assert cli.main(["bench", "--json"]) == 1
    assert strict_json(capsys.readouterr().out)["ok"] is False
