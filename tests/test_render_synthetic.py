"""Synthetic run data of the shapes of a run folder's files, with known errors, for the figure, render and
video tests (and a throwaway MuJoCo scene standing in for ``mjcf.scene.build_model``).

The world: a 3 x 3 km box over two Gaussian hills, a radar dome and a weather cylinder; the
leader flies a straight line at 10 m/s for 300 s; wingman i sits at T*_i + m_i(t) u_i, so its
formation error is exactly m_i(t) = 300 exp(-t / 20) + 1 + 0.5 sin(0.3 t + i); every flown
position is the reference plus a 0.3 m circle, so the tracking error is exactly 0.3 m.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from contract.planning import Limits
from contract.scenario import UAV, Target
from contract.scoring import Bounds
from contract.setup import Setup
from contract.world import WorldBox, Zone

NAMES = ("lead", "wingman1", "wingman2", "wingman3", "wingman4")
SLOTS = np.array(
    [(-100.0, 173.2, 0.0), (-100.0, -173.2, 0.0), (-200.0, 346.4, 0.0), (-200.0, -346.4, 0.0)]
)
TRACK_ERR = 0.3  # m, the flown offset from the reference
INFLUENCE = (2, 150.0, 170.0)  # wingman 2 is inside a repulsion range for 150 s <= t < 170 s


def formation_magnitude(t: np.ndarray, i: int) -> np.ndarray:
    """m, the formation error of wingman i (1..4) at plan times t."""
    return 300.0 * np.exp(-t / 20.0) + 1.0 + 0.5 * np.sin(0.3 * t + i)


@dataclass(frozen=True)
class SynthScenario:
    name: str
    world: WorldBox
    uav: tuple[UAV, ...]
    target: Target
    zones: tuple[Zone, ...]
    world_model: SimpleNamespace  # the synthetic terrain (``make_setup`` passes it as the world)
    limits: Limits = field(default_factory=Limits)
    bounds: Bounds = field(
        default_factory=lambda: Bounds(tracking_error_max=1.0, formation_error_max=2.0)
    )

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(u.name for u in self.uav)


def make_scenario(n_uav: int = 5) -> SynthScenario:
    x = np.linspace(0.0, 3000.0, 61)
    y = np.linspace(0.0, 3000.0, 61)
    X, Y = np.meshgrid(x, y)
    z = 500.0 * np.exp(-((X - 2400) ** 2 + (Y - 900) ** 2) / (2 * 350.0**2)) + 350.0 * np.exp(
        -((X - 700) ** 2 + (Y - 2300) ** 2) / (2 * 300.0**2)
    )
    starts = [
        (400.0, 400.0, 500.0),
        (300.0, 900.0, 450.0),
        (900.0, 250.0, 450.0),
        (200.0, 300.0, 400.0),
        (600.0, 100.0, 400.0),
    ][:n_uav]
    return SynthScenario(
        name="synthetic",
        world=WorldBox(x=(0.0, 3000.0), y=(0.0, 3000.0), z=(-50.0, 1000.0)),
        uav=tuple(UAV(n, s) for n, s in zip(NAMES, starts, strict=False)),
        target=Target((2521.3, 2521.3, 650.0)),
        zones=(
            Zone("radar", (1500.0, 2300.0), 300.0),
            Zone("weather", (2300.0, 1600.0), 200.0, (0.0, 900.0)),
        ),
        world_model=SimpleNamespace(surface=SimpleNamespace(x=x, y=y, z=z)),
    )


def make_setup(n_uav: int = 5) -> Setup:
    """The synthetic scenario with its synthetic world, as the render and figure code takes it."""
    scenario = make_scenario(n_uav)
    return Setup(scenario=scenario, world=scenario.world_model)


def make_checked_setup(n_uav: int = 5) -> Setup:
    """The synthetic mission as a real, checked ``Setup`` (``harness.setup.load_setup``): its
    box, starts, target, zones and slots (``SLOTS``) over the same two hills, for what judges
    the formation (``harness.render.views.steady_time``)."""
    from harness.setup import load_setup

    sc = make_scenario(n_uav)
    zones = [{"kind": z.kind, "center": list(z.center), "radius": z.radius}
             | ({"z": list(z.z)} if z.z else {}) for z in sc.zones]  # fmt: skip
    peaks = [{"x": 2400.0, "y": 900.0, "height": 500.0, "sigma": 350.0},
             {"x": 700.0, "y": 2300.0, "height": 350.0, "sigma": 300.0}]  # fmt: skip
    data = {
        "name": sc.name,
        "world": {"x": list(sc.world.x), "y": list(sc.world.y), "z": list(sc.world.z)},
        "terrain": {"kind": "peaks", "resolution": 50.0, "peaks": peaks},
        "zones": zones,
        "formation": {"shape": "custom", "slots": SLOTS[: n_uav - 1].tolist()},
        "uav": [{"name": u.name, "start": list(u.start)} for u in sc.uav],
        "target": {"position": list(sc.target.position)},
        "bounds": {"tracking_error_max": 1.0, "formation_error_max": 2.0},
    }
    return load_setup(data, airframe=False)


def make_plan(scenario: SynthScenario, dt: float = 0.5, duration: float = 300.0) -> SimpleNamespace:
    t = np.arange(0.0, duration + 1e-9, dt)
    u = len(scenario.uav)
    heading = np.array([np.sqrt(0.5), np.sqrt(0.5), 0.0])
    lead = np.array(scenario.uav[0].start) + np.outer(t, 10.0 * heading + [0, 0, 0.5])
    rot = np.array([[heading[0], -heading[1], 0.0], [heading[1], heading[0], 0.0], [0.0, 0.0, 1.0]])
    p = np.empty((u, len(t), 3))
    target = np.empty_like(p)
    p[0] = target[0] = lead
    formed = np.full(u, np.nan)
    for i in range(1, u):
        target[i] = lead + rot @ SLOTS[i - 1]
        direction = np.array([np.cos(i), np.sin(i), 0.3])
        direction /= np.linalg.norm(direction)
        m = formation_magnitude(t, i)
        p[i] = target[i] + m[:, None] * direction
        formed[i] = t[np.argmax(m < 3.0)]
    influence = np.zeros((u, len(t)), bool)
    if u > INFLUENCE[0]:
        influence[INFLUENCE[0]] = (t >= INFLUENCE[1]) & (t < INFLUENCE[2])
    v = np.gradient(p, t, axis=1)
    a = np.gradient(v, t, axis=1)
    return SimpleNamespace(
        t=t,
        names=np.array(scenario.names),
        p=p,
        v=v,
        a=a,
        target=target,
        influence=influence,
        formed_time=formed,
        reached=True,
    )


def make_flight(plan: SimpleNamespace, dt: float = 0.1) -> SimpleNamespace:
    t = np.arange(plan.t[0], plan.t[-1] + 1e-9, dt)
    u = plan.p.shape[0]
    ref_p = np.stack(
        [np.stack([np.interp(t, plan.t, plan.p[i, :, k]) for k in range(3)], -1) for i in range(u)]
    )
    circle = TRACK_ERR * np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], -1)
    p = ref_p + circle[None]
    rpy = np.zeros_like(p)
    rpy[..., 0] = 0.05 * np.sin(t)
    rpy[..., 1] = 0.1
    rpy[..., 2] = np.pi / 4
    return SimpleNamespace(
        t=t,
        names=plan.names,
        p=p,
        v=np.gradient(p, t, axis=1),
        rpy=rpy,
        rotor_speed=np.full((u, len(t), 4), 400.0),
        ref_p=ref_p,
        ref_v=np.gradient(ref_p, t, axis=1),
        crash_time=np.full(u, np.nan),
        crash_reason=[""] * u,
    )


def make_model(source: Setup | SynthScenario, sep: str = "/"):
    """A throwaway scene of a synthetic setup (or scenario): the terrain as a heightfield at
    true heights, zones, one small quadrotor-like body with a free joint per UAV named
    ``<name><sep>base``."""
    import mujoco

    if isinstance(source, Setup):
        scenario, surf = source.scenario, source.world.surface
    else:
        scenario, surf = source, source.world_model.surface
    s = mujoco.MjSpec()
    z = np.asarray(surf.z)
    lo, hi = float(z.min()), float(z.max())
    (x0, x1), (y0, y1) = scenario.world.x, scenario.world.y
    hf = s.add_hfield(
        name="terrain",
        nrow=z.shape[0],
        ncol=z.shape[1],
        size=[(x1 - x0) / 2, (y1 - y0) / 2, hi - lo, 10.0],
    )
    hf.userdata = ((z - lo) / (hi - lo)).ravel().tolist()
    s.worldbody.add_geom(
        name="terrain",
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname="terrain",
        pos=[(x0 + x1) / 2, (y0 + y1) / 2, lo],
        rgba=[0.45, 0.55, 0.35, 1.0],
    )
    s.worldbody.add_light(
        pos=[1500, 1500, 4000], dir=[0.2, 0.2, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    for zone in scenario.zones:
        if zone.kind == "radar":
            s.worldbody.add_geom(
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[zone.radius, 0, 0],
                pos=[*zone.center, 300.0],
                rgba=[1, 0, 0, 0.2],
                contype=0,
                conaffinity=0,
            )
        else:
            h = (zone.z[1] - zone.z[0]) / 2
            s.worldbody.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[zone.radius, h, 0],
                pos=[*zone.center, zone.z[0] + h],
                rgba=[0, 0, 1, 0.2],
                contype=0,
                conaffinity=0,
            )
    for u in scenario.uav:
        b = s.worldbody.add_body(name=f"{u.name}{sep}base", pos=list(u.start))
        b.add_freejoint(name=f"{u.name}{sep}root")
        b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, 0.04], mass=0.6)
        for ax, ay in ((0.25, 0), (0, 0.25), (-0.25, 0), (0, -0.25)):
            b.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[0.1, 0.01, 0],
                pos=[ax, ay, 0.05],
                mass=0.01,
            )
    return s.compile()


def test_synthetic_errors_are_the_stated_ones():
    sc = make_scenario()
    plan = make_plan(sc)
    flight = make_flight(plan)
    err = np.linalg.norm(plan.p - plan.target, axis=-1)
    for i in range(1, 5):
        np.testing.assert_allclose(err[i], formation_magnitude(plan.t, i), rtol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(flight.p - flight.ref_p, axis=-1), TRACK_ERR, atol=1e-9
    )
    assert np.all(np.isfinite(plan.formed_time[1:])) and np.isnan(plan.formed_time[0])
