"""The example configurations under ``examples/`` parse, and their values mean what they say.

The paper example restates the defaults (a change to either shows here); the fixed-order
example is run through ``hinf-casadi design`` with its grid check; the sweep spec is
loaded into the ``hc.sweep`` arguments (running it is the sweep tests' job).
"""

from __future__ import annotations

import json
from pathlib import Path

from hinf_casadi import cli
from hinf_casadi.cli import config
from hinf_casadi.cli import sweep as cli_sweep

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_every_example_is_covered():
    assert sorted(p.name for p in EXAMPLES.glob("*.toml")) == [
        "dsp_design.toml", "paper_design.toml", "passive_order2.toml", "sweep_weights.toml"]


def test_paper_example_restates_the_defaults(tmp_path, capsys):
    """Every value written in the file equals the paper default it documents."""
    import tomllib

    doc = tomllib.loads((EXAMPLES / "paper_design.toml").read_text("utf-8"))
    defaults = config.paper_defaults()
    for section, table in doc.items():
        for key, value in table.items():
            if section == "output":
                continue
            assert defaults[section][key] == value, (section, key)


def test_passive_order2_example_runs(tmp_path, capsys, monkeypatch):
    """``design --config examples/passive_order2.toml``: an order-2 passive design."""
    monkeypatch.chdir(tmp_path)
    code = cli.main(["design", "--config", str(EXAMPLES / "passive_order2.toml"), "--json"])
    out = capsys.readouterr().out
    assert code == 0, out
    doc = json.loads(out)
    design = doc["design"]
    assert design["order"] == 2 and design["stable"]
    req = {r["name"]: r for r in design["requirements"]}
    assert req["Passivity(margin=1)"]["met"] and req["Passivity(margin=1)"]["value"] >= 1.0
    assert req["AddedDamping((100, 1000) Hz)"]["value"] > 100.0      # N s/m, worst over the box
    assert (tmp_path / doc["file"]).is_file()


def test_sweep_example_loads():
    spec = cli_sweep.load_spec(EXAMPLES / "sweep_weights.toml")
    assert spec["sweep"]["axes"] == {"order": ["full"], "Q": [0.64, 0.32, 0.16]}
    assert spec["pareto"]["objectives"] == ["max:min_added_damping", "max:alpha_sdof"]
    assert spec["sweep"]["seed"] == 0
