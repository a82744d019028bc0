#!/usr/bin/env bash
# Install what the tests need (scripts/setup.sh) and run the default test suite.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m slow` runs only the long runs.
# The tests are spread over the machine's cores (pytest-xdist, one worker per core; each
# module's tests stay on one worker, so a module's runs are made once); `-n 0` runs serially.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
exec python -m pytest tests -q -n auto --dist loadscope "$@"
