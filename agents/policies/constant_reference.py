"""The best constant forcing of an env as the reference a trained policy is printed against:
the one the baselines study reports, evaluated on the test seeds, cached.

    ref = best_constant("drop_env/DropPolygon-v1", {}, episodes=16, cache_dir=Path("runs/cache"),
                        study_data=Path("docs/data/baselines"))
    ref["a"], ref["f"], ref["mean"], ref["std"], ref["source"]

The baselines study (``python -m agents.results --set v1``, docs/BASELINES.md) writes its
best constant into ``<study_data>/<id>.json``: the best cell of the study's grid of
constant forcings (:data:`agents.policies.grid.STUDY_GRID`, every cell held on the same
training episodes). Where that file is there (a checkout's ``docs/data/baselines``; a wheel
install has none) and the study ran the id with the same env keyword arguments, its
(a′, f′) is the reference, so train.py's verdict is against the constant the study
reports. Otherwise the study's own grid search runs here; it picks the study's cell for the
study's settings. ``source`` says which of the two gave the constant.
agents.evaluation.scoring then scores it on the same test episodes as the trained model.
The result is a JSON file in ``cache_dir`` named by the env id and a hash of what decides
it (env keyword arguments, the constant's source, episodes), so a second run with the same
settings reads it instead of simulating.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

from drop_env.atomic import write_text
from agents.policies.grid import STUDY_GRID, STUDY_GRID_EPISODES

CACHE_VERSION = 3  # 3: the study's constant where its data is there (2: a 5 × 7 grid, all cells on one episode)


def study_grid() -> tuple[int, int, int]:
    """The study's grid: points over a′, over f′, and training episodes per cell."""
    return (*STUDY_GRID, STUDY_GRID_EPISODES)


def _as_json(value):
    return json.loads(json.dumps(value, default=str))  # tuples as lists, as the study's JSON holds them


def study_constant(env_id: str, env_kwargs: dict | None, study_data: Path | None) -> dict | None:
    """The study's best constant of ``env_id`` (``a``, ``f``, ``action``, ``file``,
    ``train_return``) when ``study_data`` holds the id's JSON and the study ran it with
    ``env_kwargs``; else None."""
    from agents.policies.basic import forcing_to_action

    if study_data is None:
        return None
    path = Path(study_data) / f"{env_id.split('/')[-1]}.json"
    try:
        data = json.loads(path.read_text())
        if data["env"] != env_id or data["plan"]["env_kwargs"] != _as_json(env_kwargs or {}):
            return None
        best = data["policies"]["best-constant"]
        a, f = float(best["forcing"]["a"]), float(best["forcing"]["f"])
        action = forcing_to_action(env_id, a, f, env_kwargs)
    except (OSError, ValueError, KeyError, TypeError):
        return None  # no study here (or not one for this env): the grid below stands in
    return {"a": a, "f": f, "action": [float(u) for u in action], "file": str(path),
            "train_return": best.get("training_return")}


def cache_path(env_id: str, env_kwargs: dict, episodes: int, cache_dir: Path, source: dict) -> Path:
    key = json.dumps({"env": env_id, "env_kwargs": env_kwargs, "episodes": episodes, "source": source,
                      "version": CACHE_VERSION}, sort_keys=True, default=str)
    digest = hashlib.sha256(key.encode()).hexdigest()[:10]
    return Path(cache_dir) / f"best-constant-{env_id.split('/')[-1]}-{digest}.json"


def best_constant(env_id: str, env_kwargs: dict | None, episodes: int, cache_dir: Path,
                  grid: tuple[int, int, int] | None = None, progress: bool = False,
                  study_data: Path | None = None) -> dict:
    """``a``, ``f`` (the forcing), ``source`` (the study's JSON, or the grid that chose
    it), its ``train_return`` on training episodes and agents.evaluation's summary
    (``mean``, ``std``, ``iqm``, ``episodes``, ``returns``) of the best constant forcing;
    from ``cache_dir`` when it was found before. ``grid`` (points over a′, over f′,
    training episodes per cell) is the grid searched where ``study_data`` has no constant
    for the env; default the study's (:func:`study_grid`)."""
    from agents.evaluation.scoring import evaluate
    from agents.policies.basic import ConstantPolicy
    from agents.policies.grid import grid_search

    env_kwargs = dict(env_kwargs or {})
    study = study_constant(env_id, env_kwargs, study_data)
    na, nf, m = grid or study_grid()
    if study is not None:
        key = {"study": Path(study["file"]).name, "a": study["a"], "f": study["f"]}
        source = f"the study's, {study['file']}"
    else:
        key = {"grid": [na, nf, m]}
        source = f"the best of a {na} × {nf} grid, {m} training episode{'s' * (m != 1)} per cell"
    path = cache_path(env_id, env_kwargs, episodes, cache_dir, key)
    if path.exists():
        try:
            return json.loads(path.read_text())
        except ValueError:
            pass  # a torn write: computed again below
    if progress:
        print(f"best constant forcing of {env_id}: {source}, then {episodes} test episodes "
              f"(cached in {path})", file=sys.stderr)
    if study is not None:
        a, f, action, train_return = study["a"], study["f"], study["action"], study["train_return"]
    else:
        g = grid_search(env_id, env_kwargs, na=na, nf=nf, episodes=m, progress=progress)
        a, f, action, train_return = g.best_a, g.best_f, list(g.policy.action), g.best_return
    policy = ConstantPolicy(tuple(action), "best-constant", forcing=(a, f))
    result = evaluate(env_id, [policy], episodes, env_kwargs, progress=progress)
    out = {"env": env_id, "env_kwargs": result["env_kwargs"], "a": a, "f": f, "action": list(policy.action),
           "source": source, "train_return": train_return,
           **{k: result[k] for k in ("mean", "std", "iqm", "episodes", "returns", "task_per_step")}}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(out, indent=2))
    return out
