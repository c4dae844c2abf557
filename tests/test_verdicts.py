"""Verdicts people read: the console's bounds table and report.md give values to 4 significant
digits, "never formed" for a wingman that never formed, the reason beside every FAIL, and no
Python reprs."""

from __future__ import annotations

import re

from harness.bounds import _lower, _upper, format_value, row_values


def test_values_are_rounded_for_people():
    assert format_value(130.20000000000002) == "130.2"
    assert format_value(5.858e-05) == "5.858e-05"
    assert format_value(10.0) == "10" and format_value(3) == "3"
    assert format_value(None) == "none" and format_value(True) == "yes"


def test_a_failed_row_says_why():
    row = _upper("tracking_error_max", 0.61234, 0.5, "bound")
    assert not row["pass"] and row["why"] == "0.6123 is above the limit 0.5"
    row = _lower("planned_min_clearance", 12.0, 30.0, "limit (at least)")
    assert row["why"] == "12 is below the limit 30"
    assert "why" not in _upper("tracking_error_max", 0.1, 0.5, "bound")


def test_a_wingman_that_never_formed_reads_so():
    row = {"name": "formation_error_max", "value": None, "limit": 0.5, "pass": False,
           "why": "wingman2 never formed: never within 5 m of the rigid slot for 10 s"}  # fmt: skip
    assert row_values(row) == ("never formed", "0.5")


def test_the_console_and_the_report_of_a_crash(tmp_path, capsys):
    from test_flight_nonfinite import test_fly_a_plan_that_drives_one_uav_non_finite_exits_1

    test_fly_a_plan_that_drives_one_uav_non_finite_exits_1(tmp_path, capsys)
    # (its own capsys read took the output: fly again into a second folder for the table)
    from test_flight_nonfinite import SMALL

    from harness.cli import main

    code = main(["-q", "fly", str(SMALL), "--plan", str(tmp_path / "plan.npz"),
                 "--out", str(tmp_path / "again")])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 1
    line = next(x for x in out.splitlines() if x.startswith("crashes"))
    assert re.search(r"FAIL: crashed: wingman2 at 0\.9\d* s \(nan\)", line), line
    assert "None" not in out and "0000000" not in out
    assert main(["-q", "render", str(tmp_path / "again"), "--no-video"]) == 0  # drawn
    report = (tmp_path / "again" / "report.md").read_text()
    assert "None" not in report and "{'" not in report
