"""Prometheus metrics, one registry per app instance."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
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
