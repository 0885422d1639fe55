"""Run the study of an id set and write its report into the folder it is given.

The one study driver, ``python -m agents.results``:

    python -m agents.results --set v1 --out docs           # the v1 study, into docs/ on purpose
    python -m agents.results --set v1 --report-only        # its report from the cache, into runs/results/report/
    python -m agents.results --out docs                    # the v0 study (history)

An id set (:mod:`~agents.studies.v0`, :mod:`~agents.studies.v1`) is a module with a plan
(``Plan``, ``add_arguments``, ``plan_from_args``: its knobs and options) and its ``stages``
(lists of tasks, each list made when the ones before it are done), ``work`` (one unit of
work, run by :mod:`agents.studies.work`) and ``write`` (the data and the report). The
driver runs the stages' tasks on the scheduler (:mod:`agents.studies.scheduler`, ``--jobs``
at a time, each a process, logged in ``<cache>/logs/``) and writes ``OUT/BASELINES.md``
(``--doc``), its figures in ``figures/`` beside it and, for v1, ``OUT/data/baselines/``
(``--data``). Exit status: 0 done, 1 some task failed (rerun to retry), 2 bad input,
130 interrupted (rerun to continue).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from agents.evaluation.env_factory import UserError
from agents.studies import v0, v1
from agents.studies.v0_plan import RESULTS_TIMESTEPS
from agents.studies.cache import log
from agents.studies.scheduler import run_tasks

STUDIES = {"v0": v0, "v1": v1}
DEFAULTS = {"v0": {"cache": "runs/results", "seeds": 3}, "v1": {"cache": "runs/results/v1", "seeds": 5}}
OUT = "runs/results/report"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m agents.results", description=__doc__.split("\n")[0])
    p.add_argument("--set", choices=tuple(STUDIES), default="v0", help="which study: v0 (history) or v1")
    p.add_argument("--out", default=OUT, help=f"folder of the report, its figures and data (default {OUT}; "
                   "--out docs regenerates docs/)")
    p.add_argument("--doc", default=None, help="the report (default OUT/BASELINES.md; its figures go to figures/ "
                   "beside it)")
    p.add_argument("--cache", default=None, help="folder of the cached runs (default runs/results/, v1: "
                   "runs/results/v1/)")
    p.add_argument("--seeds", type=int, default=None, help="training seeds and evaluation seeds (default 3, v1: 5)")
    p.add_argument("--episodes", type=int, default=8, help="evaluation episodes per seed")
    p.add_argument("--timesteps", type=int, default=RESULTS_TIMESTEPS, help="PPO budget per run")
    p.add_argument("--report-only", action="store_true", help="run nothing: only rewrite the report from the cache")
    for study in STUDIES.values():
        study.add_arguments(p)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    for name, value in DEFAULTS[args.set].items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    study = STUDIES[args.set]
    try:
        plan = study.plan_from_args(args)
        if args.estimate and args.set != "v1":
            raise UserError("--estimate measures the v1 study's plan; give --set v1")
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    doc = Path(args.doc) if args.doc else out / "BASELINES.md"
    data = Path(args.data) if args.data else out / "data" / "baselines"
    if args.estimate:
        from agents.studies.v1_data import write_estimate

        print(write_estimate(plan, data))
        return 0
    load, failed = None, []
    if not args.report_only:
        load = os.getloadavg()[0]
        try:
            for stage in study.stages(plan):
                todo = [t for t in stage() if not args.baselines_only or t.name.startswith("baselines")]
                failed += run_tasks(todo, plan.jobs, plan.folder / "logs", desc=f"{args.set} study")
                if failed:  # a later stage is planned from what this one made
                    break
        except KeyboardInterrupt:
            log("stopped; the same command continues where this one stopped (finished work is cached, "
                "a training resumes from its last checkpoint)")
            return 130
        if failed:
            log(f"failed: {', '.join(failed)} (rerun the same command to retry them)")
    study.write(plan, doc, data, load, args.notes)
    return 1 if failed else 0
