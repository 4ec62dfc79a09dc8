"""Section 3 and Appendix C: the randomised controls of the controllability clouds."""

from __future__ import annotations

#: The factor ``1/30`` of the perturbation in ``app:controllability``.
APPENDIX_C_AMPLITUDE = 1.0 / 30.0


#: The frequency multipliers ``10`` and ``100`` of ``app:controllability``.
APPENDIX_C_FREQUENCIES = (10.0, 100.0)
