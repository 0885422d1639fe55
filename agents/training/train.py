"""Train PPO (stable-baselines3) or RecurrentPPO (sb3-contrib) on a drop environment.

    python train.py                                    # the default env, PPO
    python train.py --env drop_env/DropPolygon-v0 --env-kwargs target_lobes=4 --seed 1
    python train.py --algo recurrent-ppo --timesteps 20000
    python train.py --resume runs/DropLocking-v0-s0-20261214-231500   # after Ctrl-C or a kill

Writes into the run folder (``--out``, default runs/<env>-<algo>-s<seed>-<time>/):

    config.yaml          the exact configuration (arguments, hyperparameters, versions)
    checkpoints/         the last two checkpoints (every --checkpoint-every steps): model,
                         env mid-episode, VecNormalize statistics, RNG states, episodes
                         (and RecurrentPPO's LSTM states)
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
(agents.validation), disjoint from the training seeds and the test seeds of
agents.evaluate; validation does not change training. The final model is then evaluated
on the test seeds and, with --baseline (the default), compared on the same episodes with
the best constant forcing the baselines study reports (docs/data/baselines/<id>.json, where
it ran the env with the same keyword arguments; else the study's grid search run here: the
last line says which), cached in <out's parent>/cache/.

The hyperparameters come from agents/hyperparams.yml (or --config): the block of the env
id (``recurrent-ppo:<id>`` for --algo recurrent-ppo); --timesteps and --n-envs override
theirs. A Dict observation (goal-conditioned env) gets the algorithm's MultiInput policy.
--resume continues from the newest checkpoint that loads (falling back to the one before
it, and saying so); with it only --timesteps (a larger total extends a finished run),
--device, --checkpoint-every, --eval-episodes, --baseline and --progress may be given.
Exit status: 0 done (or already finished), 2 bad input or no usable checkpoint, 130
interrupted (resume with --resume).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

# before torch loads its OpenMP runtime: see agents/ppo.py (idle OpenMP threads would spin
# between torch's calls and take the cores from the simulator)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from agents.evaluation.env_factory import DEFAULT_ENV, UserError, check_env_id, make_vec_env, parse_env_kwargs  # noqa: E402
from agents.training.hyperparams import ALGOS, DEFAULT_FILE, PPOConfig  # noqa: E402


@dataclass
class Args:
    env: str = field(default=DEFAULT_ENV, metadata={"help": "registered env id, e.g. drop_env/DropPolygon-v0"})
    algo: str = field(default="ppo", metadata={"help": f"algorithm: {' or '.join(ALGOS)}"})
    env_kwargs: str = field(default="", metadata={"help": "env keyword arguments: JSON or key=value pairs, e.g. target_ratio=4"})
    timesteps: int | None = field(default=None, metadata={"help": "total env steps (default: the config's n_timesteps)"})
    n_envs: int | None = field(default=None, metadata={"help": "members of the batched vector env (default: the config's)"})
    seed: int = field(default=0, metadata={"help": "seeds PPO (python, numpy, torch) and the env members seed, seed+1, ..."})
    out: str | None = field(default=None, metadata={"help": "run folder (default runs/<env>-s<seed>-<time>)"})
    device: str = field(default="auto", metadata={"help": "torch device: auto, cpu or cuda"})
    config: str = field(default=str(DEFAULT_FILE), metadata={"help": "hyperparameter YAML, one block per env id"})
    resume: str | None = field(default=None, metadata={"help": "continue the run in this folder from its last checkpoint"})
    checkpoint_every: int = field(default=8192, metadata={"help": "env steps between checkpoints (rounded up to whole rollouts)"})
    eval_every: int | None = field(default=None, metadata={
        "help": "env steps between validations (rounded up to whole rollouts; default: 4 per run, fewer when "
                "validating would cost over a quarter of training's env calls)"})
    val_episodes: int = field(default=8, metadata={"help": "episodes of each validation (seeds 500000 + e)"})
    eval_episodes: int = field(default=16, metadata={
        "help": "episodes of the final evaluation on the test seeds (0: none, and no --baseline)"})
    baseline: bool = field(default=True, metadata={"help": "compare the final model with the best constant forcing"})
    progress: bool = field(default=True, metadata={"help": "show a progress bar"})


# What --resume may change: the rest is the run's and stays as its config.yaml says.
RESUME_OPTIONS = ("resume", "timesteps", "device", "checkpoint_every", "eval_episodes", "baseline", "progress")


def parse_args(argv=None) -> tuple[Args, set[str]]:
    """The arguments, and the names of those given on the command line."""
    p = argparse.ArgumentParser(prog="train.py", description=__doc__.split("\n")[0], allow_abbrev=False)
    for f in fields(Args):
        flag = "--" + f.name.replace("_", "-")
        text = f.metadata["help"] + (f" (default: {f.default})" if f.default not in (None, "") else "")
        if f.type == "bool":
            p.add_argument(flag, default=f.default, action=argparse.BooleanOptionalAction, help=text)
        else:
            kind = int if "int" in str(f.type) else str
            p.add_argument(flag, type=kind, default=f.default, help=text)
    argv = sys.argv[1:] if argv is None else list(argv)
    flags = {a.split("=", 1)[0] for a in argv if a.startswith("--")}
    given = {f.name for f in fields(Args)
             if {"--" + f.name.replace("_", "-"), "--no-" + f.name.replace("_", "-")} & flags}
    return Args(**vars(p.parse_args(argv))), given


def _plain(value):
    """YAML/JSON-safe: tuples as lists."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _check_common(args: Args) -> None:
    """The options a fresh run and a resumed one share."""
    if args.timesteps is not None and args.timesteps < 1:
        raise UserError(f"--timesteps {args.timesteps} must be >= 1 (the run's total of env steps)")
    for name in ("checkpoint_every", "eval_episodes", "val_episodes", "eval_every"):
        low = 0 if name == "eval_episodes" else 1
        if getattr(args, name) is not None and getattr(args, name) < low:
            raise UserError(f"--{name.replace('_', '-')} {getattr(args, name)} must be >= {low}")
    device = args.device
    if device not in ("auto", "cpu") and not (device == "cuda" or device.startswith("cuda:") and device[5:].isdigit()):
        raise UserError(f"--device {device!r}: use auto, cpu, cuda or cuda:N")
    if device.startswith("cuda"):
        import torch

        if not torch.cuda.is_available():
            raise UserError(f"--device {device}: torch sees no CUDA device here; use cpu or auto")
        if device[5:] and int(device[5:]) >= torch.cuda.device_count():
            raise UserError(f"--device {device}: torch sees {torch.cuda.device_count()} CUDA device(s)")


