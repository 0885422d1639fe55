"""Score a policy over E episodes × S seeds: mean ± std and the interquartile mean.

    python -m agents.evaluate --env drop_env/DropLocking-v0 --policy random --episodes 8 --seeds 3
    python -m agents.evaluate --policy best-constant          # grid search, then evaluate
    python -m agents.evaluate --policy constant:4.0,1.5       # a′ = 4, f′ = 1.5
    python -m agents.evaluate --policy sweep                  # sweep-and-hold controller
    python -m agents.evaluate --policy runs/a runs/b runs/c   # PPO runs of train.py, one per seed

The command line of :func:`agents.evaluation.scoring.evaluate` (the seeds and the
statistics are described there): it names the policies, a baseline of
:mod:`agents.policies` or trained runs of :mod:`agents.training`.
"""
from __future__ import annotations

import argparse
import json
import sys

from agents.evaluation.env_factory import DEFAULT_ENV, UserError, check_env_id, parse_env_kwargs
from agents.evaluation.scoring import evaluate


def policies_from_spec(spec: list[str], env_id: str, seeds: int, env_kwargs: dict, progress: bool = False) -> list:
    """The policies of ``--policy``: a baseline name (repeated for every seed) or run
    directories / model files of train.py (one per seed)."""
    from agents import policies as baselines

    name = spec[0]
    if len(spec) == 1 and (name in ("random", "sweep", "best-constant") or name.startswith("constant:")):
        if name == "random":
            p = baselines.RandomPolicy()
        elif name == "sweep":
            p = baselines.SweepHoldController()
        elif name == "best-constant":
            g = baselines.grid_search(env_id, env_kwargs, progress=progress)
            p = g.policy
            if progress:
                print(f"best-constant: a′ = {g.best_a:g}, f′ = {g.best_f:g}, the best of a {g.a.size} × {g.f.size} grid "
                      f"of constant forcings (return {g.best_return:.2f} on a training-seed episode)", file=sys.stderr)
        else:
            try:
                a, f = (float(v) for v in name.split(":", 1)[1].split(","))
            except ValueError:
                raise UserError(f"--policy {name!r}: write constant:A,F with the forcing a′ and f′, "
                                "e.g. constant:4.0,1.5") from None
            try:
                p = baselines.ConstantPolicy.from_forcing(env_id, a, f, env_kwargs)
            except ValueError as e:
                raise UserError(f"--policy {name!r}: {e}") from None
        return [p] * seeds
    from agents.training.trained_policy import load_policy

    return [load_policy(path) for path in spec]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.evaluate", description=__doc__.split("\n")[0])
    p.add_argument("--env", default=DEFAULT_ENV, help="registered env id")
    p.add_argument("--env-kwargs", default="", help="env keyword arguments: JSON or key=value pairs")
    p.add_argument("--policy", nargs="+", default=["random"],
                   help="random | constant:A,F | best-constant | sweep | train.py run dirs (one per seed)")
    p.add_argument("--episodes", type=int, default=8, help="E: episodes per seed")
    p.add_argument("--seeds", type=int, default=3, help="S: evaluation seeds (baselines; PPO: one per run given)")
    p.add_argument("--json", default=None, help="also write the result to this JSON file")
    args = p.parse_args(argv)
    try:
        check_env_id(args.env)
        kwargs = parse_env_kwargs(args.env_kwargs)
        if args.seeds < 1:
            raise UserError(f"--seeds {args.seeds} must be >= 1")
        policies = policies_from_spec(args.policy, args.env, args.seeds, kwargs, progress=True)
        result = evaluate(args.env, policies, args.episodes, kwargs, progress=True)
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    held = f" (a′ = {result['forcing']['a']:g}, f′ = {result['forcing']['f']:g})" if "forcing" in result else ""
    print(f"{result['policy']}{held} on {args.env}: return {result['mean']:.2f} ± {result['std']:.2f}, "
          f"IQM {result['iqm']:.2f} over {result['seeds']} seeds × {result['episodes']} episodes "
          f"(task reward per step {result['task_per_step']:.3f}, {result['blow_ups']} blow-ups)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
