"""Score a policy over E episodes × S seeds: mean ± std and the interquartile mean.

    python -m agents.evaluate --env drop_env/DropLocking-v0 --policy random --episodes 8 --seeds 3
    python -m agents.evaluate --policy best-constant          # grid search, then evaluate
    python -m agents.evaluate --policy constant:4.0,1.5       # a′ = 4, f′ = 1.5
    python -m agents.evaluate --policy sweep                  # sweep-and-hold controller
    python -m agents.evaluate --policy runs/a runs/b runs/c   # PPO runs of train.py, one per seed

A seed s runs E episodes in ONE vector env (one kernel call per step for all E), member e
seeded ``EVAL_SEED + 1000 s + e``, far from the seeds training uses (0, 1, ...). For PPO the
S seeds are the S runs given (each scored on the seed-s episodes). An episode's score is
its return (the sum of its rewards, 200 steps by default).

IQM is the mean of the middle 50 % of all E·S returns (scipy's ``trim_mean(x, 0.25)``),
as rliable recommends: robust to a few outliers, less noisy than the median.
"""
from __future__ import annotations

import argparse
import json
import numbers
import sys

import numpy as np

from agents.evaluation.env_factory import DEFAULT_ENV, UserError, parse_env_kwargs
from agents.evaluation.rollouts import Episodes, run_episodes  # noqa: F401  (part of this module's API)

EVAL_SEED = 1_000_000


def iqm(x) -> float:
    """Interquartile mean: the mean of the middle 50 % of the values."""
    from scipy.stats import trim_mean

    return float(trim_mean(np.asarray(x, float).ravel(), 0.25))


def summarize(returns) -> dict:
    """Statistics of returns shaped (S seeds, E episodes): over all E·S episodes the mean,
    std (ddof 0), IQM, median and quartiles; and the spread of the S seed means."""
    r = np.asarray(returns, float)
    if r.ndim != 2 or r.size == 0:
        raise ValueError(f"returns must be shaped (seeds, episodes), got {r.shape}")
    flat = r.ravel()
    seed_means = r.mean(axis=1)
    q25, median, q75 = np.percentile(flat, [25, 50, 75])
    return {
        "mean": float(flat.mean()), "std": float(flat.std()), "iqm": iqm(flat),
        "median": float(median), "q25": float(q25), "q75": float(q75),
        "min": float(flat.min()), "max": float(flat.max()),
        "seed_means": seed_means.tolist(), "seed_std": float(seed_means.std()),
        "seeds": int(r.shape[0]), "episodes": int(r.shape[1]),
    }


def evaluate(env_id: str, policies: list, episodes: int, env_kwargs: dict | None = None,
             progress: bool = False, time_to_target: bool = False) -> dict:
    """Score ``policies[s]`` on the episodes of seed s (one policy per seed: the same
    object repeated for a baseline, one trained run per seed for PPO). With
    ``time_to_target`` the result also holds, per seed, every segment's time to target
    (:mod:`agents.time_to_target`; ``time`` None where the target was not reached)."""
    if isinstance(episodes, bool) or not isinstance(episodes, numbers.Integral) or episodes < 1:
        raise UserError(f"--episodes {episodes!r} must be an integer >= 1")
    episodes = int(episodes)
    runs = [run_episodes(env_id, p, episodes, EVAL_SEED + 1000 * s, env_kwargs, progress, trace=time_to_target)
            for s, p in enumerate(policies)]
    out = summarize([r.returns for r in runs])
    steps = np.concatenate([r.lengths for r in runs])
    out.update({
        "policy": policies[0].name, "env": env_id, "env_kwargs": {k: _jsonable(v) for k, v in (env_kwargs or {}).items()},
        "returns": [r.returns.tolist() for r in runs],
        "task_per_step": float(np.mean(np.concatenate([r.task_per_step for r in runs]))),
        "mean_length": float(steps.mean()),
        "blow_ups": int(sum(r.blew_up.sum() for r in runs)),
    })
    if time_to_target:
        from agents.evaluation.time_to_target import segments

        out["segments"] = [[{**seg, "time": seg["time"] if np.isfinite(seg["time"]) else None}
                            for seg in segments(r.trace)] for r in runs]
    forcing = getattr(policies[0], "forcing", None)
    if forcing is not None:
        out["forcing"] = {"a": forcing[0], "f": forcing[1]}
    return out


def _jsonable(v):
    return list(map(_jsonable, v)) if isinstance(v, tuple) else v


def policies_from_spec(spec: list[str], env_id: str, seeds: int, env_kwargs: dict, progress: bool = False) -> list:
    """The policies of ``--policy``: a baseline name (repeated for every seed) or run
    directories / model files of train.py (one per seed)."""
    from agents.policies import baselines

    name = spec[0]
    if len(spec) == 1 and (name in ("random", "sweep", "best-constant") or name.startswith("constant:")):
        if name == "random":
            p = baselines.RandomPolicy()
        elif name == "sweep":
            p = baselines.SweepHoldController()
        elif name == "best-constant":
            g = baselines.grid_search_constant(env_id, env_kwargs, progress=progress)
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
    from agents.training.ppo import load_policy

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
        from agents.evaluation.env_factory import check_env_id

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
