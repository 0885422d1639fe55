"""The hyperparameter search on Ray Tune, on a cluster or here: seeds × draws of the space.

Each trial is one training run.

    python -m agents.search --executor ray                    # the default env, 4 variants x 2 seeds, here
    python -m agents.search --executor ray --env drop_env/DropPolygon-v0 --samples 8 --seeds 3 --address auto
    python -m agents.search --executor ray --space my_space.yml --timesteps 81920 --scheduler fifo

A variant is one draw from the search space (``--space``: :mod:`agents.training.search.space`,
default ``SPACES[algo]``) applied to the env's block of ``--config``; each variant runs
with every seed 0..S-1 (the same draw for all its seeds). A trial
(:mod:`agents.training.search.trial`) is one training run in its own process
(``python -m agents.training.train``, 1 CPU and as many kernel threads), in
``OUT/trials/<variant>-s<seed>/``, a complete train.py run folder:
``agents.training.trained_policy.load_policy``, ``agents.evaluate`` and the studies take
it as they take any run.

While a trial trains, each of its checkpoints is reported to Tune with the mean return of
its latest training episodes: the ASHA scheduler stops the trials that trail at a quarter
and at half of the budget (``--scheduler fifo``: none is stopped), and a trial whose process or
node is lost starts again from its last checkpoint (``train.py --resume``), on another
node if need be. A killed tuning run continues where it stopped: run the same command again
(Tune keeps its state in ``OUT/ray``).

Writes ``OUT/tune.json``: every trial (variant, hyperparameters, seed, env steps reached,
training return, evaluation of the finished ones) and every variant's evaluation over its
finished seeds, best first. Exit status: 0 done, 2 bad input.
"""
from __future__ import annotations

import argparse
import ctypes
import hashlib
import json
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path


from agents.evaluation.env_factory import DEFAULT_ENV, UserError, check_env_id
from agents.training.hyperparams import DEFAULT_FILE, ON_POLICY, PPOConfig
from agents.training.launch import child_env, train_command
from agents.training.search.space import block, check_space, read_space
from agents.training.search.trial import Trial, arguments, outcome

RECENT = 32  # training episodes the reported return averages
METRIC = "episode_return"  # mean return of the RECENT latest training episodes
POLL_S = 1.0  # how often a trial looks for a new checkpoint of its train.py


@dataclass(frozen=True)
class Setup:
    """What every trial of one tuning run shares."""

    env: str
    config: str  # the hyperparameter file (absolute path)
    out: str  # OUT (absolute path)
    timesteps: int
    checkpoint_every: int
    eval_episodes: int
    cpus: int
    algo: str = "ppo"


def variant_name(hp: dict) -> str:
    """A short stable name of a draw of hyperparameters."""
    return "v" + hashlib.sha256(json.dumps(hp, sort_keys=True).encode()).hexdigest()[:8]


def _tune_space(space: dict):
    from ray import tune

    make = {"loguniform": lambda v: tune.loguniform(*v), "uniform": lambda v: tune.uniform(*v),
            "choice": tune.choice}
    return {name: make[kind](values) for name, dist in space.items() for kind, values in dist.items()}


