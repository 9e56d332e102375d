#!/usr/bin/env bash
# The test suite. FGTIP_FULL=1 also runs the long (slow-marked) tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m pytest "$@"
