"""The run logs, ``uavform export --format rerun|mcap``, read back by their own libraries' readers.

Rerun: ``rerun.chunk.RrdReader`` (rerun-sdk's reader of ``.rrd`` files); MCAP: ``mcap``'s
``make_reader``. Each file is checked against the run folder and independent oracles: the
entity paths and topics, one row or message per log time, the positions and the tracking error
|p - ref_p| recomputed here from ``flight.npz``, the attitude against SciPy's ZYX Euler
rotation, the slots and formation error against ``scoring.rigid.judge_flight``, the meshes
against the heightfield's nodes, the messages against their own JSON schemas (``jsonschema``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from io_runs import small_run
from scipy.spatial.transform import Rotation

from harness.cli import main
from harness.run_folder import RunFolder
from scoring.rigid import judge_flight

pytest.importorskip("rerun", reason="rerun-sdk: the export extra")
pytest.importorskip("mcap", reason="mcap: the export extra")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return RunFolder(small_run(tmp_path_factory)).read(metrics=False)


@pytest.fixture(scope="module")
def judged(run):
    return judge_flight(run.scenario, run.setup.world, run.plan, run.flight)


def export(run, out, fmt):
    assert main(["--quiet", "export", str(run.folder), "--format", fmt, "--out", str(out)]) == 0
    return out / {"rerun": "run.rrd", "mcap": "run.mcap"}[fmt]


@pytest.fixture(scope="module")
def rrd(run, tmp_path_factory):
    """entity path -> {column: values}, merged over the chunks (timed columns by time)."""
    from rerun.chunk import RrdReader

    path = export(run, tmp_path_factory.mktemp("rerun"), "rerun")
    (recording,) = RrdReader(path).recordings()
    assert recording.application_id == "uavform"
    out: dict[str, dict] = {}
    for chunk in RrdReader(path).stream():
        table = chunk.to_record_batch().to_pydict()
        table.pop("rerun.controls.RowId")
        entry = out.setdefault(chunk.entity_path, {})
        for key, values in table.items():
            entry.setdefault(key, []).extend(values)
    return out


def seconds(times) -> np.ndarray:
    return np.array([d.total_seconds() for d in times])


def test_rerun_entities(run, rrd):
    names = run.scenario.names
    want = {"/world", "/world/terrain", "/world/zones/zone0"}
    for n in names:
        want |= {f"/world/plan/{n}", f"/world/flight/{n}", f"/world/uav/{n}"}
        want |= {f"/plots/tracking_error/{n}", f"/plots/rotor_speed/{n}"}
    for n in names[1:]:
        want |= {f"/world/slots/{n}", f"/plots/formation_error/{n}"}
    assert want <= set(rrd)
    m = len(run.flight.t)
    for path, entry in rrd.items():
        if "time" in entry:  # every time series on the one timeline, a row per log time
            assert np.allclose(seconds(entry["time"]), run.flight.t, atol=1e-9), path
            assert len(entry["time"]) == m


def test_rerun_poses_and_errors(run, rrd, judged):
    f = run.flight
    for i, n in enumerate(run.scenario.names):
        pose = rrd[f"/world/uav/{n}"]
        assert np.allclose(np.concatenate(pose["Transform3D:translation"]), f.p[i], atol=1e-4)
        # the attitude: x y z w of R = Rz(yaw) Ry(pitch) Rx(roll), SciPy's intrinsic ZYX
        quat = np.concatenate(pose["Transform3D:quaternion"])
        want = Rotation.from_euler("ZYX", f.rpy[i][:, ::-1]).as_quat()
        assert np.allclose(np.abs(np.sum(quat * want, -1)), 1.0, atol=1e-6)
        track = np.concatenate(rrd[f"/plots/tracking_error/{n}"]["Scalars:scalars"])
        assert np.allclose(track, np.linalg.norm(f.p[i] - f.ref_p[i], axis=-1), rtol=1e-12)
        rotor = np.array(rrd[f"/plots/rotor_speed/{n}"]["Scalars:scalars"])
        assert np.allclose(rotor, f.rotor_speed[i], equal_nan=True)
        flown = np.array(rrd[f"/world/flight/{n}"]["LineStrips3D:strips"][0])
        assert np.allclose(flown, f.p[i], atol=1e-4)
        planned = np.array(rrd[f"/world/plan/{n}"]["LineStrips3D:strips"][0])
        assert np.allclose(planned, run.plan.p[i], atol=1e-4)
    for w, n in enumerate(run.scenario.names[1:]):
        slot = np.concatenate(rrd[f"/world/slots/{n}"]["Points3D:positions"])
        assert slot.shape == judged.slots[w].shape
        assert np.allclose(slot, judged.slots[w], atol=1e-4)
        err = np.concatenate(rrd[f"/plots/formation_error/{n}"]["Scalars:scalars"])
        assert np.allclose(err, np.linalg.norm(f.p[w + 1] - judged.slots[w], axis=-1))


def test_rerun_terrain_is_the_heightfield(run, rrd):
    surface = run.setup.world.surface
    terrain = rrd["/world/terrain"]
    vertices = np.array(terrain["Mesh3D:vertex_positions"][0])
    gx, gy = np.meshgrid(surface.x, surface.y)
    assert np.allclose(vertices, np.c_[gx.ravel(), gy.ravel(), surface.z.ravel()], atol=1e-3)
    ny, nx = surface.shape
    assert len(terrain["Mesh3D:triangle_indices"][0]) == 2 * (ny - 1) * (nx - 1)
    (dome,) = run.setup.world.zones
    zone = np.array(rrd["/world/zones/zone0"]["Mesh3D:vertex_positions"][0])
    r = np.linalg.norm(zone - np.asarray(dome.center), axis=-1)
    rim = np.abs(zone[:, 2] - dome.center[2]) < 1e-6
    # the hemisphere's vertices on its sphere; the base disc's centre on the axis
    assert np.allclose(r[r > 1.0], dome.radius, rtol=1e-6) and np.any(rim)


@pytest.fixture(scope="module")
def mcap_log(run, tmp_path_factory):
    """topic -> (schema name, schema encoding, message encoding, schema, [(log_time, msg)])."""
    from mcap.reader import make_reader

    path = export(run, tmp_path_factory.mktemp("mcap"), "mcap")
    out: dict[str, tuple] = {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            entry = out.setdefault(
                channel.topic,
                (schema.name, schema.encoding, channel.message_encoding,
                 json.loads(schema.data), []),
            )  # fmt: skip
            entry[4].append((message.log_time, json.loads(message.data)))
    return out


def test_mcap_topics_schemas_and_counts(run, mcap_log):
    from jsonschema import validate

    names, m = run.scenario.names, len(run.flight.t)
    want = {"/scene": ("foxglove.SceneUpdate", 1), "/slots": ("foxglove.SceneUpdate", m)}
    for n in names:
        want[f"/uav/{n}/pose"] = ("foxglove.PoseInFrame", m)
        want[f"/uav/{n}/plot"] = ("uavform.UavPlot", m)
    assert set(mcap_log) == set(want)
    for topic, (schema_name, count) in want.items():
        name, encoding, message_encoding, schema, messages = mcap_log[topic]
        assert (name, encoding, message_encoding) == (schema_name, "jsonschema", "json")
        assert schema["title"] == schema_name and len(messages) == count
        for _, message in messages[:: max(1, count // 5)]:
            validate(message, schema)
    times = np.array([t for t, _ in mcap_log[f"/uav/{names[0]}/pose"][4]])
    assert np.array_equal(times, np.rint(run.flight.t * 1e9).astype(np.int64))


def test_mcap_values(run, mcap_log, judged):
    f = run.flight
    for i, n in enumerate(run.scenario.names):
        poses = [msg for _, msg in mcap_log[f"/uav/{n}/pose"][4]]
        assert all(msg["frame_id"] == "world" for msg in poses)
        p = np.array([[msg["pose"]["position"][a] for a in "xyz"] for msg in poses])
        assert np.array_equal(p, f.p[i])  # JSON's shortest repr: the float64 to the bit
        q = np.array([[msg["pose"]["orientation"][a] for a in "xyzw"] for msg in poses])
        want = Rotation.from_euler("ZYX", f.rpy[i][:, ::-1]).as_quat()
        assert np.allclose(np.abs(np.sum(q * want, -1)), 1.0, atol=1e-12)
        k = len(f.t) // 2
        stamp = poses[k]["timestamp"]
        assert stamp["sec"] + stamp["nsec"] * 1e-9 == pytest.approx(f.t[k], abs=1e-9)
        plots = [msg for _, msg in mcap_log[f"/uav/{n}/plot"][4]]
        track = np.array([msg["tracking_error"] for msg in plots])
        assert np.array_equal(track, np.linalg.norm(f.p[i] - f.ref_p[i], axis=-1))
        formation = [msg["formation_error"] for msg in plots]
        if i == 0:
            assert set(formation) == {None}
        else:
            got = np.array([np.nan if e is None else e for e in formation])
            assert np.allclose(got, judged.distance[i - 1], equal_nan=True, rtol=1e-12)
    slots = [msg["entities"] for _, msg in mcap_log["/slots"][4]]
    for w, n in enumerate(run.scenario.names[1:]):
        assert all(ents[w]["id"] == f"slot/{n}" for ents in slots)
        got = np.array(
            [[ents[w]["spheres"][0]["pose"]["position"][a] for a in "xyz"] for ents in slots]
        )
        assert np.array_equal(got, judged.slots[w])


def test_mcap_scene(run, mcap_log):
    ((_, scene),) = mcap_log["/scene"][4]
    entities = {e["id"]: e for e in scene["entities"]}
    names = run.scenario.names
    assert set(entities) == {
        "terrain",
        "zone0",
        *(f"{k}/{n}" for k in ("plan", "flight") for n in names),
    }
    tri = entities["terrain"]["triangles"][0]
    surface = run.setup.world.surface
    assert len(tri["points"]) == surface.z.size and len(tri["indices"]) == 3 * 2 * (
        surface.shape[0] - 1
    ) * (surface.shape[1] - 1)
    assert np.array_equal(np.array([pt["z"] for pt in tri["points"]]), surface.z.ravel())
    assert max(tri["indices"]) == surface.z.size - 1
    line = entities[f"plan/{names[1]}"]["lines"][0]
    assert line["type"] == 0  # LINE_STRIP
    assert np.array_equal([[pt[a] for a in "xyz"] for pt in line["points"]], run.plan.p[1])


def test_missing_extra_is_one_line(run, tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "rerun" else real(name, *a)
    )
    code = main(["export", str(run.folder), "--format", "rerun", "--out", str(tmp_path / "o")])
    assert code == 2
    assert capsys.readouterr().err.strip() == (
        "uavform: error: --format: rerun needs rerun-sdk, in the export extra: "
        "pip install 'uavform[export]'"
    )
    assert not (tmp_path / "o").exists()
