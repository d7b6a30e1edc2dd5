"""Values derived once from an immutable object and kept for as long as it lives: a robot's
clearance tests per set of legs, its fingerprint. By identity, so that a lookup costs no hash
or comparison of the object (a robot's would compare its whole description). And, for objects
made anew per request but equal by value, a bounded cache by a key of their values
(:class:`Recent`)."""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, Generic, TypeVar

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


class Recent(Generic[_T]):
    """At most ``size`` values by a hashable key, the least recently used dropped first:
    values derived from objects that are equal by value but new in every request (a stance and
    limits parsed from JSON). Thread-safe; ``make`` runs outside the lock."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._values: OrderedDict[Hashable, _T] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, make: Callable[[], _T]) -> _T:
        with self._lock:
            if key in self._values:
                self._values.move_to_end(key)
                return self._values[key]
        value = make()
        with self._lock:
            self._values[key] = value
            while len(self._values) > self.size:
                self._values.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._values)
