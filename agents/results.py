"""The studies behind docs/BASELINES.md: ``python -m agents.results --help``.

The command line of the one study driver (:mod:`agents.studies.driver`); ``--out docs``
regenerates docs/ on purpose.
"""
import sys

from agents.studies.driver import main

if __name__ == "__main__":
    sys.exit(main())
