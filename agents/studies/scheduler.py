"""The studies' scheduler: every unit of work a process of its own, run ``jobs`` at a time,
each when the tasks it waits for are done; a training run is ``python -m
agents.training.train``, any other unit ``python -m agents.studies.work``."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

from agents.studies.cache import log
from agents.training.launch import child_env, train_command


@dataclass
class Task:
    name: str
    command: list[str]
    after: tuple[str, ...] = ()


def work_command(study: str, plan: dict, *what: str) -> list[str]:
    """The command of one unit of work of a study (:mod:`agents.studies.work`): the set,
    its plan as JSON, and what to do."""
    return [sys.executable, "-m", "agents.studies.work", study, json.dumps(plan), *what]


def train_argv(run_dir: Path, start: list[str], resume: tuple[str, ...] = ()) -> list[str] | None:
    """The command of the training run in ``run_dir``: resumed where it started
    (``resume``: what a resume may change), else started with ``start``; None when it
    finished."""
    run_dir = Path(run_dir)
    if (run_dir / "train.json").exists():
        return None
    if (run_dir / "config.yaml").exists():
        return train_command("--no-progress", "--resume", str(run_dir), *resume)
    return train_command("--no-progress", "--out", str(run_dir), *start)


def run_tasks(todo: list[Task], jobs: int, logs: Path, desc: str = "study") -> list[str]:
    """Run the tasks, ``jobs`` at a time, each when what it waits for is done; the names
    of those that failed (and of those that waited on them). Ctrl-C or SIGTERM stops
    starting tasks and passes SIGTERM to the running ones (train.py then keeps its last
    checkpoint, which the next run resumes from), and raises KeyboardInterrupt."""
    from tqdm import tqdm

    logs.mkdir(parents=True, exist_ok=True)
    done, failed, started = set(), set(), set()
    running: set[subprocess.Popen] = set()
    stop = threading.Event()
    lock = threading.Condition()
    bar = tqdm(total=len(todo), desc=desc, unit="task", file=sys.stderr)

    def next_task():
        with lock:
            while not stop.is_set():
                pending = [t for t in todo if t.name not in started]
                if not pending:
                    return None
                for t in pending:
                    if set(t.after) & failed:  # what it needs failed: so does it
                        started.add(t.name)
                        failed.add(t.name)
                        bar.update()
                ready = [t for t in pending if t.name not in started and set(t.after) <= done]
                if ready:
                    started.add(ready[0].name)
                    return ready[0]
                lock.wait(1.0)
        return None

    def worker():
        while (task := next_task()) is not None:
            bar.set_postfix_str(task.name, refresh=True)
            path = logs / (task.name.replace(" ", "_").replace(":", "_") + ".log")
            with open(path, "w") as fh:
                # its own process group: a Ctrl-C reaches it once, from here, as SIGTERM
                proc = subprocess.Popen(task.command, stdout=fh, stderr=subprocess.STDOUT, env=child_env(),
                                        start_new_session=True)
                with lock:
                    running.add(proc)
                rc = proc.wait()
            with lock:
                running.discard(proc)
                (done if rc == 0 else failed).add(task.name)
                if rc != 0 and not stop.is_set():
                    log(f"{task.name} failed (exit {rc}); its output: {path}")
                bar.update()
                lock.notify_all()

    def interrupt(signum=None, frame=None):
        stop.set()
        with lock:
            for proc in running:
                proc.terminate()

    previous = signal.signal(signal.SIGTERM, lambda s, f: interrupt()) \
        if threading.current_thread() is threading.main_thread() else None
    threads = [threading.Thread(target=worker, daemon=True) for _ in range(max(1, jobs))]
    try:
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            for t in threads:
                t.join(0.5)
            if stop.is_set():
                break
    except KeyboardInterrupt:
        interrupt()
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if stop.is_set():
        for t in threads:
            t.join()
        bar.close()
        raise KeyboardInterrupt
    bar.close()
    return sorted(failed)
