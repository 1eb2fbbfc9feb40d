"""Hypothesis profiles: random examples on a developer's machine (new cases keep being
explored), the same examples on every CI run (a rare case found by luck must not turn CI red
on one run and green on the next; found cases are kept as explicit tests instead).
`.ci/run` sets FACELSYS_HYPOTHESIS_PROFILE=ci."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev")
settings.load_profile(os.environ.get("FACELSYS_HYPOTHESIS_PROFILE", "dev"))
