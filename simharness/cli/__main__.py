"""`python -m simharness.cli`: the same as the `simharness` command."""

import sys

from simharness.cli import main

sys.exit(main())
