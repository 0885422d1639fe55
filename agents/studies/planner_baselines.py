"""The sampling planner beside the open-loop baselines, on every id's held-out test episodes.

    python -m agents.studies.planner_baselines --out docs/data/planner [--episodes 8] [--ids ID ...]
                                               [--batch 32] [--horizon 20] [--every 5]

For each id with a score table (docs/data/scores/, :mod:`agents.studies.scores`), on the
first ⌈E / G⌉ test episodes of each of the table's G seed groups (``--episodes`` E; v1
tables have 5 groups, v2 tables one):

- the planner (:class:`agents.policies.planner.CEMPlanner`, by default at its
  ``HEADLINE`` setting: B 32, H 20, k 5, 3 CEM rounds), scored by
  :func:`agents.evaluation.score_tables.score` against every row of the table on the
  same episodes (paired differences), with its time to target and what its decisions
  cost; on the ids of ``--warm`` also the planner whose first mean is the table's best
  constant;
- where the table records no times to target (v2), its constant rows run again on those
  episodes for theirs (their returns are the table's);
- where the table has no open-loop schedule (v2), a CMA-ES schedule searched here on
  training episodes with the v1 study's budget (:data:`CMA`), started from the per-target
  oracle (goal id) or the best constant, scored on the same episodes.

Every run is a JSON under ``--out``/cache (:func:`agents.studies.cache.cached`, keyed by
what it depends on): a killed run resumes, a rerun recomputes nothing. Writes
``--out``/planner_baselines.json and planner_baselines.md; the last line printed is JSON.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from agents.evaluation.env_factory import UserError
from agents.policies.planner import HEADLINE
from agents.studies.cache import cached, log, machine, short

SETTING = tuple(HEADLINE[k] for k in ("batch", "horizon", "every"))  # B, H, k
# the v1 study's CMA-ES budget (agents.studies.v1_plan.Plan): segments, popsize, episodes, generations, sigma
CMA = {"segments": 8, "popsize": 12, "episodes": 2, "generations": 15, "sigma0": 0.05}
VERSION = 1  # part of every cache key: raise it when a run's computation changes
WARM = "planner-from-best-constant"  # the planner whose first mean is the best constant
PLANNERS = ("planner", WARM)
SCORES = Path("docs", "data", "scores")


def scored_seeds(table: dict, episodes: int) -> tuple[int, list[list[int]]]:
    """Episodes per seed group, and the member seeds of each group, for ``episodes`` in all."""
    from agents.evaluation.score_tables import episode_seeds

    per_group = math.ceil(episodes / table["seeds"]["groups"])
    return per_group, episode_seeds(table, per_group)


def constant_rows(table: dict) -> dict:
    """The table's constant policies, rebuilt from the forcings it records (v2 tables)."""
    from agents.policies.basic import forcing_to_action
    from agents.policies.schedule import SchedulePolicy

    env_id, kw = table["id"], table["env_kwargs"]
    act = lambda af: tuple(float(x) for x in forcing_to_action(env_id, af[0], af[1], kw))  # noqa: E731
    out = {}
    for name, entry in table["policies"].items():
        if entry.get("times_to_target") is not None:
            continue
        if "constant" in entry:
            out[name] = SchedulePolicy.constant(act(entry["constant"]), name, tuple(entry["constant"]))
        elif isinstance(entry.get("constants"), dict) and all(k.isdigit() for k in entry["constants"]):
            out[name] = SchedulePolicy.per_goal({int(g): act(af) for g, af in entry["constants"].items()}, name)
    return out


def _scored(policy, table, per_group, extra: dict | None = None) -> dict:
    from agents.evaluation.score_tables import score

    t0, cpu0 = time.perf_counter(), time.process_time()
    out = score(policy, table, per_group, time_to_target=True)
    out.update(wall_seconds=time.perf_counter() - t0, cpu_seconds=time.process_time() - cpu0, **(extra or {}))
    if hasattr(policy, "decision_seconds"):
        d = np.asarray(policy.decision_seconds)
        # a decision plans every member of its group at once: its time and steps are shared among them
        member_decisions = len(d) * per_group
        out.update(decisions=member_decisions, decision_seconds=float(d.sum() / member_decisions),
                   member_steps=int(policy.member_steps),
                   member_steps_per_decision=float(policy.member_steps / member_decisions))
    return out


def best_constant_action(table: dict) -> tuple[float, float]:
    """The table's best constant forcing as an action in [-1, 1]²."""
    from agents.policies.basic import forcing_to_action

    entry = table["policies"]["best-constant"]
    a, f = (entry["forcing"]["a"], entry["forcing"]["f"]) if "forcing" in entry else entry["constant"]
    return tuple(float(x) for x in forcing_to_action(table["id"], a, f, table["env_kwargs"]))


