#!/usr/bin/env bash
# The regression digests from Fortran cores built for other instruction sets than this
# machine's: for each meson cpu target (default: x86-64, the baseline without vector
# gathers, and x86-64-v3, AVX2), a build with -Csetup-args=-Dcpu=TARGET installed into
# build/targets/TARGET/site, and its digests checked against tests/test_regression.py's
# table (tests/digests_of_build.py). Run after scripts/setup.sh (.ci/run does).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(x86-64 x86-64-v3)
for t in "${targets[@]}"; do
  site="build/targets/$t/site"
  rm -rf "$site"
  echo "check_targets: building the core for -Dcpu=$t" >&2
  python -m pip install -q --no-build-isolation --no-deps --target "$site" \
    -Csetup-args=-Dcpu="$t" -Cbuild-dir="build/targets/$t/build" .
  python tests/digests_of_build.py "$site"
done
