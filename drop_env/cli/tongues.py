"""``drop-env tongues``: the tongue map, which polygon constant forcing builds where.

Runs every cell of an (a′, f′) grid from the environments' reset state under constant
forcing, twice (the reset state and a neighbouring tongue's state), and writes
``DIR/tongues.npz`` (every cell's fields, loadable with
``drop_env.analysis.tongues.load_tongue_map``), ``DIR/summary.json`` and
``DIR/summary.md`` (per lobe count: where it settles, the best and the fastest cell;
the multistable cells; the fold line) and the figures ``tongues.png`` and
``tongues_details.png`` (into ``--figures``, default DIR). Chunks are cached in
``DIR/.cache`` (or ``--cache``): an interrupted map resumes where it stopped.

With ``--dt-study 0.02,0.01,...`` it runs the grid at each of these RK4 steps and at
``--reference-dt`` and writes instead how often each step gives the reference's
verdicts (``DIR/steps.json``, ``DIR/steps.md``) and each step's map
(``DIR/tongues_dt<dt>.npz``).
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from ..kernel.backends import BACKENDS
from .simulate import _number, _positive_int


def _pair(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a pair lo,hi, e.g. 0,8") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
        raise argparse.ArgumentTypeError(f"{text!r} must be 0 <= lo <= hi, e.g. 0,8")
    return lo, hi


def _steps(text: str) -> tuple[float, ...]:
    try:
        steps = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of steps, e.g. 0.02,0.01") from None
    if not all(math.isfinite(v) and v > 0 for v in steps):
        raise argparse.ArgumentTypeError(f"{text!r}: every step must be a positive number")
    return steps


def add_parser(subparsers) -> argparse.ArgumentParser:
    from ..analysis.chunks import EXECUTORS
    from ..analysis.tongues import TongueProtocol

    d = TongueProtocol()
    p = subparsers.add_parser("tongues", help="map the lobe count constant forcing builds over (a′, f′)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, help="output folder (created if missing)")
    p.add_argument("--figures", type=Path, default=None, help="folder of the figures (default: --out)")
    p.add_argument("--cache", type=Path, default=None, help="chunk cache folder (default: OUT/.cache)")
    grid = p.add_argument_group("grid")
    grid.add_argument("--a-range", type=_pair, default=(0.0, 8.0), help="a′ range lo,hi (default 0,8)")
    grid.add_argument("--a-step", type=_number(0.0, strict=True), default=0.25, help="a′ spacing (default 0.25)")
    grid.add_argument("--f-range", type=_pair, default=(0.2, 2.0), help="f′ range lo,hi (default 0.2,2)")
    grid.add_argument("--f-step", type=_number(0.0, strict=True), default=0.01,
                      help="f′ spacing (default 0.01: a tongue 0.02 wide covers two cells)")
    run = p.add_argument_group("protocol")
    run.add_argument("--dt", type=_number(0.0, strict=True), default=0.04,
                     help="RK4 step (default 0.04: it gives the verdicts of dt = 0.001, see docs/TONGUES.md)")
    run.add_argument("--duration", type=_number(0.0, strict=True), default=d.duration,
                     help=f"time each start is forced (default {d.duration:g})")
    run.add_argument("--window", type=_number(0.0, strict=True), default=d.window,
                     help=f"final part read for the dominant lobe count and ratio (default {d.window:g})")
    run.add_argument("--chunk", type=_positive_int, default=d.chunk, help=f"cells per batched kernel run (default {d.chunk})")
    run.add_argument("--backend", choices=BACKENDS, default="numba", help="kernel backend (default numba)")
    run.add_argument("--executor", choices=EXECUTORS, default="local",
                     help="where chunks run (default local: one after the other in this process)")
    run.add_argument("--address", default=None, help="cluster address of a distributed executor")
    run.add_argument("--no-progress", action="store_true", help="no progress bars")
    study = p.add_argument_group("step study")
    study.add_argument("--dt-study", type=_steps, default=None,
                       help="comma-separated candidate RK4 steps to compare with --reference-dt on this grid")
    study.add_argument("--reference-dt", type=_number(0.0, strict=True), default=0.001,
                       help="the reference step of --dt-study (default 0.001)")
    return p


def _grid(lo: float, hi: float, step: float):
    import numpy as np

    n = int(round((hi - lo) / step)) + 1
    if n < 1 or abs(lo + (n - 1) * step - hi) > 1e-9 * max(1.0, hi):
        raise ValueError(f"range {lo:g},{hi:g} is not a whole number of steps {step:g}; change the range or the step")
    return np.round(lo + step * np.arange(n), 10)


def run(args) -> int:
    import numpy as np

    from ..analysis.modes import linear_modes
    from ..analysis.tongue_report import write_tongue_report
    from ..analysis.tongues import TongueProtocol, tongue_map, tongue_scene
    from ..network.network import Network

    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file; give a folder")
    av, fv = _grid(*args.a_range, args.a_step), _grid(*args.f_range, args.f_step)
    A, F = np.meshgrid(av, fv, indexing="ij")
    protocol = TongueProtocol(duration=args.duration, window=args.window, chunk=args.chunk)
    cache = args.cache if args.cache is not None else args.out / ".cache"

    def one_map(dt):
        t0 = time.perf_counter()
        m = tongue_map(tongue_scene(dt), A.ravel(), F.ravel(), protocol, backend=args.backend, cache_dir=cache,
                       executor=args.executor, address=args.address, progress=not args.no_progress)
        return m, time.perf_counter() - t0

    if args.dt_study is not None:
        return _step_study(args, one_map)
    tmap, elapsed = one_map(args.dt)
    modes = linear_modes(Network.from_spec(tmap.scene.network))
    paths = write_tongue_report(tmap, args.out, figures_dir=args.figures, modes=modes)
    print(f"{A.size} cells ({av.size} a′ × {fv.size} f′) in {elapsed:.0f} s; wrote "
          + ", ".join(str(p) for p in paths.values()))
    return 0


def _step_study(args, one_map) -> int:
    import json

    from ..analysis.tongue_steps import agreement_markdown, step_agreement

    args.out.mkdir(parents=True, exist_ok=True)
    reference, t_ref = one_map(args.reference_dt)
    reference.save(args.out / f"tongues_dt{args.reference_dt:g}.npz")
    rows = []
    for dt in args.dt_study:
        m, elapsed = one_map(dt)
        m.save(args.out / f"tongues_dt{dt:g}.npz")
        rows.append({**step_agreement(m, reference), "seconds": round(elapsed, 1)})
    doc = {"reference_seconds": round(t_ref, 1), "rows": rows}
    (args.out / "steps.json").write_text(json.dumps(doc, indent=1) + "\n")
    table = agreement_markdown(rows)
    (args.out / "steps.md").write_text(table)
    print(table + f"reference dt = {args.reference_dt:g} ({t_ref:.0f} s); wrote {args.out / 'steps.json'}")
    return 0
