"""Appendix A: Leishmania mexicana, its scales and the switching protocol of fig:leish."""

from __future__ import annotations

import math

from kalman.checks.experiments.response import Scales

#: Effective aspect ratio of Leishmania (Section 2, ``app:leish``).
LEISHMANIA_ASPECT_RATIO = 5.49


#: Our policy for ``fig:leish`` (the paper prints none): switch starts (s).
POLICY_SWITCH_TIMES = (0.2, 0.5, 0.8)


#: Our policy for ``fig:leish``: shear-rate levels (1/s), within the stated bound 10 /s.
POLICY_LEVELS = (0.0, 10.0, -10.0, 0.0)


#: The response times of ``app:leish`` (s): 1, 10 and 50 ms.
POLICY_RAMPS = (0.001, 0.01, 0.05)


#: Our initial heading for ``fig:leish`` (radians; the start is the origin).
POLICY_INITIAL_ANGLE = math.pi / 6


#: Leishmania: 10 um body (read as the length unit) swimming at 20 um/s (``app:leish``).
LEISHMANIA_SCALES = Scales(length=10.0, speed=20.0)
