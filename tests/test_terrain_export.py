"""terrain.export: the MuJoCo height field reproduces the surface; meshes write and load."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from contract.world import TerrainSpec, WorldBox, Zone
from terrain import build_world, export, export_mesh, hfield_arrays, to_trimesh
from terrain.export import FLAT_RANGE

BOX = WorldBox(x=(-400.0, 600.0), y=(100.0, 900.0), z=(0.0, 1500.0))
ZONES = (Zone("radar", (0.0, 500.0), 200.0), Zone("weather", (300.0, 300.0), 100.0, (0.0, 800.0)))


def world(kind: str = "peaks", zones=ZONES):
    spec = TerrainSpec(kind=kind, resolution=50.0, base=5.0, count=4)
    return build_world(BOX, spec, zones, np.random.default_rng(1))


def test_hfield_round_trip():
    w = world()
    h = hfield_arrays(w.surface)
    z = w.surface.z
    assert (h.nrow, h.ncol) == z.shape and h.data.dtype == np.float32 and h.data.shape == (z.size,)
    assert h.data.min() == 0.0 and h.data.max() == 1.0  # so MuJoCo's renormalisation is a no-op
    np.testing.assert_allclose(
        h.pos[2] + h.size[2] * h.data.reshape(z.shape), z, rtol=0, atol=1e-6 * h.size[2]
    )
    np.testing.assert_allclose(h.size[:2], [500.0, 400.0])  # half extents
    np.testing.assert_allclose(h.pos[:2], [100.0, 500.0])  # the box centre
    assert h.data.reshape(z.shape)[0, -1] == pytest.approx(
        (z[0, -1] - z.min()) / np.ptp(z), abs=1e-7
    )
    nrow, ncol, size, pos, data = h  # unpacks in this order (mjcf/ relies on it)
    assert nrow == h.nrow and ncol == h.ncol and size is h.size and pos is h.pos and data is h.data


def test_flat_hfield_has_a_tiny_positive_range():
    h = hfield_arrays(world("flat").surface)
    assert h.size[2] == FLAT_RANGE > 0 and np.all(h.data == 0.0) and h.pos[2] == 5.0
    with pytest.raises(ValueError, match="base_depth"):
        hfield_arrays(world("flat").surface, base_depth=0.0)


@pytest.mark.parametrize("kind", ["peaks", "flat"])
def test_mujoco_compiles_the_hfield_unchanged(kind):
    mujoco = pytest.importorskip("mujoco")  # the test only; terrain/ never imports it
    w = world(kind)
    h = hfield_arrays(w.surface)
    spec = mujoco.MjSpec()
    spec.add_hfield(
        name="terrain", nrow=h.nrow, ncol=h.ncol, size=h.size.tolist(), userdata=h.data.tolist()
    )
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain", pos=h.pos.tolist()
    )
    model = spec.compile()
    assert (model.hfield_nrow[0], model.hfield_ncol[0]) == (h.nrow, h.ncol)
    np.testing.assert_array_equal(model.hfield_data, h.data)
    heights = model.geom_pos[0, 2] + model.hfield_size[0, 2] * model.hfield_data.reshape(
        h.nrow, h.ncol
    )
    np.testing.assert_allclose(heights, w.surface.z, atol=1e-6 * max(1.0, h.size[2]))


def test_mesh_through_the_grid_nodes_and_closed_zones():
    w = world()
    surface = to_trimesh(w, zones=False)
    ny, nx = w.surface.shape
    assert len(surface.vertices) == nx * ny and len(surface.faces) == 2 * (nx - 1) * (ny - 1)
    np.testing.assert_allclose(surface.vertices[:, 2], w.surface.z.ravel())
    assert np.all(surface.face_normals[:, 2] > 0)  # counter-clockwise from above
    full = to_trimesh(w)
    start = len(surface.faces)
    for solid, build in zip(w.zones, (export._dome_mesh, export._cylinder_mesh), strict=True):
        part = trimesh.Trimesh(*build(solid), process=False)
        assert part.is_watertight and part.volume > 0  # closed, outward normals
        assert np.all(np.abs(solid.signed_distance(part.vertices)) < 1e-9)  # on the boundary
        np.testing.assert_array_equal(
            full.faces[start : start + len(part.faces)] - full.faces[start].min(), part.faces
        )
        start += len(part.faces)
    assert start == len(full.faces)


def test_export_writes_loadable_stl_and_glb(tmp_path):
    w = world()
    mesh = to_trimesh(w)
    export_mesh(w, tmp_path / "world.stl")
    export_mesh(w, tmp_path / "sub" / "world.GLB")
    stl = trimesh.load(tmp_path / "world.stl")
    assert len(stl.faces) == len(mesh.faces)
    np.testing.assert_allclose(stl.bounds, mesh.bounds, atol=1e-3)  # STL stores float32
    glb = trimesh.load(tmp_path / "sub" / "world.GLB", force="mesh")
    assert len(glb.faces) == len(mesh.faces)
    np.testing.assert_allclose(glb.bounds, mesh.bounds, atol=1e-3)
    assert sorted(p.name for p in tmp_path.rglob("*")) == [
        "sub",
        "world.GLB",
        "world.stl",
    ]  # no leftovers


def test_export_rejects_other_suffixes(tmp_path):
    with pytest.raises(ValueError, match=r"'\.obj'"):
        export_mesh(world(), tmp_path / "world.obj")
    assert not list(tmp_path.iterdir())
