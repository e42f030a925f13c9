"""Benchmark: full order vs balanced truncation vs direct fixed order.

A thin wrapper of :mod:`hinf_casadi.paper.benchmark` (which ``hinf-casadi bench``
runs too) that writes into ``./bench_out`` by default, and into the committed
``benchmarks/results`` only with ``--update-results``::

    python benchmarks/full_vs_reduced.py [--quick] [--plant NAME] [--orders 1,2,4]
                                         [--repeats 3] [--seed 0] [--out DIR] [--json]
                                         [--update-results]

See :mod:`hinf_casadi.paper.benchmark` for what is measured and the JSON schema.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hinf_casadi.paper.benchmark import controller_from_json, run  # noqa: F401 - re-exported
from hinf_casadi.paper.benchmark import main as _main

RESULTS = Path(__file__).resolve().parent / "results"
DEFAULT_OUT = Path("bench_out")


def main(argv=None) -> int:
    """Run the benchmark; return the exit status (0 ok, 1 uncertified, 2 bad arguments)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    update = "--update-results" in argv
    if update:
        argv.remove("--update-results")
        if any(a == "--out" or a.startswith("--out=") for a in argv):
            print("full_vs_reduced: --out and --update-results exclude each other",
                  file=sys.stderr)
            return 2
    return _main(argv, prog="full_vs_reduced", default_out=RESULTS if update else DEFAULT_OUT)


if __name__ == "__main__":
    sys.exit(main())
