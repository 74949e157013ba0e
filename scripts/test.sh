#!/usr/bin/env bash
# Set up, then run the test suite on one worker process per core (pytest-xdist; a test file's tests
# stay on one worker, so its module fixtures are made once). Extra arguments go to pytest (e.g.
# -k spec, -x; -n 0 runs in this one process).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# Bytecode is cached (in __pycache__/, ignored by git) even where the environment turns it off: every
# worker otherwise compiles and assertion-rewrites some 660 modules again (collection 11 s -> 5 s),
# and so does each of the interpreters the tests start.
unset PYTHONDONTWRITEBYTECODE
# The files run in the order tests/conftest.py gives them (long ones first), not in xdist's (the files
# of the most tests first, which are the cheap parametrized ones).
exec .venv/bin/python -m pytest -n auto --dist loadfile --no-loadscope-reorder "$@"
