"""Reproduce the paper's experiments in one go: the PD demo (Figs. 9-10, both controller
modes), the simple scenario (Figs. 12-14) and the complex scenario (Figs. 15-21).

    python scripts/reproduce_paper.py --out runs/paper [--no-video] [--only simple,complex,pd]

Writes one run directory per scenario under OUT, collects every figure into OUT/figures/, and a
table of the paper's claims beside the measured values into OUT/paper_vs_measured.md (and .json).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")


def _row(claim: str, paper: str, value: float | bool | None, unit: str, ok: bool | None) -> dict:
    return {"result": claim, "paper": paper, "measured": value, "unit": unit, "holds": ok}


def scenario_rows(name: str, m: dict) -> list[dict]:
    """The paper's claims for one scenario beside the run's metrics."""
    rows = simple_rows(m) if name == "simple" else complex_rows(m)
    return rows + limit_rows(name, m)


def simple_rows(m: dict) -> list[dict]:
    """The simple scenario's claims (Figs. 12-14)."""
    dev = m["leader_lateral_deviation_max"]
    fe = m["formation_error_max"]
    te = m["tracking_error_max"]
    return [
        _row(
            "simple: leader's path is straight (max lateral deviation)",
            "straight line (Fig. 12)",
            dev,
            "m",
            dev < 1.0,
        ),
        _row("simple: formation error once formed", "< 2 m (Fig. 13)", fe, "m", fe < 2.0),
        _row("simple: path-following error", "< 2 m (Fig. 14)", te, "m", te < 2.0),
    ]


def complex_rows(m: dict) -> list[dict]:
    """The complex scenario's claims (Figs. 16-20)."""
    fe = m["formation_error_max"]
    te = m["tracking_error_max"]
    zp = m["zone_penetration_max"]
    return [
        _row(
            "complex: leader reaches the target, no dead zone",
            "yes (Fig. 16)",
            m["leader_reached"],
            "",
            m["leader_reached"],
        ),
        _row(
            "complex: formation error outside obstacles' influence",
            "< 8 m (Fig. 18)",
            fe,
            "m",
            fe < 8.0,
        ),
        _row(
            "complex: path-following error (whole flight)",
            "< 1 m in stable flight (Fig. 20)",
            te,
            "m",
            te < 1.0,
        ),
        _row("complex: no-fly zones avoided (deepest penetration)", "avoided", zp, "m", zp == 0.0),
    ]


def limit_rows(name: str, m: dict) -> list[dict]:
    """The planned speeds and accelerations within their limits (Figs. 14, 21)."""
    rows = []
    for key, label in (
        ("planned_v_horizontal_max", "horizontal speed"),
        ("planned_v_vertical_max", "vertical speed"),
        ("planned_a_horizontal_max", "horizontal acceleration"),
        ("planned_a_vertical_max", "vertical acceleration"),
    ):
        bound = next(r for r in m["bounds"] if r["name"] == key)
        unit = "m/s" if "_v_" in key else "m/s²"
        rows.append(
            _row(
                f"{name}: {label} within its limit",
                f"<= {bound['limit']:g} {unit} (Figs. 14, 21)",
                m[key],
                unit,
                bound["pass"],
            )
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--no-video", action="store_true")
    ap.add_argument(
        "--only", default="pd,simple,complex", help="comma-separated: pd, simple, complex"
    )
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    if args.out.exists() and any(args.out.iterdir()):
        print(
            f"reproduce_paper: {args.out} already holds results; choose another --out",
            file=sys.stderr,
        )
        return 2
    figures = args.out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    if "pd" in only:
        rows += pd_rows(args.out, figures)
    for name in ("simple", "complex"):
        if name in only:
            rows += run_rows(name, args.out, figures, video=not args.no_video)
    write_table(args.out, rows)
    return 0 if all(r["holds"] is not False for r in rows) else 1


def pd_rows(out: Path, figures: Path) -> list[dict]:
    """The PD demo in both controller modes into ``out``, its figures copied to ``figures``."""
    import pd_demo

    from harness.run_folder import RunFolder

    rows = []
    for mode in ("default", "paper"):
        t0 = time.perf_counter()
        flight, worst, rms = pd_demo.run(mode)
        folder = out / f"pd_demo_{mode}"
        folder.mkdir()
        flight.save(folder / RunFolder.FLIGHT)
        for fig in pd_demo.draw(flight, folder, mode):
            shutil.copy(fig, figures / f"pd_demo_{mode}_{Path(fig).name}")
        ok = worst < 0.1 if mode == "default" else None
        rows.append(
            _row(
                f"PD demo ({mode} controller): tracking error after 1 s",
                "small (Figs. 9-10)",
                worst,
                "m",
                ok,
            )
        )
        print(
            f"PD demo {mode}: max {worst:.4f} m, rms {rms:.4f} m ({time.perf_counter() - t0:.1f} s)"
        )
    return rows


def run_rows(name: str, out: Path, figures: Path, *, video: bool) -> list[dict]:
    """``uavform run`` of ``scenarios/<name>.toml`` into ``out/<name>``, its figures copied to
    ``figures``; the paper's claims beside its metrics."""
    from harness.run import run
    from harness.run_folder import RunFolder

    t0 = time.perf_counter()
    result = run(ROOT / "scenarios" / f"{name}.toml", out / name, video=video)
    for fig in sorted((result.out / RunFolder.FIGURES).glob("*.png")):
        shutil.copy(fig, figures / f"{name}_{fig.name}")
    rows = scenario_rows(name, result.metrics)
    print(
        f"{name}: {'all bounds held' if result.passed else 'a bound FAILED'} ({time.perf_counter() - t0:.1f} s)"
    )
    return rows


def write_table(out: Path, rows: list[dict]) -> None:
    """OUT/paper_vs_measured.md (printed too) and .json."""
    lines = [
        "# The paper's results beside ours",
        "",
        "| result | Chen et al. 2014 | measured | holds |",
        "| --- | --- | ---: | --- |",
    ]
    for r in rows:
        value = (
            f"{r['measured']:.3f} {r['unit']}"
            if isinstance(r["measured"], float)
            else str(r["measured"])
        )
        holds = {True: "yes", False: "**no**", None: "(reported)"}[r["holds"]]
        lines.append(f"| {r['result']} | {r['paper']} | {value} | {holds} |")
    (out / "paper_vs_measured.md").write_text("\n".join(lines) + "\n")
    (out / "paper_vs_measured.json").write_text(json.dumps(rows, indent=2) + "\n")
    print("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