SEED_MAX = 2**32 - 1  # numpy's legacy seeding (which stable-baselines3 calls) takes 0 .. 2**32 - 1


def _check_out(out: str) -> None:
    """A run folder train.py can create (or an empty one) and write into: checked before
    any set-up, so that a bad --out costs nothing."""
    path = Path(out)
    try:
        if path.exists():
            if not path.is_dir():
                raise UserError(f"--out {out!r} is a file; give a folder (new or empty)")
            if any(path.iterdir()):
                raise UserError(f"--out {out!r} exists and is not empty; continue it with --resume {out} "
                                f"or pick another folder")
        base = next(p for p in (path.absolute(), *path.absolute().parents) if p.exists())
        if not base.is_dir():
            raise UserError(f"--out {out!r}: {base} is a file, so the folder cannot be made; give another folder")
        if not os.access(base, os.W_OK | os.X_OK):
            raise UserError(f"--out {out!r}: {base} is not writable; give a folder you can write to")
    except OSError as e:  # e.g. a parent that may not be searched
        raise UserError(f"--out {out!r}: {e.strerror or e}; give a folder you can write to") from None


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def resolve(args: Args, given: set[str] = frozenset()) -> dict:
    """The run's complete configuration, checked; for --resume the saved one, with the
    options --resume may change (``given``: the options typed) applied."""
    import yaml

    _check_common(args)
    if args.resume:
        run_dir = Path(args.resume)
        if not (run_dir / "config.yaml").exists():
            raise UserError(f"--resume {args.resume!r} has no config.yaml; give the folder a train.py run wrote")
        fixed = sorted(given - set(RESUME_OPTIONS))
        if fixed:
            flags = lambda names: ", ".join("--" + n.replace("_", "-") for n in names)  # noqa: E731
            raise UserError(f"--resume continues the run as its config.yaml says; {flags(fixed)} cannot change it "
                            f"(with --resume give only {flags(RESUME_OPTIONS[1:])})")
        try:
            run = yaml.safe_load((run_dir / "config.yaml").read_text())
            run["hyperparams"] = PPOConfig.from_dict(run["hyperparams"]).to_dict()  # checked again
            run.setdefault("algo", "ppo")  # runs from before --algo
            run.setdefault("val_episodes", Args.val_episodes)
            run.setdefault("eval_every", None)
        except (yaml.YAMLError, TypeError, KeyError, ValueError, AttributeError) as e:
            raise UserError(f"--resume {args.resume!r}: its config.yaml is not one train.py wrote ({e})") from None
        run["out"] = str(run_dir)  # the folder may have moved since
        run.setdefault("baseline", True)
        for name in ("timesteps", "device", "checkpoint_every", "eval_episodes", "baseline"):
            if name in given:
                run[name] = getattr(args, name)
        return run
    if not 0 <= args.seed <= SEED_MAX:
        raise UserError(f"--seed {args.seed} must be in 0 .. {SEED_MAX} (the range numpy's seeding takes), "
                        f"e.g. --seed 0")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = args.out or f"runs/{args.env.split('/')[-1]}-{args.algo}-s{args.seed}-{stamp}"
    _check_out(out)
    check_env_id(args.env)
    try:
        cfg = PPOConfig.from_file(args.config, args.env, args.algo).override(n_envs=args.n_envs,
                                                                             n_timesteps=args.timesteps)
    except ValueError as e:  # a bad file or value: the user's to fix, not a traceback
        raise UserError(str(e)) from None
    env_kwargs = {**parse_env_kwargs(cfg.env_kwargs), **parse_env_kwargs(args.env_kwargs)}
    import gymnasium
    import sb3_contrib
    import stable_baselines3
    import torch

    import drop_env

    return {
        "env": args.env, "algo": args.algo, "env_kwargs": _plain(env_kwargs), "timesteps": cfg.n_timesteps,
        "seed": args.seed, "out": out, "device": args.device, "checkpoint_every": args.checkpoint_every,
        "eval_every": args.eval_every, "val_episodes": args.val_episodes,
        "eval_episodes": args.eval_episodes, "baseline": args.baseline, "config_file": args.config,
        "hyperparams": _plain(cfg.to_dict()), "command": " ".join(sys.argv),
        "versions": {"python": platform.python_version(), "drop_env": getattr(drop_env, "__version__", "0.1.0"),
                     "gymnasium": gymnasium.__version__, "stable_baselines3": stable_baselines3.__version__,
                     "sb3_contrib": sb3_contrib.__version__, "torch": str(torch.__version__)},
    }


