"""Baselines from the literature, shipped as plug-ins beside the paper's planner.

Each is a planner function ``plan(scenario, world) -> planner.api.Plan`` registered as an entry
point of ``uavform.planners`` in the project's ``pyproject.toml``, loaded and checked exactly as a
user's planner is (``planner.plugins``), flown and scored by the same harness:

- ``virtual_structure`` (Lewis and Tan 1997): the formation as one rigid structure whose origin
  follows the leader's global path (OMPL's RRT*, Karaman and Frazzoli 2011), the slots as
  references along it, timed to the limits (``virtual_structure``, ``global_path``);
- ``consensus_cbf``: distributed consensus formation control (Ren and Beard 2008) behind a
  control-barrier-function safety filter for the UAVs, the terrain and the zones (Wang, Ames and
  Egerstedt 2017), its quadratic programs solved by Clarabel (``consensus_cbf``).

docs/baselines.md says how each is built and tuned, and what it reproduces of its paper.
"""
