"""Where a benchmark writes: ``--out`` (default ``./bench_out``), or the committed results.

Every benchmark script takes the same two flags. Without ``--update-results`` nothing
under ``benchmarks/results/`` changes, so a rerun leaves the checkout clean; with it the
run replaces the committed figures that the README quotes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

#: the committed results (changed only with --update-results)
RESULTS = Path(__file__).resolve().parent / "results"
#: default output folder, relative to the current directory
DEFAULT_OUT = Path("bench_out")


def add_out_arguments(ap: argparse.ArgumentParser) -> None:
    """Add ``--out DIR`` and ``--update-results`` to a benchmark's parser."""
    ap.add_argument("--out", metavar="DIR", default=None,
                    help=f"output folder (default ./{DEFAULT_OUT}; created if missing)")
    ap.add_argument("--update-results", action="store_true",
                    help=f"write to the committed results folder {RESULTS} instead")


def out_dir(args: argparse.Namespace) -> Path:
    """The folder chosen by the flags of :func:`add_out_arguments` (created)."""
    if args.update_results and args.out is not None:
        raise SystemExit("--out and --update-results exclude each other")
    path = RESULTS if args.update_results else Path(args.out or DEFAULT_OUT)
    path.mkdir(parents=True, exist_ok=True)
    return path
