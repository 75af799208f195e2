"""Names and defaults of the ranking options.

Kept free of numpy and the solvers so that the command line can build its parser
(``fixvise --help``) without importing them.
"""

METHODS = ("fast", "conic")  # metric names and defaults: ranking.registry
DEFAULT_TIME_LIMIT = 20.0  # seconds for the set-cover MILPs of a family together
