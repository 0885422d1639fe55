"""The command line: ``python -m drop_env COMMAND`` (or ``drop-env COMMAND``).

Each command is a module ``drop_env.cli.<name>`` listed in ``SUBCOMMANDS`` that defines
``add_parser(subparsers)`` (returning its parser) and ``run(args) -> int`` (the exit
code). Adding a command is adding its module and its name here.
"""
from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = ["simulate", "reproduce", "modes", "tongues"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drop-env",
        description="Spring-mass network model of polygonal oscillations of a vibrated liquid drop.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        module = importlib.import_module(f"{__name__}.{name}")
        module.add_parser(sub).set_defaults(_run=module.run, _parser_name=name)
    return parser


def main(argv=None) -> int:
    """Run one command; returns its exit code (0 also for --help, 2 for bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # argparse has printed its message (or the help)
        return 0 if exit_.code is None else int(exit_.code)
    try:
        return int(args._run(args))
    except ValueError as err:
        # By the project's convention a ValueError is bad user input whose message names
        # the value and the fix: print that, not a traceback.
        print(f"{parser.prog} {args.command}: error: {err}", file=sys.stderr)
        return 2
