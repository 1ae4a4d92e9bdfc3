"""Default sample counts of the analyses, in a module light enough for the CLI to read at start-up.

Each carries the reason for its value; the analysis modules import them from here.
"""

DEFAULT_SAMPLES = 20_000  # p99 then has a 95 % bootstrap interval of about +-1 % of its value
DEFAULT_SOBOL_SAMPLES = 1024  # base samples N (a power of 2): the 95 % intervals of S1 and ST are
# then about +-0.03 on the paper drive, enough to rank six groups
DEFAULT_OPT_SAMPLES = 4000  # assemblies in the optimisation sample: its p95 is within ~1.5 % (95 %
# interval), fine enough to place the optimum; the verification run gives the quotable yield
DEFAULT_VERIFY_SAMPLES = 20_000  # fresh assemblies for the verification: yield known to +-0.3 % at 95 %
