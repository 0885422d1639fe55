"""Train PPO or SAC (stable-baselines3), RecurrentPPO or TQC (sb3-contrib) on a drop environment.

    python train.py                                    # the default env, PPO
    python train.py --env drop_env/DropPolygon-v0 --env-kwargs target_lobes=4 --seed 1
    python train.py --algo recurrent-ppo --timesteps 20000
    python train.py --algo tqc --env drop_env/DropShape-v1      # TQC with HER's replay buffer
    python train.py --resume runs/DropLocking-v0-s0-20261214-231500   # after Ctrl-C or a kill

Writes into the run folder (``--out``, default runs/<env>-<algo>-s<seed>-<time>/):

    config.yaml          the exact configuration (arguments, hyperparameters, versions)
    checkpoints/         the last two checkpoints (every --checkpoint-every steps): model,
                         env mid-episode, VecNormalize statistics, RNG states, episodes
                         (and RecurrentPPO's LSTM states, SAC's and TQC's replay buffer)
    model.zip            the final model (+ vecnormalize.pkl when observations are normalised)
    best/                the model of the best validation (model.zip, vecnormalize.pkl, best.json)
    validation.csv       every validation: env steps, mean/std return, task score, success rate
    episodes.csv         every training episode: env steps at its end, return, length
    learning_curve.png   training episode return against env steps
    eval.json            the final model scored by agents.evaluate (deterministic actions)
    train.json           wall time, env steps/s, the evaluation's headline numbers, the best
                         validation and the best constant forcing's evaluation
    tb/                  TensorBoard logs (tensorboard --logdir runs): SB3's and task/*, validation/*

Every --eval-every env steps (default: four times a run, in whole rollouts, fewer where
episodes are so long that validating would cost over a quarter of training) and at the end
the policy is validated deterministically on --val-episodes episodes seeded 500000 + e
(agents.training.validation), disjoint from the training seeds and the test seeds of
agents.evaluate; validation does not change training. The final model is then evaluated
on the test seeds and, with --baseline (the default), compared on the same episodes with
the best constant forcing the baselines study reports (docs/data/baselines/<id>.json, where
it ran the env with the same keyword arguments; else the study's grid search run here: the
last line says which), cached in <out's parent>/cache/.

The hyperparameters come from agents/training/hyperparams.yml (or --config): the block of the env
id (``recurrent-ppo:<id>``, ``sac:<id>``, ``tqc:<id>`` for the other algorithms); --timesteps
and --n-envs override theirs. A Dict observation (goal-conditioned env) gets the algorithm's
MultiInput policy, and SAC and TQC there SB3's HerReplayBuffer (the block's ``her``).
Checkpoints and validations fall at an update's start: every rollout for PPO, every
``train_freq`` steps of all members for SAC and TQC.
--resume continues from the newest checkpoint that loads (falling back to the one before
it, and saying so); with it only --timesteps (a larger total extends a finished run),
--device, --checkpoint-every, --eval-episodes, --baseline and --progress may be given.
Exit status: 0 done (or already finished), 2 bad input or no usable checkpoint, 130
interrupted (resume with --resume).
"""
from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path

from drop_env.atomic import write_text
from agents.evaluation.env_factory import UserError, make_vec_env, parse_env_kwargs
from agents.training.hyperparams import ALGOS, OFF_POLICY, config_class
from agents.training.run_args import STUDY_DATA, parse_args, resolve


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    args, given = parse_args(argv, description=__doc__.split("\n")[0])
    if args.algo not in ALGOS:
        print(f"error: --algo {args.algo!r} is not one of {list(ALGOS)}", file=sys.stderr)
        return 2
    try:
        run = resolve(args, given)
        if args.resume:
            from agents.training.ppo import finished_steps

            done = finished_steps(args.resume)
            if done is not None and done >= run["timesteps"]:
                if done > run["timesteps"]:
                    raise UserError(f"--timesteps {run['timesteps']} is below the {done} steps {args.resume} has "
                                    f"done; give a larger total to extend it")
                print(f"{args.resume} is finished ({done} of {done} steps; its results are in train.json and "
                      f"eval.json); give --timesteps N with N > {done} to train it on", file=sys.stderr)
                return 0
        env_kwargs = parse_env_kwargs(run["env_kwargs"])
        cfg = config_class(run["algo"]).from_dict(run["hyperparams"])
        # fail on a bad keyword now, before anything is written
        venv = make_vec_env(run["env"], cfg.n_envs, run["seed"], env_kwargs)
        try:
            cfg.for_spaces(run["algo"], venv.observation_space)
            if run["algo"] in OFF_POLICY:
                cfg.check_episodes(venv.observation_space, episode_limit(run["env"], env_kwargs))
        except ValueError as e:
            venv.close()
            raise UserError(str(e)) from None
        return train(run, cfg, venv, env_kwargs, progress=args.progress, resume=bool(args.resume))
    except UserError as e:  # a CheckpointError too: the run's folder is the user's to fix
        print(f"error: {e}", file=sys.stderr)
        return 2


