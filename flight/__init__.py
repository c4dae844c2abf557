"""flight: the plans flown in MuJoCo (Chen et al. 2014, Sec. 5).

``flight.loop.fly(scenario, plan) -> Flight``: the reference (cubic Hermite of the plan,
``flight.reference``), the cascaded PD controllers (``flight.control``) and the Eq. 28 mixer
(``flight.mixer``), wind and disturbances (``flight.wind``, ``flight.disturbances``), crash
detection (``flight.crashes``) and the simulation loop over the scene of ``mjcf``, compiled
with numba, MuJoCo's ``mj_step`` included (``flight.compiled``, ``flight.loop_kernel``,
``flight.tick_kernel``; the numpy tick is the reference), and the
flight's speed benchmark (``flight.bench``). It knows MuJoCo, numba, ``mjcf``, ``terrain`` and
the contract; nothing of scores, figures or campaigns.
"""
