"""The hyperparameter search run here, by Optuna's TPE sampler with a fixed budget.

Each trial is one training run, scored on the validation seeds.

    python -m agents.search --id drop_env/DropPolygon-v1 --algo ppo --trials 6 --timesteps 15000
    python -m agents.search --id drop_env/DropShape-v1 --algo recurrent-ppo --trials 8 --timesteps 20000

The budget is fixed before the search starts: ``--trials`` runs of ``--timesteps`` env steps
each, all with training seed ``--seed`` (the differences between trials are the
hyperparameters'), every other setting the env's block of ``--config``. A trial draws
from the search space (``--space``, default ``SPACES[algo]``:
:mod:`agents.training.search.space`), trains (:mod:`agents.training.search.trial`) in
``OUT/<slug>/trial-NNN/`` (a complete run folder: validation.csv, best/) and is
scored by its best validation's mean return (``--val-episodes`` deterministic episodes on
the validation seeds 500000 + e, never the test seeds): the return of the model its
``best/`` holds. No trial is stopped early: each costs the same.

The sampler is seeded per trial (``--seed`` and the trial's number) and fits the trials
that finished before it, so the same command gives the same trials. The study lives in
``OUT/<slug>.db`` (sqlite): a killed search continues when the same command is run again,
a trial it was in the middle of resuming from its run's last checkpoint (train.py
--resume, which continues exactly). ``OUT/<slug>.json`` holds every trial (its
hyperparameters, score, validation rows, wall time) and the winner, with the block to
put into agents/training/hyperparams.yml. Exit status: 0 done, 2 bad input.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import yaml

from agents.evaluation.env_factory import UserError, check_env_id
from agents.training.hyperparams import DEFAULT_FILE, ON_POLICY, PPOConfig, block_keys
from agents.training.search.space import block, check_space, read_space
from agents.training.search.trial import Trial, arguments, outcome

OUT = Path("runs/results/search")


def slug(env_id: str, algo: str) -> str:
    return f"{env_id.split('/')[-1]}-{algo}"


def suggest(trial, space: dict) -> dict:
    """The trial's draw from ``space``."""
    out = {}
    for name, dist in space.items():
        (kind, args), = dist.items()
        if kind == "loguniform":
            out[name] = trial.suggest_float(name, *args, log=True)
        elif kind == "uniform":
            out[name] = trial.suggest_float(name, *args)
        else:
            out[name] = trial.suggest_categorical(name, list(args))
    return out


