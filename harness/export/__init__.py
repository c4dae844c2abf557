"""Missions out: a finished run's plan and flight as files other tools read.

``export_run(run_dir, fmt, out)`` (what ``uavform export`` does) writes, for every UAV:

- ``csv``: ``plan/<uav>.csv`` and ``flight/<uav>.csv`` (``harness.export.tables``), columns
  t, x, y, z, vx, vy, vz, ax, ay, az, yaw in ENU metres; ``plan/`` is itself a plan that
  ``uavform fly --plan OUT/plan`` reads back;
- ``qgc``: ``<uav>.plan``, QGroundControl's JSON plan (``harness.export.qgc``);
- ``wpl``: ``<uav>.waypoints``, the MAVLink plain-text mission (QGC WPL 110), and
  ``fence.waypoints`` (``harness.export.wpl``);
- ``rerun``: ``run.rrd``, a Rerun recording of the scene, the paths, the poses, the slots and
  the errors over time (``harness.export.rerun_log``);
- ``mcap``: ``run.mcap``, the same as an MCAP log of Foxglove's JSON messages
  (``harness.export.mcap_log``);

the mission formats from waypoints decimated within a tolerance of the plan, with a take-off
first and a landing (or return to launch) last (``harness.export.mission``), placed on WGS84
through the scenario's origin (``terrain.geo``); the logs from ``harness.export.run_log`` (they
need the ``export`` extra: rerun-sdk, mcap). The run folder is read, checked, by ``harness.run_folder.RunFolder.read``.
"""

from __future__ import annotations

from .mission import ALTITUDE_FRAMES, MissionOptions
from .run_export import FORMATS, export_run

__all__ = ["ALTITUDE_FRAMES", "FORMATS", "MissionOptions", "export_run"]
