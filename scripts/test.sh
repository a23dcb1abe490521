#!/usr/bin/env bash
# Install shapeparam with its test extras, the plugins in plugins/ and (where a Fortran compiler
# can be had) the aerodynamics extra, then run the test suite.  Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
# The suite solves many small dense systems: one BLAS thread each is faster than threads that
# contend for 2 cores (and far faster on a loaded machine).
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}

if ! command -v gfortran >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gfortran >/dev/null
  else
    echo "note: gfortran is missing, so the optional aerodynamics tests will be skipped" >&2
  fi
fi

# ---- studio browser tests: Debian's chromium + chromedriver (tests/test_studio_browser.py drives
# ---- it headless through Playwright; they skip without it, and fail when CI=true)
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
  else
    echo "note: chromium is missing, so the studio's browser tests will be skipped" >&2
  fi
fi
# ---- end of the studio browser block

plugins=()
for p in plugins/*/; do
  [ -f "$p/pyproject.toml" ] && plugins+=(-e "$p")
done
"$PY" -m pip install -q --disable-pip-version-check -e ".[test,studio,browser-test]" "${plugins[@]}"
if command -v gfortran >/dev/null 2>&1; then
  "$PY" -m pip install -q --disable-pip-version-check -e ".[test,aero]"
  # pytsfoil builds its Fortran core on first import: do it once, outside the timed tests
  "$PY" -c "import pytsfoil" >/dev/null 2>&1 || echo "note: pytsfoil did not build; aero tests will skip" >&2
fi
"$PY" -m pytest "$@"
