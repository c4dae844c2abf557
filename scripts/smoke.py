"""The smoke set on the newest releases: does a new MuJoCo, numba or numpy still plan, fly and
render? Not a verdict (the locked suite decides); each check runs in its own process, so a
release that crashes shows up as a named check ended by a signal, never as a dead run.

    python scripts/smoke.py                  # builds .venv-newest: the newest releases, bounds ignored
    python scripts/smoke.py --python .venv/bin/python   # the same checks on an existing environment
    python scripts/smoke.py --pin mujoco==4.1.0         # the newest releases but this one

Prints one line a check (ok, FAILS with its exit code, or KILLED by its signal, with the tail of
its output) and one summary line; exits 0 unless the environment could not be built (2).
Standard library only.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHECKS_PYTEST = [
    "tests/test_flight_nonfinite.py",
    "tests/test_flight_mj_step.py::test_the_same_warnings_are_counted",
    "tests/test_render.py::test_overview_shows_the_terrain_below_an_empty_sky",
]
TIMEOUT = 900  # s, one check


def unbounded(requirements: list[str]) -> list[str]:
    """The requirements' names and extras with every version bound dropped (markers kept)."""
    out = []
    for req in requirements:
        spec, _, marker = req.partition(";")
        name = re.match(r"\s*([A-Za-z0-9_.\-]+(\[[^\]]*\])?)", spec).group(1)
        out.append(name + (f";{marker}" if marker else ""))
    return out


def project_requirements(extra: str = "test") -> list[str]:
    """The project's dependencies and those of ``extra``, the project's own extras it names
    (``uavform[export]``) expanded: the project is not on the package index."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras, out, todo = meta["optional-dependencies"], list(meta["dependencies"]), [extra]
    while todo:
        for req in extras[todo.pop()]:
            own = re.fullmatch(rf"\s*{meta['name']}\[([^\]]*)\]\s*", req)
            if own:
                todo += [e.strip() for e in own.group(1).split(",")]
            else:
                out.append(req)
    return out


def build(venv: Path, pins: list[str]) -> Path:
    """A fresh virtual environment with the project and the newest releases of what it needs."""
    reqs = unbounded(project_requirements())
    pinned = {re.split(r"[=<>!~ ]", p, maxsplit=1)[0].lower() for p in pins}
    reqs = [r for r in reqs if re.split(r"[\[;]", r)[0].lower() not in pinned] + pins
    print(f"smoke: building {venv} with the newest releases", flush=True)
    _quiet([sys.executable, "-m", "venv", "--clear", str(venv)])
    py = venv / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    _quiet([*pip, "--upgrade", "pip", "setuptools>=77"])
    _quiet([*pip, *reqs])
    _quiet([*pip, "--no-deps", "--no-build-isolation", "-e", str(ROOT)])
    return py


def _quiet(cmd: list[str]) -> None:
    """Run a setup step, its output shown only when it fails."""
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        for line in (r.stdout + r.stderr).splitlines()[-20:]:
            print(f"  | {line}", file=sys.stderr)
        raise subprocess.CalledProcessError(r.returncode, cmd)


def versions(py: str) -> str:
    code = (
        "import importlib.metadata as m\n"
        "print(', '.join(f'{n} {m.version(n)}' for n in ('mujoco', 'numba', 'numpy', 'scipy')))"
    )
    return subprocess.run([py, "-c", code], capture_output=True, text=True).stdout.strip()


def collect(py: str, env: dict) -> list[str]:
    """The pytest node ids of CHECKS_PYTEST, one per test (a file expands to its tests)."""
    ids = []
    for check in CHECKS_PYTEST:
        if "::" in check:
            ids.append(check)
            continue
        r = subprocess.run(
            [py, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", check],
            capture_output=True, text=True, cwd=ROOT, env=env,
        )  # fmt: skip
        found = [line for line in r.stdout.splitlines() if line.startswith(check + "::")]
        ids.extend(found or [check])
    return ids


def run_check(name: str, cmd: list[str], env: dict) -> bool:
    with tempfile.TemporaryFile("w+") as log:
        try:
            code = subprocess.run(
                cmd, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, env=env, timeout=TIMEOUT
            ).returncode
        except subprocess.TimeoutExpired:
            code = None
        log.seek(0)
        tail = log.read().splitlines()[-12:]
    if code == 0:
        print(f"smoke: {name}: ok", flush=True)
        return True
    if code is None:
        why = f"TIMED OUT after {TIMEOUT} s"
    elif code < 0:
        why = f"KILLED by {signal.Signals(-code).name}"
    else:
        why = f"FAILS (exit {code})"
    print(f"smoke: {name}: {why}", flush=True)
    for line in tail:  # indented: never a runner's closing line of this script's own
        print(f"  | {line}", flush=True)
    return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python", help="run the checks with this interpreter (no environment built)")
    ap.add_argument(
        "--pin", action="append", default=[], help="a requirement to hold, e.g. mujoco==4.1.0"
    )
    ap.add_argument("--venv", default=str(ROOT / ".venv-newest"))
    args = ap.parse_args(argv)
    py = args.python
    if py is None:
        try:
            py = str(build(Path(args.venv), args.pin))
        except subprocess.CalledProcessError as e:
            print(f"smoke: could not build {args.venv}: {e}", file=sys.stderr)
            return 2
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    print(f"smoke: {versions(py)}", flush=True)
    good = total = 0
    with tempfile.TemporaryDirectory() as tmp:
        run = [str(Path(py).parent / "uavform"), "-q", "run", "scenarios/small.toml", "--no-video",
               "--out", str(Path(tmp) / "small")]  # fmt: skip
        checks = [("uavform run scenarios/small.toml --no-video", run)]
        for node in collect(py, env):
            checks.append((node, [py, "-m", "pytest", "-q", "-p", "no:cacheprovider", node]))
        for name, cmd in checks:
            total += 1
            good += run_check(name, cmd, env)
    print(f"smoke ({versions(py)}): {good} of {total} checks ok (not a verdict)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
