"""The runs behind docs/BASELINES.md, cached, and the document and its figures.

    python -m agents.results                  # run what is missing, then write the report
    python -m agents.results --report-only    # rewrite docs/BASELINES.md from the cache
    python -m agents.results --set v1         # the v1 study (agents/results_v1.py)

This is the v0 study (``--set v0``, the default), kept as it was; its part of
docs/BASELINES.md follows the v1 part, which rewriting it leaves as it is.

For each env id at its default target: the best constant forcing by grid search (on
training seeds), then random, best constant, sweep-hold and PPO (``--seeds`` runs of
train.py, one per seed) scored by agents.evaluate on the same evaluation episodes; then a
small tuning sweep of PPO on each id (one seed per variant). Every result is a JSON
(or a train.py run folder) under ``--cache``; a rerun skips what exists and resumes an
interrupted training, so the whole job can be stopped and restarted.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import yaml

from agents.training.hyperparams import DEFAULT_FILE

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "BASELINES.md"
FIGURES = ROOT / "docs" / "figures"
NOTES = Path(__file__).with_name("results_notes.md")  # the hand-written discussion, appended
TEMPLATES = Path(__file__).with_name("results_report.md")  # the report's prose, filled from the runs
IDS = ("drop_env/DropLocking-v0", "drop_env/DropPolygon-v0")
BASELINES = ("random", "best-constant", "sweep-hold", "sweep-hold-down")
# The tuning sweep: each variant changes one thing of the default block (seed 0 of the
# main runs is the "default" variant).
SWEEP = {
    # the reward of a forcing comes only after the response settles (tens of steps): a
    # longer horizon, and exploration that holds an action for longer, may matter
    "gamma 0.99": {"gamma": 0.99},
    "gSDE exploration": {"use_sde": True, "sde_sample_freq": -1},
    "log_std_init -1": {"policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0}},
}


# PPO's budget per run: the n_timesteps of agents/hyperparams.yml, so that every run of
# the comparison is what `python train.py` gives a user.
RESULTS_TIMESTEPS = 40960


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def short(env_id: str) -> str:
    return env_id.split("/")[-1]


def cached(path: Path, compute):
    if path.exists():
        return json.loads(path.read_text())
    t0 = time.perf_counter()
    value = compute()
    value["seconds"] = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(value, indent=2))
    return value


def train_run(run_dir: Path, env_id: str, seed: int, timesteps: int | None, episodes: int,
              config: Path = DEFAULT_FILE) -> dict:
    """A train.py run in a subprocess (its own process: wall time as a user sees it)."""
    if (run_dir / "train.json").exists():
        return json.loads((run_dir / "train.json").read_text())
    cmd = [sys.executable, "-m", "agents.training.train", "--no-progress"]
    if (run_dir / "config.yaml").exists():
        cmd += ["--resume", str(run_dir)]
    else:
        cmd += ["--env", env_id, "--seed", str(seed), "--out", str(run_dir), "--config", str(config),
                "--eval-episodes", str(episodes)]
        if timesteps:
            cmd += ["--timesteps", str(timesteps)]
    log("  " + " ".join(cmd[1:]))
    subprocess.run(cmd, check=True, cwd=ROOT)
    return json.loads((run_dir / "train.json").read_text())


def run_all(cache: Path, seeds: int, episodes: int, timesteps: int | None, sweep: bool) -> None:
    from agents import policies as baselines
    from agents.evaluation.scoring import evaluate
    from agents.training.trained_policy import load_policy

    for env_id in IDS:
        d = cache / short(env_id)
        log(f"{env_id}: grid search")
        grid = cached(d / "grid.json", lambda: _grid(env_id))
        for name in BASELINES:
            log(f"{env_id}: {name}")
            if name == "random":
                pol = baselines.RandomPolicy()
            elif name == "sweep-hold":
                pol = baselines.SweepHoldController()
            elif name == "sweep-hold-down":
                pol = baselines.SweepHoldController.strong_first()
            else:
                pol = baselines.ConstantPolicy(tuple(grid["best_action"]), name="best-constant")
            cached(d / f"eval-{name}.json", lambda: evaluate(env_id, [pol] * seeds, episodes))
        log(f"{env_id}: task score under the best constant forcing, step by step")
        cached(d / "onset.json", lambda: _onset(env_id, grid["best_action"]))
    # PPO's initial hyperparameters are the file's default block for every id (its
    # per-id blocks hold the sweep's winners, which the tuned runs below reproduce)
    base = yaml.safe_load(DEFAULT_FILE.read_text())
    initial = cache / "initial.yml"
    initial.parent.mkdir(parents=True, exist_ok=True)
    initial.write_text(yaml.safe_dump({env_id: base["default"] for env_id in IDS}, sort_keys=False))
    for env_id in IDS:
        d = cache / short(env_id)
        for s in range(seeds):
            log(f"{env_id}: PPO seed {s}")
            train_run(d / f"ppo-s{s}", env_id, s, timesteps, episodes, initial)
        log(f"{env_id}: PPO evaluation")
        cached(d / "eval-ppo.json",
               lambda: evaluate(env_id, [load_policy(d / f"ppo-s{s}") for s in range(seeds)], episodes))
    if not sweep:
        return
    for env_id in IDS:
        block = base["default"]
        for name, change in SWEEP.items():
            tag = name.replace(" ", "-")
            d = cache / "sweep" / short(env_id)
            d.mkdir(parents=True, exist_ok=True)
            cfg_path = d / f"{tag}.yml"
            cfg_path.write_text(yaml.safe_dump({env_id: {**block, **change}}, sort_keys=False))
            log(f"sweep {env_id}: {name}")
            run_dir = d / tag
            train_run(run_dir, env_id, 0, timesteps, episodes, cfg_path)
            cached(d / f"eval-{tag}.json", lambda: evaluate(env_id, [load_policy(run_dir)], episodes))


def selected_variant(cache: Path, env_id: str) -> str | None:
    """The sweep variant with the highest training return over the last 20 % of steps
    (chosen on training, not on the evaluation episodes); None when the default is best."""
    from agents.training.ppo import read_episodes

    d, sd = cache / short(env_id), cache / "sweep" / short(env_id)
    if not (d / "ppo-s0" / "episodes.csv").exists():
        return None
    scores = {None: _late(read_episodes(d / "ppo-s0" / "episodes.csv"))}
    for name in SWEEP:
        path = sd / name.replace(" ", "-") / "episodes.csv"
        if path.exists():
            scores[name] = _late(read_episodes(path))
    return max(scores, key=lambda k: scores[k])


def tuned_dirs(cache: Path, env_id: str, variant: str, seeds: int) -> list[Path]:
    """Seed 0 of the tuned PPO is the sweep's run of the variant; seeds 1.. are new runs."""
    tag = variant.replace(" ", "-")
    return [cache / "sweep" / short(env_id) / tag] + [cache / short(env_id) / f"ppo-tuned-s{s}" for s in range(1, seeds)]


