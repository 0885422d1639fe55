"""Training throughput: env steps/s of a short run per id, and where its time goes.

    python benchmarks/bench_train.py                         # the v2 ids and DropPolygon-v1, PPO
    python benchmarks/bench_train.py --id drop_env/DropShape-v1 --rollouts 4 --algo sac

Each id trains as train.py builds it (the id's block of agents/training/hyperparams.yml,
the batched SB3 vector env, VecMonitor and VecNormalize, one torch thread on the CPU)
for ``--rollouts`` rollouts (PPO: n_steps x n_envs env steps each; SAC/TQC: --rollouts x
1024 env steps), after one untimed env step that loads the compiled kernel. The run's
wall time is split by timing two calls: the vector env's ``step_wait`` (the simulator and
the env layer: env time) and the algorithm's ``train()`` (the learner's updates); the rest
is the policy's forward passes while collecting, the rollout or replay buffer, the
callbacks, VecMonitor/VecNormalize and logging. No validation, checkpoint or TensorBoard
file is written. Prints a table, then a last JSON line with ``train_env_steps_per_s``,
``env_share``, ``update_share`` per id and the load average before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import agents.training  # noqa: E402,F401  (sets OMP_WAIT_POLICY before torch loads)

IDS = ("drop_env/DropPolygon-v2", "drop_env/DropLocking-v2", "drop_env/DropShape-v2", "drop_env/DropPolygon-v1")
OFF_POLICY_ROLLOUT = 1024  # env steps that stand for a "rollout" of SAC/TQC


class Clock:
    """Wraps a bound method so that the seconds spent in it add up in ``seconds``."""

    def __init__(self, owner, name: str):
        self.seconds, self.calls = 0.0, 0
        inner = getattr(owner, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0
                self.calls += 1

        setattr(owner, name, timed)  # an instance attribute: SB3 calls self.<name>(...)


def bench(env_id: str, algo: str, rollouts: int, seed: int = 0, config=None) -> dict:
    import torch

    from agents.evaluation.env_factory import make_vec_env, parse_env_kwargs
    from agents.training import ppo
    from agents.training.hyperparams import DEFAULT_FILE, OFF_POLICY, config_class

    torch.set_num_threads(1)  # as train.py on the CPU
    cfg = config_class(algo).from_file(config or DEFAULT_FILE, env_id, algo)
    venv = make_vec_env(env_id, cfg.n_envs, seed, parse_env_kwargs(cfg.env_kwargs))
    inner = venv
    adapted = cfg.for_spaces(algo, venv.observation_space)
    if algo in OFF_POLICY:
        # updates from the first batch on (HER: after the members' first episodes, as its blocks)
        adapted = adapted.override(learning_starts=adapted.learning_starts if adapted.uses_her(
            venv.observation_space) else 0)
    steps = rollouts * (OFF_POLICY_ROLLOUT if algo in OFF_POLICY else cfg.rollout_steps)
    model = ppo.build_model(adapted, ppo.wrap_env(venv, adapted), seed, "cpu", None, algo)
    venv.reset()
    venv.step(venv.action_space.sample()[None].repeat(venv.num_envs, 0))  # loads the compiled kernel
    env_clock, train_clock = Clock(inner, "step_wait"), Clock(model, "train")
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, progress_bar=False)
    wall = time.perf_counter() - t0
    model.get_env().close()
    return {"id": env_id, "algo": algo, "n_envs": cfg.n_envs, "steps": int(model.num_timesteps), "wall_s": wall,
            "env_s": env_clock.seconds, "env_calls": env_clock.calls, "update_s": train_clock.seconds,
            "updates": train_clock.calls,
            "train_env_steps_per_s": model.num_timesteps / wall, "env_share": env_clock.seconds / wall,
            "update_share": train_clock.seconds / wall,
            "rest_share": max(0.0, wall - env_clock.seconds - train_clock.seconds) / wall}


def table(rows: list[dict]) -> str:
    lines = ["| id | algo | n_envs | env steps | wall s | env steps/s | env | updates | rest |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['id'].split('/')[-1]} | {r['algo']} | {r['n_envs']} | {r['steps']} | {r['wall_s']:.1f} | "
                     f"{r['train_env_steps_per_s']:,.0f} | {100 * r['env_share']:.0f} % | "
                     f"{100 * r['update_share']:.0f} % | {100 * r['rest_share']:.0f} % |")
    return "\n".join(lines)


def main(argv=None) -> int:
    from agents.evaluation.env_factory import UserError, check_env_id
    from agents.training.hyperparams import ALGOS

    p = argparse.ArgumentParser(prog="python benchmarks/bench_train.py", description=__doc__.split("\n")[0])
    p.add_argument("--id", action="append", default=[], help=f"env id (repeatable; default {', '.join(IDS)})")
    p.add_argument("--algo", default="ppo", help=f"one of {', '.join(ALGOS)} (default ppo)")
    p.add_argument("--rollouts", type=int, default=2, help="rollouts per id (default 2)")
    p.add_argument("--config", default=None, help="hyperparameter YAML (default agents/training/hyperparams.yml)")
    args = p.parse_args(argv)
    try:
        if args.algo not in ALGOS:
            raise UserError(f"--algo {args.algo!r} is not one of {list(ALGOS)}")
        if args.rollouts < 1:
            raise UserError(f"--rollouts {args.rollouts} must be >= 1")
        ids = args.id or list(IDS)
        for env_id in ids:
            check_env_id(env_id)
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    load_before = os.getloadavg()
    rows = [bench(env_id, args.algo, args.rollouts, config=args.config) for env_id in ids]
    load_after = os.getloadavg()
    print(table(rows))
    print(f"load average (1, 5, 15 min) before {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}, "
          f"after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}; {os.cpu_count()} CPUs")
    print(json.dumps({"algo": args.algo, "rollouts": args.rollouts,
                      "train_env_steps_per_s": {r["id"]: round(r["train_env_steps_per_s"], 1) for r in rows},
                      "env_share": {r["id"]: round(r["env_share"], 4) for r in rows},
                      "update_share": {r["id"]: round(r["update_share"], 4) for r in rows},
                      "load_before": [round(x, 2) for x in load_before],
                      "load_after": [round(x, 2) for x in load_after], "cpus": os.cpu_count()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
