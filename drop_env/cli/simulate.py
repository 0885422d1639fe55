"""``drop-env simulate``: one forced run of the network, written to a folder.

Writes ``DIR/run.npz`` (the recorded samples, the final state, the parameters, the
scene as JSON and the network), ``DIR/scene.json`` (scene and run parameters) and
``DIR/radii.png`` (outer-layer radii and the network at the end). The folder is created
and checked for writing before the run starts. Exit code 0 when the run finished, 1 when
it blew up (what was recorded before is still written), 2 for bad options (an output
folder that cannot be written among them), 130 when it was interrupted (Ctrl-C or
SIGTERM: the samples recorded until then are written, ``interrupted`` set in the files).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import signal
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from ..network.rules import RULES
from ..network.spec import NetworkSpec
from ..kernel.backends import BACKENDS
from ..physics.forces import DAMPING_LAWS
from ..physics.stability import Stability
from ..physics.tableaus import TABLEAUS
from ..scene import STARTS, Scene

# Substeps per kernel call: long enough that the call overhead vanishes, short enough
# that the progress bar moves several times a second and an interruption is answered
# within a fraction of a second (numba's compiled loop does not see signals).
CHUNK_SUBSTEPS = 20_000
# Refuse runs whose records would not fit in memory comfortably.
MAX_RECORD_BYTES = 4 * 2**30


def _number(low: float, *, strict: bool = False, hint: str = ""):
    """An argparse type: a finite float >= low (> low when strict)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number{hint}") from None
        ok = math.isfinite(value) and (value > low if strict else value >= low)
        if not ok:
            relation = ">" if strict else ">="
            raise argparse.ArgumentTypeError(f"{text} is not a finite number {relation} {low:g}{hint}")
        return value

    return parse


