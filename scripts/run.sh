#!/usr/bin/env bash
# The main job: the whole estimation in the sim cell (python -m fgtip.session; with no arguments
# the box, one trial, output under runs/). Arguments pass through, e.g. --object monitor --trials 10.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m fgtip.session "$@"
