"""The command line of a training run: its arguments (one line of help each), their checks,
and the run's complete configuration they resolve to (or, for --resume, the saved one)."""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

from agents.evaluation.env_factory import DEFAULT_ENV, UserError, check_env_id, parse_env_kwargs, plain
from agents.training.hyperparams import ALGOS, DEFAULT_FILE, config_class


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


# The baselines study's data as a checkout holds it, relative to the working folder (the
# README's commands run from the checkout's root): its best constant is the reference the
# final model is compared with; elsewhere the study's grid search stands in.
STUDY_DATA = Path("docs", "data", "baselines")

# What --resume may change: the rest is the run's and stays as its config.yaml says.
RESUME_OPTIONS = ("resume", "timesteps", "device", "checkpoint_every", "eval_episodes", "baseline", "progress")


def parse_args(argv=None, description: str = "") -> tuple[Args, set[str]]:
    """The arguments, and the names of those given on the command line."""
    p = argparse.ArgumentParser(prog="train.py", description=description, allow_abbrev=False)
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
            run.setdefault("algo", "ppo")  # runs from before --algo
            run["hyperparams"] = config_class(run["algo"]).from_dict(run["hyperparams"]).to_dict()  # checked again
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
        cfg = config_class(args.algo).from_file(args.config, args.env, args.algo).override(
            n_envs=args.n_envs, n_timesteps=args.timesteps)
    except ValueError as e:  # a bad file or value: the user's to fix, not a traceback
        raise UserError(str(e)) from None
    env_kwargs = {**parse_env_kwargs(cfg.env_kwargs), **parse_env_kwargs(args.env_kwargs)}
    import gymnasium
    import sb3_contrib
    import stable_baselines3
    import torch

    import drop_env

    return {
        "env": args.env, "algo": args.algo, "env_kwargs": plain(env_kwargs), "timesteps": cfg.n_timesteps,
        "seed": args.seed, "out": out, "device": args.device, "checkpoint_every": args.checkpoint_every,
        "eval_every": args.eval_every, "val_episodes": args.val_episodes,
        "eval_episodes": args.eval_episodes, "baseline": args.baseline, "config_file": args.config,
        "hyperparams": plain(cfg.to_dict()), "command": " ".join(sys.argv),
        "versions": {"python": platform.python_version(), "drop_env": getattr(drop_env, "__version__", "0.1.0"),
                     "gymnasium": gymnasium.__version__, "stable_baselines3": stable_baselines3.__version__,
                     "sb3_contrib": sb3_contrib.__version__, "torch": str(torch.__version__)},
    }
