"""The transition map as files in the folder it is given: its data
(``data/transitions/transitions.json``), its figure (``figures/transitions.png``: per
controller the success rate and the median time to target of every pair) and
``TRANSITIONS.md`` (which transitions exist, which take a schedule or feedback)."""
from __future__ import annotations

import json
import platform
from pathlib import Path

import numpy as np

from drop_env.atomic import write_text
from drop_env.envs import v1, v2

from agents.studies.transitions import FROMS, RELAXED, TOS, pair_name
from agents.studies.transition_controllers import PLANNER

OPEN_LOOP_CONSTANTS = ("best-constant", "searched-constant")
SCHEDULES = ("cmaes",)
FEEDBACK = ("quench", "planner")


def _label(frm: int) -> str:
    return "round" if frm == RELAXED else str(frm)


def _grid(result: dict) -> tuple[list[int], list[int]]:
    """The rows (from) and columns (to) the pairs run span."""
    pairs = [(r["from"], r["to"]) for r in result["results"].values()]
    froms = [f for f in FROMS if any(p[0] == ("relaxed" if f == RELAXED else f"held:{f}") for p in pairs)]
    tos = [t for t in TOS if any(p[1] == t for p in pairs)]
    return froms, tos


def _cell(result: dict, frm: int, to: int, controller: str) -> dict | None:
    r = result["results"].get(pair_name((frm, to)))
    return None if r is None else r.get(controller)


