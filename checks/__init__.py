"""The claims of Moreau, Ishimoto, Gaffney & Walker (2021), as data, and their checks.

Importing the package declares what its witness searches sample: the physical values of
the spheroid's shape symbols (``0 < E, e < 1``, ``1 < r < 10``), with the paper's seed.
"""

from kalman.claims.registry import register_sampling
from kalman.systems.faxen import PARAMETER_RANGES

#: the seed of every witness search of the paper's claims
WITNESS_SEED = 20210601

register_sampling(PARAMETER_RANGES, seed=WITNESS_SEED)
