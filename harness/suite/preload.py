"""Imported once by the forkserver of a suite's local pool (``multiprocessing``'s
``set_forkserver_preload``, ``harness.campaign.backends.LocalBackend``), so that every worker is
forked with the pipeline's modules imported and numba's kernels (the planner's, both methods,
and the flight's loop) loaded from numba's cache: no worker pays the imports or the kernels'
load itself (about 2 s of a core each, measured). Importing it has that effect and no other;
where it fails (no cache to write, a kernel that does not compile) each worker loads what it
needs itself, as it would without it: the forkserver ignores an import that fails.
"""

from __future__ import annotations

import flight.loop  # noqa: F401  (the flight, MuJoCo)
import harness.pipeline
import harness.setup
import harness.suite.worker  # noqa: F401
import scoring  # noqa: F401
from flight.compiled import warm as _warm_flight
from planner.compiled import warm as _warm_planner

_warm_planner()
_warm_flight()
