#!/usr/bin/env bash
# Set up .venv (if missing), install the package with its test extra, lint, run pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/_venv.sh" "[test]"
cd "$ROOT"
"$ROOT/.venv/bin/python" -m ruff check hinf_casadi tests benchmarks scripts
export MPLBACKEND=Agg
exec "$ROOT/.venv/bin/python" -m pytest "$@"
