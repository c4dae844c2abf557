"""Users' quadrotor models refused before planning, through the command line (exit 2)."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_plant import G, M, write_quad

from harness.cli import main
from harness.setup import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _scenario_with(tmp_path: Path, quad: Path) -> Path:
    text = (ROOT / "scenarios" / "small.toml").read_text()
    path = tmp_path / "small_user.toml"
    path.write_text(text + f'\n[flight]\nquadrotor = "{quad.name}"\n')
    return path


def test_thrust_to_weight_0_9_is_refused_before_planning_with_exit_2(tmp_path, capsys, monkeypatch):
    quad = write_quad(tmp_path, hi=0.9 * M * G / 4)
    scenario = _scenario_with(tmp_path, quad)

    def no_planning(*args, **kwargs):  # pragma: no cover - reaching it is the failure
        raise AssertionError("planned before refusing the model")

    monkeypatch.setattr("planner.api.plan", no_planning)
    code = main(["-q", "plan", str(scenario), "--out", str(tmp_path / "out")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "thrust-to-weight 0.9 at full command" in err and "[flight] quadrotor" in err
    assert str(scenario) in err and str(quad) in err
    assert not (tmp_path / "out" / "plan.npz").exists()


def test_a_model_that_hovers_with_margin_loads(tmp_path):
    quad = write_quad(tmp_path)  # 4 x 4 N for 6.4 N: thrust-to-weight 2.5
    scenario = load_scenario(_scenario_with(tmp_path, quad))
    assert scenario.flight.quadrotor == quad.name


@pytest.mark.parametrize("name", ["simple", "complex", "small", "trap", "simple_wind"])
def test_shipped_scenarios_pass_the_model_checks(name):
    assert load_scenario(ROOT / "scenarios" / f"{name}.toml").flight.plant == "realistic"
