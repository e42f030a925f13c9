"""The ``hinf-casadi`` command line: exit codes, JSON, one-line errors, honest reports.

Commands run in-process (``cli.main`` with captured output); only what needs
a real process runs through ``subprocess``: the console script, ``python -m
hinf_casadi.cli``, a closed stdout pipe and ``scripts/demo.sh``.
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

import hinf_casadi as hc
from hinf_casadi import cli
from hinf_casadi.cli import commands, config
from hinf_casadi.exceptions import ArchiveError, SynthesisError
from hinf_casadi.io import SCHEMA_VERSION, load_archive, load_design, save_design

REPO = Path(__file__).resolve().parent.parent
_SCRIPT = Path(sys.executable).with_name("hinf-casadi")
K0, C0 = 3518.0, 1.186  # the paper's actuator (Table 1)


def _start(*args, module=False, closed_stdout=False):
    """Start the installed console script (or ``python -m hinf_casadi.cli``); return the Popen.

    With ``closed_stdout`` our end of its stdout pipe is closed at once, as by a reader
    (``| head``) that has left before the command writes anything.
    """
    cmd = ([sys.executable, "-m", "hinf_casadi.cli"] if module or not _SCRIPT.exists()
           else [str(_SCRIPT)])
    proc = subprocess.Popen(cmd + [str(a) for a in args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    if closed_stdout:
        proc.stdout.close()
    return proc


def _finish(proc, timeout=120):
    out = "" if proc.stdout.closed else proc.stdout.read()
    err = proc.stderr.read()
    proc.wait(timeout=timeout)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.fixture(scope="module")
def processes(design_file):
    """The few checks that need a real process, started together (each costs ~1.5 s of
    imports) and awaited by the tests below."""
    started = {"help": _start("--help"),
               "python -m": _start("design", "--order", "2.5", "--no-check", module=True),
               "closed pipe": _start("check", design_file, "--grid", "2", "2", "--json",
                                     closed_stdout=True)}
    return {name: _finish(proc) for name, proc in started.items()}


def main_inproc(capsys, *args):
    """Run ``cli.main`` in this process; return a CompletedProcess-like object."""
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
    path = tmp_path_factory.mktemp("cli") / "c2.h5"
    save_design(path, paper_design())
    return path


@pytest.fixture(scope="module")
def c1_file(tmp_path_factory):
    """A Controller 1 design (plant without uncertainty), without the FRFs."""
    path = tmp_path_factory.mktemp("cli") / "c1.h5"
    save_design(path, paper_design(uncertainty=False), frf=False)
    return path


def _fake_synthesize(monkeypatch, fn):
    import hinf_casadi.synthesis as syn

    monkeypatch.setattr(syn, "synthesize", fn)


# ----------------------------------------------------------------------------- processes


def test_console_script_help(processes):
    """The installed entry point runs; --help lists the commands."""
    proc = processes["help"]
    assert proc.returncode == 0, proc.stderr
    for cmd in ("design", "check", "reproduce", "bench", "show"):
        assert cmd in proc.stdout


def test_python_m_runs_the_cli(processes):
    """``python -m hinf_casadi.cli``: a bad flag is one line on stderr and exit status 2."""
    assert_one_line_error(processes["python -m"], 2,
                          "--order 2.5; allowed: 'full' or an integer in [0, 8]")


def test_closed_stdout_pipe_is_not_an_error(processes):
    """A reader that leaves gives exit 0, no traceback and no 'Exception ignored'."""
    proc = processes["closed pipe"]
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""


def test_demo_sh_runs_in_the_callers_folder(tmp_path):
    """demo.sh keeps the caller's folder and passes its arguments to demo.py unchanged."""
    fake = tmp_path / "repo"
    (fake / "scripts").mkdir(parents=True)
    (fake / ".venv" / "bin").mkdir(parents=True)
    (fake / ".venv" / "bin" / "python").symlink_to(sys.executable)
    (fake / "scripts" / "demo.sh").write_bytes((REPO / "scripts" / "demo.sh").read_bytes())
    (fake / "scripts" / "_venv.sh").write_text("true\n")  # no installation in the test
    (fake / "scripts" / "demo.py").write_text(
        "import json, os, sys\nprint(json.dumps([os.getcwd(), sys.argv[1:]]))\n")
    caller = tmp_path / "caller"
    caller.mkdir()
    proc = subprocess.run(["bash", str(fake / "scripts" / "demo.sh"), "--out", "relout"],
                          cwd=caller, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    cwd, argv = json.loads(proc.stdout)
    assert Path(cwd).resolve() == caller.resolve() and argv == ["--out", "relout"]


# ----------------------------------------------------------------------------- usage errors


def test_no_command_and_unknown_flag(capsys):
    assert_one_line_error(main_inproc(capsys), 2, "a command is required")
    assert_one_line_error(main_inproc(capsys, "show", "x.h5", "--bogus"), 2,
                          "unrecognized arguments: --bogus")


def test_bad_parameter_value_names_it(tmp_path, capsys):
    proc = main_inproc(capsys, "design", "--actuator-mass", "-1", "--out", tmp_path,
                       "--no-check")
    assert_one_line_error(proc, 2, "actuator mass", "-1.0", "allowed range")
    assert list(tmp_path.iterdir()) == []


def test_bad_flag_type(tmp_path, capsys):
    assert_one_line_error(main_inproc(capsys, "design", "--Q", "heavy", "--out", tmp_path), 2,
                          "--Q", "heavy")


def test_bad_toml(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[weights\nQ = 1\n")
    assert_one_line_error(main_inproc(capsys, "design", "--config", cfg, "--out", tmp_path), 2,
                          "not valid TOML")
    cfg.write_text("[actuator]\nmas = 0.2\n")
    assert_one_line_error(main_inproc(capsys, "design", "--config", cfg, "--out", tmp_path), 2,
                          "unknown key actuator.mas", "mass")
    assert_one_line_error(main_inproc(capsys, "design", "--config", tmp_path / "no.toml"), 2,
                          "does not exist")


def test_json_error_object(tmp_path, capsys):
    proc = main_inproc(capsys, "show", tmp_path / "missing.h5", "--json")
    assert_one_line_error(proc, 2, "no such file")
    obj = strict_json(proc.stdout)
    assert obj["ok"] is False and obj["exit_code"] == 2 and "no such file" in obj["error"]


def test_debug_shows_the_exception(tmp_path):
    with pytest.raises(ArchiveError, match="no such file"):
        cli.main(["show", str(tmp_path / "missing.h5"), "--debug"])


@pytest.mark.parametrize(("flags", "fragment"), [
    (["--order", "2.5"], "--order 2.5; allowed: 'full' or an integer in [0, 8]"),
    (["--order", "9"], "--order 9; allowed: 'full' or an integer in [0, 8]"),
    (["--order", "two"], "--order two; allowed: 'full' or an integer in [0, 8]"),
    (["--no-uncertainty", "--order", "5"], "--order 5; allowed: 'full' or an integer in [0, 4]"),
    (["--method", "casadi"], "--method casadi; allowed:"),
    (["--order", "2", "--method", "lmi"], "--method lmi; allowed:"),
    (["--uncertainty-stiffness", "1.5"], "--uncertainty-stiffness 1.5; allowed: a fraction"),
    (["--passivity"], "--passivity 1.0; allowed only with an integer --order"),
    (["--order", "2", "--passivity", "0"], "--passivity 0.0; allowed: a margin > 0"),
    (["--order", "2", "--band", "300", "200"], "--band 300.0 200.0; allowed: two frequencies"),
    (["--order", "2", "--objective", "added-damping", "--band", "1", "10"],
     "band_hz = (1, 10) Hz; allowed: inside the valid band of eq (9)"),
])
def test_design_flag_errors_name_the_flag(tmp_path, capsys, flags, fragment):
    proc = main_inproc(capsys, "design", *flags, "--out", tmp_path, "--no-check")
    assert_one_line_error(proc, 2, fragment)
    assert list(tmp_path.iterdir()) == []


def test_design_toml_errors_name_the_file_and_key(tmp_path, capsys):
    toml = tmp_path / "c.toml"
    toml.write_text("[synthesis]\norder = 2.5\n")
    assert_one_line_error(main_inproc(capsys, "design", "--config", toml, "--no-check"), 2,
                          f"{toml}: synthesis.order = 2.5; allowed: 'full' or an integer in "
                          "[0, 8]")
    toml.write_text("[uncertainty]\ndamping_fraction = -0.1\n")
    assert_one_line_error(main_inproc(capsys, "design", "--config", toml, "--no-check"), 2,
                          f"{toml}: uncertainty.damping_fraction = -0.1; allowed: a fraction")


def test_method_help_names_the_fixed_order_method(capsys):
    assert cli.main(["design", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    start = text.rindex("--method METHOD")  # the option's entry, after the usage line
    method_help = text[start:text.index("--seed SEED", start)]
    assert "'casadi'" in method_help and "integer --order" in method_help


# ----------------------------------------------------------------------------- design


def test_design_toml_and_flags(tmp_path, capsys):
    """TOML sets every section; a flag overrides the TOML; --json parses strictly."""
    cfg = tmp_path / "design.toml"
    cfg.write_text(
        "[actuator]\nmass = 0.2013\nstiffness = 3518.0\ndamping = 1.186\n"
        "[virtual_structure]\nmass = 1e-5\nstiffness = 7.0e5\n"
        "[uncertainty]\nstiffness_fraction = 0.4\ndamping_fraction = 0.3\n"
        "[weights]\nQ = 0.5\nR = 2.0e4\n"
        "[synthesis]\norder = 'full'\nmethod = 'riccati'\nseed = 3\n"
        "[output]\nname = 'mine'\n"
    )
    proc = main_inproc(capsys, "design", "--config", cfg, "--R", "1.4e4", "--out", tmp_path,
                       "--no-check", "--json")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress bars under --json, no warnings
    obj = strict_json(proc.stdout)
    assert obj["ok"] is True and obj["command"] == "design" and obj["warnings"] == []
    path = Path(obj["file"])
    assert path == tmp_path / "mine.h5" and path.exists()
    d = load_design(path)
    assert d.plant.Q == 0.5 and d.plant.R == 1.4e4
    assert d.plant.uncertainty.stiffness == pytest.approx(0.4 * K0, rel=1e-15)
    assert d.plant.uncertainty.damping == pytest.approx(0.3 * C0, rel=1e-15)
    assert d.method == "riccati" and d.order == d.plant.nstates == 8
    assert obj["design"]["gamma"] == d.gamma and math.isfinite(d.gamma)
    assert obj["design"]["gamma_claimed"] == d.gamma_claimed
    assert obj["config"]["weights"] == {"Q": 0.5, "R": 1.4e4}
    # the same target again is refused without --overwrite
    proc = main_inproc(capsys, "design", "--config", cfg, "--out", tmp_path, "--no-check")
    assert_one_line_error(proc, 2, "exists", "--overwrite")


def test_deprecated_toml_uncertainty_keys(tmp_path, capsys):
    """uncertainty.stiffness / .damping are still read as fractions, with one note each."""
    cfg = tmp_path / "old.toml"
    cfg.write_text("[uncertainty]\nstiffness = 0.4\ndamping = 0.3\n"
                   "[synthesis]\nmethod = 'riccati'\n")
    proc = main_inproc(capsys, "design", "--config", cfg, "--out", tmp_path, "--no-check")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 2, lines
    for line, key in zip(lines, ("stiffness", "damping"), strict=True):
        assert line.startswith("hinf-casadi design: warning: ")
        assert f"uncertainty.{key} is deprecated" in line and f"{key}_fraction" in line
    d = load_design(tmp_path / "controller2_full.h5")
    assert d.plant.uncertainty.stiffness == pytest.approx(0.4 * K0, rel=1e-15)
    assert d.plant.uncertainty.damping == pytest.approx(0.3 * C0, rel=1e-15)
    cfg.write_text("[uncertainty]\nstiffness = 0.4\nstiffness_fraction = 0.4\n")
    assert_one_line_error(main_inproc(capsys, "design", "--config", cfg, "--no-check"), 2,
                          "both uncertainty.stiffness (deprecated) and "
                          "uncertainty.stiffness_fraction")


def test_unused_box_flag_is_reported(tmp_path, monkeypatch, capsys):
    plants = []
    _fake_synthesize(monkeypatch, lambda plant, **k: plants.append(plant) or paper_design())
    proc = main_inproc(capsys, "design", "--no-uncertainty", "--uncertainty-damping", "0.2",
                       "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert plants[0].uncertainty is None and plants[0].nstates == 4
    assert proc.stderr.splitlines() == [
        "hinf-casadi design: warning: --uncertainty-damping is not used: the plant has no "
        "uncertainty channels (uncertainty disabled)"]


def test_design_with_robustness_check(tmp_path, capsys):
    """Paper defaults: Controller 2 at full order, certified over the +-50 % box."""
    proc = main_inproc(capsys, "design", "--out", tmp_path, "--grid", "5", "5")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "controller2 plant (8 states)" in out and "solver claimed" in out
    assert "alpha* on the design model = " in out and "NOT certified" not in out
    assert f"saved {tmp_path / 'controller2_full.h5'}" in out
    arch = load_archive(tmp_path / "controller2_full.h5")
    assert arch.design.success and arch.frf is not None
    assert arch.robustness is not None and arch.robustness.certified
    assert arch.robustness.stable.shape == (5, 5)


def test_design_default_out_is_under_the_current_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    proc = main_inproc(capsys, "design", "--method", "riccati", "--no-check")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "controller2_full.h5").is_file()


def test_design_fixed_order(tmp_path, capsys):
    proc = main_inproc(capsys, "design", "--order", "2.0", "--out", tmp_path, "--no-check",
                       "--json")
    obj = strict_json(proc.stdout)
    assert proc.returncode == (0 if obj["design"]["success"] else 1), proc.stderr
    d = load_design(obj["file"])
    assert d.order == 2 and d.controller.nstates == 2 and d.method == "casadi"
    assert Path(obj["file"]).name == "controller2_order2.h5"


def test_design_requirements_are_passed_and_reported(tmp_path, monkeypatch, capsys):
    seen = {}

    def fake(plant, **kw):
        seen.update(kw)
        return paper_design()

    _fake_synthesize(monkeypatch, fake)
    toml = tmp_path / "r.toml"
    toml.write_text("[requirements]\nobjective = 'added-damping'\nband_hz = [150, 900]\n")
    proc = main_inproc(capsys, "design", "--config", toml, "--order", "2", "--passivity",
                       "--max-pole-hz", "2000", "--strictly-proper", "--min-added-damping",
                       "50", "--out", tmp_path, "--no-check")
    assert proc.returncode == 0, proc.stderr
    assert seen["objective"] == hc.AddedDamping((150, 900), at_least=50.0)
    assert seen["constraints"] == [hc.Passivity(1.0), hc.MaxPoleFrequency(2000.0),
                                   hc.StrictlyProper()]


def test_design_passive_order1_reports_its_requirements(tmp_path, capsys):
    proc = main_inproc(capsys, "design", "--order", "1", "--objective", "added-damping",
                       "--passivity", "--out", tmp_path, "--no-check", "--json")
    assert proc.returncode == 0, proc.stderr
    reqs = {r["name"]: r for r in strict_json(proc.stdout)["design"]["requirements"]}
    pas = reqs["Passivity(margin=1)"]
    assert pas["met"] is True and pas["value"] >= 1 - 1e-6
    # the archived controller carries the property the report claims (exact, re-computed)
    d = load_design(Path(tmp_path) / "controller2_order1.h5")
    assert hc.passivity(d).margin >= 1 - 1e-6
    assert reqs["AddedDamping((100, 1000) Hz)"]["role"] == "objective"


def test_design_unreachable_requirement_exits_1_naming_it(tmp_path, capsys):
    proc = main_inproc(capsys, "design", "--order", "1", "--objective", "added-damping",
                       "--passivity", "--min-added-damping", "1e5", "--out", tmp_path,
                       "--no-check")
    assert_one_line_error(proc, 1, "at_least=100000) missed", "short by")
    assert list(tmp_path.iterdir()) == []


def _fake_design(stable: bool):
    d = paper_design()
    if stable:
        return d
    return dataclasses.replace(d, gamma=math.inf, stable=False, peak_frequency_hz=math.nan)


def test_design_synthesis_failure_exits_1(tmp_path, monkeypatch, capsys):
    def fail(*a, **k):
        raise SynthesisError("no stabilizing controller", status="Infeasible_Problem_Detected")

    _fake_synthesize(monkeypatch, fail)
    proc = main_inproc(capsys, "design", "--out", tmp_path, "--no-check")
    assert_one_line_error(proc, 1, "Infeasible_Problem_Detected")
    assert list(tmp_path.iterdir()) == []


def test_design_unstable_result_exits_1_but_is_saved(tmp_path, monkeypatch, capsys):
    _fake_synthesize(monkeypatch, lambda *a, **k: _fake_design(False))
    proc = main_inproc(capsys, "design", "--out", tmp_path, "--no-check", "--json")
    obj = strict_json(proc.stdout)
    assert proc.returncode == 1 and obj["ok"] is False and obj["design"]["gamma"] == "inf"
    assert obj["design"]["peak_frequency_hz"] == "nan"
    assert load_design(obj["file"]).gamma == math.inf


def test_design_whose_certificate_disagrees_exits_1_and_is_saved(tmp_path, monkeypatch,
                                                                  capsys):
    note = "the certified gamma 13930 disagrees with the NLP bound 13925"
    _fake_synthesize(monkeypatch, lambda *a, **k: dataclasses.replace(
        paper_design(), warnings=(note,),
        solver_status="Solve_Succeeded; certificate above the NLP bound"))
    proc = main_inproc(capsys, "design", "--out", tmp_path, "--no-check")
    assert proc.returncode == 1, proc.stderr
    assert "disagrees with the solver's claim" in proc.stdout
    assert f"warning: {note}" in proc.stdout.splitlines()
    assert load_design(tmp_path / "controller2_full.h5").warnings == (note,)
    proc = main_inproc(capsys, "design", "--out", tmp_path, "--no-check", "--overwrite",
                       "--json")
    obj = strict_json(proc.stdout)
    assert proc.returncode == 1 and obj["ok"] is False
    assert obj["design"]["warnings"] == [note]


def test_python_warnings_become_one_line_messages(tmp_path, monkeypatch, capsys):
    """A HinfCasadiWarning during a command: one 'warning:' line, not Python's two-line form;
    one that repeats a design's own warning is not printed twice."""
    from hinf_casadi.exceptions import warn

    def noisy(*a, **k):
        warn("IPOPT returned\n   'Solved_To_Acceptable_Level'")
        warn("LMI path: the SDP returned 'optimal_inaccurate'")
        return dataclasses.replace(paper_design(),
                                   warnings=("the SDP returned 'optimal_inaccurate'",))

    _fake_synthesize(monkeypatch, noisy)
    proc = main_inproc(capsys, "design", "--out", tmp_path, "--no-check", "--json")
    # an informational warning (the controller is certified anyway) does not fail the design
    assert proc.returncode == 0
    assert proc.stderr.splitlines() == [
        "hinf-casadi design: warning: IPOPT returned 'Solved_To_Acceptable_Level'"]
    obj = strict_json(proc.stdout)
    assert obj["warnings"] == ["IPOPT returned 'Solved_To_Acceptable_Level'"]
    assert obj["design"]["warnings"] == ["the SDP returned 'optimal_inaccurate'"]


def test_progress_only_on_a_terminal(monkeypatch, capsys, design_file):
    seen = []

    def spy(args, ctx):
        seen.append(ctx.progress)
        return 0, {}, ""

    monkeypatch.setattr(commands, "cmd_show", spy)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    cli.main(["show", str(design_file)])
    cli.main(["show", str(design_file), "--json"])
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    cli.main(["show", str(design_file)])
    capsys.readouterr()
    assert seen == [True, False, False]


def test_config_resolution_order(tmp_path):
    """Paper defaults < TOML < flags, validated types; the order is checked on the plant."""
    parser = cli.build_parser()
    cfg = config.resolve(parser.parse_args(["design"]))
    assert cfg["actuator"] == {"mass": 0.2013, "stiffness": K0, "damping": C0}
    assert cfg["weights"] == {"Q": 0.32, "R": 1.4e4}
    assert cfg["uncertainty"] == {"enabled": True, "stiffness_fraction": 0.5,
                                  "damping_fraction": 0.5}
    assert cfg["check"]["grid"] == [41, 41] and config.build_inputs(cfg).order is None
    toml = tmp_path / "c.toml"
    toml.write_text("[synthesis]\norder = 4\nseed = 7\n[check]\ngrid = [5, 6]\n")
    cfg = config.resolve(parser.parse_args(["design", "--config", str(toml), "--order", "2.0"]))
    inputs = config.build_inputs(cfg)
    assert inputs.order == 2 and inputs.seed == 7 and inputs.plant.nstates == 8
    assert cfg["check"]["grid"] == [5, 6]
    assert cfg.origin[("synthesis", "order")] == "--order"
    assert cfg.origin[("synthesis", "seed")] == f"{toml}: synthesis.seed"
    toml.write_text("[synthesis]\norder = -1\n")
    cfg = config.resolve(parser.parse_args(["design", "--config", str(toml)]))
    with pytest.raises(config.UsageError, match="synthesis.order = -1; allowed"):
        config.build_inputs(cfg)
    toml.write_text("[weights]\nQ = 'big'\n")
    with pytest.raises(config.UsageError, match="weights.Q = 'big'; allowed: a number"):
        config.resolve(parser.parse_args(["design", "--config", str(toml)]))


# ----------------------------------------------------------------------------- show


def test_show_json_matches_file(design_file, tmp_path, capsys):
    proc = main_inproc(capsys, "show", design_file, "--json", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    obj = strict_json(proc.stdout)
    d = load_design(design_file)
    np.testing.assert_array_equal(np.array(obj["controller"]["A"]), np.asarray(d.controller.A))
    np.testing.assert_array_equal(np.array(obj["controller"]["D"]), np.asarray(d.controller.D))
    assert obj["controller"]["inputs"] == list(d.controller.input_labels)
    assert obj["design"]["gamma"] == d.gamma
    assert obj["design"]["gamma_claimed"] == d.gamma_claimed
    assert obj["plant"]["actuator"] == {"mass": 0.2013, "stiffness": K0, "damping": C0}
    assert obj["schema_version"] == SCHEMA_VERSION
    assert obj["frf"]["structure"] == "SDOF object"
    cases = obj["frf"]["cases"]
    assert [(c["erk"], c["erc"]) for c in cases] == [(0.0, 0.0), (0.5, -0.5)]
    for c in cases:
        assert 130.0 < c["peak_hz"] < 160.0
    files = [Path(f) for f in obj["files"]]
    assert {f.suffix for f in files} == {".png", ".pdf"}
    assert all(f.stat().st_size > 1000 for f in files)


def test_show_text(design_file, tmp_path, capsys):
    """Text report; a stored robustness report names the model its alpha* is on."""
    p = tmp_path / "with_report.h5"
    rep = hc.robustness(paper_design(), grid=3, structure=hc.SDOFStructure.paper())
    save_design(p, paper_design(), robustness=rep, frf=load_archive(design_file).frf)
    proc = main_inproc(capsys, "show", p)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert f"schema {SCHEMA_VERSION}" in out and "actuator m0 = 0.2013 kg" in out
    assert "controller: 8 states" in out and "solver claimed" in out
    assert "SDOF object, ErK +50 %, ErC -50 %: 1st peak (146 Hz)" in out
    assert "stored robustness report: alpha* on the SDOF object = " in out


@pytest.mark.parametrize(("content", "fragment"), [
    (b"", "truncated"),
    (b"not a design\n" * 10, "not an HDF5 file"),
])
def test_show_bad_files(tmp_path, content, fragment, capsys):
    p = tmp_path / "bad.h5"
    p.write_bytes(content)
    assert_one_line_error(main_inproc(capsys, "show", p), 2, fragment)


def test_show_truncated_design(design_file, tmp_path, capsys):
    p = tmp_path / "half.h5"
    p.write_bytes(design_file.read_bytes()[: design_file.stat().st_size // 2])
    proc = main_inproc(capsys, "show", p, "--json")
    assert_one_line_error(proc, 2, "truncated")
    assert strict_json(proc.stdout)["error_type"] == "ArchiveError"


# ----------------------------------------------------------------------------- check


def test_check_robust_design(design_file, tmp_path, capsys):
    target = tmp_path / "c2.h5"
    target.write_bytes(design_file.read_bytes())
    proc = main_inproc(capsys, "check", target, "--json", "--grid", "9", "7", "--out",
                       tmp_path, "--save")
    obj = strict_json(proc.stdout)
    assert proc.returncode == 0, proc.stderr
    assert obj["robust"] is True and obj["robustness"]["certified"] is True
    assert obj["robustness"]["model"] == "design model"
    assert obj["robustness"]["summary"].startswith("alpha* on the design model = ")
    assert obj["robustness"]["margin"] >= 1.0
    assert obj["box"]["source"] == "the design's plant"
    assert obj["box"]["stiffness_fraction"] == pytest.approx(0.5)
    assert np.array(obj["robustness"]["stable"]).shape == (9, 7)
    arch = load_archive(target)  # --save stored the report, kept the FRFs
    assert arch.robustness.margin == obj["robustness"]["margin"]
    assert arch.frf is not None
    assert {Path(f).suffix for f in obj["files"]} >= {".png", ".pdf", ".h5"}


def test_check_unstable_design_exits_1(tmp_path, capsys):
    d = paper_design()
    K = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1e3]])
    bad = dataclasses.replace(d, controller=K, order=0, gamma=math.inf, stable=False)
    p = tmp_path / "bad.h5"
    save_design(p, bad, frf=False)
    proc = main_inproc(capsys, "check", p, "--grid", "5", "5")
    assert proc.returncode == 1, (proc.stdout, proc.stderr)
    assert "NOT robustly stable over the actuator box (eq 10) on the design model" in proc.stdout


def test_check_controller1_design_default_box(c1_file, capsys):
    """A plant without uncertainty is checked over +-50 % unless the flags say otherwise."""
    proc = main_inproc(capsys, "check", c1_file, "--grid", "5", "5", "--json")
    obj = strict_json(proc.stdout)
    rob = obj["robustness"]
    assert obj["box"]["stiffness_fraction"] == pytest.approx(0.5)
    assert obj["box"]["damping_fraction"] == pytest.approx(0.5)
    assert "no uncertainty" in obj["box"]["source"]
    assert rob["uncertainty"] == {"stiffness": pytest.approx(0.5 * K0),
                                  "damping": pytest.approx(0.5 * C0)}
    assert rob["model"] == "design model"
    assert proc.returncode == (0 if rob["certified"] else 1)


def test_check_controller1_design_box_flags(c1_file, capsys):
    proc = main_inproc(capsys, "check", c1_file, "--grid", "5", "5", "--sdof",
                       "--uncertainty-stiffness", "0.2", "--uncertainty-damping", "0.3")
    assert "Traceback" not in proc.stderr
    out = proc.stdout
    assert "|ErK| <= 20 % of k_0" in out and "|ErC| <= 30 % of c_0" in out
    assert "from --uncertainty-stiffness and --uncertainty-damping" in out
    assert "alpha* on the SDOF object = " in out
    verdict = [line for line in out.splitlines() if line.startswith("verdict: ")]
    assert len(verdict) == 1 and "on the SDOF object" in verdict[0]
    # the verdict says for which structures it holds: the SDOF object, and whether every
    # passive structure too (beta*, the passivity margin, is printed beside alpha*)
    assert "every" in verdict[0] and "beta* = " in out
    assert proc.returncode == (0 if "verdict: robustly stable" in out else 1)
    # the design's own warnings are shown with it
    for note in paper_design(uncertainty=False).warnings:
        assert f"warning: {' '.join(note.split())}" in out


def test_check_flag_overrides_the_plants_box(design_file, capsys):
    proc = main_inproc(capsys, "check", design_file, "--grid", "3", "3", "--json",
                       "--uncertainty-stiffness", "0.2")
    obj = strict_json(proc.stdout)
    assert proc.returncode == 0, proc.stderr
    assert obj["box"]["stiffness_fraction"] == pytest.approx(0.2)
    assert obj["box"]["damping_fraction"] == pytest.approx(0.5)  # the plant's
    assert obj["robustness"]["uncertainty"]["stiffness"] == pytest.approx(0.2 * K0)
    assert obj["box"]["source"] == "--uncertainty-stiffness"


def test_check_bad_box_flag(design_file, capsys):
    proc = main_inproc(capsys, "check", design_file, "--uncertainty-damping", "1")
    assert_one_line_error(proc, 2, "--uncertainty-damping 1; allowed: a fraction of c_0 in [0, 1)")


# ----------------------------------------------------------------------------- reproduce


def test_reproduce_fig3(tmp_path, capsys):
    proc = main_inproc(capsys, "reproduce", "--what", "fig3", "--out", tmp_path, "--json")
    assert proc.returncode == 0, proc.stderr
    obj = strict_json(proc.stdout)
    lo, hi = obj["fig3"]["valid_band_hz"]
    assert lo == pytest.approx(20.99, abs=0.01) and hi == pytest.approx(42.2e3, rel=1e-3)
    assert (tmp_path / "fig3.png").stat().st_size > 1000
    assert (tmp_path / "fig3.pdf").stat().st_size > 1000


def test_reproduce_table2(tmp_path, capsys):
    proc = main_inproc(capsys, "reproduce", "--what", "table2", "--out", tmp_path, "--json")
    obj = strict_json(proc.stdout)
    disagree = any("certificate above" in d["solver_status"] for d in obj["designs"].values())
    assert proc.returncode == (1 if obj["failures"] or disagree else 0), proc.stderr
    rows = obj["table2"]
    assert [(r["erk"], r["erc"]) for r in rows] == [(0.0, 0.0), (0.5, -0.5)]
    assert [r["paper_controller2_db"] for r in rows] == [-31.6, -31.3]
    assert "Controller 2" not in obj["failures"]
    # Controller 2 is stable in both cases and removes most of the 1st peak (paper: -31.6, -31.3)
    for r in (r["controller2"] for r in rows):
        assert r["stable"] is True and r["reduction_db"] < -25.0
        assert 130.0 < r["peak_hz"] < 160.0


# ----------------------------------------------------------------------------- bench

BENCH_SMALL = ["--quick", "--plant", "ncf_integrator", "--orders", "0,1", "--repeats", "1",
               "--no-hinfsyn"]


def test_bench_writes_under_the_current_folder(tmp_path, monkeypatch, capsys):
    """From any folder: the default output folder is ./bench_results, --json wraps the doc."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    proc = main_inproc(capsys, "bench", *BENCH_SMALL, "--json")
    assert proc.returncode == 0, proc.stderr
    obj = strict_json(proc.stdout)
    assert obj["ok"] is True and obj["command"] == "bench"
    doc = obj["result"]
    assert doc["schema"] == "hinf_casadi.bench.full_vs_reduced/1"
    assert doc["command"][:2] == ["hinf-casadi", "bench"] and doc["all_certified"] is True
    stem = "full_vs_reduced_ncf_integrator_quick"
    for suffix in (".json", ".md", ".png"):
        f = elsewhere / "bench_results" / f"{stem}{suffix}"
        assert f.stat().st_size > 100, f
    assert strict_json((elsewhere / "bench_results" / f"{stem}.json").read_text()) == doc


def test_bench_passes_exit_status_and_relative_out(tmp_path, monkeypatch, capsys):
    from hinf_casadi.paper import benchmark

    seen = {}

    def fake_execute(args, *, command=None, progress=None):
        seen["out"] = Path(args.out).resolve()
        return 1, {"all_certified": False}, "table", {"json": Path(args.out) / "x.json"}

    monkeypatch.setattr(benchmark, "execute", fake_execute)
    monkeypatch.chdir(tmp_path)
    proc = main_inproc(capsys, "bench", "--quick", "--out", "rel", "--json")
    assert proc.returncode == 1 and strict_json(proc.stdout)["ok"] is False
    assert seen["out"] == (tmp_path / "rel").resolve()


def test_bench_bad_arguments(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(main_inproc(capsys, "bench", "--plant", "ncf_integrator",
                                      "--orders", "5"), 2,
                          "--orders '5'; allowed: comma-separated integers in [0, 1]")
    assert_one_line_error(main_inproc(capsys, "bench", "--repeats", "0"), 2,
                          "--repeats 0; allowed range: >= 1")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- demo


def _demo():
    spec = importlib.util.spec_from_file_location("demo", REPO / "scripts" / "demo.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("orders", [["9"], ["4", "2.5"], ["-1"]])
def test_demo_bad_orders_exit_2_with_one_line(tmp_path, capsys, orders):
    out = tmp_path / "out"
    assert _demo().main(["--orders", *orders, "--out", str(out)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and "Traceback" not in cap.err
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("demo: error: --orders ")
    assert "allowed: integers in [0, 8]" in lines[0]
    assert not out.exists()


def test_demo_parse_orders():
    demo = _demo()
    assert demo.parse_orders(["4", "2.0", "0", "8"], 8) == [4, 2, 0, 8]
    with pytest.raises(ValueError, match=r"--orders 2\.5; allowed: integers in \[0, 8\]"):
        demo.parse_orders(["2.5"], 8)
