"""The house rules (docs/development.md), checked on the source: arrows run one way, no circles.

The pipeline, each stage importing only the stages to its left (lazy imports inside functions
count too):

    contract -> terrain -> planner -> mjcf -> flight -> harness -> uavform (the facade)

The numerics (contract, terrain, planner) never import MuJoCo, and no source file (the tests and
scripts included) is over ``MAX_LINES``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("contract", "terrain", "planner", "mjcf", "flight", "harness", "uavform")
NO_MUJOCO = ("contract", "terrain", "planner")
MAX_LINES = 400  # docs/development.md: files stay small (under about 400 lines)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str) -> bool:
    base = ROOT.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, anywhere in the file, resolved to absolute names."""
    tree = ast.parse(path.read_text(), filename=str(path))
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            out.add(module)
            for alias in node.names:  # ``from pkg import submodule``
                if _is_module(f"{module}.{alias.name}"):
                    out.add(f"{module}.{alias.name}")
    return out


def _sources() -> list[Path]:
    return sorted(p for stage in STAGES for p in (ROOT / stage).rglob("*.py"))


def _graph() -> dict[str, set[str]]:
    first_party = set(STAGES)
    graph = {}
    for path in _sources():
        graph[_module_name(path)] = {
            m for m in _imports(path) if m.split(".")[0] in first_party
        } - {_module_name(path)}
    return graph


def test_each_stage_imports_only_stages_to_its_left():
    wrong = []
    for path in _sources():
        stage = STAGES.index(path.relative_to(ROOT).parts[0])
        for module in sorted(_imports(path)):
            top = module.split(".")[0]
            if top in STAGES and STAGES.index(top) > stage:
                wrong.append(f"{path.relative_to(ROOT)} imports {module}")
    assert not wrong, "imports against the pipeline's direction:\n" + "\n".join(wrong)


def test_the_numerics_never_import_mujoco():
    wrong = [
        f"{p.relative_to(ROOT)} imports {m}"
        for p in _sources()
        if p.relative_to(ROOT).parts[0] in NO_MUJOCO
        for m in _imports(p)
        if m.split(".")[0] == "mujoco"
    ]
    assert not wrong, "\n".join(wrong)


def test_no_import_circle_between_modules():
    graph = _graph()
    # Tarjan's strongly connected components: a component of two or more modules is a circle.
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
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
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def test_the_checks_see_lazy_and_relative_imports(tmp_path):
    """The checker itself: a lazy relative import inside a function is found and resolved."""
    graph = _graph()
    assert "flight.loop" in graph["harness.run"]  # imported inside a function
    assert "flight.control" in graph["flight.loop"]  # ``from .control import ...``
    assert "contract.errors" in graph["contract.scenario"]


def _all_python() -> list[Path]:
    return [
        *_sources(),
        *sorted((ROOT / "tests").glob("*.py")),
        *sorted((ROOT / "scripts").glob("*.py")),
    ]


@pytest.mark.parametrize("path", _all_python(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_source_file_is_over_the_limit(path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(ROOT)} has {n} lines (limit {MAX_LINES})"
