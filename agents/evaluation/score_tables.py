"""The reference score tables: one versioned JSON per env id, ``docs/data/scores/<name>.json``
(``name``: the id without its ``drop_env/`` prefix), that learners are scored against.

A table holds, for every reference policy, its return on each held-out test episode and
that episode's member seed (``returns`` and ``seeds``, shaped seeds × episodes alike),
its times to target where they were measured, the budget and seeds the numbers come
from, the package version and the machine; ``reward_threshold`` is the best constant's
mean return (what the id registers: "solved" means "beats open loop"). The tables are
written by ``python -m agents.studies.scores`` from the studies' data, never by hand;
:func:`read_table` reads one and checks its format.
"""
from __future__ import annotations

import json
from pathlib import Path

from agents.evaluation.env_factory import UserError

FORMAT = 1  # raised when a table's layout changes
# relative to the working folder: the commands run from the checkout's root
FOLDER = Path("docs", "data", "scores")
THRESHOLD_POLICY = "best-constant"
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
