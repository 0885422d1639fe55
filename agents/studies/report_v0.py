"""The v0 part of docs/BASELINES.md (history), from the cached runs of the v0 study."""
from __future__ import annotations

import json
from pathlib import Path

from agents.evaluation.scoring import summarize
from agents.studies.cache import short
from agents.studies.document import templates
from agents.studies.v0_plan import BASELINES, IDS, SWEEP, late_return, selected_variant, tuned_dirs
from agents.training.curves import plot_runs
from agents.training.ppo import read_episodes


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


def report(cache: Path, seeds: int, figures: Path) -> str:
    """The v0 part of docs/BASELINES.md from the runs in ``cache``, its figures into ``figures``."""
    T = templates()
    figures = Path(figures)
    figures.mkdir(parents=True, exist_ok=True)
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
            fig = plot_runs(curves, figures / f"baselines_{short(env_id)}.png",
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
        lines += _sweep_section(cache, env_id, T, figures)
    return "\n".join(lines) + "\n"


def _spread(trains: list[dict]) -> dict:
    """Wall time and env steps/s over a run's seeds (train.json of each)."""
    wall = [t["wall_s"] for t in trains]
    rate = [t["env_steps_per_s"] for t in trains]
    return {"wall_min": min(wall), "wall_max": max(wall), "wall_mean": sum(wall) / len(wall),
            "rate_min": min(rate), "rate_max": max(rate)}


def _sweep_section(cache: Path, env_id: str, T: dict[str, str], figures: Path) -> list[str]:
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
        lines.append(f"| {name} | {_fmt(r)} | {r['iqm']:.1f} | {late_return(eps):.1f} |")
    fig = plot_runs({name: [eps] for name, _, eps in rows}, figures / f"baselines_sweep_{short(env_id)}.png",
                    T["sweep-title"].format(env_id=env_id))
    chosen = selected_variant(cache, env_id)
    lines += ["", T["sweep-chosen"].format(variant=chosen) if chosen else T["sweep-default-chosen"]]
    return lines + ["", T["sweep-figure"].format(figure=fig.name), ""]
