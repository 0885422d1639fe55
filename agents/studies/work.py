"""One unit of work of a study, in a process of its own: what the scheduler runs for every
task but the training runs.

    python -m agents.studies.work SET PLAN_JSON WHAT...

``SET`` is the id set (v0, v1), ``PLAN_JSON`` its plan (the driver writes the command:
:func:`agents.studies.scheduler.work_command`), ``WHAT`` the unit, as the set's ``work``
reads it (e.g. ``baselines drop_env/DropPolygon-v1``). Rerunning a unit recomputes only
what its cache lacks.
"""
from __future__ import annotations

import json
import sys

from agents.studies import v0, v1

STUDIES = {"v0": v0, "v1": v1}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if len(argv) < 3 or argv[0] not in STUDIES:
        print(f"usage: python -m agents.studies.work {{{','.join(STUDIES)}}} PLAN_JSON WHAT...", file=sys.stderr)
        return 2
    study = STUDIES[argv[0]]
    study.work(study.Plan.from_dict(json.loads(argv[1])), argv[2:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
