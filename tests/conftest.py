"""Shared pytest configuration: the hypothesis profile ``ci``, loaded by default.

``ci`` is derandomized (every run draws the same examples), has no deadline
and keeps ``max_examples`` modest for a small shared machine.  Another
registered profile can be chosen with ``HYPOTHESIS_PROFILE``.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=15)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
