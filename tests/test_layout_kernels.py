"""The house rule "one copy of each equation", checked on the kernels themselves.

Every numba kernel of the planner and the flight is the one copy of its equation: the
reference path is the same function run interpreted (``NUMBA_DISABLE_JIT=1``, where ``njit``
returns the Python function itself), not a second implementation. This test imports every
kernel module twice, compiled here and interpreted in a fresh process, and checks that each
kernel is a numba dispatcher here and a plain function there, with the same code object: the
same file, the same first line, the same bytecode and constants.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
KERNEL_STAGES = ("contract", "planner", "flight")


def _kernel_modules() -> list[str]:
    out = []
    for stage in KERNEL_STAGES:
        for path in sorted((ROOT / stage).glob("*.py")):
            if "@njit" in path.read_text():
                out.append(f"{stage}.{path.stem}")
    return out


_FINGERPRINT = """
import hashlib, importlib, json, sys, types

def fingerprint(code):
    consts = [fingerprint(c) if isinstance(c, types.CodeType) else repr(c) for c in code.co_consts]
    text = repr((code.co_filename, code.co_firstlineno, code.co_code, consts, code.co_names))
    return hashlib.sha256(text.encode()).hexdigest()

def kernels(module, jit):
    m = importlib.import_module(module)
    out = {}
    for name, obj in vars(m).items():
        fn = getattr(obj, "py_func", None) if jit else obj
        if jit and fn is None:
            continue
        if not isinstance(fn, types.FunctionType) or fn.__module__ != module:
            continue
        out[name] = [type(obj).__name__, fingerprint(fn.__code__)]
    return out
"""


def _fingerprints(modules: list[str], jit: bool) -> dict:
    code = _FINGERPRINT + (
        "import numba\n"
        f"assert numba.config.DISABLE_JIT == {not jit}\n"
        f"print(json.dumps({{m: kernels(m, {jit}) for m in {modules!r}}}))\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "0" if jit else "1"}
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def test_there_are_kernels_to_check():
    modules = _kernel_modules()
    assert "planner.kernel" in modules and "flight.tick_kernel" in modules, modules


def test_the_reference_runs_the_kernels_own_functions():
    modules = _kernel_modules()
    compiled, interpreted = _fingerprints(modules, True), _fingerprints(modules, False)
    checked = 0
    for module in modules:
        for name, (kind, print_jit) in compiled[module].items():
            assert kind.endswith("Dispatcher"), f"{module}.{name} is a {kind}, not a kernel"
            got = interpreted[module].get(name)
            assert got is not None, f"{module}.{name}: no such function when interpreted"
            assert got[0] == "function", f"{module}.{name} interpreted is a {got[0]}"
            assert got[1] == print_jit, f"{module}.{name}: the reference runs other code"
            checked += 1
    assert checked >= 20, checked  # the planner's and the flight's kernels, not a handful


@pytest.mark.parametrize("module", ["planner.kernel", "flight.tick_kernel"])
def test_a_kernel_is_compiled_here(module):
    """In this process the JIT is on: the kernels are numba dispatchers, not Python."""
    import numba

    assert not numba.config.DISABLE_JIT
    m = importlib.import_module(module)
    assert any(hasattr(v, "py_func") for v in vars(m).values())


def _cached_kernel_modules() -> list[str]:
    return [m for m in _kernel_modules() if "@njit(cache=True" in _path(m).read_text()]


def _path(module: str) -> Path:
    return ROOT.joinpath(*module.split(".")).with_suffix(".py")


def _kernel_imports(module: str, kernels: set[str]) -> set[str]:
    """The kernel modules whose code ``module`` compiles in: those it imports, transitively."""
    from test_layout import _imports

    out, todo = set(), [module]
    while todo:
        for m in _imports(_path(todo.pop())):
            if m in kernels and m not in out and m != module:
                out.add(m)
                todo.append(m)
    return out


def test_the_cached_kernels_are_known():
    assert {"planner.kernel", "flight.loop_kernel"} <= set(_cached_kernel_modules())


@pytest.mark.parametrize("module", _cached_kernel_modules())
def test_a_cached_kernels_digest_covers_the_files_it_compiles_in(module):
    """numba keys a cached kernel on its own file; SOURCES_DIGEST there must change with every
    file whose kernels it compiles in, so that an edit of them recompiles: SOURCES names every
    kernel module it imports (transitively), and the digest is theirs
    (``bash scripts/kernel_digest.sh`` rewrites it)."""
    import hashlib

    m = importlib.import_module(module)
    needed = {
        str(_path(k).relative_to(ROOT)) for k in _kernel_imports(module, set(_kernel_modules()))
    }
    assert needed <= set(m.SOURCES), f"{module}.SOURCES lacks {sorted(needed - set(m.SOURCES))}"
    h = hashlib.sha256()
    for name in m.SOURCES:
        h.update((ROOT / name).read_bytes())
    assert m.SOURCES_DIGEST == h.hexdigest()[:16], f"run scripts/kernel_digest.sh ({module})"
