#!/usr/bin/env bash
# Set up .venv (if missing), install the package, run the main job on the paper's defaults.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/_venv.sh" ""
cd "$ROOT"
export MPLBACKEND=Agg
exec "$ROOT/.venv/bin/python" "$ROOT/scripts/demo.py" "$@"
