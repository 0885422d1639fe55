"""The transition map: which held shape each controller steers into which, how often, how soon.

    python -m agents.transitions [--seeds 4] [--controllers best-constant,...] [--pairs 8:4 relaxed:5 ...]
                                 [--out DIR] [--cache DIR] [--executor ray] [--json]

From the round drop and from each shape a constant holds (4, 5, 7, 8, 9, 10 lobes) to
every other (36 pairs), on DropPolygon-v2 at nominal dynamics, by the controllers of
:mod:`agents.studies.transition_controllers` (best-constant, searched-constant, quench,
cmaes, planner). The estimate of the cost is printed first; every
map, search and episode is a cached chunk (``--cache``, default ``--out``/cache), so a
killed run continues where it stopped and a rerun computes nothing. With ``--out`` it
writes ``DIR/data/transitions/transitions.json``, ``DIR/figures/transitions.png`` and
``DIR/TRANSITIONS.md`` (``--out docs`` regenerates docs/; ``make docs-transitions``);
nothing is written outside ``--out`` and ``--cache`` (without either, the chunks live in
a temporary folder removed at the end). The last line printed is JSON: ``pairs``, the
pairs reached per controller (None: not run), the median time to target per controller
over the pairs every run controller reaches; with ``--json`` every figure.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

PROG = "python -m agents.transitions"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # bad input: one line, exit 2
        print(f"transitions: {message}", file=sys.stderr)
        raise SystemExit(2)


def _fail(message: str):
    print(f"transitions: {message}", file=sys.stderr)
    raise SystemExit(2)


def main(argv=None) -> int:
    from drop_env.analysis.chunks import EXECUTORS

    from agents.studies import transitions as tr
    from agents.studies.transition_controllers import CONTROLLERS, parse_controllers

    d = tr.Settings()
    p = _Parser(prog=PROG, description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, default=d.seeds, help=f"episodes per pair and controller (default {d.seeds})")
    p.add_argument("--controllers", default=",".join(CONTROLLERS),
                   help=f"comma-separated, some of {','.join(CONTROLLERS)} (default all)")
    p.add_argument("--pairs", nargs="+", default=None, metavar="FROM:TO",
                   help="pairs to run, e.g. 8:4 relaxed:5 (default all 36)")
    p.add_argument("--steps", type=int, default=d.steps, help=f"steps per episode (default {d.steps}, the id's)")
    p.add_argument("--grid", type=int, nargs=2, default=d.grid, metavar=("NA", "NF"),
                   help="the constant map's grid over the box (default 25 19)")
    p.add_argument("--map-seeds", type=int, default=d.map_seeds, help=f"episodes per start and cell of the map "
                                                                      f"(default {d.map_seeds})")
    cma = p.add_argument_group("CMA-ES budget per pair")
    cma.add_argument("--segments", type=int, default=d.segments, help=f"schedule segments (default {d.segments})")
    cma.add_argument("--popsize", type=int, default=d.popsize, help=f"candidates a generation (default {d.popsize})")
    cma.add_argument("--episodes", type=int, default=d.episodes,
                     help=f"training episodes a candidate (default {d.episodes})")
    cma.add_argument("--generations", type=int, default=d.generations, help=f"generations (default {d.generations})")
    cma.add_argument("--sigma0", type=float, default=d.sigma0, help=f"initial step size (default {d.sigma0})")
    p.add_argument("--out", type=Path, default=None, help="folder of the data, figure and TRANSITIONS.md")
    p.add_argument("--cache", type=Path, default=None, help="chunk cache folder (default: OUT/cache)")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where the searches and episodes run (default local)")
    p.add_argument("--address", default=None, help="Ray cluster address (--executor ray; default a local cluster)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--json", action="store_true", help="put every figure into the last line's JSON")
    args = p.parse_args(argv)

    try:
        if args.seeds < 1:
            raise ValueError(f"--seeds {args.seeds} must be >= 1")
        names = parse_controllers(args.controllers)
        pairs = list(dict.fromkeys(tr.parse_pair(t) for t in args.pairs)) if args.pairs else list(tr.PAIRS)
        settings = tr.Settings(seeds=args.seeds, steps=args.steps, grid=tuple(args.grid), map_seeds=args.map_seeds,
                               segments=args.segments, popsize=args.popsize, episodes=args.episodes,
                               generations=args.generations, sigma0=args.sigma0)
        if args.address is not None and args.executor != "ray":
            raise ValueError(f"--address {args.address} is for --executor ray")
        for path, flag in ((args.out, "--out"), (args.cache, "--cache")):
            if path is not None and path.exists() and not path.is_dir():
                raise ValueError(f"{flag} {path} is a file; give a folder")
    except ValueError as err:
        _fail(str(err))

    with tempfile.TemporaryDirectory(prefix="drop-transitions-") as scratch:
        cache = args.cache or (args.out / "cache" if args.out is not None else Path(scratch))
        try:
            result = tr.run(settings, pairs, names, cache=cache, pool=str(cache.resolve()),
                            executor=args.executor, address=args.address, progress=not args.no_progress,
                            log=lambda line: print(line, file=sys.stderr, flush=True))
        except ValueError as err:  # a cache that cannot be written, a Ray cluster that cannot be joined
            _fail(str(err).splitlines()[0])
    if args.out is not None:
        from agents.studies.transitions_report import write

        argv_text = " ".join(sys.argv[1:]) if argv is None else " ".join(map(str, argv))
        paths = write(result, args.out, f"{PROG} {argv_text}".strip())
        print("transitions: wrote " + ", ".join(str(v) for v in paths.values()), file=sys.stderr)
    print(json.dumps(result if args.json else result["summary"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
