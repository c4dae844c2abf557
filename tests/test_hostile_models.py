"""Hostile quadrotor models: ``uavform plan`` and ``uavform run`` refuse them in the same way,
in one line naming ``[flight] quadrotor``, before any planning step and writing nothing.

The model check itself is ``mjcf.checks.check_model``, called from
``harness.inputs.load_scenario``; these cases are skipped until it exists.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_hostile import BASE, _no_work, _refused

from mjcf.quadrotor import ASSETS

pytest.importorskip("mjcf.checks", reason="the custom-model check is not merged yet")

__all__ = ["_no_work"]  # the autouse fixture that replaces the planner and the flight

OS4 = (ASSETS / "os4.xml").read_text()
FOURTH = '    <motor class="os4" name="rotor4" site="rotor4" gear="0 0 1 0 0 -0.0239616613"/>\n'
SECOND_BODY = (
    '    <body name="extra" pos="1 0 0"><freejoint/>'
    '<geom type="sphere" size="0.1" mass="0.1"/></body>\n  </worldbody>'
)
MODELS = {
    "not-xml": "this is not an MJCF file\n",
    "three-rotors": OS4.replace(FOURTH, "").replace(
        'ctrl="1.594125 1.594125 1.594125 1.594125"', 'ctrl="1.594125 1.594125 1.594125"'
    ),
    "two-free-bodies": OS4.replace("  </worldbody>", SECOND_BODY, 1),
    "missing-mesh": OS4.replace(
        "  <worldbody>",
        '  <asset><mesh name="hull" file="absent_hull.stl"/></asset>\n  <worldbody>',
        1,
    ).replace(
        '      <site name="imu"',
        '      <geom class="visual" type="mesh" mesh="hull"/>\n      <site name="imu"',
        1,
    ),
    "cannot-hover": OS4.replace('mass="0.65"', 'mass="2.0"'),  # thrust-to-weight 0.81 < 1.2
}


@pytest.mark.parametrize("command", ["plan", "run"])
@pytest.mark.parametrize("model", sorted(MODELS))
def test_a_bad_model_is_refused_before_planning(tmp_path: Path, capsys, command, model):
    d = tmp_path / "case"
    d.mkdir()
    (d / "quad.xml").write_text(MODELS[model])
    (d / "s.toml").write_text(BASE + '[flight]\nquadrotor = "quad.xml"\n')
    line = _refused(["-q", command, str(d / "s.toml"), "--out", str(d / "out")], capsys)
    assert line.startswith(f"{d}/s.toml: [flight] quadrotor: "), line
    assert "internal error" not in line
    assert sorted(p.name for p in d.iterdir()) == ["quad.xml", "s.toml"]
