"""How a plug-in is named and found: the one copy of the name resolution that planners
(``planner.plugins``) and controllers (``flight.controllers``) share.

A plug-in is named by one of, tried in this order:

- a built-in (the caller's own list, resolved by the caller before this module is asked);
- an entry point of the caller's group (a package declares, in its ``pyproject.toml``,
  ``[project.entry-points."GROUP"] mine = "pkg.mod:thing"``);
- ``module:thing`` (an importable module) or ``path/to/file.py:thing`` (a file, relative to
  the folder ``resolve`` maps it from: the scenario's for a controller, the working folder for
  a planner).

``find_plugin`` returns what the name denotes with the ``module:thing`` it resolves to and its
package's version (``package_version``: "unknown" where there is none), or raises the caller's
``LookupError`` subclass with one line saying which names were tried and what failed.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, packages_distributions, version
from pathlib import Path
from typing import Any

__all__ = ["Found", "PluginKind", "find_plugin", "package_version"]


@dataclass(frozen=True)
class PluginKind:
    """What the caller looks for: how its messages name it and how a found thing is checked."""

    what: str  # "planner", "controller": the messages' word
    group: str  # the entry-point group
    builtins: tuple[str, ...]  # the built-ins' names (the not-found message lists them)
    thing: str  # "function", "class": what ``module:thing`` must name
    form: str  # how the messages write ``module:thing``'s thing: "function", "Class"
    accepts: Callable[[Any], bool]  # whether a found object is one
    error: type[LookupError]  # raised when the name denotes nothing usable


@dataclass(frozen=True)
class Found:
    """A plug-in found by name."""

    obj: Any  # the function or class the name denotes
    target: str  # "module:thing" (an entry point's value, or the name as given)
    version: str  # its package's version ("unknown" where there is none)


def find_plugin(
    name: str,
    kind: PluginKind,
    entry_points: Callable[..., Iterable[Any]],
    *,
    resolve: Callable[[str], Path] | None = None,
) -> Found:
    """The plug-in ``name`` (not a built-in: the caller has tried those): an entry point of
    ``kind.group`` (``entry_points`` is ``importlib.metadata.entry_points``, passed in so that
    a test can replace the caller's), else ``module:thing`` or ``file.py:thing``."""
    eps = list(entry_points(group=kind.group))
    found = [ep for ep in eps if ep.name == name]
    if found:
        ep = found[0]
        try:
            obj = ep.load()
        except Exception as err:
            raise kind.error(f"{kind.what} {name!r}: entry point {ep.value} fails: {err}") from None
        _check(obj, name, kind, ep.value)
        return Found(obj, ep.value, package_version(ep.value.split(":")[0]))
    if ":" not in name:
        known = sorted({*kind.builtins, *(ep.name for ep in eps)})
        raise kind.error(
            f"no {kind.what} {name!r} (known: {', '.join(known)}; or give module:{kind.form} "
            f"or path/to/file.py:{kind.form})"
        )
    module_name, _, attr = name.rpartition(":")
    module = _import(module_name, name, kind, resolve)
    obj = getattr(module, attr, None)
    if obj is None:
        raise kind.error(f"{kind.what} {name!r}: {module_name} has no {kind.thing} {attr!r}")
    _check(obj, name, kind, module_name)
    return Found(obj, name, package_version(module.__name__))


def _check(obj: Any, name: str, kind: PluginKind, where: str) -> None:
    if not kind.accepts(obj):
        raise kind.error(
            f"{kind.what} {name!r}: {where} gives {type(obj).__name__} {obj!r:.60}, not a "
            f"{kind.what} {kind.thing}"
        )


def _import(module_name: str, name: str, kind: PluginKind, resolve) -> Any:
    if module_name.endswith(".py"):
        path = Path(resolve(module_name) if resolve is not None else module_name)
        if not path.is_file():
            raise kind.error(f"{kind.what} {name!r}: no such file {path!s}")
        key = f"uavform_plugin_{abs(hash(str(path.resolve())))}"
        spec = importlib.util.spec_from_file_location(key, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[key] = module
        try:
            spec.loader.exec_module(module)
        except Exception as err:
            raise kind.error(f"{kind.what} {name!r}: {module_name} fails to load: {err}") from None
        return module
    try:
        return importlib.import_module(module_name)
    except Exception as err:
        raise kind.error(f"{kind.what} {name!r}: cannot import {module_name}: {err}") from None


@functools.cache
def package_version(module: str) -> str:
    """The version of the installed package that provides ``module`` ("unknown": none),
    looked up once per module and process (``_distributions``)."""
    for dist in _distributions().get(module.split(".")[0], []):
        try:
            return version(dist)
        except PackageNotFoundError:
            continue
    return "unknown"


@functools.cache
def _distributions() -> dict[str, list[str]]:
    """``importlib.metadata.packages_distributions()``, read once per process: it parses every
    installed distribution's metadata (0.3 s on this project's environment), and a suite's
    worker asked for a version once per mission it flew."""
    return packages_distributions()
