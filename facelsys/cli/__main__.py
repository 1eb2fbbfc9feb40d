"""`python -m facelsys.cli`: the same as the `facelsys` command."""

import sys

from facelsys.cli import main

sys.exit(main())
