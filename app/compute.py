"""CPU-heavy work runs off the event loop in a thread pool with bounded concurrency.

At most ``max_concurrency`` jobs run and ``max_queue`` wait; a request beyond that is refused at
once with 503 and Retry-After instead of joining an unbounded queue.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

T = TypeVar("T")


class SaturatedError(Exception):
    def __init__(self, retry_after: int) -> None:
        super().__init__("server saturated")
        self.retry_after = retry_after


class ComputeGate:
    def __init__(self, max_concurrency: int, max_queue: int, retry_after: int) -> None:
        self._sem = asyncio.Semaphore(max_concurrency)
        self._capacity = max_concurrency + max_queue
        self._admitted = 0
        self._retry_after = retry_after
        self._workers = max_concurrency
        self._pool: ThreadPoolExecutor | None = None

    @property
    def in_flight(self) -> int:
        return self._admitted

    async def run(self, fn: Callable[[], T]) -> T:
        if self._admitted >= self._capacity:
            raise SaturatedError(self._retry_after)
        self._admitted += 1
        try:
            async with self._sem:
                if self._pool is None:  # created on first use, again after a shutdown
                    self._pool = ThreadPoolExecutor(self._workers, thread_name_prefix="hexapose")
                loop = asyncio.get_running_loop()
                return await loop.run_in_executor(self._pool, fn)
        finally:
            self._admitted -= 1

    def shutdown(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
