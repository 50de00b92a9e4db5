"""A whole run in one process: every service as a thread, all on one loopback zenoh session.

The services are the same code that `zenzero launch` starts as processes (`zenzero.cli.SERVICES`), each on
a `ServiceRuntime` of its own over the shared session, so that a test or a debugger sees the whole system
in one place (acme's habit of running the same agent locally or distributed):

    with LocalRun(config) as run:          # a router session and the services, started
        run.wait(lambda m: m.get("learner", {}).get("learner_step", 0) >= 20, timeout=60)
    print(run.exit_codes)                  # every service stopped and joined

`metrics` holds each service's latest metrics values (by service id); `errors` what a service raised.
"""

from __future__ import annotations

import importlib
import threading
import time
import traceback
from pathlib import Path

import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import Metrics, decode_message
from zenzero.bus.runtime import ServiceRuntime
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.config import Config

DEFAULT_SERVICES = ("arranger", "learner", "collector", "evaluator")


def default_services(config: Config) -> tuple[str, ...]:
    """Returns the services a LocalRun of `config` starts by default: DEFAULT_SERVICES, and as the launcher
    does, `arranger.reanalyze_workers` reanalyzers when reanalyze is on (the learner waits for their batches)."""
    reanalyzers = config.arranger.reanalyze_workers if config.arranger.reanalyze_ratio > 0 else 0
    return DEFAULT_SERVICES + ("reanalyzer",) * reanalyzers


class LocalRun:
    """Starts `services` (names of zenzero.cli.SERVICES; a name may repeat; None: `default_services`) as
    threads of this process."""

    def __init__(self, config: Config, services: tuple[str, ...] | None = None, run_dir: str | Path | None = None):
        from zenzero.cli import SERVICES

        services = default_services(config) if services is None else services
        self.config = config
        self.run_dir = run_dir
        self.plan = []
        for i, name in enumerate(services):
            ident = name if services.count(name) == 1 else f"{name}-{services[:i].count(name)}"
            self.plan.append((name, ident, importlib.import_module(SERVICES[name]).run))
        self.runtimes: dict[str, ServiceRuntime] = {}
        self.threads: dict[str, threading.Thread] = {}
        self.exit_codes: dict[str, int | None] = {}
        self.errors: dict[str, str] = {}
        self.metrics: dict[str, dict] = {}

    def __enter__(self) -> "LocalRun":
        from zenzero.algorithms import data_spec
        from zenzero.cli import check_run_config
        from zenzero.envs.factory import env_spec

        check_run_config(self.config)  # what `zenzero launch` refuses is refused here too
        spec = data_spec(env_spec(self.config.env), self.config)
        self.session = Bus.open(self.config.run.name, "peer", listen=[free_tcp_endpoint()]).session
        metrics_key = Bus(self.config.run.name, self.session).key(topics.METRICS, "**")
        self._metrics = self.session.declare_subscriber(metrics_key, zenoh.handlers.FifoChannel(10_000))
        for name, ident, run in self.plan:
            runtime = ServiceRuntime(name, self.config, bus=Bus(self.config.run.name, self.session), ident=ident,
                                     run_dir=self.run_dir, spec=spec)
            self.runtimes[ident] = runtime
            thread = threading.Thread(target=self._serve, args=(ident, runtime, run), name=ident, daemon=True)
            self.threads[ident] = thread
            thread.start()
        return self

    def _serve(self, ident: str, runtime: ServiceRuntime, run) -> None:
        try:
            with runtime:
                self.exit_codes[ident] = run(runtime)
        except BaseException:  # a crash of one service is reported, not lost in its thread
            self.errors[ident] = traceback.format_exc()
            self.exit_codes[ident] = None

    def poll(self) -> dict[str, dict]:
        """Reads the metrics published since the last call; returns the latest values per service id."""
        while (sample := self._metrics.try_recv()) is not None:
            m = decode_message(sample.payload.to_bytes(), Metrics)
            self.metrics[m.sender] = {**self.metrics.get(m.sender, {}), **m.values}
        return self.metrics

    def wait(self, predicate, timeout: float) -> bool:
        """Waits until predicate(metrics) holds; returns False after `timeout` or when a service ended first."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate(self.poll()):
                return True
            if any(not t.is_alive() for t in self.threads.values()):
                return False
            time.sleep(0.05)
        return False

    def __exit__(self, *exc) -> None:
        for runtime in self.runtimes.values():
            runtime.stop("the local run ends")
        for thread in self.threads.values():
            thread.join(timeout=30)
        self.poll()
        self.session.close()
