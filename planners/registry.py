"""The back-end registry: one small protocol, registered by name (docs/architecture.md).

A back-end is a class with a :class:`BackendInfo` (what it supports), an options class (its
own options, :mod:`planners.options`) and ``solve``. Built-in back-ends are registered as
``"module:Class"`` paths, so heavy dependencies load only when a back-end is used. A new one is
added with :func:`register`, by an installed package's entry point in the group
``hexapose.backends``, or by the ``HEXAPOSE_BACKENDS`` variable, and is then found by every
surface (API and its schema, SDK, CLI, compare) without any other module being edited.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from importlib.metadata import entry_points
from typing import ClassVar, Protocol

from .errors import FieldError, UnknownNameError
from .options import BackendOptions, OptionSpec


@dataclass(frozen=True)
class BackendInfo:
    name: str
    summary: str
    baseline: bool = False
    fixed_duration: bool = True
    minimal_duration: bool = True
    moving_start: bool = False
    paths: tuple[str, ...] = ("euler", "geodesic")
    jerk_limits: bool = True  # honours a joint jerk limit (else a request with one is refused)
    heavy: bool = False  # seconds rather than milliseconds: the service runs it in its heavy lane


class Registered(Protocol):
    """What the registry knows of a back-end: what it supports and its own options. The full
    protocol, with ``solve``, is :class:`planners.planning.Backend`."""

    info: ClassVar[BackendInfo]
    options: ClassVar[type[BackendOptions]]  # its own options, declared once


Factory = Callable[[], Registered]

_REGISTRY: dict[str, str | Factory] = {
    "quintic": "planners.backends.quintic:QuinticBackend",
    "toppra": "planners.backends.toppra:ToppraBackend",
    "ruckig": "planners.backends.ruckig:RuckigBackend",
    "optimal": "planners.backends.optimal:OptimalBackend",
    "auto": "planners.backends.auto:AutoBackend",
    "step": "planners.backends.baselines:StepBackend",
    "linear": "planners.backends.baselines:LinearBackend",
}


PLUGIN_GROUP = "hexapose.backends"  # entry points: name = "module:Class"
PLUGIN_ENV = "HEXAPOSE_BACKENDS"  # "name=module:Class,name2=module:Class"
_plugins_loaded = False


def _load_plugins() -> None:
    """Back-ends of installed packages (entry points of :data:`PLUGIN_GROUP`) and of the
    :data:`PLUGIN_ENV` variable, registered once, the first time the registry is read. A
    plugin never replaces a built-in back-end."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    found = {ep.name: ep.value for ep in entry_points(group=PLUGIN_GROUP)}
    for item in filter(None, (s.strip() for s in os.environ.get(PLUGIN_ENV, "").split(","))):
        name, sep, target = item.partition("=")
        if not sep or ":" not in target:
            raise FieldError((PLUGIN_ENV,), f"{item!r} is not name=module:Class")
        found[name.strip()] = target.strip()
    for name, target in found.items():
        _REGISTRY.setdefault(name, target)


def register(name: str, factory: str | Factory) -> None:
    """Register a back-end under ``name``: a ``"module:Class"`` path or a factory."""
    _REGISTRY[name] = factory
    _factory.cache_clear()
    option_specs.cache_clear()


def unregister(name: str) -> None:
    """Remove a back-end (tests that register their own)."""
    _REGISTRY.pop(name, None)
    _factory.cache_clear()
    option_specs.cache_clear()


def backend_names() -> list[str]:
    _load_plugins()
    return sorted(_REGISTRY)


@cache
def _factory(name: str) -> Factory:
    _load_plugins()
    try:
        entry = _REGISTRY[name]
    except KeyError:
        raise UnknownNameError(
            ("backend",), f"unknown backend {name!r}; backends are {backend_names()}"
        ) from None
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        factory: Factory = getattr(importlib.import_module(module), attr)
        return factory
    return entry


def get_backend(name: str) -> Registered:
    return _factory(name)()


def warm_up_backends(names: Iterable[str] | None = None) -> None:
    """Let every back-end (or those named) load what it imports lazily and prepare what its
    first request would pay for (a worker's start, not its first request): the optional
    ``warm_up()`` of each back-end class."""
    for name in backend_names() if names is None else names:
        warm = getattr(get_backend(name), "warm_up", None)
        if callable(warm):
            warm()


def warm_up_parts(names: Iterable[str] | None = None) -> list[tuple[str, int]]:
    """The parts ``(back-end, i)`` of the warm-ups too long for one job: a back-end may define
    ``warm_up_parts(self) -> int`` and ``warm_up_part(self, i)``, run after its ``warm_up()``
    one job each (:func:`warm_up_part`), so that a request arriving meanwhile waits behind one
    part, not all of them. Cheap: nothing heavy is imported to count them."""
    out = []
    for name in backend_names() if names is None else names:
        count = getattr(get_backend(name), "warm_up_parts", None)
        if callable(count):
            out += [(name, i) for i in range(count())]
    return out


def warm_up_part(name: str, part: int) -> None:
    get_backend(name).warm_up_part(part)  # type: ignore[attr-defined]


def list_backends() -> list[BackendInfo]:
    """What each registered back-end supports."""
    return [get_backend(n).info for n in backend_names()]


def options_class(name: str) -> type[BackendOptions]:
    return get_backend(name).options


@cache
def option_specs() -> dict[str, tuple[OptionSpec, tuple[str, ...]]]:
    """Every registered back-end's options: name → (spec, the back-ends that declare it).
    Two back-ends may share an option only with the same spec."""
    out: dict[str, tuple[OptionSpec, tuple[str, ...]]] = {}
    for name in backend_names():
        for spec in options_class(name).specs():
            if spec.name in out:
                seen, owners = out[spec.name]
                if seen != spec:
                    raise TypeError(
                        f"option {spec.name!r} of backend {name!r} differs from "
                        f"the one of {owners[0]!r}"
                    )
                out[spec.name] = (spec, (*owners, name))
            else:
                out[spec.name] = (spec, (name,))
    return out
