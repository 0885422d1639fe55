"""``python -m agents.search``: the one hyperparameter search, run by the executor asked for.

    python -m agents.search --id drop_env/DropPolygon-v1 --trials 6       # Optuna's TPE, here (the default)
    python -m agents.search --executor ray --samples 8 --seeds 3 --address auto   # Ray Tune, on a cluster

``--executor`` picks the executor; the other options are that executor's
(``python -m agents.search [--executor ray] --help`` lists them).
"""
from __future__ import annotations

import argparse
import sys

EXECUTORS = ("optuna", "ray")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    p.add_argument("--executor", choices=EXECUTORS, default="optuna")
    args, rest = p.parse_known_args(sys.argv[1:] if argv is None else list(argv))
    if args.executor == "ray":
        from agents.training.search.ray_executor import main as run
    else:
        from agents.training.search.optuna_executor import main as run
    return run(rest)
