"""Imports run one way, down the data flow: atomic and checks (whole-file writes and the
checks of user input, importing nothing of the project) → network → physics → scene → kernels →
observables → render → analysis → envs → cli; then agents' four rooms, evaluation →
policies → training → studies, the agents commands on top of them (``python -m
agents.evaluate``, ``agents.results``, ``agents.search``, ``agents.transitions``) and train.py
above all.

Every import of every module counts, those inside functions too (a lazy import is still a
dependency), and so does every process a module starts: a ``"-m", "module"`` pair in a
list (an argv) and a path to a ``.py`` file built in code. The package's own ``__init__``
files only gather names for users and are left out of the layer check; the cycle check
covers them too (imports only: a process started is not an import).
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ("train",)  # the checkout's top-level scripts, above every package

LAYERS = {
    "drop_env.atomic": 0,
    "drop_env.checks": 0,
    "drop_env.network": 0,
    "drop_env.physics": 1,
    "drop_env.scene": 2,
    "drop_env.kernel": 3,
    "drop_env.observables": 4,
    "drop_env.render": 5,
    "drop_env.analysis": 6,
    "drop_env.envs": 7,
    "drop_env.cli": 8,
    "agents.evaluation": 9,
    "agents.policies": 10,
    "agents.training": 11,
    "agents.studies": 12,
    "agents": 13,  # the commands: agents.evaluate, agents.results, agents.search, agents.transitions
    "train": 14,
}
SCRIPT_PATH = re.compile(r"[\w./-]+\.py")


def _modules() -> dict[str, Path]:
    out = {}
    for top in ("drop_env", "agents"):
        for path in (ROOT / top).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    for name in SCRIPTS:
        out[name] = ROOT / f"{name}.py"
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def _known(target: str) -> str | None:
    """The project module ``target`` names (its longest known prefix), or None."""
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def _imports(name: str, source: str) -> set[str]:
    """The project modules that module ``name`` (its text ``source``) imports."""
    package = name if _is_package(name) else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            # ``from pkg import sub`` imports the submodule when there is one.
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        found |= {t for t in map(_known, targets) if t and t != name}
    return found


def _script(path: str) -> str | None:
    """The project module a path to a .py file names: by its path from the checkout, or a
    top-level script by its file name wherever the path starts."""
    dotted = path.removesuffix(".py").strip("./").replace("/", ".")
    stem = Path(path).stem
    return dotted if dotted in MODULES else stem if stem in SCRIPTS else None


def _launches(name: str, source: str) -> set[str]:
    """The project modules that module ``name`` starts as processes: ``"-m", "module"`` in a
    list or tuple (an argv), and .py paths built in code (in an argv, joined with ``/``,
    given to ``Path`` or ``os.path.join``); a prog name or a message naming a command is not
    a launch."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.List, ast.Tuple)):
            for flag, module in zip(node.elts, node.elts[1:]):
                if isinstance(flag, ast.Constant) and flag.value == "-m" and isinstance(module, ast.Constant):
                    found.add(_known(str(module.value)))
            places = node.elts
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            places = [node.left, node.right]
        elif isinstance(node, ast.Call) and ast.unparse(node.func).split(".")[-1] in ("Path", "PurePath", "join"):
            places = node.args
        else:
            continue
        for place in places:
            for c in ast.walk(place):
                if isinstance(c, ast.Constant) and isinstance(c.value, str) and SCRIPT_PATH.fullmatch(c.value):
                    found.add(_script(c.value))
    return {t for t in found if t and t != name}


IMPORTS = {name: _imports(name, path.read_text()) for name, path in MODULES.items()}
LAUNCHES = {name: _launches(name, path.read_text()) for name, path in MODULES.items()}


def _layer(name: str) -> int | None:
    for prefix, rank in sorted(LAYERS.items(), key=lambda kv: -len(kv[0])):
        if name == prefix or name.startswith(prefix + "."):
            return rank
    return None


def _upward(edges: dict[str, set[str]], kind: str) -> list[str]:
    """Every edge of ``edges`` from a module to one of a higher layer."""
    out = []
    for name, targets in edges.items():
        if _is_package(name) or _layer(name) is None:
            continue
        out += [f"{name} {kind} {t}" for t in targets if _layer(t) is not None and _layer(t) > _layer(name)]
    return out


def test_every_module_has_a_layer():
    unplaced = [m for m in MODULES if _layer(m) is None and m not in ("drop_env", "drop_env.__main__")]
    assert not unplaced, f"modules outside every layer: {unplaced}; add them to LAYERS"


def test_imports_and_launches_point_down_the_layers():
    upward = _upward(IMPORTS, "imports") + _upward(LAUNCHES, "launches")
    assert not upward, "imports against the data flow:\n" + "\n".join(sorted(upward))


def test_nothing_in_the_packages_imports_or_launches_train_py():
    users = [n for n in MODULES if n != "train" and "train" in IMPORTS[n] | LAUNCHES[n]]
    assert not users, f"{users} use the top-level train.py; use agents.training.train (launch.train_command)"


def test_no_import_cycle():
    # Tarjan's strongly connected components over the module graph.
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in IMPORTS[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in IMPORTS:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checker_sees_a_known_import_and_launch():
    # Guards the checker itself: a resolution bug that found no edges would pass the rest.
    assert "drop_env.scene" in IMPORTS["drop_env.kernel.front"]  # scene below kernel
    assert "drop_env.physics.forces" in IMPORTS["drop_env.kernel.relax"]
    assert "agents.training.train" in IMPORTS["train"]
    assert "agents.training.train" in LAUNCHES["agents.training.launch"]
    assert "agents.studies.work" in LAUNCHES["agents.studies.scheduler"]


def test_the_checker_fails_on_an_upward_edge():
    """Synthetic modules with an edge that runs back up: every kind is found."""
    lazy = "def f():\n    from agents.studies import driver\n"
    argv = "import subprocess, sys\nsubprocess.run([sys.executable, '-m', 'agents.results', '--set', 'v1'])\n"
    path = "from pathlib import Path\nROOT = Path(__file__).parents[1]\nTRAIN = ROOT / 'train.py'\n"
    script = "import sys\nsys.path.insert(0, '.')\nimport train\n"
    edges = {"drop_env.physics.fake": _imports("drop_env.physics.fake", lazy),
             "agents.training.fake": _launches("agents.training.fake", argv),
             "agents.studies.fake": _launches("agents.studies.fake", path),
             "agents.policies.fake": _imports("agents.policies.fake", script)}
    assert edges == {"drop_env.physics.fake": {"agents.studies.driver"}, "agents.training.fake": {"agents.results"},
                     "agents.studies.fake": {"train"}, "agents.policies.fake": {"train"}}
    assert len(_upward(edges, "uses")) == 4
    # a command line's own name and a message naming a command are not launches
    names = "import argparse\np = argparse.ArgumentParser(prog='python -m agents.results')\nmsg = 'run train.py'\n"
    assert _launches("agents.studies.fake", names) == set()
