#!/usr/bin/env bash
# The main job. Until fgtip.session exists: generate the bundled example trials and estimate them.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m fgtip.example "$@"
