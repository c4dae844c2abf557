"""MuJoCo's own log file: never in the user's working directory.

MuJoCo appends its warnings and errors to ``MUJOCO_LOG.TXT`` in the current directory by default.
The CLI and every campaign worker call ``mujoco_log_off`` first: no file is written. MuJoCo's
errors are raised as exceptions, which the CLI reports on one line; its warnings while the
quadrotor model is read and compiled (a NaN in the XML ...) are collected by
``mjcf.quadrotor.mujoco_warnings`` and put into the model check's refusal, never printed.
"""

from __future__ import annotations


def mujoco_log_off() -> None:
    """Turn MuJoCo's log file off for this process (its console output stays)."""
    try:
        import mujoco
    except ImportError:  # pragma: no cover - mujoco is a dependency
        return
    config = mujoco.MjLogConfig.get()
    config.logto_file = False
    config.set()