def _layers(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(n) for n in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of mass counts, e.g. 1,8,16,24") from None


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= 1, e.g. 10")
    return value


class _DefaultsFormatter(argparse.HelpFormatter):
    """Shows the default of every option that takes a value (not of flags or --out)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.nargs != 0 and action.default not in (None, argparse.SUPPRESS):
            text += " (default: %(default)s)"
        return text


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "simulate",
        help="run the forced network and write its records and a figure",
        description=(
            "Integrate the nondimensional model (paper eq. 7) of the spring-mass network under "
            "radial forcing a′ sin(2π f′ t′) and write DIR/run.npz, DIR/scene.json and "
            "DIR/radii.png. Times are nondimensional (t′), frequencies in cycles per unit t′."),
        epilog="Exit status: 0 finished, 1 the run blew up (records up to then are written), 2 bad options.",
        formatter_class=_DefaultsFormatter,
    )
    run = p.add_argument_group("run")
    run.add_argument("--a", type=_number(0.0, hint="; e.g. --a 4.8"), default=4.8,
                     help="forcing amplitude a′ (nondimensional force on every free mass)")
    run.add_argument("--f", type=_number(0.0, hint="; e.g. --f 1.38"), default=1.38,
                     help="forcing frequency f′ in cycles per unit of nondimensional time t′")
    run.add_argument("--t", type=_number(0.0, strict=True, hint="; e.g. --t 600"), default=100.0,
                     help="duration in nondimensional time t′ (the number of substeps is t/dt)")
    run.add_argument("--out", type=Path, required=True, help="output folder (created if missing)")
    run.add_argument("--perturbation", type=_number(0.0, hint="; e.g. --perturbation 0.01"), default=0.01,
                     help="standard deviation of the random start displacement of each free mass "
                          "coordinate (lengths in rest lengths); 0 keeps the lattice symmetry exactly")
    run.add_argument("--seed", type=int, default=0, help="seed of the start perturbation")
    run.add_argument("--record-every", type=_positive_int, default=10,
                     help="substeps between recorded samples (sample spacing = record_every * dt in t′)")
    run.add_argument("--record-velocities", action="store_true",
                     help="also record the velocities of every sample (the final velocities are always written)")
    run.add_argument("--backend", choices=BACKENDS, default="numba",
                     help="kernel: numba (fast) or numpy (the reference)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    model = p.add_argument_group("model")
    model.add_argument("--damping", choices=DAMPING_LAWS, default="axial",
                       help="damping law: axial = -b′(dΔ/dt)³ along the spring; relative = "
                            "-b′|v_i-v_j|²(v_i-v_j); paper-eq7 = eq. 7 literally (not dissipative); none")
    model.add_argument("--b", type=_number(0.0, hint="; e.g. --b 1"), default=1.0, help="damping constant b′ (the paper: 1)")
    model.add_argument("--rule", choices=RULES, default="triangulated",
                       help="connectivity: triangulated ring lattice, sparse (one inner link per outer "
                            "mass), second-neighbours (triangulated + ring second neighbours, Appendix B)")
    model.add_argument("--layers", type=_layers, default="1,8,16,24",
                       help="masses per layer from the centre out, comma separated; the first is the fixed centre (1)")
    model.add_argument("--integrator", choices=tuple(TABLEAUS), default="rk4",
                       help="explicit Runge-Kutta tableau (the paper: rk4; verlet needs --damping none)")
    model.add_argument("--dt", type=_number(0.0, strict=True, hint="; e.g. --dt 0.001"), default=1e-3,
                       help="substep h in nondimensional time t′ (the paper: 0.001); with --adaptive the "
                            "interval the integrator lands on (records count in these intervals)")
    model.add_argument("--adaptive", action="store_true",
                       help="step-size control by the embedded error estimate (--integrator dopri5 or bs32)")
    model.add_argument("--rtol", type=_number(0.0, strict=True, hint="; e.g. --rtol 1e-6"), default=Scene.rtol,
                       help="relative tolerance of --adaptive")
    model.add_argument("--atol", type=_number(0.0, strict=True, hint="; e.g. --atol 1e-9"), default=Scene.atol,
                       help="absolute tolerance of --adaptive")
    model.add_argument("--start", choices=STARTS, default="lattice",
                       help="lattice: layer k on the circle of radius k, the paper's start, kept as the "
                            "default so that runs compare with its figures (pre-stressed: a ring spring starts "
                            "at 2k sin(π/n) of its rest length, so the release itself moves the network); "
                            "relaxed: the static equilibrium, at rest until forced (the environments' start)")
    model.add_argument("--no-forcing", action="store_true", help="switch the radial forcing off (a′ is ignored)")
    model.add_argument("--min-stretch", type=_number(0.0, strict=True, hint="; e.g. --min-stretch 0.05"), default=Stability().min_stretch,
                       help="blow-up floor: a spring shorter than this fraction of its rest length stops the run")
    model.add_argument("--max-energy-growth", type=_number(0.0, strict=True, hint="; e.g. --max-energy-growth 1000"), default=Stability().max_energy_growth,
                       help="blow-up bound: energy growth per free mass above the start that stops the run")
    return p


def scene_from_args(args) -> Scene:
    record = ("positions", "energy", "phase") + (("velocities",) if args.record_velocities else ())
    return Scene(
        network=NetworkSpec(rule=args.rule, layers=args.layers),
        damping=args.damping, b=args.b, forcing=not args.no_forcing,
        integrator=args.integrator, dt=args.dt, adaptive=args.adaptive, rtol=args.rtol, atol=args.atol,
        start=args.start, record=record, record_every=args.record_every,
        stability=Stability(min_stretch=args.min_stretch, max_energy_growth=args.max_energy_growth),
    )


def scene_to_json(scene: Scene) -> str:
    return json.dumps(dataclasses.asdict(scene), indent=2)


def scene_from_json(text: str) -> Scene:
    """The Scene written by :func:`scene_to_json`."""
    d = json.loads(text)
    net = d.pop("network")
    edges = None if net["edges"] is None else tuple(tuple(e) for e in net["edges"])
    return Scene(network=NetworkSpec(rule=net["rule"], layers=tuple(net["layers"]), edges=edges),
                 stability=Stability(**d.pop("stability")), record=tuple(d.pop("record")), **d)


def planned_samples(scene: Scene, t: float) -> int:
    """The samples a run of duration ``t`` records (after the initial state); a ValueError
    when that is none, or more than fit in memory comfortably."""
    every = scene.record_every
    n_samples = round(t / (scene.dt * every))
    if n_samples < 1:
        raise ValueError(f"t={t} is shorter than one sample (record_every * dt = {every * scene.dt:g}); "
                         "give a longer --t or a smaller --record-every")
    n_masses = scene.network.n_masses
    per_sample = 8 * (2 + 2 * n_masses * sum(name in scene.record for name in ("positions", "velocities")))
    if (n_samples + 1) * per_sample > MAX_RECORD_BYTES:
        raise ValueError(f"t={t} with record_every={every} records {n_samples + 1} samples "
                         f"({(n_samples + 1) * per_sample / 2**30:.1f} GiB); raise --record-every")
    return n_samples


def simulate(scene: Scene, *, a: float, f: float, t: float, perturbation: float = 0.0,
             seed=None, backend: str = "numba", progress: bool = True, stop=None) -> dict:
    """Run one network for ``t`` (rounded to whole samples) in chunks and return the
    recorded samples, the initial state first, as a dict of arrays (see the module doc).
    A run that blows up keeps the samples before the failure; so does one that ``stop()``
    (checked between chunks) ends early, with ``interrupted`` True."""
    from tqdm import tqdm

    from ..kernel import build_kernel

    every = scene.record_every
    n_samples = planned_samples(scene, t)
    kernel = build_kernel(scene, backend=backend)
    state = kernel.initial_state(1, perturbation=perturbation, rng=seed)
    first = {"positions": state.positions[0], "velocities": state.velocities[0],
             "phase": state.phase[0], "energy": state.energy_ref[0]}
    rec = {name: np.empty((n_samples + 1,) + np.shape(first[name])) for name in scene.record}
    for name in scene.record:
        rec[name][0] = first[name]
    steps = np.zeros(n_samples + 1, np.int64)

    chunk = max(1, CHUNK_SUBSTEPS // every)  # samples per kernel call
    done = 0
    interrupted = False
    with tqdm(total=n_samples * every, unit="substep", unit_scale=True, disable=not progress,
              desc=f"a′={a:g} f′={f:g}", file=sys.stderr) as bar:
        while done < n_samples and state.alive[0]:
            if stop is not None and stop():
                interrupted = True
                break
            m = min(chunk, n_samples - done)
            roll = kernel.advance(state, m * every, a, f)
            state = roll.state
            for name in scene.record:
                rec[name][done + 1:done + 1 + m] = roll.record[name][0]
            steps[done + 1:done + 1 + m] = roll.sample_steps[0]
            done += m
            bar.update(m * every)
    # A member that stopped repeats its last good state; keep only the genuine samples.
    keep = np.flatnonzero(np.r_[True, np.diff(steps[:done + 1]) > 0])
    out = {name: rec[name][keep] for name in scene.record}
    out.update(
        steps=steps[keep], times=steps[keep] * scene.dt,
        final_positions=state.positions[0], final_velocities=state.velocities[0],
        final_phase=state.phase[0], final_step=state.step[0],
        status=state.status[0], fail_step=state.fail_step[0], reason=state.reasons()[0], interrupted=interrupted,
        rhs_evals=state.rhs_evals[0],  # the run's cost in force evaluations
        edges=kernel.network.edges, rest_lengths=kernel.network.rest_lengths,
        layers=np.asarray(kernel.network.layers),
    )
    out["network"] = kernel.network
    return out


def prepare_out(out_dir: Path) -> None:
    """Create the output folder and check that files can be written into it, before a
    run that would otherwise be lost at the end; a ValueError (exit 2) naming why not."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out {out_dir} is a file; give a folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out_dir):
            pass
    except OSError as e:
        raise ValueError(f"--out {out_dir} cannot be written ({e.strerror or e}); give a folder you can write to") from None


@contextlib.contextmanager
def _interruptible():
    """Turn the first Ctrl-C (SIGINT) or SIGTERM into a request to stop between chunks,
    so the samples so far are saved; a second one interrupts at once."""
    requested = []
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return

    def handler(signum, frame):
        requested.append(signum)
        for sig, old in previous.items():  # a second signal acts as it would have
            signal.signal(sig, old)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield lambda: bool(requested)
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def run(args) -> int:
    from ..render.figures import radii_figure

    scene = scene_from_args(args)
    out_dir = args.out
    n = planned_samples(scene, args.t) * scene.record_every
    prepare_out(out_dir)
    # the files are written inside too: a first signal while writing them waits for the end
    with _interruptible() as stop:
        if not args.quiet:
            print(f"simulating t′={n * scene.dt:g} ({n} substeps of {scene.integrator}, dt={scene.dt:g}) "
                  f"with a′={args.a:g}, f′={args.f:g}, {scene.damping} damping b′={scene.b:g} "
                  f"on {args.backend} -> {out_dir}", file=sys.stderr, flush=True)
        res = simulate(scene, a=args.a, f=args.f, t=args.t, perturbation=args.perturbation,
                       seed=args.seed, backend=args.backend, progress=not args.quiet, stop=stop)
        network = res.pop("network")
        scene_json = scene_to_json(scene)
        params = {"a": args.a, "f": args.f, "t": args.t, "perturbation": args.perturbation,
                  "seed": args.seed, "backend": args.backend}
        np.savez(out_dir / "run.npz", scene=scene_json, **params, **res)
        (out_dir / "scene.json").write_text(json.dumps({"scene": json.loads(scene_json), "run": params,
                                                        "interrupted": bool(res["interrupted"])}, indent=2) + "\n")

        failed = int(res["status"]) != 0
        note = ""
        if failed:
            note = f"blew up: {res['reason']} (t′ = {res['fail_step'] * scene.dt:.6g})"
        elif res["interrupted"]:
            note = f"interrupted at t′ = {res['times'][-1]:.6g}"
        title = (f"a′ = {args.a:g}, f′ = {args.f:g}" + ("" if scene.forcing else " (forcing off)")
                 + f", {scene.damping} damping b′ = {scene.b:g}, {scene.network.rule} "
                 + "-".join(map(str, scene.network.layers)) + f", {scene.integrator} dt = {scene.dt:g}")
        radii_figure(out_dir / "radii.png", res["times"], res["positions"], network, a=args.a, f=args.f,
                     phase=res["phase"], forcing=scene.forcing, title=title, note=note)
    if failed:
        print(f"drop-env simulate: the run blew up: {res['reason']} (t′ = {res['fail_step'] * scene.dt:.6g}); "
              f"wrote the {len(res['times'])} sample(s) recorded before it to {out_dir}. "
              "A smaller --dt or a smaller --a may keep it finite.", file=sys.stderr)
        return 1
    if res["interrupted"]:
        print(f"drop-env simulate: interrupted at t′ = {res['times'][-1]:.6g} of {n * scene.dt:g}; wrote the "
              f"{len(res['times'])} sample(s) recorded until then to {out_dir}", file=sys.stderr)
        return 130
    if not args.quiet:
        print(f"wrote {out_dir / 'run.npz'}, {out_dir / 'scene.json'}, {out_dir / 'radii.png'} "
              f"({int(res['rhs_evals']):,} force evaluations)", file=sys.stderr)
    return 0
