"""CPU-heavy work runs off the event loop with bounded concurrency.

``process`` mode (the service default): a pool of worker processes, so plans run in parallel on
every core while the event loop only handles HTTP. ``thread`` mode: a thread pool in this
process (used by in-process tests). At most ``max_concurrency`` jobs run and ``max_queue`` wait;
a request beyond that is refused at once with 503 and Retry-After instead of joining an
unbounded queue. Jobs are top-level functions of plain, picklable data (``app.jobs``).
"""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Literal, TypeVar

T = TypeVar("T")


class SaturatedError(Exception):
    def __init__(self, retry_after: int, why: str = "server saturated; retry later") -> None:
        super().__init__(why)
        self.retry_after = retry_after


class Ticket:
    """One admitted request's place in the capacity; released once (idempotent)."""

    def __init__(self, gate: ComputeGate) -> None:
        self._gate: ComputeGate | None = gate

    def release(self) -> None:
        if self._gate is not None:
            self._gate._admitted -= 1
            self._gate = None


class ComputeGate:
    def __init__(
        self,
        max_concurrency: int,
        max_queue: int,
        retry_after: int,
        mode: Literal["process", "thread"] = "process",
    ) -> None:
        self._sem = asyncio.Semaphore(max_concurrency)
        self._capacity = max_concurrency + max_queue
        self._admitted = 0
        self._retry_after = retry_after
        self._workers = max_concurrency
        self._mode = mode
        self._pool: Executor | None = None
        self._stopping = False

    @property
    def in_flight(self) -> int:
        return self._admitted

    def _executor(self) -> Executor:
        if self._pool is None:  # created on first use, again after a shutdown or a crash
            if self._mode == "process":
                from ._lifecycle import die_with_parent

                ctx = mp.get_context("forkserver")
                ctx.set_forkserver_preload(["app._forkserver", "app.jobs"])
                self._pool = ProcessPoolExecutor(
                    self._workers, mp_context=ctx, initializer=die_with_parent
                )
            else:
                self._pool = ThreadPoolExecutor(self._workers, thread_name_prefix="hexapose")
        return self._pool

    async def warm_up(self) -> None:
        """Start every worker now rather than on the first requests."""
        from .jobs import warm_up

        loop = asyncio.get_running_loop()
        pool = self._executor()
        await asyncio.gather(*(loop.run_in_executor(pool, warm_up) for _ in range(self._workers)))

    @property
    def full(self) -> bool:
        """No room for one more request (readiness answers 503 then)."""
        return self._admitted >= self._capacity

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        """Run ``fn(*args)`` in the pool; the admission is released when it returns."""
        result, ticket = await self.run_held(fn, *args)
        ticket.release()
        return result

    async def run_held(self, fn: Callable[..., T], *args: Any) -> tuple[T, Ticket]:
        """Run ``fn(*args)`` in the pool and keep the admission (a :class:`Ticket`) until the
        caller releases it — after the response is sent, so that clients that do not read hold
        their place in the capacity rather than memory beyond it. If the caller is cancelled
        (its client left), a queued job is dropped at once; a running one keeps its worker slot
        until it ends (at the latest at its budget), so no more jobs run than there are
        workers."""
        if self._admitted >= self._capacity:
            raise SaturatedError(self._retry_after)
        self._admitted += 1
        ticket = Ticket(self)
        try:
            await self._sem.acquire()
        except BaseException:
            ticket.release()
            raise
        loop = asyncio.get_running_loop()
        try:
            cf = self._executor().submit(fn, *args)
        except BrokenProcessPool:  # broken since the last job: start afresh, let the client retry
            self._pool = None
            self._sem.release()
            ticket.release()
            raise SaturatedError(self._retry_after, "a compute worker failed; retry") from None
        except BaseException:
            self._sem.release()
            ticket.release()
            raise
        cf.add_done_callback(lambda _f: loop.call_soon_threadsafe(self._sem.release))
        try:
            result = await asyncio.wrap_future(cf)
        except BrokenProcessPool:
            self._pool = None  # a worker died: start afresh, let the client retry
            ticket.release()
            why = "the server is shutting down" if self._stopping else "a compute worker failed"
            raise SaturatedError(self._retry_after, f"{why}; retry") from None
        except BaseException:
            cf.cancel()  # dropped if still queued; a running job ends at its budget
            ticket.release()
            if self._stopping:  # force_stop() ended the pool under this request
                raise SaturatedError(
                    self._retry_after, "the server is shutting down; retry"
                ) from None
            raise
        return result, ticket

    @property
    def stopping(self) -> bool:
        return self._stopping

    def force_stop(self) -> None:
        """Stop every worker now (a second SIGINT/SIGTERM): the requests waiting on them get
        BrokenProcessPool, answered 503, and nothing keeps the process from exiting."""
        self._stopping = True
        pool, self._pool = self._pool, None
        if pool is None:
            return
        for p in list((getattr(pool, "_processes", None) or {}).values()):
            if p.is_alive():
                p.kill()
        pool.shutdown(wait=False, cancel_futures=True)

    def shutdown(self, grace_s: float = 2.0) -> None:
        """Cancel queued jobs, give running ones ``grace_s`` to finish, then stop the workers
        and join them (none outlives the server). After a graceful stop nothing is running by
        now (the server waited for its requests); after a forced one (a second SIGINT/SIGTERM)
        the jobs still running are ended and their requests answered 503."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        procs = list((getattr(pool, "_processes", None) or {}).values())  # taken before shutdown
        pool.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + grace_s
        for p in procs:
            p.join(max(0.0, deadline - time.monotonic()))
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(2.0)
            if p.is_alive():
                p.kill()
                p.join(1.0)
        pool.shutdown(wait=True)  # reap the executor's manager thread
