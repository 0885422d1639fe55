"""Score a policy against an id's reference table (docs/data/scores/<id>.json).

    python -m agents.score --policy runs/DropPolygon-v1-ppo-s0-20261221-120000 --id drop_env/DropPolygon-v1
    python -m agents.score --policy random --id drop_env/DropLocking-v2 --episodes 8
    python -m agents.score --policy constant:3.5,0.9 --id drop_env/DropPolygon-v2
    python -m agents.score --policy planner:32,20,5 --id drop_env/DropShape-v2 --episodes 2

The policy (a train.py run folder, its best/ folder, a model .zip, or a baseline:
random, sweep, constant:A,F, best-constant, which is the table's own best constant
forcing, and planner:B,H,K, the sampling planner of agents.policies.planner with B
candidates, an H-step horizon and a decision every K steps) runs on the table's
held-out test episodes, with the member seeds the table records (v1: member e of seed s seeded 1 000 000 + 1000 s + e, agents.evaluate's test
seeds; v2: 2 000 000 + k, drop_env.envs.references'): disjoint from training's (0, 1, ...
and the members' seed, seed+1, ...) and from validation's (500 000 + e). ``--episodes N``
runs the first N episodes of each seed group (default: all the table has).

Printed: the policy's mean return with its 95 % bootstrap interval, then for each
reference of the table its mean over the same episodes and the difference (policy −
reference) with its 95 % interval, paired over the episodes both ran (the two-stage
bootstrap of agents.evaluation.stats: seed groups, then episodes), and the verdict
(beats, is beaten by, does not differ from; equals where the difference is rounding); the
last line is JSON. Exit status 2 with one line on stderr for bad input.
"""
from __future__ import annotations

import argparse
import json
import sys

from agents.evaluation.env_factory import UserError, check_env_id
from agents.evaluation.score_tables import FOLDER, episode_seeds, read_table, score

def make_policy(spec: str, table: dict):
    """The policy of ``--policy``: a baseline name, or a trained run (anything else)."""
    from agents.evaluate import policies_from_spec

    if spec.startswith("planner:"):
        return planner(spec)
    if spec == "best-constant":
        forcing = table["policies"].get("best-constant", {}).get("forcing") \
            or _forcing_of(table["policies"].get("best-constant", {}))
        if forcing is None:
            raise UserError(f"the table of {table['id']} records no best constant forcing; give constant:A,F")
        spec = f"constant:{forcing['a']!r},{forcing['f']!r}"
    baseline = spec in ("random", "sweep") or spec.startswith("constant:")
    if not baseline:
        from pathlib import Path

        if not Path(spec).exists():
            raise UserError(f"--policy {spec!r} is neither a path nor a baseline; give a train.py run folder, "
                            f"its best/ folder, a model .zip, or one of random, sweep, constant:A,F, best-constant, "
                            f"planner:B,H,K")
    return policies_from_spec([spec], table["id"], 1, table["env_kwargs"])[0]


def planner(spec: str):
    """The CEM planner of ``planner:B,H,K`` (B candidates, H steps ahead, a decision every K)."""
    from agents.policies.planner import CEMPlanner

    try:
        batch, horizon, every = (int(v) for v in spec.partition(":")[2].split(","))
    except ValueError:
        raise UserError(f"--policy {spec!r}: write planner:B,H,K with three integers, e.g. planner:32,20,5") from None
    try:
        return CEMPlanner(batch=batch, horizon=horizon, every=every, name=spec)
    except ValueError as e:
        raise UserError(f"--policy {spec!r}: {e}") from None


def _forcing_of(entry: dict):
    constant = entry.get("constant")
    return None if constant is None else {"a": constant[0], "f": constant[1]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.score", description=__doc__.split("\n")[0])
    p.add_argument("--policy", required=True, help="a train.py run folder (or best/, a .zip), or random, sweep, "
                   "constant:A,F, best-constant, planner:B,H,K")
    p.add_argument("--id", required=True, help="env id with a score table, e.g. drop_env/DropPolygon-v1")
    p.add_argument("--episodes", type=int, default=None, help="episodes per seed group (default: all the table has)")
    p.add_argument("--scores", default=str(FOLDER), help=f"folder of the score tables (default {FOLDER})")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True, help="show a progress bar")
    args = p.parse_args(argv)
    try:
        check_env_id(args.id)
        table = read_table(args.id, args.scores)
        episode_seeds(table, args.episodes)  # a bad --episodes before a model loads
        result = score(make_policy(args.policy, table), table, args.episodes, args.progress)
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    m = result["mean"]
    print(f"{args.policy} on {args.id}: mean return {m['value']:.2f} [95 % CI {m['lo']:.2f}, {m['hi']:.2f}] over "
          f"{result['episodes']} test episodes (reward_threshold {table['reward_threshold']:.2f})")
    for name, ref in result["references"].items():
        d = ref["difference"]
        print(f"  {name:<20} {ref['mean']:8.2f} on {ref['episodes']:3d} episodes; policy − it {d['value']:+8.2f} "
              f"[{d['lo']:+.2f}, {d['hi']:+.2f}]: {ref['verdict']} it")
    print(json.dumps({k: v for k, v in result.items() if k not in ("seeds", "returns")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
