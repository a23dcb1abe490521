#!/usr/bin/env bash
# The linters, as CI and pre-commit run them: the formatter in check mode, then the linter, both
# with the configuration in pyproject.toml ([tool.ruff]).  Extra arguments go to `ruff check`
# (e.g. --fix).  Exits non-zero on the first tool that finds something.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
RUFF=(ruff)
command -v ruff >/dev/null 2>&1 || RUFF=("$PY" -m ruff)
paths=(src plugins tests benchmarks examples scripts)
"${RUFF[@]}" format --check "${paths[@]}"
"${RUFF[@]}" check "$@" "${paths[@]}"
