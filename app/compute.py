"""CPU-heavy work runs off the event loop, in lanes by cost, with bounded concurrency.

Requests differ in cost by orders of magnitude (a quintic plan takes milliseconds, an optimal
one seconds), so admission knows what a request costs and keeps each class in its own **lane**:
``light`` (the quintic, toppra, ruckig and the baselines; small workspace grids) and ``heavy``
(back-ends that declare themselves heavy, such as ``optimal``; large grids; a compare takes the
lane of its heaviest back-end). Each lane has its own workers, so heavy work never queues light
work behind it, and its own queue.

``process`` mode (the service default): each lane is a pool of worker processes, so plans run in
parallel while the event loop only handles HTTP. ``thread`` mode: thread pools in this process
(in-process tests). In a lane at most ``workers`` jobs run and ``queue`` wait.

A request's budget counts from its arrival: a request that cannot start in time is refused at
once with 503 and a ``Retry-After`` estimated from the lane's queue (its length and the recent
job times); one that waits in the queue until its budget is spent is answered 503 then, saying
it never started; a job that starts gets what is left of the budget. Jobs are top-level
functions of plain, picklable data (``app.jobs``).
"""

from __future__ import annotations

import asyncio
import functools
import math
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

from ._lifecycle import die_with_parent, forkserver_context

T = TypeVar("T")
LANES = ("light", "heavy")
Lane = Literal["light", "heavy"]


class SaturatedError(Exception):
    """Answered 503 with Retry-After; ``reason`` for metrics: ``saturated`` (no room in the
    lane), ``budget`` (cannot start within its budget), ``worker`` (a worker failed or the
    server is stopping)."""

    def __init__(
        self,
        retry_after: int,
        why: str = "server saturated; retry later",
        lane: str = "light",
        reason: str = "worker",
    ) -> None:
        super().__init__(why)
        self.retry_after, self.lane, self.reason = retry_after, lane, reason


class Ticket:
    """One admitted request's place in its lane's capacity; released once (idempotent)."""

    def __init__(self, lane: LanePool) -> None:
        self._lane: LanePool | None = lane

    def release(self) -> None:
        if self._lane is not None:
            self._lane.admitted -= 1
            self._lane = None


@dataclass
class LaneState:
    """A lane's numbers for /readyz and /metrics."""

    workers: int
    capacity: int  # admitted at most
    admitted: int  # running, waiting, or sending their answer
    waiting: int
    running: int
    full: bool
    typical_job_s: float


class LanePool:
    """One lane: its executor, its admission and its recent job times."""

    def __init__(self, name: str, workers: int, queue: int, mode: str, retry_after: int) -> None:
        self.name, self.workers, self.mode = name, workers, mode
        self.capacity = workers + queue
        self.retry_after = retry_after
        self.sem = asyncio.Semaphore(workers)
        self.admitted = 0  # running, waiting, or sending their answer
        self.waiting = 0  # admitted, not yet started
        self.running = 0  # on a worker now
        self.pool: Executor | None = None
        self.job_s = 0.05 if name == "light" else 2.0  # EWMA of job times, s (a first guess)

    def executor(self) -> Executor:
        if self.pool is None:  # created on first use, again after a shutdown or a crash
            if self.mode == "process":
                self.pool = ProcessPoolExecutor(
                    self.workers, mp_context=forkserver_context(), initializer=die_with_parent
                )
            else:
                self.pool = ThreadPoolExecutor(
                    self.workers, thread_name_prefix=f"hexapose-{self.name}"
                )
        return self.pool

    def expected_wait(self) -> float:
        """Seconds until one more request would start: 0 with a worker free, else the jobs
        waiting ahead of it and one running, shared by the workers, at the recent job time."""
        if self.running + self.waiting < self.workers:
            return 0.0
        return (self.waiting + 1) / self.workers * self.job_s

    def record(self, seconds: float) -> None:
        self.job_s = 0.8 * self.job_s + 0.2 * seconds

    def state(self) -> LaneState:
        full = self.admitted >= self.capacity
        return LaneState(
            self.workers, self.capacity, self.admitted, self.waiting, self.running, full, self.job_s
        )