def run_planner(table: dict, per_group: int, setting, warm: bool = False) -> dict:
    """The planner; ``warm``: its first mean is the table's best constant, not the box's centre."""
    from agents.policies.planner import CEMPlanner

    b, h, k = setting
    initial = best_constant_action(table) if warm else (0.0, 0.0)
    planner = CEMPlanner(batch=b, horizon=h, every=k, iterations=HEADLINE["iterations"],
                         name=WARM if warm else "planner", initial=initial)
    return _scored(planner, table, per_group, {"initial": list(initial)})


def run_cma(table: dict, per_group: int) -> dict:
    """CMA-ES from the table's per-target oracle (else its best constant), on training
    episodes (seeds 0, 1, ...), scored on the test episodes."""
    from agents.policies.openloop import optimise

    rows = constant_rows(table)
    start = rows.get("per-target-oracle") or rows["best-constant"]
    r = optimise(table["id"], start, env_kwargs=table["env_kwargs"], **CMA)
    extra = {"start": start.name, "training_return": r.best_return, "start_training_return": r.start_return,
             "episodes_simulated": r.evaluations, "table": r.policy.table[0].tolist(), "goals": list(r.policy.goals),
             "segment_steps": r.policy.segment_steps}
    return _scored(r.policy, table, per_group, extra)


def planner_file(setting=SETTING, warm: bool = False) -> str:
    """The cache file of the planner's run on an id, under ``--out``/cache/<id>/."""
    return ("planner-warm" if warm else "planner") + "-B{}-H{}-k{}.json".format(*setting)


def runs_of(env_id: str, episodes: int, setting, cache: Path, scores: Path, warm: bool = False) -> dict:
    """Every run of one id (cached): the planner (and with ``warm`` the planner started
    from the best constant), the constant rows without times, CMA-ES."""
    from agents.evaluation.score_tables import read_table

    table = read_table(env_id, scores)
    per_group, seeds = scored_seeds(table, episodes)
    key = {"version": VERSION, "id": env_id, "seeds": seeds, "table_version": table["version"]}
    d = cache / short(env_id)
    out = {"table": table, "planner": cached(d / planner_file(setting), lambda: run_planner(table, per_group, setting),
                                             {**key, "setting": list(setting)})}
    if warm:
        out[WARM] = cached(d / planner_file(setting, warm=True), lambda: run_planner(table, per_group, setting, warm=True),
                           {**key, "setting": list(setting)})
    for name, pol in constant_rows(table).items():
        out[name] = cached(d / f"{name}.json", lambda pol=pol: _scored(pol, table, per_group), key)
    if "open-loop-cma" not in table["policies"]:
        out["open-loop-cma"] = cached(d / "open-loop-cma.json", lambda: run_cma(table, per_group), {**key, **CMA})
    return out


# -- the comparison ---------------------------------------------------------------------
def _table_segments(entry: dict, seeds: list[list[int]]) -> list[list[dict]] | None:
    """A table row's times to target on ``seeds``, as segments per group (the first of an
    episode starts at reset, the rest at a target switch)."""
    times = entry.get("times_to_target")
    if times is None:
        return None
    out = []
    for g, row in enumerate(seeds):
        by_seed = dict(zip(entry["seeds"][g], times[g]))
        out.append([{"episode": e, "step": j, "time": t} for e, s in enumerate(row) for j, t in enumerate(by_seed[s])])
    return out


def _table_returns(entry: dict, seeds: list[list[int]]) -> np.ndarray:
    return np.array([[dict(zip(entry["seeds"][g], entry["returns"][g]))[s] for s in row]
                     for g, row in enumerate(seeds)], float)


def rows_of(runs: dict) -> list[dict]:
    """Per policy on the planner's episodes: return, the planner's paired difference to it,
    time to target and switched segments reached."""
    from agents.evaluation.stats import interval, mean_difference
    from agents.evaluation.time_to_target import reached_share, summarize

    table, planner = runs["table"], runs["planner"]
    seeds = planner["seeds"]
    mine = np.array(planner["returns"], float)
    policies = {"planner": (mine, planner["segments"])}
    rerun_gap = {}
    for name, entry in table["policies"].items():
        if name in PLANNERS:  # the rows the score tables take from this study's own runs
            continue
        rerun = runs.get(name)
        returns = _table_returns(entry, seeds)
        policies[name] = (returns, rerun["segments"] if rerun is not None else _table_segments(entry, seeds))
        if rerun is not None:  # the table's returns, as it rounds them, are the rerun's
            rerun_gap[name] = float(np.abs(np.array(rerun["returns"], float) - returns).max())
    for name in ("open-loop-cma", WARM):
        if name in runs:
            policies[name] = (np.array(runs[name]["returns"], float), runs[name]["segments"])
    out = []
    for name, (returns, segs) in policies.items():
        row = {"policy": name, "episodes": int(returns.size), "mean": interval(returns, "mean")}
        if name in rerun_gap:
            row["rerun_minus_table"] = rerun_gap[name]
        if name != "planner":
            row["planner_minus"] = mean_difference(mine, returns, paired=True)
        if segs is not None:
            ttt = summarize(segs, reps=2000)
            sw = summarize([[s for s in g if s["step"] > 0] for g in segs], reps=2000)
            row.update(median_time_to_target=ttt["median"], segments=ttt["segments"],
                       switched_segments=sw["segments"], switched_reached=reached_share(sw["never"]))
        out.append(row)
    return out


