"""Values derived once from an immutable object and kept for as long as it lives: a robot's
clearance tests per set of legs, its fingerprint. By identity, so that a lookup costs no hash
or comparison of the object (a robot's would compare its whole description)."""

from __future__ import annotations

import weakref
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

_T = TypeVar("_T")
_KEPT: dict[int, tuple[weakref.ref[Any], dict[Hashable, Any]]] = {}


def derived(owner: object, key: Hashable, make: Callable[[], _T]) -> _T:
    """``make()`` for ``owner`` under ``key``, computed on the first call and kept until
    ``owner`` is collected (its id may then be reused: the entry goes with it). ``owner`` must
    never change while it lives, and must accept weak references."""
    entry = _KEPT.get(id(owner))
    if entry is None or entry[0]() is not owner:
        ident = id(owner)
        entry = (weakref.ref(owner, lambda _ref: _KEPT.pop(ident, None)), {})
        _KEPT[ident] = entry
    values = entry[1]
    if key not in values:
        values[key] = make()
    return values[key]
