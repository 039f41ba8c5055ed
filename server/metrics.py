"""Prometheus metrics of one console, collected at scrape time from the console's own state.

A registry per console (no module-level singleton): run state, loop lateness and missed
deadlines of the live run, live-stream clients, samples stored since start.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

from prometheus_client import CollectorRegistry
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.registry import Collector

if TYPE_CHECKING:
    from .console import Console

STATES = ("idle", "starting", "armed", "running", "paused", "stopping")


class ConsoleCollector(Collector):
    def __init__(self, console: Console) -> None:
        self._console = console

    def collect(self) -> Iterator[GaugeMetricFamily | CounterMetricFamily]:
        c = self._console
        station = c.settings.station
        runs = c.runs
        a = runs.active
        live = a is not None and not a.finished.is_set()
        status = a.status if (a is not None and live) else {}
        state = str(status.get("state", "starting")) if live else "idle"
        g = GaugeMetricFamily(
            "hexatest_run_state",
            "1 for the machine's present run state",
            labels=["station", "state"],
        )
        for s in STATES:
            g.add_metric([station, s], 1.0 if s == state else 0.0)
        yield g
        g = GaugeMetricFamily(
            "hexatest_live_run", "id of the live run (0: none)", labels=["station"]
        )
        g.add_metric([station], float(a.run_id if (a is not None and live) else 0))
        yield g
        lat = status.get("lateness", {}) if live else {}
        g = GaugeMetricFamily(
            "hexatest_loop_lateness_seconds",
            "tick lateness of the live paced run (since its start)",
            labels=["station", "quantile"],
        )
        for q, key in (("0.5", "p50_s"), ("0.99", "p99_s"), ("1", "max_s")):
            g.add_metric([station, q], float(lat.get(key, 0.0)))
        yield g
        g = GaugeMetricFamily(
            "hexatest_missed_deadlines",
            "missed control deadlines of the live run",
            labels=["station"],
        )
        g.add_metric([station], float(status.get("missed", 0)) if live else 0.0)
        yield g
        g = GaugeMetricFamily(
            "hexatest_stream_clients", "live WebSocket/SSE clients", labels=["station"]
        )
        g.add_metric([station], float(c.hub.clients))
        yield g
        k = CounterMetricFamily(
            "hexatest_samples_stored",
            "sample rows committed to the database since start (every control tick; for a "
            "fatigue run only the rows of its logged cycles)",
            labels=["station"],
        )
        k.add_metric([station], float(runs.samples_stored))
        yield k
        k = CounterMetricFamily(
            "hexatest_samples_recorded",
            "control ticks the engine recorded since start, stored or not",
            labels=["station"],
        )
        k.add_metric([station], float(runs.samples_recorded))
        yield k


def make_registry(console: Console) -> CollectorRegistry:
    registry = CollectorRegistry(auto_describe=False)
    registry.register(ConsoleCollector(console))
    return registry
