"""``drop-env reproduce``: the paper's figures, its regime map and the reproduction study.

Writes ``DIR/REPRODUCTION.md`` and ``DIR/figures/*.png|gif``; the regime map's chunks are
cached in ``DIR/.cache`` (or ``--cache``), so an interrupted run resumes. ``--out docs``
regenerates the project's own report. About 30 minutes on 2 cores; ``--quick`` is a
few-minute smoke test of the same pipeline whose numbers are not the study's.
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
                   help="the Ray cluster (ray.init's address: auto, HOST:PORT, ray://HOST:PORT; default: "
                        "RAY_ADDRESS, else a cluster started on this machine, else a new local one)")
    return p


def run(args) -> int:
    from ..analysis.reproduce import reproduce

    path = reproduce(args.out, quick=args.quick, progress=not args.no_progress, cache=args.cache,
                     executor=args.executor, address=args.address)
    print(f"wrote {path}")
    return 0
