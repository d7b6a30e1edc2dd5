"""Prometheus metrics, one registry per app instance."""

from __future__ import annotations

from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

CACHE_GAUGES = {
    "entries": "built NLPs held by the optimal back-end's cache",
    "bytes": "their estimated memory",
    "max_bytes": "the cache's bound (setting nlp_cache_mb)",
    "hits": "requests that found their NLP built",
    "misses": "NLPs built",
    "evictions": "NLPs evicted to stay within the bound",
    "codegen_loaded": "compiled node functions loaded from the on-disk cache",
    "codegen_compiled": "node functions compiled to C by this worker",
    "codegen_failed": "node functions whose compile failed (they run on CasADi's VM)",
    "codegen_pending": "compiles still running",
    "codegen_pruned": "compiled functions removed to keep codegen_dir within codegen_max_mb",
}


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        # per worker process, as its last job left it (counts are that worker's totals)
        self.nlp_cache = {
            k: Gauge(
                f"hexapose_{k}" if k.startswith("codegen_") else f"hexapose_nlp_cache_{k}",
                f"per worker: {doc}",
                ["worker"],
                registry=self.registry,
            )
            for k, doc in CACHE_GAUGES.items()
        }
        self.requests = Counter(
            "hexapose_http_requests_total",
            "HTTP requests",
            ["method", "route", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "hexapose_http_request_duration_seconds",
            "HTTP request latency",
            ["route"],
            buckets=(0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 30),
            registry=self.registry,
        )
        self.in_flight = Gauge(
            "hexapose_compute_in_flight",
            "compute jobs admitted (running, waiting or sending their answer)",
            ["lane"],
            registry=self.registry,
        )
        self.queue_length = Gauge(
            "hexapose_queue_length",
            "requests waiting for a worker",
            ["lane"],
            registry=self.registry,
        )
        self.queue_wait = Histogram(
            "hexapose_queue_wait_seconds",
            "time from admission to a worker",
            ["lane"],
            buckets=(0.001, 0.005, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 30),
            registry=self.registry,
        )
        self.rejected = Counter(
            "hexapose_rejected_total",
            "requests answered 503, by reason (saturated, budget, worker) and lane",
            ["reason", "lane"],
            registry=self.registry,
        )
        self.plans = Counter(
            "hexapose_plans_total",
            "plans by back-end and status",
            ["backend", "status"],
            registry=self.registry,
        )

    def record_cache(self, result: Any) -> None:
        """A job's report of its worker's NLP cache (``JobResult.cache``)."""
        stats = getattr(result, "cache", None)
        if not stats:
            return
        worker = str(stats["worker"])
        for k, gauge in self.nlp_cache.items():
            gauge.labels(worker).set(stats[k])
