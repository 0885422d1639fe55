"""The best constant forcing of an env as the reference a trained policy is printed against:
found once on a small grid over the action box, evaluated on the test seeds, cached.

    ref = best_constant("drop_env/DropPolygon-v1", {}, episodes=16, cache_dir=Path("runs/cache"))
    ref["a"], ref["f"], ref["mean"], ref["std"]

The grid (``NA`` × ``NF`` cells, one training-seed episode each, all in one vector env:
agents.policies.grid.grid_search) picks the cell; agents.evaluation.scoring scores it on the
same test episodes as the trained model. The result is a JSON file in ``cache_dir`` named
by the env id and a hash of what decides it (env keyword arguments, grid, episodes), so a
second run with the same settings reads it instead of simulating.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path

NA, NF = 5, 7  # grid points over a′ and f′: coarse, but it spans the box and stays cheap
CACHE_VERSION = 2  # 2: every cell of the grid on the same training episode (1: cell i on seed i)


def cache_path(env_id: str, env_kwargs: dict, episodes: int, cache_dir: Path, na: int = NA, nf: int = NF) -> Path:
    key = json.dumps({"env": env_id, "env_kwargs": env_kwargs, "episodes": episodes, "na": na, "nf": nf,
                      "version": CACHE_VERSION}, sort_keys=True, default=str)
    digest = hashlib.sha256(key.encode()).hexdigest()[:10]
    return Path(cache_dir) / f"best-constant-{env_id.split('/')[-1]}-{digest}.json"


def best_constant(env_id: str, env_kwargs: dict | None, episodes: int, cache_dir: Path, na: int = NA, nf: int = NF,
                  progress: bool = False) -> dict:
    """``a``, ``f`` (the forcing), the grid's ``train_return`` and agents.evaluate's
    summary (``mean``, ``std``, ``iqm``, ``episodes``, ``returns``) of the best constant
    forcing; from ``cache_dir`` when it was found before."""
    from agents.policies.grid import grid_search
    from agents.evaluation.scoring import evaluate

    env_kwargs = dict(env_kwargs or {})
    path = cache_path(env_id, env_kwargs, episodes, cache_dir, na, nf)
    if path.exists():
        try:
            return json.loads(path.read_text())
        except ValueError:
            pass  # a torn write: computed again below
    if progress:
        print(f"best constant forcing of {env_id}: a {na} x {nf} grid, then {episodes} test episodes "
              f"(cached in {path})", file=sys.stderr)
    grid = grid_search(env_id, env_kwargs, na=na, nf=nf, progress=progress)
    result = evaluate(env_id, [grid.policy], episodes, env_kwargs, progress=progress)
    out = {"env": env_id, "env_kwargs": result["env_kwargs"], "a": grid.best_a, "f": grid.best_f,
           "action": list(grid.policy.action), "train_return": grid.best_return, "grid": [na, nf],
           **{k: result[k] for k in ("mean", "std", "iqm", "episodes", "returns", "task_per_step")}}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(out, indent=2))
    os.replace(tmp, path)
    return out
