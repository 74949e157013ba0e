#!/usr/bin/env bash
# Set up, then run the test suite on one worker process per core (pytest-xdist; a test file's tests
# stay on one worker, so its module fixtures are made once). Extra arguments go to pytest (e.g.
# -k spec, -x; -n 0 runs in this one process).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec .venv/bin/python -m pytest -n auto --dist loadfile "$@"
