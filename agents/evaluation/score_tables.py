"""The reference score tables: one versioned JSON per env id, ``docs/data/scores/<name>.json``
(``name``: the id without its ``drop_env/`` prefix), that learners are scored against.

A table holds, for every reference policy, its return on each held-out test episode and
that episode's member seed (``returns`` and ``seeds``, shaped seeds × episodes alike),
its times to target where they were measured, the budget and seeds the numbers come
from, the package version and the machine; ``reward_threshold`` is the best constant's
mean return (what the id registers: "solved" means "beats open loop"). The tables are
written by ``python -m agents.studies.scores`` from the studies' data, never by hand;
:func:`read_table` reads one and checks its format; :func:`score` runs a policy on a
table's test episodes against every reference in it.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.evaluation.env_factory import UserError

FORMAT = 1  # raised when a table's layout changes
# relative to the working folder: the commands run from the checkout's root
FOLDER = Path("docs", "data", "scores")
THRESHOLD_POLICY = "best-constant"
TIE = 1e-6  # a difference whose interval lies within ±TIE × the reference's mean is none
KEYS = ("format", "id", "version", "budget", "seeds", "env_kwargs", "reward_threshold", "policies", "package",
        "machine", "source")


def table_name(env_id: str) -> str:
    return env_id.split("/")[-1]


def table_path(env_id: str, folder: str | Path = FOLDER) -> Path:
    return Path(folder) / f"{table_name(env_id)}.json"


def tabled_ids(folder: str | Path = FOLDER) -> list[str]:
    """The ids that have a table in ``folder``."""
    return sorted(json.loads(p.read_text())["id"] for p in Path(folder).glob("*.json"))


def read_table(env_id: str, folder: str | Path = FOLDER) -> dict:
    """The table of ``env_id``; a UserError (one line) when it is missing or not one
    :mod:`agents.studies.scores` wrote in this format."""
    path = table_path(env_id, folder)
    if not path.is_file():
        have = tabled_ids(folder) if Path(folder).is_dir() else []
        raise UserError(f"{env_id!r} has no score table {str(path)!r}; tables exist for {have} "
                        f"(python -m agents.studies.scores writes them)")
    try:
        table = json.loads(path.read_text())
    except ValueError as e:
        raise UserError(f"{str(path)!r} is not JSON ({e}); regenerate it with python -m agents.studies.scores") from None
    missing = [k for k in KEYS if k not in table] if isinstance(table, dict) else list(KEYS)
    if missing or table.get("format") != FORMAT or table.get("id") != env_id:
        raise UserError(f"{str(path)!r} is not a format-{FORMAT} score table of {env_id} (missing {missing}, format "
                        f"{table.get('format') if isinstance(table, dict) else None}); regenerate it with "
                        f"python -m agents.studies.scores")
    return table


def episode_seeds(table: dict, episodes: int | None) -> list[list[int]]:
    """The member seeds to run, seed group by seed group: the union of the references'
    (each group's longest row), cut to the first ``episodes`` of each group."""
    groups = table["seeds"]["groups"]
    rows = [[] for _ in range(groups)]
    for p in table["policies"].values():
        for g, seeds in enumerate(p["seeds"]):
            if len(seeds) > len(rows[g]):
                rows[g] = list(seeds)
    most = min(len(r) for r in rows)
    if episodes is not None:
        if isinstance(episodes, bool) or episodes < 1 or episodes > most:
            raise UserError(f"--episodes {episodes} must be in 1 .. {most} (the episodes per seed group the "
                            f"table of {table['id']} holds)")
        rows = [r[:episodes] for r in rows]
    return rows


def score(policy, table: dict, episodes: int | None = None, progress: bool = False,
          time_to_target: bool = False) -> dict:
    """``policy`` on the table's test episodes, against each of its references; with
    ``time_to_target`` also every segment's time to target, per seed group
    (``segments``, as :func:`agents.evaluation.scoring.evaluate` gives them)."""
    from agents.evaluation.rollouts import run_episodes
    from agents.evaluation.stats import interval, mean_difference, verdict
    from agents.evaluation.time_to_target import json_segments

    rows = episode_seeds(table, episodes)
    runs = [run_episodes(table["id"], policy, len(seeds), seeds, table["env_kwargs"], progress, trace=time_to_target)
            for seeds in rows]
    returns = [r.returns.tolist() for r in runs]
    mine = interval(returns, "mean")
    out = {"id": table["id"], "policy": policy.name, "episodes": sum(len(r) for r in rows), "seeds": rows,
           "returns": returns, "mean": mine, "references": {}}
    if time_to_target:
        out["segments"] = [json_segments(r.trace) for r in runs]
    by_seed = {s: r for row_s, row_r in zip(rows, returns) for s, r in zip(row_s, row_r)}
    for name, ref in table["policies"].items():
        # the reference's episodes among those scored, in its own seed groups
        pairs = [[(by_seed[s], r) for s, r in zip(ss, rr) if s in by_seed] for ss, rr in zip(ref["seeds"], ref["returns"])]
        pairs = [p for p in pairs if p]
        width = min(len(p) for p in pairs)
        x = np.array([[a for a, _ in p[:width]] for p in pairs])
        y = np.array([[b for _, b in p[:width]] for p in pairs])
        d = mean_difference(x, y, paired=True)
        # the same policy run again (the best constant against its own row) differs by
        # rounding only, in float32 observations and the summation order of its returns
        same = max(abs(d["lo"]), abs(d["hi"])) <= TIE * max(1.0, abs(float(y.mean())))
        out["references"][name] = {"mean": float(y.mean()), "episodes": int(y.size), "difference": d,
                                   "verdict": "equals" if same else verdict(d)}
    return out