def episode_limit(env_id: str, env_kwargs: dict) -> int | None:
    import gymnasium

    return env_kwargs.get("max_episode_steps") or gymnasium.spec(env_id).max_episode_steps


def train(run: dict, cfg, venv, env_kwargs: dict, progress: bool, resume: bool) -> int:
    import torch
    import yaml

    from agents.evaluation.scoring import evaluate
    from agents.training import ppo
    from agents.training.callbacks import TrainingCallback
    from agents.training.curves import plot_runs
    from agents.training.trained_policy import TrainedPolicy, save_final
    from agents.training.validation import VALIDATION_CSV, ValidationCallback, Validator, every_default, read_rows

    run_dir = Path(run["out"])
    algo = run["algo"]
    device = "cuda" if run["device"] == "auto" and torch.cuda.is_available() else run["device"]
    device = "cpu" if device == "auto" else device
    if device == "cpu":
        torch.set_num_threads(1)  # a 64x64 MLP gains nothing from threads that fight the kernel's
    tb = str(run_dir / "tb")
    total = int(run["timesteps"])
    log = lambda msg: print(msg, file=sys.stderr)  # noqa: E731
    loaded = ppo.load_latest(run_dir, device, tb, log) if resume else None
    if run.get("eval_every") is None:  # fixed at the start: an extended run keeps its schedule
        run["eval_every"] = every_default(total, cfg.rollout_steps, cfg.n_envs, episode_limit(run["env"], env_kwargs))
    if loaded is not None:
        model, episodes, state, ckpt = loaded
        if model.num_timesteps > total:
            raise UserError(f"--timesteps {total} is below the {model.num_timesteps} steps of {ckpt}; give a larger total")
        venv.close()  # the checkpoint holds the env as it was
        wall_before = state["wall_s"]
        log(f"resuming {run_dir} from {ckpt.name}: {model.num_timesteps} of {total} steps done")
        # the validations after the checkpoint are done again (the same, as training is)
        rows = [r for r in read_rows(run_dir / VALIDATION_CSV) if r["steps"] <= model.num_timesteps]
        write_text(run_dir / "config.yaml", yaml.safe_dump(run, sort_keys=False, allow_unicode=True))
    else:
        if resume:
            log(f"{run_dir} has no checkpoint yet; starting it from step 0")
        run_dir.mkdir(parents=True, exist_ok=True)
        adapted = cfg.for_spaces(algo, venv.observation_space)  # a Dict observation: MultiInput, goals raw
        model = ppo.build_model(adapted, ppo.wrap_env(venv, adapted), run["seed"], device, tb, algo)
        episodes, wall_before, rows = [], 0.0, []
        write_text(run_dir / "config.yaml", yaml.safe_dump(run, sort_keys=False, allow_unicode=True))
    t0 = time.perf_counter()
    every = -(-run["checkpoint_every"] // cfg.rollout_steps) * cfg.rollout_steps
    name = ppo.TB_NAMES[algo]
    callback = TrainingCallback(run_dir, total, every, episodes,
                                lambda: {"wall_s": wall_before + time.perf_counter() - t0, "total": total},
                                progress=progress, desc=name)
    validation = ValidationCallback(Validator(run["env"], env_kwargs, run["val_episodes"]), run_dir,
                                    -(-run["eval_every"] // cfg.rollout_steps) * cfg.rollout_steps, rows)
    # SIGTERM (a kill from a scheduler) ends the run like Ctrl-C: the last checkpoint stands
    previous = signal.signal(signal.SIGTERM, _interrupt)
    remaining = max(0, total - model.num_timesteps)
    try:
        if remaining:
            # the checkpoint callback first: a checkpoint holds the state before that step's validation
            model.learn(total_timesteps=remaining, callback=[callback, validation], reset_num_timesteps=False,
                        tb_log_name=name, progress_bar=False)
        validation.init_callback(model)
        validation.validate()  # the final model's (once: a step already validated is not again)
        model.logger.dump(model.num_timesteps)
    except KeyboardInterrupt:
        last = ppo.latest_checkpoint(run_dir)
        where = f"its last checkpoint ({last.name})" if last else "step 0 (no checkpoint yet)"
        log(f"\ninterrupted at step {model.num_timesteps}; python train.py --resume {run_dir} continues from {where}")
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
        validation.validator.close()
    wall = wall_before + time.perf_counter() - t0
    # the end is a checkpoint too, so --resume --timesteps <more> extends a finished run
    ppo.save_checkpoint(run_dir, model, episodes, {"wall_s": wall, "total": total})
    save_final(run_dir, model)
    ppo.write_episodes(run_dir / "episodes.csv", episodes)
    plot_runs({name: [episodes]}, run_dir / "learning_curve.png", f"{run['env']} seed {run['seed']}")
    best = validation.best
    summary = {"env": run["env"], "algo": algo, "seed": run["seed"], "timesteps": model.num_timesteps, "wall_s": wall,
               "env_steps_per_s": model.num_timesteps / wall if wall > 0 else None, "episodes": len(episodes),
               "eval_mean": None, "eval_std": None, "eval_iqm": None, "device": device,
               "validations": len(validation.rows), "best_validation": best}
    result = reference = None
    if run["eval_episodes"]:
        policy = TrainedPolicy(model, model.get_vec_normalize_env())
        result = evaluate(run["env"], [policy], run["eval_episodes"], env_kwargs, progress=progress)
        (run_dir / "eval.json").write_text(json.dumps(result, indent=2))
        summary.update(eval_mean=result["mean"], eval_std=result["std"], eval_iqm=result["iqm"])
        if run.get("baseline", True):
            from agents.policies.constant_reference import best_constant

            reference = best_constant(run["env"], env_kwargs, run["eval_episodes"], run_dir.parent / "cache",
                                      progress=progress, study_data=STUDY_DATA)
            summary["best_constant"] = {k: reference[k]
                                        for k in ("a", "f", "source", "mean", "std", "iqm", "episodes")}
    # written last: its presence says the run is finished
    write_text(run_dir / "train.json", json.dumps(summary, indent=2))
    model.get_env().close()
    scored = (f"eval return {result['mean']:.2f} ± {result['std']:.2f} (IQM {result['iqm']:.2f}, "
              f"{result['episodes']} episodes)" if result is not None else "no evaluation")
    print(f"{run['env']} {algo} seed {run['seed']}: {model.num_timesteps} steps in {wall:.0f} s "
          f"({summary['env_steps_per_s']:.0f} env steps/s); {scored} -> {run_dir}")
    if best is not None:
        print(f"best validation: return {best['mean_return']:.2f} at step {best['steps']} "
              f"(task score {best['task_score']:.3f}) -> {run_dir / 'best'}")
    if reference is not None:
        from agents.evaluation.stats import compare

        # paired over the same test episodes; "beats" only where the interval excludes 0
        c = compare(result["returns"], reference["returns"])
        d = c["mean_difference"]
        print(f"best constant forcing (a′ = {reference['a']:g}, f′ = {reference['f']:g}; {reference['source']}): "
              f"eval return {reference['mean']:.2f} ± {reference['std']:.2f} on the same {reference['episodes']} "
              f"test episodes; "
              f"{algo} − constant {d['value']:+.2f} [95 % CI {d['lo']:+.2f}, {d['hi']:+.2f}]: "
              f"{algo} {c['verdict']} it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
