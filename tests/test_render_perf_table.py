"""The Performance table comes from the bench report: ``harness.bench`` rows and atomic report
files, ``scripts/perf_table.py`` turning a report into Markdown between a Markdown file's markers (docs/performance.md)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from harness.bench import report_text, row, write_report

ROOT = Path(__file__).resolve().parents[1]


def perf_table():
    spec = importlib.util.spec_from_file_location("perf_table", ROOT / "scripts" / "perf_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REPORT = {
    "machine": {"cpu_count": 2, "python": "3.11", "numpy": "2.4", "mujoco": "4.0.1"},
    "quick": False,
    "flight": {
        "table": [row("flying | 5", "10.6 s against 6.4 s", 10.6 / 6.4, dt=0.002, uavs=5, worlds=1)]
    },
    "terrain": {
        "vectorised_queries_per_s": 1_710_000,
        "loop_queries_per_s": 38_000,
        "loop_max_abs_difference_m": 9e-13,
    },
    "render": {"status": "error", "error": "no OpenGL"},
}


def test_rows_keep_the_ratio_and_the_settings():
    r = row("x", "1 s", 1.23456789, dt=0.002, uavs=5, worlds=8, aim="<= 2")
    assert r == {
        "what": "x",
        "measured": "1 s",
        "ratio": 1.2346,
        "dt_s": 0.002,
        "uavs": 5,
        "worlds": 8,
        "aim": "<= 2",
    }


def test_the_table_has_one_line_a_row_with_its_settings():
    table = perf_table().markdown(REPORT).splitlines()
    assert table[0].startswith("| what | measured | ratio | timestep | UAVs | worlds | aim |")
    assert table[2] == "| flying \\| 5 | 10.6 s against 6.4 s | 1.66x | 0.002 s | 5 | 1 |  |"
    assert table[3].startswith("| terrain + zones nearest-point queries") and "1.71 M" in table[3]
    assert "0.0222x" in table[3]  # the loop over the vectorised: 38,000 / 1,710,000
    assert len([line for line in table if line.startswith("| ")]) == 4  # header + 2 rows


def test_write_replaces_only_between_the_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# t\n\nbefore\n<!-- perf-table -->\nold\n<!-- /perf-table -->\nafter\n")
    report = tmp_path / "bench.json"
    text = write_report(REPORT, report)
    assert text == report_text(REPORT) and json.loads(report.read_text()) == REPORT
    assert perf_table().main([str(report), "--write", str(readme)]) == 0
    out = readme.read_text()
    assert out.startswith("# t\n\nbefore\n<!-- perf-table -->\n| what |")
    assert out.endswith("<!-- /perf-table -->\nafter\n") and "old" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md", "bench.json"]


def test_a_readme_without_markers_is_refused(tmp_path):
    with pytest.raises(ValueError, match="perf-table"):
        perf_table().replace_between_markers("no markers", "| t |\n")
