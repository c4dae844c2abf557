"""``report.md``: what was run, the bounds table, the paper's claims beside our numbers, figures."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from contract.atomic import save_text

from .bounds import default_bounds, format_value, row_values


def _paper_rows(scenario, m: dict[str, Any]) -> list[tuple[str, str, str]]:
    """(result, the paper's claim, measured here) for each result the paper reports."""
    obstacles = bool(scenario.zones) or scenario.terrain.kind != "flat"
    lim = scenario.limits
    rows = []
    if not obstacles:
        rows.append(
            (
                "leader's path",
                "a straight line (Fig. 12)",
                f"largest lateral deviation from the start-target segment {m['leader_lateral_deviation_max']:.3f} m",
            )
        )
        rows.append(
            (
                "formation error once formed (to the rigid Eq. 8 slot)",
                "below 2 m (Fig. 13)",
                f"{format_value(m['formation_error_max'])} m planned, {format_value(m['flown_formation_error_max'])} m flown",
            )
        )
        rows.append(
            ("path-following error", "below 2 m (Fig. 14)", f"{m['tracking_error_max']:.3f} m")
        )
    else:
        rows.append(
            (
                "leader reaches the target, no dead zone",
                "yes (Fig. 16)",
                f"{'yes' if m['leader_reached'] else 'NO'}; arrival error {m['planned_arrival_error']:.3f} m planned, "
                f"{m['leader_arrival_error']:.3f} m flown",
            )
        )
        rows.append(
            (
                "formation error to the rigid Eq. 8 slot, outside the geometric exclusions",
                "below 8 m (Fig. 18)",
                f"{format_value(m['formation_error_max'])} m planned, {format_value(m['flown_formation_error_max'])} m flown; "
                f"largest excused share {m['formation_excused_share']:.0%}",
            )
        )
        rows.append(
            (
                "path-following error",
                "below 1 m in stable flight, strong oscillation in repulsion zones (Fig. 20)",
                f"{m['tracking_error_max']:.3f} m over the whole flight (rms {m['tracking_error_rms']:.3f} m)",
            )
        )
        rows.append(
            (
                "no-fly zones and terrain",
                "avoided",
                f"deepest zone penetration {m['zone_penetration_max']:.3f} m, least clearance {m['min_clearance']:.1f} m (flown)",
            )
        )
    rows.append(
        (
            "speeds within limits",
            f"{lim.v_horizontal:g} m/s horizontal, {lim.v_vertical:g} m/s vertical",
            f"{m['planned_v_horizontal_max']:.3f} m/s, {m['planned_v_vertical_max']:.3f} m/s (planned)",
        )
    )
    rows.append(
        (
            "accelerations within limits",
            f"{lim.a_horizontal:g} m/s² horizontal, {lim.a_vertical:g} m/s² vertical",
            f"{m['planned_a_horizontal_max']:.3f} m/s², {m['planned_a_vertical_max']:.3f} m/s² (planned)",
        )
    )
    if m.get("min_separation") is not None:
        rows.append(
            (
                "collision avoidance between UAVs",
                f"safe radius {lim.separation:g} m (Sec. 3.3)",
                f"least separation once apart {m['min_separation']:.2f} m flown, {m['planned_min_separation']:.2f} m planned",
            )
        )
    return rows


def _spans(spans: list[list[float]]) -> str:
    total = sum(b - a for a, b in spans)
    shown = ", ".join(f"{a:.0f}-{b:.0f} s" for a, b in spans[:6]) + (
        " ..." if len(spans) > 6 else ""
    )
    return f"{len(spans)} interval(s), {total:.1f} s ({shown})"


def _excluded(m: dict[str, Any]) -> list[str]:
    lines = []
    for name, row in m["per_uav"].items():
        ex = row.get("formation_excused")
        if ex is None:
            continue
        formed = row["formation_time"]
        formed_txt = (
            f"formed at {formed:.1f} s" if formed is not None else "**never formed**: not scored"
        )
        reasons = [f"{reason}: {_spans(spans)}" for reason, spans in ex.items() if spans]
        excused = "; ".join(reasons) if reasons else "nothing excused"
        lines.append(
            f"- **{name}**: {formed_txt}; excused {row['formation_excused_share']:.1%} of the "
            f"mission ({excused})."
        )
    return lines


def _planner_line(prov: dict[str, Any] | None) -> str:
    """Which planner made the plan (``plan.npz``'s provenance), in words."""
    if not prov:
        return "not recorded"
    text = f"`{prov['planner']}` ({prov.get('target', '?')}, version {prov.get('version', '?')})"
    remedies = prov.get("remedies")
    if remedies is not None:
        on = [k for k, v in remedies.items() if v]
        text += f", method `{prov.get('method')}`, remedies on: {', '.join(on) or 'none'}"
    return text


def _relative(path: Path, folder: Path) -> Path:
    """``path`` as the report (in ``folder``) links to it, whether given absolute or relative."""
    path, folder = path.resolve(), folder.resolve()
    return path.relative_to(folder) if path.is_relative_to(folder) else path


def write_report(
    scenario, metrics: dict[str, Any], out: Path, *, figures: Iterable[Path], video: bool
) -> Path:
    """Write ``out/report.md`` and return its path."""
    m = metrics
    defaults = default_bounds(scenario)
    b = scenario.bounds
    uav_radius = 2 * scenario.limits.separation if b.excuse_uav is None else b.excuse_uav
    lines = [
        f"# uavform run: {scenario.name}",
        "",
        f"Scenario `{scenario.source}` (seed {scenario.seed}), {len(scenario.uav)} UAVs "
        f"({', '.join(scenario.names)}), terrain `{scenario.terrain.kind}`, {len(scenario.zones)} no-fly zone(s), "
        f"planner dt {scenario.planner.dt:g} s, physics dt {scenario.flight.physics_dt:g} s, "
        f"controller `{scenario.flight.controller}` at {1 / scenario.flight.control_dt:g} Hz, "
        f"quadrotor `{Path(scenario.flight.quadrotor).name}`. Mission time {m['mission_time']:.1f} s.",
        "",
        f"Planner: {_planner_line(m.get('planner'))}.",
        "",
        "## Bounds",
        "",
        "| bound | value | limit | result |",
        "| --- | ---: | ---: | --- |",
    ]
    for row in m["bounds"]:
        verdict = (
            "pass" if row["pass"] else "**FAIL**" + (f": {row['why']}" if "why" in row else "")
        )
        value, limit = row_values(row)
        lines.append(f"| {row['name']} ({row['kind']}) | {value} | {limit} | {verdict} |")
    taken = ", ".join(f"`{key}` {format_value(v)}" for key, v in defaults.items())
    lines += [
        "",
        f"Bounds the scenario leaves out take the paper's claims: {taken}.",
        "",
        "## The paper's results beside ours",
        "",
        "| result | Chen et al. 2014 | measured here |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in _paper_rows(scenario, m)]
    lines += [
        "",
        "## How the formation error was judged",
        "",
        "Formation error is the distance of each wingman to its rigid Eq. 8 slot T*_i = p_L + "
        "R(psi, theta) S_i, which the harness rebuilds from the leader's position and velocity and "
        "the scenario's `[formation]` (never the planner's own steering point). A wingman has "
        f"formed at the first time it stays within {b.formed_within:g} m of its slot for "
        f"{b.formed_hold:g} s; it is scored from the end of that hold, except on steps that "
        f"geometry excuses (Chen et al. 2014, Remark 1): the slot or the wingman within {b.excuse_obstacle:g} m "
        f"of the terrain's clearance floor or of a no-fly zone, within {uav_radius:g} m of another UAV, or the slot "
        "outside the box.",
        "",
        *(_excluded(m) or ["- (no wingmen)"]),
        "",
        f"Planned: max {format_value(m['formation_error_max'])} m, p95 {format_value(m['formation_error_p95'])} m, "
        f"rms {format_value(m['formation_error_rms'])} m. Flown (the flown wingman against the flown "
        f"leader and the planned frame): max {format_value(m['flown_formation_error_max'])} m, p95 "
        f"{format_value(m['flown_formation_error_p95'])} m. Shape error (translation- and "
        f"rotation-invariant, no exclusions, once all formed): {format_value(m['formation_shape_error_max'])} m "
        f"planned, {format_value(m['flown_formation_shape_error_max'])} m flown.",
        "",
        "## Per UAV",
        "",
        "| UAV | tracking max (m) | tracking rms (m) | formation max (m) | flown formation max (m) | formed at (s) | excused | path (m) | crash |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for name, row in m["per_uav"].items():
        crash = (
            "none"
            if row["crash_time"] is None
            else f"{row['crash_reason']} at {row['crash_time']:.1f} s"
        )
        lines.append(
            f"| {name} | {row['tracking_error_max']:.3f} | {row['tracking_error_rms']:.3f} | "
            f"{format_value(row.get('formation_error_max', '-'))} | "
            f"{format_value(row.get('flown_formation_error_max', '-'))} | "
            f"{format_value(row.get('formation_time', '-'))} | "
            f"{format_value(row.get('formation_excused_share', '-'))} | "
            f"{row['path_length']:.0f} | {crash} |"
        )
    lines += ["", "## Figures", ""]
    for fig in figures:
        rel = _relative(Path(fig), Path(out))
        lines += [f"### {rel.stem.replace('_', ' ')}", "", f"![{rel.stem}]({rel.as_posix()})", ""]
    if video:
        lines += [
            "## Video",
            "",
            "[flight.mp4](flight.mp4): the flight rendered offscreen through EGL.",
            "",
        ]
    path = out / "report.md"
    save_text(path, "\n".join(lines) + "\n")
    return path
