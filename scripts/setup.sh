#!/usr/bin/env bash
# Create (or reuse) the project's virtual environment in .venv and install usv-torchrl into it.
# Idempotent: a second call with unchanged pyproject.toml does nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3
stamp=".venv/.installed-$(sha1sum pyproject.toml | cut -c1-12)"
if [ -f "$stamp" ]; then exit 0; fi
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
# torch 2.14.1 + torchrl 0.15.0 is the pair whose C++ extension (prioritized replay) loads.
# charts: the chart tests (tests/test_charts.py) and the real-waters suite's generator run in CI too.
.venv/bin/python -m pip install -q -e ".[dev,charts]"
rm -f .venv/.installed-*
touch "$stamp"
