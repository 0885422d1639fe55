"""The studies behind docs/BASELINES.md: ``python -m agents.results --help``.

The command line of :mod:`agents.studies`; ``--out docs`` regenerates docs/ on purpose.
"""
import sys

from agents.studies.v0 import main

if __name__ == "__main__":
    sys.exit(main())