def tuned_runs(cache: Path, seeds: int, timesteps: int, episodes: int) -> None:
    """The selected variant of each id over all seeds, scored like the default."""
    from agents.evaluation.scoring import evaluate
    from agents.training.trained_policy import load_policy

    for env_id in IDS:
        variant = selected_variant(cache, env_id)
        d = cache / short(env_id)
        (d / "tuned.json").write_text(json.dumps({"variant": variant}))
        if variant is None:
            log(f"{env_id}: the default hyperparameters train best; no tuned runs")
            continue
        dirs = tuned_dirs(cache, env_id, variant, seeds)
        cfg = cache / "sweep" / short(env_id) / f"{variant.replace(' ', '-')}.yml"
        for s, run_dir in enumerate(dirs[1:], start=1):
            log(f"{env_id}: tuned PPO ({variant}) seed {s}")
            train_run(run_dir, env_id, s, timesteps, episodes, cfg)
        cached(d / "eval-ppo-tuned.json", lambda: evaluate(env_id, [load_policy(x) for x in dirs], episodes))


def _grid(env_id: str) -> dict:
    from agents.policies.grid import grid_search

    g = grid_search(env_id, progress=True)
    return {"a": g.a.tolist(), "f": g.f.tolist(), "returns": g.returns.tolist(), "best_a": g.best_a,
            "best_f": g.best_f, "best_return": g.best_return, "best_action": list(g.policy.action)}


def _onset(env_id: str, action) -> dict:
    """The task score of every step of one episode (evaluation seed) under a constant
    action: how long the response takes to earn anything after the forcing switches on."""
    import numpy as np

    from agents.evaluation.env_factory import make_eval_env
    from agents.evaluation.scoring import EVAL_SEED

    env = make_eval_env(env_id, 1, {})
    env.reset(seed=EVAL_SEED)
    u = np.asarray([action], np.float32)
    scores, done = [], False
    while not done:
        _, _, terminated, truncated, info = env.step(u)
        scores.append(float(info["reward_task"][0]))
        done = bool(terminated[0] or truncated[0])
    env.close()
    s = np.asarray(scores)
    first = lambda level: int(np.argmax(s > level)) + 1 if (s > level).any() else None  # noqa: E731
    return {"scores": scores, "first_above_0.01": first(0.01), "first_above_0.5": first(0.5)}


