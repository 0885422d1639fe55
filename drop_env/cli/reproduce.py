"""drop-env reproduce: the paper's figures, its regime map and the reproduction study.

Writes OUT/REPRODUCTION.md and OUT/figures/*.png|gif. The regime map's chunks are cached
in OUT/.cache (or --cache), so an interrupted run resumes and a rerun reads the map back.
--out docs regenerates the project's own report.

Measured on this project's dev machine (2 cores shared with other jobs): 12.8 min with an
empty map cache (load ~4, numba's cache warm; an empty numba cache adds about 20 s), 3.1 min
with the map read back from the cache; --quick, a smoke test of the same pipeline whose
numbers are not the study's, 59 s from empty caches and 41 s with numba's warm (load 0.3-1.3).
"""
from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("reproduce", help="regenerate the paper's figures and REPRODUCTION.md",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="folder for REPRODUCTION.md and figures/ (e.g. docs)")
    p.add_argument("--quick", action="store_true", help="short runs and a small map: a smoke test, not the study")
    p.add_argument("--cache", default=None, help="folder for the regime map's chunks (default OUT/.cache)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="where the runs go: this process (default) or a Ray cluster, one task per batch "
                        "(needs pip install 'drop_env[ray]'; the same results either way)")
    p.add_argument("--address", default=None,
                   help="the Ray cluster to join (auto: RAY_ADDRESS, else the one `ray start` started here; "
                        "HOST:PORT; ray://HOST:PORT); default: a new local cluster of its own")
    return p


def run(args) -> int:
    from ..analysis.reproduce import reproduce

    path = reproduce(args.out, quick=args.quick, progress=not args.no_progress, cache=args.cache,
                     executor=args.executor, address=args.address)
    print(f"wrote {path}")
    return 0
