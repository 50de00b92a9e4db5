"""The hosts file: one run across machines, named in one YAML file (see deploy/hosts.yaml).

```yaml
head: {name: head, address: 10.0.0.1, port: 7447}   # the router, arranger, learner, evaluator, reanalyzers
workers:                                           # the hosts that only collect
  - {name: worker-1, collectors: 4}
  - {name: worker-2, collectors: 4}
monitors: [laptop]                                 # who may watch the run (monitor credentials)
security: {tls: true, certs: certs}                # mutual TLS and access control; certs/<host>/ per host
```

`load_hosts` validates it and says what is wrong with a key's path, like the run config does.
"""

from __future__ import annotations

import re
import socket
from dataclasses import dataclass
from pathlib import Path

import yaml

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,62}$")  # a host name becomes part of key expressions and CNs


class HostsError(ValueError):
    """The hosts file is invalid; the message names the key."""


@dataclass(frozen=True)
class Worker:
    name: str
    collectors: int


@dataclass(frozen=True)
class Hosts:
    """A validated hosts file; paths in it are resolved against the file's folder."""

    path: Path
    head: str
    address: str
    port: int
    head_collectors: int
    workers: tuple[Worker, ...]
    monitors: tuple[str, ...]
    tls: bool
    certs: Path

    @property
    def endpoint(self) -> str:
        """Returns the router's endpoint as every host connects to it."""
        return self.endpoint_on(self.address)

    def endpoint_on(self, address: str) -> str:
        """Returns the router's endpoint (protocol and port) on `address`."""
        host = f"[{address}]" if ":" in address else address
        return f"{'tls' if self.tls else 'tcp'}/{host}:{self.port}"

    def certs_of(self, host: str) -> Path:
        """Returns the directory of a host's (or a monitor's) credentials."""
        return self.certs / host

    def worker(self, name: str | None) -> Worker:
        """Returns the worker `name` (None: the one named as this machine's hostname)."""
        name = name or socket.gethostname()
        for w in self.workers:
            if w.name == name:
                return w
        raise HostsError(f"{self.path}: no worker named {name!r} in workers (there are: "
                         f"{', '.join(w.name for w in self.workers) or 'none'}); pass --host NAME")


def _name(value, where: str) -> str:
    if not isinstance(value, str) or not NAME.match(value) or value in ("monitor", "router"):
        raise HostsError(f"{where}: expected a host name of letters, digits, '_', '.' or '-' (not 'router' or "
                         f"'monitor'), got {value!r}")
    return value


def _mapping(value, where: str, keys: set[str]) -> dict:
    if not isinstance(value, dict):
        raise HostsError(f"{where}: expected a mapping, got {type(value).__name__}")
    unknown = set(value) - keys
    if unknown:
        raise HostsError(f"{where}: unknown key(s) {', '.join(sorted(map(str, unknown)))} (known: "
                         f"{', '.join(sorted(keys))})")
    return value


def _count(value, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise HostsError(f"{where}: expected a whole number >= 0, got {value!r}")
    return value


def load_hosts(path: str | Path) -> Hosts:
    """Returns the validated hosts file at `path`; raises HostsError naming what is wrong."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise HostsError(f"cannot read hosts file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise HostsError(f"{path} is not valid YAML: {exc}") from None
    data = _mapping(data, str(path), {"head", "workers", "monitors", "security"})
    if "head" not in data:
        raise HostsError(f"{path}: head: missing (the host of the router, arranger and learner)")
    head = _mapping(data["head"], f"{path}: head", {"name", "address", "port", "collectors"})
    for key in ("name", "address"):
        if key not in head:
            raise HostsError(f"{path}: head.{key}: missing")
    address = head["address"]
    if not isinstance(address, str) or not address or any(c in address for c in "/ "):
        raise HostsError(f"{path}: head.address: expected the IP address or DNS name workers reach the head at, "
                         f"got {address!r}")
    port = head.get("port", 7447)
    if isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536:
        raise HostsError(f"{path}: head.port: expected a TCP port 1..65535, got {port!r}")
    workers = data.get("workers") or []
    if not isinstance(workers, list):
        raise HostsError(f"{path}: workers: expected a list of {{name, collectors}}, got {type(workers).__name__}")
    parsed = []
    for i, w in enumerate(workers):
        w = _mapping(w, f"{path}: workers[{i}]", {"name", "collectors"})
        parsed.append(Worker(_name(w.get("name"), f"{path}: workers[{i}].name"),
                             _count(w.get("collectors", 1), f"{path}: workers[{i}].collectors")))
    head_name = _name(head["name"], f"{path}: head.name")
    monitors = data.get("monitors") or []
    if not isinstance(monitors, list):
        raise HostsError(f"{path}: monitors: expected a list of names, got {type(monitors).__name__}")
    monitors = [_name(m, f"{path}: monitors[{i}]") for i, m in enumerate(monitors)]
    names = [head_name, *(w.name for w in parsed), *monitors]
    duplicated = sorted({n for n in names if names.count(n) > 1})
    if duplicated:
        raise HostsError(f"{path}: host and monitor names must differ; repeated: {', '.join(duplicated)}")
    security = _mapping(data.get("security") or {}, f"{path}: security", {"tls", "certs"})
    tls = security.get("tls", True)
    if not isinstance(tls, bool):
        raise HostsError(f"{path}: security.tls: expected true or false, got {tls!r}")
    certs = security.get("certs", "certs")
    if not isinstance(certs, str) or not certs:
        raise HostsError(f"{path}: security.certs: expected a directory, got {certs!r}")
    return Hosts(path=path, head=head_name, address=address, port=port,
                 head_collectors=_count(head.get("collectors", 0), f"{path}: head.collectors"),
                 workers=tuple(parsed), monitors=tuple(monitors), tls=tls, certs=(path.parent / certs).resolve())
