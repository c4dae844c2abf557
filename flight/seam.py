"""The one seam between the flight's kernels and what cannot run interpreted: MuJoCo's step and
the read of an ``mjData`` field, by address.

Compiled (numba), ``mj_step(fn, m, d)`` calls the C function ``void fn(const mjModel*,
mjData*)`` at address ``fn`` (libmujoco's ``mj_step``, the one the bindings loaded) and
``int32_at(address)`` loads the int32 there (``mjData.ncon``). With numba's JIT disabled
(``NUMBA_DISABLE_JIT=1``: the kernels run as the Python functions they are written as) the
same names are Python: ``mj_step`` calls ``mujoco.mj_step`` on the ``MjModel`` and ``MjData``
registered under those addresses (``register``), ``int32_at`` reads the int32 through ctypes.
The choice is made once, at import, from ``numba.config.DISABLE_JIT``.

A MuJoCo *error* (``mju_error``) inside a compiled ``mj_step`` is not turned into
``mujoco.FatalError`` as the bindings do: MuJoCo's default handler prints "ERROR: ..." and
ends the process with status 1 (the scene's models are sized so that it does not happen); the
interpreted ``mj_step`` raises it as an exception.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
import weakref

import numba

__all__ = ["INTERPRETED", "int32_at", "mj_step", "mj_step_address", "ncon_offset", "register"]

INTERPRETED = bool(numba.config.DISABLE_JIT)
# interpreted: (mjModel*, mjData*) -> weak references to their (MjModel, MjData)
_MODELS: dict[tuple[int, int], tuple[weakref.ref, weakref.ref]] = {}


def register(m, d) -> None:
    """Make ``(m, d)`` reachable by their addresses for the interpreted ``mj_step``, held
    weakly (the flight that registers them keeps them alive while its kernel runs); compiled,
    nothing: the kernel calls MuJoCo by address. (It once held every flight's model and data
    for the process's life, about 6 MB a flight.)"""
    if not INTERPRETED:
        return
    for key in [k for k, (wm, wd) in _MODELS.items() if wm() is None or wd() is None]:
        del _MODELS[key]
    _MODELS[(m._address, d._address)] = (weakref.ref(m), weakref.ref(d))


if INTERPRETED:

    def int32_at(address):
        """The int32 stored at an integer address."""
        return ctypes.c_int32.from_address(address).value

    def mj_step(fn, m, d):
        """``mujoco.mj_step`` of the registered model and data at addresses m, d."""
        import mujoco

        model, data = (ref() for ref in _MODELS[(m, d)])
        mujoco.mj_step(model, data)

else:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def int32_at(typingctx, address):
        """The int32 stored at an integer address."""
        sig = types.int32(types.int64)

        def codegen(context, builder, signature, args):
            ptr = builder.inttoptr(args[0], ir.IntType(32).as_pointer())
            return builder.load(ptr)

        return sig, codegen

    @intrinsic
    def mj_step(typingctx, fn, m, d):
        """Call the C function ``void fn(const mjModel* m, mjData* d)`` at address ``fn``."""
        sig = types.void(types.int64, types.int64, types.int64)

        def codegen(context, builder, signature, args):
            void_p = ir.IntType(8).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [void_p, void_p])
            f = builder.inttoptr(args[0], fnty.as_pointer())
            builder.call(f, [builder.inttoptr(args[1], void_p), builder.inttoptr(args[2], void_p)])
            return context.get_dummy_value()

        return sig, codegen


@functools.cache
def _libmujoco() -> ctypes.CDLL:
    """The libmujoco the bindings loaded (beside ``mujoco/__init__.py``; opening a loaded
    library again returns it, with its global state: handlers, callbacks)."""
    import mujoco

    paths = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.*")))
    if not paths:
        raise RuntimeError("flight.seam: no libmujoco beside the mujoco package")
    return ctypes.CDLL(paths[0])


def mj_step_address() -> int:
    """The address of libmujoco's ``mj_step``."""
    return ctypes.cast(_libmujoco().mj_step, ctypes.c_void_p).value


@functools.cache
def ncon_offset() -> int:
    """The byte offset of ``ncon`` in ``mjData``: the first field after ``timer[mjNTIMER]``
    (mjdata.h), checked against ``MjData.ncon`` on a probe whose contacts come and go."""
    import mujoco

    probe = mujoco.MjModel.from_xml_string(_PROBE)
    d = mujoco.MjData(probe)
    n_timer = int(mujoco.mjtTimer.mjNTIMER)
    stride = d.timer.duration.strides[0]
    off = d.timer.duration.ctypes.data + n_timer * stride - d._address
    seen = set()
    for _ in range(400):
        mujoco.mj_step(probe, d)
        if ctypes.c_int32.from_address(d._address + off).value != d.ncon:
            raise RuntimeError("flight.seam: mjData.ncon is not where mjdata.h puts it")
        seen.add(d.ncon)
    if len(seen) < 3:
        raise RuntimeError(f"flight.seam: the ncon probe saw only {sorted(seen)} contacts")
    return off


# Two spheres falling on a plane, one after the other: 0, 1, then 2 contacts.
_PROBE = """<mujoco><worldbody><geom type="plane" size="5 5 .1"/>
<body pos="0 0 0.2"><freejoint/><geom type="sphere" size=".1"/></body>
<body pos="1 0 0.6"><freejoint/><geom type="sphere" size=".1"/></body></worldbody></mujoco>"""
