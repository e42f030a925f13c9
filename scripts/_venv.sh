# Sourced by demo.sh and test.sh: create .venv if missing and install the package.
# Usage: . scripts/_venv.sh EXTRA   (EXTRA: "" or "[test]")
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${PYTHON:-python3}"
if [ ! -x "$ROOT/.venv/bin/python" ]; then
    "$PY" -m venv "$ROOT/.venv"
fi
VPY="$ROOT/.venv/bin/python"
"$VPY" -m pip install --quiet --disable-pip-version-check --upgrade pip >/dev/null 2>&1 || true
"$VPY" -m pip install --quiet --disable-pip-version-check -e "$ROOT$1"
