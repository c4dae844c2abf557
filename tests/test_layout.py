"""The house rules (docs/development.md), checked on the source.

The pipeline, each stage importing only the stages to its left (lazy imports inside functions
count too):

    contract -> terrain -> planner -> mjcf -> flight -> scoring -> harness -> uavform (the facade)

The numerics (contract, terrain, planner) never import MuJoCo; the scores (scoring) import
neither MuJoCo nor matplotlib, nor anything that does. No source file (the tests and scripts
included) is over ``MAX_LINES``, no function over ``MAX_FUNCTION_LINES`` but a kernel's inner
loop, no module reads another's private names, and the run folder's file names are written once
(``harness.run_folder``). The per-step equations are the kernels' (``tests/test_layout_kernels.py``:
the reference runs the same functions interpreted).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("contract", "terrain", "planner", "mjcf", "flight", "scoring", "harness", "uavform")
NO_MUJOCO = ("contract", "terrain", "planner")
NO_PLOTTING = ("scoring",)  # neither mujoco nor matplotlib, directly or through a stage
MAX_LINES = 400  # docs/development.md: files stay small (under about 400 lines)
MAX_FUNCTION_LINES = 60  # docs/development.md: functions under about 60 lines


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
    assert "flight.loop" in graph["harness.pipeline"]  # imported inside a function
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


def test_the_scores_import_neither_mujoco_nor_matplotlib():
    """scoring/ imports no mujoco and no matplotlib, nor any first-party module that does
    (followed through the whole import graph)."""
    graph = _graph()
    direct = {
        _module_name(p): {m.split(".")[0] for m in _imports(p)} & {"mujoco", "matplotlib"}
        for p in _sources()
    }
    wrong = []
    for start in sorted(m for m in graph if m.split(".")[0] in NO_PLOTTING):
        seen, todo = {start}, [start]
        while todo:
            v = todo.pop()
            if direct.get(v):
                wrong.append(f"{start} reaches {sorted(direct[v])} through {v}")
            for w in graph.get(v, ()):
                if w in graph and w not in seen:
                    seen.add(w)
                    todo.append(w)
    assert (ROOT / "scoring" / "__init__.py").is_file(), "no scoring/ stage"
    assert not wrong, "\n".join(wrong)


# The kernels' inner loops, which may be long (splitting them costs the compiled loop's speed);
# each must be a numba kernel. Every other function stays under MAX_FUNCTION_LINES.
KERNEL_LOOPS = {
    "flight/tick_kernel.py": {"_body"},
    "flight/loop_kernel.py": {"run"},
    "planner/kernel.py": {"steps", "_forces"},
}


def _decorated_njit(node: ast.AST) -> bool:
    for d in getattr(node, "decorator_list", []):
        f = d.func if isinstance(d, ast.Call) else d
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
        if name in ("njit", "jit"):
            return True
    return False


def _long_functions(path: Path) -> list[str]:
    rel = str(path.relative_to(ROOT))
    tree = ast.parse(path.read_text(), filename=rel)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if n <= MAX_FUNCTION_LINES:
                continue
            if node.name in KERNEL_LOOPS.get(rel, ()) and _decorated_njit(node):
                continue
            out.append(f"{rel}:{node.lineno} {node.name} has {n} lines")
    return out


def test_no_function_is_over_the_limit_outside_the_kernel_loops():
    wrong = [line for p in [*_sources(), *sorted((ROOT / "scripts").glob("*.py"))]
             for line in _long_functions(p)]  # fmt: skip
    assert not wrong, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(wrong)


def test_the_function_check_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES + 1))
    path = ROOT / "scripts" / "_probe_long.py"
    try:
        path.write_text(f"def f():\n{body}\n")
        assert _long_functions(path) == [
            f"scripts/_probe_long.py:1 f has {MAX_FUNCTION_LINES + 2} lines"
        ]
    finally:
        path.unlink()


def _private_reads(path: Path) -> list[str]:
    """``from first_party import _name`` and ``module._name`` on an imported first-party
    module: another module's private names read."""
    rel = str(path.relative_to(ROOT))
    tree = ast.parse(path.read_text(), filename=rel)
    modules: set[str] = set()
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (
            node.level or (node.module or "").split(".")[0] in STAGES
        ):
            for alias in node.names:
                private = alias.name.startswith("_") and not alias.name.startswith("__")
                if private:
                    out.append(f"{rel}:{node.lineno} imports {alias.name}")
                elif _is_module(f"{node.module}.{alias.name}") or node.level:
                    modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in STAGES:
                    modules.add(alias.asname or alias.name.split(".")[0])
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in modules
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
        ):
            out.append(f"{rel}:{node.lineno} reads {node.value.id}.{node.attr}")
    return out


def test_no_module_reads_another_modules_private_names():
    wrong = [line for p in _sources() for line in _private_reads(p)]
    assert not wrong, "private names read across modules:\n" + "\n".join(wrong)


# ``obj._name`` where obj is not self or cls: another object's private state. Allowed: the
# public API of a NamedTuple (its names start with "_" so as not to clash with the fields) and
# MuJoCo's ``_address`` of a model or data, which the compiled flight passes to ``mj_step``.
NAMEDTUPLE_API = {"_fields", "_replace", "_asdict", "_make", "_field_defaults"}
FOREIGN_PRIVATE = {"_address"}


def _private_attribute_reads(path: Path) -> list[str]:
    rel = str(path.relative_to(ROOT))
    tree = ast.parse(path.read_text(), filename=rel)
    out = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")):
            continue
        if node.attr.startswith("__") or node.attr in NAMEDTUPLE_API | FOREIGN_PRIVATE:
            continue
        if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            continue
        out.append(f"{rel}:{node.lineno} reads {ast.unparse(node)}")
    return out


def test_no_object_reads_another_objects_private_state():
    wrong = [line for p in _sources() for line in _private_attribute_reads(p)]
    assert not wrong, "private attributes read from outside:\n" + "\n".join(wrong)


RUN_FOLDER = "harness/run_folder.py"
RUN_FILE_NAMES = ("scenario.json", "terrain.npz", "plan.npz", "flight.npz", "metrics.json",
                  "report.md", "flight.mp4")  # fmt: skip


def _docstrings(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def _file_name_literals(path: Path) -> list[str]:
    rel = str(path.relative_to(ROOT))
    tree = ast.parse(path.read_text(), filename=rel)
    docs = _docstrings(tree)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            found = [n for n in RUN_FILE_NAMES if n in node.value]
            if found:
                out.append(f"{rel}:{node.lineno} writes {found[0]!r}")
    return out


def test_the_run_folders_file_names_are_written_once():
    """Outside the tests and ``harness.run_folder`` (docstrings aside), no string names a run
    folder's file: each name is ``RunFolder``'s."""
    owner = _file_name_literals(ROOT / RUN_FOLDER)
    assert len(owner) == len(RUN_FILE_NAMES), owner  # each written there, once
    wrong = [line for p in _sources() if str(p.relative_to(ROOT)) != RUN_FOLDER
             for line in _file_name_literals(p)]  # fmt: skip
    assert not wrong, "run folder file names outside harness/run_folder.py:\n" + "\n".join(wrong)
