"""The command `zenzero monitor`: finds the run on the router, listens, and prints snapshots (rich tables, or
JSON with `--json`), once (`--once`) or live until Ctrl-C."""

from __future__ import annotations

import json
import os
import sys
import time

import zenoh

from zenzero.bus import topics
from zenzero.bus.session import Bus, endpoint_is_open
from zenzero.config import BusConfig
from zenzero.deploy.security import client_settings
from zenzero.tools.monitor.state import Monitor, MonitorError, split_key
from zenzero.tools.monitor.view import render

REFRESH_S = 1.0
RUN_WAIT_S = 5.0        # how long to look for a run when --run is not given


def runs_on_bus(bus: Bus, timeout: float = 1.0) -> list[str]:
    """Returns the names of the runs with at least one live member, from a liveliness query."""
    runs = set()
    for reply in bus.session.liveliness().get(f"zenzero/*/{topics.ALIVE}/**", timeout=timeout):
        if reply.ok is not None and (parts := split_key(str(reply.ok.key_expr))) is not None:
            runs.add(parts[0])
    return sorted(runs)


def pick_run(bus: Bus, endpoints: list[str], wait_s: float = RUN_WAIT_S) -> str:
    """Returns the only run in progress on the router; raises MonitorError if there is none or several."""
    deadline = time.monotonic() + wait_s
    while True:
        runs = runs_on_bus(bus)
        if len(runs) == 1:
            return runs[0]
        if len(runs) > 1:
            raise MonitorError(f"several runs on {', '.join(endpoints)}: {', '.join(runs)}; choose one with --run")
        if time.monotonic() > deadline:
            raise MonitorError(f"no run has members on {', '.join(endpoints)} after {wait_s:.0f} s "
                               "(is it launched? name it with --run to wait for it)")
        time.sleep(0.2)


def open_bus(endpoints: list[str], settings: dict | None = None) -> Bus:
    """Returns a client session on the router (`settings`: zenoh's, the TLS credentials of a monitor); raises
    MonitorError if no router answers or it refuses the session."""
    if not any(endpoint_is_open(e, timeout=1.0) for e in endpoints):
        raise MonitorError(f"no router answers at {', '.join(endpoints)} (is the run launched? "
                           "give its router with --connect tcp/HOST:PORT)")
    try:
        return Bus.open("*", "client", connect=endpoints, multicast_scouting=False, settings=settings)
    except zenoh.ZError as exc:
        raise MonitorError(f"cannot open a zenoh session on {', '.join(endpoints)}: {exc}") from exc


def _live(monitor: Monitor, as_json: bool) -> None:
    """Shows a snapshot every REFRESH_S until Ctrl-C (as JSON lines with `as_json`)."""
    if as_json:
        while True:
            monitor.listen(REFRESH_S)
            print(json.dumps(monitor.snapshot().to_json()), flush=True)
    from rich.live import Live

    with Live(render(monitor.snapshot()), auto_refresh=False, redirect_stdout=False) as live:
        while True:
            monitor.listen(REFRESH_S)
            live.update(render(monitor.snapshot()), refresh=True)


def main(args) -> int:
    """Runs `zenzero monitor`; returns the exit status (1 with a one-line message when it cannot)."""
    endpoints = list(args.connect) if args.connect else [BusConfig().router]
    bus = monitor = None
    try:
        try:
            settings = client_settings(getattr(args, "certs", None), "monitor")
        except FileNotFoundError as exc:
            raise MonitorError(str(exc)) from None
        bus = open_bus(endpoints, settings)
        run = args.run or pick_run(bus, endpoints, max(RUN_WAIT_S, args.window))
        monitor = Monitor(bus, run, args.window)
        if not args.once:
            _live(monitor, args.json)
        monitor.listen(args.window)
        snap = monitor.snapshot()
        if not snap.members:
            others = ", ".join(runs_on_bus(bus)) or "none"
            print(f"zenzero monitor: run {run} has no members on {', '.join(endpoints)} (runs with members: "
                  f"{others})", file=sys.stderr)
        if args.json:
            print(json.dumps(snap.to_json(), indent=2))
        else:
            from rich.console import Console
            Console().print(render(snap))
        return 0
    except MonitorError as exc:
        print(f"zenzero monitor: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # the reader of the JSON lines went away (`| head`)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if monitor is not None:
            monitor.close()
        if bus is not None:
            bus.close()
