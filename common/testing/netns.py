"""Hosts for tests and benches that cross a network: Linux network namespaces joined by veth links, with
addresses inside them, so that nothing leaves this machine. Needs root and iproute2 (as CI has).

    net = Network(["worker-1", "outsider"])
    net.up()
    try:
        proc = net.run("worker-1", sys.executable, "-m", "zenzero.cli", "collector", "--connect",
                       f"tcp/{net.address}:7447", ...)
        net.set_link("worker-1", up=False)  # an outage of that host's link
    finally:
        net.down()

The head namespace holds `address` (10.<n>.0.1) on its loopback, the router's address; every other host has a
veth link of its own to the head (10.<n>.<k>.0/24) and a route to `address` through it, so taking one link
down cuts off that host alone.
"""

from __future__ import annotations

import itertools
import os
import subprocess

HEAD = "head"
_made = itertools.count()


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


class Network:
    """Namespaces `head` and the others, each joined to the head by a veth link of its own."""

    def __init__(self, others: list[str]):
        k = next(_made)
        self.n = 20 + (os.getpid() + 37 * k) % 200
        self.tag = f"zz{os.getpid() % 10000}{k}"
        self.head = f"{self.tag}-head"
        self.address = f"10.{self.n}.0.1"
        self.ns = {name: f"{self.tag}-{name}" for name in others}
        self.links: dict[str, str] = {}  # host -> the head's end of its link

    def up(self) -> None:
        """Makes the namespaces and links (a failure part way leaves what it made for `down`)."""
        _ip("netns", "add", self.head)
        _ip("-n", self.head, "link", "set", "lo", "up")
        _ip("-n", self.head, "addr", "add", f"{self.address}/32", "dev", "lo")
        for k, (name, ns) in enumerate(self.ns.items(), start=1):
            _ip("netns", "add", ns)
            head_end, host_end = f"{self.tag}h{k}", f"{self.tag}w{k}"
            _ip("link", "add", head_end, "type", "veth", "peer", "name", host_end)
            _ip("link", "set", head_end, "netns", self.head)
            _ip("link", "set", host_end, "netns", ns)
            _ip("-n", self.head, "addr", "add", f"10.{self.n}.{k}.1/24", "dev", head_end)
            _ip("-n", ns, "addr", "add", f"10.{self.n}.{k}.2/24", "dev", host_end)
            for where, dev in ((self.head, head_end), (ns, host_end), (ns, "lo")):
                _ip("-n", where, "link", "set", dev, "up")
            _ip("-n", ns, "route", "add", f"{self.address}/32", "via", f"10.{self.n}.{k}.1")
            self.links[name] = head_end

    def down(self) -> None:
        """Deletes the namespaces (and with them their links); safe to call after a partial `up`."""
        for ns in (self.head, *self.ns.values()):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)

    def set_link(self, host: str, up: bool) -> None:
        _ip("-n", self.head, "link", "set", self.links[host], "up" if up else "down")

    def command(self, host: str, *cmd: str) -> list[str]:
        """`cmd` as run inside `host` (`"head"` or one of the others)."""
        ns = self.head if host == HEAD else self.ns[host]
        return ["ip", "netns", "exec", ns, *cmd]

    def run(self, host: str, *cmd: str, **kwargs) -> subprocess.Popen:
        return subprocess.Popen(self.command(host, *cmd), **kwargs)

    def output(self, host: str, *cmd: str, timeout: float = 60) -> str:
        return subprocess.run(self.command(host, *cmd), capture_output=True, text=True, timeout=timeout,
                              check=True).stdout
