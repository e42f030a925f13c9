"""The compiled fixed-order NLP (issue 22): no Python inside IPOPT, the VM fallback, the cache."""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.synthesis.fixed_order import compiled, fixed_order_synthesis


def _python_frames_inside_casadi(run):
    """Names of the Python functions entered while a CasADi Function call (IPOPT's included)
    is running, except CasADi's and numpy's own argument conversions at the call boundary
    (``DM_from_array``, ``shape``, ...); the result of ``run()``."""
    inside, seen = [0], []

    def prof(frame, event, arg):
        name = getattr(arg, "__name__", "")
        if event == "c_call" and name == "Function_call":
            inside[0] += 1
        elif event in ("c_return", "c_exception") and name == "Function_call":
            inside[0] -= 1
        elif event == "call" and inside[0] > 0:
            path = frame.f_code.co_filename.replace("\\", "/")
            if not any(f"/{pkg}/" in path for pkg in ("casadi", "numpy")):
                seen.append(frame.f_code.co_name)

    sys.setprofile(prof)
    try:
        out = run()
    finally:
        sys.setprofile(None)
    return seen, out


class _Square(ca.Callback):
    """A Python callback (the positive control of the detector)."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("square_cb", {})

    def eval(self, arg):
        return [arg[0] ** 2]


def test_no_python_runs_inside_ipopts_loop():
    """A whole design (order 1, chained from order 0) enters no Python function while any
    CasADi function, IPOPT's solvers included, runs; a Callback inside one is detected."""
    cb = _Square()
    x = ca.MX.sym("x")
    f = ca.Function("with_callback", [x], [cb(x - 1.0)])
    seen, _ = _python_frames_inside_casadi(lambda: f(3.0))
    assert "eval" in seen          # the detector sees a Python callback

    plant = hc.paper.reference_plant("ncf_unstable")
    seen, d = _python_frames_inside_casadi(lambda: fixed_order_synthesis(plant, 1, seed=0))
    assert d.stable and d.controller.nstates == 1
    assert seen == []


def test_vm_fallback_warns_without_a_compiler(monkeypatch, tmp_path):
    """No compiler: CasADi's virtual machine, one HinfCasadiWarning saying so, same answer."""
    monkeypatch.setenv("HINF_CASADI_COMPILER", "none")
    monkeypatch.setenv("HINF_CASADI_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "_WARNED", set())
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    problem = {"x": x, "p": p, "f": ca.sumsqr(x - p), "g": x[0] + x[1]}
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    with pytest.warns(hc.HinfCasadiWarning, match="no C compiler found.*virtual machine"):
        s = compiled.compiled_nlpsol("vm_check", problem, opts, "vm-check-structure")
    assert s.mode == "vm" and s.path is None
    r = s.solvers["main"](x0=[0.0, 0.0], p=2.0, lbg=1.0, ubg=1.0)
    np.testing.assert_allclose(np.asarray(r["x"]).ravel(), [0.5, 0.5], atol=1e-7)
    assert list(tmp_path.iterdir()) == []      # nothing generated or compiled


def test_cache_key_is_the_structure_and_one_process_compiles(monkeypatch, tmp_path):
    """The library name depends on the structure string only (not on the numbers, which are
    parameters); a second claimant of a library being compiled waits instead of compiling."""
    monkeypatch.setenv("HINF_CASADI_CACHE", str(tmp_path))
    a = compiled._digest("structure A", "cc")
    assert a == compiled._digest("structure A", "cc")
    assert a != compiled._digest("structure B", "cc")
    target = tmp_path / f"lib-{a}.so"
    assert compiled._take_lock(target)
    assert not compiled._take_lock(target)      # another process holds it: no second compile
    compiled._lock_path(target).unlink()
    assert compiled._take_lock(target)


@pytest.mark.skipif(compiled.shutil.which("flock") is None, reason="flock(1) not installed")
def test_background_compiles_take_turns_and_skip_a_built_library(tmp_path):
    """Two processes' compiles of one structure: the compiler runs once, and never twice at
    the same time (the machine-wide slot), whoever starts first."""
    import subprocess
    import time

    log = tmp_path / "log"
    fake_cc = tmp_path / "fake_cc"
    # records its start and end, takes 0.3 s, writes the -o file
    fake_cc.write_text("#!/bin/sh\n"
                       f"echo start >> {log}\n"
                       "sleep 0.3\n"
                       "while [ $# -gt 0 ]; do if [ \"$1\" = -o ]; then touch \"$2\"; fi; "
                       "shift; done\n"
                       f"echo end >> {log}\n")
    fake_cc.chmod(0o755)
    target = tmp_path / "lib.so"
    other = tmp_path / "other.so"
    procs = []
    for tgt in (target, target, other):
        src_dir = tmp_path / f"gen-{len(procs)}"
        src_dir.mkdir()
        src = src_dir / "x.c"
        src.write_text("int x;\n")
        procs.append(subprocess.Popen(compiled._compile_command(str(fake_cc), src, tgt)))
        time.sleep(0.05)
    assert [p.wait(timeout=30) for p in procs] == [0, 0, 0]
    assert target.exists() and other.exists()
    lines = log.read_text().split()
    # target once (the second found it built), other once, strictly one after the other
    assert lines == ["start", "end", "start", "end"]
