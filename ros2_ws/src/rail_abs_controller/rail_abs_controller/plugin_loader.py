"""Find controller plugins: by entry-point name or by `module:Class` path."""

from __future__ import annotations

import functools
import importlib
from importlib.metadata import EntryPoint, entry_points

from rail_abs_controller.api import OPTIONAL_INPUTS, Controller
from rail_abs_controller.errors import PluginInterfaceError, PluginNotFoundError

GROUP = "rail_abs_controller.plugins"


def available() -> list[str]:
    """Names registered in the entry-point group."""
    return sorted(_registered())


@functools.cache
def _registered() -> dict[str, EntryPoint]:
    """The group's entry points by name, read once per process (a read scans every installed
    distribution's metadata, some 10 ms: a sweep checks each case's plugin)."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def load(name: str) -> type[Controller]:
    """The controller class registered as `name`, or named by a `package.module:Class` path."""
    if ":" in name:
        return _check(name, _import_path(name))
    if (ep := _registered().get(name)) is not None:
        return _check(name, ep.load())
    msg = f"plugin = {name!r}: no such controller; registered: {available()}, or give module:Class"
    raise PluginNotFoundError(msg)


def _import_path(path: str) -> object:
    module_name, _, attr = path.partition(":")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        msg = f"plugin = {path!r}: cannot import it ({exc})"
        raise PluginNotFoundError(msg) from exc


def _check(name: str, obj: object) -> type[Controller]:
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        msg = f"plugin = {name!r}: {obj!r} is not a rail_abs_controller.api.Controller subclass"
        raise PluginNotFoundError(msg)
    unknown = sorted(set(obj.INPUTS) - set(OPTIONAL_INPUTS))
    if unknown:
        msg = f"plugin = {name!r}: INPUTS {unknown} unknown; allowed: {list(OPTIONAL_INPUTS)}"
        raise PluginInterfaceError(msg)
    return obj
