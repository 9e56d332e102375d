#!/usr/bin/env bash
# The test command: set-up, ruff, then pytest in parallel (pytest-xdist, one worker per core);
# tests/test_layers.py runs the layer contracts (lint-imports) and the package-cycle check.
# Arguments go to pytest (`-m unit`, `-m "sim or e2e"`, a path). FGTIP_FULL=1 also runs the long
# (slow-marked) tests; FGTIP_BENCH=1 the session bench's whole bar (bench-marked, ~20 min a pose set).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
# Byte-code kept between the suite's Python processes (CLI tests, emulators, workers) in one
# folder outside the sources: a machine with PYTHONDONTWRITEBYTECODE set compiles the repo afresh in each.
export PYTHONDONTWRITEBYTECODE= PYTHONPYCACHEPREFIX="$PWD/.cache/pycache"
.venv/bin/python -m compileall -q -j 0 core fgtip planner drivers scenes >/dev/null  # part of the set-up
# One OpenMP thread per worker (read by open3d's clustering, normals and registration, and by
# OpenBLAS; the plane fit is single-threaded already): xdist runs a worker per core, and two
# workers' thread teams on two cores cost the perception tests a quarter of their time
# (docs/decisions/test-tiers.md).
export OMP_NUM_THREADS=1
exec .venv/bin/python -m pytest -n auto "$@"
