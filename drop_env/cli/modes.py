"""``drop-env modes``: the linear modes of the relaxed network and their lobe content.

Writes ``DIR/modes.csv`` (one row per mode: frequency, symmetry class, and per ring the
share of every lobe count in its radial and tangential displacement), ``DIR/modes.json``
(the same, per ring as arrays), ``DIR/modes.md`` (a summary table) and
``DIR/modes.png`` (frequency against the outer ring's lobe count, or ``--figure``).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..network.rules import RULES
from .simulate import _layers


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("modes", help="linear modes of the relaxed network: frequencies and lobe content",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, help="output folder (created if missing)")
    p.add_argument("--figure", type=Path, default=None, help="path of the figure (default DIR/modes.png)")
    p.add_argument("--rule", choices=RULES, default="triangulated", help="connectivity rule (default triangulated)")
    p.add_argument("--layers", type=_layers, default="1,8,16,24",
                   help="masses per layer from the centre out (default 1,8,16,24)")
    return p


def run(args) -> int:
    from ..analysis.modes import linear_modes, write_modes
    from ..network.network import Network
    from ..network.spec import NetworkSpec

    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file; give a folder")
    modes = linear_modes(Network.from_spec(NetworkSpec(rule=args.rule, layers=args.layers)))
    paths = write_modes(modes, args.out, figure=args.figure)
    f = np.delete(modes.frequencies, modes.zero_modes)
    print(f"{modes.n_modes} modes ({modes.zero_modes.size} zero), f = {f.min():.4f} .. {f.max():.4f}; "
          f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0
