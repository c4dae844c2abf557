"""A table of hostile inputs (DEMs, models, names, plan files, run folders), each with the exact
one line it must give: exit 2, nothing planned, nothing flown, no file written.

Every case runs ``harness.cli.main`` in-process with the planner and the flight replaced by
sentinels (a refusal must come before either). ``{d}`` in a message is the case's folder.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
import pytest

import flight.loop
import planner.api
from harness.cli import main
from harness.setup import load_scenario

BASE = textwrap.dedent(
    """
    name = "t"
    [world]
    x = [0.0, 2000.0]
    y = [0.0, 2000.0]
    z = [0.0, 800.0]
    [terrain]
    kind = "flat"
    [[uav]]
    name = "lead"
    start = [100.0, 100.0, 300.0]
    [[uav]]
    name = "w1"
    start = [150.0, 100.0, 300.0]
    [target]
    position = [1800.0, 1800.0, 400.0]
    """
)
DEM = BASE.replace('kind = "flat"', 'kind = "file"\npath = "dem.npy"')


class Reached(BaseException):
    """The planner or the flight was called: the input was not refused up front."""


@pytest.fixture(autouse=True)
def _no_work(monkeypatch):
    def stop(*args, **kwargs):
        raise Reached

    monkeypatch.setattr(planner.api, "plan", stop)
    monkeypatch.setattr(flight.loop, "fly", stop)


def _npy(arr, **kw):
    return lambda d: np.save(d / "dem.npy", arr, **kw)


def _raw(data: bytes, name: str = "dem.npy"):
    return lambda d: (d / name).write_bytes(data)


def _fifo(name: str):
    return lambda d: os.mkfifo(d / name)


def _header(shape, descr="<f8"):
    def make(d):
        with open(d / "dem.npy", "wb") as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": descr, "fortran_order": False, "shape": shape}
            )

    return make


def _truncated(d):
    np.save(d / "dem.npy", np.ones((50, 50)))
    with open(d / "dem.npy", "r+b") as fh:
        fh.truncate(200)


REAL = "heights must be real numbers (float or integer)"
FRAME = "a local frame reaches at most 1e7 m, a quarter of the Earth's circumference"
UAV_NAME = "is not a UAV name: a letter, then up to 31 letters, digits, '_' or '-'"
# (id, scenario text, set-up of the case folder, the exact message after "uavform: error: ")
SCENARIO_CASES = [
    (
        "dem-complex",
        DEM,
        _npy(np.ones((9, 9), complex)),
        f"{{d}}/s.toml: [terrain] path: '{{d}}/dem.npy' holds complex128 values: {REAL}",
    ),
    (
        "dem-timedelta",
        DEM,
        _npy(np.ones((9, 9), "m8[D]")),
        f"{{d}}/s.toml: [terrain] path: '{{d}}/dem.npy' holds timedelta64[D] values: {REAL}",
    ),
    (
        "dem-bool",
        DEM,
        _npy(np.ones((9, 9), bool)),
        f"{{d}}/s.toml: [terrain] path: '{{d}}/dem.npy' holds bool values: {REAL}",
    ),
    (
        "dem-pickle",
        DEM,
        _npy(np.array([[1, None], [2, 3]], object), allow_pickle=True),
        "{d}/s.toml: [terrain] path: '{d}/dem.npy' holds Python objects, not heights "
        "(uavform never loads pickled data)",
    ),
    (
        "dem-garbage",
        DEM,
        _raw(b"garbage" * 50),
        "{d}/s.toml: [terrain] path: '{d}/dem.npy' is not a .npy array (no valid NumPy header)",
    ),
    (
        "dem-3d",
        DEM,
        _npy(np.ones((3, 3, 3))),
        "{d}/s.toml: [terrain] path: '{d}/dem.npy' must hold a 2-D array of at least 2 x 2 "
        "heights (its shape is (3, 3, 3))",
    ),
    (
        "dem-huge-header",
        DEM,
        _header((100000, 100000)),
        "{d}/s.toml: [terrain] path: '{d}/dem.npy' declares 100000 x 100000 = 1e+10 heights, "
        "above the cap of 1.6e+07 (raise [caps] terrain_cells to load it on purpose)",
    ),
    (
        "dem-truncated",
        DEM,
        _truncated,
        "{d}/s.toml: [terrain] path: '{d}/dem.npy' is truncated: its header declares 20000 "
        "bytes of data, the file holds 72",
    ),
    (
        "dem-fifo",
        DEM,
        _fifo("dem.npy"),
        "{d}/s.toml: [terrain] path: '{d}/dem.npy' is not a regular file (a device, FIFO or "
        "socket)",
    ),
    (
        "dem-device",
        BASE.replace('kind = "flat"', 'kind = "file"\npath = "/dev/zero"'),
        None,
        "{d}/s.toml: [terrain] path: '/dev/zero' is not a regular file (a device, FIFO or socket)",
    ),
    (
        "dem-folder",
        DEM,
        lambda d: (d / "dem.npy").mkdir(),
        "{d}/s.toml: [terrain] path: '{d}/dem.npy' is a folder, not a file",
    ),
    ("dem-missing", DEM, None, "{d}/s.toml: [terrain] path: no such file '{d}/dem.npy'"),
    (
        "model-missing",
        BASE + '[flight]\nquadrotor = "quad.xml"\n',
        None,
        "{d}/s.toml: [flight] quadrotor: no such file '{d}/quad.xml'",
    ),
    (
        "model-device",
        BASE + '[flight]\nquadrotor = "/dev/zero"\n',
        None,
        "{d}/s.toml: [flight] quadrotor: '/dev/zero' is not a regular file (a device, FIFO or "
        "socket)",
    ),
    (
        "model-fifo",
        BASE + '[flight]\nquadrotor = "quad.xml"\n',
        _fifo("quad.xml"),
        "{d}/s.toml: [flight] quadrotor: '{d}/quad.xml' is not a regular file (a device, FIFO or "
        "socket)",
    ),
    (
        "name-dollar",
        BASE.replace('"w1"', '"w$1"'),
        None,
        f"{{d}}/s.toml: [[uav]] #2 name: 'w$1' {UAV_NAME}",
    ),
    (
        "name-nul",
        BASE.replace('"w1"', '"w\\u0000"'),
        None,
        f"{{d}}/s.toml: [[uav]] #2 name: 'w\\x00' {UAV_NAME}",
    ),
    (
        "name-pipe",
        BASE.replace('"w1"', '"a|b"'),
        None,
        f"{{d}}/s.toml: [[uav]] #2 name: 'a|b' {UAV_NAME}",
    ),
    (
        "name-newline",
        BASE.replace('"w1"', '"a\\nb"'),
        None,
        f"{{d}}/s.toml: [[uav]] #2 name: 'a\\nb' {UAV_NAME}",
    ),
    (
        "name-too-long",
        BASE.replace('"w1"', '"' + "w" * 33 + '"'),
        None,
        f"{{d}}/s.toml: [[uav]] #2 name: '{'w' * 33}' {UAV_NAME}",
    ),
    (
        "scenario-name-newline",
        BASE.replace('name = "t"', 'name = "a\\nb"'),
        None,
        "{d}/s.toml: name: must not hold control characters (newline, tab, NUL ...)",
    ),
    (
        "rates",
        BASE + "[flight]\nphysics_dt = 0.003\n",
        None,
        "{d}/s.toml: [flight] control_dt: must be a whole multiple of physics_dt "
        "(0.01 / 0.003 = 3.33333)",
    ),
    (
        "log-rate",
        BASE + "[flight]\nlog_dt = 0.015\n",
        None,
        "{d}/s.toml: [flight] log_dt: must be a whole multiple of control_dt (0.015 / 0.01 = 1.5)",
    ),
    (
        "target-at-start",
        BASE.replace("[1800.0, 1800.0, 400.0]", "[100.0, 100.0, 300.5]"),
        None,
        "{d}/s.toml: [target] position: is 0.5 m from the leader's start, within arrive_tol = "
        "1 m: there is nothing to plan",
    ),
    (
        "slots-inside-separation",
        BASE + '[formation]\nshape = "custom"\nslots = [[-5.0, 0.0, 0.0]]\n',
        None,
        "{d}/s.toml: [formation] slots: slot 1 is 5 m from the leader, inside the separation of "
        "20 m ([limits] separation)",
    ),
    (
        "slots-far",
        BASE + '[formation]\nshape = "custom"\nslots = [[-5e6, 0.0, 0.0]]\n',
        None,
        "{d}/s.toml: [formation] slots: slot 1 is 5e+06 m from the leader, farther than the "
        "[world] box's diagonal (2.94e+03 m)",
    ),
    (
        "slots-1e300",
        BASE + '[formation]\nshape = "custom"\nslots = [[-1e300, 0.0, 0.0]]\n',
        None,
        "{d}/s.toml: [formation] slots[0][0]: -1e+300 m is outside the physical range -1e7 <= "
        f"slots[0][0] <= 1e7 m ({FRAME})",
    ),
    (
        "zone-1e300",
        BASE + '[[zones]]\nkind = "radar"\ncenter = [1e300, 1e300]\nradius = 1e300\n',
        None,
        "{d}/s.toml: [[zones]] #1 center[0]: 1e+300 m is outside the physical range -1e7 <= "
        f"center[0] <= 1e7 m ({FRAME})",
    ),
    (
        "needle-peak",
        BASE.replace(
            'kind = "flat"',
            'kind = "peaks"\npeaks = [{x = 100, y = 100, height = 100, sigma = 1e-300}]',
        ),
        None,
        "{d}/s.toml: [terrain]: the terrain cannot be built: z must be finite",
    ),
    (
        "many-uavs",
        BASE
        + "".join(
            f'[[uav]]\nname = "x{i}"\nstart = [{200 + 30 * (i % 50)}.0, {200 + 30 * (i // 50)}.0, '
            "300.0]\n"
            for i in range(100)
        ),
        None,
        "{d}/s.toml: [[uav]]: the number of UAVs is 102, above the cap of 64 (raise [caps] uavs "
        "to run it on purpose)",
    ),
    (
        "huge-world",
        BASE.replace("[0.0, 2000.0]", "[0.0, 1e7]"),
        None,
        "{d}/s.toml: [terrain] resolution: the terrain grid over the box (nodes) is 1.6e+11, above "
        "the cap of 1.6e+07 (raise [caps] terrain_cells to run it on purpose)",
    ),
    (
        "tiny-dt",
        BASE + "[planner]\ndt = 1e-9\n",
        None,
        "{d}/s.toml: [planner] dt: t_max / dt x 2 UAVs (planner steps, at most) is 8e+12, above "
        "the cap of 5e+07 (raise [caps] plan_steps to run it on purpose)",
    ),
    (  # the longest t_max of its range, planned finely: the caps' business, not the range's
        "long-horizon",
        BASE + "[planner]\nt_max = 1e6\ndt = 0.01\n",
        None,
        "{d}/s.toml: [planner] t_max: t_max / dt x 2 UAVs (planner steps, at most) is 2e+08, above "
        "the cap of 5e+07 (raise [caps] plan_steps to run it on purpose)",
    ),
    (
        "long-riccati-horizon",
        BASE + "[planner]\nhorizon = 1e6\n",
        None,
        "{d}/s.toml: [planner] horizon: horizon / dt (steps of the Riccati recursion) is 1e+07, "
        "above the cap of 1e+06 (raise [caps] riccati_steps to run it on purpose)",
    ),
    (
        "negative-seed",
        BASE.replace('name = "t"', 'name = "t"\nseed = -1'),
        None,
        "{d}/s.toml: seed: -1 is outside the physical range 0 <= seed <= 9007199254740992 (an "
        "integer every JSON reader holds exactly)",
    ),
    (
        "nested-toml",
        BASE + "deep = " + "[" * 5000 + "]" * 5000 + "\n",
        None,
        "{d}/s.toml: not valid TOML: nested too deeply",
    ),
]


def _case_dir(tmp_path: Path, text: str | None, setup) -> Path:
    d = tmp_path / "case"
    d.mkdir()
    if text is not None:
        (d / "s.toml").write_text(text)
    if setup is not None:
        setup(d)
    return d


def _refused(argv: list[str], capsys) -> str:
    try:
        code = main(argv)
    except Reached:
        pytest.fail("planned or flown instead of refused")
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1, err
    return err.strip().removeprefix("uavform: error: ")


@pytest.mark.parametrize("command", ["plan", "run"])
@pytest.mark.parametrize(
    "text, setup, message", [c[1:] for c in SCENARIO_CASES], ids=[c[0] for c in SCENARIO_CASES]
)
def test_hostile_scenarios(tmp_path, capsys, command, text, setup, message):
    d = _case_dir(tmp_path, text, setup)
    before = sorted(p.name for p in d.iterdir())
    assert _refused(["-q", command, str(d / "s.toml"), "--out", str(d / "out")], capsys) == (
        message.format(d=d)
    )
    assert sorted(p.name for p in d.iterdir()) == before  # nothing written


def test_a_bom_is_accepted(tmp_path, capsys):
    d = _case_dir(tmp_path, None, None)
    (d / "s.toml").write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    assert load_scenario(d / "s.toml").names == ("lead", "w1")
