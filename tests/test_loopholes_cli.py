"""The scores' loopholes closed, through ``uavform fly`` on CSV plans a user could bring.

- A plan that stops short of its target and sits there is said to have stalled: ``stalled_at``
  at the time progress ended, the console's first line says so, the run exits 1.
- A plan whose positions kink at 16 m/s^2 under a saved ``a`` clipped to 10 fails
  ``planned_a_vertical_max`` (judged on the curve the flight follows) and is flagged
  inconsistent in metrics.json, the console and the report.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from io_runs import SMALL

from contract.scenario import read_scenario
from harness.cli import main
from harness.plan_files import rigid_slots

STOP = 100.0  # s, the leader's smooth stop
END = 250.0  # s, the plan's end: 150 s sitting short of the target


def _write(path, t, p, a=None):
    """A CSV plan of positions (U, N, 3) (and accelerations) at times t."""
    names = [u.name for u in read_scenario(SMALL).uav]
    cols = "uav,t,x,y,z" + (",ax,ay,az" if a is not None else "")
    rows = [cols]
    for i, name in enumerate(names):
        for k, tk in enumerate(t):
            vals = [tk, *p[i, k]] + ([] if a is None else list(a[i, k]))
            rows.append(",".join([name, *(repr(float(x)) for x in vals)]))
    path.write_text("\n".join(rows) + "\n")
    return path


def _stopping_plan(path):
    """The leader 400 m toward the target by a smoothstep over STOP s, then still to END; the
    wingmen from their starts onto their rigid slots in 30 s, then on them."""
    s = read_scenario(SMALL)
    t = np.arange(0.0, END + 1e-9, 0.5)
    x = np.clip(t / STOP, 0.0, 1.0)
    ramp, rate = 3 * x**2 - 2 * x**3, np.where(t < STOP, 6 * x * (1 - x) / STOP, 0.0)
    start, goal = np.asarray(s.uav[0].start), np.asarray(s.target.position)
    unit = (goal - start) / np.linalg.norm(goal - start)
    lead = start + 400.0 * ramp[:, None] * unit
    v = 400.0 * rate[:, None] * unit
    slots = rigid_slots(s, lead, v)[1:]
    join = np.clip(t / 30.0, 0.0, 1.0)  # the wingmen close on their slots over 30 s
    join = (3 * join**2 - 2 * join**3)[None, :, None]
    starts = np.array([u.start for u in s.uav[1:]], float)[:, None]
    wing = starts + (slots - starts) * join
    return _write(path, t, np.concatenate([lead[None], wing])), 400.0 * (1 - ramp)


def test_a_plan_that_stops_short_stalls_where_progress_ends(tmp_path, capsys):
    csv, left = _stopping_plan(tmp_path / "stop.csv")
    out = tmp_path / "f"
    code = main(["-q", "fly", str(SMALL), "--plan", str(csv), "--out", str(out)])
    lines = capsys.readouterr().out.splitlines()
    assert code == 1
    metrics = json.loads((out / "metrics.json").read_text())
    stall = metrics["stalled_at"]
    # the first sample from which the leader's remaining way shrinks by under 1 m (the arrival
    # tolerance) over the next 60 s: the smoothstep's last metres
    t = np.arange(0.0, END + 1e-9, 0.5)
    gain = left - np.interp(t + 60.0, t, left)
    want = t[np.argmax((gain < 1.0) & (t + 60.0 <= END))]
    assert stall["time"] == pytest.approx(want, abs=0.51)
    assert stall["duration"] == pytest.approx(END - stall["time"], abs=0.51)
    row = next(b for b in metrics["bounds"] if b["name"] == "stalled")
    assert not row["pass"] and row["kind"] == "progress"
    assert lines[0].startswith("STALL: the plan made no progress")


def test_a_kink_under_a_clipped_acceleration_fails_and_is_flagged(tmp_path, capsys):
    s = read_scenario(SMALL)
    t = np.round(np.arange(0.0, 20.0 + 1e-9, 0.1), 10)
    acc = np.where((t >= 5.0) & (t < 5.2), 16.0, np.where((t >= 5.2) & (t < 5.4), -16.0, 0.0))
    v = np.concatenate([[0.0], np.cumsum(acc[:-1] * 0.1)])
    z = np.concatenate([[0.0], np.cumsum(v[:-1] * 0.1 + 0.5 * acc[:-1] * 0.01)])
    starts = np.array([u.start for u in s.uav], float)
    p = np.repeat(starts[:, None], t.size, axis=1)
    p[..., 2] += z
    a = np.zeros_like(p)
    a[..., 2] = np.clip(acc, -10.0, 10.0)  # the saved a hides the kink
    vel = np.zeros_like(p)
    vel[..., 2] = v
    rows = ["uav,t,x,y,z,vx,vy,vz,ax,ay,az"]
    for i, u in enumerate(s.uav):
        for k, tk in enumerate(t):
            vals = [tk, *p[i, k], *vel[i, k], *a[i, k]]
            rows.append(",".join([u.name, *(repr(float(x)) for x in vals)]))
    (tmp_path / "kink.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "f"
    code = main(["-q", "fly", str(SMALL), "--plan", str(tmp_path / "kink.csv"), "--out", str(out)])
    console = capsys.readouterr().out
    assert code == 1
    metrics = json.loads((out / "metrics.json").read_text())
    row = next(b for b in metrics["bounds"] if b["name"] == "planned_a_vertical_max")
    assert row["value"] == pytest.approx(16.0, rel=1e-6) and not row["pass"]
    flag = metrics["plan_consistency_error"]
    assert not flag["consistent"] and flag["acceleration"] == pytest.approx(6.0, rel=1e-6)
    assert "PLAN INCONSISTENT" in console
    assert main(["-q", "render", str(out), "--no-video"]) == 0
    assert "**inconsistent**" in (out / "report.md").read_text()
