#!/usr/bin/env bash
# The test command: set-up, the layer contracts (import-linter), the package-cycle check, ruff,
# then pytest in parallel (pytest-xdist, one worker per core). Arguments go to pytest
# (`-m unit`, `-m "sim or e2e"`, a path). FGTIP_FULL=1 also runs the long (slow-marked) tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/lint-imports --no-cache
.venv/bin/python scripts/package_cycles.py
.venv/bin/ruff check .
exec .venv/bin/python -m pytest -n auto "$@"
