"""Hyperparameter search (Optuna here, or Ray Tune on a cluster): ``python -m agents.search --help``.

The command line of :mod:`agents.training.search`.
"""
import sys

from agents.training.search.cli import main

if __name__ == "__main__":
    sys.exit(main())
