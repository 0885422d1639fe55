"""Imports run one way, down the data flow: network → physics → scene and kernels →
observables → render → analysis → envs → cli, and agents on top; atomic (whole-file
writes, importing nothing of the project) lies under them all.

Every import of every module counts, those inside functions too (a lazy import is still a
dependency). The package's own ``__init__`` files only gather names for users and are
left out of the layer check; the cycle check covers them too.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAYERS = {
    "drop_env.atomic": 0,
    "drop_env.network": 0,
    "drop_env.physics": 1,
    "drop_env.scene": 2,
    "drop_env.kernel": 2,
    "drop_env.observables": 3,
    "drop_env.render": 4,
    "drop_env.analysis": 5,
    "drop_env.envs": 6,
    "drop_env.cli": 7,
    "agents": 8,
}


def _modules() -> dict[str, Path]:
    out = {}
    for top in ("drop_env", "agents"):
        for path in (ROOT / top).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def _imports(name: str, path: Path) -> set[str]:
    """The project modules that module ``name`` imports."""
    package = name if _is_package(name) else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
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
        for t in targets:
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(name: str) -> int | None:
    for prefix, rank in sorted(LAYERS.items(), key=lambda kv: -len(kv[0])):
        if name == prefix or name.startswith(prefix + "."):
            return rank
    return None


def test_every_module_has_a_layer():
    unplaced = [m for m in MODULES if _layer(m) is None and m not in ("drop_env", "drop_env.__main__")]
    assert not unplaced, f"modules outside every layer: {unplaced}; add them to LAYERS"


def test_imports_point_down_the_layers():
    upward = []
    for name, targets in GRAPH.items():
        if _is_package(name) or _layer(name) is None:
            continue
        for t in targets:
            if _layer(t) is not None and _layer(t) > _layer(name):
                upward.append(f"{name} imports {t}")
    assert not upward, "imports against the data flow:\n" + "\n".join(sorted(upward))


def test_no_import_cycle():
    # Tarjan's strongly connected components over the module graph.
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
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

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checker_sees_a_known_import():
    # Guards the checker itself: a resolution bug that found no imports would pass the rest.
    assert "drop_env.scene" in GRAPH["drop_env.kernel.front"]
    assert "drop_env.physics.forces" in GRAPH["drop_env.kernel.relax"]
