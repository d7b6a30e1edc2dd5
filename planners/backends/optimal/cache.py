"""Built NLPs, kept per process and keyed by their structure; the cache knows its own hits."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from .layout import Nlp

MAX_ENTRIES = 16


class NlpCache:
    """At most ``max_entries`` built NLPs, least recently used evicted first."""

    def __init__(self, max_entries: int = MAX_ENTRIES) -> None:
        self._entries: OrderedDict[tuple[Any, ...], Nlp] = OrderedDict()
        self._lock = threading.Lock()
        self.max_entries = max_entries
        self.hits = self.misses = self.evictions = 0

    def get(self, key: tuple[Any, ...], build: Callable[[], Nlp]) -> tuple[Nlp, bool]:
        """The NLP for ``key``, built by ``build`` on a miss: (nlp, hit)."""
        with self._lock:
            nlp = self._entries.get(key)
            if nlp is not None:
                self._entries.move_to_end(key)
                self.hits += 1
                return nlp, True
            nlp = build()
            self.misses += 1
            self._entries[key] = nlp
            while len(self._entries) > self.max_entries:
                self._entries.popitem(last=False)
                self.evictions += 1
            return nlp, False

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()

    def __len__(self) -> int:
        return len(self._entries)

    def values(self) -> list[Nlp]:
        return list(self._entries.values())


CACHE = NlpCache()
