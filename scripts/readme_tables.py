"""Copy the tables of the committed benchmark results into README.md (or check them).

A table in the README is enclosed by two markers naming its source::

    <!-- table: benchmarks/results/tradeoff.md #1 -->
    | ... |
    <!-- /table -->

``#N`` is the N-th Markdown table of that file (1-based). ``python
scripts/readme_tables.py`` rewrites every marked table from its source;
``--check`` exits 1 if any differs (the test suite runs the check), so the README
cannot quote figures that the committed results do not hold.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MARK = re.compile(r"^<!-- table: (?P<src>\S+) #(?P<n>\d+) -->\n(?P<body>.*?)^<!-- /table -->$",
                  re.M | re.S)


def tables(text: str) -> list[str]:
    """The Markdown tables of a text: runs of lines starting with '|'."""
    out, cur = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            cur.append(line)
        elif cur:
            out.append("\n".join(cur) + "\n")
            cur = []
    if cur:
        out.append("\n".join(cur) + "\n")
    return out


def refresh(readme: str, root: Path = ROOT) -> tuple[str, list[str]]:
    """(README with every marked table replaced from its source, list of stale sources)."""
    stale = []

    def sub(m):
        src, n = m.group("src"), int(m.group("n"))
        found = tables((root / src).read_text(encoding="utf-8"))
        if not 1 <= n <= len(found):
            raise SystemExit(f"README: {src} has {len(found)} table(s); asked for #{n}")
        if m.group("body") != found[n - 1]:
            stale.append(f"{src} #{n}")
        return f"<!-- table: {src} #{n} -->\n{found[n - 1]}<!-- /table -->"

    return MARK.sub(sub, readme), stale


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a table is stale")
    args = ap.parse_args(argv)
    path = ROOT / "README.md"
    new, stale = refresh(path.read_text(encoding="utf-8"))
    if args.check:
        for s in stale:
            print(f"README.md: the table from {s} is stale", file=sys.stderr)
        return 1 if stale else 0
    path.write_text(new, encoding="utf-8")
    print(f"README.md: {len(stale)} table(s) refreshed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
