"""Studies: the runs behind docs/BASELINES.md, cached, and the report written from them into
the folder they are given (``--out``; ``--out docs`` regenerates docs/ on purpose).

- :mod:`~agents.studies.driver`: the one driver, ``python -m agents.results`` (every id set).
- :mod:`~agents.studies.v1` (its plan :mod:`~agents.studies.v1_plan`, its data
  :mod:`~agents.studies.v1_data`, its report :mod:`~agents.studies.report_v1`) and
  :mod:`~agents.studies.v0` (history: :mod:`~agents.studies.v0_plan`,
  :mod:`~agents.studies.report_v0`): the two id sets.
- :mod:`~agents.studies.cache`, :mod:`~agents.studies.scheduler`, :mod:`~agents.studies.work`:
  results cached as JSON, tasks run as processes, one unit of work in a process.
- :mod:`~agents.studies.document` and the templates ``results_report.md``,
  ``results_notes.md``: the document's prose and its two parts.
"""