# -- one trial, run by Tune on some node ---------------------------------------------------
def _die_with_parent():
    """In the child: receive SIGTERM when the trial's process dies (Linux), so a trial that
    Tune stops or loses never leaves its train.py running; train.py takes SIGTERM like
    Ctrl-C and keeps its last checkpoint."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _state(ckpt: Path) -> dict:
    """What a checkpoint tells Tune: its env steps and the mean return of its latest
    training episodes."""
    from agents.training.ppo import read_episodes

    steps = json.loads((ckpt / "state.json").read_text())["num_timesteps"]
    returns = [e["return"] for e in read_episodes(ckpt / "episodes.csv")][-RECENT:]
    return {"timesteps": int(steps), METRIC: sum(returns) / len(returns) if returns else float("nan")}


def _copy_checkpoint(ckpt: Path, into: Path) -> Path | None:
    """``ckpt`` copied into the run folder ``into`` as its latest checkpoint; None when
    the copy is not whole."""
    from agents.training.ppo import CHECKPOINTS, LATEST, checkpoint_problem

    dest = into / CHECKPOINTS / ckpt.name
    try:
        shutil.copytree(ckpt, dest, dirs_exist_ok=True)
    except (FileNotFoundError, shutil.Error):
        return None
    (into / CHECKPOINTS / LATEST).write_text(ckpt.name)
    return dest if checkpoint_problem(dest) is None else None


def _restore(checkpoint, run_dir: Path) -> None:
    """Put Tune's last checkpoint of this trial into ``run_dir`` unless the folder already
    holds one as new (the same node, or a shared file system)."""
    from agents.training.ppo import latest_checkpoint

    mine = latest_checkpoint(run_dir)
    with checkpoint.as_directory() as d:
        theirs = latest_checkpoint(Path(d))
        if theirs is None or (mine is not None and _state(mine)["timesteps"] >= _state(theirs)["timesteps"]):
            return
        run_dir.mkdir(parents=True, exist_ok=True)
        shutil.copy2(Path(d) / "config.yaml", run_dir / "config.yaml")
        _copy_checkpoint(theirs, run_dir)


def _command(setup: Setup, hp: dict, seed: int, run_dir: Path) -> list[str]:
    """train.py's arguments: continue the run in ``run_dir``, or start it (evaluated on the
    test seeds: tune.json compares the trials)."""
    base = PPOConfig.from_file(setup.config, setup.env, setup.algo)
    return arguments(Trial(setup.env, setup.algo, block(base, hp), seed, run_dir,
                           run_dir.parent / f"{variant_name(hp)}.yml", setup.timesteps, setup.checkpoint_every,
                           setup.eval_episodes))


def trial(config: dict, setup: Setup) -> None:
    """Tune's trainable: the train.py run of ``config`` (its hyperparameters ``hp`` and its
    ``seed``), its checkpoints reported as it makes them, its evaluation at the end."""
    from ray import tune

    from agents.training.ppo import latest_checkpoint

    hp, seed = config["hp"], int(config["seed"])
    run_dir = Path(setup.out) / "trials" / f"{variant_name(hp)}-s{seed}"
    if tune.get_checkpoint() is not None:
        _restore(tune.get_checkpoint(), run_dir)
    cmd = _command(setup, hp, seed, run_dir)
    proc = subprocess.Popen(train_command(*cmd, "--no-progress"), env=child_env(NUMBA_NUM_THREADS=str(setup.cpus)),
                            preexec_fn=_die_with_parent)
    seen = None
    while proc.poll() is None:
        time.sleep(POLL_S)
        ckpt = latest_checkpoint(run_dir)
        if ckpt is not None and ckpt.name != seen:
            seen = ckpt.name
            # the end's checkpoint is reported with the evaluation, below: a report at
            # the budget would have the scheduler stop the trial before it
            _report(run_dir, ckpt, below=setup.timesteps)
    if proc.returncode != 0:
        raise RuntimeError(f"train.py {' '.join(cmd)} exited with status {proc.returncode}")
    evaluation = outcome(run_dir)["eval"]
    _report(run_dir, latest_checkpoint(run_dir), eval_mean=evaluation["mean"], eval_iqm=evaluation["iqm"],
            finished=True)


def _report(run_dir: Path, ckpt: Path, below: int | None = None, **extra) -> None:
    """Report checkpoint ``ckpt`` of the run to Tune with what it tells (and ``extra``),
    unless the copy Tune would get is not whole (train.py replaced it meanwhile: the next
    one will do) or its steps reach ``below``."""
    from ray import tune

    with tempfile.TemporaryDirectory() as d:
        shutil.copy2(run_dir / "config.yaml", Path(d) / "config.yaml")
        copy = _copy_checkpoint(ckpt, Path(d))
        if copy is None or (below is not None and _state(copy)["timesteps"] >= below):
            return
        tune.report({**_state(copy), **extra}, checkpoint=tune.Checkpoint.from_directory(d))


# -- the tuning run --------------------------------------------------------------------------
def _line(result, out: Path) -> dict:
    """One trial's line of tune.json."""
    hp, seed = result.config["hp"], int(result.config["seed"])
    name = f"{variant_name(hp)}-s{seed}"
    m = result.metrics or {}
    return {"trial": name, "variant": variant_name(hp), "hyperparams": hp, "seed": seed,
            "run": str(out / "trials" / name), "timesteps": m.get("timesteps"), METRIC: m.get(METRIC),
            "finished": bool(m.get("finished")), "eval_mean": m.get("eval_mean"), "eval_iqm": m.get("eval_iqm"),
            "error": None if result.error is None else str(result.error).splitlines()[0]}


def summarize(trials: list[dict]) -> list[dict]:
    """Per variant: its seeds, how many finished, and their mean evaluation; best first."""
    out = {}
    for t in trials:
        v = out.setdefault(t["variant"], {"variant": t["variant"], "hyperparams": t["hyperparams"], "seeds": 0,
                                          "finished": 0, "eval_means": []})
        v["seeds"] += 1
        if t["finished"]:
            v["finished"] += 1
            v["eval_means"].append(t["eval_mean"])
    rows = list(out.values())
    for v in rows:
        v["eval_mean"] = sum(v["eval_means"]) / len(v["eval_means"]) if v["eval_means"] else None

    def rank(v):  # the variants all of whose seeds finished first, then by their evaluation
        return v["finished"] < v["seeds"], -v["eval_mean"] if v["eval_mean"] is not None else float("inf")

    return sorted(rows, key=rank)


