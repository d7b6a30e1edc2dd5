"""Built NLPs, kept per process and keyed by their structure, bounded in bytes; the cache counts
its own hits, misses and evictions."""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from .layout import Nlp

MAX_ENTRIES = 16
MAX_BYTES = 1024 * 2**20  # per process; the service's setting nlp_cache_mb sets it
BASE_BYTES = 20 * 2**20  # an entry's floor: its functions and the solver's own state
BYTES_PER_NONZERO = 400  # the solver's KKT matrices and factors, per derivative non-zero


def resident_bytes() -> int:
    """This process's resident memory (Linux ``/proc``; 0 where it cannot be read)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def estimated_bytes(nlp: Nlp, measured: int) -> int:
    """What one built NLP holds once it has been solved: the larger of the memory its build
    added (``measured``) and an estimate from its derivatives' non-zeros (Ipopt allocates its
    KKT system at the first solve, after the build), as measured by ``bench_optimal``."""
    nnz = sum(
        nlp.derivatives[k].sparsity_out(i).nnz()
        for k, i in (("jac_g", 1), ("hess_lag", 0))
        if k in nlp.derivatives
    )
    return max(measured, BASE_BYTES + BYTES_PER_NONZERO * nnz)


class NlpCache:
    """Built NLPs, least recently used evicted first once their estimated bytes
    (:func:`estimated_bytes`) pass ``max_bytes`` or their number ``max_entries``; the entry
    just built is always kept."""

    def __init__(self, max_entries: int = MAX_ENTRIES, max_bytes: int = MAX_BYTES) -> None:
        self._entries: OrderedDict[tuple[Any, ...], Nlp] = OrderedDict()
        self._lock = threading.Lock()
        self.max_entries, self.max_bytes = max_entries, max_bytes
        self.hits = self.misses = self.evictions = 0

    def get(self, key: tuple[Any, ...], build: Callable[[], Nlp]) -> tuple[Nlp, bool]:
        """The NLP for ``key``, built by ``build`` on a miss: (nlp, hit)."""
        with self._lock:
            nlp = self._entries.get(key)
            if nlp is not None:
                self._entries.move_to_end(key)
                self.hits += 1
                return nlp, True
            before = resident_bytes()
            nlp = build()
            nlp.nbytes = estimated_bytes(nlp, resident_bytes() - before)
            self.misses += 1
            self._entries[key] = nlp
            self._evict()
            return nlp, False

    def _evict(self) -> None:
        while len(self._entries) > 1 and (
            len(self._entries) > self.max_entries or self.nbytes > self.max_bytes
        ):
            self._entries.popitem(last=False)
            self.evictions += 1

    def configure(self, max_bytes: int) -> None:
        with self._lock:
            self.max_bytes = max_bytes
            self._evict()

    @property
    def nbytes(self) -> int:
        return sum(n.nbytes for n in self._entries.values())

    def stats(self) -> dict[str, int]:
        """What ``/metrics`` shows of this process's cache."""
        with self._lock:
            return {
                "entries": len(self._entries),
                "bytes": self.nbytes,
                "max_bytes": self.max_bytes,
                "hits": self.hits,
                "misses": self.misses,
                "evictions": self.evictions,
            }

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()

    def __contains__(self, key: object) -> bool:
        return key in self._entries

    def __len__(self) -> int:
        return len(self._entries)

    def values(self) -> list[Nlp]:
        return list(self._entries.values())


CACHE = NlpCache()