# -- the report -------------------------------------------------------------------------
def _fmt(r: dict) -> str:
    return f"{r['mean']:.1f} ± {r['std']:.1f}"


def _env_defaults(env_id: str) -> str:
    """The task's target keyword and its default, e.g. ``target_ratio=2``."""
    from dataclasses import fields

    target = fields(_task_class(env_id))[0]
    return f"{target.name}={target.default}"


def _task_class(env_id: str):
    import gymnasium as gym

    import drop_env  # noqa: F401  (registers the ids)

    module, name = gym.spec(env_id).entry_point.split(":")
    return getattr(__import__(module, fromlist=[name]), name).task_class


def _templates() -> dict[str, str]:
    """The report's prose blocks (results_report.md beside this module), by name."""
    return dict(re.findall(r"<!-- ([\w-]+) -->\n(.*?)\n<!-- end -->", TEMPLATES.read_text(), re.S))


def report(cache: Path, seeds: int) -> str:
    from agents.training.curves import plot_runs
    from agents.training.ppo import read_episodes

    T = _templates()
    FIGURES.mkdir(parents=True, exist_ok=True)
    lines = [T["header"], ""]
    for env_id in IDS:
        d = cache / short(env_id)
        if not (d / "grid.json").exists():
            continue
        grid = json.loads((d / "grid.json").read_text())
        rows = {}
        for name in BASELINES + ("ppo", "ppo-tuned"):
            p = d / f"eval-{name}.json"
            if p.exists():
                rows[name] = json.loads(p.read_text())
        tuned = json.loads((d / "tuned.json").read_text())["variant"] if (d / "tuned.json").exists() else None
        trains = [json.loads((d / f"ppo-s{s}" / "train.json").read_text()) for s in range(seeds)
                  if (d / f"ppo-s{s}" / "train.json").exists()]
        lines += [T["env"].format(env_id=env_id, target=_env_defaults(env_id)), ""]
        any_row = next(iter(rows.values()), None)
        if any_row:
            lines += [T["episodes"].format(seeds=any_row["seeds"], episodes=any_row["episodes"]), ""]
        lines += [T["table"]]
        for name, r in rows.items():
            label = {"best-constant": T["label-best-constant"].format(a=grid["best_a"], f=grid["best_f"]),
                     "ppo": T["label-ppo"].format(n=len(trains)),
                     "ppo-tuned": T["label-ppo-tuned"].format(variant=tuned, n=r["seeds"])}.get(name, name)
            lines.append(f"| {label} | {_fmt(r)} | {r['iqm']:.1f} | {r['median']:.1f} | "
                         f"{', '.join(f'{m:.1f}' for m in r['seed_means'])} | {r['task_per_step']:.3f} | "
                         f"{r['blow_ups']} | {r['seconds']:.0f} s |")
        onset = json.loads((d / "onset.json").read_text()) if (d / "onset.json").exists() else None
        if onset:
            lines += ["", T["onset"].format(first_low=onset["first_above_0.01"], first_high=onset["first_above_0.5"],
                                            earns="nothing" if (onset["first_above_0.01"] or 0) > 10 else "little")]
        lines += ["", T["grid"].format(na=len(grid["a"]), nf=len(grid["f"]), a0=grid["a"][0], a1=grid["a"][-1],
                                       f0=grid["f"][0], f1=grid["f"][-1], seconds=grid["seconds"],
                                       best=grid["best_return"]), ""]
        if trains:
            lines += [T["training"].format(timesteps=trains[0]["timesteps"], device=trains[0]["device"],
                                           **_spread(trains)), ""]
            curves = {"PPO, initial": [read_episodes(d / f"ppo-s{s}" / "episodes.csv") for s in range(len(trains))]}
            if tuned and "ppo-tuned" in rows:
                dirs = tuned_dirs(cache, env_id, tuned, rows["ppo-tuned"]["seeds"])
                curves[f"PPO, {tuned}"] = [read_episodes(x / "episodes.csv") for x in dirs]
                tt = [json.loads((x / "train.json").read_text()) for x in dirs]
                lines += [T["tuned-training"].format(variant=tuned, **_spread(tt)), ""]
            refs = {f"{n} (eval mean)": rows[n]["mean"] for n in BASELINES if n in rows}
            fig = plot_runs(curves, FIGURES / f"baselines_{short(env_id)}.png",
                            T["curves-title"].format(env_id=env_id), references=refs)
            lines += [T["curves"].format(figure=fig.name, n=len(trains)), ""]
        for key in ("ppo", "ppo-tuned"):
            if key in rows and "best-constant" in rows:
                ppo, best = rows[key], rows["best-constant"]
                beats = ppo["iqm"] > best["iqm"] and ppo["mean"] > best["mean"]
                lines += [T["verdict"].format(label=T[f"label-verdict-{key}"].format(variant=tuned),
                                              verdict="beats" if beats else "does NOT beat", iqm=ppo["iqm"],
                                              best_iqm=best["iqm"], mean=ppo["mean"], best_mean=best["mean"]), ""]
    for env_id in IDS:
        lines += _sweep_section(cache, env_id, T)
    return "\n".join(lines) + "\n"


