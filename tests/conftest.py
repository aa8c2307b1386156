"""Hypothesis profiles: 'ci' (the default) is derandomized, so every run checks the same examples;
'stress' draws fresh random ones each run: HYPOTHESIS_PROFILE=stress .venv/bin/pytest."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("stress", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
