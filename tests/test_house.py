"""The house's rules, read from the code itself: imports go down the layers
and never round in a circle; no file shares its name with another; nothing
patches another library or imports its private names.

The layers, lowest first (a module may import its own layer and those below):
config -> world -> maths -> planners -> episode -> log -> sweep -> run ->
analysis -> the commands (aggregate, summary, tune) -> bench. paper_figures reads logs
only; hydra_plugins may use the sweep layer; the library imports neither.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("research", "paper_figures", "hydra_plugins")

LAYERS = [
    ["research.config"],
    ["research.world"],
    ["research.maths"],
    ["research.planners"],
    ["research.episode"],
    ["research.log"],
    ["research.sweep"],
    ["research.run"],
    ["research.analysis"],
    ["research.aggregate", "research.ablation", "research.summary", "research.tune", "research.diff", "research.claims", "research.compare", "research.video"],
    ["research.bench"],
]
# Which of our modules each other package may import (prefixes).
ALLOWED = {
    "paper_figures": ("paper_figures", "research.log", "research.config"),
    "hydra_plugins": ("hydra_plugins", "research.config", "research.sweep"),
}
# The commands draw their plots in the figures' style, so that a sweep's
# plots and the paper's figures read alike; nothing else of paper_figures.
COMMANDS_MAY_USE = ("paper_figures.style",)
OTHER_LIBRARIES = ("hydra", "omegaconf", "multiprocessing", "numba", "rerun", "concurrent", "joblib", "ray", "optuna")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_files() -> dict[str, Path]:
    files = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            files[module_name(path)] = path
    return files


def imports_of(path: Path, name: str, known: set[str]) -> set[str]:
    """Our modules that ``path`` imports anywhere in it (function bodies included)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()

    def resolve(target: str) -> None:
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target:
            found.add(target)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                resolve(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                resolve(full if full in known else base)
    found.discard(name)
    return found


def import_graph() -> dict[str, set[str]]:
    files = source_files()
    known = set(files)
    return {name: imports_of(path, name, known) for name, path in files.items()}


def layer_of(name: str) -> int | None:
    for rank, prefixes in enumerate(LAYERS):
        if any(name == p or name.startswith(p + ".") for p in prefixes):
            return rank
    return None


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_import_graph_has_no_circle():
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_every_library_module_sits_in_a_layer():
    unplaced = [m for m in import_graph() if m.startswith("research.") and layer_of(m) is None]
    assert unplaced == []


def test_imports_only_go_down_the_layers():
    upward = []
    for importer, imported in import_graph().items():
        top = importer.split(".")[0]
        for target in imported:
            if top in ALLOWED:
                if not target.startswith(ALLOWED[top]):
                    upward.append(f"{importer} -> {target}")
            elif top == "research":
                if target in COMMANDS_MAY_USE and layer_of(importer) >= layer_of("research.aggregate"):
                    continue
                if not target.startswith("research"):
                    upward.append(f"{importer} -> {target}")
                elif layer_of(target) is not None and layer_of(importer) is not None and (
                    layer_of(target) > layer_of(importer)
                ):
                    upward.append(f"{importer} -> {target}")
    assert upward == []


def test_the_layer_check_sees_an_upward_import():
    assert layer_of("research.maths.velocity_obstacles") > layer_of("research.world.scenario")
    assert layer_of("research.bench.scenes") > layer_of("research.planners.base")


def test_no_two_files_share_a_name():
    names = defaultdict(list)
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            if path.name not in ("__init__.py", "__main__.py"):
                names[path.name].append(str(path.relative_to(ROOT)))
    assert {n: p for n, p in names.items() if len(p) > 1} == {}


def library_names(tree: ast.AST) -> set[str]:
    """Local names bound to another library's modules or objects."""
    bound = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in OTHER_LIBRARIES:
                    bound.add((alias.asname or alias.name).split(".")[0])
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in OTHER_LIBRARIES:
            bound.update(alias.asname or alias.name for alias in node.names)
    return bound


def patches(path: Path) -> list[str]:
    """Assignments to attributes of another library's objects, setattr on
    them, imports of ``hydra._internal`` or of another library's private names."""
    tree = ast.parse(path.read_text(), str(path))
    bound = library_names(tree)
    found = []

    def root(node: ast.AST) -> str | None:
        while isinstance(node, (ast.Attribute, ast.Subscript)):
            node = node.value
        return node.id if isinstance(node, ast.Name) else None

    for node in ast.walk(tree):
        targets = []
        if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        for t in targets:
            if isinstance(t, (ast.Attribute, ast.Subscript)) and root(t) in bound:
                found.append(f"{path.name}:{node.lineno} assigns to {ast.unparse(t)}")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("setattr", "delattr"):
            if node.args and root(node.args[0]) in bound:
                found.append(f"{path.name}:{node.lineno} {node.func.id} on {ast.unparse(node.args[0])}")
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in OTHER_LIBRARIES:
            private = [a.name for a in node.names if a.name.startswith("_") and not a.name.endswith("__")]
            if any(part.startswith("_") for part in (node.module or "").split(".")) or private:
                found.append(f"{path.name}:{node.lineno} imports {node.module} {private or ''}".rstrip())
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in OTHER_LIBRARIES and any(p.startswith("_") for p in alias.name.split(".")):
                    found.append(f"{path.name}:{node.lineno} imports {alias.name}")
    return found


def test_nothing_patches_another_library_or_imports_its_private_names():
    found = [p for path in source_files().values() for p in patches(path)]
    assert found == []


def test_the_patch_check_sees_a_patch(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text(
        "from hydra.plugins.sweeper import Sweeper\n"
        "from hydra._internal.utils import x\n"
        "import multiprocessing.forkserver as fs\n"
        "from omegaconf._utils import get_omega_conf_dumper\n"
        "Sweeper.validate_batch_is_legal = None\n"
        "setattr(fs, 'main', None)\n"
    )
    assert len(patches(bad)) == 4


@pytest.mark.parametrize("text", ["hydra._internal", "omegaconf._"])
def test_no_file_names_a_private_module_in_text(text):
    offenders = [str(p.relative_to(ROOT)) for p in source_files().values() if text in p.read_text()]
    assert offenders == []
