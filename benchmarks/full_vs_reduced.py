"""Benchmark: full order vs balanced truncation vs direct fixed order.

A thin wrapper of :mod:`hinf_casadi.paper.benchmark` (which ``hinf-casadi bench``
runs too) that writes into ``benchmarks/results`` by default::

    python benchmarks/full_vs_reduced.py [--quick] [--plant NAME] [--orders 1,2,4]
                                         [--repeats 3] [--seed 0] [--out DIR] [--json]

See :mod:`hinf_casadi.paper.benchmark` for what is measured and the JSON schema.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hinf_casadi.paper.benchmark import controller_from_json, run  # noqa: F401 - re-exported
from hinf_casadi.paper.benchmark import main as _main

DEFAULT_OUT = Path(__file__).resolve().parent / "results"


def main(argv=None) -> int:
    """Run the benchmark; return the exit status (0 ok, 1 uncertified, 2 bad arguments)."""
    return _main(argv, prog="full_vs_reduced", default_out=DEFAULT_OUT)


if __name__ == "__main__":
    sys.exit(main())
