"""``kept``: a small least-recently-used memo over a plain dict, for what ``functools.lru_cache``
cannot hold: values whose arguments are unhashable (``flight.design.design``: an airframe with
arrays, keyed by its pickled value) or kept by a module by hand (a suite worker's loaded
missions and compiled scenes, ``harness.suite.worker``)."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import TypeVar

__all__ = ["kept"]

V = TypeVar("V")


def kept(cache: dict, key: Hashable, make: Callable[[], V], size: int) -> V:
    """``cache[key]``, made by ``make()`` when missing (nothing kept if it raises); the ``size``
    most recently asked keys kept (a dict keeps its insertion order: the key asked moves last,
    the first is the least recent)."""
    value = cache.pop(key) if key in cache else make()
    cache[key] = value
    while len(cache) > size:
        del cache[next(iter(cache))]
    return value
