#!/usr/bin/env bash
# Install what the tests need (scripts/setup.sh) and run the default test suite.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m slow` runs only the long runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
exec python -m pytest tests -q "$@"
