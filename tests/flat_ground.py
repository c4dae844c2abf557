"""The flat ground the flight and model tests fly over: each test file's ``scenario()`` builds a
flat world for its scenario and ``remember``s it; ``ground(s)`` gives it back (any other
scenario, such as a ``replace``d copy: its box flat at 0 m, sampled every 10 m), and ``fly``,
``build_model`` and ``build_spec`` hand it to the stages as their world."""

from __future__ import annotations

from flight import loop
from mjcf import scene
from mjcf.flat import flat_surface, flat_world

_GROUND: dict = {}  # id(scenario) -> (scenario, its flat world); the scenario kept alive


def remember(s, world):
    """``s``, with ``world`` as the ground ``ground(s)`` gives back."""
    _GROUND[id(s)] = (s, world)
    return s


def ground(s):
    """The flat world remembered for s (else the box flat at 0, every 10 m)."""
    if id(s) in _GROUND:
        return _GROUND[id(s)][1]
    return flat_world(s, flat_surface(s.world, 10.0))


def fly(s, plan, **kw):
    """``flight.loop.fly`` over s's flat world."""
    return loop.fly(s, plan, world=ground(s), **kw)


def build_model(s, **kw):
    """``mjcf.scene.build_model`` over s's flat world."""
    return scene.build_model(s, ground(s), **kw)


def build_spec(s, **kw):
    """``mjcf.scene.build_spec`` over s's flat world."""
    return scene.build_spec(s, ground(s), **kw)
