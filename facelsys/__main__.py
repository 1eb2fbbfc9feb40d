"""`python -m facelsys`: the same as the `facelsys` command."""

import sys

from facelsys.launch import main

sys.exit(main())
