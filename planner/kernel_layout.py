"""The layout of the compiled planner's arrays (``planner.kernel``): the indices of the
parameters ``prm`` (float64: constants, then 0/1 flags, then vectors of 3) and of the integer
state ``ist``, the statuses a call returns with, and the kernels' numba options."""

# fmt: off
(DT, NMAX, EVERY, REACH, CLEAR, FLOOR, KREP, LREP, DSAFE, KREPU, LREPU, DSAFEU, SEP, DATT, G,
 KSE, KSW, LE, LW, UMAX, KZ, VH, VV, AH, AV, STAU, JMAX, FFTAU, ARRIVE, SETTLE, WAITLAG, LEASH,
 REFACC, FSPEED, GUIDE, WAIT, RELOC, FF, GOV, JERK, CAP, SPLINE) = range(42)
TARGET, LO, HI, TLO, THI = 42, 45, 48, 51, 54
NPRM = 57
# fmt: on
K_NEXT, STATUS, EVENTS, ZONEQ, BADUAV, REACHED, SETTLED = range(7)
PROGRESS, NEED_TERRAIN, DONE, BAD = 0, 1, 2, 3
# The kernels called only from other kernels: no Python wrapper to build (they take many arrays),
# and no cache of their own: the cached ``steps`` holds their code (``kernel.SOURCES_DIGEST``).
INNER = {
    "cache": False,
    "error_model": "numpy",
    "no_cpython_wrapper": True,
    "no_cfunc_wrapper": True,
}
