"""contract: what every stage of the pipeline shares, below all of them.

The scenario schema (``contract.scenario.Scenario`` and the parameter dataclasses of each
table: ``world``, ``planning``, ``flight``, ``scoring``), its reader (``read_scenario``, key
checks only; the one complete loader is ``harness.setup.load_setup``), the checked ``Setup``
(scenario, world, airframe) it returns (``contract.setup``), the one error for bad input
(``contract.errors.ScenarioError``), atomic file writes (``contract.atomic``) and a small
memo (``contract.memo``).
Standard library and numpy only: every stage may import it, it imports no stage.

Each key of a table is documented beside its field: the field's trailing comment, or else the
comment lines right above it. A numeric key's unit and physical range are its metadata's
``contract.ranges.Range`` (checked as the key is read) and its comment is its meaning; any other
key's comment is written ``UNIT, meaning`` (``-``: no unit). ``docs/scenario.md``, the
reference of every key, is generated from them, the types and the defaults
(``python scripts/scenario_reference.py``).
"""
