"""The one loader: every check of a scenario, in one pass, cheapest first, into one ``Setup``.

``load_setup(source)`` takes a scenario file (TOML, or a run's ``scenario.json``), a dict shaped
like the TOML file, or a ``Scenario`` already parsed, and returns ``contract.setup.Setup``
(scenario, world, airframe) after:

1. the keys (``contract.scenario``: types, ranges, the flight's rate ratios, cross-key rules);
2. the cost estimate against ``[caps]`` (``contract.caps``), before anything is built;
3. the files it names, unread (``harness.inputs.check_files``);
4. the formation (slots apart by the separation, within the box's reach) and the scoring's
   exclusion radii;
5. the world built (``terrain``) and the points checked on it: every start and the target
   inside the box, above terrain + clearance, outside every zone and the repulsion band;
6. the quadrotor model compiled and its airframe checked (``mjcf.checks``; MuJoCo is imported
   here only, so ``load_scenario``, which stops after 5, never imports it).

Each refusal is one ``ScenarioError`` line, ``FILE: KEY: problem``. The checks run with numpy's
overflow, division by zero and invalid operations raised, and every ``RuntimeWarning`` as an
error (``_numeric``): a value a check cannot compute with is refused in that line, naming the
check's key, and never reaches the console as a warning. Nothing is written by any of them.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from contract.caps import check_costs
from contract.errors import ScenarioError
from contract.scenario import Scenario, parse_scenario, read_scenario
from contract.setup import Setup

from .inputs import check_files, check_formation, check_points

__all__ = ["Setup", "load_scenario", "load_setup", "scenario_from_dict"]


def load_setup(
    source: Scenario | str | Path | dict,
    *,
    airframe: bool = True,
    base_dir: str = ".",
    name: str = "scenario",
) -> Setup:
    """The checked ``Setup`` of ``source`` (see the module's text). ``airframe=False`` stops
    before the quadrotor model (no MuJoCo). ``base_dir`` and ``name`` apply to a dict only: the
    folder its relative paths are read from, and its name when it names none."""
    file = None
    if isinstance(source, dict):
        scenario = parse_scenario(source, base_dir=base_dir, source="<memory>", default_name=name)
    elif isinstance(source, Scenario):
        scenario = source
    else:
        file = str(source)
        scenario = read_scenario(source)
    try:
        return _checked(scenario, airframe)
    except ScenarioError as err:
        raise (err.with_file(file) if file is not None else err) from None


def load_scenario(path: str | Path) -> Scenario:
    """A scenario file read and checked (every check but the quadrotor model's)."""
    return load_setup(path, airframe=False).scenario


def scenario_from_dict(
    data: dict, *, base_dir: str = ".", source: str = "<memory>", default_name: str = "scenario"
) -> Scenario:
    """A scenario given as a dict shaped like the TOML file, parsed and checked (as
    ``load_scenario``)."""
    scenario = parse_scenario(data, base_dir=base_dir, source=source, default_name=default_name)
    return load_setup(scenario, airframe=False).scenario


def _checked(s: Scenario, airframe: bool) -> Setup:
    from scoring.rigid import check_excuse_radii

    with _numeric("[caps]"):
        check_costs(s)
    check_files(s)
    with _numeric("[formation]"):
        check_formation(s)
    with _numeric("[bounds]"):
        check_excuse_radii(s)
    with _numeric("[terrain]"):
        world = _world(s)
    with _numeric("[[uav]] start"):
        check_points(s, world)
    frame = None
    if airframe:
        from mjcf.checks import check_model  # MuJoCo: imported for the airframe only

        with _numeric("[flight] quadrotor"):
            frame = check_model(s)
    return Setup(scenario=s, world=world, airframe=frame)


@contextlib.contextmanager
def _numeric(key: str) -> Iterator[None]:
    """numpy's floating-point trouble (underflow aside: a Gaussian's tail is 0, rightly) and
    any ``RuntimeWarning`` inside the block as a ``ScenarioError`` naming ``key``."""
    with warnings.catch_warnings(), np.errstate(over="raise", divide="raise", invalid="raise"):
        warnings.simplefilter("error", RuntimeWarning)
        try:
            yield
        except (FloatingPointError, RuntimeWarning) as err:
            raise ScenarioError(
                f"a value the checks cannot compute with ({err})", key=key
            ) from None


def _world(s: Scenario) -> Any:
    """The scenario's world, built once (``terrain``); a terrain that cannot be built is one
    line naming ``[terrain]``."""
    from terrain.scenario_world import build_scenario_world

    try:
        with np.errstate(all="ignore"):
            return build_scenario_world(s)
    except ScenarioError:
        raise  # already one line naming its key (a raster's own refusal)
    except (ValueError, FloatingPointError) as err:  # e.g. a surface that is not finite
        raise ScenarioError(f"the terrain cannot be built: {err}", key="[terrain]") from None
