"""Hostile plan files and run folders (the second half of ``test_hostile.py``'s table): each
with the exact one line it must give, exit 2, nothing flown, nothing written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_hostile import BASE, _case_dir, _fifo, _no_work, _raw, _refused

from contract.digest import plan_digest
from harness.cli import main
from harness.setup import load_scenario
from planner.api import Plan

__all__ = ["_no_work"]  # the autouse fixture that replaces the planner and the flight


def _saved_plan(d: Path, scenario, name: str = "plan.npz", dt=0.1, p0=0.0) -> Path:
    n, u = 5, len(scenario.uav)
    zeros = np.zeros((u, n, 3))
    Plan(
        t=np.arange(n) * dt,
        names=scenario.names,
        p=zeros + p0,
        v=zeros,
        a=zeros,
        target=zeros,
        influence=np.zeros((u, n), bool),
        formed_time=np.zeros(u),
        reached=True,
        digest=plan_digest(scenario),
    ).save(d / name)
    return d / name


def _other(d: Path, text: str, name: str = "other.toml"):
    (d / name).write_text(text)
    return load_scenario(d / name)


PLAN_CASES = [
    (
        "plan-not-finite",
        lambda d: _saved_plan(d, load_scenario(d / "s.toml"), p0=np.nan),
        "{d}/plan.npz: --plan: not a plan.npz (plan.p holds non-finite values)",
    ),
    (
        "plan-of-1e9-s",
        lambda d: _saved_plan(d, load_scenario(d / "s.toml"), dt=2.5e8),
        "{d}/plan.npz: --plan: it spans 1e+09 s: 1e+12 physics steps x UAVs to fly, above the cap "
        "of 2e+09 (raise [caps] flight_steps to fly it on purpose)",
    ),
    (
        "plan-other-starts",
        lambda d: _saved_plan(d, _other(d, BASE.replace("150.0, 100.0", "160.0, 100.0"))),
        "{d}/plan.npz: --plan: was planned for another scenario: its [[uav]] differs from "
        "{d}/s.toml's (plan this scenario again with uavform plan)",
    ),
    (
        "plan-other-terrain",
        lambda d: _saved_plan(
            d, _other(d, BASE.replace('kind = "flat"', 'kind = "flat"\nbase = -20.0'))
        ),
        "{d}/plan.npz: --plan: was planned for another scenario: its [terrain] differs from "
        "{d}/s.toml's (plan this scenario again with uavform plan)",
    ),
    (
        "plan-garbage",
        _raw(b"not a zip" * 10, "plan.npz"),
        "{d}/plan.npz: --plan: not a plan.npz (not a NumPy .npz archive)",
    ),
    (
        "plan-pickle",
        lambda d: np.savez(
            d / "plan.npz",
            **{k: np.zeros(2) for k in ("t", "p", "v", "a", "target", "influence")},
            names=np.array([None, None], object),
            formed_time=np.zeros(2),
            reached=np.array(True),
        ),
        "{d}/plan.npz: --plan: not a plan.npz (it holds Python objects, which uavform never loads)",
    ),
    (
        "plan-missing-keys",
        lambda d: np.savez(d / "plan.npz", t=np.arange(3.0)),
        "{d}/plan.npz: --plan: not a plan.npz ({d}/plan.npz: not a plan file, missing names, p, v, "
        "a, target, influence, formed_time, reached)",
    ),
    ("plan-fifo", _fifo("plan.npz"), "{d}/plan.npz: --plan: is not a regular file"),
    ("plan-missing", None, "{d}/plan.npz: --plan: no such file"),
]


@pytest.mark.parametrize(
    "setup, message", [c[1:] for c in PLAN_CASES], ids=[c[0] for c in PLAN_CASES]
)
def test_hostile_plan_files(tmp_path, capsys, setup, message):
    d = _case_dir(tmp_path, BASE, setup)
    before = sorted(p.name for p in d.iterdir())
    argv = ["-q", "fly", str(d / "s.toml"), "--plan", str(d / "plan.npz"), "--out", str(d / "o")]
    assert _refused(argv, capsys) == message.format(d=d)
    assert sorted(p.name for p in d.iterdir()) == before


def test_hostile_run_folders(tmp_path, capsys):
    d = _case_dir(tmp_path, BASE, None)
    s = load_scenario(d / "s.toml")
    assert _refused(["render", str(d / "absent")], capsys) == (
        f"{d}/absent: not a run folder (no such folder)"
    )
    run = d / "run"
    run.mkdir()
    assert _refused(["render", str(run)], capsys) == (
        f"{run}: not a finished run (missing scenario.json, plan.npz, flight.npz, metrics.json)"
    )
    # A run folder whose plan is another scenario's: scenario.json of s, plan of "other".
    from harness.run_folder import RunFolder
    from harness.setup import load_setup

    RunFolder(run).write_world(load_setup(s, airframe=False))
    _saved_plan(run, _other(d, BASE.replace("1800.0, 1800.0", "1700.0, 1800.0")))
    (run / "flight.npz").write_bytes(b"")
    (run / "metrics.json").write_text('{"bounds": []}')
    assert _refused(["render", str(run)], capsys) == (
        f"{run}/plan.npz: was planned for another scenario: its [target] differs from "
        f"{run}/scenario.json's (plan this scenario again with uavform plan)"
    )
    # Flying another scenario into that folder would mix its files with this one's.
    other = d / "b.toml"
    other.write_text(BASE.replace("[terrain]", "[bounds]\ntracking_error_max = 1.0\n[terrain]"))
    _saved_plan(d, load_scenario(other), "b.npz")
    assert _refused(["fly", str(other), "--plan", str(d / "b.npz"), "--out", str(run)], capsys) == (
        f"{run}/scenario.json: the folder holds another scenario (bounds differs from {other}'s); "
        "fly it into another --out"
    )
    assert (
        _refused(
            ["campaign", str(d / "s.toml"), "--runs", "2", "--resume", "--out", str(run)], capsys
        )
        == f"{run}: --out: holds a uavform run (flight.npz), not a campaign; --resume refused"
    )
    junk = d / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("mine")
    assert (
        _refused(
            ["campaign", str(d / "s.toml"), "--runs", "2", "--resume", "--out", str(junk)], capsys
        )
        == f"{junk}: --out: is not a campaign folder (no runs.csv); --resume refused"
    )
    assert _refused(["campaign", str(d / "s.toml"), "--runs", "1000000000"], capsys) == (
        f"{d}/s.toml: --runs: 1000000000 runs is above the cap of 100000 (raise [caps] runs to run "
        "it on purpose)"
    )
    assert _refused(
        ["run", str(d / "s.toml"), "--video-seconds", "5000", "--out", str(d / "v")], capsys
    ) == (
        f"{d}/s.toml: --video-fps: --video-seconds x --video-fps (frames) is 1.2e+05, above the "
        "cap of 1e+05 (raise [caps] frames to run it on purpose)"
    )
    # Output folders: a file, a path under a file, an earlier run.
    assert _refused(["plan", str(d / "s.toml"), "--out", str(d / "s.toml")], capsys) == (
        f"{d}/s.toml: exists and is not a folder"
    )
    assert _refused(["plan", str(d / "s.toml"), "--out", str(d / "s.toml" / "x")], capsys) == (
        f"{d}/s.toml/x: {d}/s.toml is a file, not a folder"
    )
    assert _refused(["run", str(d / "s.toml"), "--out", str(junk)], capsys) == (
        f"{junk}: already holds an earlier run; choose another --out (or leave it out for a "
        "fresh folder)"
    )
    assert not (d / "v").exists() and sorted(p.name for p in junk.iterdir()) == ["notes.txt"]


def test_bench_out_is_checked_before_the_benchmark(tmp_path, capsys, monkeypatch):
    import harness.bench

    monkeypatch.setattr(harness.bench, "run_bench", lambda **kw: pytest.fail("benchmark ran"))
    assert _refused(["bench", "--out", str(tmp_path)], capsys) == (
        f"{tmp_path}: --out: is a folder; give a file name"
    )
    assert _refused(["bench", "--out", str(tmp_path / "no" / "b.json")], capsys) == (
        f"{tmp_path}/no/b.json: --out: no such folder '{tmp_path}/no'"
    )


def test_usage_errors_are_one_line(capsys):
    assert main(["campaign", "x.toml", "--runs", "many"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "uavform: error: argument --runs: expected a whole number, got 'many' (see uavform "
        "campaign --help)\n"
    )


def test_special_scenario_files(tmp_path, capsys):
    import os

    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    assert _refused(["plan", str(fifo)], capsys) == (
        f"{fifo}: is not a regular file (a device, FIFO or socket)"
    )
    assert _refused(["plan", "/dev/zero"], capsys) == (
        "/dev/zero: is not a regular file (a device, FIFO or socket)"
    )
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(17 * 1024 * 1024)
    assert _refused(["plan", str(big)], capsys) == (
        f"{big}: is 17825792 bytes, larger than the 16777216 bytes allowed"
    )
    camp = tmp_path / "camp"
    camp.mkdir()
    (camp / "runs.csv").write_text("index\n")
    (camp / "scenario.json").write_text("{broken")
    (tmp_path / "ok.toml").write_text(BASE)
    argv = ["campaign", str(tmp_path / "ok.toml"), "--runs", "2", "--resume", "--out", str(camp)]
    assert _refused(argv, capsys) == (
        f"{camp}/scenario.json: not valid JSON: not a campaign's scenario.json; --resume refused"
    )
