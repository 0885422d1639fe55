"""The reference score tables (:mod:`agents.evaluation.score_tables`) written from the data
the studies left, never typed by hand:

    python -m agents.studies.scores                      # both sources, into docs/data/scores
    python -m agents.studies.scores --references runs/refs/references.json --out DIR

- the v1 ids from the baselines study (``--baselines``, default docs/data/baselines/<id>.json,
  ``python -m agents.results --set v1``): every policy it scored on the test episodes
  (member e of seed s seeded 1 000 000 + 1000 s + e), their times to target;
- the v2 ids from ``python -m drop_env.envs.references ... --out DIR`` (``--references``,
  default docs/data/references/references.json, ``make docs-scores`` copies it there from
  runs/refs): the best constant of the id's default target and
  the oracles, one episode per member seed 2 000 000 + k (times to target not measured).

Every table also takes the planner's rows where :mod:`agents.studies.planner_baselines`
ran it on that id (``--planner``, default docs/data/planner/cache): ``planner`` and
``planner-from-best-constant``, on the test episodes it ran (a subset of the table's), with
their times to target and the cost of a decision.

A source that is missing is skipped and said so; the tables of the other ids are written.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

from agents.evaluation.score_tables import FOLDER, FORMAT, THRESHOLD_POLICY, table_path

BASELINES = Path("docs", "data", "baselines")
# references.py's output (--out runs/refs), copied beside the v1 study's data
REFERENCES = Path("docs", "data", "references", "references.json")
PLANNER = Path("docs", "data", "planner", "cache")  # planner_baselines' runs
V1_IDS = ("drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1")
V1_TEST_SEEDS = "member e of seed s: 1000000 + 1000 s + e"
V1_SEED, V2_SEED = 1_000_000, 2_000_000  # agents.evaluation.scoring's and drop_env.envs.references' test seeds
# Of a baselines study's policy entry, what a table keeps besides returns and segments.
V1_DETAIL = ("forcing", "blow_ups", "training_return", "models")
# The budget of a v1 study: its plan less where it ran.
V1_BUDGET_SKIP = ("ids", "jobs", "cache", "env_kwargs")
# Of each v2 id, the references.json entries kept: table name -> key path.
V2_POLICIES = {
    "drop_env/DropPolygon-v2": {"best-constant": ("best_constant",), "start-aware-oracle": ("start_aware",)},
    "drop_env/DropLocking-v2": {"best-constant": ("best_constant",)},
    "drop_env/DropShape-v2": {"best-constant": ("best_single_constant",), "per-target-oracle": ("per_target",),
                              "start-aware-oracle": ("start_aware",)},
}


def _package() -> dict:
    import drop_env

    return {"name": "drop_env", "version": drop_env.__version__}


def _times(segments: list[list[dict]], shape: tuple[int, int]) -> list[list[list]]:
    """Per seed and episode the times to target of its segments (None: not reached)."""
    out = [[[] for _ in range(shape[1])] for _ in range(shape[0])]
    for s, segs in enumerate(segments):
        for seg in segs:
            out[s][seg["episode"]].append(seg["time"])
    return out


def _mean(returns) -> float:
    flat = [x for row in returns for x in row]
    return sum(flat) / len(flat)


def v1_table(data: dict, source: Path) -> dict:
    """The table of one baselines-study file (``data``, read from ``source``)."""
    if data.get("test_seeds") != V1_TEST_SEEDS:
        raise ValueError(f"{source}: test seeds {data.get('test_seeds')!r}, not {V1_TEST_SEEDS!r}")
    plan = data["plan"]
    n_seeds, n_episodes = plan["seeds"], plan["episodes"]
    seeds = [[V1_SEED + 1000 * s + e for e in range(n_episodes)] for s in range(n_seeds)]
    policies = {}
    for name, p in data["policies"].items():
        returns = p["returns"]
        if [len(r) for r in returns] != [n_episodes] * n_seeds:
            raise ValueError(f"{source}: {name}'s returns are not {n_seeds} seeds x {n_episodes} episodes")
        policies[name] = {"returns": returns, "seeds": seeds, "mean": _mean(returns),
                          "times_to_target": _times(p["segments"], (n_seeds, n_episodes)) if "segments" in p else None,
                          **{k: p[k] for k in V1_DETAIL if k in p}}
    return _table(data["env"], {k: v for k, v in plan.items() if k not in V1_BUDGET_SKIP},
                  {"groups": n_seeds, "episodes": n_episodes, "rule": V1_TEST_SEEDS}, plan.get("env_kwargs", {}),
                  policies, data.get("machine"),
                  {"file": source.as_posix(), "command": data.get("command"), "written": data.get("written")})


def _dig(entry: dict, path: tuple[str, ...]) -> dict:
    for key in path:
        entry = entry[key]
    return entry


def v2_tables(data: dict, source: Path, machine: dict) -> list[dict]:
    """The tables of the v2 ids in a references.json (``data``, read from ``source``)."""
    out = []
    budget = {k: data[k] for k in ("grid", "seeds", "oracle_seeds", "map_seeds") if k in data}
    for env_id, wanted in V2_POLICIES.items():
        if env_id not in data:
            continue
        policies = {}
        for name, path in wanted.items():
            entry = _dig(data[env_id], path)
            per_seed = entry["per_seed"]
            policies[name] = {"returns": [per_seed], "seeds": [[V2_SEED + k for k in range(len(per_seed))]],
                              "mean": entry["mean"], "times_to_target": None,
                              **{k: entry[k] for k in ("constant", "constants", "blow_ups", "reading") if k in entry}}
        longest = max(len(p["returns"][0]) for p in policies.values())
        out.append(_table(env_id, budget, {"groups": 1, "episodes": longest,
                                           "rule": "episode k: member seed 2000000 + k (references.EVAL_SEED + k)"},
                          {}, policies, machine,
                          {"file": source.as_posix(), "command": "python -m drop_env.envs.references --seeds "
                           f"{data.get('seeds')} --oracle-seeds {data.get('oracle_seeds')} --map-seeds "
                           f"{data.get('map_seeds')} --grid {' '.join(map(str, data.get('grid', [])))} --out DIR",
                           "seconds": data.get("seconds")}))
    return out


def planner_rows(env_id: str, folder: Path) -> dict:
    """The planner's runs on ``env_id`` under ``folder`` (planner_baselines' cache), as rows."""
    from agents.studies.cache import short
    from agents.studies.planner_baselines import HEADLINE, PLANNERS, planner_file

    rows = {}
    for name in PLANNERS:
        path = folder / short(env_id) / planner_file(warm=name != "planner")
        if not path.is_file():
            continue
        r = json.loads(path.read_text())
        shape = (len(r["seeds"]), len(r["seeds"][0]))
        rows[name] = {"returns": r["returns"], "seeds": r["seeds"], "mean": _mean(r["returns"]),
                      "times_to_target": _times(r["segments"], shape), "setting": HEADLINE,
                      "decision_seconds": r["decision_seconds"],
                      "member_steps_per_decision": r["member_steps_per_decision"], "load": r["load"]}
    return rows


def _table(env_id, budget, seeds, env_kwargs, policies, machine, source) -> dict:
    if THRESHOLD_POLICY not in policies:
        raise ValueError(f"{source['file']}: {env_id} has no {THRESHOLD_POLICY} entry for its reward threshold")
    return {"format": FORMAT, "id": env_id, "version": int(env_id.rsplit("-v", 1)[1]), "budget": budget,
            "seeds": seeds, "env_kwargs": env_kwargs, "reward_threshold": policies[THRESHOLD_POLICY]["mean"],
            "threshold_policy": THRESHOLD_POLICY, "policies": policies, "package": _package(), "machine": machine,
            "source": source}


def this_machine() -> dict:
    """references.json keeps no machine: the one converting it (where it ran, when the
    conversion follows the run)."""
    return {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
            "recorded": "at conversion"}


def write(tables: list[dict], out: Path) -> list[Path]:
    from drop_env.atomic import write_text

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for t in tables:
        path = table_path(t["id"], out)
        write_text(path, json.dumps(t, indent=1) + "\n")
        paths.append(path)
    return paths


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.studies.scores", description=__doc__.split("\n")[0])
    p.add_argument("--baselines", type=Path, default=BASELINES, help=f"the v1 study's data (default {BASELINES})")
    p.add_argument("--references", type=Path, default=REFERENCES, help=f"the v2 references (default {REFERENCES})")
    p.add_argument("--planner", type=Path, default=PLANNER, help=f"the planner's runs (default {PLANNER})")
    p.add_argument("--out", type=Path, default=FOLDER, help=f"the tables' folder (default {FOLDER})")
    args = p.parse_args(argv)
    if args.out.exists() and not args.out.is_dir():
        print(f"error: --out {args.out} is a file; give a folder", file=sys.stderr)
        return 2
    tables = []
    for env_id in V1_IDS:
        source = args.baselines / f"{env_id.split('/')[-1]}.json"
        if not source.is_file():
            print(f"{env_id}: no {source}; skipped (python -m agents.results --set v1 writes it)", file=sys.stderr)
            continue
        tables.append(v1_table(json.loads(source.read_text()), source))
    if args.references.is_file():
        tables += v2_tables(json.loads(args.references.read_text()), args.references, this_machine())
    else:
        print(f"v2 ids: no {args.references}; skipped (python -m drop_env.envs.references --seeds 32 "
              f"--oracle-seeds 128 --out runs/refs writes it; make docs-scores copies it)", file=sys.stderr)
    for t in tables:
        t["policies"].update(planner_rows(t["id"], args.planner))
    for t, path in zip(tables, write(tables, args.out)):
        print(f"{t['id']}: reward_threshold {t['reward_threshold']!r} ({THRESHOLD_POLICY}), "
              f"{len(t['policies'])} policies -> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