def _fmt(v, digits=1) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def _iv(d: dict | None, digits=1) -> str:
    if d is None:
        return "—"
    return f"{_fmt(d['value'], digits)} [{_fmt(d['lo'], digits)}, {_fmt(d['hi'], digits)}]"


def markdown(result: dict) -> str:
    lines = ["| id | policy | return [95 %] | planner − it [95 %] | median time to target [95 %] | "
             "switched segments reached [95 %] (segments) |", "|---|---|---|---|---|---|"]
    for env_id, r in result["ids"].items():
        for row in r["rows"]:
            sw = row.get("switched_reached")
            reached = ("—" if sw is None else _iv(sw, 2)) + (f" ({row['switched_segments']})"
                                                             if row.get("switched_segments") else "")
            if "median_time_to_target" not in row:
                reached, ttt = "—", "not recorded"
            else:
                ttt = _iv(row["median_time_to_target"], 0)
            lines.append(f"| {short(env_id)} | {row['policy']} | {_iv(row['mean'])} | "
                         f"{_iv(row.get('planner_minus'))} | {ttt} | {reached} |")
    cost = ["", "| id | episodes | decisions | member-steps / decision | s / decision | wall s / episode "
                "| CPU s / episode |", "|---|---|---|---|---|---|---|"]
    for env_id, r in result["ids"].items():
        c = r["cost"]
        cost.append(f"| {short(env_id)} | {c['episodes']} | {c['decisions']} | {c['member_steps_per_decision']:.0f} | "
                    f"{c['decision_seconds']:.3f} | {c['wall_seconds_per_episode']:.1f} | "
                    f"{c['cpu_seconds_per_episode']:.1f} |")
    return "\n".join(lines + cost) + "\n"


def summary(runs_by_id: dict, setting, episodes: int) -> dict:
    out = {"setting": {"batch": setting[0], "horizon": setting[1], "every": setting[2],
                       "iterations": HEADLINE["iterations"]},
           "episodes": episodes, "ids": {},
           # the machine, not its load now: each id's cost carries the load its runs saw
           "machine": {k: v for k, v in machine().items() if k in ("cpus", "processor")}}
    for env_id, runs in runs_by_id.items():
        p = runs["planner"]
        n = p["episodes"]
        out["ids"][env_id] = {
            "rows": rows_of(runs),
            "cost": {"episodes": n, "decisions": p["decisions"], "decision_seconds": p["decision_seconds"],
                     "member_steps_per_decision": p["member_steps_per_decision"],
                     "wall_seconds_per_episode": p["wall_seconds"] / n, "cpu_seconds_per_episode": p["cpu_seconds"] / n,
                     "load": p["load"]}}
    return out


def main(argv=None) -> int:
    from agents.evaluation.score_tables import tabled_ids

    p = argparse.ArgumentParser(prog="python -m agents.studies.planner_baselines", description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=Path("runs", "planner_baselines"), help="folder of the tables and cache")
    p.add_argument("--ids", nargs="+", default=None, help="env ids (default: every id with a score table)")
    p.add_argument("--episodes", type=int, default=8, help="test episodes per id (spread over the seed groups)")
    p.add_argument("--batch", type=int, default=SETTING[0])
    p.add_argument("--horizon", type=int, default=SETTING[1])
    p.add_argument("--every", type=int, default=SETTING[2])
    p.add_argument("--warm", nargs="+", default=[], metavar="ID",
                   help=f"ids on which the planner also starts from the best constant ({WARM})")
    p.add_argument("--scores", type=Path, default=SCORES, help=f"folder of the score tables (default {SCORES})")
    args = p.parse_args(argv)
    for name in ("episodes", "batch", "horizon", "every"):
        if getattr(args, name) < 1:
            print(f"planner_baselines: --{name} {getattr(args, name)} must be an integer >= 1", file=sys.stderr)
            return 2
    setting = (args.batch, args.horizon, args.every)
    try:
        ids = args.ids or tabled_ids(args.scores)
        runs = {}
        for env_id in ids:
            log(f"{env_id}: the planner B = {setting[0]}, H = {setting[1]}, k = {setting[2]} on "
                f"{args.episodes} test episodes")
            runs[env_id] = runs_of(env_id, args.episodes, setting, args.out / "cache", args.scores,
                                   env_id in args.warm)
    except UserError as e:
        print(f"planner_baselines: {e}", file=sys.stderr)
        return 2
    result = summary(runs, setting, args.episodes)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "planner_baselines.json").write_text(json.dumps(result, indent=1))
    (args.out / "planner_baselines.md").write_text(markdown(result))
    print(markdown(result))
    print(json.dumps({i: {row["policy"]: row["mean"]["value"] for row in r["rows"]} for i, r in result["ids"].items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
