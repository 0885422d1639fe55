"""The studies' cache: every result a JSON file that a rerun reads instead of computing it
again, unless the settings it was made with changed; and the log lines of a study."""
from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

from drop_env.atomic import write_text


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def short(env_id: str) -> str:
    return env_id.split("/")[-1]


def cached(path: Path, compute, key: dict | None = None):
    """The JSON at ``path``, computed (and timed: ``seconds``) when missing or made with
    other settings than ``key`` (the knobs it depends on, stored with it)."""
    path = Path(path)
    key = None if key is None else json.loads(json.dumps(key))  # as it reads back: lists, not tuples
    if path.exists():
        value = json.loads(path.read_text())
        if key is None or value.get("key") == key:
            return value
        log(f"{path.name} was made with {value.get('key')}; recomputing it for {key}")
    t0, load = time.perf_counter(), os.getloadavg()[0]
    value = compute()
    value["seconds"] = time.perf_counter() - t0
    value["load"] = [load, os.getloadavg()[0]]  # the machine's load average (1 min) before and after
    value["key"] = key
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(value, indent=1))
    return value


def machine(load_at_start: float | None = None) -> dict:
    """What the times were measured on: the CPU count and the load averages (1 min) at the
    start of the run and now (other jobs share the machine)."""
    return {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
            "load_at_start": load_at_start, "load_at_end": os.getloadavg()[0]}
