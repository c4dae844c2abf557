"""The quadrotor models and the scene: parameters read back, allocation, refusals, compiling.

Physics checks of the models themselves are in test_physics.py.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from flat_ground import build_model, build_spec, remember

from contract.errors import ScenarioError
from contract.scenario import UAV, Scenario, Target
from contract.world import WorldBox, Zone
from mjcf import scene
from mjcf.flat import FlatSurface, flat_surface, flat_world
from mjcf.quadrotor import BUILTINS, airframe, load_spec, quadrotor_path
from mjcf.scene import hfield_arrays, uav_index

G = 9.81
M, L, B, D = 0.65, 0.23, 3.13e-5, 7.5e-7  # Bouabdallah's OS4


def scenario(starts=((10.0, 10.0, 20.0), (30.0, 10.0, 20.0)), *, zones=(), surface=None, **kw):
    s = Scenario(
        name="t",
        world=WorldBox(x=(0.0, 100.0), y=(0.0, 80.0), z=(-10.0, 60.0)),
        uav=tuple(UAV(name=f"u{i}", start=tuple(p)) for i, p in enumerate(starts)),
        target=Target(position=(50.0, 50.0, 20.0)),
        zones=zones,
        **kw,
    )
    world = flat_world(s, surface if surface is not None else flat_surface(s.world, 5.0))
    return remember(s, world)


def peaks_surface(box, resolution=5.0):
    flat = flat_surface(box, resolution)
    gx, gy = np.meshgrid(flat.x, flat.y)
    z = 25.0 * np.exp(-((gx - 60.0) ** 2 + (gy - 40.0) ** 2) / (2 * 12.0**2)) - 3.0
    return FlatSurface(x=flat.x, y=flat.y, z=z)


def test_builtin_parameters_read_back_from_the_compiled_model():
    for name in BUILTINS:
        f = airframe(name)
        assert f.mass == pytest.approx(M, abs=1e-12)
        assert f.inertia == pytest.approx((7.5e-3, 7.5e-3, 1.3e-2), abs=1e-12)
        assert f.drag == pytest.approx((0.05, 0.05, 0.05))
        assert f.thrust_coefficient == pytest.approx(B)
        assert f.gravity == pytest.approx(G)
        # Rotor speed limit: thrust-to-weight 2.5 with all four at w_max.
        assert 4 * f.ctrl_range[:, 1].mean() / (M * G) == pytest.approx(2.5, rel=1e-9)
        assert f.rotor_speed(f.ctrl_range[:, 1]) == pytest.approx(np.full(4, 356.83), abs=0.01)


def test_plus_allocation_is_eq_28():
    # [uc1, l uc2, l uc3, uc4] per rotor thrust b w^2 (Eq. 28, rotor 1 aft, 2 left, 3 front, 4 right).
    k = D / B
    expected = np.array([[1, 1, 1, 1], [0, L, 0, -L], [L, 0, -L, 0], [k, -k, k, -k]], dtype=float)
    np.testing.assert_allclose(airframe("os4").allocation, expected, atol=1e-9)


def test_x_allocation_is_the_plus_one_turned_45_deg():
    a, k = L / math.sqrt(2), D / B
    expected = np.array([[1, 1, 1, 1], [-a, a, a, -a], [a, a, -a, -a], [k, -k, k, -k]], dtype=float)
    np.testing.assert_allclose(airframe("os4_x").allocation, expected, atol=1e-9)


CUSTOM = """
<mujoco model="custom">
  <worldbody>
    <body name="frame" pos="0 0 0.3">
      <freejoint/>
      <inertial pos="0 0 0" mass="1.2" diaginertia="0.02 0.03 0.04"/>
      <geom type="box" size="0.3 0.3 0.05" density="0"/>
      {sites}
    </body>
  </worldbody>
  <actuator>
    <motor site="s1" gear="0 0 1 0 0 0.02" ctrlrange="0 8"/>
    <motor site="s2" gear="0 0 1 0 0 -0.02" ctrlrange="0 8"/>
    <motor site="s3" gear="0 0 1 0 0 0.02" ctrlrange="0 8"/>
    <motor site="s4" gear="0 0 1 0 0 -0.02" ctrlrange="0 8"/>
  </actuator>
