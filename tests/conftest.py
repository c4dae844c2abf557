"""Shared test set-up: offscreen rendering through EGL, the non-interactive matplotlib backend."""

from __future__ import annotations

import os

# Before anything imports mujoco or matplotlib.pyplot.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")
