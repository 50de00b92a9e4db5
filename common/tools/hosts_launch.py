"""`zenzero launch CONFIG --role head|worker --hosts FILE`: one host's part of a run that spans the hosts of a
hosts file (zenzero.deploy.hosts).

The head runs the router on the head's address (with mutual TLS and access control unless the file turns
security off) and the arranger, learner, evaluator and reanalyzers, each connecting with its own
certificate; it counts what the router denied and publishes it as the `router` service's metrics. A worker
runs its collectors: it waits for the head's router, starts them, restarts any that exits (a run that
ended, a head that went away, a crash) once the router answers again, and stops them on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import signal
import sys
import time
from pathlib import Path

import yaml
import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import Metrics
from zenzero.bus.runtime import HOST, Timer
from zenzero.bus.session import endpoint_is_open
from zenzero.config import Config
from zenzero.deploy.denials import LOG_FILTER, DenialCounter, OutputTap
from zenzero.deploy.hosts import Hosts, Worker
from zenzero.deploy.identities import ROUTER, Credentials
from zenzero.deploy.security import access_control, router_tls
from zenzero.tools.launch import Child, Placement, _start, _stop_all, launch

RESTART_DELAY_S = 2.0
ROUTER_METRICS_S = 2.0


def _credentials(hosts: Hosts, host: str, role: str) -> Path:
    """Returns the directory of a host's credentials, checked to hold `role`'s; raises SystemExit if not."""
    directory = hosts.certs_of(host)
    try:
        Credentials.of(directory, role)
    except FileNotFoundError as exc:
        raise SystemExit(f"zenzero launch: {exc}") from None
    return directory


def _listen_endpoint(hosts: Hosts) -> str:
    try:
        ipaddress.ip_address(hosts.address)
        address = hosts.address
    except ValueError:
        address = "0.0.0.0"  # a DNS name: listen on every interface
    return hosts.endpoint_on(address)


def head_placement(config: Config, hosts: Hosts) -> Placement:
    """Returns where the head's router listens and how its services connect (with their credentials)."""
    collectors = tuple(f"{hosts.head}-{i}" for i in range(hosts.head_collectors))
    if not hosts.tls:
        return Placement(_listen_endpoint(hosts), hosts.endpoint, collectors)
    certs = _credentials(hosts, hosts.head, ROUTER)
    collector_hosts = [w.name for w in hosts.workers] + ([hosts.head] if hosts.head_collectors else [])
    settings = {**router_tls(Credentials.of(certs, ROUTER)),
                "access_control": access_control(config.run.name, collector_hosts, list(hosts.monitors))}
    return Placement(_listen_endpoint(hosts), hosts.endpoint, collectors, router_settings=settings, certs=certs)


def launch_head(config: Config, hosts: Hosts, config_path: str | None, resume: str | None = None) -> int:
    """Runs the head's part of the run (see launch()); returns the exit status."""
    if config.bus.mode != "client":
        raise SystemExit("zenzero launch: bus.mode must be 'client' across hosts (peers would talk to each other "
                         "around the router's access control)")
    placement = head_placement(config, hosts)
    print(f"zenzero: head {hosts.head} of {hosts.path}: router on {placement.listen} "
          f"({'mutual TLS, access control' if hosts.tls else 'plain TCP, no access control'}); workers "
          f"{', '.join(f'{w.name} ({w.collectors})' for w in hosts.workers) or 'none'}", flush=True)
    if not hosts.tls:
        return launch(config, config_path, resume=resume, placement=placement)
    counter = DenialCounter(prefix=f"zenzero/{config.run.name}/")
    tap = OutputTap(counter.feed)
    zenoh.init_log_from_env_or(LOG_FILTER)

    def router_metrics(bus):
        publisher = bus.publisher(topics.METRICS, "router", ROUTER, reliable=False)
        due = Timer(ROUTER_METRICS_S)

        def publish() -> None:
            if due.due():
                publisher.put(Metrics(sender=ROUTER, service="router", host=HOST, values=counter.metrics()).to_bytes())
        return publish

    try:
        return launch(config, config_path, resume=resume, placement=placement, on_router=router_metrics)
    finally:
        print(f"router: {counter.metrics()['acl_denied']} messages denied by access control", flush=True)
        tap.close()


def launch_worker(config: Config, hosts: Hosts, worker: Worker) -> int:
    """Runs a worker's collectors until Ctrl-C or SIGTERM, restarting them as the head comes and goes."""
    if worker.collectors == 0:
        print(f"zenzero launch: worker {worker.name} has collectors: 0 in {hosts.path}; nothing to start",
              file=sys.stderr)
        return 2
    certs = _credentials(hosts, worker.name, "collector") if hosts.tls else None
    logs = Path(config.run.runs_dir) / f"worker-{worker.name}"
    logs.mkdir(parents=True, exist_ok=True)
    config_file = logs / "config.yaml"  # the config as resolved here (--set included), which the collectors read
    config_file.write_text(yaml.safe_dump(dataclasses.asdict(config), sort_keys=False))
    stop: list[str] = []
    previous = {s: signal.signal(s, lambda signum, _f: stop.append(signal.Signals(signum).name))
                for s in (signal.SIGINT, signal.SIGTERM)}
    names = [f"{worker.name}-{i}" for i in range(worker.collectors)]
    children: dict[str, Child] = {}
    waiting_logged = False
    print(f"zenzero: worker {worker.name} of {hosts.path}: {worker.collectors} collectors to {hosts.endpoint}"
          f" ({'mutual TLS' if certs else 'plain TCP'}); logs in {logs}", flush=True)
    try:
        while not stop:
            if all(c.process.poll() is None for c in children.values()) and len(children) == len(names):
                time.sleep(0.5)
                continue
            if not endpoint_is_open(hosts.endpoint, timeout=1.0):
                if not waiting_logged:
                    print(f"waiting for the head's router at {hosts.endpoint}", flush=True)
                    waiting_logged = True
                time.sleep(1.0)
                continue
            waiting_logged = False
            for name in names:
                child = children.get(name)
                if child is not None and child.process.poll() is None:
                    continue
                if child is not None:
                    print(f"{name} exited (status {child.process.returncode}); restarting", flush=True)
                    time.sleep(RESTART_DELAY_S)
                children[name] = _start(name, "collector", config_file, hosts.endpoint, logs, certs)
                print(f"started {name} (pid {children[name].process.pid})", flush=True)
    finally:
        for child in children.values():
            if child.process.poll() is None:
                child.process.send_signal(signal.SIGTERM)  # each acknowledges what it can, then exits
        _stop_all(list(children.values()))
        for s, handler in previous.items():
            signal.signal(s, handler)
    print(f"worker {worker.name} stopped ({stop[0] if stop else 'done'})", flush=True)
    return 0

