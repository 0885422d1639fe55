"""docs/BASELINES.md's v1 sections, from the per-id JSONs of the v1 study alone.

The statistics are recomputed here from the per-episode returns and per-segment times
(:mod:`agents.evaluation.stats`, :mod:`agents.evaluation.time_to_target`), so a change to
them needs no rerun. The document keeps the v0 study below a marker line, as history:
writing the v1 part leaves it as it is (:mod:`agents.studies.document`).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from agents.evaluation import stats
from agents.evaluation import time_to_target as ttt

from agents.studies.document import split, templates, write_part  # noqa: F401  (split: the two parts, here too)

OPEN_LOOP = ("best-constant", "oracle-constant", "open-loop-cma")  # what a learner must beat without feedback
LABELS = {"random": "random", "best-constant": "best constant", "oracle-constant": "oracle constant (per target)",
          "open-loop-cma": "open-loop schedule (CMA-ES)", "quench-reenter": "quench and re-enter (feedback)",
          "ppo": "PPO", "recurrent-ppo": "RecurrentPPO"}
LEARNERS = ("ppo", "recurrent-ppo")


def _ci(d: dict | None, fmt: str = "{:.1f}") -> str:
    if d is None or d.get("value") is None:
        return "not reached"
    show = lambda v: "∞" if v is None else fmt.format(v)  # noqa: E731
    return f"{show(d['value'])} [{show(d['lo'])}, {show(d['hi'])}]"


def best_open_loop(policies: dict) -> str | None:
    """The open-loop baseline of the highest test mean (so the comparison favours it)."""
    names = [n for n in OPEN_LOOP if n in policies]
    return max(names, key=lambda n: np.mean(policies[n]["returns"])) if names else None


def analyse(data: dict) -> dict:
    """The statistics of one id: per policy the score intervals, the comparison with the
    best open-loop baseline and the time to target."""
    pol = data["policies"]
    ref = best_open_loop(pol)
    oracle = "oracle-constant" if "oracle-constant" in pol else "best-constant"
    oracle_t = ttt.summarize(pol[oracle]["segments"]) if oracle in pol and "segments" in pol[oracle] else None
    ref_median = oracle_t["median"]["value"] if oracle_t and oracle_t["median"] else None
    out = {"reference": ref, "oracle": oracle, "policies": {}}
    for name, p in pol.items():
        r = {"summary": stats.summary(p["returns"])}
        if ref is not None and name != ref:
            r["against_reference"] = stats.compare(p["returns"], pol[ref]["returns"])
        if "segments" in p:
            r["time_to_target"] = ttt.summarize(p["segments"],
                                                reference_median=math.inf if ref_median is None else ref_median)
        out["policies"][name] = r
    return out


def section(data: dict, T: dict, figures: Path) -> list[str]:
    from agents.training.curves import plot_bands

    env_id, plan = data["env"], data["plan"]
    short = env_id.split("/")[-1]
    a = analyse(data)
    ref = a["reference"]
    lines = [T["v1-env"].format(env_id=env_id, command=data["command"], seeds=plan["seeds"],
                                episodes=plan["episodes"], written=data["written"]), ""]
    if not a["policies"]:
        return lines + [T["v1-empty"], ""]
    lines += [T["v1-table"].format(reference=LABELS.get(ref, ref))]
    for name, r in a["policies"].items():
        s, c = r["summary"], r.get("against_reference")
        cmp = (f"{_ci(c['probability_of_improvement'], '{:.2f}')} | {_ci(c['mean_difference'], '{:.2f}')} | "
               f"{c['verdict']}"
               if c else "— | — | (the reference)")
        lines.append(f"| {_label(name, data)} | {_ci(s['iqm'])} | {_ci(s['mean'])} | {cmp} |")
    lines += ["", T["v1-ttt"].format(oracle=LABELS[a["oracle"]])]
    for name, r in a["policies"].items():
        t = r.get("time_to_target")
        if t is None:
            continue
        ratio = "—" if t["ratio_to_oracle"] is None else f"{t['ratio_to_oracle']:.2f}"
        lines.append(f"| {_label(name, data)} | {t['segments']} | {_ci(t['median'])} | {_ci(t['p90'])} | "
                     f"{_ci(t['never'], '{:.2f}')} | {ratio} |")
    lines += ["", T["v1-ttt-note"], ""]
    lines += _baseline_notes(data, T)
    trained = {k: v for k, v in data["training"].items() if v}
    if trained:
        lines += [T["v1-training"]]
        for algo, runs in trained.items():
            wall = [r["wall_s"] for r in runs]
            rate = [r["env_steps_per_s"] for r in runs]
            lines.append(f"| {LABELS.get(algo, algo)} | {len(runs)} | {runs[0]['timesteps']} | "
                         f"{min(wall):.0f}–{max(wall):.0f} (mean {np.mean(wall):.0f}) | "
                         f"{min(rate):.0f}–{max(rate):.0f} | {runs[0]['device']} |")
        lines.append("")
    if data["curves"]:
        refs = {f"{LABELS[n]} (test mean)": float(np.mean(data["policies"][n]["returns"]))
                for n in ("random", *OPEN_LOOP) if n in data["policies"]}
        fig = plot_bands({LABELS.get(k, k): v for k, v in data["curves"].items()},
                         figures / f"baselines_v1_{short}.png", T["v1-curves-title"].format(env_id=env_id), refs)
        lines += [T["v1-curves"].format(figure=fig.name), ""]
    lines += _search(data, T)
    lines += _cost(data, T)
    for name in LEARNERS:
        r = a["policies"].get(name)
        if r is None or ref is None:
            continue
        c = r["against_reference"]
        lines += [T["v1-verdict"].format(learner=LABELS[name], verdict=c["verdict"], reference=LABELS[ref],
                                         diff=_ci(c["mean_difference"], "{:.2f}"),
                                         poi=_ci(c["probability_of_improvement"], "{:.2f}")), ""]
    if not any(n in a["policies"] for n in LEARNERS):
        lines += [T["v1-no-learners"], ""]
    return lines


def _label(name: str, data: dict) -> str:
    p = data["policies"][name]
    if name == "best-constant" and p.get("forcing"):
        return f"best constant (a′={p['forcing']['a']:.2f}, f′={p['forcing']['f']:.2f})"
    return LABELS.get(name, name)


def _baseline_notes(data: dict, T: dict) -> list[str]:
    out = []
    g, c, pol = data.get("grid"), data.get("cma"), data["policies"]
    if g:
        best = pol.get("best-constant", {})
        out += [T["v1-grid"].format(na=len(g["a"]), nf=len(g["f"]), a0=g["a"][0], a1=g["a"][-1], f0=g["f"][0],
                                    f1=g["f"][-1], m=len(g["returns"][0]), seconds=g.get("seconds", float("nan")),
                                    train=best.get("training_return", float("nan"))), ""]
    if "oracle-constant" in pol and pol["oracle-constant"].get("per_goal"):
        per = ", ".join(f"{k} lobes: a′ = {v[0]:.2f}, f′ = {v[1]:.2f}" for k, v in pol["oracle-constant"]["per_goal"].items())
        out += [T["v1-oracle"].format(per_goal=per), ""]
    if "quench-reenter" in pol:
        from agents.policies.quench import QuenchController

        q, p = QuenchController({-1: (0.0, 0.0)}), pol["quench-reenter"]
        tried = ", ".join(f"{k}: {v:.1f}" for k, v in (p.get("training_returns") or {}).items()) or "—"
        out += [T["v1-quench"].format(constant="the oracle's" if "oracle-constant" in pol else "the best",
                                      patience=p.get("patience", q.patience), quench=q.quench, threshold=q.threshold,
                                      gain=q.min_gain, tried=tried), ""]
    if c:
        out += [T["v1-cma"].format(segments=data["plan"]["segments"], steps=c["segment_steps"],
                                   popsize=data["plan"]["cma_popsize"], episodes=data["plan"]["cma_episodes"],
                                   generations=len(c["history"]), start=LABELS.get(c["start"], c["start"]),
                                   start_return=c["start_return"], best_return=c["best_return"],
                                   simulated=c["episodes_simulated"], seconds=c.get("seconds", float("nan"))), ""]
    return out


def _cost(data: dict, T: dict) -> list[str]:
    """What the id's part of the study cost, from the times its JSON holds."""
    pol, g, c = data["policies"], data.get("grid") or {}, data.get("cma") or {}
    evals = sum(p.get("seconds", 0.0) for p in pol.values())
    base = g.get("seconds", 0.0) + c.get("seconds", 0.0) + sum(p.get("seconds", 0.0) for n, p in pol.items()
                                                             if n not in LEARNERS)
    runs = [r for rs in data["training"].values() for r in rs]
    m = data.get("machine") or {}
    # the load average (1 min) before and after each baseline piece, else over the whole run
    loads = [v for x in [g, c, *pol.values()] for v in (x.get("load") or [])]
    loads = loads or [v for v in (m.get("load_at_start"), m.get("load_at_end")) if v is not None]
    span = f"load average {min(loads):.1f}–{max(loads):.1f}" if loads else "load not recorded"
    where = f"{m.get('cpus', '?')} CPU cores shared with other jobs, {span}"
    return [T["v1-cost"].format(base=base / 60, evals=evals / 60, train=sum(r["wall_s"] for r in runs) / 60,
                                runs=len(runs), machine=where), ""]