def _sampler(seed: int, number: int, trials: int):
    import optuna

    # with a small budget TPE needs a few random draws first; after them it models the rest
    startup = max(2, trials // 3)
    return optuna.samplers.TPESampler(seed=seed * 100_003 + number, n_startup_trials=startup)


def _train(trial: Trial, progress: bool) -> dict:
    """Train (or resume) the trial's run here; what it wrote."""
    from agents.training import train

    code = train.main([*arguments(trial), "--progress" if progress else "--no-progress"])
    if code == 130:
        raise KeyboardInterrupt
    if code != 0:
        raise UserError(f"the training of {trial.run_dir} failed (exit status {code})")
    return outcome(trial.run_dir)


def run_search(env_id: str, algo: str, trials: int, timesteps: int, seed: int = 0, out: Path = OUT,
               config: str | Path = DEFAULT_FILE, val_episodes: int = 8, progress: bool = True,
               space: str | None = None) -> dict:
    """Run the search to ``trials`` finished trials (continuing a stored one) and return
    the summary written to ``out/<slug>.json``; ``space`` a search-space YAML file (default
    ``SPACES[algo]``)."""
    import optuna
    from optuna.trial import TrialState

    check_env_id(env_id)
    if algo not in ON_POLICY:  # the search space is PPO's
        raise UserError(f"--algo {algo!r} is not one of {list(ON_POLICY)}")
    for name, value in (("--trials", trials), ("--timesteps", timesteps), ("--val-episodes", val_episodes)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise UserError(f"{name} {value!r} must be an integer >= 1")
    try:
        base = PPOConfig.from_file(config, env_id, algo).override(n_timesteps=timesteps)
    except ValueError as e:
        raise UserError(str(e)) from None
    drawn = read_space(space, algo)
    check_space(base, drawn)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = slug(env_id, algo)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{(out / (name + '.db')).resolve()}"
    study = optuna.create_study(study_name=name, storage=storage, direction="maximize", load_if_exists=True)
    setup = {"env": env_id, "algo": algo, "timesteps": timesteps, "seed": seed, "val_episodes": val_episodes,
             **({"space": drawn} if space is not None else {})}
    stored = study.user_attrs.get("setup")
    if stored is None:
        study.set_user_attr("setup", setup)
    elif stored != setup:
        raise UserError(f"{out / (name + '.db')} holds a search with {stored}, not {setup}; give another --out "
                        f"or the same settings")
    t0 = time.perf_counter()
    while True:
        done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
        if len(done) >= trials:
            break
        # a trial left running by a killed search: finish it first (its run resumes)
        stale = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.RUNNING]
        if stale:
            number, hp, params = stale[0].number, stale[0].user_attrs["hyperparams"], stale[0].params
        else:
            study.sampler = _sampler(seed, len(study.trials), trials)
            trial = study.ask()
            params = suggest(trial, drawn)
            number, hp = trial.number, block(base, params)
            trial.set_user_attr("hyperparams", hp)
        run_dir = out / name / f"trial-{number:03d}"
        if progress:
            print(f"trial {number} ({len(done) + 1} of {trials}): {json.dumps(params)}", file=sys.stderr)
        result = _train(Trial(env_id, algo, hp, seed, run_dir, run_dir.parent / f"{run_dir.name}.yml", timesteps,
                              max(1, timesteps // 4), eval_episodes=0, val_episodes=val_episodes), progress)
        score = max(r["mean_return"] for r in result["validation"])
        stored_trial = study.trials[number]
        study._storage.set_trial_user_attr(stored_trial._trial_id, "run", str(run_dir))
        study._storage.set_trial_user_attr(stored_trial._trial_id, "wall_s", result["train"]["wall_s"])
        study.tell(number, score)
        if progress:
            print(f"trial {number}: best validation return {score:.3f} "
                  f"({result['train']['env_steps_per_s']:.0f} env steps/s)", file=sys.stderr)
    summary = summarize(study, base, setup, out / name)
    summary["wall_s_this_call"] = time.perf_counter() - t0
    (out / f"{name}.json").write_text(json.dumps(summary, indent=2))
    return summary


def summarize(study, base: PPOConfig, setup: dict, trials_dir: Path) -> dict:
    from optuna.trial import TrialState

    from agents.training.validation import VALIDATION_CSV, read_rows

    rows = []
    for t in study.get_trials(deepcopy=False):
        run = t.user_attrs.get("run")
        rows.append({"number": t.number, "state": t.state.name, "score": t.value, "params": t.params,
                     "hyperparams": t.user_attrs.get("hyperparams"), "run": run, "wall_s": t.user_attrs.get("wall_s"),
                     "validation": read_rows(Path(run) / VALIDATION_CSV) if run else []})
    complete = [r for r in rows if r["state"] == TrialState.COMPLETE.name]
    winner = max(complete, key=lambda r: r["score"]) if complete else None
    return {**setup, "sampler": "optuna TPESampler, seeded per trial", "trials": rows,
            "winner": winner and {"number": winner["number"], "score": winner["score"], "params": winner["params"],
                                  "run": winner["run"], "best_model": str(Path(winner["run"]) / "best"),
                                  "block": {block_keys(setup["env"], setup["algo"])[0]: winner["hyperparams"]}}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.search [--executor optuna]",
                                description=__doc__.split("\n")[0] + " (--executor ray: on a Ray cluster)")
    p.add_argument("--id", "--env", dest="env", required=True, help="registered env id, e.g. drop_env/DropPolygon-v1")
    p.add_argument("--algo", default="ppo", help=f"{' or '.join(ON_POLICY)}")
    p.add_argument("--trials", type=int, default=6, help="trials (train.py runs) of the search")
    p.add_argument("--timesteps", type=int, default=15000, help="env steps of each trial")
    p.add_argument("--seed", type=int, default=0, help="seeds the sampler and every trial's training")
    p.add_argument("--val-episodes", type=int, default=8, help="validation episodes that score a trial")
    p.add_argument("--config", default=str(DEFAULT_FILE), help="hyperparameter YAML: the block the draws change")
    p.add_argument("--space", default=None, help="search space YAML (default: agents.training.search.space.SPACES)")
    p.add_argument("--out", default=str(OUT), help="folder of the study (sqlite), its JSON and the trials' runs")
    p.add_argument("--progress", default=True, action=argparse.BooleanOptionalAction, help="show progress")
    args = p.parse_args(argv)
    try:
        summary = run_search(args.env, args.algo, args.trials, args.timesteps, args.seed, Path(args.out), args.config,
                             args.val_episodes, args.progress, args.space)
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted; the same command continues the search", file=sys.stderr)
        return 130
    w = summary["winner"]
    print(f"{args.env} {args.algo}: {len(summary['trials'])} trials of {args.timesteps} steps; winner trial "
          f"{w['number']} (best validation return {w['score']:.3f}): {json.dumps(w['params'])} -> "
          f"{Path(args.out) / (slug(args.env, args.algo) + '.json')}")
    print(yaml.safe_dump(w["block"], sort_keys=False), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