def tune_ppo(setup: Setup, space: dict, *, samples: int, seeds: int, scheduler: str = "asha",
             search_seed: int = 0, address: str | None = None, verbose: int = 1) -> dict:
    """Run (or continue) the tuning run of ``setup`` and write ``OUT/tune.json``; returns it."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler
    from ray.tune.search import BasicVariantGenerator

    from drop_env.analysis.ray_executor import connect

    connect(address)
    out = Path(setup.out)
    storage = out / "ray"
    trainable = tune.with_resources(tune.with_parameters(trial, setup=setup), {"cpu": setup.cpus})
    if tune.Tuner.can_restore(storage / "tune"):
        print(f"continuing the tuning run in {out} (its search space, seeds and schedule as first given)",
              file=sys.stderr)
        tuner = tune.Tuner.restore(str(storage / "tune"), trainable, resume_errored=True)
    else:
        grace = max(setup.checkpoint_every, setup.timesteps // 4)
        sched = (ASHAScheduler(time_attr="timesteps", max_t=setup.timesteps, grace_period=grace, reduction_factor=2)
                 if scheduler == "asha" else FIFOScheduler())
        tuner = tune.Tuner(
            trainable,
            param_space={"hp": _tune_space(space), "seed": tune.grid_search(list(range(seeds)))},
            tune_config=tune.TuneConfig(
                metric=METRIC, mode="max", num_samples=samples, scheduler=sched,
                # the same draw of hyperparameters for every seed of a variant
                search_alg=BasicVariantGenerator(constant_grid_search=True, random_state=search_seed)),
            run_config=tune.RunConfig(name="tune", storage_path=str(storage), verbose=verbose,
                                      failure_config=tune.FailureConfig(max_failures=3)))
    results = tuner.fit()
    trials = sorted((_line(r, out) for r in results), key=lambda t: t["trial"])
    report = {"env": setup.env, "timesteps": setup.timesteps, "scheduler": scheduler, "space": space,
              "variants": summarize(trials), "trials": trials}
    (out / "tune.json").write_text(json.dumps(report, indent=2))
    return report


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.search --executor ray", description=__doc__.split("\n")[0])
    p.add_argument("--env", default=DEFAULT_ENV, help=f"registered env id (default {DEFAULT_ENV})")
    p.add_argument("--algo", default="ppo", help=f"{' or '.join(ON_POLICY)}")
    p.add_argument("--config", default=str(DEFAULT_FILE), help="hyperparameter YAML whose env block is varied")
    p.add_argument("--space", default=None, help="search space YAML (default: agents.training.search.space.SPACES)")
    p.add_argument("--samples", type=int, default=4, help="variants drawn from the space (default 4)")
    p.add_argument("--seeds", type=int, default=2, help="seeds per variant (default 2)")
    p.add_argument("--timesteps", type=int, default=None, help="env steps per trial (default: the block's)")
    p.add_argument("--checkpoint-every", type=int, default=8192, help="env steps between checkpoints, "
                   "i.e. between reports to Tune (default 8192)")
    p.add_argument("--eval-episodes", type=int, default=16, help="evaluation episodes of a finished trial")
    p.add_argument("--scheduler", choices=("asha", "fifo"), default="asha",
                   help="asha: stop trailing trials at 1/4 and 1/2 of the budget; fifo: run all to the end")
    p.add_argument("--cpus-per-trial", type=int, default=1, help="CPUs of a trial (default 1)")
    p.add_argument("--search-seed", type=int, default=0, help="seed of the draws from the space")
    p.add_argument("--out", default=None, help="output folder (default runs/results/tune/<env>)")
    p.add_argument("--address", default=None, help="the Ray cluster to join (auto: RAY_ADDRESS, else the one "
                   "`ray start` started here; HOST:PORT; ray://HOST:PORT); default: a new local cluster of its own")
    args = p.parse_args(argv)
    try:
        check_env_id(args.env)
        cfg = PPOConfig.from_file(args.config, args.env, args.algo)
        space = read_space(args.space, args.algo)
        check_space(cfg, space)
        for name in ("samples", "seeds", "checkpoint_every", "eval_episodes", "cpus_per_trial"):
            if getattr(args, name) < 1:
                raise UserError(f"--{name.replace('_', '-')} {getattr(args, name)} must be >= 1")
        timesteps = cfg.n_timesteps if args.timesteps is None else args.timesteps
        if timesteps < 1:
            raise UserError(f"--timesteps {timesteps} must be >= 1")
    except (UserError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out or Path("runs", "results", "tune", args.env.split("/")[-1])).resolve()
    setup = Setup(args.env, str(Path(args.config).resolve()), str(out), timesteps, args.checkpoint_every,
                  args.eval_episodes, args.cpus_per_trial, args.algo)
    from drop_env.analysis.ray_executor import RayConnectError

    try:
        report = tune_ppo(setup, space, samples=args.samples, seeds=args.seeds, scheduler=args.scheduler,
                          search_seed=args.search_seed, address=args.address)
    except RayConnectError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{len(report['trials'])} trials -> {out / 'tune.json'}")
    for v in report["variants"]:
        score = "–" if v["eval_mean"] is None else f"{v['eval_mean']:.2f}"
        print(f"  {v['variant']}  {v['finished']}/{v['seeds']} seeds finished  eval mean {score}  {v['hyperparams']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