def _search(data: dict, T: dict) -> list[str]:
    out = []
    for algo, s in (data.get("search") or {}).items():
        w = s.get("winner") or {}
        params = ", ".join(f"{k} = {v:.3g}" if isinstance(v, float) else f"{k} = {v}"
                           for k, v in (w.get("params") or {}).items()) or "—"
        scores = s.get("scores") or []
        out += [T["v1-search"].format(learner=LABELS.get(algo, algo), file=s["file"], trials=s["trials"],
                                      timesteps=s["timesteps"], wall=s["wall_s"] / 60,
                                      lo=min(scores, default=float("nan")), hi=max(scores, default=float("nan")),
                                      score=w.get("score", float("nan")), params=params), ""]
    return out


def estimate_text(plan, est: dict) -> str:
    """The plan's wall time, from :func:`agents.studies.v1_data.estimate`: the baseline work of
    all ids and the training runs shared over ``jobs`` processes."""
    rows = []
    total_base, total_train = 0.0, 0.0
    for env_id, e in est.items():
        base = e["grid_s"] + e["cma_s"] + e["eval_s"]
        total_base += base
        total_train += e["train_s"]
        rates = ", ".join(f"{k} members {v:.0f}" for k, v in e["member_steps_per_s"].items())
        train = ", ".join(f"{k} {v:.0f}" for k, v in e["train_steps_per_s"].items())
        rows.append(f"{env_id}: {e['steps_per_episode']} steps an episode; env steps/s at {rates}; "
                    f"training steps/s {train}; baselines {base / 60:.1f} min, training {e['train_s'] / 60:.1f} min "
                    f"(one process)")
    wall = (total_base + total_train) / max(1, plan.jobs)
    rows.append(f"total {((total_base + total_train) / 60):.1f} process-minutes: about {wall / 60:.0f} min wall "
                f"with --jobs {plan.jobs} (when the machine has {plan.jobs} free cores)")
    return "\n".join(rows)


def render(data_dir: Path, ids, figures: Path) -> str:
    T = templates()
    lines = [T["v1-header"], ""]
    est = Path(data_dir) / "estimate.json"
    if est.exists():
        e = json.loads(est.read_text())
        m = e["machine"]
        lines += [T["v1-estimate"].format(command=e["command"], written=e["written"], cpus=m["cpus"],
                                          load0=m["load_at_start"], load1=m["load_at_end"],
                                          text="\n".join(f"- {row}" for row in e["text"].splitlines())), ""]
    for env_id in ids:
        p = Path(data_dir) / f"{env_id.split('/')[-1]}.json"
        if p.exists():
            lines += section(json.loads(p.read_text()), T, figures)
    return "\n".join(lines).rstrip() + "\n"


def write(data_dir: Path, ids, doc: Path, figures: Path) -> Path:
    """The v1 part of ``doc`` from the per-id JSONs in ``data_dir``, its figures into ``figures``."""
    return write_part(doc, "v1", render(data_dir, ids, figures))
