"""mjcf: the MuJoCo models: the quadrotor MJCF (``assets/``, ``quadrotor``), the scene of all
UAVs over the terrain (``scene``), assembled with ``mujoco.MjSpec``, and what the flight sets
on it (``options``); ``flat`` gives scenes a flat ground without a terrain model. It knows
MuJoCo, ``terrain`` and the contract.
"""