def figure(result: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    froms, tos = _grid(result)
    names = result["controllers"]
    steps = result["settings"]["steps"]
    horizon = steps * v1.CONTROL_INTERVAL
    fig, axes = plt.subplots(2, len(names), figsize=(3.1 * len(names) + 1.2, 6.4), squeeze=False,
                             layout="constrained")
    for j, c in enumerate(names):
        rate = np.full((len(froms), len(tos)), np.nan)
        median = np.full_like(rate, np.nan)
        for a, f in enumerate(froms):
            for b, t in enumerate(tos):
                r = _cell(result, f, t, c)
                if r is not None:
                    rate[a, b] = r["success_rate"]
                    median[a, b] = np.nan if r["median_time"] is None else r["median_time"]
        for i, (values, cmap, lo, hi) in enumerate(((rate, "viridis", 0.0, 1.0), (median, "magma_r", 0.0, horizon))):
            ax = axes[i, j]
            im = ax.imshow(np.ma.masked_invalid(values), cmap=cmap, vmin=lo, vmax=hi)
            ax.set_facecolor("0.85")
            for a, f in enumerate(froms):
                for b, t in enumerate(tos):
                    r = _cell(result, f, t, c)
                    if r is None:
                        continue
                    text = f"{r['built']}/{r['seeds']}" if i == 0 else \
                        ("—" if r["median_time"] is None else f"{r['median_time']:.0f}")
                    dark = r["success_rate"] < 0.6 if i == 0 else (r["median_time"] or 0) > 0.6 * horizon
                    ax.text(b, a, text, ha="center", va="center", fontsize=7, color="w" if dark else "k")
            ax.set_xticks(range(len(tos)), [str(t) for t in tos])
            ax.set_yticks(range(len(froms)), [_label(f) for f in froms])
            if i == 0:
                ax.set_title(c, fontsize=10)
            if i == 1:
                ax.set_xlabel("to (lobes)")
            if j == 0:
                ax.set_ylabel("from")
            if j == len(names) - 1:
                fig.colorbar(im, ax=ax, shrink=0.8,
                             label="seeds built" if i == 0 else "median time to target (time units)")
    fig.suptitle(f"{result['env_id']}: transitions between held shapes, {result['settings']['seeds']} seeds, "
                 f"{steps} steps ({horizon:g} time units) an episode", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _kind(entry: dict, controllers: list[str]) -> str:
    """Which kind of forcing first builds the pair's target: a constant, an open-loop
    schedule, feedback, none."""
    reached = {c for c in controllers if entry[c]["reached"]}
    if reached & set(OPEN_LOOP_CONSTANTS):
        return "constant"
    if reached & set(SCHEDULES):
        return "schedule"
    if reached & set(FEEDBACK):
        return "feedback"
    return "none"


def _gains(results: dict, names: list[str]) -> list[str]:
    """Lines naming the pairs one controller reaches and another does not: what searching
    the constant from the start, quenching, and a schedule add to the constant from rest."""
    steps = [("searched-constant", "best-constant", "the constant searched from the start builds, the one "
              "from rest does not"),
             ("best-constant", "searched-constant", "the constant from rest builds, the searched one does not "
              "(the map's cell is the best mean reward per step, not the surest build)"),
             ("quench", "best-constant", "quench and re-enter builds, holding the constant from rest does not"),
             ("best-constant", "quench", "holding the constant from rest builds, quench and re-enter does not"),
             ("cmaes", "searched-constant", "the CMA-ES schedule builds, the searched constant it started from "
              "does not"),
             ("searched-constant", "cmaes", "the searched constant builds, the CMA-ES schedule does not"),
             ("planner", "searched-constant", "the planner builds, the searched constant does not"),
             ("searched-constant", "planner", "the searched constant builds, the planner does not"),
             ("planner", "cmaes", "the planner builds, the CMA-ES schedule does not"),
             ("cmaes", "planner", "the CMA-ES schedule builds, the planner does not")]
    out = []
    for win, lose, what in steps:
        if win in names and lose in names:
            pairs = [n for n, e in results.items() if e[win]["reached"] and not e[lose]["reached"]]
            out.append(f"- {what}: {', '.join(pairs) if pairs else 'no pair'}.")
    return out


def _matrix(result: dict, controller: str) -> str:
    froms, tos = _grid(result)
    lines = ["| from \\ to | " + " | ".join(str(t) for t in tos) + " |", "|---" * (len(tos) + 1) + "|"]
    for f in froms:
        cells = []
        for t in tos:
            r = _cell(result, f, t, controller)
            if r is None:
                cells.append("")
                continue
            t_text = "—" if r["median_time"] is None else f"{r['median_time']:.0f}"
            cells.append(f"**{r['built']}/{r['seeds']}**, {t_text}" if r["reached"] else f"{r['built']}/{r['seeds']}, {t_text}")
        lines.append(f"| {_label(f)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown(result: dict, command: str) -> str:
    s, summ, names = result["settings"], result["summary"], result["controllers"]
    horizon = s["steps"] * v1.CONTROL_INTERVAL
    results = result["results"]
    kinds = {name: _kind(e, names) for name, e in results.items()}
    by_kind = {k: [n for n, v in kinds.items() if v == k] for k in ("constant", "schedule", "feedback", "none")}
    m, cost = result["machine"], result["cost"]
    out = [
        "# Transitions between held shapes",
        "",
        "Which polygon the drop can be steered into from which, by what and how fast: from the "
        "round drop and from each shape a constant holds in the box (4, 5, 7, 8, 9, 10 lobes, "
        "`drop_env.envs.v2.HELD_CONSTANTS`) to every other. Written by "
        f"`{command}` (`agents/transitions.py`, `agents/studies/transitions.py`); "
        "`make docs-transitions` regenerates it, its data (`docs/data/transitions/transitions.json`) "
        "and its figure (`docs/figures/transitions.png`).",
        "",
        "## How it is measured",
        "",
        f"- **Env**: `{result['env_id']}` at nominal damping and stiffness (`b_range=None, "
        "stiffness_range=None`), no impulses, `target_lobes` the pair's target, start `held:FROM` "
        "(a state of the held pool drawn by the seed, so at a random phase of the oscillation and of "
        "the forcing) or `relaxed` for the round drop. v2 and not v1 because only v2 starts from held "
        "shapes; its observation (the last interval's shares and phases) is what a feedback "
        "controller acts on.",
        f"- **Episode**: {s['steps']} steps of {v1.CONTROL_INTERVAL:g} time units ({horizon:g} time units)"
        + (", the id's registered length" if s["steps"] == v2.MAX_EPISODE_STEPS["polygon"] else
           f" (the id's registered length is {v2.MAX_EPISODE_STEPS['polygon']})") + ": the polygons build over hundreds of time units (the tongue map's "
        "median build-up is 240, its 90th percentile 713, docs/TONGUES.md), and the constants of "
        "(i) and (ii) were chosen on episodes of this length, so every controller is read on the "
        "episode its constants were chosen for.",
        f"- **Built**: the target's share ≥ 0.5 at two consecutive steps "
        "(`agents/evaluation/time_to_target.py`); the time to target runs from the reset to the end of "
        "the second of them. A controller **reaches** a pair when it builds the target in at least "
        "half of the seeds (its median time to target over the seeds is finite).",
        f"- **Seeds**: {s['seeds']} episode(s) per pair and controller (test seeds "
        "3 000 000 + s, apart from the map's and the search's).",
        f"- **Controllers**: " + "; ".join(f"`{c}`: {result['labels'][c]}" for c in names) + ". "
        f"(i) and (ii) are cells of the constant map of `drop_env.envs.references.transition_map` "
        f"(a {result['map']['grid'][0]} × {result['map']['grid'][1]} grid over the box and the six "
        f"holding constants, {result['map']['map_seeds']} seeds a cell, the cell of the best mean reward "
        "per step from the relaxed start for (i), from the pair's start for (ii); from the round drop "
        "they are the same constant and share their runs). (iii) is "
        "`agents.policies.quench.QuenchController` on (i)'s constant. (iv) is "
        "`agents.policies.openloop.optimise` from the pair's start towards its target, started from (ii)'s "
        f"constant: {s['segments']} segments, population {s['popsize']}, {s['episodes']} training "
        f"episodes a candidate, {s['generations']} generations, sigma0 {s['sigma0']:g} "
        f"({s['episodes'] * (1 + s['popsize'] * s['generations'])} episodes a pair)."
        + ("" if "planner" not in names else
           f" (v) is `agents.policies.planner.CEMPlanner` with {PLANNER['batch']} candidates, a "
           f"{PLANNER['horizon']}-step horizon, a decision every {PLANNER['every']} steps and "
           f"{PLANNER['iterations']} CEM rounds (docs/PLANNER.md's headline setting): it plans on clones of "
           "the episode's own env, so it knows the start and scores candidates by the target's reward; it "
           "is told nothing of (i)–(iv)."),
        "",
        "## In short",
        "",
        f"- {summ['pairs']} pairs. Reached: "
        + ", ".join(f"{c} {summ['pairs_reached_by_' + c.replace('-', '_')]}" for c in names) + ".",
        f"- Reached by every controller run: {summ['pairs_reached_by_all']} pairs; over them the median "
        "of the per-pair median time to target: "
        + ", ".join(f"{c} {'—' if v is None else f'{v:.0f}'}" for c, v in summ["median_time_to_target"].items())
        + " time units.",
        f"- By the first kind of forcing that reaches them: a constant {len(by_kind['constant'])}, "
        f"only a schedule {len(by_kind['schedule'])}, only feedback {len(by_kind['feedback'])}, "
        f"nothing run {len(by_kind['none'])}.",
        "",
        "## Which transitions exist",
        "",
        "| kind | pairs |",
        "|---|---|",
        f"| a constant builds it ((i) or (ii)) | {', '.join(by_kind['constant']) or '—'} |",
        f"| only an open-loop schedule ((iv), not a constant) | {', '.join(by_kind['schedule']) or '—'} |",
        f"| only feedback ((iii) or (v)) | {', '.join(by_kind['feedback']) or '—'} |",
        f"| none of the controllers run | {', '.join(by_kind['none']) or '—'} |",
        "",
        "What each step up from (i) adds, pair by pair:",
        "",
        *_gains(results, names),
        "",
        "Per pair, whether the constant map says some constant holds the target over an episode's last "
        "quarter (share ≥ 0.5 there, the map's own seeds) against what the controllers do here:",
        "",
        "| pair | map: some constant holds it | map: best last-quarter share | "
        + " | ".join(names) + " |",
        "|---|---|---|" + "---|" * len(names),
    ]
    for name, e in results.items():
        cells = [f"{e[c]['built']}/{e[c]['seeds']}" + ("" if e[c]["median_time"] is None else f" ({e[c]['median_time']:.0f})")
                 for c in names]
        out.append(f"| {name} | {'yes' if e['map_reached'] else 'no'} | {e['map_best_last_quarter']:.2f} | "
                   + " | ".join(cells) + " |")
    out += ["", "## Per controller: seeds built, median time to target (time units; — not reached)", "",
            "Bold: reached (built in at least half of the seeds). Rows: the start; columns: the target.", ""]
    for c in names:
        out += [f"### {c}: {result['labels'][c]}", "", _matrix(result, c), ""]
    if "cmaes" in names:
        searched = [e["cmaes_search"] for e in results.values() if "cmaes_search" in e]
        better = sum(x["best_return"] > x["start_return"] for x in searched)
        out += ["### The CMA-ES searches", "",
                f"On its own training episodes the search found a schedule better than its start (the searched "
                f"constant) in {better} of {len(searched)} pairs; elsewhere no candidate of the budget beat the "
                "constant, and the schedule is the constant. Mean return on the training episodes:", "",
                "| pair | start | found |", "|---|---|---|"]
        for name, e in results.items():
            if "cmaes_search" in e:
                out.append(f"| {name} | {e['cmaes_search']['start_return']:.1f} | {e['cmaes_search']['best_return']:.1f} |")
        out.append("")
    blow = {n: sum(e[c]["blow_ups"] for c in names) for n, e in results.items()}
    folded = [f"{n} ({b})" for n, b in blow.items() if b]
    out += [
        "## Blow-ups and cost",
        "",
        f"Episodes that folded or blew up (all controllers): {', '.join(folded) or 'none'}.",
        "",
        f"CPU time of the chunks when they were computed: map {cost['map']:.0f} s, CMA-ES searches "
        f"{cost['searches']:.0f} s, episodes {cost['episodes']:.0f} s, "
        f"{cost['map'] + cost['searches'] + cost['episodes']:.0f} s in all ({cost['wall']:.0f} s elapsed), "
        f"on {m['cpus']} CPU cores of "
        f"{platform.processor() or platform.machine()} shared with other jobs (load average "
        f"{cost['load'][0]:.1f}–{cost['load'][1]:.1f} as they started). Every map cell, search and episode is a "
        "cached chunk: a rerun reads them back and computes nothing.",
        "",
    ]
    return "\n".join(out)


def write(result: dict, out: Path, command: str) -> dict[str, Path]:
    """The data, the figure and the document of ``result`` under ``out``."""
    out = Path(out)
    data = out / "data" / "transitions" / "transitions.json"
    data.parent.mkdir(parents=True, exist_ok=True)
    write_text(data, json.dumps(result, indent=1) + "\n")
    png = figure(result, out / "figures" / "transitions.png")
    doc = write_text(out / "TRANSITIONS.md", markdown(result, command))
    return {"data": data, "figure": png, "doc": doc}