def finished_steps(run_dir: Path) -> int | None:
    """The env steps of a run that train.py finished (its train.json), else None."""
    try:
        return int(json.loads((Path(run_dir) / "train.json").read_text())["timesteps"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    args, given = parse_args(argv)
    if args.algo not in ALGOS:
        print(f"error: --algo {args.algo!r} is not one of {list(ALGOS)}", file=sys.stderr)
        return 2
    try:
        run = resolve(args, given)
        if args.resume:
            done = finished_steps(args.resume)
            if done is not None and done >= run["timesteps"]:
                if done > run["timesteps"]:
                    raise UserError(f"--timesteps {run['timesteps']} is below the {done} steps {args.resume} has "
                                    f"done; give a larger total to extend it")
                print(f"{args.resume} is finished ({done} of {done} steps; its results are in train.json and "
                      f"eval.json); give --timesteps N with N > {done} to train it on", file=sys.stderr)
                return 0
        env_kwargs = parse_env_kwargs(run["env_kwargs"])
        cfg = PPOConfig.from_dict(run["hyperparams"])
        # fail on a bad keyword now, before anything is written
        venv = make_vec_env(run["env"], cfg.n_envs, run["seed"], env_kwargs)
        try:
            cfg.for_spaces(run["algo"], venv.observation_space)
        except ValueError as e:
            venv.close()
            raise UserError(str(e)) from None
        return train(run, cfg, venv, env_kwargs, progress=args.progress, resume=bool(args.resume))
    except UserError as e:  # a CheckpointError too: the run's folder is the user's to fix
        print(f"error: {e}", file=sys.stderr)
        return 2


def train(run: dict, cfg: PPOConfig, venv, env_kwargs: dict, progress: bool, resume: bool) -> int:
    import torch
    import yaml

    from agents.training import ppo
    from agents.training.curves import plot_runs
    from agents.evaluation.evaluate import evaluate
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
        import gymnasium

        steps = env_kwargs.get("max_episode_steps") or gymnasium.spec(run["env"]).max_episode_steps
        run["eval_every"] = every_default(total, cfg.rollout_steps, cfg.n_envs, steps)
    if loaded is not None:
        model, episodes, state, ckpt = loaded
        if model.num_timesteps > total:
            raise UserError(f"--timesteps {total} is below the {model.num_timesteps} steps of {ckpt}; give a larger total")
        venv.close()  # the checkpoint holds the env as it was
        wall_before = state["wall_s"]
        log(f"resuming {run_dir} from {ckpt.name}: {model.num_timesteps} of {total} steps done")
        # the validations after the checkpoint are done again (the same, as training is)
        rows = [r for r in read_rows(run_dir / VALIDATION_CSV) if r["steps"] <= model.num_timesteps]
        _write_atomic(run_dir / "config.yaml", yaml.safe_dump(run, sort_keys=False, allow_unicode=True))
    else:
        if resume:
            log(f"{run_dir} has no checkpoint yet; starting it from step 0")
        run_dir.mkdir(parents=True, exist_ok=True)
        adapted = cfg.for_spaces(algo, venv.observation_space)  # a Dict observation: MultiInput, goals raw
        model = ppo.build_model(adapted, ppo.wrap_env(venv, adapted), run["seed"], device, tb, algo)
        episodes, wall_before, rows = [], 0.0, []
        _write_atomic(run_dir / "config.yaml", yaml.safe_dump(run, sort_keys=False, allow_unicode=True))
    t0 = time.perf_counter()
    every = -(-run["checkpoint_every"] // cfg.rollout_steps) * cfg.rollout_steps
    name = ppo.TB_NAMES[algo]
    callback = ppo.TrainingCallback(run_dir, total, every, episodes,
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
    ppo.save_final(run_dir, model)
    ppo.write_episodes(run_dir / "episodes.csv", episodes)
    plot_runs({name: [episodes]}, run_dir / "learning_curve.png", f"{run['env']} seed {run['seed']}")
    best = validation.best
    summary = {"env": run["env"], "algo": algo, "seed": run["seed"], "timesteps": model.num_timesteps, "wall_s": wall,
               "env_steps_per_s": model.num_timesteps / wall if wall > 0 else None, "episodes": len(episodes),
               "eval_mean": None, "eval_std": None, "eval_iqm": None, "device": device,
               "validations": len(validation.rows), "best_validation": best}
    result = reference = None
    if run["eval_episodes"]:
        policy = ppo.TrainedPolicy(model, model.get_vec_normalize_env())
        result = evaluate(run["env"], [policy], run["eval_episodes"], env_kwargs, progress=progress)
        (run_dir / "eval.json").write_text(json.dumps(result, indent=2))
        summary.update(eval_mean=result["mean"], eval_std=result["std"], eval_iqm=result["iqm"])
        if run.get("baseline", True):
            from agents.policies.constant_reference import best_constant

            reference = best_constant(run["env"], env_kwargs, run["eval_episodes"], run_dir.parent / "cache",
                                      progress=progress)
            summary["best_constant"] = {k: reference[k]
                                        for k in ("a", "f", "source", "mean", "std", "iqm", "episodes")}
    # written last: its presence says the run is finished
    _write_atomic(run_dir / "train.json", json.dumps(summary, indent=2))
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