</mujoco>
"""


def write_custom(tmp_path, positions, name="quad.xml"):
    sites = "\n".join(
        f'<site name="s{i + 1}" pos="{x} {y} 0"/>' for i, (x, y) in enumerate(positions)
    )
    path = tmp_path / name
    path.write_text(CUSTOM.format(sites=sites))
    return path


def test_custom_model_allocation_from_its_geometry(tmp_path):
    path = write_custom(tmp_path, [(0.2, 0.2), (-0.2, 0.2), (-0.2, -0.2), (0.2, -0.2)])
    f = airframe(str(path))
    assert f.mass == pytest.approx(1.2)
    assert f.inertia == pytest.approx((0.02, 0.03, 0.04))
    assert math.isnan(f.thrust_coefficient)  # no <numeric name="thrust_coefficient">
    np.testing.assert_allclose(
        f.allocation,
        [[1, 1, 1, 1], [0.2, 0.2, -0.2, -0.2], [-0.2, 0.2, 0.2, -0.2], [0.02, -0.02, 0.02, -0.02]],
        atol=1e-12,
    )
    np.testing.assert_allclose(f.hover_ctrl, np.full(4, 1.2 * G / 4), rtol=1e-12)


def test_a_singular_custom_model_is_refused(tmp_path):
    # All four rotors on the body's x axis: no roll torque at all.
    path = write_custom(tmp_path, [(0.2, 0.0), (0.1, 0.0), (-0.1, 0.0), (-0.2, 0.0)])
    with pytest.raises(ScenarioError) as err:
        airframe(str(path))
    assert err.value.key == "[flight] quadrotor"
    assert "singular allocation" in str(err.value)


def test_a_model_without_four_site_motors_is_refused(tmp_path):
    path = tmp_path / "three.xml"
    path.write_text(
        CUSTOM.format(
            sites='<site name="s1"/><site name="s2"/><site name="s3"/><site name="s4"/>'
        ).replace('<motor site="s4" gear="0 0 1 0 0 -0.02" ctrlrange="0 8"/>', "")
    )
    with pytest.raises(ScenarioError, match="four rotor actuators"):
        airframe(str(path))
    with pytest.raises(ScenarioError, match="neither a built-in"):
        quadrotor_path("no_such_model.xml")


def test_custom_path_resolves_against_the_scenario(tmp_path):
    write_custom(tmp_path, [(0.2, 0.0), (0.0, 0.2), (-0.2, 0.0), (0.0, -0.2)], name="mine.xml")
    from contract.flight import FlightParams

    s = scenario(flight=FlightParams(quadrotor="mine.xml")).replace(base_dir=str(tmp_path))
    m = scene.build_model(s, flat_world(s, flat_surface(s.world, 5.0)))
    assert m.body("u0_frame").id > 0 and m.nu == 8


def test_scene_compiles_without_warnings(capfd):
    zones = (
        Zone(kind="radar", center=(60.0, 40.0), radius=15.0),
        Zone(kind="weather", center=(20.0, 60.0), radius=8.0, z=(0.0, 50.0)),
    )
    s = scenario(zones=zones, surface=peaks_surface(WorldBox((0.0, 100.0), (0.0, 80.0), (-10, 60))))
    m = build_model(s)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for _ in range(200):
        mujoco.mj_step(m, d)
    out, err = capfd.readouterr()
    assert "WARNING" not in out + err
    assert all(d.warning[i].number == 0 for i in range(len(d.warning)))
    # Prefixed copies, zones translucent and non-colliding, render settings for a wide scene.
    assert [m.body(i).name for i in range(m.nbody)] == ["world", "u0_base", "u1_base"]
    for kind in ("radar", "weather"):
        g = next(i for i in range(m.ngeom) if m.geom(i).name.endswith(kind))
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 and m.geom_rgba[g, 3] < 1
    assert (m.vis.global_.offwidth, m.vis.global_.offheight) == (1280, 720)
    assert m.vis.map.znear * m.stat.extent == pytest.approx(0.05)
    assert m.vis.map.zfar * m.stat.extent > 2 * np.linalg.norm([100, 80, 70])
    assert m.nlight >= 1 and m.ncam >= 2 + 2  # overview, top, and one chase camera per UAV
    assert m.opt.timestep == 0.002


def test_terrain_heights_are_exact():
    box = WorldBox((0.0, 100.0), (0.0, 80.0), (-10.0, 60.0))
    surface = peaks_surface(box)
    m = build_model(scenario(surface=surface))
    _, _, size, _, data = hfield_arrays(surface)
    np.testing.assert_allclose(m.hfield_data, data, atol=1e-7)  # float32 storage
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # A ray straight down hits the grid's height at a sample point (the hfield is exact there).
    geomid = np.zeros(1, np.int32)
    for iy, ix in [(8, 12), (3, 5), (10, 17)]:
        x, y = surface.x[ix], surface.y[iy]
        dist = mujoco.mj_ray(
            m, d, np.array([x, y, 100.0]), np.array([0, 0, -1.0]), None, 1, -1, geomid
        )
        assert 100.0 - dist == pytest.approx(surface.z[iy, ix], abs=1e-4 * size[2])


def test_rotational_damping_zeroed_translational_kept():
    m = build_model(scenario())
    for b in uav_index(m, ("u0", "u1"), airframe("os4")).dof:
        np.testing.assert_array_equal(m.dof_damping[b : b + 6], [0.05] * 3 + [0.0] * 3)


def test_uavs_do_not_collide_with_each_other_but_with_the_terrain():
    # Two UAVs at one point (the paper's Table 1 does this) and one on the ground.
    m = build_model(scenario(((10.0, 10.0, 20.0), (10.0, 10.0, 20.0), (40.0, 40.0, 0.02))))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    idx = uav_index(m, ("u0", "u1", "u2"), airframe("os4"))
    owners = {
        int(idx.geom_owner[g])
        for c in range(d.ncon)
        for g in (d.contact.geom1[c], d.contact.geom2[c])
    }
    assert owners == {-1, 2}  # the terrain and the grounded UAV only


def test_spec_can_be_inspected_before_compiling():
    spec = build_spec(scenario())
    assert isinstance(spec, mujoco.MjSpec)
    assert spec.key("hover") is not None
    assert len(load_spec("os4").actuators) == 4


def test_real_terrain_scene_compiles(capfd):
    pytest.importorskip("terrain.world")
    from pathlib import Path

    try:
        from harness.setup import load_scenario
    except ImportError:
        from harness.inputs import load_scenario
    sw = pytest.importorskip("terrain.scenario_world")
    build = getattr(sw, "build_scenario_world", None) or sw.world_of
    s = load_scenario(Path(__file__).parents[1] / "scenarios" / "complex.toml")
    world = build(s)
    m = scene.build_model(s, world)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for _ in range(20):
        mujoco.mj_step(m, d)
    out, err = capfd.readouterr()
    assert "WARNING" not in out + err
    assert d.ncon == 0  # every start is above the terrain
    # The heightfield is at true heights: a ray down hits the surface grid's height.
    surface = world.surface
    geomid = np.zeros(1, np.int32)
    rng = np.random.default_rng(0)
    for iy, ix in zip(
        rng.integers(1, len(surface.y) - 1, 20),
        rng.integers(1, len(surface.x) - 1, 20),
        strict=True,
    ):
        top = np.array([surface.x[ix], surface.y[iy], 5000.0])
        terrain_only = np.array([1, 0, 0, 0, 0, 0], np.uint8)  # geom group 0 (zones are 1)
        dist = mujoco.mj_ray(m, d, top, np.array([0, 0, -1.0]), terrain_only, 1, -1, geomid)
        assert 5000.0 - dist == pytest.approx(surface.z[iy, ix], abs=0.05)  # float32 data


def test_a_custom_model_with_welded_parts_and_no_other_joints(tmp_path):
    path = write_custom(tmp_path, [(0.2, 0.0), (0.0, 0.2), (-0.2, 0.0), (0.0, -0.2)])
    text = path.read_text().replace(
        "<freejoint/>",
        '<freejoint/><body name="cam" pos="0.1 0 0"><geom size="0.02" mass="0.1"/></body>',
    )
    path.write_text(text)
    from contract.flight import FlightParams

    assert airframe(str(path)).mass == pytest.approx(1.3)
    s = scenario(flight=FlightParams(quadrotor=str(path)))
    m = build_model(s)
    assert m.nbody == 3  # the welded part fused into each UAV's free body
    hinge = path.read_text().replace(
        '<geom size="0.02" mass="0.1"/>', '<joint type="hinge"/><geom size="0.02" mass="0.1"/>'
    )
    path.write_text(hinge)
    with pytest.raises(ScenarioError, match="no joint besides the free joint"):
        airframe(str(path))