class ComputeGate:
    """The service's lanes (see the module docstring)."""

    def __init__(
        self,
        max_concurrency: int,
        max_queue: int,
        retry_after: int,
        mode: Literal["process", "thread"] = "process",
        heavy_concurrency: int = 1,
        heavy_queue: int = 4,
    ) -> None:
        self.lanes = {
            "light": LanePool("light", max_concurrency, max_queue, mode, retry_after),
            "heavy": LanePool("heavy", heavy_concurrency, heavy_queue, mode, retry_after),
        }
        self._retry_after = retry_after
        self._stopping = False
        self.on_wait: Callable[[str, float], None] | None = None  # metrics hook: lane, seconds
        self.on_result: Callable[[Any], None] | None = None  # metrics hook: each job's result

    @property
    def in_flight(self) -> int:
        return sum(lane.admitted for lane in self.lanes.values())

    @property
    def full(self) -> bool:
        """No room for one more light request (readiness answers 503 then)."""
        return self.lanes["light"].state().full

    async def warm_up(self, settings: Any = None) -> None:
        """Start every worker of every lane now rather than on the first requests, each
        warming its lane's back-ends (:func:`app.jobs.warm_up`). The light lanes are awaited
        (the service is ready when they are). Then each worker's longer warm-ups run in parts
        (:func:`app.jobs.warm_up_parts`: the optimal back-end's default NLPs, one each), one job
        at a time behind the service's start: a request that arrives meanwhile waits in its
        worker's queue behind one part, not all of them (its budget counting the wait), and
        builds its own NLP if its part has not run yet."""
        from .jobs import warm_up, warm_up_parts

        loop = asyncio.get_running_loop()
        awaited = []
        for name, lane in self.lanes.items():
            parts = warm_up_parts(name, settings)
            for _ in range(lane.workers):
                fut = loop.run_in_executor(lane.executor(), warm_up, name, settings)
                fut.add_done_callback(functools.partial(self._next_part, lane, parts))
                if name == "heavy":
                    fut.add_done_callback(self._seen_future)
                else:
                    awaited.append(fut)
        for r in await asyncio.gather(*awaited):
            self._seen(r)

    def _next_part(
        self, lane: LanePool, parts: list[tuple[str, int]], done: asyncio.Future[Any]
    ) -> None:
        """After a warm-up job ``done`` (in the loop's thread): submit the next part, if any,
        unless the warm-up failed or the service stops."""
        if not parts or self._stopping or done.cancelled() or done.exception() is not None:
            return
        from .jobs import warm_up_part

        try:
            fut = asyncio.get_running_loop().run_in_executor(
                lane.executor(), warm_up_part, *parts[0]
            )
        except RuntimeError:  # the pool was shut down meanwhile
            return
        fut.add_done_callback(self._seen_future)
        fut.add_done_callback(functools.partial(self._next_part, lane, parts[1:]))

    def _seen_future(self, fut: asyncio.Future[Any]) -> None:
        if not fut.cancelled() and fut.exception() is None:
            self._seen(fut.result())

    def _seen(self, result: Any) -> None:
        if self.on_result is not None:
            self.on_result(result)

    def _reject(self, lane: LanePool, reason: str, retry: float, why: str) -> SaturatedError:
        return SaturatedError(max(self._retry_after, math.ceil(retry)), why, lane.name, reason)

    async def run(self, fn: Callable[..., T], *args: Any, lane: str = "light") -> T:
        """Run ``fn(*args)`` in a lane; the admission is released when it returns."""
        result, ticket = await self.run_held(fn, *args, lane=lane)
        ticket.release()
        return result

    async def run_held(
        self, fn: Callable[..., T], *args: Any, lane: str = "light", deadline: float | None = None
    ) -> tuple[T, Ticket]:
        """Run ``fn(*args)`` in ``lane`` and keep the admission (a :class:`Ticket`) until the
        caller releases it — after the response is sent, so that clients that do not read hold
        their place in the capacity rather than memory beyond it. ``deadline`` (a
        ``time.monotonic()`` value: the request's arrival plus its budget) bounds the wait: a
        request that cannot start by then is refused at once (its expected wait is too long) or
        when it passes. If the caller is cancelled (its client left), a queued job is dropped at
        once; a running one keeps its worker until it ends (at the latest at its budget)."""
        pool = self.lanes[lane]
        if pool.admitted >= pool.capacity:
            raise self._reject(pool, "saturated", pool.expected_wait(),
                               f"the {lane} lane is saturated; retry later")  # fmt: skip
        left = math.inf if deadline is None else deadline - time.monotonic()
        wait = pool.expected_wait()
        if wait > 0 and wait > left:  # with a worker free it starts now (the job then says
            # "budget_exceeded, never started" if nothing was left of it on arrival)
            raise self._reject(
                pool, "budget", wait,
                f"the {lane} lane's queue would take about {wait:.2f} s, more than the "
                f"request's {max(left, 0):.2f} s of budget left; it was not started",
            )  # fmt: skip
        pool.admitted += 1
        ticket = Ticket(pool)
        t_queue = time.monotonic()
        pool.waiting += 1
        try:
            if pool.sem.locked():  # every worker busy: wait at most what is left of the budget
                timeout = None if math.isinf(left) else max(left, 0.0)
                await asyncio.wait_for(pool.sem.acquire(), timeout)
            else:
                await pool.sem.acquire()
        except TimeoutError:
            ticket.release()
            raise self._reject(
                pool, "budget", pool.expected_wait(),
                f"the request's budget ran out after {time.monotonic() - t_queue:.2f} s in the "
                f"{lane} lane's queue; it never started",
            ) from None  # fmt: skip
        except BaseException:
            ticket.release()
            raise
        finally:
            pool.waiting -= 1
        if self.on_wait is not None:
            self.on_wait(lane, time.monotonic() - t_queue)
        return await self._submit(pool, ticket, fn, *args)

    async def _submit(
        self, pool: LanePool, ticket: Ticket, fn: Callable[..., T], *args: Any
    ) -> tuple[T, Ticket]:
        loop = asyncio.get_running_loop()
        try:
            cf = pool.executor().submit(fn, *args)
        except BrokenProcessPool:  # broken since the last job: start afresh, let the client retry
            pool.pool = None
            pool.sem.release()
            ticket.release()
            raise SaturatedError(self._retry_after, "a compute worker failed; retry") from None
        except BaseException:
            pool.sem.release()
            ticket.release()
            raise
        t_run = time.monotonic()
        pool.running += 1

        def done(_f: Any) -> None:
            def free() -> None:
                pool.running -= 1
                pool.record(time.monotonic() - t_run)
                pool.sem.release()

            loop.call_soon_threadsafe(free)

        cf.add_done_callback(done)
        try:
            result = await asyncio.wrap_future(cf)
        except BrokenProcessPool:
            pool.pool = None  # a worker died: start afresh, let the client retry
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
        self._seen(result)
        return result, ticket

    @property
    def stopping(self) -> bool:
        return self._stopping

    def force_stop(self) -> None:
        """Stop every worker now (a second SIGINT/SIGTERM): the requests waiting on them get
        BrokenProcessPool, answered 503, and nothing keeps the process from exiting."""
        self._stopping = True
        for lane in self.lanes.values():
            pool, lane.pool = lane.pool, None
            if pool is None:
                continue
            for p in list((getattr(pool, "_processes", None) or {}).values()):
                if p.is_alive():
                    p.kill()
            pool.shutdown(wait=False, cancel_futures=True)

    def shutdown(self, grace_s: float = 2.0) -> None:
        """Cancel queued jobs, give running ones ``grace_s`` to finish, then stop the workers
        and join them (none outlives the server)."""
        deadline = time.monotonic() + grace_s
        pools = []
        for lane in self.lanes.values():
            pool, lane.pool = lane.pool, None
            if pool is not None:
                procs = list((getattr(pool, "_processes", None) or {}).values())
                pool.shutdown(wait=False, cancel_futures=True)
                pools.append((pool, procs))
        for _, procs in pools:
            for p in procs:
                p.join(max(0.0, deadline - time.monotonic()))
        for pool, procs in pools:
            for p in procs:
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join(2.0)
                if p.is_alive():
                    p.kill()
                    p.join(1.0)
            pool.shutdown(wait=True)  # reap the executor's manager thread