def _spread(trains: list[dict]) -> dict:
    """Wall time and env steps/s over a run's seeds (train.json of each)."""
    wall = [t["wall_s"] for t in trains]
    rate = [t["env_steps_per_s"] for t in trains]
    return {"wall_min": min(wall), "wall_max": max(wall), "wall_mean": sum(wall) / len(wall),
            "rate_min": min(rate), "rate_max": max(rate)}


def _sweep_section(cache: Path, env_id: str, T: dict[str, str]) -> list[str]:
    from agents.training.curves import plot_runs
    from agents.evaluation.scoring import summarize
    from agents.training.ppo import read_episodes

    d, sd = cache / short(env_id), cache / "sweep" / short(env_id)
    rows = []
    if (d / "ppo-s0" / "episodes.csv").exists() and (d / "eval-ppo.json").exists():
        seed0 = summarize([json.loads((d / "eval-ppo.json").read_text())["returns"][0]])
        rows.append((T["sweep-default"], seed0, read_episodes(d / "ppo-s0" / "episodes.csv")))
    for name in SWEEP:
        tag = name.replace(" ", "-")
        if (sd / f"eval-{tag}.json").exists():
            rows.append((name, json.loads((sd / f"eval-{tag}.json").read_text()), read_episodes(sd / tag / "episodes.csv")))
    if len(rows) < 2:
        return []
    lines = [T["sweep"].format(env_id=env_id)]
    for name, r, eps in rows:
        lines.append(f"| {name} | {_fmt(r)} | {r['iqm']:.1f} | {_late(eps):.1f} |")
    fig = plot_runs({name: [eps] for name, _, eps in rows}, FIGURES / f"baselines_sweep_{short(env_id)}.png",
                    T["sweep-title"].format(env_id=env_id))
    chosen = selected_variant(cache, env_id)
    lines += ["", T["sweep-chosen"].format(variant=chosen) if chosen else T["sweep-default-chosen"]]
    return lines + ["", T["sweep-figure"].format(figure=fig.name), ""]


def _late(episodes: list[dict]) -> float:
    if not episodes:
        return float("nan")
    t_max = max(e["timesteps"] for e in episodes)
    late = [e["return"] for e in episodes if e["timesteps"] >= 0.8 * t_max]
    return sum(late) / len(late)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.results", description=__doc__.split("\n")[0])
    p.add_argument("--set", choices=("v0", "v1"), default="v0", help="which study: v0 (history) or v1")
    p.add_argument("--cache", default=None, help="folder of the cached runs (default runs/results/, v1: runs/results/v1/)")
    p.add_argument("--seeds", type=int, default=None, help="training seeds and evaluation seeds (default 3, v1: 5)")
    p.add_argument("--episodes", type=int, default=8, help="evaluation episodes per seed")
    p.add_argument("--timesteps", type=int, default=RESULTS_TIMESTEPS, help="PPO budget per run")
    p.add_argument("--no-sweep", action="store_true", help="skip the tuning sweep (v0)")
    p.add_argument("--report-only", action="store_true", help="only rewrite docs/BASELINES.md from the cache")
    p.add_argument("--notes", default=str(NOTES), help="a markdown file appended to the report (the discussion, v0)")
    from agents.studies import v1 as results_v1

    results_v1.add_arguments(p)
    args = p.parse_args(argv)
    if args.set == "v1":
        args.cache = args.cache or str(ROOT / "runs" / "results" / "v1")
        args.seeds = 5 if args.seeds is None else args.seeds
        return results_v1.main(args)
    from agents.studies.report_v1 import V0_MARKER, split

    cache = Path(args.cache or ROOT / "runs" / "results")
    seeds = 3 if args.seeds is None else args.seeds
    if not args.report_only:
        run_all(cache, seeds, args.episodes, args.timesteps, not args.no_sweep)
        if not args.no_sweep:
            tuned_runs(cache, seeds, args.timesteps, args.episodes)
    text = report(cache, seeds)
    if args.notes and Path(args.notes).exists():
        text += "\n" + Path(args.notes).read_text()
    v1 = split(DOC.read_text())[0] if DOC.exists() else ""
    DOC.write_text(v1 + "\n" + V0_MARKER + "\n\n" + text if v1 else text)
    log(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
