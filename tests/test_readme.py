"""The README runs: every ``python`` block executes, in order, in a fresh folder.

The blocks share one namespace, as a reader pasting them into one session would. The
tables marked as copied from ``benchmarks/results/`` must equal their source
(``scripts/readme_tables.py``), so the README cannot quote figures the committed
results do not hold.
"""

from __future__ import annotations

import importlib.util
import re
import warnings
from pathlib import Path

import pytest

from hinf_casadi import HinfCasadiWarning

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
BLOCK = re.compile(r"^```python\n(.*?)^```$", re.M | re.S)


def _blocks() -> list[str]:
    return BLOCK.findall(README.read_text(encoding="utf-8"))


def test_the_readme_has_the_workflow_blocks():
    text = "\n".join(_blocks())
    for call in ("hc.synthesize(", "hc.robustness(", "hc.implement(", "hc.io.read_frf_csv(",
                 "hc.identify_actuator(", "hc.sweep("):
        assert call in text, f"no README example calls {call}"


def test_every_python_block_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "__readme__"}
    for i, src in enumerate(_blocks(), start=1):
        code = compile(src, f"README.md python block {i}", "exec")
        with warnings.catch_warnings():
            warnings.simplefilter("error", DeprecationWarning)   # the README uses current names
            # the toolkit's own notes (e.g. "not passive as implemented") are what a reader
            # sees printed; they are not failures of the example
            warnings.simplefilter("ignore", HinfCasadiWarning)
            exec(code, namespace)
    import matplotlib.pyplot as plt

    plt.close("all")


def test_the_tables_match_the_committed_results():
    spec = importlib.util.spec_from_file_location("readme_tables",
                                                  ROOT / "scripts" / "readme_tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = README.read_text(encoding="utf-8")
    assert mod.MARK.search(text), "no marked table"
    _, stale = mod.refresh(text, ROOT)
    assert not stale, f"stale README tables (run scripts/readme_tables.py): {stale}"


@pytest.mark.parametrize("script", ["table2.py", "table3.py", "demo.py"])
def test_the_scripts_the_readme_names_exist(script):
    assert (ROOT / "scripts" / script).is_file()
