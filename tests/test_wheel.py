"""An installed wheel works: built from this tree, installed into a fresh virtual environment
(the dependencies seen through this environment's site-packages, the project itself only
from the wheel), then ``uavform run scenarios/small.toml --no-video`` and ``uavform bench
--help`` from it, and ``uavform bench`` saying that the benchmarks ship with the source only.
"""

from __future__ import annotations

import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         "-w", str(tmp / "dist"), str(ROOT)],
        check=True, capture_output=True,
    )  # fmt: skip
    (wheel,) = (tmp / "dist").glob("uavform-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    purelib = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    # The dependencies: this environment's site-packages as a plain path (its own .pth files,
    # the editable install of this tree among them, are not read from there).
    deps = [sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    Path(purelib, "deps.pth").write_text("\n".join(dict.fromkeys(deps)) + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", purelib,
         str(wheel)],
        check=True, capture_output=True,
    )  # fmt: skip
    Path(venv / "bin" / "uavform").write_text(
        f"#!{py}\nimport sys\nfrom harness.cli import main\nsys.exit(main())\n"
    )
    (venv / "bin" / "uavform").chmod(0o755)
    return venv


def _run(venv: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(venv / "bin" / "uavform"), *args], cwd=cwd, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip


def test_the_wheel_holds_the_package_not_this_tree(wheel_env, tmp_path):
    py = wheel_env / "bin" / "python"
    where = subprocess.run(
        [str(py), "-c", "import harness, mjcf.assets, flight; print(harness.__file__)"],
        cwd=tmp_path, check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    assert str(wheel_env) in where and str(ROOT) not in where


def test_run_small_from_the_wheel(wheel_env, tmp_path):
    small = tmp_path / "small.toml"
    small.write_text((ROOT / "scenarios" / "small.toml").read_text())
    r = _run(wheel_env, "-q", "run", str(small), "--no-video", "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    for name in ("plan.npz", "flight.npz", "metrics.json", "report.md"):
        assert (tmp_path / "out" / name).is_file()


def test_bench_from_the_wheel_says_it_ships_with_the_source(wheel_env, tmp_path):
    r = _run(wheel_env, "bench", "--help", cwd=tmp_path)
    assert r.returncode == 0 and "usage: uavform bench" in r.stdout
    r = _run(wheel_env, "bench", "--quick", cwd=tmp_path)
    assert r.returncode == 2
    assert "the benchmarks ship with the source only" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
